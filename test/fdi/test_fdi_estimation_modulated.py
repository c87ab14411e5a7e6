# SPDX-License-Identifier: Apache-2.0
"""Fault-size estimates through a signal-dependent coefficient (issue 22 item 7):
``r - mu = c(signals) * f``, weighted least squares with the coefficient evaluated per tick
from the filter states (``fdi/estimation.py``)."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from spacecraft_fdi.fdi.estimation import Estimator
from spacecraft_fdi.residuals import program
from spacecraft_fdi.residuals.generate import Residual
from spacecraft_fdi.residuals.sensitivity import signal_coefficient

RATE = 10.0


def _run(c_of_t, f_of_t, *, t0=100.0, dur=700.0, noise=0.01, seed=3, coefficient=None):
    """A residual ``r = c(t) f(t) + noise``, the coefficient read from filter state 0."""
    rng = np.random.default_rng(seed)
    blk = coefficient or program.Block("R:f:coefficient", "math", ("V__d0",), (),
                                       (["x", 0],), single=True).to_state()
    e = Estimator({}, ("R",), mu=(0.0,), rate_hz=RATE, coefficients={"R": {"f": blk}})
    for k in range(int(dur * RATE)):
        t = k / RATE
        c = c_of_t(t)
        r = c * f_of_t(t) + rng.normal(0.0, noise)
        e.step(t, [r], [True], episode_start=t0 + 1.0 if t >= t0 + 1.0 else None,
               filtered=[c])
    return e


def test_the_coefficient_is_derived_linear_in_a_plain_fault():
    v, i, f, g, r_ = sp.symbols("V_bus y_I f_I f_g R")
    r = Residual("R", (), ("f_I",), "E", (), fault_expr=i - v * f + g * v, expr=sp.Integer(0))
    c = signal_coefficient(r, "f_I", faults=("f_I", "f_g"), parameters={"R": 2.0})
    assert c == v
    # a constant coefficient, a fault inside a square, through der: none here
    r2 = Residual("R", (), ("f_I",), "E", (), fault_expr=i - r_ * f, expr=sp.Integer(0))
    assert signal_coefficient(r2, "f_I", faults=("f_I",), parameters={"R": 2.0}) is None
    r3 = Residual("R", (), ("f_I",), "E", (), fault_expr=i - v * f ** 2, expr=sp.Integer(0))
    assert signal_coefficient(r3, "f_I", faults=("f_I",), parameters={}) is None


def test_a_bias_through_a_time_varying_coefficient_is_recovered():
    """c(t) = 28 + 4 sin(t/30) (V), f = 0.2 from t = 100 s: the weighted mean."""
    b = 0.2
    e = _run(lambda t: 28.0 + 4.0 * math.sin(t / 30.0), lambda t: b if t >= 100.0 else 0.0)
    est = e.estimate({"f": ("R",)})["f"]
    assert est["shape"] == "bias" and est["response"] == "modulated", est
    assert abs(est["value"] - b) < 3 * est["sigma"], est
    assert est["sigma"] < 1e-3


def test_a_coefficient_crossing_zero_weights_its_ticks():
    """c(t) = sin(t/20): the ticks near c = 0 carry little weight, the bias is recovered."""
    b = -0.5
    e = _run(lambda t: math.sin(t / 20.0), lambda t: b if t >= 100.0 else 0.0)
    est = e.estimate({"f": ("R",)})["f"]
    assert est["shape"] == "bias" and abs(est["value"] - b) < 3 * est["sigma"], est


def test_a_drift_through_a_time_varying_coefficient_is_recovered():
    a = 1e-3           # per s, from t0 = 100 s
    e = _run(lambda t: 2.0 + math.cos(t / 25.0), lambda t: a * (t - 100.0) if t >= 100 else 0.0)
    est = e.estimate({"f": ("R",)})["f"]
    assert est["shape"] == "drift", est
    assert abs(est["value"] - a) < 3 * est["sigma"], est
    # the offset is the drift's value at the fit start (episode + SETTLE_S)
    assert abs(est["offset"] - a * 21.0) < 0.01, est


def test_a_coefficient_near_zero_throughout_gives_no_estimate_with_the_reason():
    e = _run(lambda t: 0.0, lambda t: 0.3 if t >= 100.0 else 0.0)
    assert e.estimate({"f": ("R",)}) == {}
    assert "not observable" in e.no_estimate["f"] and "R" in e.no_estimate["f"]
    assert e.no_estimate_count == 1
    e.estimate({"f": ("R",)})           # the same episode: counted once
    assert e.no_estimate_count == 1


def test_a_constant_coefficient_is_preferred_and_unchanged():
    """The same residual stream with a constant response beside: the constant one is used,
    with the very numbers it gives alone."""
    rng = np.random.default_rng(1)
    rs = [(-0.5 if k >= 1000 else 0.0) + rng.normal(0.0, 0.01) for k in range(7000)]
    blk = program.Block("R2:f:c", "math", ("V__d0",), (), (["x", 0],), single=True).to_state()

    def run(coeffs):
        e = Estimator({"R": {"f": ("direct", -1.0)}}, ("R", "R2"), mu=(0.0, 0.0),
                      rate_hz=RATE, coefficients=coeffs)
        for k, r in enumerate(rs):
            t = k / RATE
            e.step(t, [r, r], [True, True], episode_start=101.0 if t >= 101.0 else None,
                   filtered=[2.0])
        return e.estimate({"f": ("R", "R2")})

    alone, both = run(None), run({"R2": {"f": blk}})
    assert alone == both and both["f"]["response"] == "direct"


def test_a_coefficient_that_divides_by_a_zero_signal_skips_the_tick_never_raises():
    """``c = 1/V`` (a relation ``I = P/V``) with V filtered to exactly 0.0 on some ticks: the
    math-mode program raises ZeroDivisionError there; the tick carries no weight, the
    estimator goes on and recovers the bias from the others."""
    v = sp.Symbol("V__d0")
    blk = program.from_sympy("R:f:coefficient", "math", [v], 1 / v).to_state()
    rng = np.random.default_rng(5)
    e = Estimator({}, ("R",), mu=(0.0,), rate_hz=RATE, coefficients={"R": {"f": blk}})
    for k in range(int(700 * RATE)):
        t = k / RATE
        volts = 0.0 if k % 10 == 0 else 28.0
        c = 0.0 if volts == 0.0 else 1.0 / volts
        r = c * (0.3 if t >= 100.0 else 0.0) + rng.normal(0.0, 1e-4)
        e.step(t, [r], [True], episode_start=101.0 if t >= 101.0 else None, filtered=[volts])
    est = e.estimate({"f": ("R",)})["f"]
    assert abs(est["value"] - 0.3) < 3 * est["sigma"], est


def test_an_episode_estimated_later_is_not_counted_and_the_count_is_per_episode():
    """Unobservable at first (c = 0 while the episode starts), estimated once c comes up:
    not counted; an episode that stays unobservable counts once, however many ticks."""
    def c_of_t(t):
        return 0.0 if t < 300.0 else 28.0

    e = _run(c_of_t, lambda t: 0.2 if t >= 100.0 else 0.0, dur=250.0)
    assert e.estimate({"f": ("R",)}) == {} and e.no_estimate_count == 1
    assert e.estimate({"f": ("R",)}) == {} and e.no_estimate_count == 1   # same episode
    later = _run(c_of_t, lambda t: 0.2 if t >= 100.0 else 0.0, dur=700.0)
    for _ in range(3):
        assert "f" in later.estimate({"f": ("R",)})
    assert later.no_estimate_count == 0
