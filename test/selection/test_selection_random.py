# SPDX-License-Identifier: Apache-2.0
"""ARR selection on seeded random signature matrices: exactness, ILP never worse, checks."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from spacecraft_fdi.analysis.signature import not_isolable_from
from spacecraft_fdi.selection import diagnosability, select_arrs
from spacecraft_fdi.selection.solvers import BpsoParams
from spacecraft_fdi.selection.synthetic import random_arrs


def _brute_force(arrs, faults, criterion: str) -> int:
    """Smallest subset size with the full set's diagnosability (exhaustive)."""
    full = diagnosability(arrs, faults)
    for k in range(len(arrs) + 1):
        for comb in itertools.combinations(arrs, k):
            sub = diagnosability(list(comb), faults)
            if (sub["detectable"] == full["detectable"] and sub["pairs"] == full["pairs"]
                    and (criterion == "pairwise" or sub["isolability"] == full["isolability"])):
                return k
    raise AssertionError("the full set always qualifies")


def _instance(seed: int, *, max_arrs: int, max_faults: int):
    rng = np.random.default_rng(seed)
    return random_arrs(n_arrs=int(rng.integers(2, max_arrs + 1)),
                       n_faults=int(rng.integers(2, max_faults + 1)),
                       density=float(rng.uniform(0.1, 0.6)), seed=seed)


@pytest.mark.parametrize("criterion", ["directional", "pairwise"])
def test_ilp_matches_brute_force(criterion: str) -> None:
    for seed in range(40):
        arrs, faults = _instance(seed, max_arrs=10, max_faults=6)
        res = select_arrs(arrs, faults, criterion=criterion)
        assert res.optimal
        assert res.count == _brute_force(arrs, faults, criterion), f"seed {seed}"


def test_ilp_never_worse_than_bpso_or_greedy() -> None:
    params = BpsoParams(particles=20, iterations=60)
    for seed in range(80):
        arrs, faults = _instance(1000 + seed, max_arrs=40, max_faults=10)
        ilp = select_arrs(arrs, faults, solver="ilp")
        assert ilp.optimal, f"seed {seed}: HiGHS did not prove optimality"
        for solver in ("bpso", "greedy"):
            other = select_arrs(arrs, faults, solver=solver, seed=seed, bpso=params)
            assert ilp.count <= other.count, f"seed {seed}: {solver} beat the ILP"


@pytest.mark.parametrize("solver", ["ilp", "bpso", "greedy"])
def test_selection_keeps_diagnosability(solver: str) -> None:
    params = BpsoParams(particles=20, iterations=60)
    for seed in range(15):
        arrs, faults = _instance(2000 + seed, max_arrs=30, max_faults=8)
        res = select_arrs(arrs, faults, solver=solver, seed=seed, bpso=params)
        full = diagnosability(arrs, faults)
        assert res.detectable == full["detectable"]
        assert res.non_isolable == full["groups"]
        assert dict(res.isolability) == not_isolable_from(arrs, faults)
        assert set(res.selected) <= {a.id for a in arrs}
        assert res.count == len(res.selected)


def test_ilp_time_limit_still_returns_a_valid_selection() -> None:
    # a hard instance with a tiny limit: the answer is feasible, maybe not proven optimal
    arrs, faults = random_arrs(n_arrs=150, n_faults=20, density=0.3, seed=3)
    res = select_arrs(arrs, faults, time_limit_s=0.05)
    greedy = select_arrs(arrs, faults, solver="greedy")
    assert res.count <= greedy.count
    if not res.optimal:
        assert res.lower_bound is None or res.lower_bound <= res.count


def test_random_arrs_rejects_bad_sizes() -> None:
    with pytest.raises(ValueError, match="need n_arrs >= 1"):
        random_arrs(n_arrs=0, n_faults=3)


def test_diagnosability_equals_the_signature_module() -> None:
    from spacecraft_fdi.analysis.signature import (
        ambiguity_groups,
        detectable_faults,
        pairwise_non_isolable,
    )

    for seed in range(40):
        arrs, faults = _instance(3000 + seed, max_arrs=15, max_faults=8)
        d = diagnosability(arrs, faults)
        pairs = pairwise_non_isolable(arrs, faults)
        assert d["detectable"] == detectable_faults(arrs, faults)
        assert list(d["pairs"]) == pairs
        assert d["groups"] == ambiguity_groups(pairs, faults)
        assert d["isolability"] == not_isolable_from(arrs, faults)


def test_independent_copies_split_into_blocks() -> None:
    from selection_cases import PAPER_FAULTS, paper_arrs

    from spacecraft_fdi.analysis.result import Arr

    k = 6
    arrs = [Arr(f"{a.id}_{c}", a.equations, tuple(f"{f}_{c}" for f in a.faults), ())
            for c in range(k) for a in paper_arrs()]
    faults = tuple(f"{f}_{c}" for c in range(k) for f in PAPER_FAULTS)
    res = select_arrs(arrs, faults)
    assert res.optimal and res.count == 6 * k
    assert {i for i in res.selected if i.startswith("ARR4")} == {f"ARR4_{c}" for c in range(k)}
    assert res.non_isolable == tuple((f"f1_{c}", f"f3_{c}") for c in range(k))


def test_two_copies_cost_twice_one_copy() -> None:
    # two copies of a small block where greedy is not optimal: blocks solved separately
    arrs, faults = random_arrs(n_arrs=30, n_faults=8, support=(1, 4), seed=11)
    one = select_arrs(arrs, faults)
    from spacecraft_fdi.analysis.result import Arr

    two = [Arr(f"{a.id}_{c}", a.equations, tuple(f"{f}_{c}" for f in a.faults), ())
           for c in range(2) for a in arrs]
    res = select_arrs(two, tuple(f"{f}_{c}" for c in range(2) for f in faults))
    assert res.optimal and res.count == 2 * one.count
