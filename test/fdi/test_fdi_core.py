# SPDX-License-Identifier: Apache-2.0
"""FdiCore: stream alignment, interleaving independence, NaN/out-of-order/stale policy,
streaming == batch."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.fdi import FdiConfig, FdiCore
from spacecraft_fdi.fdi.batch import interleave, run_batch, run_streaming
from spacecraft_fdi.fdi.pipeline import resolve_arrs
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate


@pytest.fixture(scope="module")
def paper_config():
    return FdiConfig.default(arrs=resolve_arrs("paper"))


@pytest.fixture(scope="module")
def short_case5():
    """300 s with wheel 1 friction from 150 s (the case-5 fault, earlier)."""
    sc = scenario_from_dict({"duration": 300.0, "seed": 5, "faults": [
        {"target": "wheel1", "type": "friction", "start": 150.0, "magnitude": 0.005}]})
    res = simulate(load_sim_config(), sc, truth=False)
    return {s: (d.stamps_ns, d.values) for s, d in res.streams.items()}


@pytest.fixture(scope="module")
def reference(paper_config, short_case5):
    """The streaming engine's outputs on ``short_case5``, once for the module."""
    return run_streaming(paper_config, interleave(short_case5))


def _key(outs):
    return [(o.stamp_s, o.residuals, o.states, o.fired, o.candidates, dict(o.stream_status))
            for o in outs]


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.stamp_s == y.stamp_s
        assert x.states == y.states and x.fired == y.fired and x.candidates == y.candidates
        assert dict(x.stream_status) == dict(y.stream_status)
        for u, v in zip(x.residuals, y.residuals, strict=True):
            assert (math.isnan(u) and math.isnan(v)) or u == v


@pytest.mark.slow
def test_interleaving_does_not_matter(paper_config, short_case5, reference):
    samples = interleave(short_case5)
    ref = reference
    assert ref and ref[-1].fired == ("ARR1",)
    rng = np.random.default_rng(7)
    for _ in range(2):
        # random arrival delays below max_staleness, per-stream order kept
        delay = rng.uniform(0.0, 0.4, len(samples))
        arrival = [(s[1] + d, i) for i, (s, d) in enumerate(zip(samples, delay, strict=True))]
        order = [i for _a, i in sorted(arrival)]
        per_stream_last: dict[str, float] = {}
        shuffled = []
        for i in order:
            shuffled.append(samples[i])
        # sorting by arrival may swap two samples of one stream: restore per-stream order
        by_stream: dict[str, list] = {}
        for s in samples:
            by_stream.setdefault(s[0], []).append(s)
        pos = dict.fromkeys(by_stream, 0)
        fixed = []
        for s in shuffled:
            fixed.append(by_stream[s[0]][pos[s[0]]])
            pos[s[0]] += 1
            per_stream_last[s[0]] = s[1]
        assert fixed != samples
        _same(run_streaming(paper_config, fixed), ref)


def test_streaming_equals_batch(paper_config, short_case5, reference):
    ref = reference
    bat = run_batch(paper_config, short_case5)
    assert len(ref) == len(bat)
    assert [o.states for o in ref] == [o.states for o in bat]
    assert [o.candidates for o in ref] == [o.candidates for o in bat]
    a = np.array([o.residuals for o in ref])
    b = np.array([o.residuals for o in bat])
    scale = np.nanmax(np.abs(a), axis=0)
    assert np.all(np.nanmax(np.abs(a - b), axis=0) <= 1e-9 * scale)


@pytest.mark.slow
def test_nan_marks_invalid_and_does_not_poison(paper_config, short_case5):
    samples = interleave(short_case5)
    bad = list(samples)
    hits = [i for i, s in enumerate(samples) if s[0] == "gyro" and 100.0 <= s[1] < 100.25]
    for i in hits:
        st, stamp, vals = bad[i]
        bad[i] = (st, stamp, (float("nan"), vals[1], vals[2]))
    core = FdiCore(paper_config)
    outs = run_streaming(core, bad)
    assert core.stats["nan_samples"] == len(hits) == 3
    by_t = {round(o.stamp_s, 3): o for o in outs}
    ids = core.residual_ids
    o = by_t[100.1]
    uses_g1 = [i for i, r in enumerate(ids) if "g1" in core.residual_signals[r]]
    assert o.stream_status["gyro"] == "INVALID"
    for i in range(len(ids)):
        if i in uses_g1:
            assert o.states[i] == "INVALID" and math.isnan(o.residuals[i])
        else:
            assert o.states[i] != "INVALID" and math.isfinite(o.residuals[i])
    # afterwards every residual is finite again, and the run equals one where the bad sample
    # was replaced by the held (last good) value: hold-last-good is the documented policy
    held = list(samples)
    prev = samples[hits[0] - 4] if samples[hits[0] - 4][0] == "gyro" else None
    last_good = next(s for s in reversed(samples[:hits[0]]) if s[0] == "gyro")
    for i in hits:
        st, stamp, vals = held[i]
        held[i] = (st, stamp, (last_good[2][0], vals[1], vals[2]))
    ref = run_streaming(paper_config, held)
    del prev
    late = [o for o in outs if o.stamp_s > 101.0]
    assert all(all(math.isfinite(v) for v in o.residuals) for o in late)
    ref_late = [o for o in ref if o.stamp_s > 101.0]
    for x, y in zip(late, ref_late, strict=True):
        assert x.residuals == y.residuals


def test_out_of_order_and_duplicates_are_ignored_and_counted(paper_config):
    core = FdiCore(paper_config)
    core.ingest("gyro", 1.0, (0.0, 0.0, 0.0))
    core.ingest("gyro", 1.0, (9.0, 9.0, 9.0))
    core.ingest("gyro", 0.5, (9.0, 9.0, 9.0))
    core.ingest("nonsense", 1.0, (0.0,))
    core.ingest("gyro", 1.1, (0.0, 0.0))
    st = core.stats
    assert (st["duplicate"], st["out_of_order"], st["unknown_stream"], st["bad_width"]) == (
        1, 1, 1, 1)
    assert st["samples"] == 1


def test_a_silent_stream_goes_stale_and_recovers(paper_config, short_case5):
    samples = [s for s in interleave(short_case5)
               if not (s[0] == "uv_sensor" and 120.0 <= s[1] < 130.0)]
    outs = run_streaming(paper_config, samples)
    by_t = {round(o.stamp_s, 3): o for o in outs}
    core = FdiCore(paper_config)
    ids = core.residual_ids
    i7 = ids.index("ARR7")
    assert by_t[125.0].stream_status["uv_sensor"] == "STALE"
    assert by_t[125.0].states[i7] == "STALE" and math.isnan(by_t[125.0].residuals[i7])
    assert by_t[125.0].states[ids.index("ARR1")] == "OK"
    assert by_t[119.9].stream_status["uv_sensor"] == "OK"
    assert by_t[140.0].stream_status["uv_sensor"] == "OK"


def test_stale_check_when_every_input_stops(paper_config, short_case5):
    core = FdiCore(paper_config)
    for s in interleave(short_case5):
        if s[1] > 50.0:
            break
        core.ingest(*s)
    outs = core.stale_check(60.0)
    assert outs and outs[-1].stamp_s == pytest.approx(59.5)
    assert set(outs[-1].stream_status.values()) == {"STALE"}
    assert set(outs[-1].states) == {"STALE"}
    assert outs[-1].component_status["gyro1"] == "STALE"


def test_config_is_validated():
    with pytest.raises(ConfigError, match="eval_rate_hz must be"):
        FdiConfig.default(eval_rate_hz=0.0)
    with pytest.raises(ConfigError, match="persistence_on must be"):
        FdiConfig.default(persistence_on=0)


def test_thresholds_from_another_rate_are_refused():
    with pytest.raises(ConfigError, match=r"calibrated at eval_rate_hz=10\.0"):
        FdiCore(FdiConfig.default(arrs=resolve_arrs("paper"), eval_rate_hz=20.0))


def test_api_surface(paper_config):
    core = FdiCore(paper_config)
    assert core.residual_ids == tuple(f"ARR{i}" for i in range(1, 9))
    assert core.signature["ARR7"] == ("f1", "f3", "f_phi")
    assert set(core.faults) == {"f1", "f2", "f3", "f_phi", "f_theta", "f_w1", "f_w2", "f_w3",
                                # tachometer hypotheses (docs/detection.md)
                                "f_w1.sensor", "f_w2.sensor", "f_w3.sensor"}
    assert core.ingest("gyro", 0.0, (0.0, 0.0, 0.0)) == []


@pytest.mark.slow
def test_native_and_python_kernels_give_the_same_outputs(paper_config, short_case5,
                                                         monkeypatch):
    # the channel monitors and the SVF tick run in C when built (the node and the replay
    # alike); without the extensions the Python twins give every output bit for bit,
    # including through NaN samples, a dropout and a frozen channel
    streams = {s: (t.copy(), v.copy()) for s, (t, v) in short_case5.items()}
    t, v = streams["gyro"]
    v[500:505, 1] = np.nan
    v[2200:, 0] = v[2199, 0]                             # gyro 1 frozen from 220 s
    keep = np.ones(len(t), dtype=bool)
    keep[1000:1030] = False                              # a 3 s gyro dropout
    streams["gyro"] = (t[keep], v[keep])
    samples = interleave(streams)
    native = run_streaming(paper_config, samples)
    core = FdiCore(dataclasses.replace(paper_config, native="python"))   # the one switch
    assert core._runner.engine == "python"
    assert core._detector.persistence._k is None
    python = run_streaming(core, samples)
    assert len(native) == len(python) > 2000
    for a, b in zip(native, python, strict=True):
        assert repr(a) == repr(b)                        # every field, NaN included
    assert any(o.monitors for o in python) and any(o.fired for o in python)


def test_run_streaming_can_leave_the_outputs_to_its_callback(paper_config, short_case5,
                                                             reference):
    seen = []
    samples = interleave(short_case5)
    assert run_streaming(paper_config, samples, seen.append, keep=False) == []
    _same(seen, reference)


def test_make_output_is_the_dataclass_built_in_one_step():
    import dataclasses

    from spacecraft_fdi.contract import FdiOutput, make_output

    names = [f.name for f in dataclasses.fields(FdiOutput)]
    values = {n: (i,) for i, n in enumerate(names)}
    made = make_output(**values)
    assert made == FdiOutput(**values) and repr(made) == repr(FdiOutput(**values))
    with pytest.raises(dataclasses.FrozenInstanceError):
        made.stamp_s = 1.0  # type: ignore[misc]
    del values["estimates"]
    with pytest.raises(TypeError, match=r"missing fields \['estimates'\], unknown fields \[\]"):
        make_output(**values)
    with pytest.raises(TypeError, match=r"unknown fields \['x'\]"):
        make_output(**values, estimates=(), x=1)
