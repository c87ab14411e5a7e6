# SPDX-License-Identifier: Apache-2.0
"""Solvers of the covering program ``min sum(x)  s.t.  A x >= 1,  x in {0,1}^m``.

``A`` is a 0/1 matrix (rows = requirements, columns = ARRs), e.g. the row-reduced ``M3`` of
:mod:`spacecraft_fdi.selection.cover`. ``rank[j]`` is column j's tie-break priority (0 = most
preferred; :func:`spacecraft_fdi.selection.select.select_arrs` ranks by natural ARR-id order).

* :func:`solve_ilp`: exact, scipy.optimize.milp (HiGHS branch and cut), two stages: (1) minimise
  the count, (2) with ``sum(x) <= k*`` fixed, minimise ``sum(rank[j] x_j)`` so that among equal
  counts the lowest ids win. ``optimal`` is true only when stage 1 is proven optimal (by HiGHS,
  by a cover meeting a valid lower bound: see *cuts* below, or by the exact code search of
  :mod:`spacecraft_fdi.selection.exact` when the caller passes ``codes``: stage 1 then runs
  that search first and HiGHS only if it stops on time). After an exact count, stage 2 is
  the exact search's branch and bound on the rank sum too, not HiGHS's
  (:func:`~spacecraft_fdi.selection.exact.lightest_cover`; equal sums: the lexicographically
  first ranks win).

Cuts. The caller may pass valid inequalities ``sum(x[mask]) >= rhs`` that the covering rows do
not imply (:func:`code_bound_cuts` derives them from the fault signatures: the selected ARRs
give every fault a binary code, and keeping directional isolability among t faults needs an
antichain of t codes, hence at least ``antichain_bound(t)`` ARRs that split them -- Sperner's
theorem). They raise HiGHS's root bound (the LP bound of these test-cover programs is weak: 5
where the optimum is 6-9) and, when the greedy cover already meets the bound, stage 1 is
skipped: the count is proven without branching.
* :func:`solve_greedy`: Chvatal's set-cover greedy (most uncovered rows; ties lowest rank), then
  redundancy elimination (drop selected columns, highest rank first, while still feasible).
* :func:`solve_bpso`: binary particle swarm (Kennedy & Eberhart 1997), the paper's method, with
  an inertia weight falling linearly (Shi & Eberhart), a penalty fitness and a final repair.

Every solver returns a feasible ``x`` (bool array) or raises :class:`SelectionError`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spacecraft_fdi.errors import SelectionError
from spacecraft_fdi.selection.bounds import Cut
from spacecraft_fdi.selection.cover import reduce_rows


@dataclass(frozen=True)
class Outcome:
    """What a solver returns.

    Attributes:
        x: Selected columns (bool, length m), feasible.
        optimal: True only when the count is proven minimal.
        lower_bound: A proven lower bound on the count (ILP), else ``None``.
        stats: Solver details (JSON-ready).
    """

    x: np.ndarray
    optimal: bool
    lower_bound: int | None = None
    stats: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class BpsoParams:
    """Binary-PSO parameters (defaults used by ``--solver bpso``).

    Attributes:
        particles: Swarm size.
        iterations: Iterations (the swarm also stops at the time limit).
        inertia: Inertia weight at the first and last iteration (linear in between).
        c1: Cognitive (personal-best) acceleration.
        c2: Social (global-best) acceleration.
        vmax: Velocity clamp; ``P(x_j = 1) = sigmoid(v_j)`` lies in [sigmoid(-vmax), ...].
        p_init: Probability of a 1 in the random initial positions.
    """

    particles: int = 40
    iterations: int = 200
    inertia: tuple[float, float] = (0.9, 0.4)
    c1: float = 2.0
    c2: float = 2.0
    vmax: float = 4.0
    p_init: float = 0.5


def _check(a: np.ndarray, rank: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(a, dtype=np.uint8)
    if a.ndim != 2:
        raise SelectionError(f"cover matrix must be 2-D, got shape {a.shape}")
    rank = np.asarray(rank, dtype=np.int64)
    if rank.shape != (a.shape[1],):
        raise SelectionError(f"rank has shape {rank.shape}, expected ({a.shape[1]},)")
    if a.shape[0] and not np.all(a.any(axis=1)):
        bad = int(np.flatnonzero(~a.any(axis=1))[0])
        raise SelectionError(f"infeasible covering program: row {bad} has no ARR")
    return a, rank


def is_feasible(a: np.ndarray, x: np.ndarray) -> bool:
    """True when every row of ``a`` has a selected column."""
    if a.shape[0] == 0:
        return True
    return bool(np.all(a[:, np.asarray(x, dtype=bool)].any(axis=1)))


def _complete_and_prune(a: np.ndarray, rank: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Greedy completion of the uncovered rows, then redundancy elimination (highest rank first)."""
    x = np.asarray(x, dtype=bool).copy()
    af = a.astype(np.int32)
    uncovered = ~(af[:, x].any(axis=1)) if x.any() else np.ones(a.shape[0], dtype=bool)
    while uncovered.any():
        gains = af[uncovered].sum(axis=0)
        gains[x] = -1
        best = gains.max()
        cands = np.flatnonzero(gains == best)
        j = int(cands[np.argmin(rank[cands])])
        x[j] = True
        uncovered &= ~a[:, j].astype(bool)
    cover = af[:, x].sum(axis=1) if a.shape[0] else np.zeros(0, dtype=np.int32)
    for j in sorted(np.flatnonzero(x), key=lambda c: -rank[c]):
        col = af[:, j]
        if np.all(cover - col >= 1):
            x[j] = False
            cover = cover - col
    return x


def reduce_columns(a: np.ndarray, rank: np.ndarray) -> np.ndarray:
    """Indices of the columns kept after rank-safe dominance, alternating with row reduction.

    Column j is dropped when another column k covers every row j covers and ``rank[k] <
    rank[j]``: any selection using j stays feasible, no larger and of lower rank sum with k
    instead. Columns covering no row are dropped. Exact for the count and for the tie-break.
    """
    keep = np.arange(a.shape[1])
    sub = a
    for _ in range(20):
        cols = sub.T.astype(np.float32)
        outside = cols @ (1.0 - cols).T  # outside[j, k]: rows j covers and k does not
        r = rank[keep]
        dominated = (outside == 0.0) & (r[None, :] < r[:, None])
        drop = dominated.any(axis=1) | ~sub.any(axis=0)
        if not drop.any():
            break
        keep = keep[~drop]
        sub = reduce_rows(sub[:, ~drop])
    return keep


def cover_of_size(a: np.ndarray, k: int, *, steps: int = 3000, restart: int = 300,
                  seed: int = 0, deadline: float | None = None) -> np.ndarray | None:
    """Look for a cover with ``k`` columns: min-conflicts local search (seeded, deterministic).

    Start from a randomised greedy choice of ``k`` columns; each step picks an uncovered row
    at random and swaps one selected column for one of that row's columns, the swap leaving
    the fewest uncovered rows (random tie-break, a 5-step tabu on the column dropped); a new
    start every ``restart`` steps. Returns the cover (bool over columns) or ``None`` after
    ``steps`` steps in all (or at ``deadline``,
    ``time.perf_counter()`` s). Used to reach a proven lower bound: finding no cover proves
    nothing.
    """
    if k <= 0 or k > a.shape[1]:
        return None
    rng = np.random.default_rng(seed)
    af = a.astype(np.int32)
    cols_of_row = [np.flatnonzero(row) for row in a]
    done = 0
    while done < steps:
        run = min(restart, steps - done)
        x = _min_conflicts(af, cols_of_row, k, rng, run, deadline)
        if x is not None:
            return x
        if deadline is not None and time.perf_counter() > deadline:
            return None
        done += run
    return None


def _min_conflicts(af: np.ndarray, cols_of_row: list[np.ndarray], k: int,
                   rng: np.random.Generator, steps: int, deadline: float | None
                   ) -> np.ndarray | None:
    """One run of :func:`cover_of_size` from a fresh randomised greedy start."""
    r, m = af.shape
    x = np.zeros(m, dtype=bool)
    cover = np.zeros(r, dtype=np.int32)
    for _ in range(k):
        gains = af[cover == 0].sum(axis=0)
        gains[x] = -1
        j = int(rng.choice(np.flatnonzero(gains == gains.max())))
        x[j] = True
        cover += af[:, j]
    tabu = np.zeros(m, dtype=np.int64)
    for step in range(steps):
        uncovered = cover == 0
        if not uncovered.any():
            return x
        if deadline is not None and time.perf_counter() > deadline:
            return None
        cin = cols_of_row[int(rng.choice(np.flatnonzero(uncovered)))]
        best: tuple[int, int] | None = None
        best_v = np.inf
        for jo in np.flatnonzero(x):
            if tabu[jo] > step:
                continue
            after = uncovered | ((cover == 1) & (af[:, jo] == 1))
            v = after.sum() - af[after][:, cin].sum(axis=0) + 0.5 * rng.random(len(cin))
            i = int(np.argmin(v))
            if v[i] < best_v:
                best_v, best = float(v[i]), (int(jo), int(cin[i]))
        if best is None:
            continue
        jo, ji = best
        x[jo] = False
        cover -= af[:, jo]
        x[ji] = True
        cover += af[:, ji]
        tabu[jo] = step + 5
    return x if not (cover == 0).any() else None


def solve_greedy(a: np.ndarray, rank: np.ndarray) -> Outcome:
    """Set-cover greedy with redundancy elimination (deterministic)."""
    a, rank = _check(a, rank)
    x = _complete_and_prune(a, rank, np.zeros(a.shape[1], dtype=bool))
    return Outcome(x=x, optimal=a.shape[0] == 0, stats={})


def blocks(a: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Independent blocks of a covering matrix: ``(rows, columns)`` index arrays.

    Rows and columns are connected when the column covers the row; each connected component is
    a separate covering program (e.g. one per spacecraft copy in a composed model), ordered by
    its first column.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    r, m = a.shape
    ri, ci = np.nonzero(a)
    n = r + m
    graph = coo_matrix((np.ones(len(ri)), (ri, r + ci)), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    out = []
    for comp in np.unique(label[r:]):
        rows = np.flatnonzero(label[:r] == comp)
        cols = np.flatnonzero(label[r:] == comp)
        if len(rows):
            out.append((rows, cols))
    out.sort(key=lambda rc: int(rc[1][0]))
    return out


EXACT_SHARE = 0.5
"""Share of the time limit the exact code search (:mod:`~spacecraft_fdi.selection.exact`)
may use on a block before HiGHS takes over with the rest."""
TIE_BREAK_MIN_S = 0.5
"""Least time of a block's tie-break when ``tie_break_s`` is not given (it gets what the count
took, at least this)."""


def _exact_stage1(a: np.ndarray, h: np.ndarray, directional: bool, xg: np.ndarray, lo: int,
                  deadline: float, t_start: float, time_limit: float) -> tuple[np.ndarray, Any]:
    """Count stage by the exact code search: ``(best cover, exact.Result)``.

    Iterative deepening from the cut bound ``lo`` up to the greedy cover's size, within
    :data:`EXACT_SHARE` of the time limit.
    """
    from spacecraft_fdi.selection import exact

    until = min(deadline, t_start + EXACT_SHARE * time_limit)
    res = exact.min_cover(a, h, directional=directional, lo=lo, k_hi=int(xg.sum()),
                          time_limit_s=max(until - time.perf_counter(), 0.0))
    return (res.x if res.x is not None else xg), res


def _ilp_block(a: np.ndarray, rank: np.ndarray, deadline: float,
               cuts: Sequence[Cut] = (), *, codes: tuple[np.ndarray, bool] | None = None,
               time_limit: float = 10.0, tie_break_s: float | None = None
               ) -> tuple[np.ndarray, bool, int | None, dict[str, Any]]:
    """Two-stage ILP on one block (columns already reduced); ``x`` over its columns.

    ``cuts`` are valid inequalities over the block's columns (see :func:`code_bound_cuts`).
    ``codes``: ``(h, directional)``, the block columns' fault signatures (columns x faults)
    when the rows are code conditions: the count stage then runs the exact code search first
    (:mod:`~spacecraft_fdi.selection.exact`); HiGHS only if it stops on time, with its bound.
    """
    from scipy.optimize import Bounds, LinearConstraint, milp

    m = a.shape[1]
    if m == 1:
        return np.ones(1, dtype=bool), True, 1, {"stage1_s": 0.0, "tie_break_proven": True}
    t0 = time.perf_counter()
    cover = LinearConstraint(a.astype(float), lb=1.0, ub=np.inf)
    extra = [LinearConstraint(mask.astype(float)[None, :], lb=float(rhs), ub=np.inf)
             for mask, rhs in cuts]
    cut_bound = max((rhs for _, rhs in cuts), default=0)
    integrality = np.ones(m)
    bounds = Bounds(0.0, 1.0)
    xg = _complete_and_prune(a, rank, np.zeros(m, dtype=bool))
    stats: dict[str, Any] = {"cut_bound": cut_bound} if cuts else {}
    exact_done = False
    if codes is not None:
        xe, res = _exact_stage1(a, codes[0], codes[1], xg, cut_bound, deadline, t0,
                                time_limit)
        stats.update(res.stats())
        if res.status != "unknown":
            exact_done = True
            xg = xe
        elif res.lower_bound > cut_bound:
            # the proven bound as a cut (every cover has at least that many columns)
            extra.append(LinearConstraint(np.ones((1, m)), lb=float(res.lower_bound),
                                          ub=np.inf))
            cut_bound = res.lower_bound
    if exact_done:
        x, k, optimal, bound = xg, int(xg.sum()), True, float(xg.sum())
        stats.update({"stage1_status": "exact code search", "stage1_nodes": 0})
    else:
        if cut_bound and int(xg.sum()) > cut_bound:
            # A cover of the bound's size proves the count at once: look for one (bounded effort).
            xl = cover_of_size(a, cut_bound, steps=1500, deadline=deadline)
            if xl is not None:
                xg = _complete_and_prune(a, rank, xl)
                stats["incumbent"] = "local search"
        if int(xg.sum()) <= cut_bound:
            # The greedy cover meets a valid lower bound: the count is proven, no branching.
            x, k, optimal, bound = xg, int(xg.sum()), True, float(cut_bound)
            stats.update({"stage1_status": "a cover meets the cut bound", "stage1_nodes": 0})
        else:
            # 15% of the time left is kept for a local-search descent should HiGHS stop on time
            left = max(deadline - time.perf_counter(), 1e-3)
            res1 = milp(np.ones(m), constraints=[cover, *extra], integrality=integrality,
                        bounds=bounds, options={"time_limit": 0.85 * left, "disp": False})
            stats.update({"stage1_status": res1.message,
                          "stage1_nodes": int(getattr(res1, "mip_node_count", 0) or 0)})
            optimal = res1.status == 0
            bound = getattr(res1, "mip_dual_bound", None)
            if res1.x is None:
                x = np.zeros(m, dtype=bool)
                k = m + 1
            else:
                x = np.round(res1.x).astype(bool)
                k = int(x.sum())
            if not optimal:  # time limit: never return worse than the greedy cover
                if int(xg.sum()) < k or not is_feasible(a, x):
                    x, k = xg, int(xg.sum())
                    stats["incumbent"] = "greedy"
                floor = max(cut_bound, int(np.ceil(bound - 1e-6))
                            if bound is not None and np.isfinite(bound) else 0)
                # descent: a cover with one ARR fewer, while the time lasts (dense covers: HiGHS's
                # incumbent is often 1-2 ARRs above what a local search finds)
                while k - 1 >= max(floor, 1) and time.perf_counter() < deadline:
                    xl = cover_of_size(a, k - 1, steps=1500, seed=k, deadline=deadline)
                    if xl is None:
                        break
                    x = _complete_and_prune(a, rank, xl)
                    k = int(x.sum())
                    stats["incumbent"] = "local search"
                if floor >= k:
                    optimal = True   # stopped on time with the bound already at the count
    stats["stage1_s"] = time.perf_counter() - t0
    # the tie-break may not cost more than the count did (at least 0.5 s), unless told
    # (tie_break_s), within the limit
    budget = max(TIE_BREAK_MIN_S, stats["stage1_s"]) if tie_break_s is None else tie_break_s
    remaining = min(deadline - time.perf_counter(), budget)
    proven = False
    weights = rank - rank.min() + 1     # the tie-break's objective: ranks from 1
    if exact_done and codes is not None and m > 1:
        # the exact search's branch and bound on the rank sum at the proven count (HiGHS's
        # stage 2 proves few dense tie-breaks: its LP bound is weak there); on time, the
        # lightest cover found, never heavier than the count stage's
        from spacecraft_fdi.selection import exact

        lt = exact.lightest_cover(a, codes[0], directional=codes[1], k=k,
                                  weights=weights, x0=x,
                                  time_limit_s=max(remaining, 0.0))
        x = lt.x
        proven = lt.status == "optimal"
        stats.update({"stage2_status": f"exact tie-break: {lt.status}",
                      "stage2_nodes": lt.nodes})
    elif remaining > 0 and m > 1:
        count = LinearConstraint(np.ones((1, m)), lb=-np.inf, ub=float(k))
        res2 = milp(weights.astype(float), constraints=[cover, count, *extra],
                    integrality=integrality, bounds=bounds,
                    options={"time_limit": remaining, "disp": False, "mip_rel_gap": 0.0})
        stats["stage2_status"] = res2.message
        if res2.x is not None:
            x2 = np.round(res2.x).astype(bool)
            if int(x2.sum()) <= k and is_feasible(a, x2):
                x = x2
        proven = res2.status == 0
    elif m <= 1:
        proven = True
    stats["tie_break_proven"] = bool(proven and optimal)
    lower = int(np.ceil(bound - 1e-6)) if bound is not None and np.isfinite(bound) else None
    if lower is not None or cut_bound:
        lower = max(lower or 0, cut_bound)
    if optimal:
        lower = int(x.sum())
    return x, optimal, lower, stats


def solve_ilp(a: np.ndarray, rank: np.ndarray, *, time_limit_s: float = 10.0,
              cuts: Sequence[Cut] = (), codes: tuple[np.ndarray, str] | None = None,
              tie_break_s: float | None = None) -> Outcome:
    """Exact 0-1 program with HiGHS (scipy.optimize.milp); lowest-rank tie-break.

    Exact reductions first (duplicate and superset rows, rank-safe dominated columns), then
    each independent block (:func:`blocks`) is solved on its own, in two stages: minimum count,
    then minimum rank sum at that count. ``optimal`` is true only when the count of every block
    is proven optimal. At the time limit, the better of HiGHS's incumbent and the greedy
    cover is kept (so the ILP is never worse than greedy), and ``lower_bound`` is the proven
    bound (the gap is ``count - lower_bound``).

    ``cuts``: valid inequalities ``sum(x[mask]) >= rhs`` over the columns of ``a`` (every
    feasible selection satisfies them, e.g. :func:`code_bound_cuts`). They stay valid through
    the reductions (restricted to the kept columns, less the forced ones); a cut whose columns
    span several blocks is dropped (still exact, only weaker).

    ``codes``: ``(h, criterion)`` when every row of ``a`` is a code condition of the
    signature matrix ``h`` (columns x faults, 0/1): criterion ``"directional"`` or
    ``"pairwise"`` (rows of :func:`~spacecraft_fdi.selection.cover.directional_matrices` /
    ``cover_matrices``, reduced or not). Each block's count stage then runs the exact code
    search (:mod:`~spacecraft_fdi.selection.exact`, at most :data:`EXACT_SHARE` of the time
    limit) and HiGHS only when that stops on time (with the bound it proved as a cut). After
    an exact count the tie-break is the exact search's too
    (:func:`~spacecraft_fdi.selection.exact.lightest_cover`, same budget: at most what the
    count took, at least 0.5 s); after a HiGHS count, HiGHS's.

    ``tie_break_s``: seconds each block's tie-break may take (within ``time_limit_s``) instead
    of that rule. A tie-break stopped on time (``stats["tie_break_proven"]`` false) keeps the
    lightest selection it has found, of the proven count, so which one depends on how far the
    solver got: on another machine, or under other load, it may be another of the same count.

    Raises:
        SelectionError: bad shapes, an infeasible program, a cut mask of the wrong length, or
            ``codes`` of the wrong shape or criterion.
    """
    a, rank = _check(a, rank)
    m = a.shape[1]
    for mask, _ in cuts:
        if np.shape(mask) != (m,):
            raise SelectionError(f"cut mask has shape {np.shape(mask)}, expected ({m},)")
    h_codes: np.ndarray | None = None
    if codes is not None:
        h_codes = np.asarray(codes[0], dtype=bool)
        if h_codes.ndim != 2 or h_codes.shape[0] != m:
            raise SelectionError(f"codes: signature matrix has shape {h_codes.shape}, expected "
                                 f"({m}, faults): one row per column of the program")
        if codes[1] not in ("directional", "pairwise"):
            raise SelectionError(f"codes: criterion '{codes[1]}' has no code rows (use "
                                 "'directional' or 'pairwise')")
    if a.shape[0] == 0:
        return Outcome(x=np.zeros(m, dtype=bool), optimal=True, lower_bound=0,
                       stats={"blocks": 0})
    t0 = time.perf_counter()
    deadline = t0 + float(time_limit_s)
    keep = reduce_columns(a, rank)
    sub = reduce_rows(a[:, keep])
    x = np.zeros(m, dtype=bool)
    # essential columns: a row only one column covers forces it (in every feasible selection)
    single = sub.sum(axis=1) == 1
    forced = np.unique(np.argmax(sub[single], axis=1)) if single.any() else np.zeros(0, int)
    x[keep[forced]] = True
    if len(forced):
        sub = sub[~sub[:, forced].any(axis=1)]
    optimal, lower = True, len(forced)
    # cuts over the kept, unforced columns: rhs less the forced columns they hold
    kept_cuts = []
    for mask, rhs in cuts:
        mk = np.asarray(mask, dtype=bool)
        rest = int(rhs) - int(mk[keep[forced]].sum())
        if rest > 0:
            local = mk[keep].copy()
            local[forced] = False
            kept_cuts.append((local, rest))
    block_list = blocks(sub)
    per_block = []
    for rows, cols in block_list:
        bcuts = [(mk[cols], rhs) for mk, rhs in kept_cuts
                 if len(block_list) == 1 or not np.delete(mk, cols).any()]
        bcodes = None
        if h_codes is not None and codes is not None:
            bcodes = (h_codes[keep[cols]], codes[1] == "directional")
        xb, ok, lb, st = _ilp_block(reduce_rows(sub[np.ix_(rows, cols)]), rank[keep[cols]],
                                    deadline, bcuts, codes=bcodes,
                                    time_limit=float(time_limit_s), tie_break_s=tie_break_s)
        x[keep[cols[xb]]] = True
        optimal &= ok
        lower = None if (lower is None or lb is None) else lower + lb
        per_block.append({"rows": len(rows), "columns": len(cols), **st})
    if not is_feasible(a, x):  # pragma: no cover - HiGHS returned an infeasible point
        raise SelectionError("ILP (HiGHS) returned an infeasible selection")
    stats: dict[str, Any] = {
        "reduced_shape": [int(sub.shape[0]), int(sub.shape[1])],
        "forced": len(forced),
        "blocks": len(per_block),
        "tie_break_proven": all(b["tie_break_proven"] for b in per_block),
        "stage1_s": sum(b["stage1_s"] for b in per_block),
    }
    if len(per_block) <= 3:
        stats["block_stats"] = per_block
    return Outcome(x=x, optimal=bool(optimal), lower_bound=lower, stats=stats)


def solve_bpso(a: np.ndarray, rank: np.ndarray, *, seed: int = 0,
               params: BpsoParams | None = None, time_limit_s: float = 10.0) -> Outcome:
    """Binary particle swarm (seeded; same seed and input, same answer).

    Position bits ``x_j`` are resampled each iteration as ``x_j = [u < sigmoid(v_j)]`` with
    ``v <- w v + c1 r1 (pbest - x) + c2 r2 (gbest - x)`` clamped to ``[-vmax, vmax]``. Fitness
    is ``sum(x) + (m + 1) * (uncovered rows)``, so every feasible point beats every infeasible
    one. Repair (so the answer is feasible): at the end every personal best is completed
    greedily (column covering most uncovered rows, ties lowest rank) and pruned (redundant
    columns dropped, highest rank first); the smallest result wins (ties: lowest rank sum, then
    lowest particle index).
    """
    a, rank = _check(a, rank)
    p = params or BpsoParams()
    if p.particles < 1 or p.iterations < 0:
        raise SelectionError(f"BPSO needs particles >= 1 and iterations >= 0, got {p}")
    m = a.shape[1]
    if a.shape[0] == 0:
        return Outcome(x=np.zeros(m, dtype=bool), optimal=True, stats={"iterations": 0})
    rng = np.random.default_rng(seed)
    af = a.astype(np.float32).T  # m x R
    penalty = m + 1.0

    def fitness(xs: np.ndarray) -> np.ndarray:
        uncovered = (xs.astype(np.float32) @ af == 0).sum(axis=1)
        return xs.sum(axis=1) + penalty * uncovered

    t0 = time.perf_counter()
    xs = rng.random((p.particles, m)) < p.p_init
    vs = rng.uniform(-p.vmax, p.vmax, (p.particles, m))
    fit = fitness(xs)
    pbest, pfit = xs.copy(), fit.copy()
    g = int(np.argmin(pfit))
    done = 0
    w0, w1 = p.inertia
    for it in range(p.iterations):
        if time.perf_counter() - t0 > time_limit_s:
            break
        w = w0 + (w1 - w0) * (it / max(p.iterations - 1, 1))
        r1 = rng.random((p.particles, m))
        r2 = rng.random((p.particles, m))
        xf = xs.astype(float)
        vs = (w * vs + p.c1 * r1 * (pbest.astype(float) - xf)
              + p.c2 * r2 * (pbest[g].astype(float) - xf))
        np.clip(vs, -p.vmax, p.vmax, out=vs)
        xs = rng.random((p.particles, m)) < 1.0 / (1.0 + np.exp(-vs))
        fit = fitness(xs)
        better = fit < pfit
        pbest[better], pfit[better] = xs[better], fit[better]
        g = int(np.argmin(pfit))
        done = it + 1
    best_x: np.ndarray | None = None
    best_key: tuple[int, int] | None = None
    raw_best = int(pfit[g])
    for i in range(p.particles):
        x = _complete_and_prune(a, rank, pbest[i])
        key = (int(x.sum()), int(rank[x].sum()))
        if best_key is None or key < best_key:
            best_x, best_key = x, key
    assert best_x is not None
    return Outcome(x=best_x, optimal=False, stats={
        "iterations": done, "particles": p.particles, "seed": seed,
        "swarm_best_fitness": raw_best,
        "swarm_best_feasible": bool(raw_best <= m),
    })
