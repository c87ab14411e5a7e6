# SPDX-License-Identifier: Apache-2.0
"""Fault injection: each type changes exactly its target from start until end; determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spacecraft_fdi.sim import (
    Fault,
    Scenario,
    Simulator,
    load_scenario,
    load_sim_config,
    simulate,
)
from spacecraft_fdi.sim.names import COMPONENTS

GAINS = {f"K{k}{a}": 0.0 for k in "PID" for a in "xyz"}
CHANNEL = {"gyro1": ("gyro", 0), "gyro2": ("gyro", 1), "gyro3": ("gyro", 2),
           "uv_x": ("uv_sensor", 0), "uv_y": ("uv_sensor", 1),
           "wheel1": ("wheels", 0), "wheel2": ("wheels", 1), "wheel3": ("wheels", 2)}
START, END, DUR = 2.0, 4.0, 6.0


@pytest.fixture(scope="module")
def open_loop():
    # gains zero: u = 0, so a sensor fault cannot feed back into the other sensors
    return load_sim_config().with_params(**GAINS)


@pytest.fixture(scope="module")
def nominal(open_loop):
    return simulate(open_loop, Scenario("n", None, DUR, 3))


CASES = [
    ("gyro1", "bias", 1e-3), ("gyro2", "drift", 1e-4), ("gyro3", "stuck", None),
    ("uv_x", "stuck", 0.01), ("uv_y", "saturation", 0.02), ("wheel2", "scale", 1.5),
    ("wheel3", "noise", 0.5), ("gyro2", "dropout", None), ("uv_x", "bias", -0.01),
]


@pytest.mark.parametrize(("target", "ftype", "mag"), CASES)
def test_fault_changes_exactly_its_target_between_start_and_end(open_loop, nominal, target,
                                                                 ftype, mag):
    r = simulate(open_loop, Scenario("f", None, DUR, 3, (Fault(target, ftype, START, END, mag),)))
    stream, axis = CHANNEL[target]
    for name, data in r.streams.items():
        ref = nominal.streams[name]
        np.testing.assert_array_equal(data.stamps_ns, ref.stamps_ns)
        diff = data.values - ref.values
        if name != stream:
            np.testing.assert_array_equal(diff, 0.0)
            continue
        others = [a for a in range(diff.shape[1]) if a != axis]
        np.testing.assert_array_equal(diff[:, others], 0.0)
        t = data.stamps_s
        on = (t >= START) & (t < END)
        np.testing.assert_array_equal(diff[~on, axis], 0.0)
        x, x0 = data.values[on, axis], ref.values[on, axis]
        if ftype == "bias":
            np.testing.assert_allclose(x - x0, mag, rtol=1e-9)
        elif ftype == "drift":
            np.testing.assert_allclose(x - x0, mag * (t[on] - START), rtol=1e-6, atol=1e-15)
        elif ftype == "stuck" and mag is None:
            last = ref.values[t < START, axis][-1]
            np.testing.assert_array_equal(x, last)
        elif ftype in ("stuck", "saturation"):
            np.testing.assert_array_equal(x, mag)
        elif ftype == "scale":
            np.testing.assert_allclose(x, mag * x0, rtol=1e-12)
        elif ftype == "noise":
            assert 0.2 < np.std(x - x0) < 1.0
        elif ftype == "dropout":
            assert np.isnan(x).all()
    # ground truth names the fault: active exactly in [start, end) on its component
    tf = r.truth["truth_faults"]
    k = list(COMPONENTS).index(target)
    on = (tf.stamps_s >= START) & (tf.stamps_s < END)
    np.testing.assert_array_equal(tf.values[:, k], on.astype(float))
    np.testing.assert_array_equal(np.delete(tf.values[:, :len(COMPONENTS)], k, axis=1), 0.0)


def test_dropout_of_a_whole_stream_emits_no_samples(open_loop):
    faults = tuple(Fault(c, "dropout", START, END) for c in ("uv_x", "uv_y"))
    r = simulate(open_loop, Scenario("d", None, DUR, 3, faults))
    t = r.streams["uv_sensor"].stamps_s
    assert not ((t >= START) & (t < END)).any()
    assert len(r.streams["uv_sensor"]) == len(r.streams["gyro"]) - 20
    assert len(r.streams["gyro"]) == DUR * 10


def test_friction_adds_wheel_torque(open_loop):
    r = simulate(open_loop.noise_free(),
                 Scenario("w", None, DUR, 3, (Fault("wheel1", "friction", START, END, 0.01),)))
    tw = r.truth["truth_wheels"]
    on = (tw.stamps_s >= START) & (tw.stamps_s < END)
    np.testing.assert_allclose(tw.values[on, 3], 0.01)
    np.testing.assert_allclose(tw.values[~on, 3], 0.0)
    np.testing.assert_allclose(tw.values[:, 4:6], 0.0)
    wheels = r.streams["wheels"].values
    j1 = open_loop.params["J1"]
    assert wheels[-1, 0] - wheels[0, 0] == pytest.approx(0.01 * (END - START) / j1, rel=1e-9)


def test_same_seed_same_samples_other_seed_other_noise():
    cfg, sc = load_sim_config(), load_scenario("case2")
    a = simulate(cfg, sc, duration=20.0)
    b = simulate(cfg, sc, duration=20.0)
    c = simulate(cfg, sc, duration=20.0, seed=sc.seed + 1)
    for name in a.streams:
        np.testing.assert_array_equal(a.streams[name].values, b.streams[name].values)
        assert not np.array_equal(a.streams[name].values, c.streams[name].values)
    assert a.seed == sc.seed and c.seed == sc.seed + 1


def test_events_and_simulate_give_the_same_samples():
    cfg, sc = load_sim_config(), load_scenario("case1")
    events = list(Simulator(cfg, sc, duration=3.0).events())
    result = simulate(cfg, sc, duration=3.0)
    assert [tuple(e) for e in events] == [tuple(s) for s in result.samples()]
    assert [e.stream for e in events[:4]] == ["gyro", "uv_sensor", "wheels", "torque_cmd"]
    stamps = [e.stamp_ns for e in events]
    assert stamps == sorted(stamps)


def test_multi_rate_sensors_keep_their_own_stamps():
    from dataclasses import replace

    cfg = load_sim_config()
    cfg = replace(cfg, rates={**cfg.rates, "gyro": 20.0, "uv_sensor": 5.0})
    r = simulate(cfg, load_scenario("nominal"), duration=2.0)
    assert len(r.streams["gyro"]) == 40 and len(r.streams["uv_sensor"]) == 10
    assert len(r.streams["torque_cmd"]) == 20
    assert math.isclose(r.streams["uv_sensor"].stamps_s[1], 0.2)
