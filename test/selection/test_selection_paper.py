# SPDX-License-Identifier: Apache-2.0
"""ARR selection on the paper's eight ARRs: optimum 6, tie-break, matrices, errors."""

from __future__ import annotations

import numpy as np
import pytest
from selection_cases import PAPER_FAULTS, paper_arrs

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.analysis.signature import not_isolable_from, signature_matrix
from spacecraft_fdi.errors import SelectionError
from spacecraft_fdi.selection import (
    BpsoParams,
    cover_matrices,
    diagnosability,
    directional_matrices,
    natural_key,
    select_arrs,
)
from spacecraft_fdi.selection.select import check_same

CORE = {"ARR1", "ARR2", "ARR3", "ARR7", "ARR8"}
EULER = {"ARR4", "ARR5", "ARR6"}


@pytest.mark.parametrize("criterion", ["directional", "pairwise"])
@pytest.mark.parametrize("solver", ["ilp", "bpso", "greedy"])
def test_paper_optimum_is_six(solver: str, criterion: str) -> None:
    res = select_arrs(paper_arrs(), PAPER_FAULTS, solver=solver, criterion=criterion, seed=0)
    assert res.count == 6
    assert CORE <= set(res.selected)
    assert len(set(res.selected) & EULER) == 1
    assert res.detectable == PAPER_FAULTS
    assert res.undetectable == ()
    assert res.non_isolable == (("f1", "f3"),)
    assert dict(res.isolability) == not_isolable_from(paper_arrs(), PAPER_FAULTS)
    assert res.total == 8
    assert res.solver == solver


def test_ilp_proves_optimum_and_picks_lowest_id() -> None:
    res = select_arrs(paper_arrs(), PAPER_FAULTS, solver="ilp")
    assert res.selected == ("ARR1", "ARR2", "ARR3", "ARR4", "ARR7", "ARR8")
    assert res.optimal is True
    assert res.lower_bound == 6
    assert res.stats["tie_break_proven"] is True


def test_heuristics_never_claim_optimality() -> None:
    for solver in ("bpso", "greedy"):
        assert select_arrs(paper_arrs(), PAPER_FAULTS, solver=solver).optimal is False


def test_tie_break_follows_ids_not_input_order() -> None:
    arrs = paper_arrs()
    rng = np.random.default_rng(5)
    shuffled = [arrs[i] for i in rng.permutation(len(arrs))]
    res = select_arrs(shuffled, PAPER_FAULTS)
    assert set(res.selected) == {"ARR1", "ARR2", "ARR3", "ARR4", "ARR7", "ARR8"}
    # rename the Euler ARRs: the lowest id among equals wins, in natural order (E2 < E10)
    rename = {"ARR4": "E10", "ARR5": "E11", "ARR6": "E2"}
    renamed = [Arr(rename.get(a.id, a.id), a.equations, a.faults, a.known) for a in arrs]
    assert "E2" in select_arrs(renamed, PAPER_FAULTS).selected
    assert "E2" in select_arrs(renamed, PAPER_FAULTS, solver="greedy").selected


def test_natural_key() -> None:
    assert sorted(["ARR10", "ARR9", "ARR1"], key=natural_key) == ["ARR1", "ARR9", "ARR10"]


def test_bpso_is_seeded() -> None:
    params = BpsoParams(particles=8, iterations=20)
    a = select_arrs(paper_arrs(), PAPER_FAULTS, solver="bpso", seed=7, bpso=params)
    b = select_arrs(paper_arrs(), PAPER_FAULTS, solver="bpso", seed=7, bpso=params)
    assert a.selected == b.selected and a.stats == b.stats
    assert a.seed == 7


def test_cover_matrices_follow_the_paper() -> None:
    arrs = paper_arrs()
    m1, m2, m3, labels = cover_matrices(arrs, PAPER_FAULTS)
    h = signature_matrix(arrs, PAPER_FAULTS)
    assert np.array_equal(m1, h.T)
    # 28 pairs; only (f1, f3) has identical rows and is dropped
    assert m2.shape == (27, 8)
    assert ("f1", "f3") not in labels
    assert np.array_equal(m3, np.vstack([m1, m2]))
    assert len(labels) == m3.shape[0]
    i = labels.index(("f1", "f2"))
    assert m3[i].tolist() == [0, 0, 0, 0, 0, 0, 1, 1]  # ARR7 (f1 not f2), ARR8 (f2 not f1)
    assert not np.any(m2.sum(axis=1) == 0)


def test_directional_rows_imply_pairwise_rows() -> None:
    arrs = paper_arrs()
    _, m2, _, labels = directional_matrices(arrs, PAPER_FAULTS)
    rows = dict(zip(labels[len(PAPER_FAULTS):], m2.tolist(), strict=True))
    assert rows[("f1", "from", "f2")] == [0, 0, 0, 0, 0, 0, 1, 0]
    assert ("f_phi", "from", "f1") not in rows  # ARR7, the only f_phi ARR, also holds f1
    assert ("f1", "from", "f3") not in rows and ("f3", "from", "f1") not in rows


def test_pairwise_program_can_lose_directional_isolability() -> None:
    # A={f1}, B={f2}, C={f1,f2}: {A, C} satisfies the paper's M3 but f2 is no longer isolable
    # from f1; the directional program (default) keeps it by selecting {A, B}.
    arrs = [Arr("A", ("C1",), ("f1",), ()), Arr("B", ("C2",), ("f2",), ()),
            Arr("C", ("C3",), ("f1", "f2"), ())]
    res = select_arrs(arrs, ("f1", "f2"))
    assert res.selected == ("A", "B")
    full = diagnosability(arrs, ("f1", "f2"))
    sub = diagnosability([arrs[0], arrs[2]], ("f1", "f2"))
    check_same(full, sub, criterion="pairwise", solver="x")  # the paper's test passes
    with pytest.raises(SelectionError, match="directional isolability lost"):
        check_same(full, sub, criterion="directional", solver="x")


def test_check_same_names_lost_detectability() -> None:
    arrs = paper_arrs()
    full = diagnosability(arrs, PAPER_FAULTS)
    sub = diagnosability([a for a in arrs if a.id != "ARR7"], PAPER_FAULTS)
    with pytest.raises(SelectionError, match=r"detectability lost for \['f_phi'\]"):
        check_same(full, sub, criterion="pairwise", solver="bpso")


def test_undetectable_fault_stays_undetectable() -> None:
    faults = (*PAPER_FAULTS, "f_extra")
    res = select_arrs(paper_arrs(), faults)
    assert res.count == 6
    assert res.undetectable == ("f_extra",)
    assert res.isolability["f_extra"] == PAPER_FAULTS  # isolable from nothing


def test_arr_without_faults_is_never_selected() -> None:
    arrs = [*paper_arrs(), Arr("ARR0", ("C9",), (), ("ux",))]
    for solver in ("ilp", "bpso", "greedy"):
        assert "ARR0" not in select_arrs(arrs, PAPER_FAULTS, solver=solver).selected


def test_nothing_detectable_selects_nothing() -> None:
    res = select_arrs([Arr("ARR1", ("C9",), (), ())], ("f1",))
    assert res.selected == () and res.optimal is True and res.undetectable == ("f1",)


def test_empty_arr_set_raises() -> None:
    with pytest.raises(SelectionError, match="empty ARR set"):
        select_arrs([], PAPER_FAULTS)


def test_unknown_solver_raises() -> None:
    with pytest.raises(SelectionError, match="unknown solver 'cplex'"):
        select_arrs(paper_arrs(), PAPER_FAULTS, solver="cplex")


def test_unknown_criterion_raises() -> None:
    with pytest.raises(SelectionError, match="unknown criterion 'both'"):
        select_arrs(paper_arrs(), PAPER_FAULTS, criterion="both")


def test_duplicate_ids_raise() -> None:
    arrs = paper_arrs()
    with pytest.raises(SelectionError, match=r"duplicate ARR id\(s\) \['ARR1'\]"):
        select_arrs([*arrs, arrs[0]], PAPER_FAULTS)


def test_duplicate_faults_raise() -> None:
    with pytest.raises(SelectionError, match=r"duplicate fault name\(s\) \['f1'\]"):
        select_arrs(paper_arrs(), (*PAPER_FAULTS, "f1"))


def test_fault_outside_the_fault_list_raises() -> None:
    with pytest.raises(SelectionError, match=r"ARR ARR4: fault\(s\) \['f1', 'f3'\] not in"):
        select_arrs(paper_arrs(), ("f2", "f_phi", "f_theta", "f_w1", "f_w2", "f_w3"))


def test_bad_time_limit_raises() -> None:
    with pytest.raises(SelectionError, match="time_limit_s must be > 0"):
        select_arrs(paper_arrs(), PAPER_FAULTS, time_limit_s=0)
    for bad in (0, -1.0, float("nan")):
        with pytest.raises(SelectionError, match="tie_break_s must be > 0"):
            select_arrs(paper_arrs(), PAPER_FAULTS, tie_break_s=bad)


def test_a_given_tie_break_budget_gives_the_same_proven_selection() -> None:
    default = select_arrs(paper_arrs(), PAPER_FAULTS)
    longer = select_arrs(paper_arrs(), PAPER_FAULTS, tie_break_s=5.0)
    assert default.stats["tie_break_proven"] and longer.stats["tie_break_proven"]
    assert longer.selected == default.selected


def test_bad_bpso_params_raise() -> None:
    with pytest.raises(SelectionError, match="BPSO needs particles >= 1"):
        select_arrs(paper_arrs(), PAPER_FAULTS, solver="bpso", bpso=BpsoParams(particles=0))


def test_a_tie_break_stopped_on_time_says_so_and_keeps_the_proven_count() -> None:
    from spacecraft_fdi.selection.synthetic import random_arrs

    arrs, faults = random_arrs(n_arrs=200, n_faults=20, density=0.3, seed=0)
    quick = select_arrs(arrs, faults, tie_break_s=1e-9)
    assert quick.optimal and not quick.stats["tie_break_proven"]
    assert quick.count == select_arrs(arrs, faults).count
