# SPDX-License-Identifier: Apache-2.0
"""The second packaged example, four skewed gyros + star tracker (docs/examples.md): the model
and interface load and fit, the offline analysis gives the documented figures (against the
Fault Diagnosis Toolbox), and the packaged selection is what ``select`` computes."""

from __future__ import annotations

import copy
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
import yaml
from structural_oracle import fdt_isolable, fdt_model, fdt_msos, fdt_usable

from spacecraft_fdi.analysis import analyze
from spacecraft_fdi.analysis.structural import (
    CAUSALITIES,
    find_msos,
    isolability_matrix,
    mso_arrs,
    structure_of,
)
from spacecraft_fdi.errors import InterfaceError, SelectionError
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.model import load_model, model_from_dict
from spacecraft_fdi.model.expr import der
from spacecraft_fdi.resources import config_path
from spacecraft_fdi.selection import load_selection, select_arrs
from spacecraft_fdi.selection.sensitivity import StrongSensitivity, strong_sensitivity

MODEL = config_path("models", "skewed_gyros.yaml")
INTERFACE = config_path("interfaces", "skewed_gyros.yaml")
SELECTION = config_path("selections", "skewed_gyros.yaml")
GYRO_FAULTS = ("f_g1", "f_g2", "f_g3", "f_g4")
FAULTS = (*GYRO_FAULTS, "f_stx", "f_sty", "f_stz", "f_ax", "f_ay", "f_az")

# docs/examples.md, "Analysis results": level -> causality -> number of usable MSOs.
MSO_COUNTS = {"gyros": {"mixed": 1, "der": 1, "int": 1},
              "attitude": {"mixed": 17, "der": 17, "int": 9},
              "system": {"mixed": 168, "der": 145, "int": 106}}
# docs/examples.md, "The packaged selection".
SELECTED = ("MSO3", "MSO5", "MSO17", "MSO23", "MSO31", "MSO65", "MSO114", "MSO132",
            "MSO163")


@pytest.fixture(scope="module")
def model():
    return load_model(MODEL)


@pytest.fixture(scope="module")
def system(model):
    return model.restrict()


def test_model_loads_with_its_levels(model):
    assert model.name == "skewed_gyros"
    assert model.measured == ("g1", "g2", "g3", "g4", "q_x", "q_y", "q_z")
    assert model.inputs == ("ux", "uy", "uz")
    assert model.faults == FAULTS
    assert len(model.equations) == 13
    assert model.restrict().equation_ids == model.restrict("full").equation_ids
    assert model.restrict("gyros").equation_ids == ("G1", "G2", "G3", "G4")
    assert math.isclose(model.parameters["beta"], math.atan(math.sqrt(2.0)), rel_tol=1e-15)


def test_pyramid_axes_are_unit_isotropic_and_any_three_independent(model):
    """sum n_i n_i^T = (4/3) I at beta = atan(sqrt(2)); every triad spans R^3."""
    w = sp.symbols("wx wy wz")
    subs = {sp.Symbol(k): v for k, v in model.parameters.items()}
    axes = []
    for eid in ("G1", "G2", "G3", "G4"):
        eq = model.equation(eid)
        rate_part = -eq.residual.subs({sp.Symbol(eq.lhs): 0, sp.Symbol(f"f_{eq.lhs}"): 0})
        axes.append([float(sp.diff(rate_part, s).subs(subs)) for s in w])
    n = np.array(axes)
    sign = np.sign(n[:, 2])          # residual sign convention: take the +z component positive
    n = n * sign[:, None]
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.allclose(n.T @ n, 4.0 / 3.0 * np.eye(3))
    assert np.allclose(np.degrees(np.arccos(n[:, 2])), 54.7356, atol=1e-4)
    for drop in range(4):
        assert abs(np.linalg.det(np.delete(n, drop, axis=0))) > 0.5


def test_equations_are_in_the_model_driven_simulators_class(model):
    """Dynamic equations linear in der(lhs) with a constant nonzero coefficient; algebraic ones
    linear in their lhs (docs/simulator.md's supported class)."""
    for eq in model.equations:
        x = sp.Symbol(eq.lhs)
        target = der(x) if eq.derivatives else x
        poly = sp.Poly(eq.residual.xreplace({target: sp.Symbol("_t")}), sp.Symbol("_t"))
        assert poly.degree() == 1, eq.id
        coeff = poly.coeffs()[0]
        assert coeff.free_symbols <= {sp.Symbol(p) for p in model.parameters}, eq.id
        assert eq.derivatives <= {eq.lhs}, eq.id


def test_interface_loads_and_fits_the_model(model):
    iface = load_interface(INTERFACE, model=model)
    assert iface.name == "skewed_gyros" and iface.model == "skewed_gyros"
    bus = iface.stream("gyro_bus")
    assert (bus.topic, bus.msgtype, bus.stamp.value) == \
        ("/gyro_bus", "std_msgs/msg/Float64MultiArray", "receipt")
    assert [(c.signal, c.path.text) for c in bus.channels] == \
        [(f"g{i + 1}", f"data[{i}]") for i in range(4)]
    st = iface.stream("star_tracker")
    assert (st.msgtype, st.stamp.value) == ("geometry_msgs/msg/QuaternionStamped", "header")
    assert [c.path.text for c in st.channels] == ["quaternion.x", "quaternion.y",
                                                  "quaternion.z"]
    tq = iface.stream("torque_cmd")
    assert tq.msgtype == "geometry_msgs/msg/WrenchStamped"
    assert [c.path.text for c in tq.channels] == ["wrench.torque.x", "wrench.torque.y",
                                                  "wrench.torque.z"]
    assert all(c.range is not None for s in iface.streams for c in s.channels)
    assert all(s.rate_hz == 10.0 for s in iface.streams)
    assert {c.name: c.fault for c in iface.components} == {
        "gyro_a": "f_g1", "gyro_b": "f_g2", "gyro_c": "f_g3", "gyro_d": "f_g4",
        "st_x": "f_stx", "st_y": "f_sty", "st_z": "f_stz",
        "act_x": "f_ax", "act_y": "f_ay", "act_z": "f_az"}


def test_interface_does_not_fit_the_probe_model():
    with pytest.raises(InterfaceError, match=r"skewed_gyros\.yaml: streams\.gyro_bus\.fields\."
                                             r"g4: 'g4' is not a signal of model deep_space"):
        load_interface(INTERFACE, model=load_model())


@pytest.mark.parametrize("mode", ["paper", "complete"])
@pytest.mark.parametrize("level", ["gyros", "attitude", "system"])
def test_the_papers_rules_find_no_arr(model, mode, level):
    """A skewed gyro relates two rates to its output (in-degree 3): Defs 4-5 label no rate."""
    r = analyze(model, mode=mode, level=level)
    assert r.arrs == () and r.detectable == ()
    assert set(r.undetectable) == set(model.restrict(level).faults)


@pytest.mark.parametrize("level", list(MSO_COUNTS))
@pytest.mark.parametrize("causality", CAUSALITIES)
def test_structural_counts_and_diagnosability(model, level, causality):
    r = analyze(model, mode="structural", level=level, causality=causality)
    assert len(r.arrs) == MSO_COUNTS[level][causality]
    assert r.detectable == model.restrict(level).faults and r.undetectable == ()
    if level == "gyros":    # one parity relation: detects any gyro fault, isolates none
        assert r.non_isolable == (GYRO_FAULTS,)
        assert r.arrs[0].equations == ("G1", "G2", "G3", "G4")
    else:                   # every fault isolable from every other, gyros included
        assert r.non_isolable == ()
        assert all(v == () for v in r.isolability.values())


@pytest.mark.slow
def test_mso_sets_and_isolability_equal_fdt(system):
    dm, names = fdt_model(system)
    s = structure_of(system)
    msos = find_msos(system)
    assert sorted(sorted(s.names(m.mask)) for m in msos) == \
        sorted(sorted(m) for m in fdt_msos(dm, names))
    assert len(msos) == 168
    for m in msos:
        for c in ("der", "int"):
            assert m.causality[c] == fdt_usable(dm, names, frozenset(s.names(m.mask)), c)
    for c in CAUSALITIES:
        mine = isolability_matrix(mso_arrs(msos, c), system.faults)
        assert np.array_equal(mine, fdt_isolable(dm, c))
        assert mine.sum() == 90                 # all 10 x 9 ordered pairs


def _variant(*, orthogonal: bool = False, drop_g4: bool = False):
    raw = yaml.safe_load(MODEL.read_text(encoding="utf-8"))
    d = copy.deepcopy(raw)
    if orthogonal:
        for eq, rate in zip(d["equations"][:3], ("wx", "wy", "wz"), strict=True):
            eq["expr"] = f"{eq['lhs']} = {rate} + f_{eq['lhs']}"
    if orthogonal or drop_g4:
        d["equations"] = [e for e in d["equations"] if e["id"] != "G4"]
        d["signals"]["measured"].remove("g4")
        d["faults"].remove("f_g4")
    return model_from_dict(d)


def test_the_fourth_gyro_is_what_isolates_without_dynamics():
    """docs/examples.md's comparison: gyros + star tracker + kinematics, no dynamics."""
    four = analyze(load_model(MODEL), mode="structural", level="attitude")
    ortho = analyze(_variant(orthogonal=True), mode="structural", level="attitude")
    three = analyze(_variant(drop_g4=True), mode="structural", level="attitude")
    assert four.non_isolable == ()
    assert ortho.non_isolable == (("f_g1", "f_stx"), ("f_g2", "f_sty"), ("f_g3", "f_stz"))
    assert three.non_isolable == (("f_g2", "f_sty"),)
    for m in (_variant(orthogonal=True), _variant(drop_g4=True)):
        assert analyze(m, mode="structural", level="gyros").arrs == ()


# The strong-sensitivity signature of all 168 MSOs (what `select --criterion strong` generates
# 168 residuals for, ~150 s), stored so that the re-selection below takes a second; a sample of
# its rows is regenerated in every run (test_the_stored_signature_matches_fresh_residuals), all
# of them with SPACECRAFT_FDI_FULL_SELECTION=1 (which also prints the file to store when the
# residual generator changes).
STRONG = Path(__file__).resolve().parent.parent / "data" / "skewed_gyros_strong.json"
FULL = os.environ.get("SPACECRAFT_FDI_FULL_SELECTION") == "1"


@pytest.fixture(scope="module")
def structural(model):
    return analyze(model, mode="structural", causality="mixed")


@pytest.fixture(scope="module")
def stored_sensitivity():
    return StrongSensitivity.from_dict(json.loads(STRONG.read_text(encoding="utf-8")))


@pytest.fixture(scope="module")
def fresh_selection(model, structural, stored_sensitivity):
    """``select --criterion strong`` re-run (same ILP) on the stored signature; a generous time
    limit, the tie-break's too (HiGHS proves it in ~1.5 s, more than the default budget of
    0.5 s: with that, which 9-MSO selection comes out depends on the machine), so that a
    loaded machine cannot turn the proven optimum into a time-out."""
    return structural, select_arrs(structural.arrs, structural.faults, criterion="strong",
                                   model=model, sensitivity=stored_sensitivity,
                                   time_limit_s=120.0, tie_break_s=60.0)


def _same_signature(fresh, stored, ids):
    rows = {a: i for i, a in enumerate(stored.ids)}
    # observer residuals (issue 22 item 2: the 31 differential loops): unusable in the stored
    # signature, usable now but never strong, and left out by the strong selection
    # (selection.sensitivity.prefer_non_observers) since every fault is detected without them
    obs = set(fresh.observers)
    for i, a in enumerate(fresh.ids):
        if a in obs:
            assert a in stored.unusable and not fresh.s[i].any(), a
            assert {fresh.classes[(a, f)] for f in fresh.faults if (a, f) in fresh.classes} \
                <= {"transient", "modulated", "none"}, a
            continue
        assert a in rows, f"{a}: usable now, unusable in {STRONG.name}"
        assert fresh.s[i].tolist() == stored.s[rows[a]].tolist(), a
        assert fresh.g[i].tolist() == stored.g[rows[a]].tolist(), a
    assert {k: v for k, v in fresh.classes.items() if k[0] in ids and k[0] not in obs} == \
        {k: v for k, v in stored.classes.items() if k[0] in ids}
    assert set(fresh.unusable) == {a for a in stored.unusable if a in ids} - obs


@pytest.mark.slow
def test_the_stored_signature_matches_fresh_residuals(model, structural, stored_sensitivity):
    """The selected MSOs, the pure parity relation and two MSOs unusable in the stored
    signature (observer residuals now) regenerated now."""
    assert stored_sensitivity.faults == structural.faults
    assert {*stored_sensitivity.ids, *stored_sensitivity.unusable} == \
        {a.id for a in structural.arrs}
    ids = {*SELECTED, "MSO1", *sorted(stored_sensitivity.unusable)[:2]}
    sample = [a for a in structural.arrs if a.id in ids]
    fresh = strong_sensitivity(model, sample, structural.faults)
    _same_signature(fresh, stored_sensitivity, ids)


@pytest.mark.skipif(not FULL, reason="regenerates all 168 residuals (~150 s): set "
                    "SPACECRAFT_FDI_FULL_SELECTION=1")
def test_the_stored_signature_is_current_for_every_mso(model, structural, stored_sensitivity):
    fresh = strong_sensitivity(model, structural.arrs, structural.faults)
    print(json.dumps({"note": json.loads(STRONG.read_text(encoding="utf-8"))["note"],
                      **fresh.to_dict()}, separators=(",", ":")))
    _same_signature(fresh, stored_sensitivity, {a.id for a in structural.arrs})


def test_a_stored_signature_of_other_arrs_is_refused(model, structural, stored_sensitivity):
    with pytest.raises(SelectionError, match="the given sensitivity is for other ARRs"):
        select_arrs(structural.arrs[:20], structural.faults, criterion="strong", model=model,
                    sensitivity=stored_sensitivity)


def test_packaged_selection_equals_a_fresh_select(fresh_selection):
    result, sel = fresh_selection
    packaged = load_selection(SELECTION)
    assert packaged.model == Path(MODEL).resolve()
    assert (packaged.level, packaged.mode, packaged.causality, packaged.criterion,
            packaged.solver, packaged.optimal) == \
        (result.level, "structural", "mixed", "strong", sel.solver, True)
    assert sel.stats["tie_break_proven"], sel.stats
    assert packaged.selected == sel.selected == SELECTED
    for mine, fresh in zip(packaged.arrs, sel.arrs, strict=True):
        assert (mine.equations, mine.faults, mine.known) == \
            (fresh.equations, fresh.faults, fresh.known)


def test_selection_keeps_every_gyro_isolable(fresh_selection):
    _, sel = fresh_selection
    assert sel.optimal and sel.count == 9 and sel.total == 137 and len(sel.unusable) == 31
    assert sel.detectable == FAULTS and sel.non_isolable == ()
    assert all(v == () for v in sel.robust_isolability.values())
    # Each gyro enters some selected residual strongly (so a quiet one exonerates it).
    strong = set().union(*(sel.strong[a] for a in sel.selected))
    assert set(GYRO_FAULTS) <= strong
    # The pure parity relation g1 - g2 + g3 - g4 (MSO1) is generated through linear algebraic
    # blocks (docs/residuals.md); the residuals left out have nonlinear (gyroscopic) loops.
    assert "MSO1" not in sel.unusable
    assert all("nonlinear or differential algebraic loops" in v for v in sel.unusable.values())


def test_model_runs_in_the_model_driven_simulator_and_the_parity_sees_a_gyro_bias(model):
    """The whole model compiles (docs/simulator.md's class); a 1e-4 rad/s bias on gyro 3 moves
    the parity g1 - g2 + g3 - g4 by exactly the bias, whatever the body does."""
    from spacecraft_fdi.modelsim.compile import compile_model
    from spacecraft_fdi.modelsim.integrate import simulate
    from spacecraft_fdi.modelsim.scenario import model_scenario_from_dict

    system = compile_model(model.restrict())
    assert set(system.states) == {"wx", "wy", "wz", "phi", "theta", "psi"}
    scenario = model_scenario_from_dict({
        "duration": 20.0, "rate_hz": 10.0, "initial": {"wx": 1e-3, "wz": 2e-3},
        "inputs": {"ux": 0.0, "uy": {"profile": "sine", "amplitude": 1e-3, "period_s": 10.0},
                   "uz": 0.0},
        "faults": [{"fault": "f_g3", "type": "bias", "start": 10.0, "magnitude": 1e-4}]})
    s = simulate(system, scenario, seed=1).signals
    parity = (np.asarray(s["g1"]) - np.asarray(s["g2"]) + np.asarray(s["g3"])
              - np.asarray(s["g4"]))
    assert np.abs(parity[:100]).max() < 1e-12
    assert np.allclose(parity[100:], 1e-4, rtol=0, atol=1e-12)
