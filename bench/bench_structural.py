# SPDX-License-Identifier: Apache-2.0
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

``--scale`` runs only the analysis-at-scale section (issue 26), written under its own heading:
family C, eight seeded random models of 26 equations with 4,000-23,000 MSO sets each (see
:func:`scale_family`), the *whole* ``analyze --mode structural --json`` work in process
(structure, MSO sets, causality of every set, fault sets, detectability, isolability, the
JSON document streamed to ``/dev/null``) against FDT's bare ``MSO()`` on the same structures,
rounds interleaved (ours, FDT, ours...) with the load average of each round; the
record-by-record path of before (``analyze_structural_reference`` + ``json.dumps``) once::

    python bench/bench_structural.py --scale [--rounds 3] [--no-write]

``--digests OUT`` writes the sha256 of every output (``--json -`` and the tables) of
``analyze --mode structural`` on both packaged models (every level and causality) and 12
random or composed models; it imports only what the code before issue 26 had, so the same
command with ``PYTHONPATH`` on an older checkout gives the "before" file to ``diff``.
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
repeat = int(sys.argv[2])
models = []
for c in cases:
    X = np.zeros((c["ne"], c["nx"]), dtype=np.int64)
    for i, row in enumerate(c["rows"]):
        for j in row:
            X[i, j] = 1
    for d, lo, hi in c["diff"]:
        X[d, lo] = 2
        X[d, hi] = 3
    models.append(fdt.DiagnosisModel({"type": "MatrixStruc", "X": X, "F": [], "Z": []}))
runs = []
for _ in range(repeat):
    total = 0.0
    n = 0
    for m in models:
        t = time.perf_counter()
        n += len(m.MSO())
        total += time.perf_counter() - t
    runs.append(total)
    print(json.dumps([runs, n]), flush=True)
"""


def _fdt_case(s: Structure) -> dict:
    return {
        "ne": len(s.equations),
        "nx": len(s.unknowns),
        "rows": [[j for j in bits(inc) if not (i in s.differential and j in s.differential[i])]
                 for i, inc in enumerate(s.incidence)],
        "diff": [[d, lo, hi] for d, (lo, hi) in s.differential.items()],
    }


def run_fdt(structures: list[Structure], limit: float, repeat: int = 1
            ) -> tuple[float, int, int] | None:
    """FDT MSO() over the structures: (median total s, MSO count, runs); None past ``limit`` s.

    The subprocess repeats the whole set ``repeat`` times; when the time limit cuts it after
    at least one complete run, the runs it finished count.
    """
    with tempfile.TemporaryDirectory() as tmp:
        case_file = Path(tmp) / "cases.json"
        case_file.write_text(json.dumps([_fdt_case(s) for s in structures]), encoding="utf-8")
        try:
            proc = subprocess.run([sys.executable, "-c", _FDT_SCRIPT, str(case_file),
                                   str(repeat)], capture_output=True, text=True, timeout=limit,
                                  env=dict(os.environ), check=True)
            out = proc.stdout
        except subprocess.TimeoutExpired as exc:
            out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
    lines = [ln for ln in out.strip().splitlines() if ln.startswith("[")]
    if not lines:
        return None
    runs, n = json.loads(lines[-1])
    return statistics.median(runs), n, len(runs)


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


SPARSE = {"n_unknown": 12, "n_known": 5, "n_equations": 17, "n_faults": 6}
DENSE = {"n_unknown": 10, "n_known": 5, "n_equations": 20}


def _load() -> str:
    return f"{os.getloadavg()[0]:.1f}"


SCALE_HEADING = "## bench/bench_structural.py --scale: full structural analysis at scale"
SCALE_FROM = 26000
SCALE_EQUATIONS = 26
SCALE_RANGE = (4000, 23000)


def scale_family(n: int = 8) -> list[Model]:
    """Family C: ``random_model(seed, **DENSE)`` for seeds 26000, 26001..., keeping the first
    ``n`` whose structure has exactly 26 equations (20 model equations and 6 differential
    constraints) and 4,000 to 23,000 MSO sets (seeds 26001 26006 26013 26014 26025 26044
    26097 26100)."""
    out = []
    seed = SCALE_FROM
    while len(out) < n:
        m = random_model(seed, **DENSE)
        s = structure_of(m)
        if len(s.equations) == SCALE_EQUATIONS:
            count = len(find_mso_masks(s.incidence))
            if SCALE_RANGE[0] <= count <= SCALE_RANGE[1]:
                out.append(m)
        seed += 1
    return out


def _full_json(model: Model) -> int:
    """What ``analyze --mode structural --json FILE`` computes and writes; returns bytes."""
    r = analyze_structural(model)
    n = 0
    with open(os.devnull, "w", encoding="utf-8") as f:
        for chunk in r.json_chunks():
            n += len(chunk)
            f.write(chunk)
        f.write("\n")
    return n + 1


def _reference_json(model: Model) -> int:
    from spacecraft_fdi.analysis.structural import analyze_structural_reference

    r = analyze_structural_reference(model)
    text = json.dumps(r.to_json(), indent=2) + "\n"
    with open(os.devnull, "w", encoding="utf-8") as f:
        f.write(text)
    return len(text)


_FDT_E2E = r"""
import json, sys
import numpy as np
import faultdiagnosistoolbox as fdt
c = json.load(open(sys.argv[1]))
X = np.zeros((c["ne"], c["nx"]), dtype=np.int64)
for i, row in enumerate(c["rows"]):
    for j in row:
        X[i, j] = 1
for d, lo, hi in c["diff"]:
    X[d, lo] = 2
    X[d, hi] = 3
print(len(fdt.DiagnosisModel({"type": "MatrixStruc", "X": X, "F": [], "Z": []}).MSO()))
"""


def _end_to_end(models: list[Model], structs: list[Structure]) -> list[tuple[float, float]]:
    """Per model, wall time of one process each: ``spacecraft-fdi analyze FILE --mode
    structural --json OUT`` (start-up, model file, analysis, JSON) and a Python process that
    imports FDT, builds its model from the structure and runs ``MSO()``; interleaved."""
    import yaml

    from spacecraft_fdi.analysis.structure.samples import model_dict

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for m, st in zip(models, structs, strict=True):
            path = Path(tmp) / f"{m.name}.yaml"
            path.write_text(yaml.safe_dump(model_dict(m), sort_keys=False), encoding="utf-8")
            case = Path(tmp) / f"{m.name}.fdt.json"
            case.write_text(json.dumps(_fdt_case(st)), encoding="utf-8")
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "spacecraft_fdi", "analyze", str(path),
                            "--mode", "structural", "--json", str(Path(tmp) / "out.json")],
                           check=True, capture_output=True, env=dict(os.environ))
            ours = time.perf_counter() - t
            t = time.perf_counter()
            subprocess.run([sys.executable, "-c", _FDT_E2E, str(case)], check=True,
                           capture_output=True, env=dict(os.environ))
            out.append((ours, time.perf_counter() - t))
    return out


def digests(out: Path) -> int:
    """Write ``sha256 size argv`` of each ``analyze --mode structural`` output; return count."""
    import contextlib
    import hashlib
    import io

    import yaml

    from spacecraft_fdi.analysis.structure.samples import model_dict
    from spacecraft_fdi.cli import main as cli_main
    from spacecraft_fdi.resources import packaged_model_path

    models_dir = packaged_model_path().parent
    cases: list[list[str]] = []
    for name, levels in (("deep_space_probe", ("assembly", "subsystem", "system", "full")),
                         ("skewed_gyros", ("gyros", "attitude", "system"))):
        for lv in levels:
            cases += [[str(models_dir / f"{name}.yaml"), "--level", lv, "--causality", c]
                      for c in ("der", "int", "mixed")]
    randoms: list[Model] = [random_model(s) for s in (0, 3, 7, 11, 42)]
    randoms += [random_model(s, **DENSE) for s in (7001, 7005)]
    randoms += [random_model(s, n_unknown=14, n_known=5, n_equations=26, p_derivative=0.0)
                for s in (26000, 26002)]
    randoms += [random_model(s, n_unknown=16, n_known=5, n_equations=26)
                for s in (26000, 26007)]
    randoms.append(copies(load_model().restrict("system"), 2, coupled=True))
    lines = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, m in enumerate(randoms):
            path = Path(tmp) / f"m{k:02d}_{m.name}.yaml"
            path.write_text(yaml.safe_dump(model_dict(m), sort_keys=False), encoding="utf-8")
            cases += [[str(path), "--causality", c] for c in ("der", "int", "mixed")]
        for case in cases:
            for js in (["--json", "-"], []):
                argv = ["analyze", case[0], "--mode", "structural", *case[1:], *js]
                buf = io.StringIO()
                with contextlib.redirect_stdout(buf):
                    rc = cli_main(argv)
                data = buf.getvalue().encode()
                shown = [Path(a).name if a.startswith((tmp, str(models_dir))) else a
                         for a in argv]
                lines.append(f"{hashlib.sha256(data).hexdigest()} {len(data):9d} rc={rc} "
                             + " ".join(shown))
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return len(lines)


def _timed(fn: Callable[[], object]) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def scale_main(args: argparse.Namespace) -> None:
    """The analysis-at-scale section (issue 26)."""
    models = scale_family()
    structs = [structure_of(m) for m in models]
    counts = [len(find_mso_masks(s.incidence)) for s in structs]
    sizes = [_full_json(m) for m in models]          # warm-up, and the JSON sizes
    print(f"family C: {[m.name for m in models]}, {sum(counts)} MSO sets", flush=True)
    per_model: dict[str, list[list[float]]] = {"search": [], "full": [], "fdt": []}
    rounds = []
    for k in range(args.rounds):
        load0 = _load()
        search = [_timed(lambda s=s: find_mso_masks(s.incidence)) for s in structs]
        full = [_timed(lambda m=m: _full_json(m)) for m in models]
        fdt = []
        for s, n in zip(structs, counts, strict=True):
            res = run_fdt([s], args.limit, repeat=1)
            if res is None:
                raise SystemExit(f"FDT did not finish within {args.limit:g} s")
            if res[1] != n:
                raise SystemExit(f"FDT found {res[1]} MSO sets, we found {n}")
            fdt.append(res[0])
        search2 = [_timed(lambda s=s: find_mso_masks(s.incidence)) for s in structs]
        full2 = [_timed(lambda m=m: _full_json(m)) for m in models]
        load1 = _load()
        search = [min(a, b) for a, b in zip(search, search2, strict=True)]
        full = [min(a, b) for a, b in zip(full, full2, strict=True)]
        per_model["search"].append(search)
        per_model["full"].append(full)
        per_model["fdt"].append(fdt)
        rounds.append((k + 1, load0, load1, sum(search), sum(full), sum(fdt)))
        print(rounds[-1], flush=True)
    print("reference (record by record, before) ...", flush=True)
    load_ref = _load()
    ref = [_timed(lambda m=m: _reference_json(m)) for m in models]
    load_ref1 = _load()
    print("end to end (one process per model) ...", flush=True)
    load_e2e = _load()
    e2e = _end_to_end(models, structs)
    load_e2e1 = _load()

    def med(key: str, i: int) -> float:
        return statistics.median(r[i] for r in per_model[key])

    lines = [SCALE_HEADING, ""]
    lines.append(
        f"Python {platform.python_version()}, {os.cpu_count()} cores shared with other "
        "helpers' jobs. Family C (`scale_family()`): `random_model(seed, n_unknown=10, "
        "n_known=5, n_equations=20)` (family B's generator) for seeds 26000, 26001..., keeping "
        "the first eight whose structure has exactly 26 equations (20 model equations + 6 "
        "differential constraints) and 4,000-23,000 MSO sets. \"ours full\" = everything "
        "`spacecraft-fdi analyze --mode structural --json FILE` does after loading the model, "
        "in process: structure, MSO sets, der/int causality of every set, fault and "
        "known-signal sets, detectability, isolability, ambiguity groups, DM, and the JSON "
        "document streamed to /dev/null. \"search\" = `find_mso_masks` (C engine). FDT "
        "0.12.5 = bare `DiagnosisModel.MSO()` on the same structures (`MatrixStruc`), one "
        "subprocess per model, its time measured inside the subprocess (no import or start-up "
        f"counted). {args.rounds} rounds, interleaved: ours (search, full), then FDT, then "
        "ours again (the better of our two runs in the round); medians over rounds. "
        "\"before\" = the record-by-record path this replaced (`analyze_structural_reference` "
        "+ `json.dumps(result.to_json(), indent=2)`, the same bytes), once.")
    lines.append("")
    lines.append("| round | load (1-min) before / after | ours search | ours full | FDT MSO() |")
    lines.append("|---:|---|---:|---:|---:|")
    for k, l0, l1, a, b, c in rounds:
        lines.append(f"| {k} | {l0} / {l1} | {_fmt(a, 0)} | {_fmt(b, 0)} | {_fmt(c, 0)} |")
    lines.append("")
    lines.append("| model | equations | MSOs | JSON | ours search | ours full | FDT MSO() | "
                 "search speedup | full speedup | before (full) |")
    lines.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    tot = {"search": 0.0, "full": 0.0, "fdt": 0.0}
    for i, (m, s) in enumerate(zip(models, structs, strict=True)):
        a, b, c = med("search", i), med("full", i), med("fdt", i)
        tot["search"] += a
        tot["full"] += b
        tot["fdt"] += c
        lines.append(f"| {m.name} | {len(s.equations)} | {counts[i]} | {sizes[i] / 1e6:.1f} MB "
                     f"| {_fmt(a, 0)} | {_fmt(b, 0)} | {_fmt(c, 0)} | {c / a:.0f}x | "
                     f"{c / b:.1f}x | {_fmt(ref[i], 0)} |")
    s_ratio, f_ratio = tot["fdt"] / tot["search"], tot["fdt"] / tot["full"]
    lines.append(f"| **family C** | | **{sum(counts)}** | {sum(sizes) / 1e6:.0f} MB | "
                 f"**{_fmt(tot['search'], 0)}** | **{_fmt(tot['full'], 0)}** | "
                 f"**{_fmt(tot['fdt'], 0)}** | **{s_ratio:.0f}x** | **{f_ratio:.1f}x** | "
                 f"{_fmt(sum(ref), 0)} |")
    lines.append("")
    lines.append(
        f"Goals (issue 26): full analysis faster than FDT's bare `MSO()` on the family: "
        f"{'met' if f_ratio > 1 else 'NOT met'} ({f_ratio:.1f}x); the search alone >= 20x: "
        f"{'met' if s_ratio >= 20 else 'NOT met'} ({s_ratio:.0f}x). Before, the full path took "
        f"{_fmt(sum(ref), 0)} (load {load_ref} / {load_ref1}), "
        f"{sum(ref) / tot['full']:.0f}x the bulk path. Per-model figures are medians over the "
        "rounds, so the rows need not add up to a round's sum.")
    lines.append("")
    e_ours, e_fdt = sum(a for a, _ in e2e), sum(b for _, b in e2e)
    lines.append(
        f"End to end, one process per model (load {load_e2e} / {load_e2e1}), interleaved: "
        f"`spacecraft-fdi analyze FILE --mode structural --json OUT` {_fmt(e_ours, 0)} for the "
        f"eight model files (Python start-up, imports, the model file parsed with sympy, the "
        f"analysis, {sum(sizes) / 1e6:.0f} MB of JSON written), against {_fmt(e_fdt, 0)} for "
        "eight Python processes that import FDT, build its model from the structure and run "
        f"`MSO()` ({e_fdt / e_ours:.1f}x). Most of our time per process is start-up and the "
        "model file, not the analysis.")
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(SCALE_HEADING, section)
        print(f"updated {RESULTS}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limit", type=float, default=150.0, help="FDT time limit per case, s")
    parser.add_argument("--random", type=int, default=50, help="number of sparse random models")
    parser.add_argument("--dense", type=int, default=12, help="number of dense random models")
    parser.add_argument("--repeat", type=int, default=5, help="repeats (medians reported)")
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    parser.add_argument("--scale", action="store_true",
                        help="only the analysis-at-scale section (family C, issue 26)")
    parser.add_argument("--rounds", type=int, default=3, help="--scale: interleaved rounds")
    parser.add_argument("--digests", type=Path, default=None, metavar="OUT",
                        help="only write the sha256 of every analyze --mode structural output")
    args = parser.parse_args()
    if args.digests is not None:
        print(f"{digests(args.digests)} outputs -> {args.digests}")
        return
    if args.scale:
        scale_main(args)
        return

    system = load_model().restrict("system")
    # (name, models, goal as a minimum speedup over FDT, run the full analysis)
    cases: list[tuple[str, list[Model], float | None, bool]] = []
    for k in (1, 2, 3, 5, 10):
        cases.append((f"{k} independent cop{'y' if k == 1 else 'ies'}",
                      [system if k == 1 else copies(system, k)], 100.0 if k >= 2 else None,
                      True))
    cases.append(("2 copies coupled by one equation", [copies(system, 2, coupled=True)], 100.0,
                  True))
    cases.append((f"A: {args.random} sparse random models (sum)",
                  [random_model(7000 + i, **SPARSE) for i in range(args.random)], 2.0, True))
    cases.append((f"B: {args.dense} dense random models (sum)",
                  [random_model(7000 + i, **DENSE) for i in range(args.dense)], 2.0, False))

    load_before = _load()
    rows = []
    fdt_dead = False
    for name, models, goal, with_full in cases:
        structs = [structure_of(m) for m in models]
        n_msos = sum(len(find_mso_masks(s.incidence)) for s in structs)
        nodes = sum(count_search_nodes(s.incidence)[1] for s in structs)
        n_eq = sum(len(s.equations) for s in structs)
        repeat = args.repeat if n_msos < 50_000 else 3
        ours = _median(lambda structs=structs: [find_mso_masks(s.incidence) for s in structs],
                       repeat)
        py_repeat = 1 if n_msos > 50_000 else 3
        pure = _median(lambda structs=structs: [find_mso_masks(s.incidence, engine="python")
                                                for s in structs], py_repeat)
        full = (_median(lambda models=models: [analyze_structural(m) for m in models],
                        max(1, repeat - 2)) if with_full else None)
        is_copies = "independent" in name
        fdt_res = None
        note = ""
        if is_copies and fdt_dead:
            note = " (not run)"
        else:
            print(f"FDT: {name} ...", flush=True)
            fdt_res = run_fdt(structs, args.limit, repeat=3)
            if fdt_res is None and is_copies:
                fdt_dead = True
        if fdt_res is not None and fdt_res[1] != n_msos:
            raise SystemExit(f"{name}: FDT found {fdt_res[1]} MSO sets, we found {n_msos}")
        fdt_t = fdt_res[0] if fdt_res else None
        fdt_txt = _fmt(fdt_t, args.limit, note)
        if fdt_res is not None and fdt_res[2] > 1:
            fdt_txt += f" (med. of {fdt_res[2]})"
        if fdt_t is None:
            ratio = args.limit / ours
            speed = f"> {ratio:.0f}x"
        else:
            ratio = fdt_t / ours
            speed = f"{ratio:.0f}x" if ratio >= 10 else f"{ratio:.1f}x"
        pure_ratio = (fdt_t if fdt_t is not None else args.limit) / pure
        pure_speed = ((">" if fdt_t is None else "")
                      + (f"{pure_ratio:.0f}x" if pure_ratio >= 10 else f"{pure_ratio:.2f}x"))
        if goal is None:
            verdict = "-"
        else:
            verdict = f">= {goal:g}x: {'met' if ratio >= goal else 'NOT met'}"
        rows.append(f"| {name} | {n_eq} | {n_msos} | {nodes} | {_fmt(ours, args.limit)} | "
                    f"{_fmt(pure, args.limit)} | "
                    f"{_fmt(full, args.limit) if full is not None else '(not run)'} | "
                    f"{fdt_txt} | {speed} | {pure_speed} | {verdict} |")
        print(rows[-1], flush=True)
    load_after = _load()

    from spacecraft_fdi.analysis.structure.mso import native_available
    lines = [HEADING, ""]
    lines.append(
        f"Python {platform.python_version()}, {os.cpu_count()} cores shared with other "
        f"engineers' jobs (1-min load average {load_before} before, {load_after} after: "
        "timings are noisy, so every figure is a median). Ours: median of "
        f"{args.repeat} runs after a warm-up (3 above 50,000 MSO sets; pure Python: 3, or 1 "
        "above 50,000). FDT 0.12.5: `DiagnosisModel.MSO()` in a subprocess, the whole case "
        f"repeated 3 times, median (limit {args.limit:g} s per case; after a timeout larger k "
        "are not run). \"native\" = `find_mso_masks` with the default engine (the C "
        f"extension `_msoc`, built: {native_available()}); \"pure Python\" = "
        "`engine=\"python\"`; \"ours full\" = `analyze_structural` (structure, DM, every MSO "
        "with der/int/mixed causality, detectability, isolability). Goals (issue 15): >= 2x "
        "FDT on both random families, still >= 100x on the composed models (issue 4: >= 100x "
        "at 2 independent copies, linear growth in k). Families (`random_model`, seeds "
        f"7000...): A = {SPARSE}, B = {DENSE} (denser: about twice the redundancy, 84 to "
        "32,000 MSO sets per model).")
    lines.append("")
    lines.append("| case | equations | MSOs | search nodes | ours MSO native | ours MSO pure "
                 "Python | ours full | FDT MSO() | speedup native | speedup pure Python "
                 "| goal |")
    lines.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    lines += rows
    lines.append("")
    lines.append(
        "Search nodes: Krysander-search nodes of the default engine (graph components and "
        "cut unknowns first in Python; with the native engine a block of up to 64 equations "
        "goes to the C search whole, which splits matroid components at every node). Where "
        "FDT finishes, its MSO count equals ours (checked in the run; the tests compare the "
        "sets, test_analysis_structural_random.py and test_analysis_structural_engines.py). "
        "What makes the "
        "difference on random models: (1) a branch whose must-keep equations are dependent "
        "is settled at once (it holds no MSO, or exactly that set), which removes most of the "
        "dead branches that Krysander's algorithm and FDT walk (family B seeds 7000-7005: "
        "423,229 nodes for 59,973 MSO sets in the previous search, 54,541 now in pure "
        "Python); (2) the search runs in C on 64-bit masks. The pure-"
        "Python path (no compiler at install, or a block above 64 equations) keeps (1).")
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
