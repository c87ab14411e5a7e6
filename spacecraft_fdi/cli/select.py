# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi select``: the fewest ARRs with the full set's detectability and isolability.

Runs the analysis (``paper``, ``complete`` or ``structural`` mode), selects ARRs (exact ILP by
default; ``bpso`` is the paper's swarm, ``greedy`` a baseline), checks that detectability and
isolability are unchanged, prints a table, optionally writes a JSON document, and writes a
selection file: ``selection.yaml`` in the current directory (or ``--out FILE``; ``--no-write``
for none). Only ``--install-default`` writes the package's own ``config/selection.yaml``, which
fdi_node, replay and calibrate read by default: a plain ``select`` never changes what the
installed package does (it used to, and then ``replay`` and ``fdi_node`` could fail on the
packaged model).

``--criterion strong`` generates each ARR's residual from the model and keeps every ordered
pair the full set isolates robustly (docs/selection.md, "Structural minimum vs practical
isolation"); the packaged ``config/selection.yaml`` is written by
``spacecraft-fdi select --mode paper --criterion strong --install-default``.

Example:
    spacecraft-fdi select --mode paper --json sel.json
    spacecraft-fdi select --mode paper --criterion strong --out my_selection.yaml
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from spacecraft_fdi.cli._io import check_output, write_json
from spacecraft_fdi.cli._options import add_budget_options, budget_session
from spacecraft_fdi.cli._types import float_in, seed

MODES = ("paper", "complete", "structural")
SELECT_FAST_SHARE = 1.0
"""``select``'s derivation share of ``--time-budget`` (budget.py): it derives and classifies
ARR by ARR, so fast forms run to the end (a share kept for sensitivities would stay unused)."""
CAUSALITIES = ("der", "int", "mixed")
SOLVER_NAMES = ("ilp", "bpso", "greedy")
CRITERION_NAMES = ("directional", "pairwise", "strong")
DEFAULT_OUT = "selection.yaml"
"""Where ``select`` writes without ``--out``: relative to the current directory."""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``select`` subcommand."""
    p = subparsers.add_parser(
        "select", help="select the fewest ARRs keeping detectability and isolability",
        description="Analyse MODEL, select the fewest ARRs with the same detectability and "
        "isolability (paper section 2.3, solved exactly by default) and write a selection "
        "file (./selection.yaml unless --out; the package's default one only with "
        "--install-default).")
    p.add_argument("model", nargs="?", default=None, metavar="MODEL",
                   help="model file (default: the packaged deep_space_probe model)")
    p.add_argument("--mode", choices=MODES, default="paper", help="analysis mode (default paper)")
    p.add_argument("--level", default=None, help="diagnosis level (default: the model's)")
    p.add_argument("--causality", choices=CAUSALITIES, default=None,
                   help="structural mode: causality the residuals must respect (default mixed)")
    p.add_argument("--solver", choices=SOLVER_NAMES, default="ilp",
                   help="ilp (exact, HiGHS; default), bpso (the paper's swarm), greedy")
    p.add_argument("--criterion", choices=CRITERION_NAMES, default="directional",
                   help="isolability to keep: directional matrix (default), the paper's "
                   "pairwise Theorem 2 only, or strong: every pair the full set isolates "
                   "robustly (a quiet residual strongly sensitive to the other fault; what the "
                   "packaged online selection uses)")
    p.add_argument("--seed", type=seed, default=0, help="BPSO seed (default 0)")
    p.add_argument("--time-limit", type=float_in(0.0, 1.0e6, low_open=True, unit="s"),
                   default=10.0, metavar="S",
                   help="solver time limit in s (default 10)")
    p.add_argument("--tie-break", type=float_in(0.0, 1.0e6, low_open=True, unit="s"), default=None,
                   metavar="S",
                   help="ilp: s the lowest-rank choice among the fewest-ARR selections may "
                   "take, within --time-limit (default: what the count took, at least 0.5 s; "
                   "when it stops on time the choice may differ from machine to machine)")
    p.add_argument("--no-keep-detection", dest="keep_detection", action="store_false",
                   help="strong: drop the fast-detection rows (by default every fault keeps a "
                   "residual whose fault-to-noise ratio is within a factor 2 of the full set's "
                   "best; docs/selection.md)")
    p.add_argument("--thresholds", metavar="FILE", default=None,
                   help="strong: thresholds file whose nominal sigmas rate the fault-to-noise "
                   "ratios (default: the model's own)")
    p.add_argument("--json", metavar="FILE", default=None,
                   help="write the result as JSON to FILE ('-' for stdout)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--out", metavar="FILE", default=None,
                     help=f"selection file to write (default ./{DEFAULT_OUT}; give it to "
                     "replay --arrs, calibrate --arrs or fdi_node -p selection:=FILE)")
    out.add_argument("--no-write", action="store_true", help="do not write a selection file")
    out.add_argument("--install-default", action="store_true",
                     help="write the model's default selection (for a model "
                     "X/models/NAME.yaml: X/selections/NAME.yaml; the packaged probe keeps "
                     "its own under config/), the default of fdi_node, replay and calibrate "
                     "(the packaged probe's is --mode paper --criterion strong)")
    add_budget_options(p, fast_share=SELECT_FAST_SHARE)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Analyse, select, check, report and write; return 0."""
    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.errors import ConfigError, SelectionError
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.selection import (
        Selection,
        default_selection_path,
        diagnosability,
        select_arrs,
        write_selection,
    )
    from spacecraft_fdi.selection.cover import natural_key

    if args.causality is not None and args.mode != "structural":
        raise ConfigError(f"--causality applies to --mode structural only (mode is {args.mode})")
    model = load_model(args.model)
    # where to write is checked before the (possibly long) computation
    from spacecraft_fdi.contract import FdiConfig

    model_default = (default_selection_path() if args.model is None else
                     Path(FdiConfig.for_model(Path(args.model)).selection))
    target = model_default if args.install_default else Path(args.out or DEFAULT_OUT)
    if not args.no_write:
        check_output(target, "--install-default" if args.install_default else "--out",
                     packaged_ok=args.install_default,
                     config_dir=default_selection_path().parent,
                     hint="give --install-default to replace the model's default selection "
                     f"({model_default}), or --out elsewhere")
    check_output(args.json, "--json")
    thresholds = None
    if args.thresholds is not None:  # read before the (possibly long) computation
        from spacecraft_fdi.detection.thresholds import load_thresholds

        thresholds = load_thresholds(args.thresholds)
    with budget_session(args, fast_share=SELECT_FAST_SHARE) as ses:
        result = analyze(model, mode=args.mode, level=args.level,
                         causality=args.causality or "mixed")
        sel = select_arrs(result.arrs, result.faults, solver=args.solver,
                          criterion=args.criterion, model=model, seed=args.seed,
                          time_limit_s=args.time_limit, tie_break_s=args.tie_break,
                          thresholds=thresholds,
                          keep_detection=args.keep_detection)
    timed_out = [a for a, why in sel.unusable.items() if "time budget" in why]
    # ARRs rated on their fast form (residuals/generate.py): fdi_node and replay derive the
    # symbolic residual instead, which may be another candidate with other fault classes
    fast_ids = {v.id for v in ses.memo.values()
                if getattr(v, "derivation", "symbolic") == "fast"}
    fast = sorted(fast_ids, key=natural_key)
    fast_selected = [a.id for a in sel.arrs if a.id in fast_ids]
    if fast_selected:
        print(f"note: {len(fast_selected)} selected ARR(s) were rated on their fast form "
              f"({' '.join(fast_selected[:10])}{' ...' if len(fast_selected) > 10 else ''}): "
              "fdi_node and replay derive their symbolic residuals, which may hold the "
              "faults otherwise; a larger --time-budget rates those", file=sys.stderr)
    if timed_out or sel.numeric or fast:
        print(f"note: time budget {args.time_budget:g} s: {len(timed_out)} ARR(s) left out "
              f"because their residual was not derived in time ({' '.join(timed_out[:10])}"
              f"{' ...' if len(timed_out) > 10 else ''}), {len(fast)} rated on their fast "
              f"form, {len(sel.numeric)} sensitivity "
              f"class(es) decided numerically; {len(ses.notes)} note(s) (--json lists them); "
              "--time-budget S gives more", file=sys.stderr)
    if sel.solver == "ilp" and sel.optimal and not sel.stats.get("tie_break_proven", True):
        print(f"note: the count ({sel.count}) is proven, but which {sel.count}-ARR selection "
              "has the lowest rank sum is not (the tie-break stopped on time): another "
              "machine may pick another of the same count; --tie-break S gives it longer",
              file=sys.stderr)
    full = diagnosability(result.arrs, result.faults)
    written: Path | None = None
    if not args.no_write:
        if not sel.arrs:
            raise SelectionError(f"{model.source}: no fault is detectable in {args.mode} mode, "
                                 "so no ARR is selected and there is no selection file to write "
                                 "(use --no-write)")
        if args.install_default and args.model is None and sel.criterion != "strong":
            print(f"note: {target} is what fdi_node and replay read by default; the packaged one "
                  "is `select --mode paper --criterion strong` (the structural optimum loses "
                  "practical isolation, docs/selection.md)", file=sys.stderr)
        written = write_selection(target, Selection(
            model=Path(model.source), level=result.level, mode=result.mode,
            causality=result.causality, solver=sel.solver, optimal=sel.optimal, arrs=sel.arrs,
            criterion=sel.criterion, detection=_file_detection(sel.detection)))
    doc: dict[str, Any] = {
        "model": result.model,
        "model_file": model.source,
        "level": result.level,
        "mode": result.mode,
        "causality": result.causality,
        **sel.to_json(),
        "full": {
            "count": len(result.arrs),
            "ids": [a.id for a in result.arrs],
            "detectable": list(full["detectable"]),
            "non_isolable": [list(g) for g in full["groups"]],
            "isolability": {f: list(v) for f, v in full["isolability"].items()},
        },
        "selection_file": str(written) if written else None,
        "time_budget_s": args.time_budget,
        "fast_form": fast,
        "fast_form_selected": fast_selected,
        "notes": list(ses.notes),
    }
    if args.json == "-":
        write_json("-", doc)
    else:
        _print_table(doc, sel.arrs)
        if args.json:
            write_json(args.json, doc)
    return 0


def _file_detection(det: Any) -> dict[str, Any] | None:
    """The selection file's ``detection`` summary: per fault the best residual and F/N of the
    full set and of the selection, or why it was given up (no machine-specific paths)."""
    if not det:
        return None
    out: dict[str, Any] = {}
    for f, row in det["faults"].items():
        if "given_up" in row:
            out[f] = {"given_up": row["given_up"]}
        else:
            out[f] = {"full": [row["full"]["arr"], row["full"]["fn"]],
                      "selected": [row["selected"]["arr"], row["selected"]["fn"]],
                      **({"unrated": len(row["unrated"])} if row["unrated"] else {})}
    return {"factor": det["factor"], "faults": out}


def _print_table(doc: dict[str, Any], arrs: tuple[Any, ...]) -> None:
    mode = doc["mode"] + (f" ({doc['causality']})" if doc["causality"] else "")
    print(f"model {doc['model']}  level {doc['level']}  mode {mode}")
    proven = "optimal (proven)" if doc["optimal"] else "not proven optimal"
    print(f"solver {doc['solver']}: {doc['count']} of {doc['total']} ARRs, {proven}, "
          f"{doc['time_s'] * 1e3:.1f} ms")
    width = max([len(a.id) for a in arrs] + [3])
    for a in arrs:
        print(f"  {a.id:<{width}}  faults {' '.join(a.faults):<28} equations "
              f"{' '.join(a.equations)}")
    groups = ", ".join("{" + " ".join(g) + "}" for g in doc["non_isolable"]) or "none"
    print(f"detectable: {' '.join(doc['detectable']) or 'none'}"
          f"  (undetectable: {' '.join(doc['undetectable']) or 'none'})")
    if doc["criterion"] == "strong":
        print(f"non-isolable groups: {groups}  (structural isolability "
              f"{'kept' if doc['structural_kept'] else 'NOT kept'}: reported, criterion strong)")
        print(f"robust pairs of the full set: {len(doc['robust_pairs'])}, all kept (checked)")
        weak = {f: v for f, v in doc["robust_isolability"].items() if v}
        for f, v in weak.items():
            print(f"  {f} is not robustly isolable from {' '.join(v)} (no residual quiet under "
                  f"{f} is strongly sensitive to them)")
        for a, why in doc["unusable"].items():
            print(f"  left out {a}: {why}")
        _print_detection(doc.get("detection") or {})
    else:
        print(f"non-isolable groups: {groups}  (same as the full set: checked, criterion "
              f"{doc['criterion']})")
    if doc["selection_file"]:
        print(f"selection written to {doc['selection_file']}")


def _print_detection(det: dict[str, Any]) -> None:
    """Per fault: the best fault-to-noise residual of the full set and of the selection."""
    if not det:
        print("fast detection: not checked (--no-keep-detection)")
        return
    print(f"fast detection (per fault, best fault-to-noise ratio F/N of a unit step; kept "
          f"within a factor {det['factor']:g} of the full set's; sigmas from "
          f"{det['thresholds_file'] or 'no thresholds file'}):")
    for f, row in det["faults"].items():
        if "given_up" in row:
            print(f"  {f:<10} given up: {row['given_up']}")
            continue
        sel = row["selected"]
        note = f"  ({len(row['unrated'])} strong residual(s) not rated)" if row["unrated"] else ""
        print(f"  {f:<10} full {row['full']['arr']} {row['full']['fn']:.3g}  selected "
              f"{sel['arr']} {sel['fn']:.3g}  ratio {row['ratio']:.2f}{note}")
