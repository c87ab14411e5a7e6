# SPDX-License-Identifier: Apache-2.0
"""Benchmark: the paper's method (paper and complete modes) on the packaged model.

Times ``spacecraft_fdi.analysis.analyze`` (restriction to the level, Steps 1-5, isolability) on
the already-loaded packaged model, per level, and prints a table; writes its section of
``bench/RESULTS.md`` (other sections are kept). Goal (issue 3): well under 50 ms.

Run: ``python bench/bench_analysis.py [--repeat N] [--no-write]``
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

from results import RESULTS, write_section

from spacecraft_fdi.analysis import analyze
from spacecraft_fdi.model import load_model

HEADING = "## bench/bench_analysis.py: paper and complete modes"
LEVELS = ("system", "assembly", "subsystem", "full")


def _time(fn, repeat: int) -> tuple[float, float]:
    fn()  # warm up
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples) * 1e3, min(samples) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=50)
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = parser.parse_args()

    t0 = time.perf_counter()
    model = load_model()
    load_ms = (time.perf_counter() - t0) * 1e3
    rows = []
    for level in LEVELS:
        for mode in ("paper", "complete"):
            res = analyze(model, mode=mode, level=level)
            med, best = _time(lambda m=mode, lv=level: analyze(model, mode=m, level=lv),
                              args.repeat)
            groups = " ".join("{" + " ".join(g) + "}" for g in res.non_isolable) or "-"
            rows.append((level, mode, len(res.arrs), len(res.detectable), groups, med, best))

    lines = [
        HEADING,
        "",
        f"Packaged model deep_space_probe; `analyze(model, mode=..., level=...)` on the loaded "
        f"model, median and best of {args.repeat} runs after one warm-up (Python "
        f"{platform.python_version()}). Loading the model file (YAML + sympy parsing, once): "
        f"{load_ms:.0f} ms. Goal: well under 50 ms.",
        "",
        "| level | mode | ARRs | detectable | non-isolable | median ms | best ms |",
        "|---|---|---:|---:|---|---:|---:|",
    ]
    for level, mode, n, det, groups, med, best in rows:
        lines.append(f"| {level} | {mode} | {n} | {det} | {groups} | {med:.2f} | {best:.2f} |")
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")



if __name__ == "__main__":
    main()
