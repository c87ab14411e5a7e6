# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi analyze``: diagnosability analysis of a model, as tables or JSON.

Example:
    spacecraft-fdi analyze                           # packaged model, paper mode, default level
    spacecraft-fdi analyze --mode complete --level full --json result.json
    spacecraft-fdi analyze my_model.yaml --json -    # JSON to stdout

Structural results with tens of thousands of MSO sets are written without a Python record per
set: the JSON is streamed from the result's chunks (``AnalysisResult.json_chunks``, the bytes
of ``json.dumps(doc, indent=2)``), and the ARR and signature tables are built from the bulk
MSO table's columns (the same text as the row-by-row tables of the other modes).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

from spacecraft_fdi.cli._io import check_output
from spacecraft_fdi.errors import ConfigError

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
    if args.causality is not None and args.mode != "structural":
        raise ConfigError(f"--causality applies to --mode structural only (mode is {args.mode})")
    result = analyze(model, mode=args.mode, level=args.level,
                     causality=args.causality or "mixed")
    if args.json == "-":
        write_json_chunks("-", result.json_chunks())
        return 0
    print_tables(result, out=sys.stdout)
    if args.json:
        print(f"\nJSON written to {write_json_chunks(args.json, result.json_chunks())}")
    return 0


def write_json_chunks(dest: str, chunks: Iterable[str]) -> Path | None:
    """Stream JSON text chunks, then a newline, to ``dest`` (``-`` = stdout; parent dirs are
    created): what ``cli._io.write_json`` writes for the whole document, without building it,
    with the same checks (``check_output``) and errors.

    Raises:
        ConfigError: the file cannot be written (the message names it), or is refused by
            ``check_output`` (inside the package's ``config/``).
    """
    if dest == "-":
        try:
            for chunk in chunks:
                sys.stdout.write(chunk)
            sys.stdout.write("\n")
            sys.stdout.flush()
        except OSError as exc:
            raise ConfigError(f"<stdout>: cannot write JSON: {exc.strerror or exc}") from None
        return None
    path = Path(dest)
    check_output(path, "JSON output")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", encoding="utf-8") as f:
            for chunk in chunks:
                f.write(chunk)
            f.write("\n")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write JSON: {exc.strerror or exc}") from None
    return path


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


def _arr_tables(result: Any, out: TextIO) -> None:
    """The ARR table and the fault signature matrix, row by row."""
    from spacecraft_fdi.analysis.signature import signature_matrix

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


def _write_rows(header: Sequence[str], columns: Sequence[Sequence[str]], out: TextIO) -> None:
    """:func:`_table` over columns of strings: the same text, one formatted line per row."""
    widths = [max(len(h), max(map(len, col), default=0)) for h, col in zip(header, columns)]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths))
    out.write(line.rstrip() + "\n")
    out.write("  ".join("-" * w for w in widths) + "\n")
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() + "\n"
             for row in zip(*columns)]
    for lo in range(0, len(lines), 256):
        out.write("".join(lines[lo:lo + 256]))


def _structural_tables(result: Any, table: Any, out: TextIO) -> None:
    """:func:`_arr_tables` for the structural mode's bulk MSO table (no record per set)."""
    idx = result.arrs.indices
    ids = [f"MSO{i + 1}" for i in idx]
    _write_rows(("id", "node", "equations", "faults", "known"),
                (ids, [""] * len(idx), table.joined("eq", idx), table.joined("f", idx),
                 table.joined("k", idx)), out)
    out.write("\nFault signature matrix (1: the ARR reacts to the fault)\n")
    faults = list(result.faults)
    header = ("", *faults)
    w0 = max(len(x) for x in ids)
    widths = [max(len(f), 1) for f in faults]
    out.write("  ".join(h.ljust(w) for h, w in zip(header, [w0, *widths])).rstrip() + "\n")
    out.write("  ".join("-" * w for w in [w0, *widths]) + "\n")
    cells: dict[int, str] = {}
    lines = []
    for i, rid in zip(idx, ids):
        fm = table.fault_masks[i]
        rest = cells.get(fm)
        if rest is None:
            rest = cells[fm] = "".join("  " + ("1" if fm >> j & 1 else ".").ljust(w)
                                       for j, w in enumerate(widths))
        lines.append((rid.ljust(w0) + rest).rstrip() + "\n")
    for lo in range(0, len(lines), 256):
        out.write("".join(lines[lo:lo + 256]))


def print_tables(result: Any, *, out: TextIO) -> None:
    """Write the human-readable report of an :class:`AnalysisResult` to ``out``."""
    extra = f", causality {result.causality}" if result.causality else ""
    out.write(f"model {result.model}, level {result.level}, mode {result.mode}{extra}: "
              f"{len(result.arrs)} ARRs, {len(result.faults)} faults\n")
    if result.mode != "structural":
        _labels_table("Strongly derivable vertices (Def. 4)", result.strongly_derivable, out)
        _labels_table("Fault-dependent derivable vertices (Def. 5)", result.fault_derivable, out)
        out.write(f"\nAR nodes (Def. 6): {' '.join(result.ar_nodes) or '(none)'}\n")
    out.write("\nARRs\n")
    table = getattr(result.arrs, "table", None) if result.mode == "structural" else None
    if table is not None and len(result.arrs):
        _structural_tables(result, table, out)
    else:
        _arr_tables(result, out)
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
