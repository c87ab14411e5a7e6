# SPDX-License-Identifier: Apache-2.0
"""Benchmark: the whole report (``spacecraft-fdi report``) on the packaged model and five cases.

Builds the report into a temporary directory (packaged model, every packaged case, their own
2000 s durations and seeds), prints the wall time per section and of the case pipeline
(setup, nominal runs, case runs), the machine load, and writes its section of
``bench/RESULTS.md`` (other sections are kept). Goal (issue 8): well under a minute.

Run: ``python bench/bench_report.py [--no-write]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time

from results import RESULTS, write_section

from spacecraft_fdi.report import build_report

HEADING = "## bench/bench_report.py: the report (packaged model, five cases)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = parser.parse_args()
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = build_report(out_dir=tmp)
        wall = time.perf_counter() - t0
        data = json.loads((path.parent / "report.json").read_text(encoding="utf-8"))
    load1 = os.getloadavg()[0]
    rows = [(k, v) for k, v in data["timings_s"].items() if k != "total"]
    cases = data.get("cases", {})
    lines = [
        HEADING,
        "",
        f"`python bench/bench_report.py` (Python {platform.python_version()}, "
        f"{os.cpu_count()} cores; 1-min load average {load0:.1f} before, {load1:.1f} after — "
        "other processes share the cores). `build_report()` with the packaged model and cases "
        f"{', '.join(cases.get('cases', {}))} (2000 s each, 10 Hz): **{wall:.1f} s** wall, "
        f"{len(data['figures'])} figures, unavailable sections: "
        f"{', '.join(data['unavailable']) or 'none'}. Goal: well under a minute.",
        "",
        "| section | s |",
        "|---|---:|",
        *[f"| {k} | {v:.2f} |" for k, v in rows],
        f"| **total** | **{data['timings_s']['total']:.2f}** |",
    ]
    if cases.get("timings_s"):
        t = cases["timings_s"]
        lines += ["", f"Fault cases: setup (ARR sets, residual pipelines) {t['setup_s']:.1f} s, "
                  f"{cases['nominal_runs']} nominal runs {t['nominal_runs_s']:.1f} s, case runs "
                  f"(simulate + replay {len(cases['sets'])} ARR sets + figure) "
                  f"{t['cases_s']:.1f} s, in a 2-process pool."]
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")



if __name__ == "__main__":
    main()
