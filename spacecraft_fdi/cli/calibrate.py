# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi calibrate``: residual thresholds from nominal recordings."""

from __future__ import annotations

import argparse
import sys

from spacecraft_fdi.cli._io import check_output
from spacecraft_fdi.cli._options import add_core_options, config_from_args
from spacecraft_fdi.cli._types import MAX_SEED, float_in
from spacecraft_fdi.cli.simulate import MAX_DURATION_S


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``calibrate`` subcommand."""
    p = subparsers.add_parser(
        "calibrate",
        help="calibrate residual thresholds from nominal bags",
        description="Run the residuals over nominal recordings (bags, or in-process simulations"
        " with --simulate) and write thresholds = max(margin * max|r|, k_sigma * 1.4826 * "
        "MAD(r)) over the valid ticks (after filter warm-up). Residuals are keyed by their "
        "equation set. See docs/detection.md.",
    )
    p.add_argument("bags", nargs="*", metavar="BAG",
                   help="nominal MCAP bags (files or rosbag2 directories)")
    add_core_options(p, thresholds=False)
    p.add_argument("--simulate", default=None, metavar="SCENARIO",
                   help="also simulate this scenario in-process (e.g. nominal; with --model "
                   "another than the packaged probe: the model-driven simulator, a model "
                   "scenario file or a name in scenarios/NAME/ beside the model)")
    p.add_argument("--seeds", default="101,102,103,104,105", metavar="N,N,...",
                   help="seeds for --simulate (default 101..105)")
    p.add_argument("--duration", type=float_in(0.0, MAX_DURATION_S, low_open=True, unit="s"),
                   default=None, metavar="S",
                   help="duration for --simulate (default: the scenario's)")
    p.add_argument("--margin", type=float_in(1.0, 1000.0), default=1.5,
                   help="multiplier on max |r| (1.5)")
    p.add_argument("--k-sigma", type=float_in(0.0, 1000.0, low_open=True), default=6.0,
                   help="floor in robust standard deviations (6)")
    p.add_argument("--mtbfa-h", type=float_in(0.0, 1.0e9, low_open=True, unit="h"),
                   default=10_000.0, metavar="H",
                   help="sequential tests: target mean time between false alarms per residual "
                   "and test, hours of message time (10000)")
    p.add_argument("--delta", type=float_in(0.0, 1000.0, low_open=True, unit="sigmas"),
                   default=1.0, metavar="SIGMAS",
                   help="sequential tests: minimum change of interest in block sigmas (1)")
    p.add_argument("--block-s", type=float_in(0.0, 1.0e6, low_open=True, unit="s"), default=10.0,
                   metavar="S",
                   help="sequential tests: block length (10 s)")
    p.add_argument("--window-s", type=float_in(0.0, 1.0e7, low_open=True, unit="s"), default=300.0,
                   metavar="S",
                   help="long-horizon window (300 s)")
    p.add_argument("--no-sequential", action="store_true",
                   help="calibrate the threshold test only")
    p.add_argument("--merge", default=None, metavar="FILE",
                   help="keep the entries of this thresholds file for other equation sets")
    p.add_argument("--out", required=True, metavar="FILE", help="thresholds file to write")
    from spacecraft_fdi.cli.replay import add_bag_check_options

    add_bag_check_options(p)
    from spacecraft_fdi.progress import add_quiet_option

    add_quiet_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Calibrate and write the thresholds file (progress per recording on stderr)."""
    from spacecraft_fdi import progress

    with progress.using(progress.from_args(args)):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    from spacecraft_fdi.detection.thresholds import load_thresholds, write_thresholds
    from spacecraft_fdi.errors import ConfigError
    from spacecraft_fdi.fdi.calibration import calibrate_recordings

    if not args.bags and not args.simulate:
        raise ConfigError("calibrate: give nominal bags and/or --simulate SCENARIO")
    # the packaged thresholds files are written by their own paths (docs/detection.md), never
    # through another name of them
    check_output(args.out, "--out", packaged_ok=True)
    config = config_from_args(args, thresholds=False)
    recordings: list[object] = list(args.bags)
    if args.simulate:
        try:
            seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
        except ValueError:
            raise ConfigError(f"calibrate: --seeds must be integers separated by commas, got "
                              f"{args.seeds!r}") from None
        bad = [s for s in seeds if not 0 <= s <= MAX_SEED]
        if bad:
            raise ConfigError(f"calibrate: --seeds must be integers in [0, {MAX_SEED}] (2**63 - "
                              f"1), got {bad[0]}")
        recordings += [("sim", args.simulate, seed, args.duration) for seed in seeds]
    from spacecraft_fdi.cli.replay import read_checked
    from spacecraft_fdi.detection.sequential import SequentialSettings

    settings = None if args.no_sequential else SequentialSettings(
        block_s=args.block_s, window_s=args.window_s, delta=args.delta, mtbfa_h=args.mtbfa_h)
    thr = calibrate_recordings(config, recordings, margin=args.margin, k_sigma=args.k_sigma,
                               load=lambda path: read_checked(args, path, config).samples.arrays(),
                               sequential=settings)
    if args.merge:
        thr = load_thresholds(args.merge).merged(thr)
    try:
        write_thresholds(args.out, thr)
    except OSError as exc:
        raise ConfigError(f"{args.out}: cannot write thresholds: {exc.strerror or exc}") from None
    for e in thr.entries:
        sys.stdout.write(f"{e.id:8s} {{{' '.join(e.equations)}}}: threshold {e.threshold:.4g} "
                         f"(nominal max {e.nominal_max:.4g}, sigma {e.nominal_sigma:.3g}, "
                         f"{e.ticks} ticks)\n")
        q = e.sequential
        if q is None and settings is not None:
            sys.stdout.write(f"{'':8s} sequential: not calibrated (fewer than 20 valid "
                             f"{args.block_s:g} s blocks: give longer recordings)\n")
        if q:
            win = (f", window limit {q['window_limit']:.3g} over {args.window_s:g} s"
                   if q.get("window_limit") is not None else ", no window test")
            sys.stdout.write(f"{'':8s} sequential: block mean {q['block_mean']:.3g} sigma "
                             f"{q['cusum_sigma']:.3g}, CUSUM k {q['cusum_k']:.3g} h "
                             f"{q['cusum_h']:.3g} ({args.mtbfa_h:g} h between false alarms)"
                             f"{win}\n")
    mons = (thr.monitors or {}).get("channels", {})
    sys.stdout.write(f"channel monitors: {', '.join(mons) or 'none (recordings too short)'}\n")
    sys.stdout.write(f"wrote {args.out}\n")
    return 0
