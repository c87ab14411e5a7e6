# SPDX-License-Identifier: Apache-2.0
"""Observer residuals (issue 22 item 2, "a residual for every MSO"): the differential loops
of the skewed gyros (coupled rigid-body rates whose torn state has a neutral,
signal-dependent linearisation) get a residual whose state is integrated with output
injection from the residual itself, ``x' = g - K dr/dx r / |dr/dx|^2`` (generate.py step 8,
docs/residuals.md "Observer residuals"): the initial error decays with ``tau_o = 1/K``,
faults the injection absorbs are ``transient``, a diverging state is INVALID and counted."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from typing import Any

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.model.loader import load_model
from spacecraft_fdi.residuals.compile import (
    OBSERVER_STATE_LIMIT,
    FilterSpec,
    ResidualBank,
)
from spacecraft_fdi.residuals.generate import (
    OBSERVER_GAIN,
    OBSERVER_SCALE,
    Residual,
    _zero_faults,
    generate_residual,
    observer_functions,
)
from spacecraft_fdi.residuals.sensitivity import EXONERATING, fault_sensitivity

SKEWED = "config/models/skewed_gyros.yaml"
PROBE = "config/models/deep_space_probe.yaml"
MSO18 = Arr("MSO18", ("G1", "G2", "D1", "D2"), ("f_g1", "f_g2", "f_ax", "f_ay"), ())
"""Two gyros and two Euler equations: the rate about z enters only through the gyroscopic
terms; refused before the observer pass (docs/examples.md, "Limitations found")."""
RATE_HZ = 10.0
ONSET_S = 250.0


@pytest.fixture(scope="module")
def skewed() -> Any:
    return load_model(SKEWED)


@pytest.fixture(scope="module")
def mso18(skewed: Any) -> Residual:
    return generate_residual(skewed, MSO18)


def _torque(t: float) -> np.ndarray:
    return 0.1 * np.array([2e-3 * math.sin(0.05 * t), 1.5e-3 * math.cos(0.031 * t),
                           1e-3 * math.sin(0.02 * t + 1.0)])


def _truth(model: Any, bank: ResidualBank, *, duration_s: float = 500.0, f_ax: float = 0.0,
           bias_g1: float = 0.0, noise: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The true rigid body (solve_ivp) under a smooth torque, its gyros sampled at 10 Hz,
    faults from :data:`ONSET_S`: ``(t, columns in bank.signals order)``. The observer starts
    at 0, the true rates at (1, -2, 1.5)e-4 rad/s: a wrong initial state."""
    p = model.parameters
    ix, iy, iz, beta = p["Ix"], p["Iy"], p["Iz"], p["beta"]

    def rhs(t: float, w: np.ndarray) -> list[float]:
        ux, uy, uz = _torque(t)
        ux += f_ax * (t >= ONSET_S)
        wx, wy, wz = w
        return [(ux - (iz - iy) * wy * wz) / ix, (uy - (ix - iz) * wz * wx) / iy,
                (uz - (iy - ix) * wx * wy) / iz]

    ts = np.arange(0.0, duration_s, 1.0 / RATE_HZ)
    sol = solve_ivp(rhs, (0.0, duration_s), [1e-4, -2e-4, 1.5e-4], t_eval=ts, rtol=1e-11,
                    atol=1e-14, max_step=0.05)
    w = sol.y
    rng = np.random.default_rng(3)
    cols = {"g1": math.sin(beta) * w[0] + math.cos(beta) * w[2] + bias_g1 * (ts >= ONSET_S),
            "g2": math.sin(beta) * w[1] + math.cos(beta) * w[2]}
    u = np.array([_torque(t) for t in ts]).T
    cols.update(ux=u[0], uy=u[1])
    x = np.column_stack([cols[s] for s in bank.signals])
    if noise:
        x = x + noise * rng.standard_normal(x.shape)
    return ts, x


def _open_loop(r: Residual) -> Residual:
    """The same residual with its state integrated open loop (no injection)."""
    rates = tuple((f"{s.variable}__state", _zero_faults(s.value, set(MSO18.faults)))
                  for s in r.steps if s.how == "state")
    return dataclasses.replace(r, states=rates, observer=False)


@pytest.mark.slow
def test_the_refused_differential_loop_gets_an_observer_residual(skewed: Any,
                                                                 mso18: Residual) -> None:
    r = mso18
    assert r.observer and not r.loops
    assert [s.how for s in r.steps].count("state") == 1
    # the torn rate wy and the running mean of |dr/dwy|^2 (the Levenberg scale)
    assert [n for n, _g in r.states] == ["wy__state", OBSERVER_SCALE]
    assert sp.Symbol(OBSERVER_GAIN) in r.states[0][1].free_symbols      # the injection
    classes = {f: fault_sensitivity(r, f, faults=skewed.faults, parameters=skewed.parameters)
               for f in MSO18.faults}
    # f_ax enters the residual equation only: absorbed by the injection (transient); the
    # others also reach the state's rate (sustained through a signal-dependent gain)
    assert classes == {"f_ax": "transient", "f_ay": "modulated", "f_g1": "modulated",
                       "f_g2": "modulated"}
    assert not set(classes.values()) & EXONERATING


@pytest.mark.slow
def test_the_initial_error_decays_with_the_observer_time_constant(skewed: Any,
                                                                  mso18: Residual) -> None:
    bank = ResidualBank([mso18], skewed.parameters, rate_hz=RATE_HZ)
    tau = FilterSpec().observer_time_s
    assert tau == pytest.approx(4 * 3 / (2 * math.pi * 0.1))
    # INVALID for warmup_factor observer time constants
    assert bank.state_warmup == [math.ceil(4.0 * tau * RATE_HZ)] * 2
    _ts, x = _truth(skewed, bank)
    r, warm = bank.batch(x)
    r = r[:, 0]
    assert not warm[: bank.state_warmup[0], 0].any() and warm[bank.state_warmup[0] + 1:, 0].all()
    # the initial error (the state starts at 0, the filters at rest) decays with tau_o
    k30, k60 = int(30 * RATE_HZ), int(60 * RATE_HZ)
    rate = math.log(abs(r[k30]) / abs(r[k60])) / 30.0
    assert rate == pytest.approx(1.0 / tau, rel=0.25)
    peak = np.max(np.abs(r[: int(20 * RATE_HZ)]))
    after = np.abs(r[warm[:, 0]])
    assert after.max() < 0.03 * peak                        # warm: the error has decayed
    assert np.abs(r[int(150 * RATE_HZ):]).max() < 2e-6        # N*m: ~0 (filter effects)
    # open loop (no injection), the same wrong initial state stays in the residual
    ol = ResidualBank([_open_loop(mso18)], skewed.parameters, rate_hz=RATE_HZ)
    r_ol, _w = ol.batch(x)
    assert np.abs(r_ol[int(150 * RATE_HZ):, 0]).max() > 10 * np.abs(r[int(150 * RATE_HZ):]).max()


@pytest.mark.slow
def test_stream_and_batch_agree_and_the_stored_bank_gives_the_same_bits(
        skewed: Any, mso18: Residual) -> None:
    bank = ResidualBank([mso18], skewed.parameters, rate_hz=RATE_HZ)
    _ts, x = _truth(skewed, bank, duration_s=200.0, noise=3e-7)
    rb, wb = bank.batch(x)
    st = bank.stream()
    rs = np.array([st.step(list(row)) for row in x])
    scale = np.nanmax(np.abs(rb))
    assert np.nanmax(np.abs(rs - rb)) <= 1e-9 * scale
    again = ResidualBank.from_state(json.loads(json.dumps(bank.to_state())))
    assert again.state_observer == [True, True]
    r2, w2 = again.batch(x)
    assert np.array_equal(r2, rb, equal_nan=True) and np.array_equal(w2, wb)
    st2 = again.stream()
    assert np.array_equal(np.array([st2.step(list(row)) for row in x]), rs, equal_nan=True)
    assert bank.last_loop_failures == [0] and st.loop_failures == [0]


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["f_ax", "bias_g1"])
def test_fault_responses(skewed: Any, mso18: Residual, fault: str) -> None:
    """A torque fault of the residual equation (class transient) and a gyro bias (modulated:
    its sustained part goes with the body rates, small here) are both seen at their onset;
    the bias is absorbed by the observer within a few time constants."""
    bank = ResidualBank([mso18], skewed.parameters, rate_hz=RATE_HZ)
    _ts, x0 = _truth(skewed, bank)
    kw = {"f_ax": {"f_ax": 1e-4}, "bias_g1": {"bias_g1": 1e-5}}[fault]
    _ts, x1 = _truth(skewed, bank, **kw)
    d = bank.batch(x1)[0][:, 0] - bank.batch(x0)[0][:, 0]
    k0 = int(ONSET_S * RATE_HZ)
    nominal = np.abs(bank.batch(x0)[0][k0 - 500:k0, 0]).max()
    assert np.abs(d[k0:k0 + int(20 * RATE_HZ)]).max() > 10 * nominal     # seen at onset
    if fault == "bias_g1":
        tau = FilterSpec().observer_time_s
        later = np.abs(d[k0 + int(5 * tau * RATE_HZ):]).max()
        assert later < 0.01 * np.abs(d[k0:]).max()                      # transient


def test_a_diverging_observer_state_is_invalid_and_counted() -> None:
    """x' = x^2 + 10 + K (y - x) blows up within a second: every tick after is INVALID (NaN)
    and counted, in batch and stream alike; never a silent value."""
    y, xs, k = sp.Symbol("y"), sp.Symbol("x__state"), sp.Symbol(OBSERVER_GAIN)
    expr = y - xs
    r = Residual("R", ("E1", "E2"), (), "E2", (), fault_expr=expr, expr=expr, known=("y",),
                 states=(("x__state", xs**2 + 10 + k * (y - xs)),), observer=True)
    bank = ResidualBank([r], {}, rate_hz=RATE_HZ)
    assert bank.state_observer == [True] and bank.state_joint == [True]
    x = np.zeros((200, 1))
    rb, wb = bank.batch(x)
    st = bank.stream()
    rs = np.array([st.step([0.0]) for _ in range(200)])
    bad = np.isnan(rb[:, 0])
    assert bad[20:].all() and not wb[bad, 0].any()
    assert np.array_equal(np.isnan(rs[:, 0]), bad)
    assert bank.last_loop_failures == st.loop_failures == [int(bad.sum())]
    assert OBSERVER_STATE_LIMIT == 1e6


def test_the_markers_classify_without_exonerating() -> None:
    transient, observed = observer_functions()
    f1, f2, g = sp.symbols("f1 f2 g")
    expr = g + transient(3 * f1) + observed(g * f2) + transient(f2)
    r = Residual("R", (), ("f1", "f2", "f3"), "E", (), fault_expr=expr, expr=g)
    cls = {f: fault_sensitivity(r, f, faults=("f1", "f2", "f3")) for f in ("f1", "f2", "f3")}
    assert cls == {"f1": "transient", "f2": "modulated", "f3": "none"}
    assert transient(sp.Integer(0)) == 0 and observed(sp.Integer(0)) == 0
    assert "transient" not in EXONERATING


def _covered(model_path: str, names: list[str]) -> dict[str, Residual]:
    """Derive the named MSOs of a packaged model's structural analysis (only those: the
    full derivation takes minutes), each kept as resolve_arrs keeps it (order <= 2)."""
    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.residuals.generate import max_derivative_order

    model = load_model(model_path)
    arrs = {a.id: a for a in analyze(model, mode="structural", causality="mixed").arrs}
    out = {}
    for name in names:
        r = generate_residual(model, arrs[name])
        order = max(max_derivative_order(e) for e in (r.expr, *(g for _n, g in r.states)))
        assert order <= FilterSpec().order - 1, (name, order)
        out[name] = r
    return out


FULL_COVERAGE = os.environ.get("SPACECRAFT_FDI_FULL_COVERAGE") == "1"
"""The two coverage tests derive every formerly refused MSO (about 30 s of CPU each since the
observer's normaliser is built unevaluated and its fault response expanded for the winning
candidate only, residuals/generate.py; 10-15 min each before): opt-in, like the full
168-residual regeneration (SPACECRAFT_FDI_FULL_SELECTION). Every run derives the observer
path on MSO18 (the tests above); the figures are in bench/RESULTS.md."""
_OPT_IN = pytest.mark.skipif(not FULL_COVERAGE, reason="derives every formerly refused MSO "
                             "(~30 s of CPU): set SPACECRAFT_FDI_FULL_COVERAGE=1")


@pytest.mark.slow
@_OPT_IN
def test_every_structural_mso_of_the_skewed_gyros_has_a_residual() -> None:
    """168 of 168: the 137 that derived before (the stored signature's usable rows, derived
    unchanged: test_scenarios_skewed_offline checks them against fresh residuals) and the 31
    it lists as unusable, all observer residuals now (about 30 s of CPU; was 10 min)."""
    from pathlib import Path

    stored = json.loads((Path(__file__).resolve().parents[1] / "data" /
                         "skewed_gyros_strong.json").read_text(encoding="utf-8"))
    refused = sorted(stored["unusable"])
    assert len(stored["ids"]) == 137 and len(refused) == 31
    got = _covered(SKEWED, refused)
    assert all(r.observer for r in got.values())
    assert len(stored["ids"]) + len(got) == 168


PROBE_REFUSED = ("MSO33", "MSO34", "MSO35", "MSO43", "MSO44", "MSO45", "MSO46", "MSO47",
                 "MSO51", "MSO52", "MSO53", "MSO54", "MSO55")
"""The probe's structural MSOs without a usable residual before the observer pass (42 of 55
had one): the wheel-momentum loops {g C12 C13 C14 C21 C22 C23}, the kinematic oscillator
C15/C17 (``phi' = wx + w0 psi``, ``psi' = wz - w0 phi``: eigenvalues +-i w0, neutral) with
Euler equations, and MSO43/MSO44, whose cheapest residual needed ``der^3``."""


@pytest.mark.slow
@_OPT_IN
def test_every_structural_mso_of_the_probe_has_a_residual() -> None:
    """55 of 55: the 13 above derive now (all but MSO43/MSO44 as observer residuals of the
    last fallback; those two replace a residual beyond the filter), each within the
    state-variable filter (about 30 s of CPU; was 15 min)."""
    got = _covered(PROBE, list(PROBE_REFUSED))
    assert all(r.observer for r in got.values())
    assert 42 + len(got) == 55
