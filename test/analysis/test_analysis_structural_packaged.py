# SPDX-License-Identifier: Apache-2.0
"""Structural analysis of the packaged model, against FDT and the facts of METHOD.md section 6."""

from __future__ import annotations

import numpy as np
import pytest
from structural_oracle import fdt_isolable, fdt_model, fdt_msos, fdt_usable

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.analysis.signature import pairwise_non_isolable
from spacecraft_fdi.analysis.structural import (
    CAUSALITIES,
    analyze_structural,
    dm_decomposition,
    dm_json,
    find_msos,
    isolability_matrix,
    isolability_table,
    mso_arrs,
    structure_of,
)
from spacecraft_fdi.errors import AnalysisError, ModelError
from spacecraft_fdi.model import model_from_dict

FAULTS = ("f1", "f2", "f3", "f_phi", "f_theta", "f_w1", "f_w2", "f_w3")
# The paper's fault-signature table (docs/paper_model.md): ARR k -> faults.
PAPER_SIGNATURES = {
    "ARR1": ("f_w1",), "ARR2": ("f_w2",), "ARR3": ("f_w3",),
    "ARR4": ("f1", "f2", "f3"), "ARR5": ("f1", "f2", "f3"), "ARR6": ("f1", "f2", "f3"),
    "ARR7": ("f1", "f3", "f_phi"), "ARR8": ("f2", "f_theta"),
}


@pytest.fixture(scope="module")
def system(packaged_model):
    return packaged_model.restrict("system")


@pytest.fixture(scope="module")
def msos(system):
    return find_msos(system)


def test_structure_has_one_differential_constraint_per_derivative(system):
    s = structure_of(system)
    assert s.n_model == 17
    assert s.equations[17:] == ("D_wx", "D_wy", "D_wz", "D_phi", "D_theta", "D_psi",
                                "D_hx", "D_hy", "D_hz")
    d = s.equations.index("D_wx")
    assert s.differential[d] == (s.unknowns.index("wx"), s.unknowns.index("der(wx)"))
    # der(varpi1) is the derivative of a measurement: known, no new unknown.
    c18 = s.equations.index("C18")
    assert s.incidence[c18] == 0
    assert s.known_of(1 << c18) == ("varpi1", "ux")


def test_dm_decomposition_of_the_system_level(system):
    s = structure_of(system)
    dm = dm_decomposition(s)
    doc = dm_json(s, dm)
    assert dm.redundancy == 8
    assert doc["underdetermined"]["equations"] == []
    assert len(doc["overdetermined"]["equations"]) == 26      # every equation is testable
    part = dm_decomposition(system, ["C1", "C12", "C21"])
    assert part.redundancy == 0 and part.plus_equations == 0


def test_dm_decomposition_unknown_equation_raises(system):
    with pytest.raises(ModelError, match="no equation 'C99'"):
        dm_decomposition(system, ["C1", "C99"])


@pytest.mark.slow
def test_mso_sets_equal_fdt(system, msos):
    dm, names = fdt_model(system)
    theirs = sorted(sorted(m) for m in fdt_msos(dm, names))
    s = structure_of(system)
    mine = sorted(sorted(s.names(m.mask)) for m in msos)
    assert len(mine) == 55
    assert mine == theirs


@pytest.mark.slow
def test_causality_flags_equal_fdt(system, msos):
    dm, names = fdt_model(system)
    s = structure_of(system)
    for m in msos:
        assert m.causality["mixed"] is True
        for c in ("der", "int"):
            assert m.causality[c] == fdt_usable(dm, names, frozenset(s.names(m.mask)), c), \
                (m.id, c)
    assert sum(m.causality["der"] for m in msos) == 39
    assert sum(m.causality["int"] for m in msos) == 5


def test_ids_are_ordered_by_size_then_equations(msos):
    assert [m.id for m in msos] == [f"MSO{i}" for i in range(1, 56)]
    sizes = [len(m.equations) for m in msos]
    assert sizes == sorted(sizes)
    assert msos[0].equations == ("C18",) and msos[0].faults == ("f_w1",)


def test_eight_smallest_msos_have_the_papers_signatures(msos):
    smallest = sorted(m.faults for m in msos[:8])
    assert smallest == sorted(PAPER_SIGNATURES.values())
    assert len(msos[8].equations) > len(msos[7].equations)


@pytest.mark.parametrize("causality", CAUSALITIES)
def test_isolability_equals_fdt(system, msos, causality):
    dm, _ = fdt_model(system)
    mine = isolability_matrix(mso_arrs(msos, causality), system.faults)
    assert np.array_equal(mine, fdt_isolable(dm, causality))


def test_method_facts_per_causality(system):
    for causality in ("der", "mixed"):
        r = analyze_structural(system, causality=causality)
        assert r.detectable == FAULTS and r.undetectable == ()
        assert r.non_isolable == ()
        assert all(v == () for v in r.isolability.values())
    r = analyze_structural(system, causality="int")
    assert r.detectable == FAULTS
    assert r.non_isolable == (("f1", "f3", "f_phi"), ("f2", "f_theta"))
    assert r.isolability["f1"] == ("f3", "f_phi")
    assert r.isolability["f_theta"] == ("f2",)
    assert r.isolability["f_w1"] == ()


def test_gyro_1_and_3_are_separated_by_the_gyroscopic_msos(msos):
    sets = {m.equations: m.faults for m in msos}
    assert sets[("C1", "C2", "C12", "C13", "C21", "C22")] == ("f1", "f2")
    assert sets[("C2", "C3", "C12", "C13", "C21", "C22")] == ("f2", "f3")


def test_analysis_result_document(system):
    r = analyze_structural(system, causality="der")
    doc = r.to_json()
    assert doc["mode"] == "structural" and doc["causality"] == "der"
    assert len(doc["msos"]) == 55 and len(doc["arrs"]) == 39
    first = doc["msos"][0]
    assert set(first) >= {"id", "equations", "faults", "causality"}
    assert set(first["causality"]) == {"der", "int", "mixed"}
    assert all(not e.startswith("D_") for m in doc["msos"] for e in m["equations"])
    usable = {m["id"] for m in doc["msos"] if m["causality"]["der"]}
    assert {a["id"] for a in doc["arrs"]} == usable
    assert doc["structural"]["mso_count"] == {"der": 39, "int": 5, "mixed": 55}
    assert doc["structural"]["redundancy"] == 8
    assert r.arrs[0].causality == {"der": True, "int": True, "mixed": True}


def test_ids_do_not_depend_on_causality(system):
    ids = {c: {a.id: a.equations for a in analyze_structural(system, causality=c).arrs}
           for c in CAUSALITIES}
    for c in ("der", "int"):
        assert all(ids["mixed"][k] == v for k, v in ids[c].items())


def test_unknown_causality_raises(system):
    with pytest.raises(AnalysisError, match="unknown causality 'both'"):
        analyze_structural(system, causality="both")
    with pytest.raises(AnalysisError, match="unknown causality"):
        mso_arrs((), "diff")


def test_mso_limit_raises(system):
    with pytest.raises(AnalysisError, match="more than 10 MSO sets"):
        find_msos(system, limit=10)


def test_directional_isolability_of_the_papers_arrs():
    arrs = [Arr(k, (), v, ()) for k, v in PAPER_SIGNATURES.items()]
    im = isolability_matrix(arrs, FAULTS)
    i = {f: n for n, f in enumerate(FAULTS)}
    # Theorem 2 sees only f1/f3 ...
    assert pairwise_non_isolable(arrs, FAULTS) == [("f1", "f3")]
    # ... the directional matrix also shows the one-way failures.
    assert not im[i["f1"], i["f3"]] and not im[i["f3"], i["f1"]]
    assert not im[i["f_phi"], i["f1"]] and not im[i["f_phi"], i["f3"]]
    assert im[i["f1"], i["f_phi"]]
    assert not im[i["f_theta"], i["f2"]] and im[i["f2"], i["f_theta"]]
    assert not im.diagonal().any()
    table = isolability_table(arrs, FAULTS)
    assert table.splitlines()[0].split() == list(FAULTS)


def test_undetectable_fault_is_isolable_from_nothing():
    arrs = [Arr("A", ("e1",), ("f1",), ())]
    im = isolability_matrix(arrs, ("f1", "f2"))
    assert im.tolist() == [[False, True], [False, False]]


def test_second_derivative_gets_two_constraints():
    m = model_from_dict({
        "name": "second", "signals": {"unknown": ["x"], "measured": ["y", "a"]},
        "faults": ["f"],
        "equations": [{"id": "e1", "lhs": "y", "expr": "y = x + f"},
                      {"id": "e2", "lhs": "x", "expr": "der(der(x)) = a"}],
    })
    s = structure_of(m)
    assert s.unknowns == ("x", "der(x)", "der(der(x))")
    assert s.equations == ("e1", "e2", "D_x", "D2_x")
    (only,) = find_msos(s)
    assert only.equations == ("e1", "e2") and only.constraints == ("D_x", "D2_x")
    assert only.causality == {"der": True, "int": True, "mixed": True}


def test_constraint_id_clash_raises():
    m = model_from_dict({
        "name": "clash", "signals": {"unknown": ["x"], "measured": ["y"]}, "faults": [],
        "equations": [{"id": "D_x", "lhs": "y", "expr": "y = der(x)"},
                      {"id": "e2", "lhs": "x", "expr": "y = x"}],
    })
    with pytest.raises(ModelError, match="'D_x' clashes"):
        structure_of(m)


def test_sensor_equation_for_unknown_only(system):
    s = structure_of(system)
    with pytest.raises(ModelError, match="cannot measure 'g1'"):
        s.with_sensors(["g1"])


@pytest.mark.parametrize(("level", "count", "fault_free"),
                         [("full", 60, 5), ("assembly", 3, 0), ("subsystem", 2, 0)])
def test_other_levels_equal_fdt(packaged_model, level, count, fault_free):
    model = packaged_model.restrict(level)
    s = structure_of(model)
    msos = find_msos(s)
    dm, names = fdt_model(model)
    assert sorted(sorted(s.names(m.mask)) for m in msos) == \
        sorted(sorted(m) for m in fdt_msos(dm, names))
    assert len(msos) == count
    assert sum(1 for m in msos if not m.faults) == fault_free
