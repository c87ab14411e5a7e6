# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi campaign``: run a Monte Carlo campaign file on dask.distributed.

Example:
    spacecraft-fdi campaign smoke --out /tmp/smoke --workers 2
    spacecraft-fdi campaign config/campaigns/standard.yaml --out camp/ --resume
    spacecraft-fdi campaign my.yaml --out camp/ --scheduler tcp://10.0.0.5:8786
    spacecraft-fdi campaign skewed_gyros --out camp/   # a model campaign (model-driven sim)
"""

from __future__ import annotations

import argparse
import sys

from spacecraft_fdi.cli._io import check_output_dir
from spacecraft_fdi.cli._types import MAX_WORKERS, int_in

# Defaults of spacecraft_fdi.campaign.spec / .engine, repeated here so that registering the
# subcommand imports neither numpy nor dask (test_campaign_spec checks that they agree).
MAX_RUNS = 100_000
"""Default ``--max-total-runs``."""

MAX_HOURS = 10_000.0
"""Default ``--max-total-hours``, h."""

MAX_DURATION_S = 5.0e4
"""Default ``--max-duration``, s."""

RETRIES = 2
"""Default ``--retries``."""

RUN_TIMEOUT_S = 3600.0
"""Default ``--run-timeout``, s."""

NO_WORKER_TIMEOUT_S = 60.0
"""Default ``--no-worker-timeout``, s."""

CONNECT_TIMEOUT_S = 20.0
"""Default ``--connect-timeout``, s."""
BATCH_S = 3600.0
"""Default ``--batch-seconds``, s."""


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
                   help="campaign file, or a packaged name (smoke, standard, flight, "
                   "skewed_gyros, thermal_loop)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--workers", type=int_in(0, MAX_WORKERS, unit="processes"), default=None,
                   metavar="N",
                   help="local worker processes (default: the number of cores; 0 = serial, "
                   "in this process)")
    p.add_argument("--serial", action="store_true", help="same as --workers 0")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="submit to an existing dask scheduler (tcp://host:8786) instead of "
                   "starting a LocalCluster (docs/campaigns.md, 'A campaign across machines')")
    p.add_argument("--connect-timeout", type=float, default=CONNECT_TIMEOUT_S, metavar="S",
                   help=f"give up reaching the --scheduler after S seconds with a one-line "
                   f"error (default {CONNECT_TIMEOUT_S:g} s)")
    p.add_argument("--resume", action="store_true",
                   help="continue a campaign in DIR: skip the runs already recorded")
    p.add_argument("--max-runs", type=int_in(0, 10**9, unit="runs"), default=None, metavar="K",
                   help="execute at most K pending runs, then write the (partial) tables")
    from spacecraft_fdi.progress import add_quiet_option

    add_quiet_option(p, "--no-progress")   # --no-progress: the older name, kept
    p.add_argument("--no-figures", action="store_true", help="skip figures/*.png")
    p.add_argument("--dry-run", action="store_true",
                   help="validate the file, print the run count and exit")
    p.add_argument("--max-total-runs", type=int, default=MAX_RUNS, metavar="N",
                   help=f"refuse at load a campaign of more than N runs (default {MAX_RUNS})")
    p.add_argument("--max-total-hours", type=float, default=MAX_HOURS, metavar="H",
                   help=f"refuse at load a campaign simulating more than H hours in all "
                   f"(default {MAX_HOURS:g})")
    p.add_argument("--max-duration", type=float, default=MAX_DURATION_S, metavar="S",
                   help=f"refuse at load a run longer than S seconds (default "
                   f"{MAX_DURATION_S:g} s, about 14 h: a worker holds a run in memory, "
                   "~0.37 GB per 10^4 s)")
    p.add_argument("--retries", type=int, default=RETRIES, metavar="K",
                   help=f"re-run a run lost to the infrastructure (worker killed or lost, "
                   f"--run-timeout) up to K times (default {RETRIES}); then it is recorded as "
                   "an infrastructure failure, which --resume runs again")
    p.add_argument("--run-timeout", type=float, default=RUN_TIMEOUT_S, metavar="S",
                   help=f"a run taking longer than S seconds of wall time is stopped and "
                   f"counted as an infrastructure failure (default {RUN_TIMEOUT_S:g} s; 0 = "
                   "none)")
    p.add_argument("--no-worker-timeout", type=float, default=NO_WORKER_TIMEOUT_S,
                   metavar="S", help=f"stop with an error when the cluster has had no worker "
                   f"for S seconds (default {NO_WORKER_TIMEOUT_S:g} s); the finished records "
                   "are kept (--resume)")
    p.add_argument("--batch-seconds", type=float, default=BATCH_S, metavar="S",
                   help=f"pack consecutive runs into one task up to S simulated seconds "
                   f"(default {BATCH_S:g}; 0 = one run per task): a worker does not wait for "
                   "the client between two short runs; the records do not depend on it")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate, run (or resume), print the outcome and the goals."""
    from spacecraft_fdi.campaign.spec import CampaignLimits, describe, load_campaign
    from spacecraft_fdi.errors import CampaignError

    check_output_dir(args.out, "--out")
    limits = CampaignLimits(max_runs=args.max_total_runs, max_hours=args.max_total_hours,
                            max_duration_s=args.max_duration)
    campaign = load_campaign(args.campaign, limits=limits)
    print(describe(campaign))
    if args.dry_run:
        return 0
    if args.serial and args.workers not in (None, 0):
        raise CampaignError(f"campaign: --serial contradicts --workers {args.workers}")
    if args.scheduler and (args.serial or args.workers is not None):
        raise CampaignError("campaign: --scheduler uses the cluster's workers; drop "
                            "--workers/--serial")
    from spacecraft_fdi import progress
    from spacecraft_fdi.campaign.engine import run_campaign

    workers = 0 if args.serial else args.workers
    outcome = run_campaign(campaign, args.out, workers=workers, scheduler=args.scheduler,
                           resume=args.resume, max_runs=args.max_runs,
                           progress=progress.from_args(args),
                           figures=not args.no_figures, retries=args.retries,
                           run_timeout_s=args.run_timeout or None,
                           no_worker_timeout_s=args.no_worker_timeout,
                           batch_s=args.batch_seconds, connect_timeout_s=args.connect_timeout)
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
    if outcome.infrastructure:
        print(f"spacecraft-fdi campaign: warning: {outcome.infrastructure} runs lost to the "
              f"infrastructure after {args.retries} retries (column 'failure' = "
              "'infrastructure'): run the same command with --resume to run them again",
              file=sys.stderr)
    return 0
