# SPDX-License-Identifier: Apache-2.0
"""Hardening of the core (issue 16, findings 1, 3, 4): stamps that jump, absurd values, and
non-finite values must not hang the core, grow its memory, poison the filters or raise false
alarms; the batch engine does the same as the streaming one on each."""

from __future__ import annotations

import numpy as np
import pytest

from spacecraft_fdi.fdi import FdiConfig, FdiCore
from spacecraft_fdi.fdi.batch import interleave, run_batch, run_streaming
from spacecraft_fdi.fdi.pipeline import build_pipeline
from spacecraft_fdi.fdi.replay import summarize
from spacecraft_fdi.fdi.timeguard import StampGuard
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate

NS = 1_000_000_000


@pytest.fixture(scope="module")
def cfg():
    return FdiConfig.default()


@pytest.fixture(scope="module")
def pipe(cfg):
    return build_pipeline(cfg)


_SIMULATED: dict[str, dict] = {}


def _streams(faults=(), *, duration=300.0, seed=11):
    """A fresh copy (the tests edit it) of the run, simulated once per module and scenario."""
    key = repr((faults, duration, seed))
    if key not in _SIMULATED:
        sc = scenario_from_dict({"duration": duration, "seed": seed, "faults": list(faults)})
        _SIMULATED[key] = simulate(load_sim_config(), sc, truth=False).streams
    return {s: (d.stamps_ns.copy(), d.values.copy()) for s, d in _SIMULATED[key].items()}


def _stream(cfg, streams):
    """The streaming engine's outputs (``run_streaming``) and its counters before the flush,
    from one core: the same numbers as a second core fed the same samples, at half the cost."""
    core = FdiCore(cfg)
    outs = []
    for s in interleave(streams):
        outs += core.ingest(*s)
    stats = dict(core.stats)
    outs += core.flush()
    return outs, stats


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.stamp_s == y.stamp_s and x.states == y.states and x.fired == y.fired
        assert x.candidates == y.candidates and dict(x.stream_status) == dict(y.stream_status)


@pytest.mark.slow
def test_one_stamp_far_ahead_is_quarantined_not_ticked_through(cfg, pipe):
    streams = _streams()
    st, _v = streams["gyro"]
    st[1000] += 100_000 * NS                      # one gyro message 1e5 s ahead
    core = FdiCore(cfg)
    worst = 0
    outs = []
    for s in interleave(streams):
        got = core.ingest(*s)
        worst = max(worst, len(got))
        outs += got
    outs += core.flush()
    # was: a million ticks, 1 GB, deaf to SIGINT; counted, not timed (no dependence on load):
    # no more ticks than the 300 s run holds plus the jump bound's worth
    assert len(outs) <= (300.0 + cfg.max_time_jump_s) * cfg.eval_rate_hz + 2
    assert worst <= cfg.max_time_jump_s * cfg.eval_rate_hz + 2
    assert core.stats["time_jump"] == 1 and core.stats["segments"] == 0
    assert max(o.stamp_s for o in outs) < 400.0
    assert not any(o.fired for o in outs)
    _same(outs, run_batch(pipe, streams))


def test_a_zero_stamp_among_epoch_stamps_returns_and_is_counted(cfg):
    streams = _streams(duration=120.0)
    epoch = 1_765_000_000 * NS
    for name in ("gyro", "uv_sensor", "wheels"):
        st, v = streams[name]
        streams[name] = (st + epoch, v)
    core = FdiCore(cfg)
    outs = []
    for s in interleave(streams):       # torque_cmd stamped from 0 (unset clock)
        outs += core.ingest(*s)
    outs += core.flush()
    assert core.stats["time_jump"] > 0
    assert outs and all(o.stream_status["torque_cmd"] == "STALE" for o in outs[-10:])
    assert not any(o.fired for o in outs)


@pytest.mark.slow
def test_a_two_day_jump_of_every_stream_starts_a_new_segment(cfg, pipe):
    streams = _streams(duration=400.0)
    for _name, (st, _v) in streams.items():
        st[st >= 200 * NS] += 2 * 86400 * NS
    outs, stats = _stream(cfg, streams)
    assert stats["segments"] == 1
    assert len(outs) < 4100                        # not a tick per period across two days
    after = [o for o in outs if o.stamp_s > 2 * 86400]
    assert after and after[0].states[0] == "INVALID"      # re-warm-up like at start
    assert after[-1].states == ("OK",) * len(after[-1].states)
    assert not any(o.fired for o in outs)
    _same(outs, run_batch(pipe, streams))


@pytest.mark.slow
def test_a_restarted_clock_jumping_back_starts_a_new_segment(cfg, pipe):
    streams = _streams(duration=400.0)
    for _name, (st, _v) in streams.items():
        st[st >= 200 * NS] -= 190 * NS
    outs = run_streaming(cfg, interleave(streams))
    assert not any(o.fired for o in outs)
    stamps = [o.stamp_s for o in outs]
    assert stamps[-1] == pytest.approx(209.9, abs=0.11)
    _same(outs, run_batch(pipe, streams))


@pytest.mark.slow
@pytest.mark.parametrize("stream,col,value", [("torque_cmd", 0, 1e308), ("gyro", 1, 1e200),
                                              ("wheels", 2, -1e300)])
def test_one_absurd_finite_sample_does_not_poison_the_filters(cfg, pipe, stream, col, value):
    streams = _streams([{"target": "wheel1", "type": "friction", "start": 300.0,
                         "magnitude": 0.002}], duration=420.0)
    _st, v = streams[stream]
    v[1000, col] = value
    outs, stats = _stream(cfg, streams)
    before = [o for o in outs if o.stamp_s < 300.0]
    assert not any(o.fired for o in before)
    s = summarize(outs, residual_ids=pipe.residual_ids, start_s=0.0, end_s=420.0)
    assert s["candidates"] == [["f_w1"]] and not s["unexplained"]
    assert stats["implausible"] == 1
    _same(outs, run_batch(pipe, streams))


@pytest.mark.slow
def test_nan_for_10_s_then_values_back_is_masked_like_a_dropout(cfg, pipe):
    streams = _streams(duration=400.0)
    st, v = streams["wheels"]
    bad = (st >= 150 * NS) & (st < 160 * NS)
    v[bad, 0] = np.nan
    outs = run_streaming(cfg, interleave(streams))
    assert not any(o.fired for o in outs), [o.stamp_s for o in outs if o.fired][:3]
    at = {round(o.stamp_s, 1): o for o in outs}
    arr1 = 0
    assert at[155.0].states[arr1] == "INVALID"
    assert at[165.0].states[arr1] == "INVALID"    # re-warm-up after the values return
    assert at[200.0].states[arr1] == "OK"
    _same(outs, run_batch(pipe, streams))


def test_stamp_guard_votes_only_clusters():
    g = StampGuard(("a", "b", "c"), jump_ns=10)
    for s, t in (("a", 0), ("b", 1), ("c", 2)):
        assert g.accept(s, t)[0] == "accept"
    assert g.accept("a", 10_000)[0] == "quarantine"     # bogus clock on a
    assert g.accept("b", 500)[0] == "quarantine"        # b and c jump together, far from a
    verdict, released = g.accept("c", 501)
    assert verdict == "segment" and [r[0] for r in released] == ["b", "c"]
    assert g.counts["time_jump"] == 3 and g.counts["segments"] == 1


def test_stream_gaps_are_counted_and_shown_in_the_stream_diagnostics(cfg):
    from spacecraft_fdi.ros.outputs import OutputBuilder

    streams = _streams(duration=120.0)
    st, v = streams["uv_sensor"]
    keep = ~((st >= 50 * NS) & (st < 53 * NS))           # a 3 s hole: 30 samples
    streams["uv_sensor"] = (st[keep], v[keep])
    core = FdiCore(cfg)
    outs = []
    for s in interleave(streams):
        outs += core.ingest(*s)
    gaps = core.stream_gaps
    assert gaps["uv_sensor"]["gaps"] == 1 and gaps["uv_sensor"]["missing_samples"] == 30
    assert gaps["gyro"]["gaps"] == 0 and gaps["gyro"]["period_s"] == pytest.approx(0.1)
    builder = OutputBuilder(core.residual_ids, dict(core.signature), interface=core.interface)
    builder.stream_counters = lambda: core.stream_gaps
    msg = builder.diagnostics_msg(outs[-1])
    uv = next(s for s in msg.status if s.name.endswith("streams/uv_sensor"))
    kv = {k.key: k.value for k in uv.values}
    assert kv["gaps"] == "1" and kv["missing_samples"] == "30"


@pytest.mark.slow
@pytest.mark.parametrize("outage_s", [10.5, 30.0])
def test_one_stream_silent_longer_than_the_jump_bound_comes_back(cfg, pipe, outage_s):
    """A real outage of one stream (not a bad stamp): its first sample afterwards is within
    the others' clock, so it is accepted and the stream recovers, in both engines."""
    streams = _streams(duration=200.0)
    st, v = streams["gyro"]
    keep = ~((st >= 60 * NS) & (st < round((60 + outage_s) * NS)))
    streams["gyro"] = (st[keep], v[keep])
    outs, stats = _stream(cfg, streams)
    assert stats["time_jump"] == 0
    assert outs[-1].stream_status["gyro"] == "OK"
    _same(outs, run_batch(pipe, streams))


def test_batch_runs_with_a_monitored_stream_missing(cfg, pipe):
    streams = _streams(duration=60.0)
    del streams["uv_sensor"]
    bat = run_batch(pipe, streams)
    _same(run_streaming(cfg, interleave(streams)), bat)
    assert bat and bat[-1].stream_status["uv_sensor"] == "STALE"


def test_numpy_stamps_are_accepted(cfg):
    core = FdiCore(cfg)
    core.ingest("gyro", np.float64(1.0), (0.0, 0.0, 0.0))
    core.ingest("gyro", np.int64(2), (0.0, 0.0, 0.0))
    assert core.stats["samples"] == 2 and core.stats["bad_stamp"] == 0
