# SPDX-License-Identifier: Apache-2.0
"""Integrated states in residual generators (issue 22 item 2, integral causality): a matched
equation holding ``x`` and ``der(x)`` computes ``x`` as a state (``how = "state"``), the bank
integrates it on the sample grid (exact ZOH when the rate is linear in the state with a
constant coefficient, RK4 otherwise), batch and stream agree, the stored bank is data only."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.errors import ResidualError
from spacecraft_fdi.model import model_from_dict
from spacecraft_fdi.residuals import program
from spacecraft_fdi.residuals.compile import ResidualBank, compile_residuals
from spacecraft_fdi.residuals.generate import generate_residual

RATE_HZ = 10.0
DT = 1.0 / RATE_HZ
TAU = 2.0


def _model(lag: str, sensor: str = "y = x + f") -> Any:
    return model_from_dict({
        "name": "lag", "parameters": {"tau": TAU},
        "signals": {"unknown": ["x"], "measured": ["y"], "inputs": ["u"]},
        "faults": ["f"],
        "equations": [{"id": "E1", "group": "lag", "lhs": "x", "expr": lag},
                      {"id": "E2", "group": "sensor", "lhs": "y", "expr": sensor}]})


ARR = Arr("A", ("E1", "E2"), ("f",), ())
LAG = "tau*der(x) = u - x"


def _columns(bank: ResidualBank, **series: np.ndarray) -> np.ndarray:
    return np.column_stack([series[s] for s in bank.signals])


def _stream(bank: ResidualBank, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    st = bank.stream()
    rs, ws = [], []
    for row in x:
        rs.append(st.step(list(row)))
        ws.append(st.warm)
    return np.array(rs), np.array(ws)


def test_a_lag_is_integrated_as_a_state_and_gives_a_residual():
    r = generate_residual(_model(LAG), ARR, prefer_states=True)
    assert [s.how for s in r.steps] == ["state"]
    assert r.residual_equation == "E2" and str(r.expr) == "-x__state + y"
    assert r.known == ("u", "y") and r.states[0][0] == "x__state"
    assert str(r.state_init) == "y"                 # consistent with E2 at the first tick
    assert "x from E1 (state): der(x) = " in r.describe()
    # by default the derivative form still wins (states only where nothing else works)
    plain = generate_residual(_model(LAG), ARR)
    assert not plain.states and str(plain.expr) == "tau*der(y) - u + y"


def _simulate(t: np.ndarray, u_of: Any, rhs: Any, x0: float) -> np.ndarray:
    sol = solve_ivp(lambda tt, x: [rhs(x[0], u_of(tt))], (t[0], t[-1]), [x0], t_eval=t,
                    rtol=1e-10, atol=1e-12, max_step=DT / 4)
    return sol.y[0]


def test_lag_residual_is_near_zero_nominally_and_moves_with_the_fault():
    r = generate_residual(_model(LAG), ARR, prefer_states=True)
    bank = compile_residuals([r], {"tau": TAU}, rate_hz=RATE_HZ)
    assert bank.state_warmup == [0]                  # initialised consistently: filters only
    t = np.arange(0.0, 120.0, DT)

    def u_of(tt: float) -> float:
        return 1.0 + 0.5 * math.sin(0.2 * tt)

    x = _simulate(t, u_of, lambda xx, uu: (uu - xx) / TAU, 1.0)
    u = np.array([u_of(tt) for tt in t])
    f = np.where(t >= 80.0, 0.2, 0.0)
    cols = _columns(bank, u=u, y=x + f)
    res, warm = bank.batch(cols)
    nominal = warm[:, 0] & (t < 80.0)
    assert nominal.sum() > 300
    assert np.abs(res[nominal, 0]).max() < 0.01
    assert abs(res[-1, 0] - 0.2) < 0.02               # the filtered fault, settled
    # batch == stream, and the stored (JSON) bank gives the same numbers
    rs, ws = _stream(bank, cols)
    assert np.array_equal(ws[:, 0], warm[:, 0])
    assert np.allclose(rs, res, rtol=0, atol=1e-9)
    state = json.loads(json.dumps(bank.to_state()))
    assert any(b.get("kind") == "ode" for b in state["programs"])
    cached = ResidualBank.from_state(state)
    r2, w2 = cached.batch(cols)
    assert np.array_equal(r2, res) and np.array_equal(w2, warm)
    rs2, _ = _stream(cached, cols)
    assert np.array_equal(rs2, rs)


def test_zoh_is_exact_for_a_held_input():
    # y = 0 measured: r = -X, X(0) = 0 (consistent init), u = 1: X = 1 - exp(-t/tau)
    r = generate_residual(_model(LAG), ARR, prefer_states=True)
    bank = compile_residuals([r], {"tau": TAU}, rate_hz=RATE_HZ)
    assert [b.ode.rule for b in bank.programs if b.ode is not None] == ["zoh", "zoh"]
    t = np.arange(0.0, 20.0, DT)
    cols = _columns(bank, u=np.ones_like(t), y=np.zeros_like(t))
    res, _ = bank.batch(cols)
    assert np.allclose(-res[:, 0], 1.0 - np.exp(-t / TAU), rtol=0, atol=1e-12)
    rs, _ = _stream(bank, cols)
    assert np.allclose(rs, res, rtol=0, atol=1e-12)


def test_a_nonlinear_rate_is_integrated_by_rk4_and_matches_solve_ivp():
    r = generate_residual(_model("der(x) = -x*x + u"), ARR, prefer_states=True)
    assert str(r.states[0][1]) == "u - x__state**2"
    bank = compile_residuals([r], {"tau": TAU}, rate_hz=RATE_HZ)
    assert [b.ode.rule for b in bank.programs if b.ode is not None] == ["rk4", "rk4"]
    t = np.arange(0.0, 10.0, DT)
    cols = _columns(bank, u=np.ones_like(t), y=np.zeros_like(t))
    res, _ = bank.batch(cols)
    ref = _simulate(t, lambda _t: 1.0, lambda xx, uu: -xx * xx + uu, 0.0)   # tanh(t)
    assert np.abs(-res[:, 0] - ref).max() < 1e-5
    rs, _ = _stream(bank, cols)
    assert np.allclose(rs, res, rtol=0, atol=1e-12)
    # on a simulated trajectory the residual stays small after the warm-up
    tt = np.arange(0.0, 120.0, DT)

    def u_of(s: float) -> float:
        return 1.0 + 0.3 * math.sin(0.05 * s)

    x = _simulate(tt, u_of, lambda xx, uu: -xx * xx + uu, 1.0)
    cols = _columns(bank, u=np.array([u_of(s) for s in tt]), y=x)
    res, warm = bank.batch(cols)
    assert np.abs(res[warm[:, 0], 0]).max() < 0.01
    cached = ResidualBank.from_state(json.loads(json.dumps(bank.to_state())))
    assert np.array_equal(cached.batch(cols)[0], res)


def test_states_are_used_where_no_other_candidate_works():
    # a quadratic sensor cannot be inverted for x (two roots): the lag integrates x, the
    # residual is nonlinear in the state, which starts at 0 with a warm-up of 4 tau or the
    # filters' (the longer)
    r = generate_residual(_model(LAG, "y = x**2 + f"), ARR)
    assert [s.how for s in r.steps] == ["state"] and r.state_init is None
    bank = compile_residuals([r], {"tau": TAU}, rate_hz=RATE_HZ)
    assert bank.state_warmup[0] >= math.ceil(4 * TAU / DT)
    t = np.arange(0.0, 100.0, DT)
    x = _simulate(t, lambda _t: 1.0, lambda xx, uu: (uu - xx) / TAU, 1.0)
    cols = _columns(bank, u=np.ones_like(t), y=x**2)
    res, warm = bank.batch(cols)
    assert not warm[: bank.state_warmup[0], 0].any()
    assert np.abs(res[warm[:, 0], 0]).max() < 1e-3
    rs, ws = _stream(bank, cols)
    assert np.array_equal(ws[:, 0], warm[:, 0]) and np.allclose(rs, res, atol=1e-9)


def test_structural_msos_with_a_lag_are_covered():
    from spacecraft_fdi.fdi import pipeline

    arrs = pipeline.resolve_arrs("structural", model=_model(LAG, "y = x**2 + f"))
    assert len(arrs) == 1 and not pipeline.SKIPPED_MSOS


def test_an_unstable_state_is_refused_with_a_clear_error():
    r = generate_residual(_model("tau*der(x) = u + x"), ARR, prefer_states=True)
    with pytest.raises(ResidualError, match=r"residual A: its integrated state x__state is "
                                            r"not stable \(rate coefficient 0.5"):
        compile_residuals([r], {"tau": TAU}, rate_hz=RATE_HZ)


def _ode_block() -> dict[str, Any]:
    r = generate_residual(_model(LAG), ARR, prefer_states=True)
    bank = compile_residuals([r], {"tau": TAU}, rate_hz=RATE_HZ)
    return next(b.to_state() for b in bank.programs if b.kind == "ode")


def test_ode_blocks_round_trip_and_are_validated():
    good = _ode_block()
    blk = program.Block.from_state(json.loads(json.dumps(good)))
    assert blk.ode is not None and blk.ode.rule == "zoh" and blk.ode.a == -0.5
    g, x0 = program.build_ode(blk)
    assert x0 is not None and g(*[0.0] * len(blk.inputs)) == 0.0
    bad_rule = {**good, "ode": {**good["ode"], "rule": "euler"}}
    with pytest.raises(program.ProgramError, match="integration rule 'euler' is not one of"):
        program.Block.from_state(bad_rule)
    bad_a = {**good, "ode": {**good["ode"], "a": 0.5}}
    with pytest.raises(program.ProgramError, match="zoh needs a negative finite coefficient"):
        program.Block.from_state(bad_a)
    bad_state = {**good, "ode": {**good["ode"], "state": 99}}
    with pytest.raises(program.ProgramError, match="the state must be one of the inputs"):
        program.Block.from_state(bad_state)
    no_spec = {k: v for k, v in good.items() if k != "ode"}
    with pytest.raises(program.ProgramError, match="has the keys"):
        program.Block.from_state(no_spec)
    bad_init = {**good, "ode": {**good["ode"], "init": False}}
    with pytest.raises(program.ProgramError, match="an ode block has the rate"):
        program.Block.from_state(bad_init)
    with pytest.raises(program.ProgramError, match=r"an ode block \(and only one\) has "
                                                   r"an integration spec"):
        program.validate(program.Block(blk.name, blk.mode, blk.inputs, blk.let, blk.out,
                                       ode=blk.ode))


def test_a_bank_state_with_a_foreign_state_index_is_refused():
    r = generate_residual(_model(LAG), ARR, prefer_states=True)
    state = json.loads(json.dumps(compile_residuals([r], {"tau": TAU},
                                                    rate_hz=RATE_HZ).to_state()))
    for b in state["programs"]:
        if b["kind"] == "ode":
            b["ode"]["state"] = 0
    with pytest.raises(program.ProgramError, match="its state is input 0, not its own"):
        ResidualBank.from_state(state)


def test_a_fault_in_the_rate_of_a_state_is_seen_through_it():
    from spacecraft_fdi.residuals.sensitivity import fault_sensitivity

    m = model_from_dict({
        "name": "lag", "parameters": {"tau": TAU},
        "signals": {"unknown": ["x"], "measured": ["y"], "inputs": ["u"]},
        "faults": ["f", "fu"],
        "equations": [{"id": "E1", "group": "lag", "lhs": "x",
                       "expr": "tau*der(x) = u + fu - x"},
                      {"id": "E2", "group": "sensor", "lhs": "y", "expr": "y = x**2 + f"}]})
    r = generate_residual(m, Arr("A", ("E1", "E2"), ("f", "fu"), ()))
    assert [s.how for s in r.steps] == ["state"]
    assert "fu" in str(r.fault_expr) and "fu" not in str(r.expr)
    assert fault_sensitivity(r, "fu", faults=m.faults, parameters=m.parameters) != "none"


def test_states_replace_derivatives_beyond_the_filter():
    # three lags in series, only the last measured: the derivative form needs der^3(y),
    # beyond the SVF; two integrated states keep the residual within it
    m = model_from_dict({
        "name": "chain", "parameters": {"t1": 1.0, "t2": 2.0, "t3": 3.0},
        "signals": {"unknown": ["x1", "x2", "x3"], "measured": ["y"], "inputs": ["u"]},
        "faults": ["f"],
        "equations": [
            {"id": "E1", "group": "a", "lhs": "x1", "expr": "t1*der(x1) = u - x1"},
            {"id": "E2", "group": "a", "lhs": "x2", "expr": "t2*der(x2) = x1 - x2"},
            {"id": "E3", "group": "a", "lhs": "x3", "expr": "t3*der(x3) = x2 - x3"},
            {"id": "E4", "group": "s", "lhs": "y", "expr": "y = x3 + f"}]})
    r = generate_residual(m, Arr("A", ("E1", "E2", "E3", "E4"), ("f",), ()))
    assert r.states and r.cost[3] <= 2
    bank = compile_residuals([r], m.parameters, rate_hz=RATE_HZ)
    t = np.arange(0.0, 150.0, DT)
    sol = solve_ivp(lambda _t, x: [1.0 - x[0], (x[0] - x[1]) / 2.0, (x[1] - x[2]) / 3.0],
                    (0.0, 150.0), [1.0, 1.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12)
    res, warm = bank.batch(_columns(bank, u=np.ones_like(t), y=sol.y[2]))
    assert warm[:, 0].any() and np.abs(res[warm[:, 0], 0]).max() < 1e-3
