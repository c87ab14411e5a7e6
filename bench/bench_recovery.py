# SPDX-License-Identifier: Apache-2.0
"""Benchmark: FDIR's recovery in the probe's closed loop (issue 27 items 2-3).

The probe's simulator, the FDI core and the packaged recovery table in one process: every
sensor sample goes into :class:`FdiCore` as fdi_node would get it, every output into the
:class:`RecoveryEngine`, and (with recovery) every fired action into
:meth:`Simulator.reconfigure` at the flight software's next control cycle — the loop
sim_node and fdi_node close over DDS (``test/hil/test_hil_recovery.py``), without the transport's
timing. Per case, one run with recovery and one without (same scenario and seed): the
pointing error ``sqrt(phi^2 + theta^2 + psi^2)`` (true attitude, rad) and the rate error
``|w - (0, -w0, 0)|`` (true body rate, rad/s), their maximum over the run after the onset and
their value at the end, the time from onset to the first action, and the last best diagnosis.

Run: ``python bench/bench_recovery.py [--duration 400] [--no-write]``
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from typing import Any

from results import RESULTS, write_section

from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.core import FdiCore
from spacecraft_fdi.recovery import RecoveryEngine, table_for_pipeline
from spacecraft_fdi.sim import SENSOR_STREAMS, load_sim_config
from spacecraft_fdi.sim.pointing import ErrorStats
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import Simulator

HEADING = "## Recovery in the closed loop (issue 27)"
ONSET = 100.0
CASES: dict[str, dict[str, Any]] = {
    "gyro 2 saturation 0.02 rad/s": {"target": "gyro2", "type": "saturation",
                                     "magnitude": 0.02},
    "gyro 2 bias 2e-5 rad/s": {"target": "gyro2", "type": "bias", "magnitude": 2.0e-5},
    "UV x stuck": {"target": "uv_x", "type": "stuck"},
    "wheel 1 friction 0.002 N·m": {"target": "wheel1", "type": "friction",
                                   "magnitude": 0.002},
}


def closed_loop(fault: dict[str, Any], *, recovery: bool, duration: float, onset: float = ONSET,
                seed: int = 5) -> dict[str, Any]:
    """One closed-loop run (module docstring); the figures as a dict."""
    sc = scenario_from_dict({"duration": duration, "seed": seed,
                             "faults": [{**fault, "start": onset}]})
    cfg = load_sim_config()
    sim = Simulator(cfg, sc, truth=True)
    core = FdiCore(FdiConfig.default())
    table = table_for_pipeline(core.pipeline)
    assert table is not None
    engine = RecoveryEngine(table)
    sensors = set(SENSOR_STREAMS)
    first_action: float | None = None
    actions: list[str] = []
    t0 = cfg.start_time
    stats = ErrorStats(w0=dict(cfg.params)["w0"], start_s=t0 + onset,
                       final_from_s=t0 + 0.75 * duration)
    last_best: tuple[str, ...] = ()
    for smp in sim.events():
        if smp.stream in sensors:
            for o in core.ingest(smp.stream, smp.stamp_s, smp.values):
                last_best = o.diagnoses[0].faults if o.diagnoses else last_best
                for a in engine.step(o):
                    if first_action is None:
                        first_action = a.stamp_s - t0 - onset
                    actions.append(f"{a.kind.value} {a.target}".strip())
                    if recovery:
                        sim.reconfigure(a.kind.value, a.target, since_s=a.episode_start_s)
        elif smp.stream == "truth_attitude":
            stats.attitude(smp.stamp_s, smp.values)
        elif smp.stream == "truth_angular_velocity":
            stats.rate(smp.stamp_s, smp.values)
    return {"recovery": recovery, "pointing_max_rad": stats.pointing_max,
            "pointing_rms_rad": stats.pointing_rms,
            "pointing_final_rms_rad": stats.pointing_final_rms,
            "rate_max_rad_s": stats.rate_max, "rate_rms_rad_s": stats.rate_rms,
            "rate_final_rms_rad_s": stats.rate_final_rms,
            "onset_to_action_s": first_action, "actions": sorted(set(actions)),
            "applied": [(round(t, 3), k, g) for t, k, g in sim.reconfigurations],
            "best": list(last_best), "first_action": actions[0] if actions else None,
            "truth_line": stats.line()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=400.0)
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    rows = []
    for name, fault in CASES.items():
        got = {rec: closed_loop(fault, recovery=rec, duration=args.duration)
               for rec in (False, True)}
        rows.append((name, got))
        print(name, json.dumps(got, default=str))
    wall = time.perf_counter() - t0
    lines = [HEADING, "",
             f"`python bench/bench_recovery.py --duration {args.duration:g}` "
             f"({platform.python_version()}, {wall:.0f} s wall): the probe's simulator, FdiCore "
             "and the packaged recovery table (`config/recovery/deep_space_probe.yaml`) in one "
             f"closed loop, fault at {ONSET:g} s, run to {args.duration:g} s, seed 5; with "
             "recovery the flight software applies each action at its next control cycle "
             "(`Simulator.reconfigure`, docs/recovery.md). Pointing error "
             "`sqrt(phi^2+theta^2+psi^2)` of the true attitude (mrad), rate error "
             "`|w - (0, -w0, 0)|` of the true body rate (µrad/s), `sim/pointing.py`: RMS and "
             "max from the onset, RMS of the last quarter of the run. The same loop over DDS "
             "(sim_node `recovery:=true`, fdi_node): `test/hil/test_hil_recovery.py`.", "",
             "| case | pointing without: rms / max / last ¼ | with recovery | rate without: "
             "rms / max / last ¼ | with recovery | onset to action | action | best "
             "diagnosis at the end, without / with |",
             "|---|---|---|---|---|---|---|---|"]
    for name, got in rows:
        off, on = got[False], got[True]

        def pe(r: dict[str, Any]) -> str:
            return " / ".join(f"{r[k] * 1e3:.3g}" for k in (
                "pointing_rms_rad", "pointing_max_rad", "pointing_final_rms_rad"))

        def re(r: dict[str, Any]) -> str:
            return " / ".join(f"{r[k] * 1e6:.3g}" for k in (
                "rate_rms_rad_s", "rate_max_rad_s", "rate_final_rms_rad_s"))

        dt = on["onset_to_action_s"]
        lines.append(f"| {name} | {pe(off)} | {pe(on)} | {re(off)} | {re(on)} | "
                     f"{'-' if dt is None else f'{dt:.1f} s'} | "
                     f"{', '.join(on['actions']) or '-'} | "
                     f"[{', '.join(off['best'])}] / [{', '.join(on['best'])}] |")
    lines.append("")
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_section(HEADING, text + "\n")
        print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
