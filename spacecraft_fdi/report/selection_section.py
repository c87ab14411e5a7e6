# SPDX-License-Identifier: Apache-2.0
"""Report section on ARR selection: exact ILP against the paper's BPSO and a greedy baseline.

Numbers come from :func:`spacecraft_fdi.selection.select.select_arrs` with its defaults (the
same call ``spacecraft-fdi select --mode M --solver S`` makes), on the ARR sets of paper,
complete and structural (mixed causality) mode at the default level.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from spacecraft_fdi.report.analysis_section import Analyses, fmt_groups, fmt_set
from spacecraft_fdi.report.document import Document

SETS: tuple[tuple[str, str], ...] = (
    ("paper", "paper"),
    ("complete", "complete"),
    ("structural-mixed", "structural (mixed)"),
)
"""(analysis key, title) of the ARR sets selected from."""

SOLVER_NAMES: tuple[str, ...] = ("ilp", "bpso", "greedy")


def run_selection(an: Analyses) -> dict[str, dict[str, Any]]:
    """Return ``{set key: {solver: SelectionResult | error string}}``."""
    from spacecraft_fdi.selection.select import select_arrs

    out: dict[str, dict[str, Any]] = {}
    paper = an.get("paper")
    if paper is not None and paper.arrs:  # warm-up: imports and JIT paths out of the timings
        for solver in SOLVER_NAMES:
            select_arrs(paper.arrs, paper.faults, solver=solver)
    for key, _title in SETS:
        res = an.get(key)
        if res is None or not res.arrs:
            continue
        out[key] = {}
        for solver in SOLVER_NAMES:
            try:
                out[key][solver] = select_arrs(res.arrs, res.faults, solver=solver)
            except Exception as exc:  # noqa: BLE001 - shown in the report
                out[key][solver] = f"{type(exc).__name__}: {exc}"
    return out


def section_selection(doc: Document, an: Analyses, results: dict[str, dict[str, Any]],
                      figures: Path, rel: str) -> tuple[list[str], dict[str, Any]]:
    """Write the selection section; return (figures, JSON part)."""
    from spacecraft_fdi.report.figures import plot_selection

    doc.heading("ARR selection")
    doc.paragraph(
        "Fewest ARRs keeping the full set's detectability and isolability (paper §2.3): the "
        "covering program min Σx s.t. M3·x ≥ 1. **ilp** solves it exactly (HiGHS via "
        "scipy.optimize.milp; *optimal* = proven), **bpso** is the paper's binary particle "
        "swarm (seeded), **greedy** the set-cover heuristic. Isolability is kept in the "
        "directional sense (implies the paper's pairwise rows).")
    rows, bars, js = [], [], {}
    for key, title in SETS:
        if key not in results:
            doc.note(f"{title}: no ARR set to select from", kind="unavailable")
            continue
        ilp = results[key].get("ilp")
        best = ilp.count if not isinstance(ilp, str) else None
        js[key] = {}
        for solver in SOLVER_NAMES:
            r = results[key][solver]
            if isinstance(r, str):
                rows.append([title, solver, "—", "—", "—", "—", "error: " + r])
                js[key][solver] = {"error": r}
                continue
            gap = "" if best is None else (f"+{r.count - best}" if r.count > best else "0")
            rows.append([title, solver, f"{r.count} / {r.total}", f"{r.time_s * 1e3:.2f}",
                         "yes" if r.optimal else "no", gap, fmt_set(list(r.selected))])
            bars.append((title, solver, r.count, r.time_s, r.optimal))
            js[key][solver] = r.to_json()
    doc.table(["ARR set", "solver", "selected / total", "time (ms)", "proven optimal",
               "over ILP", "selected ARRs"], rows,
              align=["l", "l", "r", "r", "c", "r", "l"])
    for key, title in SETS:
        r = results.get(key, {}).get("ilp")
        if r is not None and not isinstance(r, str):
            doc.paragraph(f"{title}: the ILP selection keeps detectable "
                          f"{len(r.detectable)}/{len(r.faults)} and non-isolable groups "
                          f"{fmt_groups(r.non_isolable)}, identical to the full set "
                          "(checked by `select_arrs`).")
    out = []
    if bars:
        name = "selection.png"
        plot_selection(bars, figures / name, title="ARR selection: count and solve time")
        out.append(name)
        doc.figure(f"{rel}/{name}", "ARRs selected by each solver (left) and solve time "
                   "(right, log scale).", width_pct=80)
    return out, js
