# SPDX-License-Identifier: Apache-2.0
"""Benchmark: offline replay throughput (streaming FdiCore and batch), and the diagnosis table.

For a 2000 s packaged case at 10 Hz (4 streams, 80 000 samples, 20 000 ticks): write the MCAP
with the simulator, then time reading it (MCAP + CDR decoding + msg -> sample, fast and
generic), the streaming engine (``FdiCore.ingest`` per sample, the node's code path) and the
batch engine (whole-recording ``lfilter``). Reports samples/s and x real time. Goal (issue 6):
a 2000 s case at 10 Hz replays in <= 2 s.

Also runs every packaged case with the paper's 8 ARRs and with the gyro-separating set
(``config/selection_gyro_separating.yaml``) and tabulates fired residuals, candidates,
detection delay and the fault-to-noise ratio (peak |r| after onset / threshold; and / robust
nominal sigma) of each residual the fault should move. Writes its section of RESULTS.md.

Run: ``python bench/bench_replay.py [--no-write]``
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
from results import RESULTS, write_section

from spacecraft_fdi.bag.samples import read_bag_checked, read_bag_samples
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.batch import run_batch
from spacecraft_fdi.fdi.calibration import simulate_streams
from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs
from spacecraft_fdi.fdi.replay import replay_samples, summarize
from spacecraft_fdi.resources import config_path

HEADING = "## bench/bench_replay.py: replay throughput and diagnosis"
CASES = ("case1", "case2", "case3", "case4", "case5")


def _throughput(lines: list[str]) -> None:
    from spacecraft_fdi.ros.simbag import write_sim_bag
    from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config

    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "case3.mcap"
        t0 = time.perf_counter()
        write_sim_bag(bag, Simulator(load_sim_config(), load_scenario("case3")))
        t_sim = time.perf_counter() - t0
        t_read = t_generic = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            data = read_bag_samples(bag)
            t_read = min(t_read, time.perf_counter() - t0)
            t0 = time.perf_counter()
            read_bag_samples(bag, fast=False)
            t_generic = min(t_generic, time.perf_counter() - t0)
        # integrity checks: interleaved, CPU time (robust to other load), best of 7
        t_nocrc = t_crc = t_checked = float("inf")
        for _ in range(7):
            t0 = time.process_time()
            read_bag_samples(bag, crc_check=False)
            t_nocrc = min(t_nocrc, time.process_time() - t0)
            t0 = time.process_time()
            read_bag_samples(bag)
            t_crc = min(t_crc, time.process_time() - t0)
            t0 = time.process_time()
            read_bag_checked(bag)
            t_checked = min(t_checked, time.process_time() - t0)
    n = len(data.samples)
    duration = max(s[1] for s in data.samples) - min(s[1] for s in data.samples)
    lines.append(f"Bag: packaged case3, {duration:.0f} s at 10 Hz, {n} sensor samples (+ truth); "
                 f"simulated and written in {t_sim:.2f} s; read + converted in {t_read:.2f} s "
                 f"({n / t_read:,.0f} samples/s; best of 3: sensor topics and /truth/faults "
                 f"only, fast chunk reader, fast CDR decoders); every message through rclpy "
                 f"`deserialize_message` + `msg_to_sample` (`fast=False`): {t_generic:.2f} s "
                 f"({n / t_generic:,.0f} samples/s). Integrity (CPU s, best of 7, "
                 f"interleaved): read without CRC checks {t_nocrc:.3f}, with chunk CRCs "
                 f"(the default) {t_crc:.3f} ({_pct(t_crc, t_nocrc)}), `read_bag_checked` "
                 f"as `replay` reads (CRCs + the bag report: gaps, stamps, log times, "
                 f"malformed messages) {t_checked:.3f} ({_pct(t_checked, t_nocrc)}).")
    lines.append("")
    lines.append("| ARR set | engine | residuals | run s | samples/s | x real time | "
                 "read + run s |")
    lines.append("|---|---|---:|---:|---:|---:|---:|")
    totals: list[tuple[str, float]] = []
    for name, arrs in (("paper", resolve_arrs("paper")),
                       ("default selection", resolve_arrs(config_path("selection.yaml"))),
                       ("gyro-separating", resolve_arrs(
                           config_path("selection_gyro_separating.yaml")))):
        cfg = FdiConfig.default(arrs=arrs)
        build_pipeline(cfg)  # warm the generation cache: time the run, not sympy
        for engine in ("stream", "batch"):
            best = float("inf")
            for _ in range(3):
                t0 = time.perf_counter()
                replay_samples(data, config=cfg, engine=engine, keep_outputs=False)
                best = min(best, time.perf_counter() - t0)
            totals.append((f"{name} {engine}", t_read + best))
            lines.append(f"| {name} | {engine} | {len(arrs)} | {best:.2f} | {n / best:,.0f} | "
                         f"{duration / best:,.0f} | {t_read + best:.2f} |")
            print(lines[-1], flush=True)
    lines.append("")
    over = [k for k, t in totals if t > 2.0]
    lines.append("`run` includes building FdiCore (sympy generation cached, lambdify and filter "
                 "design ~0.2 s). Goal <= 2 s for the 2000 s case (read + run): "
                 + ("met by every row." if not over else
                    f"met by {len(totals) - len(over)} of {len(totals)} rows (over: "
                    f"{', '.join(over)}).")
                 + " The `spacecraft-fdi replay` command adds process start and imports; "
                 "the residual cache spares it the sympy generation (bench_startup.py's "
                 "section has its end-to-end time, issue 15's goal <= 2 s).")


def _pct(t: float, ref: float) -> str:
    return f"{100 * (t / ref - 1):+.1f} %"


def _diagnosis(lines: list[str]) -> None:
    sets = {"paper": resolve_arrs("paper"),
            "gyro-separating": resolve_arrs(config_path("selection_gyro_separating.yaml"))}
    pipes = {k: build_pipeline(FdiConfig.default(arrs=v)) for k, v in sets.items()}
    sigma = {}
    for k, p in pipes.items():
        thr = p.threshold_file
        sigma[k] = [next(e.nominal_sigma for e in thr.entries
                         if frozenset(e.equations) == frozenset(a.equations)) for a in p.arrs]
    lines.append("")
    lines.append("Diagnosis of the packaged scenarios (in-process simulation, batch engine = "
                 "same numbers as streaming). Delay = first alarm - fault onset. FNR = peak "
                 "|r| after onset / threshold (x: / nominal robust sigma), for each residual "
                 "whose signature holds the injected fault.")
    lines.append("")
    lines.append("| case | ARR set | fired | candidates | delay s | alarms (s after onset) | "
                 "FNR of the fault's residuals |")
    lines.append("|---|---|---|---|---:|---|---|")
    fault_of = {"case1": "f_phi", "case2": "f_theta", "case3": "f1", "case4": "f3",
                "case5": "f_w1"}
    for case in CASES:
        streams, onset = simulate_streams(case)
        for k, p in pipes.items():
            outs = run_batch(p, streams)
            s = summarize(outs, residual_ids=p.residual_ids, start_s=0.0,
                          end_s=outs[-1].stamp_s, fault_onset_s=onset)
            t = np.array([o.stamp_s for o in outs])
            r = np.array([o.residuals for o in outs], dtype=float)
            post = np.nanmax(np.abs(r[t >= onset]), axis=0)
            f = fault_of[case]
            fnr = [f"{rid} {post[i] / p.thresholds[i]:.3g} ({post[i] / sigma[k][i]:.3g}σ)"
                   for i, rid in enumerate(p.residual_ids) if f in p.signature[rid]]
            first = {}
            for a in s["alarms"]:
                first.setdefault(a["residual"], round(a["time"] - onset, 1))
            cands = " ".join("[" + ", ".join(g) + "]" for g in s["candidates"]) or "-"
            lines.append(f"| {case} | {k} | {' '.join(s['fired']) or '-'} | {cands} | "
                         f"{s['detection_delay']} | "
                         f"{', '.join(f'{a} {v}' for a, v in first.items())} | {'; '.join(fnr)} |")
            print(lines[-1], flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = parser.parse_args()
    lines = [HEADING, "",
             f"`python bench/bench_replay.py` (Python {platform.python_version()}, 2 shared "
             "cores). Packaged thresholds (config/thresholds.yaml: nominal seeds 101-105, "
             "margin 1.5), SVF 0.1 Hz, leak 1000 s, persistence 3 on / 10 off.", ""]
    _throughput(lines)
    _diagnosis(lines)
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")



if __name__ == "__main__":
    main()
