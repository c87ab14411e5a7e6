# SPDX-License-Identifier: Apache-2.0
"""Model-driven simulator, issue 22 item 7: a rate per stream, the probe simulator's fault types
(stuck, saturation, noise, dropout) on every signal, and algebraic loops solved by Newton.

References: closed forms (a linear loop eliminated by hand) and the loop equations themselves
at every sample; the scenario refusals name the file and the entry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from spacecraft_fdi.errors import InterfaceError, ScenarioError
from spacecraft_fdi.interface import interface_from_dict
from spacecraft_fdi.model import model_from_dict
from spacecraft_fdi.modelsim import (
    compile_model,
    component_truth,
    model_scenario_from_dict,
    simulate,
    stream_samples,
)

PAIR = {"name": "pair", "parameters": {"a": 0.1},
        "signals": {"unknown": ["x"], "measured": ["y1", "y2"], "inputs": ["u"]},
        "faults": ["f1", "f2", "f_p"],
        "equations": [{"id": "E1", "lhs": "x", "expr": "der(x) = -a*x + u + f_p"},
                      {"id": "E2", "lhs": "y1", "expr": "y1 = x + f1"},
                      {"id": "E3", "lhs": "y2", "expr": "y2 = 2*x + f2"}]}


def iface(rate1: float | None = 1.0, rate2: float | None = 10.0):
    s1 = {"topic": "/slow", "type": "sensor_msgs/msg/Temperature",
          "fields": {"y1": "temperature"}}
    s2 = {"topic": "/fast", "type": "geometry_msgs/msg/Vector3Stamped",
          "fields": {"y2": "vector.x", "u": "vector.y"}}
    if rate1 is not None:
        s1["rate_hz"] = rate1
    if rate2 is not None:
        s2["rate_hz"] = rate2
    return interface_from_dict({"name": "pair", "model": "pair",
                                "streams": {"slow": s1, "fast": s2},
                                "components": {"th": {"fault": "f1", "signal": "y1"},
                                               "s2": {"fault": "f2", "signal": "y2"}}})


def run(*faults, noise=None, duration=10.0, rate=10.0, seed=3):
    sc = model_scenario_from_dict({"duration": duration, "rate_hz": rate, "seed": seed,
                                   "initial": {"x": 1.0}, "inputs": {"u": 0.1},
                                   "noise": noise or {}, "faults": list(faults)})
    return simulate(compile_model(model_from_dict(PAIR)), sc)


# ---- a rate per stream -----------------------------------------------------------------------

def test_each_stream_at_its_interface_rate_on_the_scenario_grid():
    r = run()
    out = stream_samples(r, iface(1.0, 10.0))
    st_slow, v_slow = out["slow"]
    st_fast, v_fast = out["fast"]
    assert len(st_fast) == 100 and len(st_slow) == 10
    np.testing.assert_array_equal(st_slow, np.arange(10) * 1_000_000_000)   # its own grid
    np.testing.assert_array_equal(v_slow[:, 0], r.signals["y1"][::10])
    np.testing.assert_array_equal(v_fast[:, 0], r.signals["y2"])


def test_a_stream_without_a_rate_follows_the_scenario():
    out = stream_samples(run(), iface(None, None))
    assert len(out["slow"][0]) == len(out["fast"][0]) == 100


@pytest.mark.parametrize("rate", [3.0, 20.0])
def test_a_rate_the_grid_cannot_give_is_refused(rate):
    with pytest.raises(InterfaceError, match=rf"streams\.slow\.rate_hz: {rate:g} Hz is not the "
                                             r"simulation's rate \(10 Hz"):
        stream_samples(run(), iface(rate, 10.0))


def test_bag_interleaves_streams_of_two_rates(tmp_path):
    pytest.importorskip("rclpy")
    from spacecraft_fdi.bag import read_bag
    from spacecraft_fdi.bag.modelbag import write_model_bag

    r = run({"signal": "y1", "type": "dropout", "start": 4.0, "end": 6.0})
    counts = write_model_bag(r, iface(1.0, 10.0), tmp_path / "two.mcap")
    assert counts["/slow"] == 8 and counts["/fast"] == 100      # 2 s of the 1 Hz stream lost
    times = [m.log_time_ns for m in read_bag(tmp_path / "two.mcap", topics=["/slow"])]
    assert times == [k * 1_000_000_000 for k in (0, 1, 2, 3, 6, 7, 8, 9)]


# ---- sensor faults on every signal ----------------------------------------------------------

def test_stuck_holds_the_last_reading_after_noise():
    r = run({"fault": "f1", "type": "stuck", "start": 5.0, "end": 8.0}, noise={"y1": 0.01})
    ref = run(noise={"y1": 0.01})
    t = r.times_s
    on = (t >= 5.0) & (t < 8.0)
    held = ref.signals["y1"][49]          # the reading at 4.9 s, noise included
    np.testing.assert_array_equal(r.signals["y1"][on], held)
    np.testing.assert_array_equal(r.signals["y1"][~on], ref.signals["y1"][~on])
    # the fault symbol's truth is what the effect changed the reading by (c = 1)
    np.testing.assert_allclose(r.faults["f1"][on], held - ref.signals["y1"][on])
    np.testing.assert_array_equal(r.active["f1"], on)


def test_stuck_at_a_level_saturation_and_signal_targets():
    r = run({"signal": "y2", "type": "stuck", "start": 2.0, "end": 3.0, "magnitude": 7.0},
            {"signal": "y2", "type": "saturation", "start": 6.0, "magnitude": 0.5},
            {"signal": "u", "type": "bias", "start": 1.0, "end": 2.0, "magnitude": 0.2})
    ref = run()
    t = r.times_s
    np.testing.assert_array_equal(r.signals["y2"][(t >= 2) & (t < 3)], 7.0)
    np.testing.assert_array_equal(r.signals["y2"][t >= 6], 0.5)
    np.testing.assert_allclose(r.signals["u"][(t >= 1) & (t < 2)], 0.3)
    np.testing.assert_array_equal(r.truth["x"], ref.truth["x"])     # the plant never sees it
    truth = component_truth(r, iface())["s2"]
    np.testing.assert_array_equal(truth.active, ((t >= 2) & (t < 3)) | (t >= 6))
    np.testing.assert_allclose(truth.value, r.signals["y2"] - ref.signals["y2"], atol=1e-12)


def test_noise_fault_is_extra_white_noise_and_leaves_other_draws_alone():
    r = run({"fault": "f2", "type": "noise", "start": 0.0, "magnitude": 0.5},
            noise={"y1": 0.01}, duration=200.0)
    ref = run(noise={"y1": 0.01}, duration=200.0)
    extra = r.signals["y2"] - ref.signals["y2"]
    assert 0.45 < float(np.std(extra)) < 0.55
    np.testing.assert_array_equal(r.signals["y1"], ref.signals["y1"])


def test_dropout_of_one_signal_of_a_stream_is_nan_and_of_all_is_no_sample():
    r = run({"signal": "y2", "type": "dropout", "start": 1.0, "end": 2.0})
    st, v = stream_samples(r, iface())["fast"]
    assert len(st) == 100                       # u is still carried: the message is sent
    assert np.isnan(v[10:20, 0]).all() and not np.isnan(v[:, 1]).any()
    r2 = run({"signal": "y2", "type": "dropout", "start": 1.0, "end": 2.0},
             {"signal": "u", "type": "dropout", "start": 1.0, "end": 1.5})
    st2, _v2 = stream_samples(r2, iface())["fast"]
    assert len(st2) == 95


def test_scale_on_a_signal_target_scales_the_noise_free_reading():
    r = run({"signal": "y2", "type": "scale", "start": 0.0, "magnitude": 0.1},
            noise={"y2": 0.01})
    ref = run(noise={"y2": 0.01})
    np.testing.assert_allclose(r.signals["y2"] - ref.signals["y2"], 0.1 * 2 * ref.truth["x"],
                               rtol=1e-12)


@pytest.mark.parametrize(("fault", "match"), [
    ({"type": "bias", "start": 1.0, "magnitude": 1.0},
     r"faults\[0\]: give exactly one target, 'fault' .* or 'signal'"),
    ({"fault": "f1", "signal": "y1", "type": "bias", "start": 1.0, "magnitude": 1.0},
     r"faults\[0\]: give exactly one target"),
    ({"signal": 3, "type": "bias", "start": 1.0, "magnitude": 1.0},
     r"field 'faults\[0\]\.signal' must be a signal name, got 3"),
    ({"fault": "f1", "type": "dropout", "start": 1.0, "magnitude": 1.0},
     r"field 'faults\[0\]\.magnitude': a dropout has no magnitude"),
    ({"fault": "f1", "type": "saturation", "start": 1.0},
     r"faults\[0\]: missing field 'magnitude'"),
    ({"fault": "f1", "type": "noise", "start": 1.0, "magnitude": -1.0},
     r"field 'faults\[0\]\.magnitude' must be >= 0"),
    ({"fault": "f1", "type": "jammed", "start": 1.0, "magnitude": 1.0},
     r"field 'faults\[0\]\.type' must be one of .*stuck, saturation, noise, dropout"),
])
def test_bad_fault_entries_are_one_line_errors(tmp_path, fault, match):
    import yaml

    from spacecraft_fdi.modelsim import load_model_scenario

    path = tmp_path / "sc.yaml"
    path.write_text(yaml.safe_dump({"duration": 10.0, "rate_hz": 10.0, "inputs": {"u": 0.1},
                                    "faults": [fault]}), encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"sc\.yaml: " + match):
        load_model_scenario(path)


@pytest.mark.parametrize(("fault", "match"), [
    ({"fault": "f_p", "type": "stuck", "start": 1.0},
     r"faults\[0\]\.type': stuck needs 'f_p' additive in one measured signal's equation .*"
     r"\(stuck applies to: f1, f2\); a reading can be targeted with 'signal:'"),
    ({"signal": "x", "type": "bias", "start": 1.0, "magnitude": 1.0},
     r"faults\[0\]\.signal': 'x' is not a measured or input signal of model pair .*"
     r"\(signals: y1, y2, u\)"),
])
def test_faults_that_do_not_fit_the_model_are_refused(fault, match):
    with pytest.raises(ScenarioError, match=match):
        run(fault)


# ---- algebraic loops ------------------------------------------------------------------------

LOOP = {"name": "loop", "parameters": {"k": 1.0},
        "signals": {"unknown": ["x", "z", "w"], "measured": ["y"], "inputs": ["u"]},
        "faults": ["f"],
        "equations": [{"id": "E1", "lhs": "x", "expr": "der(x) = -k*x + z + u"},
                      {"id": "E2", "lhs": "z", "expr": "z = 0.5*x + w"},
                      {"id": "E3", "lhs": "w", "expr": "w = 0.25*z"},
                      {"id": "E4", "lhs": "y", "expr": "y = z + f"}]}


def test_a_linear_loop_matches_its_closed_form():
    """z = 0.5 x + w, w = z/4  ->  z = 2x/3, der(x) = -x/3 + u: exp decay."""
    system = compile_model(model_from_dict(LOOP))
    assert set(system.loop_variables) == {"z", "w"} and system.states == ("x",)
    sc = model_scenario_from_dict({"duration": 10.0, "rate_hz": 10.0, "initial": {"x": 3.0},
                                   "inputs": {"u": 0.0}})
    r = simulate(system, sc)
    t = r.times_s
    np.testing.assert_allclose(r.truth["x"], 3.0 * np.exp(-t / 3.0), rtol=1e-7)
    np.testing.assert_allclose(r.signals["y"], 2.0 * np.exp(-t / 3.0), rtol=1e-7)
    np.testing.assert_allclose(r.truth["w"], 0.5 * np.exp(-t / 3.0), rtol=1e-7)


def test_the_thermal_radiator_loop_holds_at_every_sample():
    """The packaged thermal example's mass-less radiator node (T_r <-> Q_r, radiation ~T^4)."""
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.modelsim import run_model_scenario

    model = load_model("config/models/thermal_loop.yaml")
    p = model.parameters
    r = run_model_scenario("config/models/thermal_loop.yaml", "config/scenarios/thermal_loop/"
                           "nominal.yaml", duration=400.0)
    t_p, t_r, q_r = r.truth["T_p"], r.truth["T_r"], r.truth["Q_r"]
    np.testing.assert_allclose(q_r, p["k_rad"] * t_r ** 4, rtol=1e-11)
    np.testing.assert_allclose(t_r, t_p - q_r / p["G_s"], rtol=1e-12)
    d = r.truth["D"]
    assert d.min() == 0.0 and d.max() == 1.0        # the duty saturates at both ends


def test_a_loop_without_a_solution_names_its_equations_and_the_time():
    bad = {"name": "noroot", "signals": {"unknown": ["z", "w"], "measured": ["y"],
                                         "inputs": ["u"]}, "faults": ["f"],
           "equations": [{"id": "A1", "lhs": "z", "expr": "z = w**2 + 1 + u"},
                         {"id": "A2", "lhs": "w", "expr": "w = z"},
                         {"id": "A3", "lhs": "y", "expr": "y = z + f"}]}
    sc = model_scenario_from_dict({"duration": 1.0, "rate_hz": 10.0, "inputs": {"u": 0.0}})
    with pytest.raises(ScenarioError, match=r"algebraic loop A1 A2 \(w, z\)|algebraic loop "
                                            r"A2 A1 \(w, z\)"):
        simulate(compile_model(model_from_dict(bad)), sc)


def test_initial_entries_of_loop_variables_are_first_guesses():
    system = compile_model(model_from_dict(LOOP))
    sc = model_scenario_from_dict({"duration": 1.0, "rate_hz": 10.0,
                                   "initial": {"x": 3.0, "z": 2.0}, "inputs": {"u": 0.0}})
    r = simulate(system, sc)
    assert math.isclose(float(r.signals["y"][0]), 2.0, rel_tol=1e-12)
