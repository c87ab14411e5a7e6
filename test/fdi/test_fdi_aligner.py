# SPDX-License-Identifier: Apache-2.0
"""``fdi/aligner.py``: the stream aligner alone on hand-built sequences (each rule of
docs/residuals.md section 3), and the streaming ``StreamAligner`` against the vectorised
batch twin (``tick_grid`` + ``align_arrays`` over the stamp guard's segments) on recordings:
the packaged probe's faulty run and the skewed-gyro example at mixed rates, damaged (drops,
bursts, NaN, a stopped stream, duplicates, a time jump), and over seeded random arrival
orders."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest

from spacecraft_fdi.contract import FdiConfig, StreamState
from spacecraft_fdi.errors import MessageError, UnknownNameError
from spacecraft_fdi.fdi.aligner import (
    INTERPOLATE,
    MISSING,
    STALE,
    USE,
    AlignedTick,
    StreamAligner,
    align_arrays,
    tick_grid,
)
from spacecraft_fdi.fdi.batch import guard_streams, interleave
from spacecraft_fdi.fdi.calibration import simulate_streams
from spacecraft_fdi.fdi.timeguard import StampGuard
from spacecraft_fdi.resources import config_path

P = 100_000_000                # 10 Hz, ns
STALE_NS = 5 * P               # max_staleness_s 0.5 s
JUMP_NS = 60 * 1_000_000_000   # max_time_jump_s 60 s
OK, INVALID, STALE_S = StreamState.OK, StreamState.INVALID, StreamState.STALE


def _aligner(streams=None, used=("a", "b"), *, period_ns=P, stale_ns=STALE_NS,
             jump_ns=JUMP_NS) -> StreamAligner:
    streams = streams or {"a": 1, "b": 1}
    return StreamAligner(streams, used, period_ns=period_ns, stale_ns=stale_ns,
                         guard=StampGuard(used, jump_ns=jump_ns))


def _feed(al: StreamAligner, samples) -> list[AlignedTick]:
    out: list[AlignedTick] = []
    for s, t, v in samples:
        out.extend(al.push(s, t, v))
    return out


def _both(n_a: int, n_b: int, start_b: int = 0):
    """Stream a at 0..n_a-1 periods, b from start_b, interleaved by stamp (a first)."""
    rows = [("a", k * P, (float(k),)) for k in range(n_a)]
    rows += [("b", k * P, (10.0 + k,)) for k in range(start_b, start_b + n_b)]
    return sorted(rows, key=lambda r: (r[1], r[0]))


# -- the rules, one by one ----------------------------------------------------------------------
def test_the_watermark_holds_a_tick_until_every_used_stream_reached_it():
    al = _aligner()
    ticks = _feed(al, [("a", k * P, (float(k),)) for k in range(4)])
    assert ticks == [] and al.next_tick is None        # b has said nothing: no clock yet
    got = al.push("b", 0, (10.0,))
    assert [t.tick_ns for t in got] == [0]             # b reached 0 only
    assert got[0].status == {"a": OK, "b": OK} and got[0].values == {"a": (0.0,), "b": (10.0,)}
    got = al.push("b", 2 * P, (12.0,))
    assert [t.tick_ns for t in got] == [P, 2 * P]      # the grid, in order, each once
    assert got[0].values["b"] == (10.0,) and got[0].modes["b"] == USE   # latest <= t, in grace
    assert got[1].ages_ns == {"a": 0, "b": 0} and got[1].clean


def test_the_grid_is_absolute_and_starts_at_the_first_used_stamp():
    al = _aligner(used=("a",))
    got = _feed(al, [("b", 0, (1.0,)), ("a", P // 3, (1.0,)), ("a", P + P // 3, (2.0,))])
    # b is not used: its earlier stamp does not start the clock; ticks on k * P
    assert [t.tick_ns for t in got] == [P]
    assert tick_grid([P // 3], [P + P // 3], P).tolist() == [P]
    assert tick_grid([], [], P).size == 0 and tick_grid([P // 3], [P // 2], P).size == 0


def test_a_stream_that_never_came_holds_the_clock_until_the_end_of_input():
    """No clock before every used stream has a sample or one is max_staleness_s behind
    another's (the live node's stale_check reports the silence meanwhile); the end of input
    evaluates every tick, the silent stream STALE."""
    al = _aligner()
    got = _feed(al, [("a", k * P, (float(k),)) for k in range(12)])
    assert got == [] and al.next_tick is None
    got = al.remaining()
    assert [t.tick_ns for t in got] == [k * P for k in range(12)]
    assert all(t.status == {"a": OK, "b": STALE_S} and t.values["b"] is None for t in got)
    assert all(t.modes["b"] == STALE and t.ages_ns["b"] is None and not t.clean for t in got)


def test_a_laggard_past_max_staleness_is_judged_with_what_it_has():
    al = _aligner()
    got = _feed(al, [("b", 0, (1.0,))] + [("a", k * P, (float(k),)) for k in range(12)])
    # a is max_staleness_s past tick t and b is decided (STALE or no bridging sample can come)
    assert [t.tick_ns for t in got] == [k * P for k in range(12 - 6)]
    # one sample has no period yet (P = max_staleness_s): held until STALE, never MISSING
    assert [t.modes["b"] for t in got] == [USE] * 6
    assert [t.modes["b"] for t in al.remaining()] == [STALE] * 6


def test_a_stream_that_stops_goes_ok_then_missing_then_stale_never_a_held_value():
    al = _aligner()
    got = _feed(al, _both(40, 11))         # b stops after 1.0 s, a runs to 3.9 s
    got += al.remaining()
    b = {t.tick_ns // P: (t.modes["b"], t.status["b"]) for t in got}
    assert b[10] == (USE, OK)              # its last sample, at the tick
    assert b[11] == (USE, OK)              # one period of grace: the next is not due yet
    assert all(b[k] == (MISSING, INVALID) for k in (12, 13, 14, 15))
    assert all(b[k] == (STALE, STALE_S) for k in range(16, 40))
    assert al.counts == {"interpolated": 0, "missing": 4, "spilled": 0}


def test_a_laggard_is_waited_for_until_no_bridging_sample_can_come():
    al = _aligner()
    rows = _both(20, 11)                    # b: 0..1.0 s; a: 0..1.9 s
    got = _feed(al, rows)
    # tick 1.1 s: b's latest (1.0 s) is neither at the tick nor STALE, and a is not yet
    # 2 max_staleness_s past it (2.0 s): a bridging b sample may still arrive
    assert got[-1].tick_ns == 10 * P
    late = al.push("b", 14 * P, (24.0,))    # it does (b dropped 1.1..1.3 s): interpolated
    assert [t.tick_ns // P for t in late] == [11, 12, 13, 14]
    assert [t.modes["b"] for t in late] == [INTERPOLATE] * 3 + [USE]
    assert late[1].values["b"] == pytest.approx((22.0,))   # 20 + (24 - 20) * 2 / 4
    assert al.counts["interpolated"] == 3

    al2 = _aligner()
    _feed(al2, rows)
    got2 = al2.push("a", 21 * P, (21.0,))   # a passes 2.0 s: b cannot bridge any more
    assert [t.tick_ns // P for t in got2] == [11, 12, 13, 14, 15]
    assert [t.modes["b"] for t in got2] == [USE, MISSING, MISSING, MISSING, MISSING]


def test_a_dropped_sample_is_interpolated_between_its_neighbours():
    al = _aligner()
    rows = [r for r in _both(30, 30) if not (r[0] == "a" and r[1] == 10 * P)]
    got = {t.tick_ns // P: t for t in _feed(al, rows) + al.remaining()}
    t = got[10]
    assert t.modes["a"] == INTERPOLATE and t.status["a"] is OK and not t.clean
    assert t.values["a"] == pytest.approx((10.0,))      # halfway between 9 and 11
    assert got[11].modes["a"] == USE and got[11].clean
    assert al.counts == {"interpolated": 1, "missing": 0, "spilled": 0}


def test_duplicate_and_out_of_order_stamps_are_ignored_and_counted():
    al = _aligner()
    rows = _both(10, 10)
    rows.insert(6, ("a", 2 * P, (99.0,)))     # a duplicate of a's 0.2 s
    rows.insert(8, ("a", P, (98.0,)))         # out of order
    got = {t.tick_ns // P: t for t in _feed(al, rows) + al.remaining()}
    assert [got[k].values["a"] for k in range(10)] == [(float(k),) for k in range(10)]
    assert al.guard.counts["duplicate"] == 1 and al.guard.counts["out_of_order"] == 1


def test_a_time_jump_of_every_stream_starts_a_new_segment_on_a_new_grid():
    al = _aligner(jump_ns=10 * P)
    jump = 1000 * P + P // 2
    rows = _both(5, 5) + [(s, jump + t, v) for s, t, v in _both(5, 5)]
    got = _feed(al, rows) + al.remaining()
    ticks = [t.tick_ns for t in got]
    assert ticks == [k * P for k in range(5)] + [1001 * P + k * P for k in range(4)]
    assert al.guard.counts["segments"] == 1
    first = got[5]    # the new segment's first tick: its own samples, periods started afresh
    assert first.status == {"a": OK, "b": OK} and first.modes == {"a": USE, "b": USE}


def test_one_stream_jumping_alone_is_quarantined_and_goes_stale():
    al = _aligner({"a": 1, "b": 1, "c": 1}, ("a", "b", "c"), jump_ns=10 * P)
    rows = []
    for k in range(30):
        rows += [("a", k * P, (1.0,)), ("b", k * P, (2.0,))]
        rows.append(("c", k * P + (10_000 * P if k >= 10 else 0), (3.0,)))
    got = _feed(al, rows) + al.remaining()
    c = [t.status["c"] for t in got]
    assert c[:10] == [OK] * 10 and c[-1] is STALE_S
    assert al.guard.counts["segments"] == 0 and al.guard.counts["time_jump"] == 20


def test_a_non_finite_value_makes_the_stream_invalid_for_its_tick_only():
    al = _aligner()
    rows = [(s, t, (math.nan,) if (s, t) == ("a", 3 * P) else v) for s, t, v in _both(10, 10)]
    got = {t.tick_ns // P: t for t in _feed(al, rows) + al.remaining()}
    t = got[3]
    assert t.status["a"] is INVALID and t.modes["a"] == USE and math.isnan(t.values["a"][0])
    assert not t.clean and got[4].status["a"] is OK and got[4].clean


def test_an_unused_stream_keeps_the_plain_latest_or_stale_rule():
    al = _aligner({"a": 1, "u": 1}, ("a",))
    rows = [("a", k * P, (float(k),)) for k in range(30)]
    rows += [("u", k * P, (5.0,)) for k in (0, 3, 6)]     # u drops samples, then stops
    got = {t.tick_ns // P: t for t in _feed(al, sorted(rows, key=lambda r: r[1]))
           + al.remaining()}
    assert [got[k].modes["u"] for k in (1, 2, 4, 11, 12)] == [USE, USE, USE, USE, STALE]
    assert got[2].status["u"] is OK and got[12].status["u"] is STALE_S


def test_an_unused_stream_sample_at_the_tick_counts_only_if_it_came_first():
    """The used streams alone complete a tick (today's rule, both engines' behaviour for used
    streams): an unused stream's sample stamped at the tick but arriving after them is not
    seen at that tick. The batch engine, knowing every sample, always sees it."""
    def run(first: str) -> list[AlignedTick]:
        al = _aligner({"a": 1, "u": 1}, ("a",))
        rows = [("a", k * P, (1.0,)) for k in range(3)] + [("u", k * P, (2.0,)) for k in
                                                            range(3)]
        rows.sort(key=lambda r: (r[1], r[0] != first))
        return _feed(al, rows) + al.remaining()

    assert [t.status["u"] for t in run("u")] == [OK, OK, OK]
    assert [t.status["u"] for t in run("a")] == [STALE_S, OK, OK]


def test_silence_states_and_all_stale():
    al = _aligner()
    _feed(al, _both(10, 10))
    assert al.silent_status(9 * P) == {"a": OK, "b": OK}
    assert al.silent_status(10 * P) == {"a": OK, "b": OK}          # within 1.5 periods
    assert al.silent_status(11 * P) == {"a": INVALID, "b": INVALID}
    assert al.silent_status(15 * P) == {"a": STALE_S, "b": STALE_S}
    assert not al.all_stale_at(14 * P) and al.all_stale_at(15 * P)
    assert al.gaps("a") == (0, 0) and al.period("a") == P and al.last_stamp("b") == 9 * P


def test_gaps_are_counted_from_the_streams_own_stamps():
    al = _aligner()
    _feed(al, [r for r in _both(40, 40) if not (r[0] == "a" and 20 * P <= r[1] < 23 * P)])
    assert al.gaps("a") == (1, 3) and al.gaps("b") == (0, 0)


def test_bad_samples_and_settings_are_one_line_errors():
    al = _aligner()
    with pytest.raises(UnknownNameError, match=r"stream 'gyro' is not one of \['a', 'b'\]"):
        al.push("gyro", 0, (1.0,))
    with pytest.raises(MessageError, match=r"stream 'a' has 1 value\(s\), got 2"):
        al.push("a", 0, (1.0, 2.0))
    with pytest.raises(UnknownNameError, match=r"used stream\(s\) \['z'\] not among"):
        _aligner(used=("a", "z"))


def test_consumers_see_every_consumed_sample_once_in_stamp_order():
    al = _aligner()
    seen: list[object] = []
    al.set_consumer("a", seen.append)
    for s, t, v in _both(10, 10):
        if al.screen(s, t)[0] == "accept":
            al.admit(s, t, v, True, (s, t))
            for tick in al.ready():
                al.take(tick)
    al.remaining()
    assert seen == [("a", k * P) for k in range(10)]


def test_random_arrival_orders_give_the_same_ticks():
    """Outputs depend on each stream's own samples only, never on the interleaving, while no
    stream lags another by more than max_staleness_s (seeded random arrival delays)."""
    rng = np.random.default_rng(11)
    per = {}
    for s, rate_p in (("a", 1), ("b", 2), ("c", 1)):
        st = np.arange(0, 300 * P, rate_p * P) + (P // 3 if s == "c" else 0)
        keep = rng.random(st.size) > 0.05
        keep[100 // rate_p: 100 // rate_p + 4] = False             # a burst
        st = st[keep]
        v = rng.normal(size=(st.size, 1))
        v[rng.random(st.size) < 0.02] = np.nan
        per[s] = (st, v)
    per["c"] = (per["c"][0][per["c"][0] < 200 * P], per["c"][1][per["c"][0] < 200 * P])
    rows = [(s, int(t), tuple(v)) for s, (st, vals) in per.items()
            for t, v in zip(st.tolist(), vals.tolist(), strict=True)]
    streams = {"a": 1, "b": 1, "c": 1}

    def run(order):
        al = _aligner(streams, ("a", "b", "c"))
        return _digest(_feed(al, order) + al.remaining())

    ref = run(sorted(rows, key=lambda r: r[1]))
    for seed in range(5):
        r = np.random.default_rng(seed)
        arrival = [t + int(r.uniform(0, 0.9 * STALE_NS)) for _s, t, _v in rows]
        # each stream keeps its own order (a transport does not reorder one topic)
        last: dict[str, int] = {}
        keyed = []
        for (s, t, v), a in sorted(zip(rows, arrival, strict=True), key=lambda x: x[0][1]):
            a = max(a, last.get(s, a))
            last[s] = a
            keyed.append((a, t, s, v))
        order = [(s, t, v) for a, t, s, v in sorted(keyed, key=lambda x: (x[0], x[1]))]
        assert run(order) == ref


def _digest(ticks: list[AlignedTick]) -> list[tuple]:
    return [(t.tick_ns, tuple(t.status.values()), tuple(t.modes.values()),
             tuple(None if v is None else tuple("nan" if math.isnan(x) else x for x in v)
                   for v in t.values.values())) for t in ticks]


# -- against the batch engine -------------------------------------------------------------------
def _batch(streams, widths, used, period_ns, stale_ns, jump_ns) -> list[tuple]:
    """The batch engine's alignment (``front_end``'s tick grid and ``align_arrays`` over the
    stamp guard's segments), as tick digests comparable with :func:`_digest`."""
    segments, _counts = guard_streams(streams, used, jump_ns=jump_ns,
                                      table={s: ["x"] * w for s, w in widths.items()})
    out = []
    for seg in segments:
        have = [s for s in used if seg[s][0].size]
        ticks = tick_grid([int(seg[s][0][0]) for s in have],
                          [int(seg[s][0][-1]) for s in have], period_ns)
        if not ticks.size:
            continue
        cols = {}
        for s in widths:
            st, vals = seg[s]
            v, code, interp, missing = align_arrays(
                st, vals.reshape(st.size, widths[s]), ticks, stale_ns=stale_ns,
                default_period_ns=stale_ns, dropped_policy=s in used)
            mode = np.where(code == 2, STALE, np.where(interp, INTERPOLATE,
                                                       np.where(missing, MISSING, USE)))
            cols[s] = (v, code, mode)
        names = {0: OK, 1: INVALID, 2: STALE_S}
        for k, t in enumerate(ticks.tolist()):
            status = tuple(names[int(cols[s][1][k])] for s in widths)
            modes = tuple(int(cols[s][2][k]) for s in widths)
            vals = tuple(None if cols[s][2][k] in (STALE, MISSING) else
                         tuple("nan" if math.isnan(x) else x for x in cols[s][0][k].tolist())
                         for s in widths)
            out.append((t, status, modes, vals))
    return out


def _damage(streams, seed: int, *, jump: bool = False, decimate: str | None = None):
    rng = np.random.default_rng(seed)
    out = {}
    for k, (name, (st, v)) in enumerate(streams.items()):
        st = np.array(st, dtype=np.int64)
        v = np.array(v, dtype=float)
        n = st.size
        keep = rng.random(n) > 0.02
        if k == 0:
            keep[n // 3: n // 3 + 3] = False          # a 0.3 s burst
            keep[n // 2: n // 2 + 8] = False          # longer than max_staleness_s
            st = st + rng.integers(-3, 4, n) * 1_000_000      # jitter
        if name == decimate:
            keep &= np.arange(n) % 5 == 0             # a slower stream
            st = st + 37_000_000                      # phase-shifted
        if k == len(streams) - 1:
            keep[int(n * 0.8):] = False               # a stream that stops
        v[rng.random(n) < 0.01, 0] = np.nan
        st, v = st[keep], v[keep]
        if k == 0:
            st = np.insert(st, 10, st[9])             # a duplicate
            v = np.insert(v, 10, v[9], axis=0)
            st = np.insert(st, 15, st[12])            # out of order
            v = np.insert(v, 15, v[12], axis=0)
        if jump:
            cut = np.searchsorted(st, 2 * st.max() // 3 if st.size else 0)
            st[cut:] += 5000 * 1_000_000_000          # the whole system jumps ahead
        out[name] = (st, v)
    return out


def _compare(streams, used, *, stale_ns=STALE_NS):
    widths = {s: int(np.asarray(v).reshape(len(st), -1).shape[1]) for s, (st, v) in
              streams.items()}
    al = StreamAligner(widths, used, period_ns=P, stale_ns=stale_ns,
                       guard=StampGuard(used, jump_ns=JUMP_NS))
    # an unused stream does not hold the clock back: its sample stamped at a tick counts
    # there only if it came before the used streams completed the tick (fed first at equal
    # stamps here; test_an_unused_stream_sample_at_the_tick_counts_only_if_it_came_first)
    order = [s for s in widths if s not in used] + [s for s in widths if s in used]
    rows = [(s, round(t * 1e9), v) for s, t, v in interleave(streams, order=order,
                                                                 jump_ns=JUMP_NS)]
    got = _digest(_feed(al, rows) + al.remaining())
    want = _batch(streams, widths, used, P, stale_ns, JUMP_NS)
    assert len(got) == len(want) and got[0][0] == want[0][0] and got[-1][0] == want[-1][0]
    for g, w in zip(got, want, strict=True):
        assert g == w, (g, w)
    return got


@pytest.fixture(scope="module")
def probe_run():
    return simulate_streams("case5", seed=4, duration=120.0)[0]


@pytest.fixture(scope="module")
def skewed_run():
    cfg = FdiConfig.for_model(config_path("models", "skewed_gyros.yaml"))
    return simulate_streams("gyro_a_bias", seed=2, duration=120.0, config=cfg)[0]


@pytest.mark.slow
def test_the_aligner_equals_the_batch_engine_on_the_probes_faulty_run(probe_run):
    used = ("gyro", "uv_sensor", "wheels")       # torque_cmd aligned but not used
    got = _compare(probe_run, used)
    assert all(t[2] == (USE,) * 4 for t in got)  # clean 10 Hz streams: every sample used
    damaged = _damage(probe_run, 5, decimate="uv_sensor")
    got = _compare(damaged, used)
    modes = {m for t in got for m in t[2]}
    assert modes == {USE, INTERPOLATE, MISSING, STALE}      # every rule was exercised
    # a jump of the whole system: a new segment (every stream used, so that the guard sees
    # the samples in the same order in both engines)
    got = _compare(_damage(probe_run, 6, jump=True), tuple(probe_run))
    assert any(b[0] - a[0] > JUMP_NS for a, b in pairwise(got))


@pytest.mark.slow
def test_the_aligner_equals_the_batch_engine_on_the_skewed_gyros_at_mixed_rates(skewed_run):
    used = tuple(skewed_run)
    # the star tracker at 2 Hz (max_staleness_s raised to 1.5 of its periods, as the pipeline
    # does for a slow stream)
    got = _compare(_damage(skewed_run, 7, decimate="star_tracker"), used, stale_ns=15 * P // 2)
    assert {m for t in got for m in t[2]} == {USE, INTERPOLATE, MISSING, STALE}
    _compare(_damage(skewed_run, 8, jump=True, decimate="star_tracker"), used,
             stale_ns=15 * P // 2)


def test_a_flooding_stream_with_the_used_ones_silent_is_bounded_and_nothing_is_lost(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Red team: ``b`` (not used) floods while the used stream ``a`` never delivers, so no
    tick ever comes. The queue stays at MAX_PENDING, the oldest samples are consumed as a
    tick would consume them (the consumer sees every sample, in stamp order) and counted;
    when ``a`` delivers, ticks flow with ``b``'s latest value."""
    from spacecraft_fdi.fdi import aligner as mod

    monkeypatch.setattr(mod, "MAX_PENDING", 50)
    P = 100_000_000
    al = mod.StreamAligner({"a": 1, "b": 1}, ("a",), period_ns=P, stale_ns=5 * P,
                           guard=StampGuard(("a",), jump_ns=60 * 10**9))
    seen: list[object] = []
    al.set_consumer("b", seen.append)
    for k in range(200):
        verdict, _released = al.screen("b", k * P // 10)
        assert verdict == "accept"
        al.admit("b", k * P // 10, (float(k),), True, k)
        assert al.ready() == []
    assert len(al._streams["b"].pending) == 50
    assert al.counts["spilled"] == 150 and seen == list(range(150))
    ticks = al.push("a", 20 * P, (1.0,))           # the first tick, at 2 s
    ticks += al.remaining()
    assert seen == list(range(200))
    assert ticks and ticks[-1].values["b"] == (199.0,)
