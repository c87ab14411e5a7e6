"""Benchmark: native structural analysis against the Fault Diagnosis Toolbox (FDT), same run.

Cases: k = 1, 2, 3, 5, 10 independent copies of the packaged spacecraft model (system level,
every signal, fault and equation renamed per copy), two copies coupled through one shared
equation ``y_c = wx_1 - wx_2`` (839 MSO sets), and seeded random models. For each case:

* ours, MSO sets: ``find_mso_masks`` on the structure (median of repeats);
* ours, full analysis: ``analyze_structural(model, causality="mixed")`` -- structure, DM, every
  MSO with its der/int/mixed causality flags, detectability, isolability;
* FDT 0.12.5: ``DiagnosisModel.MSO()`` on the same structure (``MatrixStruc``), in a subprocess
  with a time limit (default 150 s; "> limit" when hit; larger k are then not run).

The MSO counts of both are compared whenever FDT finishes. Writes its section of
``bench/RESULTS.md`` (other sections are kept)::

    python bench/bench_structural.py [--limit 150] [--no-write]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from results import RESULTS, write_section

from spacecraft_fdi.analysis.structural import analyze_structural
from spacecraft_fdi.analysis.structure.graph import Structure, bits, structure_of
from spacecraft_fdi.analysis.structure.mso import count_search_nodes, find_mso_masks
from spacecraft_fdi.analysis.structure.samples import copies, random_model
from spacecraft_fdi.model import load_model
from spacecraft_fdi.model.model import Model

HEADING = "## bench/bench_structural.py: structural analysis against FDT"

_FDT_SCRIPT = r"""
import json, sys, time
import numpy as np
import faultdiagnosistoolbox as fdt
cases = json.load(open(sys.argv[1]))
out = []
for c in cases:
    X = np.zeros((c["ne"], c["nx"]), dtype=np.int64)
    for i, row in enumerate(c["rows"]):
        for j in row:
            X[i, j] = 1
    for d, lo, hi in c["diff"]:
        X[d, lo] = 2
        X[d, hi] = 3
    m = fdt.DiagnosisModel({"type": "MatrixStruc", "X": X, "F": [], "Z": []})
    t = time.perf_counter()
    n = len(m.MSO())
    out.append([time.perf_counter() - t, n])
print(json.dumps(out))
"""


def _fdt_case(s: Structure) -> dict:
    return {
        "ne": len(s.equations),
        "nx": len(s.unknowns),
        "rows": [[j for j in bits(inc) if not (i in s.differential and j in s.differential[i])]
                 for i, inc in enumerate(s.incidence)],
        "diff": [[d, lo, hi] for d, (lo, hi) in s.differential.items()],
    }


def run_fdt(structures: list[Structure], limit: float) -> tuple[float, int] | None:
    """Total FDT MSO() time and total MSO count over the structures; None past ``limit`` s."""
    with tempfile.TemporaryDirectory() as tmp:
        case_file = Path(tmp) / "cases.json"
        case_file.write_text(json.dumps([_fdt_case(s) for s in structures]), encoding="utf-8")
        try:
            proc = subprocess.run([sys.executable, "-c", _FDT_SCRIPT, str(case_file)],
                                  capture_output=True, text=True, timeout=limit,
                                  env=dict(os.environ), check=True)
        except subprocess.TimeoutExpired:
            return None
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    return sum(t for t, _ in res), sum(n for _, n in res)


def _median(fn: Callable[[], object], repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _fmt(seconds: float | None, limit: float, note: str = "") -> str:
    if seconds is None:
        return f"> {limit:g} s{note}"
    if seconds >= 1:
        return f"{seconds:.2f} s"
    return f"{seconds * 1e3:.2f} ms"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limit", type=float, default=150.0, help="FDT time limit per case, s")
    parser.add_argument("--random", type=int, default=50, help="number of random models")
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = parser.parse_args()

    system = load_model().restrict("system")
    cases: list[tuple[str, list[Model]]] = []
    for k in (1, 2, 3, 5, 10):
        cases.append((f"{k} independent cop{'y' if k == 1 else 'ies'}",
                      [system if k == 1 else copies(system, k)]))
    cases.append(("2 copies coupled by one equation", [copies(system, 2, coupled=True)]))
    cases.append((f"{args.random} random models (sum)",
                  [random_model(7000 + i, n_unknown=12, n_known=5, n_equations=17, n_faults=6)
                   for i in range(args.random)]))

    lines = [HEADING, ""]
    lines.append(
        f"Python {platform.python_version()}, {os.cpu_count()} cores; median of repeats after "
        "a warm-up (ours), one run (FDT, `DiagnosisModel.MSO()` in a subprocess, limit "
        f"{args.limit:g} s; after a timeout larger k are not run). \"ours MSO\" = MSO sets "
        "only (like FDT's `MSO()`); \"ours full\" = `analyze_structural` (structure, DM, every "
        "MSO with der/int/mixed causality, detectability, isolability). Goals (issue 4): "
        ">= 100x at 2 independent copies, >= 10x on the coupled pair, linear growth in k.")
    lines.append("")
    lines.append("| case | equations | MSOs | search nodes | ours MSO | ours full | FDT MSO() "
                 "| speedup (MSO) |")
    lines.append("|---|---:|---:|---:|---:|---:|---:|---:|")
    fdt_dead = False
    for name, models in cases:
        structs = [structure_of(m) for m in models]
        n_msos = sum(len(find_mso_masks(s.incidence)) for s in structs)
        nodes = sum(count_search_nodes(s.incidence)[1] for s in structs)
        n_eq = sum(len(s.equations) for s in structs)
        repeat = 5 if n_msos < 2000 else 3
        ours = _median(lambda structs=structs: [find_mso_masks(s.incidence) for s in structs],
                       repeat)
        full = _median(lambda models=models: [analyze_structural(m) for m in models],
                       max(1, repeat - 2))
        is_copies = "independent" in name
        fdt_res = None
        note = ""
        if is_copies and fdt_dead:
            note = " (not run)"
        else:
            print(f"FDT: {name} ...", flush=True)
            fdt_res = run_fdt(structs, args.limit)
            if fdt_res is None and is_copies:
                fdt_dead = True
        if fdt_res is not None and fdt_res[1] != n_msos:
            raise SystemExit(f"{name}: FDT found {fdt_res[1]} MSO sets, we found {n_msos}")
        fdt_t = fdt_res[0] if fdt_res else None
        if fdt_t is None:
            speed = f"> {args.limit / ours:.0f}x"
        elif fdt_t >= ours:
            speed = f"{fdt_t / ours:.0f}x"
        else:
            speed = f"{fdt_t / ours:.2f}x (FDT faster)"
        lines.append(f"| {name} | {n_eq} | {n_msos} | {nodes} | {_fmt(ours, args.limit)} | "
                     f"{_fmt(full, args.limit)} | {_fmt(fdt_t, args.limit, note)} | {speed} |")
        print(lines[-1], flush=True)
    lines.append("")
    lines.append(
        "Search nodes: Krysander-search nodes left after the decompositions (graph and matroid "
        "components at every node, cut unknowns). Where FDT finishes, its MSO count equals ours "
        "(checked in the run; the tests compare the sets themselves). Random models are "
        "neither composed nor cut by one unknown, so the decompositions do not apply and the "
        "Python search node (bitmask matching) is slower than FDT's C code per node.")
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")



if __name__ == "__main__":
    main()
