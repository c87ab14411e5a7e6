# SPDX-License-Identifier: Apache-2.0
"""Fault-size estimates for a fault that enters a residual only through an integral (issue 22
item 7): ``r = c * I(f)`` with the residual's leaky integrator ``dI/dt = f - I/tau``."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from spacecraft_fdi.fdi.estimation import Estimator
from spacecraft_fdi.model.expr import integral
from spacecraft_fdi.residuals.generate import Residual
from spacecraft_fdi.residuals.sensitivity import fault_coefficients


def test_integral_coefficient_is_found_with_the_parameters():
    y, f, w0 = sp.symbols("y f w0")
    r = Residual("R", (), ("f",), "E", (), fault_expr=y + w0 * integral(2 * f + y),
                 expr=sp.Integer(0))
    assert fault_coefficients(r, "f", faults=("f",), parameters={"w0": 0.5},
                              cls="integral") == -1.0
    # two integrals holding f, or f nonlinear inside: no constant coefficient
    r2 = Residual("R", (), ("f",), "E", (), fault_expr=integral(f) + integral(f * y),
                  expr=sp.Integer(0))
    assert fault_coefficients(r2, "f", faults=("f",), parameters={}, cls="integral") is None
    r3 = Residual("R", (), ("f",), "E", (), fault_expr=integral(f ** 2),
                  expr=sp.Integer(0))
    assert fault_coefficients(r3, "f", faults=("f",), parameters={}, cls="integral") is None


def test_a_step_through_a_leaky_integral_is_estimated_from_the_slope():
    """A bias b from t0 = 100 s: r = c * tau * b * (1 - exp(-(t - t0)/tau)) (exact leaky
    integral), c = -2, tau = 1000 s; noise on r. The estimate undoes the leak."""
    rate, tau, c, b, t0 = 10.0, 1000.0, -2.0, 0.05, 100.0
    rng = np.random.default_rng(4)
    e = Estimator({"R": {"f": ("integral", c)}}, ("R",), mu=(0.0,), rate_hz=rate,
                  leak_time_s=tau)
    for k in range(int(600 * rate)):
        t = k / rate
        r = c * tau * b * (1.0 - math.exp(-(t - t0) / tau)) if t >= t0 else 0.0
        r += rng.normal(0.0, 0.01)
        e.step(t, [r], [True], episode_start=t0 + 1.0 if t >= t0 + 1.0 else None)
    est = e.estimate({"f": ("R",)})["f"]
    assert est["shape"] == "bias" and est["response"] == "integral"
    assert abs(est["value"] - b) < 3 * est["sigma"] + 1e-3, est
