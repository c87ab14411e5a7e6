# SPDX-License-Identifier: Apache-2.0
"""The robust front end (issue 23, finding 3): one in-range glitch is rejected before the filters
and the monitors, counted, and shown; a repeated glitch is a monitor alarm; steps, ramps and
fault onsets pass unchanged; the batch engine agrees with the stream engine."""

from __future__ import annotations

import dataclasses
import random

import numpy as np
import pytest

from spacecraft_fdi.detection.glitch import GlitchSettings, StreamGate, gate_arrays
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.batch import interleave, run_batch, run_streaming
from spacecraft_fdi.fdi.core import FdiCore
from spacecraft_fdi.fdi.pipeline import build_pipeline
from spacecraft_fdi.fdi.replay import BagSamples, replay_samples, summarize
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate

MS = 1_000_000
DURATION = 300.0


def _gate_run(xs, settings=None, *, bound_ns=250 * MS):
    gate = StreamGate(settings or GlitchSettings(), 1, bound_ns)
    out = []
    for i, x in enumerate(xs):
        out += gate.push(i * 100 * MS, (x,))
    out += gate.drain()
    return [o[1][0] for o in out], [bool(o[2] and o[2][0]) for o in out], gate


def _noisy(n=400, level=30.0, sigma=0.002, seed=1):
    rnd = random.Random(seed)
    return [level + rnd.gauss(0.0, sigma) for _ in range(n)]


# -- the gate alone --------------------------------------------------------------------------

@pytest.mark.parametrize("width", [1, 2])
def test_a_single_glitch_is_rejected_and_replaced_by_its_window_median(width):
    xs = _noisy()
    xs[200] = 699.0
    vals, rej, gate = _gate_run(xs)
    assert len(vals) == len(xs) and rej.count(True) == 1 and rej[200]
    assert abs(vals[200] - 30.0) < 0.01
    assert vals[:200] == xs[:200] and vals[201:] == xs[201:]
    assert gate.rejected == [1] and gate.samples_rejected == 1
    if width == 2:      # per channel: only the glitching channel is replaced and counted
        g = StreamGate(GlitchSettings(), 2, 250 * MS)
        ys = _noisy(seed=2)
        out = []
        for i, (x, y) in enumerate(zip(xs, ys, strict=True)):
            out += g.push(i * 100 * MS, (x, y))
        out += g.drain()
        assert g.rejected == [1, 0]
        assert [o[1][1] for o in out] == ys


def test_two_sample_glitch_rejected_three_samples_are_a_new_level():
    xs = _noisy()
    xs[100:102] = [31.0, 31.0]
    xs[300:303] = [31.0, 31.0, 31.0]
    xs[303:] = [v + 1.0 for v in xs[303:]]          # ... a step that holds
    vals, rej, _g = _gate_run(xs)
    assert [i for i, r in enumerate(rej) if r] == [100, 101]
    assert vals[300:] == xs[300:]


@pytest.mark.parametrize("shape", ["step", "ramp", "kink", "saturation"])
def test_steps_and_ramps_pass_unchanged(shape):
    xs = _noisy()
    if shape == "step":
        xs = xs[:200] + [v + 5.0 for v in xs[200:]]
    elif shape == "ramp":
        xs = [v + 0.4 * i for i, v in enumerate(xs)]       # wheel at the torque limit
    elif shape == "kink":
        xs = [v + (0.4 * (i - 200) if i > 200 else 0.0) for i, v in enumerate(xs)]
    else:
        xs = xs[:250] + [0.02] * 150
    vals, rej, gate = _gate_run(xs)
    assert vals == xs and not any(rej) and gate.rejected == [0]


def test_a_command_spike_that_returns_is_a_glitch_a_new_level_that_holds_is_not():
    cmd = [0.0] * 100 + [0.2] * 100 + [0.2] * 50 + [0.99] + [0.2] * 49
    vals, rej, _g = _gate_run(cmd)
    assert [i for i, r in enumerate(rej) if r] == [250]
    assert vals[:250] == cmd[:250] and vals[250] == 0.2


def test_the_gate_switched_off_passes_everything():
    xs = _noisy()
    xs[200] = 699.0
    _vals, rej, gate = _gate_run(xs, GlitchSettings.off())
    assert not any(rej) and gate.rejected == [0]
    st = np.arange(len(xs)) * 100 * MS
    v, r, _g = gate_arrays(GlitchSettings.off(), st, np.array(xs)[:, None], bound_ns=250 * MS)
    assert not r.any() and v[200, 0] == 699.0


def test_gate_arrays_equals_the_stream_gate():
    rng = np.random.default_rng(3)
    v = 30.0 + 0.002 * rng.standard_normal((600, 3))
    v[100, 0] = 699.0
    v[300:, 1] += 2.0
    v[400, 2] = np.nan
    v[401, 2] = 25.0
    st = np.arange(600, dtype=np.int64) * 100 * MS
    out, rej, gate = gate_arrays(GlitchSettings(), st, v, bound_ns=250 * MS)
    g = StreamGate(GlitchSettings(), 3, 250 * MS)
    seq = []
    for i in range(600):
        seq += g.push(int(st[i]), tuple(v[i].tolist()))
    seq += g.drain()
    np.testing.assert_array_equal(out, np.array([s[1] for s in seq]))
    assert rej[100, 0] and rej[401, 2] and rej.sum() == 2 and gate.rejected == g.rejected


@pytest.mark.parametrize("field,value,match", [
    ("k", 0.5, "k must be a finite number >= 1"),
    ("half_window", 0, r"half_window must be an integer in 1\.\.16"),
    ("alarm_count", 400, "alarm_count must be at most alarm_window"),
    ("enabled", "yes", "enabled must be true or false"),
])
def test_bad_settings_are_refused(field, value, match):
    with pytest.raises(ConfigError, match=match):
        GlitchSettings(**{field: value})


def test_fdi_config_refuses_a_glitch_setting_of_the_wrong_type():
    with pytest.raises(ConfigError, match="glitch must be GlitchSettings"):
        FdiConfig.default(glitch={"k": 3})


# -- the red team's glitches on a nominal recording ------------------------------------------

@pytest.fixture(scope="module")
def nominal():
    sc = scenario_from_dict({"duration": DURATION, "seed": 5, "faults": []})
    res = simulate(load_sim_config(), sc, truth=False)
    return {s: (d.stamps_ns, d.values.copy()) for s, d in res.streams.items()}


@pytest.fixture(scope="module")
def pipe():
    return build_pipeline(FdiConfig.default())


def _with(streams, stream, channel, at, value):
    out = {k: (t, v.copy()) for k, (t, v) in streams.items()}
    for i in np.atleast_1d(at):
        out[stream][1][int(i), channel] = value
    return out


def _summary(outs, pipe):
    return summarize(outs, residual_ids=pipe.residual_ids, start_s=0.0, end_s=DURATION)


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.stamp_s == y.stamp_s and x.states == y.states and x.fired == y.fired
        assert x.candidates == y.candidates and x.diagnoses == y.diagnoses
        assert dict(x.monitors) == dict(y.monitors)
        np.testing.assert_allclose(x.residuals, y.residuals, rtol=1e-6, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("stream,channel,value,signal", [
    ("wheels", 0, 699.0, "varpi1"),          # range +-700 rad/s: isolated f_w1.sensor before
    ("torque_cmd", 0, 0.99, "ux"),           # range +-1 N*m: isolated f_w1 before
])
def test_one_in_range_glitch_gives_no_alarm_and_no_diagnosis(nominal, pipe, stream, channel,
                                                             value, signal):
    streams = _with(nominal, stream, channel, 1000, value)
    core = FdiCore(FdiConfig.default())
    outs = run_streaming(core, interleave(streams))
    s = _summary(outs, pipe)
    assert s["fired"] == [] and s["monitor_alarms"] == [] and s["diagnoses"] == []
    assert core.stats["glitches"] == 1 and core.glitches[stream][signal] == 1
    assert core.stream_gaps[stream]["glitches"] == 1
    assert core.stream_gaps[stream][f"glitches[{signal}]"] == 1
    glitches = {}
    _same(outs, run_batch(pipe, streams, glitches=glitches))
    assert glitches[stream][signal] == 1


def test_without_the_gate_the_glitch_still_isolates_a_unit(nominal, pipe):
    """What the red team saw (the gate switched off)."""
    streams = _with(nominal, "wheels", 0, 1000, 699.0)
    off = build_pipeline(FdiConfig.default(glitch=GlitchSettings.off()))
    s = _summary(run_batch(off, streams), off)
    assert s["fired"] and s["diagnoses"]


@pytest.mark.slow
def test_a_repeated_glitch_is_a_noise_high_alarm_naming_the_unit(nominal, pipe):
    streams = _with(nominal, "uv_sensor", 1, range(800, 1400, 40), 0.3)
    core = FdiCore(FdiConfig.default())
    outs = run_streaming(core, interleave(streams))
    s = _summary(outs, pipe)
    alarms = [a for a in s["monitor_alarms"] if a["signal"] == "theta_u"]
    assert alarms and alarms[0]["verdict"] == "NOISE_HIGH"
    assert alarms[0]["time"] == pytest.approx(88.0, abs=0.11)      # the third glitch
    assert s["diagnoses"][0]["faults"] == ["f_theta"]
    assert "monitor:theta_u:NOISE_HIGH" in s["diagnoses"][0]["support"]["f_theta"]
    assert core.glitches["uv_sensor"]["theta_u"] == 15
    _same(outs, run_batch(pipe, streams))


def test_a_repeated_command_glitch_is_an_alarm_but_names_no_unit(nominal, pipe):
    # two glitches (below alarm_count): rejected and replaced, nothing fires
    two = _summary(run_batch(pipe, _with(nominal, "torque_cmd", 1, range(800, 840, 20), 0.5)),
                   pipe)
    assert two["fired"] == [] and two["diagnoses"] == [] and two["monitor_alarms"] == []
    # ten: NOISE_HIGH on the command channel (no unit: it opens no diagnosis of its own);
    # from the alarm_count-th rejection on the values are passed as they are (repeated
    # glitches are never a silent mask), so the wheel relation may see them
    streams = _with(nominal, "torque_cmd", 1, range(800, 1000, 20), 0.5)
    s = _summary(run_batch(pipe, streams), pipe)
    assert [(a["signal"], a["verdict"]) for a in s["monitor_alarms"]][:1] == \
        [("uy", "NOISE_HIGH")]
    assert all("monitor:uy" not in ids for d in s["diagnoses"] for ids in d["support"].values())


@pytest.mark.slow
@pytest.mark.parametrize("fault", [
    {"target": "gyro1", "type": "saturation", "start": 150.0, "magnitude": 0.02},
    {"target": "uv_x", "type": "stuck", "start": 150.0},
    {"target": "wheel1", "type": "bias", "start": 150.0, "magnitude": 5.0},
])
def test_step_faults_keep_their_detection_and_isolation(pipe, fault):
    sc = scenario_from_dict({"duration": 220.0, "seed": 6, "faults": [fault]})
    res = simulate(load_sim_config(), sc, truth=False)
    streams = {s: (d.stamps_ns, d.values) for s, d in res.streams.items()}
    off = build_pipeline(FdiConfig.default(glitch=GlitchSettings.off()))
    on_out = run_batch(pipe, streams)
    off_out = run_batch(off, streams)
    a = summarize(on_out, residual_ids=pipe.residual_ids, start_s=0.0, end_s=220.0,
                  fault_onset_s=150.0)
    b = summarize(off_out, residual_ids=pipe.residual_ids, start_s=0.0, end_s=220.0,
                  fault_onset_s=150.0)
    assert a["detection_delay"] is not None and a["detection_delay"] == b["detection_delay"]
    assert a["candidates"] == b["candidates"] and a["diagnoses"] == b["diagnoses"]
    if fault["type"] == "saturation":
        _same(run_streaming(FdiConfig.default(), interleave(streams)), on_out)


def test_replay_summary_and_diagnostics_show_the_glitches(nominal):
    from spacecraft_fdi.ros.outputs import OutputBuilder

    streams = _with(nominal, "wheels", 0, 1000, 699.0)
    table = {s: ("varpi1", "varpi2", "varpi3") if s == "wheels" else () for s in streams}
    data = BagSamples(samples=interleave(streams), table={
        "gyro": ("g1", "g2", "g3"), "uv_sensor": ("phi_u", "theta_u"),
        "wheels": table["wheels"], "torque_cmd": ("ux", "uy", "uz")})
    cfg = FdiConfig.default()
    r = replay_samples(data, config=cfg)
    assert r.summary["glitches"]["wheels"] == {"samples": 1, "channels": {
        "varpi1": 1, "varpi2": 0, "varpi3": 0}}
    assert r.summary["stats"]["glitches"] == 1
    rb = replay_samples(data, config=cfg, engine="batch", keep_outputs=False)
    assert rb.summary["glitches"] == r.summary["glitches"]
    core = r.core
    assert core is not None
    builder = OutputBuilder(core.residual_ids, dict(core.signature), interface=core.interface)
    builder.stream_counters = lambda: core.stream_gaps
    msg = builder.diagnostics_msg(r.outputs[-1])
    wh = next(s for s in msg.status if s.name.endswith("streams/wheels"))
    kv = {k.key: k.value for k in wh.values}
    assert kv["glitches"] == "1" and kv["glitches[varpi1]"] == "1"


def test_a_segment_restart_resets_the_gate_and_keeps_the_counts(nominal):
    core = FdiCore(dataclasses.replace(FdiConfig.default()))
    streams = _with(nominal, "wheels", 0, 500, 699.0)
    for s in interleave(streams):
        core.ingest(*s)
    core.flush()
    assert core.stats["glitches"] == 1
    core._new_segment()
    assert core.glitches["wheels"]["varpi1"] == 1
