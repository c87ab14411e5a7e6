# SPDX-License-Identifier: Apache-2.0
"""Benchmark: channel monitors (issue 11 part 2) and multiple-fault diagnosis (part 3).

Monitors, on synthetic channels with the noise of ``config/sim.yaml`` (gyro ARW 1e-7 rad/sqrt(s)
at 10 Hz, UV 1.75e-4 rad, tachometer 2e-3 rad/s) plus a slow motion, settings from
``calibrate_channels`` on separate nominal data: detection delay of a channel frozen at its last
value (goal <= 10 s), of a noise increase x5 (goal <= 60 s) and a decrease x0.1, over seeds;
false alarms over long nominal runs (goal 0); the noise bounds' false-alarm probability checked
by Monte Carlo; cost of the streaming update and of the vectorised ``run_channel``.
Diagnosis: cost of ``exonerated_by`` + ``rank_diagnoses`` over every fired pattern of the
paper's 8 ARRs.

Run: ``python bench/bench_monitors.py [--seeds N] [--no-write]``
"""

from __future__ import annotations

import argparse
import itertools
import math
import platform
import statistics
import time

import numpy as np
from results import RESULTS, write_section

from spacecraft_fdi.detection.diagnosis import exonerated_by, rank_diagnoses
from spacecraft_fdi.detection.monitors import (
    ALARMS,
    CODES,
    NOISE_PFA,
    NOISE_RATE_PER_H,
    VERDICTS,
    ChannelMonitor,
    calibrate_channels,
    noise_bounds,
    run_channel,
)

HEADING = "## bench/bench_monitors.py: channel monitors and multiple-fault diagnosis"
RATE = 10.0
CHANNELS = {"g1": (-1.1e-3, 1e-7 * math.sqrt(RATE)), "phi_u": (1e-3, 1.75e-4),
            "varpi1": (30.0, 2e-3)}


def nominal(signal: str, n: int, seed: int) -> np.ndarray:
    mean, sigma = CHANNELS[signal]
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    return (mean + sigma * rng.standard_normal(n) + 20 * sigma * np.sin(2 * np.pi * t / 600.0)
            + 1e-3 * sigma * t)


def delay(settings, x: np.ndarray, k0: int, want: str) -> float:
    v = run_channel(settings, x)
    if any(VERDICTS[c] in ALARMS for c in v[:k0].tolist()):
        return -1.0
    hit = np.nonzero(v[k0:] == CODES[want])[0]
    return float(hit[0]) / RATE if len(hit) else math.inf


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = parser.parse_args()
    settings = {s.signal: s for s in calibrate_channels(
        {sig: [nominal(sig, 20000, 1000 + i), nominal(sig, 20000, 2000 + i)]
         for i, sig in enumerate(CHANNELS)}, rate_hz=RATE)}
    rows = []
    for sig, (mean, sigma) in CHANNELS.items():
        s = settings[sig]
        d_frozen, d_high, d_low = [], [], []
        for seed in range(args.seeds):
            k0 = 4000
            x = nominal(sig, 7000, seed)
            x[k0:] = x[k0 - 1]
            d_frozen.append(delay(s, x, k0, "FROZEN"))
            x = nominal(sig, 7000, seed)
            extra = np.random.default_rng(seed + 99).standard_normal(3000)
            x[k0:] += math.sqrt(24.0) * sigma * extra            # sigma x5 in all
            d_high.append(delay(s, x, k0, "NOISE_HIGH"))
            x = nominal(sig, 7000, seed)
            x[k0:] = mean + 0.1 * sigma * np.random.default_rng(seed + 77).standard_normal(3000)
            d_low.append(delay(s, x, k0, "NOISE_LOW"))
        false = 0
        hours = 0.0
        for seed in range(args.seeds):
            v = run_channel(s, nominal(sig, 200_000, 5000 + seed))
            alarm = np.isin(v, [CODES[a] for a in ALARMS])
            false += int(np.count_nonzero(alarm[1:] & ~alarm[:-1]) + alarm[0])
            hours += 200_000 / RATE / 3600
        rows.append((sig, sigma / s.noise_sigma, d_frozen, d_high, d_low, false, hours))

    # Monte Carlo of the noise bounds (independent windows)
    rng = np.random.default_rng(7)
    mc = []
    for n, pfa in ((100, 1e-2), (300, 1e-3), (300, 1e-4)):
        lo, hi = noise_bounds(n, pfa)
        hi_n = lo_n = tot = 0
        for _ in range(10):
            z = rng.standard_normal((20000, n + 2))
            d = z[:, 2:] - 2 * z[:, 1:-1] + z[:, :-2]
            stat = np.minimum(d * d, 16 * 6.0).sum(axis=1) / (6.0 * n)
            hi_n += int((stat > hi).sum())
            lo_n += int((stat < lo).sum())
            tot += len(stat)
        mc.append((n, pfa, lo, hi, lo_n / tot, hi_n / tot, tot))

    # costs
    s = settings["g1"]
    x = nominal("g1", 200_000, 3)
    mon = ChannelMonitor(s)
    t0 = time.perf_counter()
    for v in x.tolist():
        mon.update(v)
    stream_us = (time.perf_counter() - t0) / len(x) * 1e6
    t0 = time.perf_counter()
    run_channel(s, x)
    vec_ms = (time.perf_counter() - t0) * 1e3

    from spacecraft_fdi.fdi import FdiConfig
    from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs

    pipe = build_pipeline(FdiConfig.default(arrs=resolve_arrs("paper"), thresholds=None))
    ids = pipe.residual_ids
    pats = [c for n in range(1, len(ids) + 1) for c in itertools.combinations(ids, n)]
    diag = []
    for k in (1, 2, 3):
        t0 = time.perf_counter()
        count = explained = 0
        for fired in pats:
            quiet = [r for r in ids if r not in fired]
            ex = exonerated_by(quiet, pipe.signature, pipe.sensitivity)
            ds = rank_diagnoses(fired={r: pipe.signature[r] for r in fired}, faults=pipe.faults,
                                exonerated=ex, max_cardinality=k)
            count += len(ds)
            explained += bool(ds)
        diag.append((k, (time.perf_counter() - t0) / len(pats) * 1e6, explained, count))

    def fmt(ds: list[float]) -> str:
        if any(d < 0 for d in ds):
            return "alarm before onset"
        return f"{statistics.median(ds):.1f} / {max(ds):.1f}"

    lines = [HEADING, "",
             f"`python bench/bench_monitors.py` (Python {platform.python_version()}, "
             f"{args.seeds} seeds per figure). Synthetic channels: white noise of "
             "config/sim.yaml + a slow sinusoid (20 sigma, 600 s) + a ramp, 10 Hz; settings "
             "from `calibrate_channels` on two other nominal runs (defaults: frozen 50 samples, "
             f"noise window 300, pfa {NOISE_PFA:.3g} per window and side = "
             f"{NOISE_RATE_PER_H:.3g} false alarms per hour and side at 10 Hz, the flight "
             "budget of detection/monitors.py, repeat 3). Delays from the last "
             "good sample / the onset, median / max (s). Goals: frozen <= 10 s, x5 noise "
             "<= 60 s, 0 false alarms.", "",
             "| channel | sigma/calibrated | frozen | noise x5 | noise x0.1 | false alarms "
             "(alarm onsets) | nominal hours |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for sig, ratio, df, dh, dl, false, hours in rows:
        lines.append(f"| {sig} | {ratio:.3f} | {fmt(df)} | {fmt(dh)} | {fmt(dl)} | {false} | "
                     f"{hours:.0f} |")
    lines += ["", "Noise bounds (Pearson three-moment fit of the clipped second-difference "
              "window sum) against Monte Carlo of independent windows:", "",
              "| window N | pfa | bounds (x 6 N sigma^2) | measured low | measured high | "
              "windows |", "|---:|---:|---|---:|---:|---:|"]
    for n, pfa, lo, hi, rl, rh, tot in mc:
        lines.append(f"| {n} | {pfa:g} | [{lo:.3f}, {hi:.3f}] | {rl:.2e} | {rh:.2e} | {tot} |")
    lines += ["", f"Cost: streaming `ChannelMonitor.update` {stream_us:.1f} us per sample "
              f"(noise, frozen checks); vectorised `run_channel` {vec_ms:.0f} ms for 2e5 "
              f"samples ({len(x) / vec_ms / 1e3:.1f} M samples/s).", "",
              "Diagnosis over all 255 fired patterns of the paper's 8 ARRs (quiet = the rest, "
              "settled): `exonerated_by` + `rank_diagnoses` per call; goal: cheap enough for "
              "every tick of an alarm episode (the core caches by pattern).", "",
              "| max_cardinality | us per call | patterns explained | diagnoses |",
              "|---:|---:|---:|---:|"]
    for k, us, expl, count in diag:
        lines.append(f"| {k} | {us:.0f} | {expl} / {len(pats)} | {count} |")
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
