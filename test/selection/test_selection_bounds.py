# SPDX-License-Identifier: Apache-2.0
"""ILP lower bounds (Sperner-type code cuts), the bound-size local search and the reported gap."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest

from spacecraft_fdi.analysis.signature import signature_matrix
from spacecraft_fdi.errors import SelectionError
from spacecraft_fdi.selection import select_arrs
from spacecraft_fdi.selection.bounds import antichain_bound, code_bound_cuts, distinct_bound
from spacecraft_fdi.selection.cover import cover_matrices, directional_matrices
from spacecraft_fdi.selection.solvers import cover_of_size, is_feasible, solve_ilp
from spacecraft_fdi.selection.synthetic import random_arrs


def test_code_bounds():
    assert [antichain_bound(t) for t in (1, 2, 3, 6, 7, 10, 11, 20, 21, 35, 36)] == \
        [0, 2, 3, 4, 5, 5, 6, 6, 7, 7, 8]
    assert [distinct_bound(t) for t in (0, 1, 2, 3, 4, 7, 8, 15, 16)] == \
        [0, 1, 2, 2, 3, 3, 4, 4, 5]


@pytest.mark.parametrize("directional", [True, False])
def test_code_cuts_hold_for_every_feasible_selection(directional):
    """Exhaustive: every cover of the program satisfies the cut (so the cut is exact)."""
    build = directional_matrices if directional else cover_matrices
    checked = 0
    for seed in range(12):
        arrs, faults = random_arrs(n_arrs=11, n_faults=6, density=0.45, seed=seed)
        _, _, m3, _ = build(arrs, faults)
        cuts = code_bound_cuts(signature_matrix(arrs, faults), directional=directional)
        for mask, rhs in cuts:
            for k in range(len(arrs) + 1):
                for sel in combinations(range(len(arrs)), k):
                    x = np.zeros(len(arrs), dtype=bool)
                    x[list(sel)] = True
                    if is_feasible(m3, x):
                        assert int(x[mask].sum()) >= rhs, (seed, sel)
                        checked += 1
    assert checked > 1000


@pytest.mark.slow
def test_cuts_change_no_optimum():
    for seed in range(8):
        arrs, faults = random_arrs(n_arrs=40, n_faults=10, support=(1, 4), seed=seed)
        _, _, m3, _ = directional_matrices(arrs, faults)
        rank = np.arange(len(arrs))
        cuts = code_bound_cuts(signature_matrix(arrs, faults), directional=True)
        assert cuts and cuts[0][1] == antichain_bound(10)
        with_cuts = solve_ilp(m3, rank, cuts=cuts)
        plain = solve_ilp(m3, rank)
        assert with_cuts.optimal and plain.optimal
        assert int(with_cuts.x.sum()) == int(plain.x.sum())


def test_a_cover_at_the_bound_is_proven_without_branching():
    arrs, faults = random_arrs(n_arrs=200, n_faults=12, support=(1, 4), seed=1)
    r = select_arrs(arrs, faults)
    block = r.stats["block_stats"][0]
    assert r.optimal and r.count == block["cut_bound"] == 6 and r.gap == 0
    assert block["stage1_nodes"] == 0


def test_time_limit_reports_the_proven_gap():
    # dense 300 ARRs x 30 faults: unproven in 10 s by the exact search and HiGHS alike (the
    # 200 x 20 instances are now proven in well under a second)
    arrs, faults = random_arrs(n_arrs=300, n_faults=30, density=0.3, seed=0)
    r = select_arrs(arrs, faults, time_limit_s=1.0)
    assert not r.optimal
    assert r.lower_bound is not None and r.lower_bound >= antichain_bound(30)
    assert r.gap == r.count - r.lower_bound >= 1
    assert r.to_json()["gap"] == r.gap


def test_gap_is_zero_when_optimal(packaged_model):
    from spacecraft_fdi.analysis import analyze

    res = analyze(packaged_model, mode="paper")
    r = select_arrs(res.arrs, res.faults)
    assert r.optimal and r.gap == 0 and r.to_json()["gap"] == 0
    assert select_arrs(res.arrs, res.faults, solver="greedy").gap is None


def test_cover_of_size():
    a = np.array([[1, 1, 0, 0], [0, 1, 1, 0], [0, 0, 1, 1], [1, 0, 0, 1]], dtype=np.uint8)
    x = cover_of_size(a, 2)
    assert x is not None and int(x.sum()) == 2 and is_feasible(a, x)
    assert cover_of_size(a, 1, steps=200) is None         # no single column covers all
    assert cover_of_size(a, 0) is None and cover_of_size(a, 5) is None


def test_bad_cut_is_refused():
    a = np.eye(3, dtype=np.uint8)
    with pytest.raises(SelectionError, match=r"cut mask has shape \(2,\), expected \(3,\)"):
        solve_ilp(a, np.arange(3), cuts=[(np.ones(2, dtype=bool), 1)])
