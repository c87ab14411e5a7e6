# SPDX-License-Identifier: Apache-2.0
"""Benchmark ARR selection: exact ILP (HiGHS) against the paper's BPSO and a greedy baseline.

Usage::

    python bench/bench_selection.py [--no-write] [--quick]

Measures, and writes its section of ``bench/RESULTS.md`` (other sections are kept):

1. the packaged model's ARR sets (paper and complete modes; structural if available);
2. composed models: k independent copies of the paper's / complete mode's ARR sets (up to 200
   ARRs; the ILP splits them into independent blocks);
3. ILP time against size on random signature matrices (up to 200 ARRs), sparse and dense;
4. the objective of ILP, BPSO and greedy on 50 seeded random signature matrices.

Goals: ILP selection <= 1 s for up to 200 ARRs (issue 4), proven optimal, dense covers included,
with the proven gap reported when a time limit is hit (issue 15); ILP never worse than BPSO. The
solver comparison (3b) runs HiGHS without and with this package's code cuts, CP-SAT when
OR-Tools is installed (``pip install ortools``; not a dependency: HiGHS is kept, see
docs/selection.md), and the exact code search (selection/exact.py) that ``select_arrs`` runs.
``time_s`` is the whole ``select_arrs`` call (matrices, solve, diagnosability check).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

from results import RESULTS, write_section

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.selection import select_arrs
from spacecraft_fdi.selection.synthetic import random_arrs

HEADING = "## bench/bench_selection.py: ARR selection (ILP, BPSO, greedy)"


def _copies(arrs: list[Arr], faults: tuple[str, ...], k: int) -> tuple[list[Arr], tuple[str, ...]]:
    out = [Arr(f"{a.id}_{c}", a.equations, tuple(f"{f}_{c}" for f in a.faults), a.known)
           for c in range(k) for a in arrs]
    return out, tuple(f"{f}_{c}" for c in range(k) for f in faults)


def _model_sets() -> dict[str, tuple[list[Arr], tuple[str, ...]]]:
    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.model import load_model

    model = load_model()
    sets = {}
    for mode in ("paper", "complete", "structural"):
        try:
            res = analyze(model, mode=mode)
        except Exception as exc:  # report, keep benchmarking
            print(f"{mode} mode unavailable: {type(exc).__name__}: {exc}")
            continue
        sets[mode] = (list(res.arrs), tuple(res.faults))
    return sets


def _program(family: str, n: int, seed: int):
    """(covering matrix, rank, cuts, signatures) of one random instance, as select_arrs
    builds them (signatures: the ARRs x faults matrix the exact code search reads)."""
    import numpy as np

    from spacecraft_fdi.analysis.signature import signature_matrix
    from spacecraft_fdi.selection.bounds import code_bound_cuts
    from spacecraft_fdi.selection.cover import directional_matrices, reduce_rows

    if family == "sparse":
        arrs, faults = random_arrs(n_arrs=n, n_faults=12, support=(1, 4), seed=seed)
    else:
        arrs, faults = random_arrs(n_arrs=n, n_faults=20, density=0.3, seed=seed)
    _, _, m3, _ = directional_matrices(arrs, faults)
    h = signature_matrix(arrs, faults)
    cuts = code_bound_cuts(h, directional=True)
    return reduce_rows(m3), np.arange(len(arrs)), cuts, h


def _cpsat_count(a, rank, cuts, limit: float) -> tuple[float, bool, int, int]:
    """CP-SAT (OR-Tools) on the same presolved program with the same cuts: stage 1 only.

    Returns (s, proven, count, bound), s from after the presolve (solve_ilp's: dominated
    columns and rows, forced columns) as solve_ilp's ``stage1_s``; 2 workers (the cores).
    """
    import numpy as np
    from ortools.sat.python import cp_model

    from spacecraft_fdi.selection.cover import reduce_rows
    from spacecraft_fdi.selection.solvers import reduce_columns

    keep = reduce_columns(a, rank)
    sub = reduce_rows(a[:, keep])
    single = sub.sum(axis=1) == 1
    forced = np.unique(np.argmax(sub[single], axis=1)) if single.any() else np.zeros(0, int)
    if len(forced):
        sub = sub[~sub[:, forced].any(axis=1)]
    t0 = time.perf_counter()   # like solve_ilp's stage1_s: after the presolve
    model = cp_model.CpModel()
    x = [model.NewBoolVar(f"x{j}") for j in range(sub.shape[1])]
    for j in forced:
        model.Add(x[int(j)] == 1)
    for row in sub:
        model.AddBoolOr([x[int(j)] for j in np.flatnonzero(row)])
    for mask, rhs in cuts:
        model.Add(sum(x[j] for j in np.flatnonzero(mask[keep])) >= rhs)
    model.Minimize(sum(x))
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = max(limit - (time.perf_counter() - t0), 0.01)
    solver.parameters.num_workers = 2
    status = solver.Solve(model)
    found = status in (cp_model.OPTIMAL, cp_model.FEASIBLE)
    return (time.perf_counter() - t0, status == cp_model.OPTIMAL,
            int(solver.ObjectiveValue()) if found else -1, int(solver.BestObjectiveBound()))


def _solver_comparison(*, seeds: range, limit: float) -> list[str]:
    """Stage 1 (the proven count) on identical programs: four ways, 200 ARRs."""
    import statistics as st

    from spacecraft_fdi.selection import exact
    from spacecraft_fdi.selection.solvers import EXACT_SHARE, solve_ilp

    try:
        import ortools

        cpsat = f"OR-Tools {ortools.__version__} CP-SAT, 2 workers"
    except ImportError:
        cpsat = None
    engine = "in C" if exact.native_available() else "pure Python: C extension not built"
    out = ["", "### Solvers on the same programs (200 ARRs, count stage)", "",
           f"Each instance solved four ways with a {limit:g} s limit, same exact presolve: "
           "**HiGHS** without the code cut (so no bound-size local search either; the descent "
           "after a time-out runs in both); **HiGHS + cuts** (the "
           "Sperner code cut, then a bound-size local search, HiGHS only if that fails); "
           f"**CP-SAT** ({cpsat or 'not installed: pip install ortools'}) with the same cut; "
           f"**exact B&B** (issue 15, what `select_arrs` runs: the exact code search, {engine}, "
           f"on up to {EXACT_SHARE:g} of the limit, then HiGHS + cuts only if it stops on "
           "time). Stage-1 seconds (the proven count; the tie-break stage comes after). "
           "`gap` = count - proven bound when the limit is hit.", "",
           "| family | seed | HiGHS s | HiGHS count (gap) | HiGHS + cuts s | count (gap) | "
           "CP-SAT s | count (gap) | exact B&B s | count (gap) |",
           "|---|---:|---:|---|---:|---|---:|---|---:|---|"]
    times: dict[str, list[float]] = {"highs": [], "cuts": [], "cpsat": [], "exact": []}
    proven = {"highs": 0, "cuts": 0, "cpsat": 0, "exact": 0}

    def ilp_cells(key: str, o) -> list[str]:
        s = float(o.stats["stage1_s"])
        count = int(o.x.sum())
        gap = 0 if o.optimal else (count - o.lower_bound if o.lower_bound is not None else "?")
        times[key].append(s)
        proven[key] += o.optimal
        return [f"{s:.2f}", f"{count} ({gap})"]

    for family in ("sparse", "dense"):
        for seed in seeds:
            a, rank, cuts, h = _program(family, 200, seed)
            cells = []
            for key, use in (("highs", []), ("cuts", cuts)):
                cells += ilp_cells(key, solve_ilp(a, rank, time_limit_s=limit, cuts=use))
            if cpsat:
                s, ok, count, bound = _cpsat_count(a, rank, cuts, limit)
                times["cpsat"].append(s)
                proven["cpsat"] += ok
                cells += [f"{s:.2f}", f"{count} ({count - bound})"]
            else:
                cells += ["-", "-"]
            cells += ilp_cells("exact", solve_ilp(a, rank, time_limit_s=limit, cuts=cuts,
                                                  codes=(h, "directional")))
            out.append(f"| {family} | {seed} | " + " | ".join(cells) + " |")
            print(out[-1], flush=True)
    n = len(times["highs"])
    summary = [f"HiGHS {proven['highs']}/{n} proven, median {st.median(times['highs']):.2f} s",
               f"HiGHS + cuts {proven['cuts']}/{n}, median {st.median(times['cuts']):.2f} s"]
    if cpsat:
        summary.append(f"CP-SAT {proven['cpsat']}/{n}, median "
                       f"{st.median(times['cpsat']):.2f} s")
    summary.append(f"exact B&B {proven['exact']}/{n}, median "
                   f"{st.median(times['exact']):.2f} s, max {max(times['exact']):.2f} s")
    out += ["", "Summary: " + "; ".join(summary) + "."]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    parser.add_argument("--quick", action="store_true", help="fewer instances (smoke run)")
    args = parser.parse_args()
    import scipy
    import scipy.optimize

    lines = [HEADING, "",
             f"`python bench/bench_selection.py` (Python {platform.python_version()}, scipy "
             f"{scipy.__version__} / HiGHS, 2 cores shared with other engineers' jobs: 1-min "
             f"load average {os.getloadavg()[0]:.1f} at the start, so times are noisy). "
             "Criterion: directional (default; implies the paper's pairwise rows). Times are "
             "the whole `select_arrs` call, one run per instance; tables over instances give "
             "medians. Goals: ILP <= 1 s for up to 200 ARRs, proven optimal, dense covers "
             "included (issue 15), gap reported otherwise; ILP never worse than BPSO.", ""]

    # 1. the packaged model
    sets = _model_sets()
    lines += ["### Packaged model (deep_space_probe, default level)", "",
              "| mode | ARRs | solver | selected | count | optimal | ms |",
              "|---|---:|---|---|---:|---|---:|"]
    for mode, (arrs, faults) in sets.items():
        for solver in ("ilp", "bpso", "greedy"):
            r = select_arrs(arrs, faults, solver=solver, seed=0)
            sel = " ".join(r.selected) if r.count <= 10 else f"{r.count} ARRs"
            lines.append(f"| {mode} | {len(arrs)} | {solver} | {sel} | {r.count} | "
                         f"{r.optimal} | {r.time_s * 1e3:.1f} |")
    print("\n".join(lines))

    # 2. composed models
    lines += ["", "### Composed models: k independent copies", "",
              "| base | k | ARRs | faults | ILP count | optimal | blocks | ILP ms | BPSO count |"
              " greedy count |", "|---|---:|---:|---:|---:|---|---:|---:|---:|---:|"]
    for mode, ks in (("paper", (1, 5, 10, 25)), ("complete", (1, 2, 4, 8)),
                     ("structural", (1, 2, 3))):
        if mode not in sets:
            continue
        base, bf = sets[mode]
        for k in ks:
            arrs, faults = _copies(base, bf, k)
            if len(arrs) > 200:
                break
            r = select_arrs(arrs, faults)
            b = select_arrs(arrs, faults, solver="bpso", seed=0)
            g = select_arrs(arrs, faults, solver="greedy")
            lines.append(f"| {mode} | {k} | {len(arrs)} | {len(faults)} | {r.count} | "
                         f"{r.optimal} | {r.stats.get('blocks', 0)} + {r.stats.get('forced', 0)}"
                         f" forced | {r.time_s * 1e3:.1f} | {b.count} | {g.count} |")
            print(lines[-1])

    # 3. time against size
    seeds = range(2 if args.quick else 5)
    lines += ["", "### ILP time against size (random signature matrices)", "",
              "sparse: each ARR sensitive to 1-4 of 12 faults; dense: each entry 1 with "
              "probability 0.3, 20 faults. `select_arrs` defaults: the count by the exact code "
              "search (HiGHS if it stops at its share), the tie-break (lowest rank sum at that "
              "count) by the same search's branch and bound, for at most what the count took "
              "(at least 0.5 s). Time limit 10 s; `proven` counts proven optima (the count); "
              "`<= 1 s` counts those proven within 1 s, whole call (the goal); `count s` is "
              "the count stage alone (median, max; `count <= 1 s`: proven by then); "
              "`tie-break` counts proven lowest-rank selections; `gaps` lists count - proven "
              "bound of the unproven ones.",
              "", "| family | ARRs | instances | proven | <= 1 s | median s | max s | "
              "count s | count <= 1 s | tie-break | median count | gaps |",
              "|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---|"]
    total = {"instances": 0, "count": 0, "call": 0, "tie": 0}
    for family in ("sparse", "dense"):
        for n in (25, 50, 100, 200):
            times, counts, proven, fast, gaps = [], [], 0, 0, []
            count_s, count_fast, tie = [], 0, 0
            for seed in seeds:
                if family == "sparse":
                    arrs, faults = random_arrs(n_arrs=n, n_faults=12, support=(1, 4), seed=seed)
                else:
                    arrs, faults = random_arrs(n_arrs=n, n_faults=20, density=0.3, seed=seed)
                r = select_arrs(arrs, faults, time_limit_s=10.0)
                times.append(r.time_s)
                counts.append(r.count)
                proven += r.optimal
                fast += r.optimal and r.time_s <= 1.0
                s1 = float(r.stats.get("stage1_s", 0.0))
                count_s.append(s1)
                count_fast += r.optimal and s1 <= 1.0
                tie += bool(r.stats.get("tie_break_proven"))
                if not r.optimal:
                    gaps.append(str(r.gap))
            lines.append(f"| {family} | {n} | {len(times)} | {proven} | {fast} | "
                         f"{statistics.median(times):.3f} | {max(times):.3f} | "
                         f"{statistics.median(count_s):.3f}, {max(count_s):.3f} | "
                         f"{count_fast} | {tie} | "
                         f"{statistics.median(counts):g} | {' '.join(gaps) or '-'} |")
            print(lines[-1])
            for key, v in (("instances", len(times)), ("count", count_fast), ("call", fast),
                           ("tie", tie)):
                total[key] += v
    met = total["count"] == total["instances"]
    lines += ["", f"Goal (issue 15): the optimum proven within 1 s for covers of up to 200 ARRs, "
              f"dense ones included: the count is proven within 1 s on {total['count']} of "
              f"{total['instances']} instances ({'met' if met else '**not met**'}); the whole "
              f"call, tie-break included, ends within 1 s on {total['call']}; the lowest-rank "
              f"tie-break is proven on {total['tie']}."]

    # 3b. the same reduced programs: HiGHS as before, HiGHS + code cuts + local search, CP-SAT,
    # the exact code search
    lines += _solver_comparison(seeds=range(2 if args.quick else 3), limit=5.0)
    print("\n".join(lines[-12:]))

    # 4. objective on 50 random matrices
    n_inst = 10 if args.quick else 50
    sizes = (20, 50, 100, 200)
    rows = []
    t_start = time.perf_counter()
    for i in range(n_inst):
        n = sizes[i % len(sizes)]
        nf = 8 + (i % 5)
        arrs, faults = random_arrs(n_arrs=n, n_faults=nf, support=(1, 4), seed=100 + i)
        r = select_arrs(arrs, faults, time_limit_s=5.0)
        b = select_arrs(arrs, faults, solver="bpso", seed=i)
        g = select_arrs(arrs, faults, solver="greedy")
        rows.append((n, nf, r.count, r.optimal, r.time_s, b.count, b.time_s, g.count, g.time_s))
    wall = time.perf_counter() - t_start

    def cmp(j: int) -> str:
        better = sum(row[2] < row[j] for row in rows)
        equal = sum(row[2] == row[j] for row in rows)
        worse = sum(row[2] > row[j] for row in rows)
        excess = statistics.mean(row[j] - row[2] for row in rows)
        return f"{better} / {equal} / {worse} | {excess:.2f}"

    lines += ["", f"### Objective on {n_inst} random signature matrices", "",
              f"ARRs cycling {sizes}, 8-12 faults, each ARR sensitive to 1-4 faults (seeds 100.."
              f"{100 + n_inst - 1}); ILP time limit 5 s, BPSO defaults (40 particles, 200 "
              f"iterations, seed = instance index). Wall time {wall:.0f} s.", "",
              "| vs | ILP better / equal / worse | mean extra ARRs |", "|---|---|---:|",
              f"| BPSO | {cmp(5)} |", f"| greedy | {cmp(7)} |", "",
              "| solver | median s | max s | proven optimal |", "|---|---:|---:|---:|",
              f"| ilp | {statistics.median(r[4] for r in rows):.3f} | "
              f"{max(r[4] for r in rows):.3f} | {sum(r[3] for r in rows)} of {len(rows)} |",
              f"| bpso | {statistics.median(r[6] for r in rows):.3f} | "
              f"{max(r[6] for r in rows):.3f} | - |",
              f"| greedy | {statistics.median(r[8] for r in rows):.3f} | "
              f"{max(r[8] for r in rows):.3f} | - |"]
    by_size = []
    for n in sizes:
        sub = [r for r in rows if r[0] == n]
        by_size.append(f"| {n} | {len(sub)} | {sum(r[3] for r in sub)} | "
                       f"{statistics.median(r[4] for r in sub):.3f} | "
                       f"{max(r[4] for r in sub):.3f} | "
                       f"{statistics.mean(r[2] for r in sub):.2f} | "
                       f"{statistics.mean(r[5] for r in sub):.2f} | "
                       f"{statistics.mean(r[7] for r in sub):.2f} |")
    lines += ["", "| ARRs | instances | ILP proven | ILP median s | ILP max s | mean ILP | "
              "mean BPSO | mean greedy |", "|---:|---:|---:|---:|---:|---:|---:|---:|", *by_size]
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")



if __name__ == "__main__":
    main()
