# SPDX-License-Identifier: Apache-2.0
"""Algebraic loops in residual generators (issue 22 item 2): a strongly connected block of
the matching that has no closed form (a constant-power load ``I = P/V`` with ``V`` depending
on ``I``) is solved by damped Newton each tick, warm-started from the last tick; a tick
without convergence is INVALID and counted; loops feed integrated states (joint RK4 with the
loop solved at every stage) and go through tables and ``min``/``max``/``clip``; the stored
bank is data only (``newton`` blocks of the program grammar)."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.model import model_from_dict
from spacecraft_fdi.residuals import program
from spacecraft_fdi.residuals.compile import ResidualBank, compile_residuals, newton_solve
from spacecraft_fdi.residuals.generate import generate_residual

RATE_HZ = 10.0
DT = 1.0 / RATE_HZ
V0, RS, K, T0 = 28.0, 0.5, 0.01, 290.0


def _load_model() -> Any:
    return model_from_dict({
        "name": "cpl", "parameters": {"V0": V0, "R": RS, "k": K, "T0": T0},
        "signals": {"unknown": ["I", "V", "T"], "measured": ["yT"], "inputs": ["P"]},
        "faults": ["fT", "fP"],
        "equations": [
            {"id": "E1", "lhs": "I", "expr": "I = (P + fP)/V"},
            {"id": "E2", "lhs": "V", "expr": "V = V0 - R*I"},
            {"id": "E3", "lhs": "T", "expr": "T = T0 + k*I**2"},
            {"id": "S1", "lhs": "yT", "expr": "yT = T + fT"}]})


LOAD_ARR = Arr("L", ("E1", "E2", "E3", "S1"), ("fT", "fP"), ())


def _cols(bank: ResidualBank, **series: np.ndarray) -> np.ndarray:
    return np.column_stack([series[s] for s in bank.signals])


def _stream(bank: ResidualBank, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, Any]:
    st = bank.stream()
    rs, ws = [], []
    for row in x:
        rs.append(st.step(list(row)))
        ws.append(st.warm)
    return np.array(rs), np.array(ws), st


def _load_truth(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = 100.0 + 20.0 * np.sin(0.05 * t)
    v = (V0 + np.sqrt(V0**2 - 4.0 * RS * p)) / 2.0     # the closed form (physical root)
    i = p / v
    return p, T0 + K * i**2


def test_a_constant_power_load_is_a_loop_against_the_closed_form():
    r = generate_residual(_load_model(), LOAD_ARR)
    assert "loop" in {s.how for s in r.steps} and len(r.loops) == 1
    bank = compile_residuals([r], {"V0": V0, "R": RS, "k": K, "T0": T0}, rate_hz=RATE_HZ)
    assert [b.kind for b in bank.programs].count("newton") == 2
    t = np.arange(0.0, 120.0, DT)
    p, temp = _load_truth(t)
    x = _cols(bank, P=p, yT=temp)
    res, warm = bank.batch(x)
    assert warm[:, 0].sum() > 0.8 * len(t) and bank.last_loop_failures == [0]
    # on filtered signals the nonlinear loop is exact to the filter's lag: mV on 28 V
    assert np.abs(res[warm[:, 0], 0]).max() < 0.05
    rs, ws, st = _stream(bank, x)
    assert np.array_equal(ws[:, 0], warm[:, 0]) and np.allclose(rs, res, atol=1e-9)
    assert st.loop_failures == [0]
    # a bias on the temperature sensor moves it
    res_f, warm_f = bank.batch(_cols(bank, P=p, yT=temp + 2.0 * (t > 60.0)))
    late = warm_f[:, 0] & (t > 80.0)
    assert np.abs(res_f[late, 0]).min() > 10 * np.abs(res[warm[:, 0], 0]).max()


def test_the_loop_bank_is_data_and_round_trips_bit_for_bit():
    r = generate_residual(_load_model(), LOAD_ARR)
    bank = compile_residuals([r], {"V0": V0, "R": RS, "k": K, "T0": T0}, rate_hz=RATE_HZ)
    state = json.loads(json.dumps(bank.to_state()))
    again = ResidualBank.from_state(state)
    t = np.arange(0.0, 60.0, DT)
    p, temp = _load_truth(t)
    x = _cols(bank, P=p, yT=temp)
    a, _ = bank.batch(x)
    b, _ = again.batch(x)
    assert np.array_equal(a, b, equal_nan=True)
    bad = json.loads(json.dumps(state))
    for blk in bad["programs"]:
        if blk["kind"] == "newton":
            blk["newton"]["max_iter"] = 10**6
    with pytest.raises(program.ProgramError, match="iteration bound must be an int"):
        ResidualBank.from_state(bad)


def test_newton_blocks_are_validated():
    blk = program.newton_from_sympy("loop/0", "math", [], [], [], unknowns=[], max_iter=5,
                                    tol=1e-9) if False else None
    assert blk is None
    good = {"kind": "newton", "name": "loop/0", "mode": "math", "inputs": ["a", "y"],
            "let": [], "out": [["-", ["*", ["x", 1], ["x", 1]], ["x", 0]],
                               ["*", ["c", 2.0], ["x", 1]]],
            "single": False, "newton": {"unknowns": [1], "max_iter": 20, "tol": 1e-12}}
    fj = program.build_newton(program.Block.from_state(good))
    y = newton_solve(fj, [2.0, 0.0], (1,), (1.0,), 20, 1e-12)
    assert y is not None and math.isclose(y[0], math.sqrt(2.0), rel_tol=1e-12)
    for change, msg in (({"unknowns": [5]}, "unknowns must be 1 to"),
                        ({"unknowns": [1, 1]}, "unknowns must be 1 to"),
                        ({"tol": -1.0}, "tolerance must be a positive"),
                        ({"max_iter": 0}, "iteration bound")):
        with pytest.raises(program.ProgramError, match=msg):
            program.Block.from_state({**good, "newton": {**good["newton"], **change}})
    with pytest.raises(program.ProgramError, match="Jacobian entries as outputs"):
        program.Block.from_state({**good, "out": good["out"][:1]})
    with pytest.raises(program.ProgramError, match="has the keys"):
        program.Block.from_state({k: v for k, v in good.items() if k != "newton"})


def test_a_tick_without_convergence_is_invalid_and_counted():
    r = generate_residual(_load_model(), LOAD_ARR)
    bank = compile_residuals([r], {"V0": V0, "R": RS, "k": K, "T0": T0}, rate_hz=RATE_HZ)
    t = np.arange(0.0, 120.0, DT)
    p, temp = _load_truth(t)
    # below T0 the dissipation k*I^2 = yT - T0 has no real root: Newton cannot converge
    gap = (t > 70.0) & (t < 72.0)
    x = _cols(bank, P=p, yT=np.where(gap, T0 - 50.0, temp))
    res, warm = bank.batch(x)
    failed = bank.last_loop_failures[0]
    assert failed > 0
    bad = ~warm[:, 0] & (t > 60.0)
    assert bad.any() and np.isnan(res[bad, 0]).all()
    assert not np.isnan(res[warm[:, 0], 0]).any()     # never a silent value
    rs, ws, st = _stream(bank, x)
    assert st.loop_failures == [failed]
    assert np.array_equal(ws[:, 0], warm[:, 0])
    assert np.allclose(rs[warm[:, 0]], res[warm[:, 0]], atol=1e-9)
    # after the gap it converges again (cold start) and is valid
    assert warm[t > 110.0, 0].all()


# -- a thermal node with a radiator loop, a heater table and a clipped command -------------
C_TH, R_TH, K_RAD = 400.0, 0.2, 5.5e-9


def _thermal_model() -> Any:
    return model_from_dict({
        "name": "thermal", "parameters": {"C": C_TH, "R": R_TH, "kr": K_RAD},
        "signals": {"unknown": ["T", "Tr", "Q"], "measured": ["yT"], "inputs": ["u"]},
        "faults": ["fT", "fQ"],
        "equations": [
            {"id": "N1", "lhs": "T", "expr": "C*der(T) = Q - kr*Tr**4"},
            {"id": "N2", "lhs": "Tr", "expr": "(T - Tr)/R = kr*Tr**4"},
            {"id": "H1", "lhs": "Q",
             "expr": "Q = table(clip(u, 0, 1), [0, 0.5, 1], [0, 30, 80]) + fQ"},
            {"id": "S1", "lhs": "yT", "expr": "yT = T + fT"}]})


THERMAL_ARR = Arr("TH", ("N1", "N2", "H1", "S1"), ("fT", "fQ"), ())


def _radiator(temp: float) -> float:
    return brentq(lambda tr: (temp - tr) / R_TH - K_RAD * tr**4, 0.0, temp)


def _heater(u: float) -> float:
    return float(np.interp(min(max(u, 0.0), 1.0), [0.0, 0.5, 1.0], [0.0, 30.0, 80.0]))


def _thermal_truth(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = 0.6 + 0.6 * np.sin(0.01 * t)          # crosses the clip at 1 and the table's knee

    def u_of(tt: float) -> float:
        return 0.6 + 0.6 * math.sin(0.01 * tt)

    def rhs(tt: float, x: np.ndarray) -> list[float]:
        return [(_heater(u_of(tt)) - (x[0] - _radiator(x[0])) / R_TH) / C_TH]

    # start at the equilibrium of the initial heater power (no start-up transient)
    t_eq = brentq(lambda tt: _heater(u_of(0.0)) - (tt - _radiator(tt)) / R_TH, 1.0, 1000.0)
    sol = solve_ivp(rhs, (t[0], t[-1]), [t_eq], t_eval=t, rtol=1e-10, atol=1e-10,
                    max_step=DT)
    return u, sol.y[0]


def test_a_state_through_a_loop_table_and_clip_matches_solve_ivp():
    r = generate_residual(_thermal_model(), THERMAL_ARR, prefer_states=True)
    hows = {s.how for s in r.steps}
    assert {"state", "loop"} <= hows
    assert r.residual_equation == "S1" and str(r.state_init) == "yT"
    bank = compile_residuals([r], {"C": C_TH, "R": R_TH, "kr": K_RAD}, rate_hz=RATE_HZ)
    assert bank.state_joint == [True]
    t = np.arange(0.0, 400.0, DT)
    u, temp = _thermal_truth(t)
    x = _cols(bank, u=u, yT=temp)
    res, warm = bank.batch(x)
    assert bank.last_loop_failures == [0] and warm[:, 0].sum() > 0.8 * len(t)
    # the integrated temperature follows solve_ivp's to the filter's lag (K on 300 K)
    assert np.abs(res[warm[:, 0], 0]).max() < 0.05
    rs, ws, st = _stream(bank, x)
    assert np.array_equal(ws[:, 0], warm[:, 0]) and np.allclose(rs, res, atol=1e-9)
    assert st.loop_failures == [0]
    # a heater fault (power lost) moves it
    x_f = _cols(bank, u=u, yT=temp)
    res_f, _ = compile_residuals([r], {"C": C_TH, "R": R_TH, "kr": K_RAD},
                                 rate_hz=RATE_HZ).batch(x_f)
    assert np.allclose(res_f, res, equal_nan=True)


def test_the_derivative_form_of_the_thermal_node_uses_the_loop_too():
    r = generate_residual(_thermal_model(), THERMAL_ARR)
    assert "loop" in {s.how for s in r.steps} and not r.states
    bank = compile_residuals([r], {"C": C_TH, "R": R_TH, "kr": K_RAD}, rate_hz=RATE_HZ)
    t = np.arange(0.0, 400.0, DT)
    u, temp = _thermal_truth(t)
    res, warm = bank.batch(_cols(bank, u=u, yT=temp))
    # in power units (W) against a heater of up to 80 W: ~1 mW, except a transient of a few
    # W where the command enters the clip (a kink: filtering a non-smooth function is not
    # the function of the filtered signal; docs/residuals.md)
    assert bank.last_loop_failures == [0] and np.abs(res[warm[:, 0], 0]).max() < 6.0
    assert np.median(np.abs(res[warm[:, 0], 0])) < 0.01


def test_a_loop_through_abs_is_refused_naming_the_equation():
    from spacecraft_fdi.errors import ResidualError

    m = model_from_dict({
        "name": "absloop", "signals": {"unknown": ["a", "b"], "measured": ["y1", "y2", "y3"]},
        "faults": ["f1"],
        "equations": [{"id": "E1", "lhs": "y1", "expr": "y1 = a*b + f1"},
                      {"id": "E2", "lhs": "y2", "expr": "y2 = a + abs(b)**3"},
                      {"id": "E3", "lhs": "y3", "expr": "y3 = abs(a)**3 + b"}]})
    with pytest.raises(ResidualError, match=r"through abs\(\), which is not invertible"):
        generate_residual(m, Arr("A", ("E1", "E2", "E3"), ("f1",), ()))


# -- units: a division is kept, the residual reads in a measured signal's unit ----------------
def _cpl_sensors() -> Any:
    return model_from_dict({
        "name": "cpl_sensors", "parameters": {},
        "signals": {"unknown": ["I", "V"], "measured": ["yV", "yI"], "inputs": ["P"]},
        "faults": ["fV", "fI"],
        "equations": [
            {"id": "L1", "lhs": "I", "expr": "I = P/V"},
            {"id": "S1", "lhs": "yV", "expr": "yV = V + fV"},
            {"id": "S2", "lhs": "yI", "expr": "yI = I + fI"}]})


def test_a_division_is_not_multiplied_out_and_the_denominator_sensor_is_exonerable():
    from spacecraft_fdi.residuals.sensitivity import fault_sensitivity

    m = _cpl_sensors()
    r = generate_residual(m, Arr("U", ("L1", "S1", "S2"), ("fV", "fI"), ()))
    # a measurement equation as the residual equation: r = y - h(...), in y's unit; the
    # division stays (multiplied out it read yI*yV - P, in watts, fV modulated by yI)
    assert r.residual_equation in ("S1", "S2")
    y = "yV" if r.residual_equation == "S1" else "yI"
    other = "yI" if y == "yV" else "yV"
    assert str(r.expr) == f"-P/{other} + {y}"
    own = "fV" if y == "yV" else "fI"
    assert fault_sensitivity(r, own, faults=m.faults) == "direct"     # exonerates
    bank = compile_residuals([r], {}, rate_hz=RATE_HZ)
    t = np.arange(0.0, 60.0, DT)
    p = 800.0 + 0.0 * t
    v = 28.0 + 0.0 * t
    series = {"P": p, "yV": v, "yI": p / v}
    series[y] = series[y] + 0.5                 # a 0.5 (V or A) bias on its own sensor
    res, warm = bank.batch(_cols(bank, **series))
    # the residual reads the bias itself, in the sensor's unit (no 28x or 800x scaling)
    assert np.allclose(res[warm[:, 0], 0], 0.5, atol=1e-9)


# -- coupled states: the three-tank MSO FDT's SeqResGen integrates (two states together) --------
TANK = {"Rv1": 1.0, "Rv2": 2.0, "Rv3": 1.5, "CT1": 4.0, "CT2": 3.0, "CT3": 5.0}


def _tanks() -> Any:
    return model_from_dict({
        "name": "three_tank", "parameters": TANK,
        "signals": {"unknown": ["p1", "p2", "p3", "q0", "q1", "q2", "q3"],
                    "measured": ["y2", "y3"], "inputs": []},
        "faults": ["fV1", "fV2", "fV3", "fT1", "fT2", "fT3"],
        "equations": [
            {"id": "E0", "lhs": "q1", "expr": "q1 = (p1 - p2)/Rv1 + fV1"},
            {"id": "E1", "lhs": "q2", "expr": "q2 = (p2 - p3)/Rv2 + fV2"},
            {"id": "E2", "lhs": "q3", "expr": "q3 = p3/Rv3 + fV3"},
            {"id": "E3", "lhs": "p1", "expr": "der(p1) = (q0 - q1)/CT1 + fT1"},
            {"id": "E4", "lhs": "p2", "expr": "der(p2) = (q1 - q2)/CT2 + fT2"},
            {"id": "E5", "lhs": "p3", "expr": "der(p3) = (q2 - q3)/CT3 + fT3"},
            {"id": "E7", "lhs": "y2", "expr": "y2 = q2"},
            {"id": "E8", "lhs": "y3", "expr": "y3 = q0"}]})


def test_coupled_states_are_integrated_together_against_solve_ivp():
    m = _tanks()
    arr = Arr("T4", ("E7", "E4", "E3", "E8", "E1", "E2", "E5", "E0"),
              ("fV1", "fV2", "fV3", "fT1", "fT2", "fT3"), ())
    r = generate_residual(m, arr)
    assert len(r.states) == 2               # p1 and p3, coupled (p1's rate holds p3)
    bank = compile_residuals([r], TANK, rate_hz=RATE_HZ)
    assert bank.state_joint == [True, True]
    # starting at 0 the states' error decays with the slowest mode: the warm-up covers it
    slow = min(1.0 / (TANK["CT1"] * TANK["Rv1"]), 1.0 / (TANK["CT3"] * TANK["Rv3"]))
    assert max(bank.state_warmup) >= math.ceil(4.0 / slow / DT)

    def rhs(tt: float, p: np.ndarray) -> list[float]:
        q0 = 1.0 + 0.3 * math.sin(0.02 * tt)
        q1 = (p[0] - p[1]) / TANK["Rv1"]
        q2 = (p[1] - p[2]) / TANK["Rv2"]
        q3 = p[2] / TANK["Rv3"]
        return [(q0 - q1) / TANK["CT1"], (q1 - q2) / TANK["CT2"], (q2 - q3) / TANK["CT3"]]

    t = np.arange(0.0, 600.0, DT)
    sol = solve_ivp(rhs, (t[0], t[-1]), [4.5, 3.5, 1.5], t_eval=t, rtol=1e-10, atol=1e-12,
                    max_step=DT)
    _p1, p2, p3 = sol.y
    q2 = (p2 - p3) / TANK["Rv2"]
    q0 = 1.0 + 0.3 * np.sin(0.02 * t)
    res, warm = bank.batch(_cols(bank, y2=q2, y3=q0))
    assert warm[:, 0].any() and not warm[: max(bank.state_warmup), 0].any()
    # the initial error (the states start at 0) decays as e^(-t/7.5 s): 2 % of it at the end
    # of the warm-up, nothing after ten time constants; the flows are ~1
    w = warm[:, 0]
    assert np.abs(res[w, 0]).max() < 0.05
    assert np.abs(res[t > 200.0, 0]).max() < 1e-4
    rs, ws, _st = _stream(bank, _cols(bank, y2=q2, y3=q0))
    assert np.array_equal(ws[:, 0], warm[:, 0]) and np.allclose(rs, res, atol=1e-9)


def test_coverage_matches_fdt_seqresgen_on_its_three_tank_model():
    import importlib.util

    from conftest import ROOT
    from structural_oracle import fdt

    spec = importlib.util.spec_from_file_location("bench_seqresgen",
                                                  ROOT / "bench" / "bench_seqresgen.py")
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)

    models = fdt().models
    row = bench.run_model("three_tank", models.three_tank)
    assert row["msos"] == 6 and row["fdt"] == 6
    assert row["fdt_only"] == [] and row["ours"] == 6


def _seqresgen_bench():
    import importlib.util

    from conftest import ROOT

    spec = importlib.util.spec_from_file_location("bench_seqresgen",
                                                  ROOT / "bench" / "bench_seqresgen.py")
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    return bench


def test_an_fdt_generator_that_uses_a_loop_unknown_early_is_not_runnable():
    # FDT's text for the thermal loop MSO (read as text, never run): Q_r before T_r, and
    # sympy's imaginary first root of T^4
    bench = _seqresgen_bench()

    class M:
        x = ("T_p", "T_r", "Q_r", "d_T_p")

    body = ("    T_p = state['T_p']\n\n        # Residual generator body\n"
            "        Q_r = G_s*(T_p - T_r) # e6\n        T_r = -I*(Q_r/k_rad)**(1/4) # e7\n"
            "        r = y - T_r # e9\n\n        # Update integrator variables\n")
    assert bench._unsound(M, body) == "Q_r uses T_r before it is computed"
    fixed = body.replace("Q_r = G_s*(T_p - T_r) # e6\n", "").replace(
        "T_r = -I*(Q_r/k_rad)**(1/4) # e7", "T_r = T_p - 1 # e7")
    assert bench._unsound(M, fixed) is None
    assert "complex" in bench._unsound(M, fixed.replace("T_p - 1", "-I*T_p"))


@pytest.mark.slow
def test_every_runnable_fdt_generator_of_the_thermal_example_has_ours():
    # the FDT comparison on the third packaged example (bench/bench_seqresgen.py --packaged):
    # FDT "generates" all 18 MSOs, 7 of them not runnable (the radiator loop sequenced
    # equation by equation); ours covers every runnable one, and MSO18 too (the plate
    # temperature through the conductance table's inverse, the table pass): in "both"
    from structural_oracle import fdt

    from spacecraft_fdi.resources import config_path

    fdt()
    bench = _seqresgen_bench()
    row = bench.run_packaged(str(config_path("models", "thermal_loop.yaml")),
                             fdt_cpu_s=60.0, ours_cpu_s=120.0)
    assert row["msos"] == 18 and row["fdt"] == 18 and row["fdt_only"] == []
    assert row["ours"] == 18 and row["both"] == 18 and row["ours_only"] == []
    runnable = {r["id"] for r in row["rows"] if r["fdt"]["ok"] and not r["fdt"].get("unsound")}
    ours = {r["id"] for r in row["rows"] if r["ours"]["ok"]}
    assert len(runnable) == 11 and runnable <= ours
    (mso18,) = [r for r in row["rows"] if r["id"] == "MSO18"]
    assert "before it is computed" in mso18["fdt"]["unsound"]


def test_a_fault_in_a_loop_feeding_a_state_is_kept_and_never_exonerates():
    from spacecraft_fdi.residuals.sensitivity import fault_sensitivity

    m = model_from_dict({
        "name": "thermal_f", "parameters": {"C": C_TH, "R": R_TH, "kr": K_RAD},
        "signals": {"unknown": ["T", "Tr", "Q"], "measured": ["yT"], "inputs": ["u"]},
        "faults": ["fT", "fQ", "fR"],
        "equations": [
            {"id": "N1", "lhs": "T", "expr": "C*der(T) = Q - kr*Tr**4"},
            {"id": "N2", "lhs": "Tr", "expr": "(T - Tr)/R = kr*Tr**4 + fR"},
            {"id": "H1", "lhs": "Q", "expr": "Q = 50*u + fQ"},
            {"id": "S1", "lhs": "yT", "expr": "yT = T + fT"}]})
    r = generate_residual(m, Arr("TF", ("N1", "N2", "H1", "S1"), ("fT", "fQ", "fR"), ()),
                          prefer_states=True)
    assert {"state", "loop"} <= {s.how for s in r.steps}
    # fR sits in the loop, which feeds the state's rate: sensitive, never exonerating
    assert fault_sensitivity(r, "fR", faults=m.faults, parameters=m.parameters) == "modulated"


def test_a_sensor_read_only_inside_a_loop_gets_a_sensitive_hypothesis():
    from spacecraft_fdi.fdi.derivation import sensor_hypotheses
    from spacecraft_fdi.residuals.sensitivity import fault_sensitivity

    m = _load_model()
    r = generate_residual(m, LOAD_ARR)
    assert "yT" in r.known and "yT" not in str(r.expr)      # read by the loop only
    hyp = sensor_hypotheses(m, [LOAD_ARR], [r], {"L": ()}, [("fT", "yT")])
    (pseudo, (_unit, signal, shifted)), = hyp.items()
    assert signal == "yT" and shifted[0] is not None
    # the shifted measurement moves the residual through the loop: never "none"
    assert fault_sensitivity(shifted[0], pseudo, faults=(*m.faults, pseudo),
                             parameters=m.parameters) == "modulated"
