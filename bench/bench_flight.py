# SPDX-License-Identifier: Apache-2.0
"""Flight-grade diagnosis goals (issue 11), measured on the packaged configuration.

Each run: simulate in memory, run the batch engine (same outputs as the streaming core), read
the summary. Figures: detection delay of slow drifts and small biases per gyro, frozen and
noisy channels per sensor, concurrent pairs (true pair among the diagnoses), fault-size
estimates against the injected sizes, and nominal false alarms (residual tests and monitors).

    .venv/bin/python bench/bench_flight.py [--seeds N] [--nominal N]

The Monte Carlo campaign (bench/bench_campaign.py, config/campaigns/standard.yaml) gives the
same figures over many more runs; this script is the quick, reproducible check of each goal.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from results import write_section

from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.batch import run_batch
from spacecraft_fdi.fdi.pipeline import build_pipeline
from spacecraft_fdi.fdi.replay import summarize
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.scenario import load_scenario, scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate

SIGMA_G = 1.0e-7 * math.sqrt(10.0)
CHANNEL = {"gyro1": "g1", "gyro2": "g2", "gyro3": "g3", "uv_x": "phi_u", "uv_y": "theta_u",
           "wheel1": "varpi1", "wheel2": "varpi2", "wheel3": "varpi3"}
NOISE = {"gyro": SIGMA_G, "uv": 1.75e-4, "wheel": 2.0e-3}


def run(pipe, faults, *, duration, seed):
    return run_all([pipe], faults, duration=duration, seed=seed)[0]


def run_all(pipes, faults, *, duration, seed):
    """Simulate once, replay under each pipeline: one summary per pipeline."""
    sc = scenario_from_dict({"duration": duration, "seed": seed, "faults": faults})
    res = simulate(load_sim_config(), sc, truth=False)
    streams = {s: (d.stamps_ns, d.values) for s, d in res.streams.items()}
    onset = min((f["start"] for f in faults), default=None)
    return [summarize(run_batch(p, streams), residual_ids=p.residual_ids, start_s=0.0,
                      end_s=duration, fault_onset_s=onset) for p in pipes]


def stats(values):
    got = [v for v in values if v is not None]
    if not got:
        return "-", "-", f"0/{len(values)}"
    return (f"{statistics.median(got):.1f}", f"{max(got):.1f}", f"{len(got)}/{len(values)}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--nominal", type=int, default=10, help="nominal 2000 s runs")
    args = ap.parse_args()
    t0 = time.perf_counter()
    pipe = build_pipeline(FdiConfig.default())
    # baseline, measured in the same run: the threshold + persistence test alone (no
    # sequential tests, no channel monitors), what the online side had before issue 11
    base = build_pipeline(FdiConfig.default(sequential_tests=False, monitors=False,
                                            adaptive_thresholds=False))
    seeds = list(range(201, 201 + args.seeds))
    rows = []
    # 1. slow faults
    for kind, mag, goal, dur in (("drift", 1.0e-8, 400.0, 700.0), ("bias", 2.0e-6, 300.0, 600.0)):
        for g in ("gyro1", "gyro2", "gyro3"):
            delays, bdelays = [], []
            for sd in seeds:
                s, b = run_all([pipe, base], [{"target": g, "type": kind, "start": 200.0,
                                               "magnitude": mag}], duration=dur, seed=sd)
                d = s.get("detection_delay")
                delays.append(d if d is not None and d >= 0 else None)
                bd = b.get("detection_delay")
                bdelays.append(bd if bd is not None and bd >= 0 else None)
            med, mx, n = stats(delays)
            bmed, _bmx, bn = stats(bdelays)
            rows.append(f"| {g} {kind} {mag:g} rad/s{'/s' if kind == 'drift' else ''} | "
                        f"{n} | {med} | {mx} | {bn} ({bmed}) | <= {goal:g} s |")
    # 2. monitors
    mon_rows = []
    for comp, sig in CHANNEL.items():
        for kind in ("stuck", "noise"):
            delays = []
            named_before = 0
            unit = "gyro" if sig.startswith("g") else ("uv" if "_u" in sig else "wheel")
            for sd in seeds:
                f = {"target": comp, "type": kind, "start": 300.0}
                if kind == "noise":
                    f["magnitude"] = math.sqrt(24.0) * NOISE[unit]
                s, b = run_all([pipe, base], [f], duration=400.0, seed=sd)
                hits = [a["time"] - 300.0 for a in s["monitor_alarms"] if a["signal"] == sig]
                # the unit is named by its fault or its sensor hypothesis (f_w1.sensor)
                ok = bool(hits) and s["diagnoses"] and CHANNEL_FAULT[comp] in \
                    {f.split(".", 1)[0] for f in s["diagnoses"][0]["faults"]}
                delays.append(hits[0] if ok else None)
                named_before += bool(b["candidates"]) and CHANNEL_FAULT[comp] in \
                    {f.split(".", 1)[0] for g in b["candidates"] for f in g}
            med, mx, n = stats(delays)
            goal = "<= 10 s" if kind == "stuck" else "<= 60 s"
            mon_rows.append(f"| {comp} {'frozen' if kind == 'stuck' else 'noise x5'} | {n} | "
                            f"{med} | {mx} | {named_before}/{len(seeds)} | {goal} |")
    # 3. concurrent pairs
    pairs = [("uv_x", "bias", 0.002, "wheel1", "friction", 0.002),
             ("gyro2", "bias", 2e-5, "wheel3", "friction", -0.003),
             ("uv_y", "bias", 0.003, "wheel2", "friction", 0.002),
             ("gyro1", "stuck", None, "wheel2", "friction", 0.003)]
    pair_rows = []
    for a, ta, ma, b, tb, mb in pairs:
        hit = 0
        for sd in seeds:
            fa = {"target": a, "type": ta, "start": 300.0}
            if ma is not None:
                fa["magnitude"] = ma
            fb = {"target": b, "type": tb, "start": 306.0, "magnitude": mb}
            s = run(pipe, [fa, fb], duration=600.0, seed=sd)
            want = {CHANNEL_FAULT[a], CHANNEL_FAULT[b]}
            hit += any(set(d["faults"]) == want for d in s["diagnoses"])
        pair_rows.append(f"| {a} {ta} + {b} {tb} (6 s apart) | {hit}/{len(seeds)} |")
    # 4. estimates
    est_rows = []
    for comp, kind, mag in (("gyro1", "bias", 2e-5), ("gyro2", "bias", 2e-5),
                            ("gyro1", "drift", 1e-7), ("gyro2", "drift", 1e-7),
                            ("wheel1", "friction", 0.002), ("wheel3", "friction", -0.003),
                            ("uv_y", "bias", 0.003), ("uv_x", "bias", 0.002)):
        errs = []
        for sd in seeds:
            s = run(pipe, [{"target": comp, "type": kind, "start": 200.0, "magnitude": mag}],
                    duration=700.0, seed=sd)
            e = s["estimates"].get(CHANNEL_FAULT[comp])
            errs.append(None if e is None else 100.0 * abs(e["value"] - mag) / abs(mag))
        got = [x for x in errs if x is not None]
        est_rows.append(f"| {comp} {kind} {mag:g} | {len(got)}/{len(errs)} | "
                        f"{statistics.median(got):.1f} | {max(got):.1f} |" if got else
                        f"| {comp} {kind} {mag:g} | 0/{len(errs)} | - | - |")
    case_rows = []
    for case in ("case1", "case2", "case3", "case4", "case5"):
        sc = load_scenario(case)
        res = simulate(load_sim_config(), sc, truth=False)
        outs = run_batch(pipe, {s: (d.stamps_ns, d.values) for s, d in res.streams.items()})
        s = summarize(outs, residual_ids=pipe.residual_ids, start_s=0.0, end_s=sc.duration,
                      fault_onset_s=sc.faults[0].start)
        best = s["diagnoses"][0]["faults"] if s["diagnoses"] else []
        est = "; ".join(f"{f}: {e['shape']} {e['value']:.3g} ± {e['sigma']:.2g}"
                        for f, e in s["estimates"].items())
        case_rows.append(f"| {case} ({sc.faults[0].target} {sc.faults[0].type} "
                         f"{sc.faults[0].magnitude if sc.faults[0].magnitude is not None else ''}"
                         f") | {' '.join(s['fired'])} | {s['candidates']} | {best} | {est} |")
    # 5. nominal
    fa = mon = 0
    hours = 0.0
    for sd in range(301, 301 + args.nominal):
        s = run(pipe, [], duration=2000.0, seed=sd)
        fa += bool(s["fired"])
        mon += bool(s["monitor_alarms"])
        hours += 2000.0 / 3600.0
    wall = time.perf_counter() - t0
    section = "\n".join([
        "## bench/bench_flight.py: flight-grade diagnosis goals",
        "",
        f"`python bench/bench_flight.py --seeds {args.seeds} --nominal {args.nominal}` (packaged "
        "configuration: paper's 8 ARRs, config/thresholds.yaml with sequential and monitor "
        f"calibration, the interface's ranges; batch engine; seeds {seeds[0]}..{seeds[-1]}; "
        f"wall {wall:.0f} s on the shared 2-core machine). Baseline, same runs: the threshold "
        "+ persistence test alone (`sequential_tests`, `monitors`, `adaptive_thresholds` off), "
        "the online detection before the flight-grade work.",
        "",
        "### Slow faults (onset 200 s): detection delay",
        "",
        "| fault | detected | median s | max s | baseline: detected (median s) | goal |",
        "|---|---:|---:|---:|---:|---|",
        *rows,
        "",
        "### Signal-level monitors (onset 300 s): delay of the monitor alarm, with the unit "
        "first in the best diagnosis",
        "",
        "| fault | named | median s | max s | baseline: unit among candidates | goal |",
        "|---|---:|---:|---:|---:|---|",
        *mon_rows,
        "",
        "### Concurrent faults: true pair among the diagnoses",
        "",
        "| faults | runs |",
        "|---|---:|",
        *pair_rows,
        "",
        "### Fault-size estimates (onset 200 s, 700 s runs): error against the injected size",
        "",
        "| fault | estimated | median % | max % |",
        "|---|---:|---:|---:|",
        *est_rows,
        "",
        "### The paper's five cases (candidates unchanged; diagnoses and estimates added)",
        "",
        "| case | fired | candidates | best diagnosis | estimates |",
        "|---|---|---|---|---|",
        *case_rows,
        "",
        f"Nominal: {args.nominal} runs x 2000 s ({hours:.1f} h of message time): runs with a "
        f"residual alarm {fa}, with a monitor alarm {mon}. Goal 0 (the campaign measures "
        ">= 100 h).",
        "",
    ])
    write_section("## bench/bench_flight.py", section)
    print(section)
    return 0


CHANNEL_FAULT = {"gyro1": "f1", "gyro2": "f2", "gyro3": "f3", "uv_x": "f_phi",
                 "uv_y": "f_theta", "wheel1": "f_w1", "wheel2": "f_w2", "wheel3": "f_w3"}

if __name__ == "__main__":
    raise SystemExit(main())
