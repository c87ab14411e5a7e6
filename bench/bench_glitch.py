# SPDX-License-Identifier: Apache-2.0
"""Benchmark: the robust front end (issue 23, finding 3; ``detection/glitch.py``).

* False rejections: the gate alone over nominal recordings of the probe's simulator (every
  channel of every stream, seeds 101-105 x 2000 s by default): values rejected and samples
  withheld for the median test (the live node's only added latency), per channel.
* Glitch goal: one sample set to a value anywhere in range (near both range limits, mid range,
  and a small one of 0.5 % of the range above the nominal value) on each of the 11 channels, at
  two positions, in a nominal 300 s recording: the longest alarm (a residual in FAULT or a
  monitor alarm) and whether a diagnosis appears, with the gate and without it (batch engine,
  which the tests hold equal to the stream engine).
* Cost: ``spacecraft-fdi replay`` of the 2000 s case3 bag, run time (its own ``run ... s``)
  with the gate and with ``--no-glitch-gate``.

Run: ``python bench/bench_glitch.py [--seeds 101,102,103,104,105] [--duration 2000]
[--no-write]``
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from results import RESULTS, write_section

from spacecraft_fdi.detection.glitch import GlitchSettings, gate_arrays
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.batch import run_batch
from spacecraft_fdi.fdi.pipeline import build_pipeline
from spacecraft_fdi.fdi.replay import summarize
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate

HEADING = "## bench/bench_glitch.py: robust front end (one glitch, false rejections, cost)"


def nominal(seed: int, duration: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    sc = scenario_from_dict({"duration": duration, "seed": seed, "faults": []})
    res = simulate(load_sim_config(), sc, truth=False)
    return {s: (d.stamps_ns, d.values.copy()) for s, d in res.streams.items()}


def false_rejections(seeds: list[int], duration: float, table: dict, settings: GlitchSettings
                     ) -> tuple[dict[str, list[int]], int]:
    """Signal -> [rejected, withheld, samples] over the seeds; and the total samples."""
    out: dict[str, list[int]] = {}
    for seed in seeds:
        streams = nominal(seed, duration)
        for s, (st, v) in streams.items():
            _g, rej, gate = gate_arrays(settings, st, v, bound_ns=250_000_000)
            for c, sig in enumerate(table[s]):
                e = out.setdefault(sig, [0, 0, 0])
                e[0] += int(rej[:, c].sum())
                e[1] += gate.samples_withheld
                e[2] += st.size
    return out, sum(e[2] for e in out.values())


def longest_alarm(outs) -> float:
    best = run = 0
    for o in outs:
        run = run + 1 if (o.fired or o.monitors) else 0
        best = max(best, run)
    return best / 10.0


def glitch_goal(pipe_on, pipe_off, table, ranges) -> list[dict]:
    base = nominal(7, 300.0)
    rows = []
    for stream, (_st, v) in base.items():
        for c, sig in enumerate(table[stream]):
            lo, hi = ranges[sig]
            span = hi - lo
            nom = float(np.median(v[:, c]))
            values = {"0.999 hi": 0.999 * hi, "0.999 lo": 0.999 * lo,
                      "mid": lo + 0.75 * span, "+0.5 %": nom + 0.005 * span}
            for label, val in values.items():
                for at in (600, 2000):
                    data = {k: (t, x.copy()) for k, (t, x) in base.items()}
                    data[stream][1][at, c] = val
                    row = {"signal": sig, "value": label, "at_s": at / 10.0}
                    for name, pipe in (("on", pipe_on), ("off", pipe_off)):
                        if name == "off" and at != 2000:
                            continue
                        outs = run_batch(pipe, data)
                        s = summarize(outs, residual_ids=pipe.residual_ids, start_s=0.0,
                                      end_s=300.0)
                        row[name] = {"longest_alarm_s": longest_alarm(outs),
                                     "diagnosis": [d["faults"] for d in s["diagnoses"]][:1]}
                    rows.append(row)
    return rows


def replay_cost(runs: int) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {"on": [], "off": []}
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "case3.mcap"
        subprocess.run([sys.executable, "-m", "spacecraft_fdi", "simulate", "--scenario",
                        "case3", "--out", str(bag)], check=True, capture_output=True)
        for _ in range(runs):
            for name, extra in (("on", []), ("off", ["--no-glitch-gate"])):
                j = Path(tmp) / "s.json"
                subprocess.run([sys.executable, "-m", "spacecraft_fdi", "replay", str(bag),
                                "--json", str(j), *extra], check=True, capture_output=True)
                out[name].append(json.loads(j.read_text())["timing"]["run_s"])
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", default="101,102,103,104,105")
    p.add_argument("--duration", type=float, default=2000.0)
    p.add_argument("--runs", type=int, default=3, help="replay timing repetitions")
    p.add_argument("--no-write", action="store_true")
    args = p.parse_args()
    seeds = [int(x) for x in args.seeds.split(",")]
    cfg = FdiConfig.default()
    pipe_on = build_pipeline(cfg)
    pipe_off = build_pipeline(FdiConfig.default(glitch=GlitchSettings.off()))
    table = dict(pipe_on.interface.streams_table)
    ranges = {sig: pipe_on.interface.plausibility.get(sig, (-1e9, 1e9))
              for sigs in table.values() for sig in sigs}
    settings = cfg.glitch
    assert settings is not None
    t0 = time.perf_counter()
    fr, total = false_rejections(seeds, args.duration, table, settings)
    rej = sum(e[0] for e in fr.values())
    held = sum(e[1] for e in fr.values())
    print(f"false rejections: {rej} of {total} samples; withheld {held} "
          f"({time.perf_counter() - t0:.1f} s)")
    t0 = time.perf_counter()
    rows = glitch_goal(pipe_on, pipe_off, table, ranges)
    worst = max(r["on"]["longest_alarm_s"] for r in rows)
    diag_on = sum(1 for r in rows if r["on"]["diagnosis"])
    off_rows = [r for r in rows if "off" in r]
    bad_off = sum(1 for r in off_rows if r["off"]["diagnosis"] or
                  r["off"]["longest_alarm_s"] > 1.0)
    print(f"glitch goal: {len(rows)} cases, longest alarm {worst:.1f} s, {diag_on} with a "
          f"diagnosis; without the gate {bad_off} of {len(off_rows)} fail "
          f"({time.perf_counter() - t0:.1f} s)")
    cost = replay_cost(args.runs)
    on, off = min(cost["on"]), min(cost["off"])
    print(f"replay case3 run: gate {on:.2f} s, --no-glitch-gate {off:.2f} s")
    if args.no_write:
        return 0
    lines = [HEADING, "",
             f"`python bench/bench_glitch.py` ({platform.python_implementation()} "
             f"{platform.python_version()}, {platform.machine()}); defaults of "
             f"`GlitchSettings` (k = {settings.k:g}, h = {settings.half_window}, scale window "
             f"{settings.scale_window}, alarm {settings.alarm_count} in "
             f"{settings.alarm_window} samples).", "",
             f"**False rejections** (nominal, seeds {args.seeds} x {args.duration:g} s, every "
             f"channel): {rej} values rejected of {total} channel-samples "
             f"({rej / total:.1e} per sample); samples withheld for the median test (live "
             f"latency of h samples): {held}.", "",
             "| signal | rejected | withheld | samples |", "|---|---:|---:|---:|"]
    lines += [f"| {sig} | {e[0]} | {e[1]} | {e[2]} |" for sig, e in fr.items()]
    lines += ["", f"**One glitch** ({len(rows)} cases: 11 channels x 4 values x 2 positions, "
              "nominal 300 s, seed 7): with the gate the longest alarm is "
              f"{worst:.1f} s and {diag_on} cases give a diagnosis (goal: <= 1 s, none); "
              f"without it {bad_off} of {len(off_rows)} cases (at 200 s) alarm over 1 s or "
              "give a diagnosis.", "",
              "| signal | value | without gate: longest alarm (s), diagnosis | with gate |",
              "|---|---|---|---|"]
    for r in off_rows:
        lines.append(f"| {r['signal']} | {r['value']} | {r['off']['longest_alarm_s']:.1f}, "
                     f"{r['off']['diagnosis'] or '-'} | {r['on']['longest_alarm_s']:.1f}, "
                     f"{r['on']['diagnosis'] or '-'} |")
    lines += ["", f"**Cost**: `spacecraft-fdi replay` of case3 (2000 s), its run time, best of "
              f"{args.runs}: {on:.2f} s with the gate, {off:.2f} s with `--no-glitch-gate` "
              f"({(on - off) / off * 100:+.0f} %).", ""]
    write_section(HEADING, "\n".join(lines))
    print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
