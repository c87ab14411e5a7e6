# SPDX-License-Identifier: Apache-2.0
"""Model-driven simulator benchmark: compile the packaged model, simulate 2000 s, write MCAP.

Runs ``compile_model`` on the packaged model's ``system`` level, ``simulate`` (RK4 at 10 Hz,
sine torque, gyro noise, one gyro bias; and the same with a gyro scale fault, whose truth
changes every sample) and ``write_model_bag`` (the interface's topics + /truth/faults +
/truth/states, zstd), best and median of N runs, and writes its section of
``bench/RESULTS.md`` (other sections are kept). No goal was set by the issue; the probe's
dedicated simulator (bench/bench_sim.py) is the yardstick: a 2000 s run in a few seconds.

Usage: ``python bench/bench_modelsim.py [--repeat N] [--no-write]``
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

from spacecraft_fdi.bag.modelbag import write_model_bag
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.model import load_model
from spacecraft_fdi.modelsim import ModelScenario, compile_model, model_scenario_from_dict, simulate

HEADING = "## bench/bench_modelsim.py: model-driven simulator"


def scenario(fault_type: str) -> ModelScenario:
    return model_scenario_from_dict({
        "duration": 2000.0, "rate_hz": 10.0, "seed": 1, "level": "system",
        "inputs": {"ux": {"profile": "sine", "amplitude": 1e-3, "period_s": 50.0},
                   "uy": 0.0, "uz": 0.0},
        "noise": {"g1": 1e-6, "g2": 1e-6, "g3": 1e-6},
        "faults": [{"fault": "f1", "type": fault_type, "start": 100.0, "magnitude": 0.1}]})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = parser.parse_args()
    os.environ.setdefault("AMENT_PREFIX_PATH", os.environ.get("VIRTUAL_ENV", ""))
    model = load_model().restrict("system")
    iface = load_interface()
    comp: list[float] = []
    rows: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.mcap"
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            system = compile_model(model)
            comp.append(time.perf_counter() - t0)
        for kind in ("bias", "scale"):
            sc = scenario(kind)
            sims, bags = [], []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                result = simulate(system, sc)
                sims.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                counts = write_model_bag(result, iface, out)
                bags.append(time.perf_counter() - t0)
            n = len(result.stamps_ns)
            rows.append(f"| gyro {kind} fault | {n} | {min(sims):.2f} | "
                        f"{statistics.median(sims):.2f} | {sum(counts.values())} | "
                        f"{out.stat().st_size / 1e6:.1f} MB | {min(bags):.2f} | "
                        f"{statistics.median(bags):.2f} |")
    load = os.getloadavg()[0]
    lines = [
        HEADING, "",
        f"Packaged model, level system ({len(system.states)} states, "
        f"{len(system.outputs)} outputs), 2000 s at 10 Hz, substeps 1; compile_model first call "
        f"{comp[0] * 1e3:.0f} ms (then {min(comp[1:] or comp) * 1e3:.0f} ms: sympy caches); "
        f"best "
        f"(median) of {args.repeat} runs; Python {platform.python_version()}; 1-min load "
        f"average at the end {load:.1f} (2 cores shared with other jobs). No goal set; the "
        f"probe simulator's section above is the yardstick.",
        "",
        "| scenario | samples | simulate best s | median s | messages | file | write MCAP "
        "best s | median s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
        *rows,
        "",
        "Sensor topics go through the interface codecs' fast CDR encoders; /truth/faults is "
        "serialised by rclpy only when a component's truth changes (re-stamped bytes "
        "otherwise: a scale fault changes it every sample), /truth/states is refilled in "
        "place.",
        "",
    ]
    section = "\n".join(lines)
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
