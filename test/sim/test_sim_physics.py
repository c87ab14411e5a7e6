# SPDX-License-Identifier: Apache-2.0
"""Simulator physics: momentum conservation and exchange, model equations on noise-free data."""

from __future__ import annotations

import numpy as np
import pytest

from spacecraft_fdi.sim import Fault, Scenario, load_sim_config, simulate

GAINS = {f"K{k}{a}": 0.0 for k in "PID" for a in "xyz"}


@pytest.fixture(scope="module")
def cfg():
    return load_sim_config()


def _open_loop(cfg, **changes):
    from dataclasses import replace

    return replace(cfg.with_params(**GAINS).noise_free(), **changes)


def test_total_angular_momentum_is_constant_without_external_torque(cfg):
    # exact rigid body (w x h on), tumbling, internal wheel torques (friction) on two wheels
    c = _open_loop(cfg, wheel_gyroscopic_coupling=True, initial_rate=(0.01, -0.02, 0.015),
                   initial_wheel_speed=(50.0, -30.0, 10.0))
    sc = Scenario("t", None, 60.0, 0, (Fault("wheel1", "friction", 0.0, None, 0.02),
                                       Fault("wheel2", "friction", 10.0, 40.0, -0.01)))
    r = simulate(c, sc)
    p = c.params
    inertia = np.array([p["Ix"], p["Iy"], p["Iz"]])
    j = np.array([p["J1"], p["J2"], p["J3"]])
    w = r.truth["truth_angular_velocity"].values
    h = r.truth["truth_wheels"].values[:, :3] * j
    total = np.linalg.norm(w * inertia + h, axis=1)
    body = np.linalg.norm(w * inertia, axis=1)
    assert np.ptp(body) > 0.01 * body[0]         # the body really exchanged momentum
    np.testing.assert_allclose(total, total[0], rtol=1e-9)


def test_wheel_and_body_exchange_momentum_about_one_axis(cfg):
    # model equations (no w x h): rotation about x only, wheel 1 friction torque
    c = _open_loop(cfg, initial_rate=(0.0, 0.0, 0.0), initial_wheel_speed=(0.0, 0.0, 0.0))
    c = c.with_params(w0=0.0)
    sc = Scenario("t", None, 20.0, 0, (Fault("wheel1", "friction", 5.0, 15.0, 0.05),))
    r = simulate(c, sc)
    p = c.params
    w = r.truth["truth_angular_velocity"].values
    v = r.truth["truth_wheels"].values
    hx = p["Ix"] * w[:, 0] + p["J1"] * v[:, 0]
    np.testing.assert_allclose(hx, 0.0, atol=1e-12)
    t = r.truth["truth_wheels"].stamps_s
    # the wheel spins up at tau/J from t = 5 s to 15 s, then coasts
    assert v[t <= 5.0, 0] == pytest.approx(0.0)
    assert v[-1, 0] == pytest.approx(0.05 * 10.0 / p["J1"], rel=1e-9)
    assert v[:, 3][(t >= 5.0) & (t < 15.0)] == pytest.approx(0.05)


def test_model_equations_hold_on_noise_free_closed_loop_data(cfg, packaged_model):
    c = cfg.noise_free()
    r = simulate(c, Scenario("t", None, 200.0, 0))
    p = c.params
    dt = 0.1
    g = r.streams["gyro"].values
    uv = r.streams["uv_sensor"].values
    wh = r.streams["wheels"].values
    u = r.streams["torque_cmd"].values
    j = np.array([p["J1"], p["J2"], p["J3"]])
    # C18-C20 (+ ZOH): J*(varpi[k+1]-varpi[k])/T = -u[k] exactly
    np.testing.assert_allclose(j * np.diff(wh, axis=0) / dt, -u[:-1], atol=1e-12)
    # C1-C3 (noise and bias off): gyros read the body rate
    np.testing.assert_allclose(g, r.truth["truth_angular_velocity"].values, atol=0)
    # C12: Ix*dwx + (Iz-Iy)*wy*wz*dt = -dhx over each step (trapezoid), up to RK4 error
    prod = g[:, 1] * g[:, 2]
    c12 = (p["Ix"] * np.diff(g[:, 0]) + (p["Iz"] - p["Iy"]) * 0.5 * (prod[1:] + prod[:-1]) * dt
           + p["J1"] * np.diff(wh[:, 0]))
    assert np.abs(c12).max() < 1e-9
    # C16: dtheta = (wy + w0) dt
    c16 = np.diff(uv[:, 1]) - 0.5 * (g[1:, 1] + g[:-1, 1]) * dt - p["w0"] * dt
    assert np.abs(c16).max() < 1e-10
    # the controller is in the loop: torques are not zero, and the pointing converges
    assert np.abs(u).max() > 1e-5
    assert np.abs(r.truth["truth_attitude"].values[-1, :2]).max() < 1e-4


def test_flight_software_follows_c6_to_c11(cfg):
    c = cfg.noise_free()
    r = simulate(c, Scenario("t", None, 30.0, 0))
    p = c.params
    dt, w0 = 0.1, p["w0"]
    g = r.streams["gyro"].values
    uv = r.streams["uv_sensor"].values
    u = r.streams["torque_cmd"].values
    hat = np.array(c.initial_estimate, dtype=float)
    kp = np.array([p["KPx"], p["KPy"], p["KPz"]])
    ki = np.array([p["KIx"], p["KIy"], p["KIz"]])
    kd = np.array([p["KDx"], p["KDy"], p["KDz"]])
    eta = -(kp * hat + kd * g[0]) / ki           # trim at start
    for k in range(len(u)):
        if k > 0:
            ph, th, ps = hat
            hat = np.array([ph + dt * (w0 * ps + g[k, 0] + p["K_phi"] * (uv[k, 0] - ph)),
                            th + dt * (w0 + g[k, 1] + p["K_theta"] * (uv[k, 1] - th)),
                            ps + dt * (-w0 * ph + g[k, 2] + p["K_psi"] * (uv[k, 0] - ph))])
            eta = eta + dt * hat
        np.testing.assert_allclose(u[k], kp * hat + ki * eta + kd * g[k], atol=1e-12)
    assert np.abs(u[0]).max() < 1e-12             # trimmed integrators: no start-up kick


def test_wheel_torque_is_limited(cfg):
    r = simulate(cfg.noise_free(), Scenario("t", None, 30.0, 0, (
        Fault("gyro1", "saturation", 1.0, None, 0.05),)))
    u = r.streams["torque_cmd"].values
    tau = r.truth["truth_wheels"].values[:, 3:]
    assert np.abs(u).max() == pytest.approx(cfg.wheel_torque_limit)
    assert np.abs(tau).max() <= cfg.wheel_torque_limit
