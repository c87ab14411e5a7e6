# SPDX-License-Identifier: Apache-2.0
"""The model-driven simulator (spacecraft_fdi/modelsim/): accuracy against closed-form
solutions and scipy, fault shapes, noise, determinism, stream grouping, and every refusal."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from spacecraft_fdi.errors import InterfaceError, ModelError, ScenarioError
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.model import load_model
from spacecraft_fdi.modelsim import (
    compile_model,
    component_truth,
    load_model_scenario,
    model_scenario_from_dict,
    run_model_scenario,
    simulate,
    stream_samples,
)

LAG = {
    "name": "lag",
    "parameters": {"a": 0.5, "b": 2.0},
    "signals": {"unknown": ["x"], "measured": ["y"], "inputs": ["u"]},
    "faults": ["f_y", "f_x"],
    "equations": [
        {"id": "E1", "lhs": "x", "expr": "der(x) = -a*x + b*u + f_x"},
        {"id": "E2", "lhs": "y", "expr": "y = x + f_y"},
    ],
}
OSC = {
    "name": "oscillator",
    "parameters": {"w": 1.2566370614359172},          # 2*pi/5 rad/s
    "signals": {"unknown": ["p", "v"], "measured": ["yp"], "inputs": ["u"]},
    "faults": ["f"],
    "equations": [
        {"id": "O1", "lhs": "p", "expr": "der(p) = v"},
        {"id": "O2", "lhs": "v", "expr": "der(v) = -w**2*p + 0*u"},
        {"id": "O3", "lhs": "yp", "expr": "yp = 3*p + f"},
    ],
}


def write(tmp_path: Path, name: str, data: dict) -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def model_of(tmp_path: Path, data: dict, name: str = "m.yaml"):
    return load_model(write(tmp_path, name, data))


def scenario(**fields):
    base = {"duration": 10.0, "rate_hz": 10.0}
    base.update(fields)
    return model_scenario_from_dict(base)


# -- accuracy -------------------------------------------------------------------------------

def test_first_order_lag_matches_the_closed_form_to_rk4_accuracy(tmp_path):
    """der(x) = -a x + b u, u constant: x(t) = x0 e^{-at} + (b u / a)(1 - e^{-at}).

    RK4 at h = 0.1 s, a h = 0.05: the global error is about (a h)^4/120 * |x| ~ 1e-7; the
    tolerance is 1e-6 absolute on values of order 4, and halving h (substeps 2) divides the
    error by about 16 (fourth order)."""
    system = compile_model(model_of(tmp_path, LAG))
    a, b, u, x0 = 0.5, 2.0, 0.7, 1.5
    errors = []
    for substeps in (1, 2):
        r = simulate(system, scenario(inputs={"u": u}, initial={"x": x0}, substeps=substeps))
        t = r.times_s
        exact = x0 * np.exp(-a * t) + (b * u / a) * (1.0 - np.exp(-a * t))
        err = np.max(np.abs(r.truth["x"] - exact))
        assert err < 1e-6
        np.testing.assert_array_equal(r.signals["y"], r.truth["x"])   # no noise, no fault
        errors.append(err)
    assert 12.0 < errors[0] / errors[1] < 20.0
    assert len(r.stamps_ns) == 100 and r.stamps_ns[1] == 100_000_000


def test_harmonic_oscillator_matches_the_closed_form(tmp_path):
    """der(p) = v, der(v) = -w^2 p: p(t) = p0 cos wt + v0/w sin wt. w h = 0.126 rad: RK4's
    error grows ~ n (w h)^5 / 120 = 2.6e-5 over 10 s (100 steps) on |p| <= 1.1; tolerance
    1e-4 absolute (1e-5 with 4 substeps); the measured yp = 3 p."""
    system = compile_model(model_of(tmp_path, OSC))
    w, p0, v0 = 2 * math.pi / 5, 1.0, 0.5
    for substeps, tol in ((1, 1e-4), (4, 1e-6)):
        r = simulate(system, scenario(inputs={"u": 0.0}, initial={"p": p0, "v": v0},
                                      substeps=substeps))
        t = r.times_s
        p = p0 * np.cos(w * t) + v0 / w * np.sin(w * t)
        v = -p0 * w * np.sin(w * t) + v0 * np.cos(w * t)
        assert np.max(np.abs(r.truth["p"] - p)) < tol
        assert np.max(np.abs(r.truth["v"] - v)) < tol * w
        np.testing.assert_allclose(r.signals["yp"], 3 * r.truth["p"], rtol=0, atol=1e-15)


def probe_scenario(**extra):
    fields = {"duration": 20.0, "rate_hz": 10.0, "seed": 1, "level": "system",
              "initial": {"wx": 1e-4, "wy": -2e-4, "wz": 5e-5, "phi": 1e-3, "varpi1": 50.0,
                          "varpi2": -30.0, "varpi3": 10.0},
              "inputs": {"ux": {"profile": "sine", "amplitude": 2e-3, "period_s": 7.0},
                         "uy": {"profile": "ramp", "slope": 1e-4, "offset": -1e-3},
                         "uz": {"profile": "piecewise",
                                "points": [[0.0, 0.0], [5.0, 1e-3], [12.0, -1e-3]]}}}
    fields.update(extra)
    return model_scenario_from_dict(fields)


def test_packaged_probe_model_equals_solve_ivp_of_the_same_right_hand_side():
    from scipy.integrate import solve_ivp

    sc = probe_scenario()
    system = compile_model(load_model().restrict("system"))
    assert system.inputs == ("ux", "uy", "uz")
    r = simulate(system, sc)
    for name, values in {**r.signals, **r.truth}.items():
        assert np.all(np.isfinite(values)), name
    profiles = [sc.inputs[u] for u in system.inputs]
    zero_f = np.zeros(len(system.faults))

    def f(t, x):
        return system.rhs(x, np.array([p.value(t) for p in profiles]), zero_f)

    x0 = np.array([sc.initial.get(s, 0.0) for s in system.states])
    sol = solve_ivp(f, (0.0, r.times_s[-1]), x0, t_eval=r.times_s, method="DOP853",
                    rtol=1e-12, atol=1e-14)
    assert sol.success
    for i, s in enumerate(system.states):
        scale = max(1e-6, np.max(np.abs(sol.y[i])))
        assert np.max(np.abs(r.truth[s] - sol.y[i])) <= 1e-8 * scale, s
    # the measured outputs follow the model: g1 = wx, hx = J1 varpi1 ...
    np.testing.assert_array_equal(r.signals["g1"], r.truth["wx"])
    np.testing.assert_allclose(r.truth["hx"], 0.05 * r.truth["varpi1"], rtol=1e-15)
    # the wheel speed integrates the torque: varpi1(t) = varpi1(0) - 20 * integral(ux); RK4 on
    # a quadrature is Simpson's rule: error <= T h^4 max|f''''| / 2880 = 3e-8 here (2e-9 seen)
    w = 2 * math.pi / 7.0
    exact = 50.0 - 20.0 * 2e-3 * (1.0 - np.cos(w * r.times_s)) / w
    assert np.max(np.abs(r.truth["varpi1"] - exact)) < 1e-8


def test_held_step_input_is_a_zero_order_hold_on_the_sample_grid(tmp_path):
    """A step at 2.05 s (between samples) takes effect at the 2.1 s sample; der(x) = b u with
    a = 0 integrates exactly."""
    data = {**LAG, "parameters": {"a": 0.0, "b": 1.0}}
    system = compile_model(model_of(tmp_path, data))
    r = simulate(system, scenario(inputs={"u": {"profile": "step", "t": 2.05, "before": 0.0,
                                                "after": 1.0}}))
    t = r.times_s
    np.testing.assert_allclose(r.truth["x"], np.maximum(0.0, t - 2.1), atol=1e-12)
    assert r.signals["u"][20] == 0.0 and r.signals["u"][21] == 1.0
    # not held: evaluated at the RK4 stage times, the step acts within the interval
    r2 = simulate(system, scenario(inputs={"u": {"profile": "step", "t": 2.05, "before": 0.0,
                                                 "after": 1.0, "hold": False}}))
    assert 0.0 < r2.truth["x"][21] < 0.1 and r2.truth["x"][20] == 0.0


# -- faults ---------------------------------------------------------------------------------

def fault_run(tmp_path, *faults, x0=2.0, u=0.0, **extra):
    system = compile_model(model_of(tmp_path, {**LAG, "parameters": {"a": 0.0, "b": 1.0}}))
    return simulate(system, scenario(inputs={"u": u}, initial={"x": x0},
                                     faults=list(faults), **extra))


def test_bias_step_and_drift_shapes_on_a_measurement(tmp_path):
    r = fault_run(tmp_path,
                  {"fault": "f_y", "type": "bias", "start": 2.0, "end": 4.0, "magnitude": 0.5},
                  {"fault": "f_y", "type": "drift", "start": 6.0, "magnitude": 0.1},
                  {"fault": "f_y", "type": "step", "start": 8.0, "magnitude": -1.0})
    t = r.times_s
    expect = np.where((t >= 2.0) & (t < 4.0), 0.5, 0.0) + np.where(t >= 6.0, 0.1 * (t - 6.0),
                                                                    0.0) \
        + np.where(t >= 8.0, -1.0, 0.0)
    np.testing.assert_allclose(r.faults["f_y"], expect, atol=1e-12)
    np.testing.assert_allclose(r.signals["y"], 2.0 + expect, atol=1e-12)
    np.testing.assert_array_equal(r.truth["x"], np.full(len(t), 2.0))
    np.testing.assert_array_equal(r.active["f_y"], (t >= 2.0) & (t < 4.0) | (t >= 6.0))
    assert not r.active["f_x"].any() and not r.faults["f_x"].any()


def test_intermittent_shape(tmp_path):
    r = fault_run(tmp_path, {"fault": "f_y", "type": "intermittent", "start": 1.0, "end": 9.0,
                             "magnitude": 0.3, "period_s": 2.0, "duty": 0.25})
    t = r.times_s
    on = (t >= 1.0) & (t < 9.0) & (np.fmod(t - 1.0, 2.0) < 0.5)
    np.testing.assert_allclose(r.faults["f_y"], np.where(on, 0.3, 0.0))
    np.testing.assert_array_equal(r.active["f_y"], on)
    assert on.sum() == 20          # 4 periods x 5 samples (0.5 s at 10 Hz)


def test_scale_multiplies_the_fault_free_measurement(tmp_path):
    """y = x + f_y with x ramping (u = 1): scale 0.2 gives f_y = 0.2 x, y = 1.2 x."""
    r = fault_run(tmp_path, {"fault": "f_y", "type": "scale", "start": 3.0, "magnitude": 0.2},
                  x0=1.0, u=1.0)
    t = r.times_s
    x = 1.0 + t
    np.testing.assert_allclose(r.truth["x"], x, atol=1e-12)
    np.testing.assert_allclose(r.faults["f_y"], np.where(t >= 3.0, 0.2 * x, 0.0), atol=1e-12)
    np.testing.assert_allclose(r.signals["y"], np.where(t >= 3.0, 1.2 * x, x), atol=1e-12)


def test_scale_with_a_coefficient_gives_one_plus_magnitude_times_h(tmp_path):
    system = compile_model(model_of(tmp_path, OSC))
    assert system.scale_bases["f"][0] == "yp"
    r = simulate(system, scenario(inputs={"u": 0.0}, initial={"p": 1.0},
                                  faults=[{"fault": "f", "type": "scale", "start": 0.0,
                                           "magnitude": -0.5}]))
    np.testing.assert_allclose(r.signals["yp"], 0.5 * 3.0 * r.truth["p"], atol=1e-12)


def test_a_process_fault_enters_the_dynamics_held_over_each_step(tmp_path):
    """der(x) = f_x with a bias from 2 s: x = 2 + 0.5 (t - 2) after it (exact for a held
    constant), and the measurement carries it without a fault of its own."""
    r = fault_run(tmp_path, {"fault": "f_x", "type": "bias", "start": 2.0, "magnitude": 0.5})
    t = r.times_s
    np.testing.assert_allclose(r.truth["x"], 2.0 + 0.5 * np.maximum(0.0, t - 2.0), atol=1e-12)
    np.testing.assert_allclose(r.signals["y"], r.truth["x"])


@pytest.mark.slow
def test_noise_is_white_gaussian_seeded_and_independent_per_signal(tmp_path):
    data = {**LAG, "signals": {"unknown": ["x"], "measured": ["y", "y2"], "inputs": ["u"]},
            "equations": [*LAG["equations"], {"id": "E3", "lhs": "y2", "expr": "y2 = 2*x"}]}
    system = compile_model(model_of(tmp_path, data))
    base = {"inputs": {"u": 0.0}, "duration": 1000.0, "seed": 7}
    r1 = simulate(system, scenario(noise={"y": 0.1}, **base))
    r2 = simulate(system, scenario(noise={"y": 0.1, "y2": 0.3}, **base))
    r3 = simulate(system, scenario(noise={"y": 0.1}, **base), seed=8)
    n1 = r1.signals["y"] - r1.truth["x"]
    assert abs(np.std(n1) - 0.1) < 0.005 and abs(np.mean(n1)) < 0.005
    assert abs(np.corrcoef(n1[:-1], n1[1:])[0, 1]) < 0.05          # white
    np.testing.assert_array_equal(r1.signals["y"], r2.signals["y"])  # independent streams
    np.testing.assert_array_equal(r1.signals["y2"], 2 * r1.truth["x"])
    assert abs(np.std(r2.signals["y2"] - 2 * r2.truth["x"]) - 0.3) < 0.015
    assert not np.array_equal(r1.signals["y"], r3.signals["y"]) and r3.seed == 8
    again = simulate(system, scenario(noise={"y": 0.1}, **base))
    np.testing.assert_array_equal(again.signals["y"], r1.signals["y"])


# -- streams and truth for an interface -----------------------------------------------------

def test_probe_result_grouped_into_interface_streams_and_component_truth():
    iface = load_interface()
    r = run_model_scenario(None, probe_scenario(
        duration=5.0, faults=[{"fault": "f2", "type": "bias", "start": 1.0, "magnitude": 1e-3}]))
    streams = stream_samples(r, iface)
    assert list(streams) == ["gyro", "uv_sensor", "wheels", "torque_cmd"]
    stamps, values = streams["gyro"]
    assert stamps.dtype == np.int64 and values.shape == (50, 3)
    np.testing.assert_array_equal(values[:, 1], r.signals["g2"])
    np.testing.assert_array_equal(streams["torque_cmd"][1][:, 2], r.signals["uz"])
    truth = component_truth(r, iface)
    assert list(truth) == [c.name for c in iface.components]
    assert truth["gyro2"].active[10] and not truth["gyro2"].active[9]
    assert truth["gyro2"].value[10] == 1e-3 and not truth["gyro1"].active.any()


def test_a_stream_signal_the_model_does_not_have_is_refused(tmp_path):
    r = simulate(compile_model(model_of(tmp_path, LAG)), scenario(inputs={"u": 0.0}))
    with pytest.raises(InterfaceError, match=r"streams\.gyro\.fields\.g1: the simulated "
                       r"model lag \(level 'full'\) has no measured or input signal 'g1'"):
        stream_samples(r, load_interface())


# -- refusals: models outside the supported class --------------------------------------------

def refuse(tmp_path, equations, match, **signals):
    sig = {"unknown": ["x", "z"], "measured": ["y"], "inputs": ["u"]}
    sig.update(signals)
    data = {"name": "bad", "signals": sig, "faults": ["f"], "equations": equations}
    path = write(tmp_path, "bad.yaml", data)
    with pytest.raises(ModelError, match=match):
        compile_model(load_model(path))


Y = {"id": "Y", "lhs": "y", "expr": "y = x + f"}


def test_refuses_nonlinear_in_the_derivative(tmp_path):
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(x)**2 = u"}, Y],
           r"bad\.yaml: equation E1: is not linear in der\(x\)", unknown=["x"])


def test_refuses_an_algebraic_equation_nonlinear_in_its_lhs(tmp_path):
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(x) = -x + z"},
                      {"id": "E2", "lhs": "z", "expr": "z**2 = u"}, Y],
           r"equation E2: is not linear in 'z'")


def test_an_algebraic_cycle_is_solved_by_newton(tmp_path):
    """Issue 22 item 7: an algebraic loop is no longer refused (test_modelsim_loops.py)."""
    data = {"name": "cyc", "signals": {"unknown": ["x", "z"], "measured": ["y"],
                                       "inputs": ["u"]}, "faults": ["f"],
            "equations": [{"id": "E1", "lhs": "x", "expr": "x = z + 1"},
                          {"id": "E2", "lhs": "z", "expr": "z = 2*x + u"}, Y]}
    system = compile_model(load_model(write(tmp_path, "cyc.yaml", data)))
    assert set(system.loop_variables) == {"x", "z"}
    r = simulate(system, model_scenario_from_dict({"duration": 1.0, "rate_hz": 10.0,
                                                   "inputs": {"u": 3.0}}))
    np.testing.assert_allclose(r.signals["y"], -4.0, rtol=1e-12)    # x = -(1 + u)


def test_refuses_an_implicit_derivative_loop(tmp_path):
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(x) = der(z) + u"},
                      {"id": "E2", "lhs": "z", "expr": "der(z) = -der(x)"}, Y],
           r"implicit loop between definitions: der\(")


def test_refuses_the_derivative_of_an_input(tmp_path):
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(x) = -x + der(u)"}, Y],
           r"equation E1: needs der\(u\) of input 'u'", unknown=["x"])


def test_refuses_the_derivative_of_an_input_through_an_algebraic_variable(tmp_path):
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(x) = -x - der(z)"},
                      {"id": "E2", "lhs": "z", "expr": "z = 3*u"}, Y],
           r"equation E1: needs der\(u\) of input 'u' \(through z\)")


def test_refuses_the_derivative_of_a_fault_and_a_second_derivative(tmp_path):
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(x) = -der(y) + u"},
                      Y], r"needs der\(f\) of fault 'f' \(through y\)", unknown=["x"])
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(der(x)) = u"}, Y],
           r"equation E1: second derivative der\(der\(x\)\) is not supported", unknown=["x"])
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(x) = u"},
                      {"id": "E2", "lhs": "z", "expr": "z = der(x)"},
                      {"id": "E3", "lhs": "y", "expr": "y = der(z) + f"}],
           r"equation E3: needs der\(z\).*holds a derivative: that is a second derivative")


def test_refuses_two_definitions_an_undetermined_signal_and_an_input_lhs(tmp_path):
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(x) = u"},
                      {"id": "E2", "lhs": "x", "expr": "x = z"}, Y],
           r"equation E2: 'x' is already the lhs of equation E1")
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(x) = z + u"}, Y],
           r"equation E1: signal 'z' is the lhs of no equation at level 'full'")
    refuse(tmp_path, [{"id": "E1", "lhs": "u", "expr": "u = x"},
                      {"id": "E2", "lhs": "x", "expr": "der(x) = -x + f"},
                      {"id": "E3", "lhs": "y", "expr": "y = x"}],
           r"equation E1: its lhs 'u' is an input", unknown=["x"])


def test_refuses_an_equation_where_the_derivative_cancels(tmp_path):
    refuse(tmp_path, [{"id": "E1", "lhs": "x", "expr": "der(x) - der(z) = u"},
                      {"id": "E2", "lhs": "z", "expr": "z = x"}, Y],
           r"equation E1: cannot be solved for der\(x\): it cancels out")


def test_the_full_probe_model_is_refused_for_its_controller_defining_inputs():
    with pytest.raises(ModelError, match=r"equation C9: its lhs 'ux' is an input"):
        compile_model(load_model().restrict("full"))


def test_chain_rule_through_algebraic_variables(tmp_path):
    """Ix der(w) = -der(h), h = J varpi, J der(varpi) = -u: der(w) = u / Ix (the probe's
    C12/C18/C21 shape), and an equation linear in der(lhs) after the substitution."""
    data = {"name": "chain", "parameters": {"I": 4.0, "J": 0.5},
            "signals": {"unknown": ["w", "h", "q"], "measured": ["varpi"], "inputs": ["u"]},
            "faults": ["f"],
            "equations": [
                {"id": "A", "lhs": "w", "expr": "I*der(w) = -der(h)"},
                {"id": "B", "lhs": "h", "expr": "h = J*varpi"},
                {"id": "C", "lhs": "varpi", "expr": "J*der(varpi) = -u + f"},
                {"id": "D", "lhs": "q", "expr": "der(q) + der(q)/3 + der(h) = 0"}]}
    system = compile_model(model_of(tmp_path, data))
    import sympy as sp

    u, f = sp.symbols("u f")
    assert sp.simplify(system.derivatives["w"] - (u - f) / 4.0) == 0
    assert sp.simplify(system.derivatives["q"] - 0.75 * (u - f)) == 0
    assert system.scale_bases == {}        # f is not in a measurement equation


# -- refusals: scenario files ---------------------------------------------------------------

def lag_system(tmp_path):
    return compile_model(model_of(tmp_path, LAG))


def bad_file(tmp_path, data, match):
    path = write(tmp_path, "sc.yaml", data)
    with pytest.raises(ScenarioError, match=match):
        simulate(lag_system(tmp_path), load_model_scenario(path))


OK = {"duration": 5.0, "rate_hz": 10.0, "inputs": {"u": 0.0}}


@pytest.mark.parametrize(("change", "match"), [
    ({"speed": 3}, r"sc\.yaml: top level: unknown key\(s\) \['speed'\]"),
    ({"duration": "ten"}, r"field 'duration' must be a finite number, got 'ten'"),
    ({"duration": float("inf")}, r"field 'duration' must be a finite number"),
    ({"duration": -1.0}, r"field 'duration' must be > 0"),
    ({"rate_hz": 0}, r"field 'rate_hz' must be > 0"),
    ({"rate_hz": 0.1}, r"field 'duration' \(5 s\) is shorter than one sample period"),
    ({"seed": -1}, r"field 'seed' must be an integer >= 0"),
    ({"seed": True}, r"field 'seed' must be an integer >= 0"),
    ({"substeps": 0}, r"field 'substeps' must be an integer >= 1"),
    ({"level": 3}, r"field 'level' must be a level name"),
    ({"initial": {"x": "a"}}, r"field 'initial\.x' must be a finite number"),
    ({"initial": {"y": 1.0}}, r"field 'initial\.y': 'y' is not a state of model lag"),
    ({"initial": [1]}, r"field 'initial' must be a mapping of names"),
    ({"inputs": {}}, r"field 'inputs': no profile for input\(s\) u of model lag"),
    ({"inputs": {"u": 0.0, "v": 1.0}}, r"field 'inputs\.v': 'v' is not an input"),
    ({"inputs": {"u": {"profile": "square"}}},
     r"field 'inputs\.u\.profile' must be one of constant, step, ramp, sine, piecewise"),
    ({"inputs": {"u": {"profile": "sine", "amplitude": 1.0}}},
     r"inputs\.u \(sine\): missing field\(s\) \['period_s'\]"),
    ({"inputs": {"u": {"profile": "sine", "amplitude": 1.0, "period_s": 0}}},
     r"field 'inputs\.u\.period_s' must be > 0"),
    ({"inputs": {"u": {"profile": "step", "t": 1, "before": 0, "after": 1, "slope": 2}}},
     r"inputs\.u \(step\): unknown key\(s\) \['slope'\]"),
    ({"inputs": {"u": {"profile": "ramp", "slope": "x"}}},
     r"field 'inputs\.u\.slope' must be a finite number"),
    ({"inputs": {"u": {"profile": "constant", "value": 1, "hold": "yes"}}},
     r"field 'inputs\.u\.hold' must be true or false"),
    ({"inputs": {"u": {"profile": "piecewise", "points": [[0, 1], [0, 2]]}}},
     r"field 'inputs\.u\.points\[1\]\[0\]': times must increase strictly"),
    ({"inputs": {"u": {"profile": "piecewise", "points": [[0, 1, 2]]}}},
     r"field 'inputs\.u\.points\[0\]' must be a pair"),
    ({"inputs": {"u": {"profile": "piecewise", "points": []}}},
     r"field 'inputs\.u\.points' must be a non-empty list"),
    ({"noise": {"y": -0.1}}, r"field 'noise\.y' must be >= 0"),
    ({"noise": {"x": 0.1}}, r"field 'noise\.x': 'x' is not a measured signal of model lag"),
    ({"faults": {"fault": "f_y"}}, r"field 'faults' must be a list"),
    ({"faults": [{"fault": "f9", "type": "bias", "start": 1, "magnitude": 1}]},
     r"field 'faults\[0\]\.fault': 'f9' is not a fault of model lag at level 'full' "
     r"\(faults: f_y, f_x\)"),
    ({"faults": [{"fault": "f_y", "type": "frozen", "start": 1, "magnitude": 1}]},
     r"field 'faults\[0\]\.type' must be one of bias, drift, step, intermittent, scale"),
    ({"faults": [{"fault": "f_y", "type": "bias", "start": 1}]},
     r"faults\[0\]: missing field 'magnitude'"),
    ({"faults": [{"fault": "f_y", "type": "bias", "start": 1, "magnitude": 1, "size": 2}]},
     r"faults\[0\]: unknown key\(s\) \['size'\]"),
    ({"faults": [{"fault": "f_y", "type": "bias", "start": 6, "magnitude": 1}]},
     r"field 'faults\[0\]\.start' \(6 s\) is at or after the run's end"),
    ({"faults": [{"fault": "f_y", "type": "bias", "start": 2, "end": 1, "magnitude": 1}]},
     r"field 'faults\[0\]\.end' \(1 s\) must be after start"),
    ({"faults": [{"fault": "f_y", "type": "bias", "start": 1, "magnitude": float("nan")}]},
     r"field 'faults\[0\]\.magnitude' must be a finite number"),
    ({"faults": [{"fault": "f_y", "type": "intermittent", "start": 1, "magnitude": 1,
                  "period_s": 1}]},
     r"faults\[0\] \(intermittent\): missing field 'duty'"),
    ({"faults": [{"fault": "f_y", "type": "intermittent", "start": 1, "magnitude": 1,
                  "period_s": 1, "duty": 1.5}]},
     r"field 'faults\[0\]\.duty' must be in \(0, 1\]"),
    ({"faults": [{"fault": "f_y", "type": "bias", "start": 1, "magnitude": 1, "duty": 0.5}]},
     r"field 'faults\[0\]\.duty' is for intermittent faults only"),
    ({"faults": [{"fault": "f_x", "type": "scale", "start": 1, "magnitude": 1}]},
     r"field 'faults\[0\]\.type': scale needs 'f_x' additive in one measured signal's "
     r"equation .* \(scale applies to: f_y\)"),
])
def test_bad_scenarios_are_refused_with_one_line(tmp_path, change, match):
    bad_file(tmp_path, {**OK, **change}, match)


def test_missing_duration_and_not_a_mapping(tmp_path):
    bad_file(tmp_path, {"rate_hz": 10.0}, r"sc\.yaml: missing field 'duration'")
    bad_file(tmp_path, [1, 2], r"sc\.yaml: a scenario must be a mapping, got list")
    path = tmp_path / "dup.yaml"
    path.write_text("duration: 1\nduration: 2\nrate_hz: 10\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"duplicate key 'duration'"):
        load_model_scenario(path)


def test_bad_overrides_and_divergence(tmp_path):
    system = lag_system(tmp_path)
    sc = scenario(inputs={"u": 0.0})
    with pytest.raises(ScenarioError, match=r"duration must be a finite number > 0 s"):
        simulate(system, sc, duration=0.0)
    with pytest.raises(ScenarioError, match=r"seed must be an integer >= 0"):
        simulate(system, sc, seed=-3)
    stiff = compile_model(model_of(tmp_path, {**LAG, "parameters": {"a": 1e4, "b": 1.0}}))
    with pytest.raises(ScenarioError, match=r"the integration diverged: state 'x' is .* "
                       r"a stiffer model needs more substeps"):
        simulate(stiff, scenario(inputs={"u": 1.0}, initial={"x": 1.0}))


def test_unknown_level_in_the_scenario_is_a_model_error():
    sc = model_scenario_from_dict({"duration": 1.0, "rate_hz": 10.0, "level": "orbit"})
    with pytest.raises(ModelError, match=r"unknown level 'orbit' \(levels: assembly, "):
        run_model_scenario(None, sc)


def test_an_algebraic_output_of_a_state_derivative_and_a_model_without_states(tmp_path):
    """acc = der(v) is an output (resolved through der(v)'s right-hand side); a model with
    no dynamic equation simulates its algebraic outputs from the inputs alone."""
    data = {"name": "acc", "signals": {"unknown": ["p", "v"], "measured": ["acc"],
                                       "inputs": ["u"]}, "faults": ["f"],
            "equations": [{"id": "A1", "lhs": "p", "expr": "der(p) = v"},
                          {"id": "A2", "lhs": "v", "expr": "der(v) = -p + u"},
                          {"id": "A3", "lhs": "acc", "expr": "acc = der(v) + f"}]}
    system = compile_model(model_of(tmp_path, data))
    r = simulate(system, scenario(inputs={"u": 0.5}, initial={"p": 1.0}))
    np.testing.assert_allclose(r.signals["acc"], -r.truth["p"] + 0.5, atol=1e-15)
    flat = {"name": "flat", "signals": {"measured": ["y"], "inputs": ["u"]}, "faults": ["f"],
            "equations": [{"id": "F1", "lhs": "y", "expr": "y = 2*u + f"}]}
    system = compile_model(model_of(tmp_path, flat, "flat.yaml"))
    assert system.states == ()
    r = simulate(system, scenario(inputs={"u": {"profile": "ramp", "slope": 1.0}},
                                  faults=[{"fault": "f", "type": "scale", "start": 5.0,
                                           "magnitude": 1.0}]))
    t = r.times_s
    np.testing.assert_allclose(r.signals["y"], np.where(t >= 5.0, 4 * t, 2 * t), atol=1e-12)


# -- non-smooth functions and lookup tables (issue 22) -----------------------------------------
POWER_THERMAL = Path(__file__).parent.parent / "data" / "models" / "power_thermal.yaml"


def test_simulating_every_nonsmooth_function_matches_numpy():
    """test/data/models/power_thermal.yaml uses clip, abs, min and table; its outputs are
    recomputed here in numpy from the simulated states and inputs, and its state derivative
    against the same right-hand side written in numpy and integrated by solve_ivp."""
    from scipy.integrate import solve_ivp

    model = load_model(POWER_THERMAL)
    system = compile_model(model)
    assert system.states == ("T", "soc")
    sc = load_model_scenario(POWER_THERMAL.parent.parent / "scenarios" / "power_thermal"
                             / "nominal.yaml")
    r = simulate(system, sc)
    p = model.parameters
    u_h, i_load = r.signals["u_h"], r.signals["I_load"]
    T, soc = r.truth["T"], r.truth["soc"]
    p_h = p["P_max"] * np.clip(u_h, 0.0, 1.0)
    i_b = np.minimum(i_load, p["I_max"])
    v = np.interp(soc, [0, 0.2, 0.5, 0.8, 1], [24.0, 26.5, 27.5, 28.5, 29.4]) - p["R"] * i_b
    np.testing.assert_allclose(r.truth["P_h"], p_h, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.truth["I_b"], i_b, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.truth["V"], v, rtol=0, atol=1e-12)
    # the run exercises every branch: both saturations, the current limit, T across T_env
    assert (u_h < 0).any() and (u_h > 1).any() and (i_load > p["I_max"]).any()
    assert (T < p["T_env"]).any() and (T > p["T_env"]).any()

    def rhs(t: float, x: np.ndarray) -> list[float]:
        uh = 0.5 + 0.8 * math.sin(2 * math.pi * t / 300.0)
        il = 3.0 + 2.0 * math.sin(2 * math.pi * t / 200.0)
        d = x[0] - p["T_env"]
        ph = p["P_max"] * min(max(uh, 0.0), 1.0)
        return [(ph - p["G"] * d - p["k_r"] * abs(d) * d) / p["C"],
                -min(il, p["I_max"]) / p["Q"]]

    ref = solve_ivp(rhs, (0.0, r.times_s[-1]), [280.0, 0.7], t_eval=r.times_s, rtol=1e-10,
                    atol=1e-12, max_step=0.5)
    assert np.max(np.abs(ref.y[0] - T)) < 1e-4
    assert np.max(np.abs(ref.y[1] - soc)) < 1e-7     # RK4 across the min() kinks


def test_compiled_functions_are_the_explicit_numpy_mapping():
    import inspect

    import sympy as sp

    from spacecraft_fdi.model.functions import table_numpy
    from spacecraft_fdi.modelsim.compile import SIM_NAMESPACE

    system = compile_model(load_model(POWER_THERMAL))
    src = inspect.getsource(system._out)
    for name in ("sim_min", "sim_max", "sim_table"):
        assert name in src
    assert "sim_abs" in inspect.getsource(system._rhs)
    assert SIM_NAMESPACE["sim_table"] is table_numpy and SIM_NAMESPACE["sim_abs"] is np.abs
    # scalars (inside the integrator) and arrays (every sample) give the same numbers
    x = np.array([[280.0, 290.0], [0.1, 0.9]])
    u = np.array([[-0.5, 1.5], [6.0, 1.0]])
    f = np.zeros((len(system.faults), 2))
    both = system.outputs_of(x, u, f)
    for k in range(2):
        one = system.outputs_of(x[:, k:k + 1], u[:, k:k + 1], f[:, k:k + 1])
        np.testing.assert_array_equal(one[:, 0], both[:, k])
    from spacecraft_fdi.modelsim.compile import SIM_FUNCTIONS

    assert sp.Heaviside in SIM_FUNCTIONS  # the derivative classes are mapped too


def test_a_derivative_of_a_nonsmooth_definition_is_simulated(tmp_path):
    """der(z) of an algebraic z = abs(x) goes through the chain rule as sign(x)*der(x).

    Fixed-step RK4 is only first-order accurate over a step holding the switching instant
    (docs/model-format.md): the error there is a fraction of h*|u| and shrinks with substeps."""
    data = {
        "name": "chain",
        "signals": {"unknown": ["x", "z", "w"], "measured": ["y"], "inputs": ["u"]},
        "faults": ["f"],
        "equations": [
            {"id": "E1", "lhs": "x", "expr": "der(x) = u"},
            {"id": "E2", "lhs": "z", "expr": "z = abs(x)"},
            {"id": "E3", "lhs": "w", "expr": "der(w) = der(z)"},
            {"id": "E4", "lhs": "y", "expr": "y = w + f"},
        ],
    }
    system = compile_model(model_of(tmp_path, data))
    errors = []
    for substeps in (1, 10):
        r = simulate(system, scenario(inputs={"u": -1.0}, initial={"x": 2.0}, duration=4.0,
                                      substeps=substeps))
        exact = np.abs(2.0 - r.times_s) - 2.0
        np.testing.assert_allclose(r.truth["w"][:20], exact[:20], atol=1e-12)  # before it
        errors.append(float(np.max(np.abs(r.truth["w"] - exact))))
    assert errors[0] < 0.1 * 0.5 and errors[1] < errors[0] / 5
