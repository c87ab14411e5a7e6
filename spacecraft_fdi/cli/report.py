# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi report``: the paper's figures and tables, regenerated and extended.

Example:
    spacecraft-fdi report --out report/                       # packaged model, five cases
    spacecraft-fdi report my_model.yaml --out r/ --cases case1 --duration 600 --seed 3
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from spacecraft_fdi.cli._io import check_output_dir
from spacecraft_fdi.cli._types import MAX_WORKERS, float_in, int_in, seed
from spacecraft_fdi.cli.simulate import MAX_DURATION_S


def register(subparsers: Any) -> None:
    """Add the ``report`` subcommand."""
    p = subparsers.add_parser(
        "report",
        help="write the report: digraph, tables, selection, sensor placement, fault cases",
        description="Write a self-contained report directory (report.md, report.html, "
        "report.json, figures/*.png): the model's weighted digraph, derivable and AR nodes, "
        "ARRs and signature matrices, detectability and isolability for every mode and level, "
        "ARR selection (ILP vs BPSO vs greedy), sensor placement, and for each fault case the "
        "residual plots and detection/isolation results. See docs/report.md.",
    )
    p.add_argument("model", nargs="?", metavar="MODEL", default=None,
                   help="model YAML file (default: the packaged deep_space_probe model)")
    p.add_argument("--out", metavar="DIR", default="report",
                   help="output directory (default: ./report)")
    p.add_argument("--cases", metavar="LIST", default=None,
                   help="comma-separated scenarios to simulate and replay (packaged names or "
                   "files; default: every packaged case*; 'none' for no case)")
    p.add_argument("--duration", metavar="S",
                   type=float_in(0.0, MAX_DURATION_S, low_open=True, unit="s"), default=None,
                   help="override every scenario's duration (s)")
    p.add_argument("--seed", metavar="N", type=seed, default=None,
                   help="override every scenario's seed")
    p.add_argument("--no-full-graph", action="store_true",
                   help="draw only the default level's digraph, not level full's too")
    p.add_argument("--workers", metavar="N", type=int_in(1, MAX_WORKERS, unit="processes"),
                   default=None,
                   help="processes for the fault cases (default: 2; 1 = in this process)")
    p.add_argument("--campaign", metavar="DIR", default=None,
                   help="add the Monte Carlo campaign written by 'spacecraft-fdi campaign "
                   "--out DIR' (summary tables and figures)")
    p.add_argument("--strict", action="store_true",
                   help="fail (exit 2) if any section cannot be built instead of noting it")
    from spacecraft_fdi.progress import add_quiet_option

    add_quiet_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the report; print where it is and which sections are unavailable (progress on
    stderr: which section, and in the fault cases which case)."""
    from spacecraft_fdi import progress

    with progress.using(progress.from_args(args)):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    import json

    from spacecraft_fdi.errors import ReportError
    from spacecraft_fdi.report import build_report

    check_output_dir(args.out, "--out")
    cases = None
    if args.cases is not None:
        cases = [] if args.cases.strip().lower() in ("", "none") else \
            [c.strip() for c in args.cases.split(",") if c.strip()]
    t0 = time.perf_counter()
    try:
        path = build_report(args.model, out_dir=args.out, cases=cases, duration=args.duration,
                            seed=args.seed, full_graph=not args.no_full_graph,
                            strict=args.strict, workers=args.workers,
                            campaign=args.campaign)
        data = json.loads((path.parent / "report.json").read_text(encoding="utf-8"))
    except OSError as exc:
        where = exc.filename if exc.filename is not None else args.out
        raise ReportError(f"{where}: cannot write the report: {exc.strerror or exc}") from None
    print(f"report written to {path} (and {path.with_suffix('.html').name}, report.json, "
          f"{len(data['figures'])} figures) in {time.perf_counter() - t0:.1f} s")
    for section, reason in data["unavailable"].items():
        print(f"spacecraft-fdi report: warning: section '{section}' unavailable: {reason}",
              file=sys.stderr)
    for part, reason in data.get("partial", {}).items():
        print(f"spacecraft-fdi report: warning: {part} left out: {reason}", file=sys.stderr)
    return 0
