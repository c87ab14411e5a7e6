# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi campaign``: run a Monte Carlo campaign file on dask.distributed.

Example:
    spacecraft-fdi campaign smoke --out /tmp/smoke --workers 2
    spacecraft-fdi campaign config/campaigns/standard.yaml --out camp/ --resume
    spacecraft-fdi campaign my.yaml --out camp/ --scheduler tcp://10.0.0.5:8786
"""

from __future__ import annotations

import argparse
import sys

from spacecraft_fdi.cli._io import check_output_dir
from spacecraft_fdi.cli._types import MAX_WORKERS, int_in


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``campaign`` subcommand."""
    p = subparsers.add_parser(
        "campaign",
        help="run a Monte Carlo campaign (many simulated runs, several FDI configurations)",
        description="Simulate every run of a campaign file in memory, replay it under each FDI "
        "configuration, and stream one record per run and configuration into DIR "
        "(records.jsonl as they finish; runs.parquet, summary.json and figures/*.png at the "
        "end). Runs on a dask LocalCluster (processes) or an existing scheduler. Format and "
        "outputs: docs/campaigns.md.",
    )
    p.add_argument("campaign", metavar="FILE.yaml",
                   help="campaign file, or a packaged name (smoke, standard)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--workers", type=int_in(0, MAX_WORKERS, unit="processes"), default=None,
                   metavar="N",
                   help="local worker processes (default: the number of cores; 0 = serial, "
                   "in this process)")
    p.add_argument("--serial", action="store_true", help="same as --workers 0")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="submit to an existing dask scheduler (tcp://host:8786) instead of "
                   "starting a LocalCluster")
    p.add_argument("--resume", action="store_true",
                   help="continue a campaign in DIR: skip the runs already recorded")
    p.add_argument("--max-runs", type=int_in(0, 10**9, unit="runs"), default=None, metavar="K",
                   help="execute at most K pending runs, then write the (partial) tables")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="skip figures/*.png")
    p.add_argument("--dry-run", action="store_true",
                   help="validate the file, print the run count and exit")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate, run (or resume), print the outcome and the goals."""
    from spacecraft_fdi.campaign.spec import describe, load_campaign
    from spacecraft_fdi.errors import CampaignError

    check_output_dir(args.out, "--out")
    campaign = load_campaign(args.campaign)
    print(describe(campaign))
    if args.dry_run:
        return 0
    if args.serial and args.workers not in (None, 0):
        raise CampaignError(f"campaign: --serial contradicts --workers {args.workers}")
    if args.scheduler and (args.serial or args.workers is not None):
        raise CampaignError("campaign: --scheduler uses the cluster's workers; drop "
                            "--workers/--serial")
    from spacecraft_fdi.campaign.engine import run_campaign

    workers = 0 if args.serial else args.workers
    outcome = run_campaign(campaign, args.out, workers=workers, scheduler=args.scheduler,
                           resume=args.resume, max_runs=args.max_runs,
                           progress=False if args.no_progress else None,
                           figures=not args.no_figures)
    print(f"ran {outcome.ran} runs in {outcome.wall_s:.1f} s ({outcome.skipped} already "
          f"recorded, {outcome.remaining} remaining, {outcome.failed} failed records); "
          f"wrote {outcome.out_dir}/runs.parquet, summary.json"
          + ("" if args.no_figures else ", figures/"))
    import json

    summary = json.loads((outcome.out_dir / "summary.json").read_text(encoding="utf-8"))
    for name, s in summary["configurations"].items():
        g = s["medium_and_large"]
        fa = s["nominal"]
        det = g["detection"]["p"]
        iso = g["correct_isolation"]["p"]
        print(f"  {name}: detection {'-' if det is None else f'{det:.1%}'}, correct isolation "
              f"{'-' if iso is None else f'{iso:.1%}'} (medium+large, {g['detection']['n']} "
              f"runs); false alarms {fa['false_alarms']} in {fa['hours']:.1f} nominal h"
              + (f" (95 % upper bound {fa['upper95_per_h']:.3g}/h)"
                 if fa["upper95_per_h"] is not None else ""))
    if outcome.failed:
        print(f"spacecraft-fdi campaign: warning: {outcome.failed} records hold an error "
              "(column 'error' of runs.parquet)", file=sys.stderr)
    return 0
