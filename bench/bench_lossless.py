# SPDX-License-Identifier: Apache-2.0
"""Lossless live run: how many samples fdi_node receives (and logs) of what sim_node publishes.

The documented lossless setup (README, docs/ros.md): reliable QoS on the sensor topics at both
ends, logging on, here at ``--rtf`` x real time (default 50) over ``--duration`` s of the
nominal scenario (default 300 s = 3000 samples per stream at 10 Hz), ``qos_depth``
``--depth`` (fdi_node) and ``--sim-depth`` (sim_node), by default the nodes' defaults (10 and
5). Counted per stream: the messages of that topic in the node's MCAP log (every received input
is logged; fdi_node's ``received.<stream>`` counts the same).

``--before DIR`` first runs both nodes from another source tree (``git archive`` of the commit
before the change, unpacked with its ``package.xml``): the "before" figures. Issue 16 measured
2551 of 3000 with logging on.

Usage: ``python bench/bench_lossless.py [--rtf 50] [--duration 300] [--depth 10]
[--sim-depth 5] [--before DIR] [--runs 3] [--no-write]``
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results import write_section

HEADING = "## bench/bench_lossless.py: samples received at x50 with logging on (reliable QoS)"
STREAMS = ("gyro", "uv_sensor", "wheels", "torque_cmd")


def _env(tree: str | None) -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="bench_lossless_log_"))
    env["PYTHONUNBUFFERED"] = "1"
    if tree:
        env["PYTHONPATH"] = tree + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _count_inputs(log: Path) -> dict[str, int]:
    from mcap.reader import make_reader

    with open(log, "rb") as f:
        summary = make_reader(f).get_summary()
    counts = summary.statistics.channel_message_counts
    by_topic = {c.topic: counts.get(cid, 0) for cid, c in summary.channels.items()}
    return {s: by_topic.get(f"/{s}", 0) for s in STREAMS}


def run_once(args: argparse.Namespace, work: Path, k: int,
             tree: str | None) -> dict[str, object]:
    env = _env(tree)
    log = work / f"fdi_log_{k}.mcap"
    node_out = open(work / f"fdi_{k}.log", "wb")
    sim_out = open(work / f"sim_{k}.log", "wb")
    fdi = subprocess.Popen([sys.executable, "-m", "spacecraft_fdi.ros.fdi_node", "--ros-args",
                            "-p", f"log_path:={log}", "-p", "qos_reliability:=reliable",
                            "-p", f"qos_depth:={args.depth}", "-p", "input_timeout_s:=2.0"],
                           env=env, stdout=node_out, stderr=subprocess.STDOUT)
    sim = subprocess.Popen([sys.executable, "-m", "spacecraft_fdi.ros.sim_node", "--ros-args",
                            "-p", "scenario:=nominal", "-p", f"duration:={args.duration}",
                            "-p", f"real_time_factor:={args.rtf}",
                            "-p", "wait_for_subscribers:=1", "-p", "wait_timeout:=120.0",
                            "-p", "publish_truth:=false", "-p", f"qos_depth:={args.sim_depth}",
                            "-p", "qos_reliability:=reliable"],
                           env=env, stdout=sim_out, stderr=subprocess.STDOUT)
    t0 = time.monotonic()
    sim_rc = sim.wait(timeout=args.duration / args.rtf + 180)
    wall = time.monotonic() - t0
    # the node drains its history, then goes STALE (2 s input timeout): give it time
    time.sleep(4.0 + args.duration / args.rtf)   # bench only: no assertion depends on it
    fdi.send_signal(signal.SIGINT)
    fdi_rc = fdi.wait(timeout=120)
    node_out.close()
    sim_out.close()
    text = (work / f"fdi_{k}.log").read_text(errors="replace")
    counts = _count_inputs(log)
    published = round(args.duration * 10)
    return {"counts": counts, "published": published, "sim_rc": sim_rc, "fdi_rc": fdi_rc,
            "wall_s": wall, "tail": text.strip().splitlines()[-1] if text.strip() else ""}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rtf", type=float, default=50.0)
    parser.add_argument("--duration", type=float, default=300.0)
    parser.add_argument("--depth", type=int, default=10, help="fdi_node qos_depth (default: "
                        "the node's default)")
    parser.add_argument("--sim-depth", type=int, default=5, help="sim_node qos_depth (default: "
                        "the node's default)")
    parser.add_argument("--before", default=None, help="also run this source tree first "
                        "(e.g. `git archive` of the commit before the change)")
    parser.add_argument("--before-label", default="before")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench_lossless_"))
    lines = []
    trees = ([(args.before_label, args.before)] if args.before else []) + [("now", None)]
    n = 0
    for label, tree in trees:
        for k in range(args.runs):
            res = run_once(args, work, n, tree)
            n += 1
            counts = res["counts"]
            print(f"{label} run {k}: {counts} of {res['published']} per stream, sim rc "
                  f"{res['sim_rc']}, fdi rc {res['fdi_rc']}, {res['wall_s']:.1f} s wall; "
                  f"{res['tail']}", flush=True)
            lines.append(f"| {label} | {k} | " + " | ".join(str(counts[s]) for s in STREAMS)
                         + f" | {res['published']} | {res['wall_s']:.1f} |")
    print("\n".join(lines))
    if not args.no_write:
        section = "\n".join([
            HEADING, "",
            f"nominal, {args.duration:.0f} s at x{args.rtf:.0f} ({args.duration * 10:.0f} "
            f"samples per stream at 10 Hz), reliable QoS at both ends, qos_depth {args.depth} "
            f"(fdi_node) / {args.sim_depth} (sim_node), logging on (zstd); counts = input "
            "messages in the node's log; wall = sim_node's run time (x50 = 6 s when not "
            "starved). The machine: 2 cores shared with other jobs (load 3-9 during the runs).",
            "",
            "| code | run | gyro | uv_sensor | wheels | torque_cmd | published | wall s |",
            "|---|---|---|---|---|---|---|---|", *lines, ""])
        write_section(HEADING, section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
