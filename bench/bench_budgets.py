# SPDX-License-Identifier: Apache-2.0
"""Benchmark: the time budgets of the symbolic steps (issue 22, "nothing symbolic without a
bound"; spacecraft_fdi/budget.py, docs/residuals.md "Time budgets").

Runs ``spacecraft-fdi residuals MODEL --mode structural`` and ``spacecraft-fdi select MODEL
--mode structural --criterion strong --no-write`` as subprocesses (residual cache off, default
``--time-budget``) on the power-subsystem model of test/data/ and the three packaged models, and
reports wall time, CPU time, MSOs derived / skipped on time and numeric sensitivities. Goal:
each command within 60 s on any model of up to 30 equations. Writes its section of
``bench/RESULTS.md`` (``--no-write`` to skip). Budgets count CPU time of the deriving thread,
so on a loaded machine the wall time exceeds the budget by the load factor.

Run: ``python bench/bench_budgets.py [--time-budget S] [--no-write]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results import RESULTS, write_section

ROOT = Path(__file__).resolve().parent.parent
HEADING = "## bench/bench_budgets.py: structural residuals and strong selection within a budget"
MODELS = (("power_subsystem (test/data, 21 eq.)", "test/data/power_subsystem.yaml"),
          ("deep_space_probe (23 eq.)", "config/models/deep_space_probe.yaml"),
          ("skewed_gyros (13 eq.)", "config/models/skewed_gyros.yaml"),
          ("thermal_loop", "config/models/thermal_loop.yaml"))


def _run(args: list[str]) -> tuple[float, float, dict, int]:
    env = dict(os.environ, SPACECRAFT_FDI_CACHE="off")
    code = "import sys; from spacecraft_fdi.cli import main; sys.exit(main())"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as tmp:
        js = Path(tmp) / "out.json"
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", code, *args, "--json", str(js), "--quiet"],
                              capture_output=True, text=True, env=env, cwd=ROOT)
        wall = time.perf_counter() - t0
        doc = json.loads(js.read_text()) if js.exists() else {}
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        print(proc.stderr, file=sys.stderr)
    return wall, cpu, doc, proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-budget", default=None, help="passed on (default: the CLI's)")
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    parser.add_argument("--models", default=None,
                        help="comma-separated model names to run (default: all four)")
    args = parser.parse_args()
    extra = ["--time-budget", args.time_budget] if args.time_budget else []
    rows = []
    wanted = args.models.split(",") if args.models else None
    for name, path in MODELS:
        if wanted is not None and not any(w in path for w in wanted):
            continue
        wall, cpu, doc, rc = _run(["residuals", path, "--mode", "structural", *extra])
        skipped = doc.get("skipped", {})
        on_time = sum(1 for w in skipped.values() if "time budget" in w)
        numeric = sum(sum(1 for h in r.get("sensitivity_method", {}).values() if h == "numeric")
                      for r in doc.get("residuals", []))
        rows.append((name, "residuals", wall, cpu, rc,
                     f"{len(doc.get('residuals', []))} derived, {on_time} skipped on time, "
                     f"{len(skipped) - on_time} not derivable; {numeric} numeric sensitivities"))
        wall, cpu, doc, rc = _run(["select", path, "--mode", "structural", "--criterion",
                                   "strong", "--no-write", *extra])
        unusable = doc.get("unusable", {})
        on_time = sum(1 for w in unusable.values() if "time budget" in w)
        rows.append((name, "select strong", wall, cpu, rc,
                     f"{doc.get('count', '-')} of {doc.get('total', '-')} usable selected, "
                     f"{on_time} left out on time, "
                     f"{len(doc.get('sensitivity_numeric', []))} numeric sensitivities"))
    load = os.getloadavg()[0]
    lines = [
        HEADING, "",
        f"`spacecraft-fdi residuals MODEL --mode structural` and `select MODEL --mode "
        f"structural --criterion strong --no-write`, residual cache off, `--time-budget` "
        f"{args.time_budget or 'default (40 s of CPU)'}; wall and CPU time of the whole "
        f"command (analysis, derivation, sensitivities, ILP, output). Load average at the end: "
        f"{load:.1f} on {os.cpu_count()} cores (other work shares the machine: wall > CPU). "
        "Goal: 60 s each.", "",
        "| model | command | wall s | CPU s | exit | result |",
        "|---|---|---:|---:|---:|---|",
    ]
    for name, cmd, wall, cpu, rc, what in rows:
        lines.append(f"| {name} | {cmd} | {wall:.1f} | {cpu:.1f} | {rc} | {what} |")
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
