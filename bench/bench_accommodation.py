# SPDX-License-Identifier: Apache-2.0
"""Benchmark: accommodation (issue 27 item 1; ``fdi/accommodation.py``).

Every single sensor fault of the probe: each sensor unit (the interface's components whose
signal is measured) x each sensor fault type it lists (not ``friction``, a process fault),
one fault at ``--onset`` s of a ``--duration`` s run of the probe's closed-loop simulator
(seed ``--seed`` + case number), through the streaming core (the node's code path). For the
cases whose unit is isolated alone (its component FAULT on a sensor hypothesis), from the first
such tick to the end of the run: the reconstructed value against the simulator's truth
(``/truth/*``, ``sim.names.TRUTH_OF``), every tick. Goal: within 3 sigma at every tick.
Reported per case: isolation time after onset, ticks with a value / without, the largest
``|error| / sigma``, the median sigma, the residual used.

Run: ``python bench/bench_accommodation.py [--duration 600] [--onset 200] [--no-write]``
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from typing import Any

import numpy as np
from results import RESULTS, write_section

from spacecraft_fdi.contract import ComponentState
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.batch import interleave, run_streaming
from spacecraft_fdi.fdi.core import FdiCore
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.names import TRUTH_OF
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate

HEADING = "## Accommodation: reconstructed sensors against truth (issue 27)"

MAGNITUDES: dict[str, dict[str, float | None]] = {
    # per signal unit: a size each fault type is clearly detectable with
    "rad/s:gyro": {"bias": 5e-5, "drift": 1e-6, "stuck": None, "saturation": 1e-3,
                   "scale": 3.0, "noise": 2e-5, "dropout": None},
    "rad": {"bias": 5e-3, "drift": 2e-5, "stuck": None, "saturation": 2e-3, "scale": 3.0,
            "noise": 2e-3, "dropout": None},
    "rad/s:wheel": {"bias": 5.0, "drift": 0.05, "stuck": None, "saturation": 40.0,
                    "scale": 1.5, "noise": 0.05, "dropout": None},
}


NOTES = """Notes. A dropout never makes its unit FAULT: the residuals reading the channel are
INVALID, so the candidates stay empty while the best diagnosis names the unit (NO_DATA); the
reconstruction follows the candidates (docs/accommodation.md), so none is made. Cases "not
isolated" are those whose candidates never name the unit alone within the run (the gyro-1/3
ambiguity of the paper's ARRs, scale faults invisible in fine pointing, noise named by the
monitor only). "No longer alone": the candidates widened after isolation (nothing published,
by design). "FAULT, no value": the tachometer's candidates `[f_wN, f_wN.sensor]` (measurement
or friction) -- said and counted, never a value. Seen and left: a gyro-2 noise fault isolated
as `[f_w2.sensor]` (a misisolation) gives a wheel-2 "reconstruction" up to 64 sigma from the
true wheel speed: the accommodation trusts the isolation. Cost (CPU time of
`Reconstructor.step`, packaged configuration): about 3 us per tick outside an episode, 70 us
in one (13 routes), 0.08 s at start-up (the routes and their cubic calibration)."""


def magnitude(unit: str, signal_range: tuple[float, float] | None, ftype: str) -> Any:
    key = unit
    if unit == "rad/s":
        key = "rad/s:wheel" if signal_range is not None and signal_range[1] > 10 else \
            "rad/s:gyro"
    return MAGNITUDES[key][ftype]


def run_case(cfg: FdiConfig, target: str, ftype: str, mag: Any, *, onset: float,
             duration: float, seed: int) -> dict[str, Any]:
    fault: dict[str, Any] = {"target": target, "type": ftype, "start": onset}
    if mag is not None:
        fault["magnitude"] = mag
    sc = scenario_from_dict({"duration": duration, "seed": seed, "faults": [fault]})
    res = simulate(load_sim_config(), sc, truth=True)
    core = FdiCore(cfg)
    comp = core.interface.component(target)
    sig = comp.signal
    outs = run_streaming(core, interleave({s: (d.stamps_ns, d.values)
                                           for s, d in res.streams.items()}))
    tstream, tidx = TRUTH_OF[sig]
    tr = res.truth[tstream]
    truth = dict(zip(tr.stamps_ns.tolist(), tr.values[:, tidx].tolist(), strict=True))
    iso = None
    worst = 0.0
    with_value = without = bad = not_alone = within1 = 0
    sigmas: list[float] = []
    used: set[str] = set()
    reasons: set[str] = set()
    for o in outs:
        alone = (o.component_status.get(target) is ComponentState.FAULT and
                 sig in o.reconstructed)
        if iso is None and alone:
            iso = o.stamp_s
        if iso is None:
            continue
        rec = o.reconstructed.get(sig)
        if rec is None:
            # no longer isolated alone (the diagnosis widened): nothing published, by design
            not_alone += 1
            continue
        if rec.value is None:
            without += 1
            reasons.add(rec.reason)
            continue
        t = truth.get(round(o.stamp_s * 1e9))
        if t is None:
            continue
        with_value += 1
        assert rec.sigma is not None
        z = abs(rec.value - t) / rec.sigma if rec.sigma > 0 else math.inf
        worst = max(worst, z)
        bad += z > 3.0
        within1 += z <= 1.0
        sigmas.append(rec.sigma)
        used.add(rec.residual)
    return {"target": target, "signal": sig, "type": ftype, "magnitude": mag,
            "isolated": iso is not None,
            "isolation_s": None if iso is None else round(iso - onset, 1),
            "ticks": with_value, "without": without, "not_alone": not_alone,
            "beyond_3sigma": bad,
            "max_z": round(worst, 2),
            "within_1sigma": round(within1 / with_value, 3) if with_value else None,
            "median_sigma": float(np.median(sigmas)) if sigmas else None,
            "residuals": sorted(used), "reasons": sorted(reasons),
            "unreconstructed": core.stats["unreconstructed"]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--duration", type=float, default=600.0)
    p.add_argument("--onset", type=float, default=200.0)
    p.add_argument("--seed", type=int, default=300)
    p.add_argument("--only", default="", help="comma-separated targets")
    p.add_argument("--no-write", action="store_true")
    args = p.parse_args()
    cfg = FdiConfig.default()
    probe = FdiCore(cfg)
    iface = probe.interface
    measured = set(probe._pipe.model.measured)
    rows = []
    t0 = time.perf_counter()
    k = 0
    for comp in iface.components:
        if comp.signal not in measured or (args.only and comp.name not in args.only.split(",")):
            continue
        st = iface.stream(iface.stream_of(comp.signal))
        chan = next(c for c in st.channels if c.signal == comp.signal)
        for ftype in comp.fault_types:
            if ftype == "friction":
                continue
            k += 1
            r = run_case(cfg, comp.name, ftype, magnitude(chan.unit, chan.range, ftype),
                         onset=args.onset, duration=args.duration, seed=args.seed + k)
            rows.append(r)
            print(f"{r['target']:7s} {r['type']:10s} iso {r['isolation_s']!s:>6} "
                  f"ticks {r['ticks']:5d} without {r['without']:5d} not alone "
                  f"{r['not_alone']:5d} >3s "
                  f"{r['beyond_3sigma']:5d} max|z| {r['max_z']:8.2f} sigma "
                  f"{r['median_sigma'] or 0:.2e} {','.join(r['residuals'])} "
                  f"{'; '.join(r['reasons'])[:90]}", flush=True)
    elapsed = time.perf_counter() - t0
    iso = [r for r in rows if r["isolated"]]
    n_ticks = sum(r["ticks"] for r in iso)
    n_bad = sum(r["beyond_3sigma"] for r in iso)
    n_one = sum(round((r["within_1sigma"] or 0) * r["ticks"]) for r in iso)
    ok = [r for r in iso if r["beyond_3sigma"] == 0 and r["ticks"] > 0]
    print(f"{len(rows)} cases, {len(iso)} isolated alone, {len(ok)} within 3 sigma at every "
          f"tick with a value ({elapsed:.0f} s)")
    if args.no_write:
        return 0
    lines = [HEADING, "",
             f"`python bench/bench_accommodation.py` ({platform.python_implementation()} "
             f"{platform.python_version()}, {platform.machine()}; {elapsed:.0f} s): every "
             f"sensor unit x every sensor fault type of the interface, one fault at "
             f"{args.onset:g} s of {args.duration:g} s (seed {args.seed} + case), streaming "
             f"core, packaged configuration. From the first tick the unit is isolated alone "
             f"to the end of the run, the reconstructed value against the simulator's truth "
             f"at every tick.", "",
             f"**{len(iso)} of {len(rows)} cases isolated alone; in {len(ok)} of them the "
             f"reconstruction stays within 3 sigma of the truth at every tick with a value.** "
             f"Over all {n_ticks} ticks with a value: {n_bad} beyond 3 sigma, "
             f"{n_one / max(n_ticks, 1):.0%} within 1 sigma (68 % for an exact Gaussian "
             f"sigma: the stated sigma is conservative). The others: "
             + ("; ".join(f"{r['target']} {r['type']}: "
                          + (f"{r['beyond_3sigma']} tick(s) beyond 3 sigma (max {r['max_z']})"
                             if r["ticks"] else "isolated, never a value ("
                             + "; ".join(r["reasons"]) + ")")
                          for r in iso if r not in ok) or "none") + ".",
             "",
             "| unit | fault | isolated after (s) | ticks with a value | FAULT, no value | "
             "no longer alone | beyond 3 sigma | max \\|err\\|/sigma | within 1 sigma | "
             "median sigma | residual | why no value |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|"]
    for r in rows:
        med = "-" if r["median_sigma"] is None else f"{r['median_sigma']:.2e}"
        w1 = "-" if r["within_1sigma"] is None else f"{r['within_1sigma']:.0%}"
        lines.append(
            f"| {r['target']} | {r['type']} {'' if r['magnitude'] is None else r['magnitude']}"
            f" | {'-' if r['isolation_s'] is None else r['isolation_s']} | {r['ticks']} | "
            f"{r['without']} | {r['not_alone']} | {r['beyond_3sigma']} | {r['max_z']} | "
            f"{w1} | "
            f"{med} | "
            f"{','.join(r['residuals']) or '-'} | {'; '.join(r['reasons']) or '-'} |")
    lines += ["", NOTES, ""]
    write_section(HEADING, "\n".join(lines))
    print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
