"""``spacecraft-fdi replay``: run the FDI core over a recorded MCAP bag, print a summary."""

from __future__ import annotations

import argparse
import sys
import time

from spacecraft_fdi.cli._io import write_json
from spacecraft_fdi.cli._options import add_core_options, config_from_args


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``replay`` subcommand."""
    p = subparsers.add_parser(
        "replay",
        help="replay a recorded MCAP bag through the FDI core",
        description="Feed a rosbag2 MCAP (ours, ros2 bag record or rosbags; topics /gyro "
        "/uv_sensor /wheels /torque_cmd) through the same FdiCore as fdi_node, as fast as it "
        "can, and print what fired and the isolation. --json writes the summary (keys: "
        "duration, first_alarm_time, fired, alarms, candidates, detection_delay when the bag "
        "has /truth/faults).",
    )
    p.add_argument("bag", metavar="BAG.mcap", help="bag file or rosbag2 directory")
    add_core_options(p)
    p.add_argument("--engine", choices=("stream", "batch"), default="stream",
                   help="stream: FdiCore sample by sample (the node's code path, default); "
                   "batch: whole-recording filters (same numbers, faster)")
    p.add_argument("--json", default=None, metavar="SUMMARY",
                   help="write the summary JSON here (- for stdout)")
    p.add_argument("--out", default=None, metavar="RESULTS.mcap",
                   help="write residuals, flags, isolation and diagnostics on the node's topics")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Replay and print the summary."""
    from spacecraft_fdi.bag.samples import read_bag_samples
    from spacecraft_fdi.fdi.replay import replay_samples

    config = config_from_args(args)
    t0 = time.perf_counter()
    data = read_bag_samples(args.bag)
    t_read = time.perf_counter() - t0
    writer = None
    callback = None
    if args.out:
        from spacecraft_fdi.ros.results import ResultsWriter

        writer = ResultsWriter.for_config(args.out, config)
        callback = writer.write
    try:
        t1 = time.perf_counter()
        result = replay_samples(data, config=config, engine=args.engine, callback=callback,
                                keep_outputs=False)
        t_run = time.perf_counter() - t1
    finally:
        if writer is not None:
            writer.close()
    s = result.summary
    s["timing"] = {"read_s": round(t_read, 3), "run_s": round(t_run, 3)}
    if args.json:  # "-": JSON alone on stdout, the readable summary on stderr
        write_json(args.json, s)
    out = sys.stderr if args.json == "-" else sys.stdout
    out.write(f"replayed {args.bag}: {s['duration']:.1f} s, {s['ticks']} ticks, "
              f"{len(data.samples)} samples (read {t_read:.2f} s, run {t_run:.2f} s)\n")
    out.write(f"residuals: {' '.join(s['arrs'])}\n")
    if s["fired"]:
        out.write(f"first alarm: {s['first_alarm_time']:.1f} s; fired: {' '.join(s['fired'])}\n")
        cands = "  ".join("[" + ", ".join(g) + "]" for g in s["candidates"]) or "(none)"
        out.write(f"candidates: {cands}\n")
    else:
        out.write("no alarm\n")
    if "detection_delay" in s:
        d = s["detection_delay"]
        out.write(f"fault onset {s['fault_onset']:.1f} s; detection delay "
                  f"{'-' if d is None else f'{d:.1f} s'}\n")
    if args.out:
        out.write(f"wrote {args.out}\n")
    return 0
