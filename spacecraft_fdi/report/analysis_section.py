# SPDX-License-Identifier: Apache-2.0
"""Report sections on the offline analysis: digraph, node labels, ARRs, signatures, diagnosability.

Every number comes from :func:`spacecraft_fdi.analysis.analyze` (paper, complete and structural
modes, the latter under derivative, mixed and integral causality), at every diagnosis level.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from spacecraft_fdi.analysis.result import AnalysisResult, Arr, Label, equation_sort_key
from spacecraft_fdi.interface import packaged_interface
from spacecraft_fdi.model import FULL_LEVEL, Model
from spacecraft_fdi.report.document import Document

MODES: tuple[tuple[str, str, str | None, str], ...] = (
    ("paper", "paper", None, "paper"),
    ("complete", "complete", None, "complete"),
    ("structural-der", "structural", "der", "structural (der)"),
    ("structural-mixed", "structural", "mixed", "structural (mixed)"),
    ("structural-int", "structural", "int", "structural (int)"),
)
"""(key, mode, causality, title) of every analysis the report shows side by side."""


@dataclass(frozen=True)
class Analyses:
    """Every analysis of the report: ``results[level][key]`` (keys of :data:`MODES`).

    ``errors[level][key]`` holds why one could not be computed; ``times_s`` the wall times.
    """

    model: Model
    default_level: str
    levels: tuple[str, ...]
    results: Mapping[str, Mapping[str, AnalysisResult]]
    errors: Mapping[str, Mapping[str, str]]
    times_s: Mapping[str, Mapping[str, float]]

    def get(self, key: str, level: str | None = None) -> AnalysisResult | None:
        """The result of analysis ``key`` at ``level`` (default level), or ``None``."""
        return self.results.get(level or self.default_level, {}).get(key)


def analyzer() -> Callable[..., AnalysisResult]:
    """Return :func:`spacecraft_fdi.analysis.analyze` (ImportError when not available)."""
    from spacecraft_fdi.analysis import analyze  # type: ignore[attr-defined]

    return analyze


def run_analyses(model: Model) -> Analyses:
    """Run every mode of :data:`MODES` at every level of ``model`` (and ``full``)."""
    analyze = analyzer()
    levels = tuple(dict.fromkeys([model.default_level, *model.levels, FULL_LEVEL]))
    results: dict[str, dict[str, AnalysisResult]] = {}
    errors: dict[str, dict[str, str]] = {}
    times: dict[str, dict[str, float]] = {}
    for level in levels:
        results[level], errors[level], times[level] = {}, {}, {}
        for key, mode, causality, _title in MODES:
            kwargs: dict[str, Any] = {"mode": mode, "level": level}
            if causality is not None:
                kwargs["causality"] = causality
            t0 = time.perf_counter()
            try:
                results[level][key] = analyze(model, **kwargs)
            except Exception as exc:  # noqa: BLE001 - shown in the report, not hidden
                errors[level][key] = f"{type(exc).__name__}: {exc}"
            times[level][key] = time.perf_counter() - t0
    return Analyses(model, model.default_level, levels, results, errors, times)


# -- formatting helpers -----------------------------------------------------------------------

def fmt_set(items: Sequence[str]) -> str:
    """``['f1', 'f3']`` -> ``f1 f3``; empty -> ``∅``."""
    return " ".join(items) if items else "∅"


def fmt_label(label: Label) -> str:
    """A label S = {F; Y; C} as ``{f1; g1; C1}`` (∅ for an empty part)."""
    return "{" + "; ".join([
        fmt_set(sorted(label.faults)), fmt_set(sorted(label.known)),
        fmt_set(sorted(label.equations, key=equation_sort_key))]) + "}"


def fmt_groups(groups: Sequence[Sequence[str]]) -> str:
    """Ambiguity groups as ``[f1 f3] [f2 f_theta]``; none -> ``none``."""
    return " ".join("[" + " ".join(g) + "]" for g in groups) if groups else "none"


def _comp(fault: str) -> str:
    comp = packaged_interface().fault_component.get(fault)
    return f"{fault} ({comp})" if comp else fault


def _witness(arrs: Sequence[Arr], fi: str, fj: str) -> Arr | None:
    """The smallest ARR reacting to ``fi`` and not ``fj`` (fewest equations, then id)."""
    cands = [a for a in arrs if fi in a.faults and fj not in a.faults]
    return min(cands, key=lambda a: (len(a.equations), equation_sort_key(a.id))) if cands \
        else None


# -- sections ---------------------------------------------------------------------------------

def section_model(doc: Document, model: Model, figures: Path, rel: str,
                  *, full_graph: bool) -> list[str]:
    """The model's equations and its weighted digraph(s). Returns the figure paths written.
    A lookup table's lists are shown by their size (``table(soc; 5 points)``)."""
    from spacecraft_fdi.model.expr import display_text
    from spacecraft_fdi.report.graph import plot_digraph

    restricted = model.restrict()
    doc.heading("Model and weighted digraph")
    doc.paragraph(
        f"Model **{model.name}** (`{model.path}`), default diagnosis level "
        f"**{model.default_level}**: {len(restricted.equations)} of {len(model.equations)} "
        f"equations, {len(restricted.unknown)} unknown, {len(restricted.measured)} measured, "
        f"{len(restricted.inputs)} known inputs, {len(restricted.faults)} faults.")
    doc.table(["id", "group", "lhs", "equation", f"in level {model.default_level}"],
              [[e.id, e.group, e.lhs, f"`{display_text(e.expr)}`",
                "yes" if e.id in restricted.equation_ids else "—"] for e in model.equations],
              caption="Model equations (the lhs is the vertex each equation computes).")
    out = []
    name = f"digraph_{model.default_level}.png"
    plot_digraph(restricted, figures / name,
                 title=f"Weighted digraph G = (V, E, W) of {model.name}, level "
                       f"{model.default_level} (cf. the paper's Fig. 1)")
    out.append(name)
    doc.figure(f"{rel}/{name}",
               f"Weighted digraph at level {model.default_level}: an edge from every "
               "right-hand-side vertex to the equation's lhs, labelled with the equation id; "
               "boxes are the model's equation groups (subsystems), faults sit next to the "
               "vertex they act on.")
    if full_graph and model.default_level != FULL_LEVEL:
        name = "digraph_full.png"
        plot_digraph(model.restrict(FULL_LEVEL), figures / name,
                     title=f"Weighted digraph of {model.name}, level full (with the estimator "
                           "and controller)")
        out.append(name)
        doc.figure(f"{rel}/{name}", "Weighted digraph at level full: every equation of the "
                   "file, including the onboard estimator and controller (feedback edges are "
                   "drawn as arcs over the top).")
    return out


def section_labels(doc: Document, res: AnalysisResult) -> dict[str, Any]:
    """Strongly / fault-dependent derivable nodes and AR nodes of paper mode."""
    doc.heading("Derivable nodes and AR nodes (paper method)")
    doc.paragraph(
        "A label S(v) = {F; Y; C} is one way to compute vertex v: the faults it depends on, "
        "the known signals it uses and the equations it goes through (∅ = empty). Strongly "
        "derivable nodes are computable from known signals without faults (Def. 4), "
        "fault-dependent derivable nodes through one equation with a fault (Def. 5); an AR "
        "node has two independent labels whose comparison is an ARR (Def. 6). Paper mode, "
        f"level {res.level}.")
    rows = [[v, " · ".join(fmt_label(lab) for lab in labs)]
            for v, labs in sorted(res.strongly_derivable.items())]
    doc.table(["vertex", "labels {F; Y; C}"], rows,
              caption=f"Strongly derivable nodes ({len(rows)}).")
    doc.table(["vertex", "labels {F; Y; C}"],
              [[v, " · ".join(fmt_label(lab) for lab in labs)]
               for v, labs in sorted(res.fault_derivable.items())],
              caption=f"Fault-dependent derivable nodes ({len(res.fault_derivable)}).")
    doc.paragraph(f"**AR nodes** ({len(res.ar_nodes)}): {fmt_set(list(res.ar_nodes))}.")
    return {"strongly_derivable": sorted(res.strongly_derivable),
            "fault_derivable": sorted(res.fault_derivable), "ar_nodes": list(res.ar_nodes)}


def arr_rows(res: AnalysisResult) -> list[list[str]]:
    """One table row per ARR: id, node, equations, faults, known signals (+ causality)."""
    rows = []
    for a in res.arrs:
        row = [a.id, a.node or "—", fmt_set(list(a.equations)), fmt_set(list(a.faults)),
               fmt_set(list(a.known))]
        if res.mode == "structural":
            caus = a.causality or {}
            row.append(" ".join(k for k in ("der", "mixed", "int") if caus.get(k)) or "none")
        rows.append(row)
    return rows


def section_arrs(doc: Document, an: Analyses, figures: Path, rel: str) -> list[str]:
    """The ARR sets of each mode with their fault-signature matrices (tables and figures)."""
    from spacecraft_fdi.report.figures import plot_signature

    out = []
    doc.heading("ARRs and fault-signature matrices")
    doc.paragraph(
        "Each ARR is an equation set whose residual is zero without faults; its fault set is "
        "its column support in the fault-signature matrix. Paper and complete modes pair two "
        "labels of an AR node; structural mode lists the MSO sets usable under the causality "
        "(MSO = minimal structurally overdetermined set).")
    for key, title in (("paper", "paper"), ("complete", "complete"),
                       ("structural-mixed", "structural (mixed causality)")):
        res = an.get(key)
        if res is None:
            doc.note(f"{title}: analysis failed: {an.errors[an.default_level].get(key)}",
                     kind="unavailable")
            continue
        doc.heading(f"{title}: {len(res.arrs)} ARRs", 3)
        header = ["ARR", "AR node", "equations", "faults", "known signals"]
        if res.mode == "structural":
            header = ["MSO", "—", "equations", "faults", "known signals", "usable under"]
        doc.table(header, arr_rows(res))
        if res.arrs:
            name = f"signature_{key}.png"
            plot_signature(res.arrs, res.faults, figures / name,
                           title=f"Fault-signature matrix, {title}, level {res.level}")
            out.append(name)
            doc.figure(f"{rel}/{name}", f"Fault-signature matrix ({title}): a filled cell "
                       "means the ARR's residual reacts to the fault.",
                       width_pct=70 if len(res.arrs) <= 16 else 60)
    return out


def section_diagnosability(doc: Document, an: Analyses, figures: Path, rel: str) -> list[str]:
    """Detectability and isolability of every mode side by side, with the explanation."""
    from spacecraft_fdi.report.figures import plot_isolability

    out = []
    level = an.default_level
    doc.heading("Detectability and isolability by mode")
    present = [(k, t) for k, _m, _c, t in MODES if an.get(k) is not None]
    missing = [f"{t} ({an.errors[level].get(k)})" for k, _m, _c, t in MODES
               if an.get(k) is None]
    if missing:
        doc.note("analyses not available, columns left out: " + "; ".join(missing),
                 kind="unavailable")
    if not present:
        return out
    faults = an.get(present[0][0]).faults  # type: ignore[union-attr]
    rows = []
    for f in faults:
        row = [_comp(f)]
        for k, _t in present:
            res = an.get(k)
            assert res is not None
            if f not in res.detectable:
                row.append("**undetectable**")
            else:
                blocked = list(res.isolability.get(f, ()))
                row.append("isolable" if not blocked else "not from " + " ".join(blocked))
        rows.append(row)
    summary = []
    for label, fn in (
            ("ARRs", lambda r: str(len(r.arrs))),
            ("detectable", lambda r: f"{len(r.detectable)}/{len(r.faults)}"),
            ("non-isolable groups (Thm 2 / Step 5)", lambda r: fmt_groups(r.non_isolable))):
        summary.append([f"**{label}**"] + [fn(an.get(k)) for k, _t in present])
    doc.table(["fault"] + [t for _k, t in present], summary + rows,
              caption=f"Level {level}: per fault, whether it is detectable and which faults "
                      "it is NOT isolable from (directional: no residual reacts to it and not "
                      "to them).")
    name = "isolability.png"
    plot_isolability({t: an.get(k).isolability for k, t in present},  # type: ignore[union-attr]
                     {t: an.get(k).detectable for k, t in present},  # type: ignore[union-attr]
                     faults, figures / name,
                     title=f"Directional isolability, level {level}")
    out.append(name)
    doc.figure(f"{rel}/{name}", "Directional isolability matrices: row fault fi, column fault "
               "fj; ✓ when some residual of the mode reacts to fi and not to fj.")
    doc.heading("Why the modes differ", 3)
    doc.bullets(explain(an))
    return out


def explain(an: Analyses) -> list[str]:
    """Plain-language explanation of the differences between the modes (computed witnesses)."""
    paper, complete = an.get("paper"), an.get("complete")
    der, mixed, integ = an.get("structural-der"), an.get("structural-mixed"), \
        an.get("structural-int")
    out = [
        "**Paper mode** follows the paper's derivation rules in one pass: each unknown is "
        "derived along the first path the rules find, so only a few AR nodes and ARRs appear "
        "(Theorem 1 for detectability, Theorem 2 and Step 5 for isolability).",
        "**Complete mode** applies the same rules to a fixed point over every derivation path "
        "(no circular derivation), which finds more ARRs from the same graph.",
        "**Structural mode** enumerates every MSO set of the bipartite structure (Dulmage–"
        "Mendelsohn / Krysander–Åslund–Nyberg, as the Fault Diagnosis Toolbox does). Whether an "
        "MSO yields a computable residual depends on causality: *der* may differentiate "
        "computed signals, *int* may only integrate states, *mixed* may do either.",
        "Theorem 2 is a pairwise test: fi and fj count as isolable when some ARR holds exactly "
        "one of them, even if only one direction works. The directional matrix above shows "
        "each direction separately (METHOD.md §6).",
    ]
    if paper is None:
        return out
    base = paper.isolability
    for k, res in (("complete", complete), ("structural (der)", der),
                   ("structural (mixed)", mixed), ("structural (int)", integ)):
        if res is None:
            continue
        gained = [(fi, fj) for fi in paper.faults for fj in base.get(fi, ())
                  if fj not in res.isolability.get(fi, ()) and fi in res.detectable]
        lost = [(fi, fj) for fi in res.faults for fj in res.isolability.get(fi, ())
                if fi in paper.detectable and fj not in base.get(fi, ())]
        if not gained and not lost:
            out.append(f"**{k}** isolates exactly the ordered pairs paper mode isolates.")
            continue
        parts = []
        for fi, fj in gained:
            w = _witness(res.arrs, fi, fj)
            if w is not None:
                parts.append(f"{_comp(fi)} from {_comp(fj)} by {w.id} "
                             f"{{{' '.join(w.equations)}}} (faults {fmt_set(list(w.faults))})")
        if gained:
            text = f"**{k}** separates {len(gained)} ordered pair(s) paper mode cannot"
            text += (": " + "; ".join(parts)) if parts else ""
        else:
            text = f"**{k}** separates no ordered pair paper mode cannot"
        if lost:
            text += (f". It loses {len(lost)} pair(s) paper mode isolates: "
                     + ", ".join(f"{a} from {b}" for a, b in lost)
                     + " (those residuals need a causality this mode does not allow)")
        out.append(text + ".")
    for group in paper.non_isolable:
        if len(group) >= 2:
            out.append(pair_explanation(an, group[0], group[1]))
    return out


def pair_explanation(an: Analyses, fa: str, fb: str) -> str:
    """Why ``fa`` and ``fb`` (a paper-mode ambiguity group) differ between modes, with data."""
    paper = an.get("paper")
    assert paper is not None
    with_a = [a.id for a in paper.arrs if fa in a.faults]
    with_b = [a.id for a in paper.arrs if fb in a.faults]
    text = (f"**{_comp(fa)} vs {_comp(fb)}**: in paper mode the ARRs reacting to {fa} are "
            f"{fmt_set(with_a)} and those reacting to {fb} are {fmt_set(with_b)}")
    text += (" — the same set, so no residual tells them apart (the paper's rules derive each "
             "rate along one path only)." if with_a == with_b else ".")
    for key, title in (("structural-der", "derivative"), ("structural-mixed", "mixed"),
                       ("structural-int", "integral")):
        res = an.get(key)
        if res is None:
            continue
        wa, wb = _witness(res.arrs, fa, fb), _witness(res.arrs, fb, fa)
        if wa is None and wb is None:
            text += f" Under {title} causality no usable MSO separates them."
            continue
        bits = []
        for w, x, y in ((wa, fa, fb), (wb, fb, fa)):
            if w is not None:
                bits.append(f"{w.id} {{{' '.join(w.equations)}}} reacts to {x} and not {y}")
            else:
                bits.append(f"nothing isolates {x} from {y}")
        text += f" Under {title} causality: " + "; ".join(bits) + "."
    iface = packaged_interface()
    units = {c.fault: c for c in iface.components}
    if fa in units and fb in units and units[fa].signal and units[fb].signal and \
            iface.stream_of(units[fa].signal) == iface.stream_of(units[fb].signal) and \
            iface.stream(iface.stream_of(units[fa].signal)).msgtype == "sensor_msgs/msg/Imu":
        text += (" Separating MSOs of this kind solve one Euler equation for a body rate "
                 "through the gyroscopic term, i.e. divide by another body rate that stays "
                 "small while pointing, so they are sensitive but numerically weak (see the "
                 "fault cases).")
    return text


def section_levels(doc: Document, an: Analyses, figures: Path, rel: str) -> list[str]:
    """Per diagnosis level: number of ARRs, detectability, ambiguity groups for every mode,
    and the directional isolability matrices of every other level. Returns the figures."""
    from spacecraft_fdi.report.figures import plot_isolability

    doc.heading("Per diagnosis level")
    doc.paragraph("Levels restrict the model to groups of equations (model file `levels`; "
                  "`full` = every equation, with the estimator and controller).")
    rows = []
    for level in an.levels:
        groups = (", ".join(an.model.levels[level]) if level in an.model.levels
                  else "all equations")
        row = [f"**{level}**", groups]
        for key, _m, _c, _t in MODES:
            res = an.results[level].get(key)
            if res is None:
                row.append("error: " + an.errors[level].get(key, "?")[:60])
            else:
                row.append(f"{len(res.arrs)} ARRs; det {len(res.detectable)}/{len(res.faults)}; "
                           f"groups {fmt_groups(res.non_isolable)}")
        rows.append(row)
    doc.table(["level", "groups"] + [t for *_x, t in MODES], rows,
              caption="ARRs, detectable faults and non-isolable groups per level and mode.")
    undetect = []
    for level in an.levels:
        for key, *_r, t in MODES:
            res = an.results[level].get(key)
            if res is not None and res.undetectable:
                undetect.append(f"{level}, {t}: undetectable {fmt_set(list(res.undetectable))}")
    if undetect:
        doc.bullets(undetect)
    out = []
    for level in an.levels:
        if level == an.default_level:
            continue  # drawn above
        present = [(k, t) for k, _m, _c, t in MODES if an.results[level].get(k) is not None]
        if not present:
            continue
        res0 = an.results[level][present[0][0]]
        name = f"isolability_{level}.png"
        plot_isolability({t: an.results[level][k].isolability for k, t in present},
                         {t: an.results[level][k].detectable for k, t in present},
                         res0.faults, figures / name,
                         title=f"Directional isolability, level {level}")
        out.append(name)
        doc.figure(f"{rel}/{name}", f"Directional isolability at level {level} (red rows: "
                   "faults the level cannot detect).", width_pct=85)
    return out
