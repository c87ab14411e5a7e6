# SPDX-License-Identifier: Apache-2.0
"""Simulator benchmark: a 2000 s scenario simulated, and simulated + written to MCAP.

Runs ``simulate()`` (arrays only) and ``write_sim_bag()`` (what ``spacecraft-fdi simulate``
does: every published and truth message, CDR, zstd chunks; fast CDR encoders, and for
comparison ``fast=False``: rclpy serialisation) for the packaged case3 scenario,
best of N runs, and writes its section of ``bench/RESULTS.md`` (other sections are kept).
Goal (issue 5): a 2000 s scenario simulated and written in a few seconds.

Usage: ``python bench/bench_sim.py [--repeat N] [--no-write]``
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from results import RESULTS, write_section

from spacecraft_fdi.ros.simbag import write_sim_bag
from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config, simulate

HEADING = "## bench/bench_sim.py: simulator and MCAP writing"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--scenario", default="case3")
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = parser.parse_args()
    os.environ.setdefault("AMENT_PREFIX_PATH", os.environ.get("VIRTUAL_ENV", ""))
    cfg, sc = load_sim_config(), load_scenario(args.scenario)
    sim_times, bag_times, truthless, generic = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.mcap"
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            result = simulate(cfg, sc)
            sim_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            counts = write_sim_bag(out, Simulator(cfg, sc))
            bag_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            write_sim_bag(out, Simulator(cfg, sc), fast=False)
            generic.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            counts_nt = write_sim_bag(out, Simulator(cfg, sc, truth=False))
            truthless.append(time.perf_counter() - t0)
        size = out.stat().st_size
        write_sim_bag(out, Simulator(cfg, sc))
        size_truth = out.stat().st_size
    n_msgs, n_nt = sum(counts.values()), sum(counts_nt.values())
    samples = sum(len(s) for s in result.streams.values())
    load = os.getloadavg()[0]
    lines = [
        HEADING, "",
        f"Scenario {sc.name}, {sc.duration:g} s simulated, sensors and control at 10 Hz, RK4 step "
        f"{cfg.integration_step} s; best (median) of {args.repeat} runs; Python "
        f"{platform.python_version()}; 1-min load average at the end {load:.1f} (2 cores shared "
        f"with other jobs: figures rise with load). Goal: a few seconds.",
        "",
        "| what | messages | file | best s | median s | x real time (best) |",
        "|---|---:|---:|---:|---:|---:|",
        f"| simulate() to arrays | {samples} samples | - | {min(sim_times):.2f} | "
        f"{statistics.median(sim_times):.2f} | {sc.duration / min(sim_times):.0f} |",
        f"| simulate + write MCAP, with /truth/* | {n_msgs} | {size_truth / 1e6:.1f} MB | "
        f"{min(bag_times):.2f} | {statistics.median(bag_times):.2f} | "
        f"{sc.duration / min(bag_times):.0f} |",
        f"| simulate + write MCAP, sensor topics only | {n_nt} | {size / 1e6:.1f} MB | "
        f"{min(truthless):.2f} | {statistics.median(truthless):.2f} | "
        f"{sc.duration / min(truthless):.0f} |",
        f"| same with /truth/*, rclpy serialize_message (`fast=False`, the old path) | "
        f"{n_msgs} | - | {min(generic):.2f} | {statistics.median(generic):.2f} | "
        f"{sc.duration / min(generic):.0f} |",
        "",
        "Messages are encoded by `spacecraft_fdi.bag.cdr` (precompiled struct layouts of the "
        "messages `sample_to_msg`/`truth_to_msg` build; byte-identical to the trimmed rclpy "
        "serialisation except zero instead of uninitialised padding, "
        "test/bag/test_bag_fastpath.py); /truth/faults still goes through rclpy.",
        "",
    ]
    section = "\n".join(lines)
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")



if __name__ == "__main__":
    main()
