# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi analyze``: diagnosability analysis of a model, as tables or JSON.

Example:
    spacecraft-fdi analyze                           # packaged model, paper mode, default level
    spacecraft-fdi analyze --mode complete --level full --json result.json
    spacecraft-fdi analyze my_model.yaml --json -    # JSON to stdout
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from typing import Any, TextIO

from spacecraft_fdi.cli._io import check_output, write_json

MODES = ("paper", "complete", "structural")
CAUSALITIES = ("der", "int", "mixed")


def register(subparsers: Any) -> None:
    """Add the ``analyze`` subcommand."""
    p = subparsers.add_parser(
        "analyze",
        help="diagnosability analysis: labels, AR nodes, ARRs, detectability, isolability",
        description="Analyse a model file (default: the packaged deep_space_probe model) with "
        "the paper's method (paper: one pass, reproducing the published results; complete: the "
        "same rules to a fixed point) or structural analysis (MSO sets). Prints tables; --json "
        "writes the result document.",
    )
    p.add_argument("model", nargs="?", metavar="MODEL", help="model YAML file (default: packaged)")
    p.add_argument("--mode", choices=MODES, default="paper", help="analysis mode (default: paper)")
    p.add_argument("--level", metavar="NAME", default=None,
                   help="diagnosis level (default: the model's default_level; 'full' = every "
                   "equation)")
    p.add_argument("--causality", choices=CAUSALITIES, default=None,
                   help="structural mode: residual causality (default: mixed)")
    p.add_argument("--json", metavar="FILE", default=None,
                   help="write the result as JSON to FILE ('-' for stdout, no tables)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the analysis and print/write the result."""
    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.model import load_model

    check_output(args.json, "--json")
    model = load_model(args.model)
    from spacecraft_fdi.errors import ConfigError

    if args.causality is not None and args.mode != "structural":
        raise ConfigError(f"--causality applies to --mode structural only (mode is {args.mode})")
    result = analyze(model, mode=args.mode, level=args.level,
                     causality=args.causality or "mixed")
    doc = result.to_json()
    if args.json == "-":
        write_json("-", doc)
        return 0
    print_tables(result, out=sys.stdout)
    if args.json:
        print(f"\nJSON written to {write_json(args.json, doc)}")
    return 0


def _fmt_label(lab: Any) -> str:
    def part(xs: Any) -> str:
        return " ".join(sorted(xs)) if xs else "∅"

    from spacecraft_fdi.analysis.result import equation_sort_key

    eqs = " ".join(sorted(lab.equations, key=equation_sort_key)) if lab.equations else "∅"
    return f"{{{part(lab.faults)}; {part(lab.known)}; {eqs}}}"


def _table(rows: Sequence[Sequence[str]], header: Sequence[str], out: TextIO) -> None:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths))
    out.write(line.rstrip() + "\n")
    out.write("  ".join("-" * w for w in widths) + "\n")
    for r in rows:
        out.write("  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() + "\n")


def _labels_table(title: str, labels: Mapping[str, Sequence[Any]], out: TextIO) -> None:
    out.write(f"\n{title}\n")
    rows = [(v, _fmt_label(lab)) for v, labs in labels.items() for lab in labs]
    if rows:
        _table(rows, ("vertex", "label {F; Y; C}"), out)
    else:
        out.write("  (none)\n")


def print_tables(result: Any, *, out: TextIO) -> None:
    """Write the human-readable report of an :class:`AnalysisResult` to ``out``."""
    from spacecraft_fdi.analysis.signature import signature_matrix

    extra = f", causality {result.causality}" if result.causality else ""
    out.write(f"model {result.model}, level {result.level}, mode {result.mode}{extra}: "
              f"{len(result.arrs)} ARRs, {len(result.faults)} faults\n")
    if result.mode != "structural":
        _labels_table("Strongly derivable vertices (Def. 4)", result.strongly_derivable, out)
        _labels_table("Fault-dependent derivable vertices (Def. 5)", result.fault_derivable, out)
        out.write(f"\nAR nodes (Def. 6): {' '.join(result.ar_nodes) or '(none)'}\n")
    out.write("\nARRs\n")
    rows = []
    for a in result.arrs:
        labels = " | ".join(_fmt_label(x) for x in a.labels) if a.labels else ""
        rows.append((a.id, a.node or "", " ".join(a.equations), " ".join(a.faults),
                     " ".join(a.known), labels))
    if rows:
        header = ("id", "node", "equations", "faults", "known", "labels")
        if result.mode == "structural":
            rows = [r[:5] for r in rows]
            header = header[:5]
        _table(rows, header, out)
    else:
        out.write("  (none)\n")
    out.write("\nFault signature matrix (1: the ARR reacts to the fault)\n")
    h = signature_matrix(result.arrs, result.faults)
    _table([(a.id, *("1" if x else "." for x in row)) for a, row in zip(result.arrs, h)],
           ("", *result.faults), out)
    out.write(f"\nDetectable (Theorem 1): {' '.join(result.detectable) or '(none)'}\n")
    out.write(f"Undetectable: {' '.join(result.undetectable) or '(none)'}\n")
    groups = ", ".join("{" + " ".join(g) + "}" for g in result.non_isolable)
    out.write(f"Non-isolable groups (Theorem 2 + Step 5): {groups or '(none)'}\n")
    out.write("\nDirectional isolability (row fi, column fj: 'x' = fi NOT isolable from fj)\n")
    def mark(fi: str, fj: str) -> str:
        if fi == fj:
            return "-"
        return "x" if fj in result.isolability.get(fi, ()) else "."

    _table([(fi, *(mark(fi, fj) for fj in result.faults)) for fi in result.faults],
           ("", *result.faults), out)
