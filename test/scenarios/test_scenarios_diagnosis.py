# SPDX-License-Identifier: Apache-2.0
"""Flight-grade diagnosis (issue 11): slow, frozen, noisy and concurrent faults, closed-loop
transients, fault estimates; batch == streaming on each new scenario; bad options refused.

Runs the packaged configuration (config/selection.yaml = the paper's 8 ARRs, the packaged
thresholds with their sequential and monitor calibration, the ranges and rails of
config/interfaces/deep_space_probe.yaml). Scenarios are the project's own (not the
paper's), short enough for two cores.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from spacecraft_fdi.detection.sequential import SequentialSettings, siegmund_h
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.batch import interleave, run_batch, run_streaming
from spacecraft_fdi.fdi.pipeline import build_pipeline
from spacecraft_fdi.fdi.replay import summarize
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate


@pytest.fixture(scope="module")
def pipe():
    return build_pipeline(FdiConfig.default())


def _streams(faults, *, duration, seed=5):
    sc = scenario_from_dict({"duration": duration, "seed": seed, "faults": faults})
    res = simulate(load_sim_config(), sc, truth=False)
    return {s: (d.stamps_ns, d.values) for s, d in res.streams.items()}


def _run(pipe, faults, *, duration, seed=5):
    streams = _streams(faults, duration=duration, seed=seed)
    outs = run_batch(pipe, streams)
    onset = min((f["start"] for f in faults), default=None)
    return summarize(outs, residual_ids=pipe.residual_ids, start_s=0.0, end_s=duration,
                     fault_onset_s=onset), outs, streams


def _diag_sets(summary):
    return [set(d["faults"]) for d in summary["diagnoses"]]


def test_packaged_thresholds_carry_the_sequential_and_monitor_calibration(pipe):
    assert all(p is not None for p in pipe.sequential)
    assert {s.signal for s in pipe.monitor_settings} == {
        "g1", "g2", "g3", "phi_u", "theta_u", "varpi1", "varpi2", "varpi3"}
    lh = pipe.long_horizon()
    assert [r for r, v in lh.items() if v] == ["ARR1", "ARR2", "ARR3", "ARR7", "ARR8"]


@pytest.mark.slow
@pytest.mark.parametrize("target", ["gyro1", "gyro2", "gyro3"])
def test_a_slow_gyro_drift_is_detected_within_400_s(pipe, target):
    s, _o, _s = _run(pipe, [{"target": target, "type": "drift", "start": 200.0,
                             "magnitude": 1.0e-8}], duration=650.0)
    assert s["detection_delay"] is not None and 0 < s["detection_delay"] <= 400.0
    tests = {t for v in s["evidence"].values() for t in v}
    assert tests & {"cusum", "window"}, s["evidence"]


@pytest.mark.slow
@pytest.mark.parametrize("target,fault", [("gyro1", "f1"), ("gyro2", "f2")])
def test_a_small_constant_gyro_bias_is_detected_and_isolated(pipe, target, fault):
    s, _o, _s = _run(pipe, [{"target": target, "type": "bias", "start": 200.0,
                             "magnitude": 2.0e-6}], duration=600.0)
    assert s["detection_delay"] is not None and s["detection_delay"] <= 300.0
    assert fault in s["diagnoses"][0]["faults"]


@pytest.mark.slow
@pytest.mark.parametrize("target,signal,fault", [("gyro1", "g1", "f1"),
                                                  ("uv_x", "phi_u", "f_phi"),
                                                  ("wheel2", "varpi2", "f_w2.sensor")])
def test_a_frozen_channel_is_named_within_10_s(pipe, target, signal, fault):
    s, _o, _s = _run(pipe, [{"target": target, "type": "stuck", "start": 300.0}],
                     duration=400.0)
    frozen = [a for a in s["monitor_alarms"] if a["signal"] == signal]
    assert frozen and frozen[0]["verdict"] == "FROZEN"
    assert 300.0 < frozen[0]["time"] <= 310.0
    assert s["diagnoses"][0]["faults"] == [fault]
    assert f"monitor:{signal}:FROZEN" in s["diagnoses"][0]["support"][fault]


@pytest.mark.slow
@pytest.mark.parametrize("target,signal,fault", [("gyro1", "g1", "f1"),
                                                  ("wheel3", "varpi3", "f_w3.sensor")])
def test_a_dropped_axis_is_named_within_10_s(pipe, target, signal, fault):
    s, _o, _s = _run(pipe, [{"target": target, "type": "dropout", "start": 300.0}],
                     duration=360.0)
    lost = [a for a in s["monitor_alarms"] if a["signal"] == signal]
    assert lost and lost[0]["verdict"] == "NO_DATA" and lost[0]["time"] - 300.0 <= 10.0
    assert s["diagnoses"][0]["faults"] == [fault]


@pytest.mark.slow
@pytest.mark.parametrize("fault,expected,size", [
    ({"type": "bias", "magnitude": 5.0}, "bias", 5.0),
    ({"type": "drift", "magnitude": 0.05}, "drift", 0.05),
])
def test_a_tachometer_fault_is_the_wheel_sensor_not_its_friction(pipe, fault, expected, size):
    """The paper's f_w1 is wheel 1's friction torque (ARR1 only); a tachometer fault moves
    every residual reading varpi1 (ARR1 and ARR4): the sensor hypothesis f_w1.sensor."""
    s, _o, _s = _run(pipe, [{"target": "wheel1", "start": 300.0, **fault}], duration=700.0)
    assert s["candidates"] == [["f_w1.sensor"]]
    est = s["estimates"]["f_w1.sensor"]
    assert est["shape"] == expected and abs(est["value"] - size) <= 0.2 * size


def test_sensor_hypotheses_only_where_the_model_lacks_them(pipe):
    assert [f for f in pipe.faults if f.endswith(".sensor")] == [
        "f_w1.sensor", "f_w2.sensor", "f_w3.sensor"]
    assert pipe.signature["ARR4"] == ("f1", "f2", "f3", "f_w1.sensor")
    assert pipe.sensitivity[("ARR4", "f_w1.sensor")] == "derivative"


@pytest.mark.slow
def test_a_noise_increase_names_the_gyro_even_where_residuals_cannot(pipe):
    sigma = 1.0e-7 * math.sqrt(10.0)      # ARW at 10 Hz, rad/s per sample
    s, _o, _s = _run(pipe, [{"target": "gyro3", "type": "noise", "start": 300.0,
                             "magnitude": math.sqrt(24.0) * sigma}], duration=420.0)
    noisy = [a for a in s["monitor_alarms"] if a["signal"] == "g3"]
    assert noisy and noisy[0]["verdict"] == "NOISE_HIGH"
    assert noisy[0]["time"] - 300.0 <= 60.0
    assert s["diagnoses"][0]["faults"] == ["f3"]


@pytest.mark.slow
@pytest.mark.parametrize("faults,pair", [
    ([{"target": "uv_x", "type": "bias", "start": 300.0, "magnitude": 0.002},
      {"target": "wheel1", "type": "friction", "start": 305.0, "magnitude": 0.002}],
     {"f_phi", "f_w1"}),
    ([{"target": "gyro2", "type": "bias", "start": 300.0, "magnitude": 2.0e-5},
      {"target": "wheel3", "type": "friction", "start": 308.0, "magnitude": -0.003}],
     {"f2", "f_w3"}),
])
def test_two_concurrent_faults_have_the_true_pair_among_the_diagnoses(pipe, faults, pair):
    s, _o, _s = _run(pipe, faults, duration=600.0)
    assert not s["unexplained"]
    assert pair in _diag_sets(s), s["diagnoses"]


@pytest.mark.slow
def test_gyro_saturating_high_fires_no_wheel_residual_and_names_the_gyro(pipe):
    s, _o, _s = _run(pipe, [{"target": "gyro1", "type": "saturation", "start": 300.0,
                             "magnitude": 0.02}], duration=360.0)
    assert not {"ARR1", "ARR2", "ARR3"} & set(s["fired"]), s["alarms"]
    assert not s["unexplained"]
    assert "f1" in s["diagnoses"][0]["faults"]
    assert s["candidates"] == [["f1", "f3"]]


@pytest.mark.slow
def test_the_episode_keeps_the_diagnosis_at_first_detection(pipe):
    """A gyro-3 bias: ARR6 fires at onset (through der(f3)) and goes quiet; ARR7 integrates
    the attitude error much later. One episode, and it still says f3."""
    s, _o, _s = _run(pipe, [{"target": "gyro3", "type": "bias", "start": 200.0,
                             "magnitude": 2.0e-6}], duration=900.0)
    assert len(s["episodes"]) == 1
    ep = s["episodes"][0]
    assert ep["history"][0]["added"] == ["ARR6"]
    assert "f3" in s["diagnoses"][0]["faults"]


@pytest.mark.slow
@pytest.mark.parametrize("fault,key,size,shape", [
    ({"target": "gyro2", "type": "bias", "magnitude": 2.0e-5}, "f2", 2.0e-5, "bias"),
    ({"target": "wheel1", "type": "friction", "magnitude": 0.002}, "f_w1", 0.002, "bias"),
    ({"target": "gyro1", "type": "drift", "magnitude": 1.0e-7}, "f1", 1.0e-7, "drift"),
    ({"target": "uv_y", "type": "bias", "magnitude": 0.003}, "f_theta", 0.003, "bias"),
])
def test_fault_size_and_shape_are_estimated_within_20_percent(pipe, fault, key, size, shape):
    s, _o, _s = _run(pipe, [{**fault, "start": 200.0}], duration=700.0)
    est = s["estimates"][key]
    assert est["shape"] == shape
    assert abs(est["value"] - size) <= 0.2 * abs(size), est
    assert est["sigma"] > 0


@pytest.mark.slow
def test_nominal_runs_stay_silent(pipe):
    for seed in (3, 4):
        s, _o, _s = _run(pipe, [], duration=2000.0, seed=seed)
        assert s["fired"] == [] and s["monitor_alarms"] == [] and s["diagnoses"] == []


@pytest.mark.slow
@pytest.mark.parametrize("faults", [
    [{"target": "gyro1", "type": "stuck", "start": 200.0}],
    [{"target": "uv_x", "type": "bias", "start": 200.0, "magnitude": 0.002},
     {"target": "wheel1", "type": "friction", "start": 205.0, "magnitude": 0.002}],
    [{"target": "gyro2", "type": "drift", "start": 150.0, "magnitude": 1.0e-7}],
])
def test_batch_equals_streaming_on_the_new_scenarios(pipe, faults):
    streams = _streams(faults, duration=450.0)
    bat = run_batch(pipe, streams)
    cfg = FdiConfig.default()
    st = run_streaming(cfg, interleave(streams))
    assert len(bat) == len(st)
    for x, y in zip(st, bat, strict=True):
        assert x.stamp_s == y.stamp_s and x.states == y.states and x.fired == y.fired
        assert x.candidates == y.candidates and x.diagnoses == y.diagnoses
        assert dict(x.monitors) == dict(y.monitors) and dict(x.evidence) == dict(y.evidence)
        assert {k: dict(v)["shape"] for k, v in x.estimates.items()} == \
            {k: dict(v)["shape"] for k, v in y.estimates.items()}
        np.testing.assert_allclose(x.residuals, y.residuals, rtol=1e-6, atol=1e-12)


def test_bad_sequential_and_diagnosis_options_are_refused():
    with pytest.raises(ConfigError, match="max_diagnosis_cardinality must be"):
        FdiConfig.default(max_diagnosis_cardinality=0)
    with pytest.raises(ConfigError, match="max_time_jump_s must be"):
        FdiConfig.default(max_time_jump_s=0.1)
    with pytest.raises(ConfigError, match="episode_reset_s must be"):
        FdiConfig.default(episode_reset_s=math.inf)
    with pytest.raises(ConfigError, match="delta must be a positive finite number"):
        SequentialSettings(delta=-1.0)
    with pytest.raises(ConfigError, match=r"window_s .* must be at least block_s"):
        SequentialSettings(block_s=10.0, window_s=5.0)
    with pytest.raises(ConfigError, match="need k > 0"):
        siegmund_h(0.0, 100.0)


def test_a_bad_sequential_entry_in_the_thresholds_file_names_it(tmp_path):
    from spacecraft_fdi.detection.thresholds import load_thresholds
    from spacecraft_fdi.resources import config_path

    text = config_path("thresholds.yaml").read_text(encoding="utf-8")
    bad = tmp_path / "thr.yaml"
    first_h = text[text.index("cusum_h:"):].split(",")[0]
    bad.write_text(text.replace(first_h, "cusum_h: -1.0", 1), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"thr\.yaml: residuals\[0\] \(\w+\): "
                                          r"sequential\.cusum_h must be positive"):
        load_thresholds(bad)
    bad.write_text(text.replace("blocks: 990}", "blocks: 990, blokcs: 1}", 1), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['blokcs'\] in 'sequential'"):
        load_thresholds(bad)


def test_a_bad_limits_file_names_the_signal(tmp_path):
    from spacecraft_fdi.detection.limits import load_limits

    f = tmp_path / "limits.yaml"
    f.write_text("plausibility:\n  g1: [1.0, -1.0]\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"limits\.yaml: plausibility\.g1 must be \[lo, hi\]"):
        load_limits(f)
    f.write_text("plausibilty: {}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['plausibilty'\]"):
        load_limits(f)


def test_merging_thresholds_with_other_sequential_settings_drops_the_stale_entries():
    import dataclasses

    from spacecraft_fdi.detection.thresholds import load_thresholds

    base = load_thresholds()
    other = dataclasses.replace(base, entries=base.entries[:1],
                                sequential={**base.sequential, "block_s": 20.0})
    merged = base.merged(other)
    assert merged.sequential["block_s"] == 20.0
    kept = [e for e in merged.entries if e.id != base.entries[0].id]
    assert kept and all(e.sequential is None for e in kept)
    assert base.merged(dataclasses.replace(other, sequential=None)).sequential == \
        base.sequential


def test_disabled_sequential_settings_are_honoured(tmp_path):
    from spacecraft_fdi.resources import config_path

    text = config_path("thresholds.yaml").read_text(encoding="utf-8")
    f = tmp_path / "thr.yaml"
    f.write_text(text.replace("enabled: true", "enabled: false"), encoding="utf-8")
    assert "enabled: false" in f.read_text(encoding="utf-8")
    assert all(p is None for p in build_pipeline(FdiConfig.default(thresholds=f)).sequential)
    with pytest.raises(ConfigError, match=r"mtbfa_h .* must be longer than one window"):
        SequentialSettings(mtbfa_h=0.01)
