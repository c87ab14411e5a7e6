# SPDX-License-Identifier: Apache-2.0
"""The exact code search (selection/exact.py, _coverc.c): counts, engines, limits, errors."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest

from spacecraft_fdi import native as switch
from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.analysis.signature import signature_matrix
from spacecraft_fdi.errors import SelectionError, UnknownEngine
from spacecraft_fdi.selection import exact, select_arrs
from spacecraft_fdi.selection.bounds import code_bound_cuts
from spacecraft_fdi.selection.cover import cover_matrices, directional_matrices, reduce_rows
from spacecraft_fdi.selection.solvers import is_feasible, solve_ilp
from spacecraft_fdi.selection.synthetic import random_arrs

native = pytest.mark.skipif(not exact.native_available(),
                            reason="C extension _coverc not built")


def _instance(criterion: str, family: str, seed: int):
    rng = np.random.default_rng(1000 + seed)
    n_faults = int(rng.integers(4, 11))
    n_arrs = int(rng.integers(5, 31))
    if family == "sparse":
        arrs, faults = random_arrs(n_arrs=n_arrs, n_faults=n_faults,
                                   support=(1, min(3, n_faults)), seed=seed)
    else:
        arrs, faults = random_arrs(n_arrs=n_arrs, n_faults=n_faults, density=0.45, seed=seed)
    build = directional_matrices if criterion == "directional" else cover_matrices
    _, _, m3, _ = build(arrs, faults)
    return arrs, faults, reduce_rows(m3), signature_matrix(arrs, faults)


def _brute_force(a: np.ndarray) -> int:
    m = a.shape[1]
    for k in range(m + 1):
        for sel in combinations(range(m), k):
            x = np.zeros(m, dtype=bool)
            x[list(sel)] = True
            if is_feasible(a, x):
                return k
    raise AssertionError("no cover")


@pytest.mark.slow
@pytest.mark.parametrize("criterion", ["directional", "pairwise"])
@pytest.mark.parametrize("family", ["sparse", "dense"])
def test_exact_count_equals_highs_and_brute_force(criterion, family):
    tiny = 0
    for seed in range(40):
        arrs, _, a, h = _instance(criterion, family, seed)
        res = exact.min_cover(a, h, directional=criterion == "directional", engine="python")
        assert res.status == "optimal"
        assert res.x is not None and is_feasible(a, res.x) and int(res.x.sum()) == res.count
        ilp = solve_ilp(a, np.arange(len(arrs)))       # HiGHS, no codes: today's path
        assert ilp.optimal and int(ilp.x.sum()) == res.count, seed
        if a.shape[1] <= 12:
            assert _brute_force(a) == res.count, seed
            tiny += 1
    assert tiny >= 5


@pytest.mark.slow
@native
@pytest.mark.parametrize("criterion", ["directional", "pairwise"])
def test_native_and_python_agree(criterion):
    """Same answer, same cover, same number of nodes (the same search)."""
    for family in ("sparse", "dense"):
        for seed in range(25):
            _, _, a, h = _instance(criterion, family, seed)
            p = exact.prepare(a, h, directional=criterion == "directional")
            for k in range(1, a.shape[1] + 1):
                py = exact.decide(p, k, engine="python")
                c = exact.decide(p, k, engine="native")
                assert py[:3] == c[:3], (family, seed, k)
                assert (py[3], c[3]) == ("python", "native")
                if py[0] == "yes":
                    break
    # larger, many nodes (dense, 20 faults, 60 ARRs): both engines still step for step
    arrs, faults = random_arrs(n_arrs=60, n_faults=20, density=0.3, seed=3)
    build = directional_matrices if criterion == "directional" else cover_matrices
    a = reduce_rows(build(arrs, faults)[2])
    h = signature_matrix(arrs, faults)
    py = exact.min_cover(a, h, directional=criterion == "directional", engine="python")
    c = exact.min_cover(a, h, directional=criterion == "directional", engine="native")
    assert (py.count, py.nodes) == (c.count, c.nodes) and np.array_equal(py.x, c.x)
    assert py.nodes > (1000 if criterion == "directional" else 10)


def test_solve_ilp_with_codes_same_count_and_bound_semantics():
    """Through the presolve and blocks: composed copies (several blocks, forced columns)."""
    for seed in range(6):
        base, bf = random_arrs(n_arrs=12, n_faults=6, density=0.4, seed=seed)
        arrs = [Arr(f"{x.id}_{c}", x.equations, tuple(f"{f}_{c}" for f in x.faults), x.known)
                for c in range(3) for x in base]
        faults = tuple(f"{f}_{c}" for c in range(3) for f in bf)
        for criterion in ("directional", "pairwise"):
            build = directional_matrices if criterion == "directional" else cover_matrices
            a = reduce_rows(build(arrs, faults)[2])
            h = signature_matrix(arrs, faults)
            rank = np.arange(len(arrs))
            cuts = code_bound_cuts(h, directional=criterion == "directional")
            old = solve_ilp(a, rank, cuts=cuts)
            new = solve_ilp(a, rank, cuts=cuts, codes=(h, criterion))
            assert old.optimal and new.optimal
            assert int(new.x.sum()) == int(old.x.sum()) == new.lower_bound
            assert is_feasible(a, new.x)
            if old.stats["tie_break_proven"] and new.stats["tie_break_proven"]:
                assert np.array_equal(old.x, new.x)


def test_select_arrs_dense_proven_and_same_selection():
    """A dense program HiGHS proves too: same selection; the count by the exact search."""
    arrs, faults = random_arrs(n_arrs=30, n_faults=20, density=0.3, seed=2)
    new = select_arrs(arrs, faults)
    a = reduce_rows(directional_matrices(arrs, faults)[2])
    h = signature_matrix(arrs, faults)
    old = solve_ilp(a, np.arange(len(arrs)), cuts=code_bound_cuts(h, directional=True))
    assert new.optimal and old.optimal and new.gap == 0
    assert new.stats["block_stats"][0]["stage1_status"] == "exact code search"
    if old.stats["tie_break_proven"]:
        assert new.selected == tuple(arrs[i].id for i in np.flatnonzero(old.x))


def test_limits_return_unknown_with_a_valid_bound():
    arrs, faults = random_arrs(n_arrs=80, n_faults=20, density=0.3, seed=1)
    a = reduce_rows(directional_matrices(arrs, faults)[2])
    h = signature_matrix(arrs, faults)
    full = exact.min_cover(a, h, directional=True)
    assert full.status == "optimal"
    for engine in ("python", *(("native",) if exact.native_available() else ())):
        res = exact.min_cover(a, h, directional=True, engine=engine, node_limit=50)
        assert res.status == "unknown" and res.x is None and res.count is None
        assert 0 < res.lower_bound <= full.count
        assert res.nodes <= 51    # the node past the limit is counted, not searched
        p = exact.prepare(a, h, directional=True)
        st, mask, nodes, _ = exact.decide(p, full.count, engine=engine, node_limit=5)
        assert (st, mask) == ("unknown", None) and nodes <= 6
        st, _, _, _ = exact.decide(p, full.count - 1, engine=engine, time_limit_s=0.0,
                                   node_limit=10**9)
        assert st in ("unknown", "no")
    # an incumbent of the optimal size: nothing smaller exists
    inc = exact.min_cover(a, h, directional=True, k_hi=full.count)
    assert inc.status == "incumbent" and inc.count == full.count and inc.x is None


def test_bad_input_is_refused():
    h = np.zeros((3, 2), dtype=bool)
    with pytest.raises(SelectionError, match="do not match"):
        exact.prepare(np.ones((2, 4), dtype=np.uint8), h, directional=True)
    with pytest.raises(UnknownEngine, match="exact search: unknown engine 'gpu'"):
        exact.decide(exact.prepare(np.ones((1, 3)), h, directional=True), 1, engine="gpu")
    with pytest.raises(SelectionError, match="row has no column"):
        exact.min_cover(np.array([[1, 0, 0], [0, 0, 0]]), h, directional=True)
    a = np.eye(3, dtype=np.uint8)
    with pytest.raises(SelectionError, match="signature matrix has shape"):
        solve_ilp(a, np.arange(3), codes=(np.zeros((2, 2)), "directional"))
    with pytest.raises(SelectionError, match="no code rows"):
        solve_ilp(a, np.arange(3), codes=(np.eye(3), "strong"))
    # 70 faults: beyond the native search's uint64 masks
    wide = np.eye(70, dtype=bool)
    p = exact.prepare(np.eye(70, dtype=np.uint8), wide, directional=True)
    assert p.n_faults == 70
    with pytest.raises(SelectionError, match=r"more than 64|not built"):
        exact.decide(p, 70, engine="native")
    assert exact.decide(p, 70, engine="auto")[0] == "yes"   # auto: the Python search


@native
def test_native_rejects_bad_buffers():
    from spacecraft_fdi.native import _coverc  # type: ignore[attr-defined]

    z = np.zeros(1, dtype=np.uint64).tobytes()
    with pytest.raises(ValueError, match="at most 64"):
        _coverc.decide(z, 1, 1, z, z * 65, 65, 0, 1, 1, 10, 1.0)
    with pytest.raises(ValueError, match="buffer sizes"):
        _coverc.decide(z, 2, 1, z, z, 1, 0, 1, 1, 10, 1.0)


def test_pure_python_path_when_not_built(monkeypatch):
    """Without the extension, solve_ilp's exact stage runs the Python search: same count."""
    arrs, faults = random_arrs(n_arrs=40, n_faults=12, density=0.35, seed=5)
    a = reduce_rows(directional_matrices(arrs, faults)[2])
    h = signature_matrix(arrs, faults)
    rank = np.arange(len(arrs))
    auto = solve_ilp(a, rank, codes=(h, "directional"))
    monkeypatch.setitem(switch._loaded, "cover", None)      # as if it were not built
    assert not exact.native_available()
    with pytest.raises(UnknownEngine, match="not built"):
        exact.decide(exact.prepare(a, h, directional=True), 3, engine="native")
    py = solve_ilp(a, rank, codes=(h, "directional"))
    stats = py.stats["block_stats"][0]
    assert stats["exact_engine"] == "python" and stats["stage1_status"] == "exact code search"
    assert py.optimal and int(py.x.sum()) == int(auto.x.sum())


def test_time_limit_hit_reports_the_exact_bound():
    """Stopped on time: HiGHS takes over, the search's proven bound is the reported bound."""
    arrs, faults = random_arrs(n_arrs=200, n_faults=20, density=0.3, seed=1)
    r = select_arrs(arrs, faults, time_limit_s=0.05)
    st = r.stats["block_stats"][0]
    assert st["exact_status"] == "unknown" and not r.optimal
    assert r.lower_bound is not None and r.lower_bound >= max(st["exact_bound"], 6)
    assert r.gap == r.count - r.lower_bound >= 1
    full = select_arrs(arrs, faults, time_limit_s=10.0)
    assert full.optimal and full.count == 8 and full.lower_bound == 8   # 7 proven impossible
    assert r.lower_bound <= full.count


def _lightest_brute_force(a: np.ndarray, w: np.ndarray, k: int) -> tuple[int, ...]:
    """Columns of the least-weight k-cover, ties to the lexicographically first (distinct w:
    its weights sorted ascending)."""
    m = a.shape[1]
    best = min((int(w[list(sel)].sum()), sorted(int(w[j]) for j in sel), sel)
               for sel in combinations(range(m), k)
               if is_feasible(a, np.isin(np.arange(m), sel)))
    return best[2]


@pytest.mark.slow
@pytest.mark.parametrize("criterion", ["directional", "pairwise"])
def test_tie_break_is_the_lightest_minimum_cover(criterion):
    """Against brute force on small programs; both engines node for node on all of them."""
    engines = ("python", *(("native",) if exact.native_available() else ()))
    checked = 0
    for family in ("sparse", "dense"):
        for seed in range(30):
            _, _, a, h = _instance(criterion, family, seed)
            d = criterion == "directional"
            cnt = exact.min_cover(a, h, directional=d)
            assert cnt.x is not None and cnt.count is not None
            w = np.random.default_rng(seed).permutation(a.shape[1]) + 1
            got = [exact.lightest_cover(a, h, directional=d, k=cnt.count, weights=w, x0=cnt.x,
                                        engine=e) for e in engines]
            for res in got:
                assert res.status == "optimal" and is_feasible(a, res.x)
                assert int(res.x.sum()) == cnt.count and res.weight == int(w[res.x].sum())
                assert res.weight <= int(w[cnt.x].sum())
            assert len({(r.weight, r.nodes, tuple(r.x)) for r in got}) == 1, (family, seed)
            if a.shape[1] <= 14:
                want = _lightest_brute_force(a, w, cnt.count)
                assert tuple(np.flatnonzero(got[0].x)) == want, (family, seed)
                checked += 1
    assert checked >= 5


def test_tie_break_of_equal_weights_is_lexicographic():
    """The only 2-covers, {0, 3} and {1, 2}, tie (1 + 4 = 2 + 3): the lighter first column wins,
    whichever is the incumbent (one fault: no code bound, a plain set cover)."""
    h = np.ones((4, 1), dtype=bool)
    rows = np.array([[1, 1, 0, 0], [0, 0, 1, 1], [0, 1, 0, 1], [1, 0, 1, 0]], dtype=np.uint8)
    w = np.array([1, 2, 3, 4])
    for engine in ("python", *(("native",) if exact.native_available() else ())):
        for x0 in ([0, 1, 1, 0], [1, 0, 0, 1]):
            res = exact.lightest_cover(rows, h, directional=True, k=2, weights=w,
                                       x0=np.array(x0, dtype=bool), engine=engine)
            assert res.status == "optimal" and res.x.nonzero()[0].tolist() == [0, 3]


def test_tie_break_on_time_keeps_the_lightest_found():
    arrs, faults = random_arrs(n_arrs=80, n_faults=20, density=0.3, seed=1)
    a = reduce_rows(directional_matrices(arrs, faults)[2])
    h = signature_matrix(arrs, faults)
    cnt = exact.min_cover(a, h, directional=True)
    assert cnt.x is not None and cnt.count is not None
    w = np.arange(a.shape[1]) + 1
    for engine in ("python", *(("native",) if exact.native_available() else ())):
        res = exact.lightest_cover(a, h, directional=True, k=cnt.count, weights=w, x0=cnt.x,
                                   engine=engine, node_limit=40)
        assert res.status == "unknown" and res.nodes <= 41
        assert is_feasible(a, res.x) and res.weight == int(w[res.x].sum())
        assert res.weight <= int(w[cnt.x].sum())
    full = exact.lightest_cover(a, h, directional=True, k=cnt.count, weights=w, x0=cnt.x)
    assert full.status == "optimal" and full.weight <= res.weight


def test_select_arrs_tie_break_by_the_exact_search():
    """After an exact count the tie-break is the exact search's: proven, with the least rank
    sum HiGHS finds for the same stage-2 program solved on its own, without a time limit."""
    from scipy.optimize import Bounds, LinearConstraint, milp

    arrs, faults = random_arrs(n_arrs=40, n_faults=20, density=0.3, seed=4)
    r = select_arrs(arrs, faults)
    st = r.stats["block_stats"][0]
    assert st["stage1_status"] == "exact code search"
    assert st["stage2_status"] == "exact tie-break: optimal" and r.stats["tie_break_proven"]
    a = reduce_rows(directional_matrices(arrs, faults)[2]).astype(float)
    m = a.shape[1]
    oracle = milp(np.arange(m) + 1.0, integrality=np.ones(m), bounds=Bounds(0, 1),
                  constraints=[LinearConstraint(a, lb=1),
                               LinearConstraint(np.ones((1, m)), lb=r.count, ub=r.count)],
                  options={"mip_rel_gap": 0.0})
    assert oracle.status == 0
    rank = {x.id: i for i, x in enumerate(arrs)}
    assert sum(rank[s] for s in r.selected) + r.count == round(oracle.fun)


def test_tie_break_bad_input_is_refused():
    a = np.eye(3, dtype=np.uint8)
    h = np.eye(3, dtype=bool)
    x0 = np.ones(3, dtype=bool)
    w = np.array([1, 2, 3])
    with pytest.raises(SelectionError, match=r"weights \(2,\) and x0 \(3,\)"):
        exact.lightest_cover(a, h, directional=True, k=3, weights=w[:2], x0=x0)
    with pytest.raises(SelectionError, match="integers >= 1"):
        exact.lightest_cover(a, h, directional=True, k=3, weights=w - 1, x0=x0)
    with pytest.raises(SelectionError, match="integers >= 1"):
        exact.lightest_cover(a, h, directional=True, k=3, weights=w * 0.5, x0=x0)
    with pytest.raises(SelectionError, match="not a cover of 2 columns"):
        exact.lightest_cover(a, h, directional=True, k=2, weights=w, x0=x0)   # 3 columns
    with pytest.raises(SelectionError, match="not a cover of 4 columns"):
        exact.lightest_cover(a, h, directional=True, k=4, weights=w, x0=x0)   # fewer
    with pytest.raises(SelectionError, match="not a cover"):
        exact.lightest_cover(a, h, directional=True, k=3, weights=w,
                             x0=np.array([1, 1, 0], dtype=bool))
    with pytest.raises(UnknownEngine, match="tie-break: unknown engine 'gpu'"):
        exact.lightest_cover(a, h, directional=True, k=3, weights=w, x0=x0, engine="gpu")
    wide = np.eye(70, dtype=np.uint8)
    with pytest.raises(SelectionError, match=r"more than 64|not built"):
        exact.lightest_cover(wide, wide.astype(bool), directional=True, k=70,
                             weights=np.arange(70) + 1, x0=np.ones(70, dtype=bool),
                             engine="native")


@native
def test_native_tie_break_rejects_bad_weights():
    from spacecraft_fdi.native import _coverc  # type: ignore[attr-defined]

    z = np.zeros(1, dtype=np.uint64).tobytes()
    with pytest.raises(ValueError, match="weights or x0 do not match"):
        _coverc.lightest(z, 1, 1, z, z, 1, 0, 1, 1, 10, 1.0, z * 2, z)
    # fault bits past n would index adj out of bounds: refused
    hi = np.array([1 << 40], dtype=np.uint64).tobytes()
    with pytest.raises(ValueError, match="fault index >= n"):
        _coverc.decide(z, 0, 1, hi, z, 1, 0, 1, 1, 10, 1.0)
    with pytest.raises(ValueError, match="fault index >= n"):
        _coverc.decide(z, 0, 1, z, z, 1, 1 << 40, 1, 1, 10, 1.0)


def test_tie_break_result_and_weight_agree_in_both_engines():
    """No rows: the empty cover is the lightest; the native path once returned x0 with the
    empty cover's weight (k = 1 is above the minimum count 0 here: still a consistent answer,
    no heavier than x0, the same in both engines)."""
    a = np.zeros((0, 3), dtype=np.uint8)
    h = np.eye(3, dtype=bool)
    w = np.array([5, 1, 2])
    got = set()
    for engine in ("python", *(("native",) if exact.native_available() else ())):
        for k, x0 in ((0, [0, 0, 0]), (1, [1, 0, 0])):
            res = exact.lightest_cover(a, h, directional=True, k=k, weights=w,
                                       x0=np.array(x0, dtype=bool), engine=engine)
            assert res.x.nonzero()[0].tolist() == [] and res.weight == 0, (engine, k)
            got.add((k, res.status, res.nodes))
    assert len(got) == 2    # both engines: same status and nodes per k
