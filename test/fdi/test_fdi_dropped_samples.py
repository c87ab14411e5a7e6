# SPDX-License-Identifier: Apache-2.0
"""FdiCore and the batch engine with dropped samples (the best-effort DDS case): interpolation
across short gaps, INVALID then STALE when a stream stops, identical numbers in both engines,
no false alarm, faults still detected and isolated (``docs/residuals.md`` §3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spacecraft_fdi.fdi import FdiConfig, FdiCore
from spacecraft_fdi.fdi.aligner import sample_periods
from spacecraft_fdi.fdi.batch import interleave, run_batch, run_streaming
from spacecraft_fdi.fdi.core import INTERPOLATE, MISSING, STALE, USE, sample_mode
from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs
from spacecraft_fdi.fdi.replay import summarize
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate

P = 100_000_000  # the simulator's 10 Hz sample period (ns)


@pytest.fixture(scope="module")
def paper_config():
    return FdiConfig.default(arrs=resolve_arrs("paper"))


@pytest.fixture(scope="module")
def paper_pipeline(paper_config):
    return build_pipeline(paper_config)


@pytest.fixture(scope="module")
def nominal():
    """600 s nominal run (all streams 10 Hz on the tick grid)."""
    res = simulate(load_sim_config(), scenario_from_dict({"duration": 600.0, "seed": 21}),
                   truth=False)
    return {s: (d.stamps_ns, d.values) for s, d in res.streams.items()}


@pytest.fixture(scope="module")
def nominal_streamed(paper_config, nominal):
    """The streaming engine on the undropped run, once for the module: ``(core, outputs)``."""
    core = FdiCore(paper_config)
    return core, run_streaming(core, interleave(nominal))


def _drop_random(streams, fraction, seed):
    rng = np.random.default_rng(seed)
    out = {}
    for s, (st, v) in streams.items():
        keep = rng.random(st.size) >= fraction
        keep[:2] = True
        out[s] = (st[keep], v[keep])
    return out


def _drop_window(streams, names, start_s, end_s):
    out = dict(streams)
    for s in names:
        st, v = streams[s]
        keep = (st < round(start_s * 1e9)) | (st >= round(end_s * 1e9))
        out[s] = (st[keep], v[keep])
    return out


def _same(a, b):
    """Streaming == batch: same ticks, states, isolation, statuses, NaN masks, and residuals
    equal up to the filter implementations' rounding (lfilter vs one-step recursion)."""
    assert len(a) == len(b)
    assert [o.stamp_s for o in a] == [o.stamp_s for o in b]
    assert [o.states for o in a] == [o.states for o in b]
    assert [o.candidates for o in a] == [o.candidates for o in b]
    assert [dict(o.stream_status) for o in a] == [dict(o.stream_status) for o in b]
    ra = np.array([o.residuals for o in a])
    rb = np.array([o.residuals for o in b])
    assert np.array_equal(np.isnan(ra), np.isnan(rb))
    scale = np.nanmax(np.abs(ra), axis=0)
    tol = 1e-9 * scale + 1e-6 * np.array(a[0].thresholds)  # rounding drift over 2000 s runs
    assert np.all(np.nanmax(np.abs(ra - rb), axis=0) <= tol)


def _ever(outs, state):
    """Whether any residual was ever in ``state``."""
    return any(state in o.states for o in outs)


def test_sample_mode_policy():
    stale = 5 * P
    assert sample_mode(0, P, P, stale) == USE                  # sample at the tick
    assert sample_mode(P // 20, 2 * P, P, stale) == USE        # within P/10 of the tick
    assert sample_mode(P, P + P // 10, P, stale) == USE        # phase offset, normal interval
    assert sample_mode(P, 2 * P, P, stale) == INTERPOLATE      # the tick's sample was dropped
    assert sample_mode(P, None, P, stale) == USE               # nothing later yet, one period
    assert sample_mode(2 * P, None, P, stale) == MISSING       # stopped: no held value
    assert sample_mode(stale, None, P, stale) == MISSING
    assert sample_mode(stale + 1, None, P, stale) == STALE
    assert sample_mode(2 * P, None, 3 * P, stale) == USE       # a slower stream: its own P


def test_sample_periods_are_robust_medians():
    st = np.array([0, 1, 2, 4, 5, 6, 7, 9, 10, 11, 12, 13], dtype=np.int64) * P
    per = sample_periods(st, 7)
    assert per[0] == 7                                          # default before 2 samples
    assert per[1] == P and per[3] == P                          # drops do not move the median
    assert set(per.tolist()[1:]) == {P}
    jitter = st + np.array([0, 3, -2, 5, 1, 0, -4, 2, 7, -1, 0, 3]) * 1_000_000
    per = sample_periods(jitter, 7)
    # the streaming core computes the same per sample
    core = FdiCore(FdiConfig.default(arrs=resolve_arrs("paper")[:1], thresholds=None))
    got = []
    for ns in jitter.tolist():
        core.ingest("gyro", ns / 1e9, (0.0, 0.0, 0.0))
        got.append(core._aligner._streams["gyro"].last_period)
    assert got[1:] == per.tolist()[1:] and got[0] == core._stale_ns


@pytest.mark.slow
def test_no_drop_means_no_interpolation(nominal_streamed):
    core, outs = nominal_streamed
    assert core.stats["interpolated"] == 0 and core.stats["missing"] == 0
    assert len(outs) == 6000 and not _ever(outs, "FAULT")


@pytest.mark.slow
def test_slow_and_phase_shifted_streams_without_drops_use_latest(paper_config, nominal):
    """Per-stream periods: a 5 Hz UV sensor and wheels stamped 37 ms late are not 'missing'."""
    data = dict(nominal)
    st, v = nominal["uv_sensor"]
    data["uv_sensor"] = (st[::2], v[::2])
    st, v = nominal["wheels"]
    data["wheels"] = (st + 37_000_000, v)
    core = FdiCore(paper_config)
    outs = run_streaming(core, interleave(data))
    assert core.stats["interpolated"] == 0 and core.stats["missing"] == 0
    _same(outs, run_batch(paper_config, data))


@pytest.mark.slow
def test_one_percent_random_drops_raise_no_alarm(paper_config, nominal):
    data = _drop_random(nominal, 0.01, seed=4)
    core = FdiCore(paper_config)
    outs = run_streaming(core, interleave(data))
    assert core.stats["samples"] < 24000 - 150
    assert core.stats["interpolated"] > 150 and core.stats["missing"] == 0
    assert not _ever(outs, "FAULT") and not _ever(outs, "PENDING")
    assert all(set(o.stream_status.values()) == {"OK"} for o in outs)
    _same(outs, run_batch(paper_config, data))
    # the bridged values stay close to the undropped run (a fraction of each threshold)
    ref = np.array([o.residuals for o in run_batch(paper_config, nominal)])
    got = np.array([o.residuals for o in outs])
    thr = np.array(outs[0].thresholds)
    warm = slice(600, None)
    assert np.all(np.max(np.abs(got[warm] - ref[warm]), axis=0) < 0.3 * thr)


def test_drops_do_not_depend_on_interleaving(paper_config, nominal):
    data = _drop_random(nominal, 0.01, seed=8)
    samples = [s for s in interleave(data) if s[1] < 200.0]
    ref = run_streaming(paper_config, samples)
    rng = np.random.default_rng(3)
    arrival = sorted((s[1] + d, i) for i, (s, d) in
                     enumerate(zip(samples, rng.uniform(0.0, 0.45, len(samples)), strict=True)))
    by_stream: dict[str, list] = {}
    for s in samples:
        by_stream.setdefault(s[0], []).append(s)
    pos = dict.fromkeys(by_stream, 0)
    fixed = []
    for _a, i in arrival:
        name = samples[i][0]
        fixed.append(by_stream[name][pos[name]])
        pos[name] += 1
    assert fixed != samples
    _same(run_streaming(paper_config, fixed), ref)


@pytest.mark.slow
@pytest.mark.parametrize("names", [("gyro",), ("gyro", "uv_sensor", "wheels", "torque_cmd")])
def test_a_short_burst_is_bridged(paper_config, nominal, names):
    data = _drop_window(nominal, names, 300.0, 300.3)   # 300.0, 300.1, 300.2 lost
    core = FdiCore(paper_config)
    outs = run_streaming(core, interleave(data))
    assert core.stats["interpolated"] == 3 * len(names) and core.stats["missing"] == 0
    assert not _ever(outs, "FAULT")
    assert all(set(o.stream_status.values()) == {"OK"} for o in outs)
    _same(outs, run_batch(paper_config, data))
    by_t = {round(o.stamp_s, 3): o for o in outs}
    assert all(math.isfinite(x) for t in (300.0, 300.1, 300.2) for x in by_t[t].residuals)


@pytest.mark.slow
def test_a_stream_that_stops_is_invalid_then_stale_never_fault(paper_config, nominal):
    data = _drop_window(nominal, ("uv_sensor",), 400.0, 1e9)   # last UV sample at 399.9 s
    core = FdiCore(paper_config)
    outs = run_streaming(core, interleave(data))
    _same(outs, run_batch(paper_config, data))
    by_t = {round(o.stamp_s, 3): o for o in outs}
    uses_uv = [k for k, r in enumerate(core.residual_ids)
               if {"phi_u", "theta_u"} & set(core.residual_signals[r])]
    assert uses_uv
    assert by_t[400.0].stream_status["uv_sensor"] == "OK"       # one period of grace
    for t in (400.1, 400.2, 400.3, 400.4):
        o = by_t[t]
        assert o.stream_status["uv_sensor"] == "INVALID"
        assert all(o.states[k] == "INVALID" and math.isnan(o.residuals[k]) for k in uses_uv)
    assert by_t[400.5].stream_status["uv_sensor"] == "STALE"
    assert all(by_t[599.9].states[k] == "STALE" for k in uses_uv)
    assert core.stats["missing"] == 4
    assert not _ever(outs, "FAULT")
    # the others keep being evaluated
    others = [k for k in range(len(core.residual_ids)) if k not in uses_uv]
    assert all(by_t[500.0].states[k] == "OK" for k in others)


def test_stale_check_after_silence_gives_invalid_then_stale(paper_config, nominal):
    core = FdiCore(paper_config)
    outs = []
    samples = interleave(nominal)
    for s in samples:
        if s[1] > 100.0:
            break
        outs += core.ingest(*s)
    assert max(o.stamp_s for o in outs) == pytest.approx(100.0)
    assert core.stale_check(100.55) == []                  # grace: one period, nothing to say
    inv = core.stale_check(100.75)
    assert [round(o.stamp_s, 3) for o in inv] == [100.2]
    assert set(inv[0].stream_status.values()) == {"INVALID"}
    assert set(inv[0].states) == {"INVALID"}
    assert core.stale_check(100.78) == []                  # one status output per tick
    assert set(core.stale_check(101.0)[0].stream_status.values()) == {"INVALID"}
    later = core.stale_check(102.0)
    assert set(later[-1].stream_status.values()) == {"STALE"}
    assert not any(o.fired for o in inv + later)


@pytest.mark.slow
def test_stale_check_does_not_consume_ticks_real_data_can_fill(paper_config, nominal,
                                                              nominal_streamed):
    """A paused publisher whose stamps continue where they stopped: after the pause every
    tick comes out with its real data (hardening finding 5)."""
    samples = interleave(nominal)
    ref = {round(o.stamp_s, 3): o for o in nominal_streamed[1]}
    core = FdiCore(paper_config)
    outs = []
    paused = False
    for s in samples:
        if s[1] > 100.0 and not paused:
            paused = True
            for now in (101.0, 103.0, 106.0):              # the node's timer during the pause
                assert all(set(o.stream_status.values()) != {"OK"}
                           for o in core.stale_check(now))
        outs += core.ingest(*s)
    outs += core.flush()
    got = {round(o.stamp_s, 3): o for o in outs}
    assert set(got) == set(ref)
    for t in (100.1, 100.5, 105.0, 110.0):
        assert got[t].states == ref[t].states and got[t].residuals == ref[t].residuals


@pytest.mark.slow
def test_fault_with_drops_is_detected_and_isolated_as_without(paper_pipeline, simulated_case,
                                                             batch_summary):
    streams, onset = simulated_case("case3")
    # the undropped run's summary: the paper-case test's (test/conftest.py, once per session)
    a = batch_summary("paper", "case3")
    data = _drop_random(streams, 0.01, seed=5)
    dropped = run_batch(paper_pipeline, data)
    ids = paper_pipeline.residual_ids
    b = summarize(dropped, residual_ids=ids, start_s=0.0, end_s=dropped[-1].stamp_s,
                  fault_onset_s=onset)
    assert b["fired"] == a["fired"] == ["ARR4", "ARR5", "ARR6", "ARR7"]
    assert b["candidates"] == a["candidates"] == [["f1", "f3"]]
    assert onset <= b["first_alarm_time"] <= a["first_alarm_time"] + 1.0
    # the streaming engine agrees on the dropped recording
    _same(run_streaming(paper_pipeline.config, interleave(data)), dropped)


@pytest.mark.slow
def test_after_an_outage_residuals_rewarm_like_at_start(paper_config, nominal):
    """A 3 s outage of every stream (too long to bridge): INVALID/STALE during it, then the
    residuals stay INVALID for the filter warm-up time (the held-value transient is masked),
    then OK; nothing fires; both engines agree."""
    data = _drop_window(nominal, ("gyro", "uv_sensor", "wheels", "torque_cmd"), 300.0, 303.0)
    core = FdiCore(paper_config)
    outs = run_streaming(core, interleave(data))
    _same(outs, run_batch(paper_config, data))
    assert not _ever(outs, "FAULT")
    warmup = build_pipeline(paper_config).bank.warmup_ticks
    by_t = {round(o.stamp_s * 10): o for o in outs}
    assert set(by_t[3002].states) == {"INVALID"}                  # missing, not yet stale
    assert set(by_t[3010].states) == {"STALE"}
    assert set(by_t[3030].stream_status.values()) == {"OK"}       # data is back...
    assert set(by_t[3030 + warmup - 1].states) == {"INVALID"}     # ...filters re-warming
    assert set(by_t[3030 + warmup].states) == {"OK"}
