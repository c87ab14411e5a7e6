# SPDX-License-Identifier: Apache-2.0
"""Whole-recording evaluation: the same alignment, filters and detection as ``FdiCore``, batch.

:func:`run_streaming` feeds samples one by one through :class:`FdiCore` (what the node does);
:func:`run_batch` aligns every stream on the tick grid with ``numpy.searchsorted``, filters the
whole recording with ``scipy.signal.lfilter`` and runs the same :class:`Detector`. With all
samples known in advance (a recording) both give the same outputs (``test_replay_*``).

Streams are given as ``{stream: (stamps_ns (n,) int64, values (n, k) float)}``. The alignment
rules are stated once, in ``fdi/aligner.py``: the streaming ``StreamAligner`` the core uses and
the vectorised :func:`~spacecraft_fdi.fdi.aligner.tick_grid`,
:func:`~spacecraft_fdi.fdi.aligner.sample_periods` and
:func:`~spacecraft_fdi.fdi.aligner.align_arrays` used here (``test_fdi_aligner.py`` runs one
against the other).

Example:
    >>> from spacecraft_fdi.contract import FdiConfig
    >>> from spacecraft_fdi.fdi.pipeline import resolve_arrs
    >>> import numpy as np
    >>> t = np.arange(0, 30_000_000_000, 100_000_000)
    >>> data = {s: (t, np.zeros((t.size, k))) for s, k in
    ...         (("gyro", 3), ("uv_sensor", 2), ("wheels", 3), ("torque_cmd", 3))}
    >>> outs = run_batch(FdiConfig.default(arrs=resolve_arrs("paper")[:1], thresholds=None), data)
    >>> len(outs), [str(s) for s in outs[-1].states]
    (300, ['OK'])
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, cast

import numpy as np

from spacecraft_fdi.contract import ComponentState, FdiConfig, FdiOutput, StreamState
from spacecraft_fdi.detection.detector import Detector, DetectorOutput, widened_rows
from spacecraft_fdi.detection.glitch import alarm_runs, gate_arrays
from spacecraft_fdi.detection.monitors import ALARMS, CODES, VERDICTS, run_channel
from spacecraft_fdi.fdi.aligner import align_arrays, tick_grid
from spacecraft_fdi.fdi.core import FdiCore, component_status
from spacecraft_fdi.fdi.pipeline import Pipeline, build_pipeline
from spacecraft_fdi.fdi.timeguard import ACCEPT, SEGMENT, StampGuard

if TYPE_CHECKING:
    from spacecraft_fdi.detection.extensions import ChannelCheck

_NS = 1_000_000_000
WARMUP_CODE = CODES["WARMUP"]
ALARM_CODES = np.array(sorted(CODES[a] for a in ALARMS), dtype=np.int8)
StreamArrays = Mapping[str, tuple[np.ndarray, np.ndarray]]


DEFAULT_JUMP_NS = round(FdiConfig.setting_default("max_time_jump_s") * _NS)
"""``FdiConfig.max_time_jump_s`` default, ns (read from its declaration)."""


def interleave(streams: StreamArrays, *, order: Sequence[str] | None = None,
               jump_ns: int = DEFAULT_JUMP_NS) -> list[tuple[str, float, tuple[float, ...]]]:
    """All samples ``(stream, stamp_s, values)`` in stamp order (ties: ``order``, the
    interface's stream names; default the mapping's order; other streams are left out), each
    stream keeping its own sequence: a k-way merge on :func:`arrival_keys` (a stream whose
    stamps jump back is not re-sorted; a single bad stamp does not hold its stream back).
    This is the order the batch engine assumes; the streaming core fed with it gives the
    same outputs."""
    rank = {s: i for i, s in enumerate(streams if order is None else order)}
    per = []
    for name, (stamps, values) in streams.items():
        if name not in rank:
            continue
        st = np.asarray(stamps, dtype=np.int64)
        per.append([(int(k), rank[name], name, int(ns), tuple(vals)) for k, ns, vals in
                    zip(arrival_keys(st, jump_ns).tolist(), st.tolist(),
                        np.asarray(values).tolist(), strict=True)])
    rows = heapq.merge(*per, key=lambda r: (r[0], r[1]))
    return [(name, ns / _NS, vals) for _k, _o, name, ns, vals in rows]


def arrival_keys(stamps_ns: np.ndarray, jump_ns: int = DEFAULT_JUMP_NS) -> np.ndarray:
    """Where a stream's samples fall among the others' when only stamps are known.

    Increasing stamps (gaps of any length included) are their own keys. A single sample far
    ahead of both neighbours (a bad stamp) is placed right after its predecessor, so it does
    not hold the rest of its stream back; a clock that jumps back by more than ``jump_ns``
    continues from where it was (one median period later), so the stream keeps its recorded
    order instead of overtaking the others with its whole second part.
    """
    st = np.asarray(stamps_ns, dtype=np.int64)
    n = st.size
    if n < 2:
        return st
    d = np.diff(st)
    if bool(np.all(d > -jump_ns)) and not bool(np.any(d > jump_ns)):
        return st   # nothing to repair (small jitter back is the guard's business)
    normal = (d > 0) & (d <= jump_ns)
    period = int(np.median(d[normal])) if normal.any() else 1
    vals = st.tolist()
    keys = [vals[0]]
    ref, refkey = vals[0], vals[0]
    for i in range(1, n):
        s = vals[i]
        if s - ref > jump_ns and i + 1 < n and abs(vals[i + 1] - ref) <= jump_ns:
            keys.append(refkey + period)          # a lone stamp far ahead
        elif ref - s > jump_ns:
            refkey += period                      # the clock jumped back: continue
            ref = s
            keys.append(refkey)
        else:
            if s > ref:
                refkey += s - ref
                ref = s
            keys.append(refkey)
    return np.asarray(keys, dtype=np.int64)


def run_streaming(config: FdiConfig | FdiCore,
                  samples: Iterable[tuple[str, float, Sequence[float]]],
                  callback: Callable[[FdiOutput], None] | None = None, *,
                  keep: bool = True, resets: Sequence[int] = (),
                  arrivals: Sequence[float] | None = None) -> list[FdiOutput]:
    """Feed samples through :class:`FdiCore` and flush; return (and pass to ``callback``)
    every output (``keep=False``: return none, the callback has them; a long recording then
    holds one output at a time, and the garbage collector has less to scan). ``resets``:
    sample indices before which :meth:`FdiCore.clear_detection` runs (a recorded operator
    reset). ``arrivals``: each sample's arrival (log) time (s); where two consecutive arrivals
    are more than ``max_staleness_s`` apart, :meth:`FdiCore.note_silence` tells the core's
    restart rule about that silence as the node's timer did (``core.py``, "Restart")."""
    core = config if isinstance(config, FdiCore) else FdiCore(config)
    out: list[FdiOutput] = []
    pending = sorted(resets)
    at = pending.pop(0) if pending else -1
    silence = core.config.max_staleness_s
    last_arrival: float | None = None
    for i, (stream, stamp, values) in enumerate(samples):
        while i == at:
            core.clear_detection()
            at = pending.pop(0) if pending else -1
        if arrivals is not None:
            arrival = arrivals[i]
            newest = core.newest_stamp_s
            if last_arrival is not None and newest is not None and \
                    arrival - last_arrival > silence:
                core.note_silence(newest + (arrival - last_arrival))
            last_arrival = arrival
        got = core.ingest(stream, stamp, values)
        if got:
            if keep:
                out.extend(got)
            if callback is not None:
                for o in got:
                    callback(o)
    while at >= 0:              # resets after the last sample (the node's last outputs came)
        core.clear_detection()
        at = pending.pop(0) if pending else -1
    tail = core.flush()
    if keep:
        out.extend(tail)
    if callback is not None:
        for o in tail:
            callback(o)
    return out


def _clean(stamps: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop samples whose stamp is not later than every earlier one (as FdiCore does)."""
    stamps = np.asarray(stamps, dtype=np.int64)
    if stamps.size == 0:
        return stamps, np.asarray(values, dtype=float)
    prev = np.maximum.accumulate(np.concatenate(([np.iinfo(np.int64).min], stamps[:-1])))
    keep = stamps > prev
    return stamps[keep], np.asarray(values, dtype=float)[keep]


def guard_streams(streams: StreamArrays, used: Iterable[str], *, jump_ns: int,
                  table: Mapping[str, Sequence[str]]
                  ) -> tuple[list[dict[str, tuple[np.ndarray, np.ndarray]]], dict[str, int]]:
    """Run the stamp guard (:mod:`spacecraft_fdi.fdi.timeguard`) over the samples in the order
    of :func:`interleave`, as :class:`FdiCore` does when fed that way; return the accepted
    samples per segment and the guard's counters. ``table``: stream -> its signals (the
    interface's ``streams_table``)."""
    arrays = {s: (np.asarray(streams[s][0], dtype=np.int64),
                  np.asarray(streams[s][1], dtype=float).reshape(-1, len(table[s])))
              if s in streams else (np.zeros(0, dtype=np.int64), np.zeros((0, len(table[s]))))
              for s in table}
    guard = StampGuard(used, jump_ns=jump_ns)
    if _guard_is_silent(arrays, used, jump_ns):
        return [arrays], dict(guard.counts)
    order = {s: i for i, s in enumerate(table)}
    # k-way merge by stamp that keeps each stream's own sequence (a stream whose clock jumps
    # back stays in its recorded order, as a node receives it)
    keys = heapq.merge(*[[(int(k), order[s], s, i, int(t)) for i, (k, t) in
                          enumerate(zip(arrival_keys(st, jump_ns).tolist(), st.tolist(),
                                        strict=True))]
                         for s, (st, _v) in arrays.items()])
    segments: list[dict[str, list[int]]] = [{s: [] for s in table}]
    for _k, _o, s, i, t in keys:
        verdict, released = guard.accept(s, t, i)
        if verdict == ACCEPT:
            segments[-1][s].append(i)
        elif verdict == SEGMENT:
            segments.append({x: [] for x in table})
            for rs, rt, ri in released:
                if guard.accept(rs, rt, ri)[0] == ACCEPT:
                    segments[-1][rs].append(cast(int, ri))   # the sample index given
    out = []
    for seg in segments:
        out.append({s: (arrays[s][0][np.asarray(ix, dtype=np.int64)],
                        arrays[s][1][np.asarray(ix, dtype=np.int64)]) for s, ix in seg.items()})
    return out, dict(guard.counts)


def _guard_is_silent(arrays: Mapping[str, tuple[np.ndarray, np.ndarray]], used: Iterable[str],
                     jump_ns: int) -> bool:
    """True when the guard would accept every sample in one segment: each stream strictly
    increasing, the read streams' merged stamps never jumping by more than ``jump_ns``, and
    every other stream's samples within ``jump_ns`` of that clock (the common case, checked
    vectorised)."""
    if any(st.size > 1 and not bool(np.all(np.diff(st) > 0)) for st, _v in arrays.values()):
        return False
    clock = np.sort(np.concatenate([arrays[s][0] for s in used] or [np.zeros(0, np.int64)]))
    if clock.size > 1 and int(np.max(np.diff(clock))) > jump_ns:
        return False
    for s, (st, _v) in arrays.items():
        if s in used or not st.size or not clock.size:
            continue
        i = np.searchsorted(clock, st, side="right") - 1
        ahead = np.where(i >= 0, st - clock[np.maximum(i, 0)], 0)
        if int(np.max(ahead)) > jump_ns or int(st[-1]) < int(clock[-1]) - jump_ns:
            return False
    return True


def run_batch(config: FdiConfig | Pipeline, streams: StreamArrays,
              callback: Callable[[FdiOutput], None] | None = None, *,
              glitches: dict[str, dict[str, int]] | None = None) -> list[FdiOutput]:
    """Evaluate a whole recording at once (same outputs as :func:`run_streaming` fed in stamp
    order: the same stamp guard, segments, plausibility ranges, glitch gate, filters and
    detector). ``glitches``, when given, receives the gate's counts (stream -> signal ->
    rejected values, as ``FdiCore.glitches``)."""
    pipe = config if isinstance(config, Pipeline) else build_pipeline(config)
    cfg = pipe.config
    iface = pipe.interface
    used = used_streams(pipe)
    segments, _counts = guard_streams(streams, used, jump_ns=round(cfg.max_time_jump_s * _NS),
                                      table=iface.streams_table)
    det = pipe.make_detector()
    out: list[FdiOutput] = []
    counts = {s: dict.fromkeys(iface.streams_table[s], 0) for s in iface.stream_names}
    for seg in segments:
        _run_segment(pipe, seg, used, det, out, callback, counts)
    if glitches is not None:
        glitches.update(counts)
    return out


def _plausible(pipe: Pipeline, stream: str, values: np.ndarray) -> np.ndarray:
    lo, hi = pipe.limits_of(stream)
    v = np.array(values, dtype=float, copy=True)
    if v.size:
        bad = np.isfinite(v) & ((v < np.asarray(lo)) | (v > np.asarray(hi)))
        v[bad] = np.nan
    return v


def _monitor_alarms(pipe: Pipeline, streams: StreamArrays, ticks: np.ndarray,
                    status: Mapping[str, np.ndarray],
                    rejected: Mapping[str, np.ndarray] | None = None
                    ) -> list[Mapping[str, str]]:
    """Per tick: signal -> monitor alarm, exactly as :class:`FdiCore` updates its monitors
    (raw samples in stamp order as ticks consume them, a restart at every STALE tick), and
    the glitch gate's NOISE_HIGH (``rejected``: stream -> (n, width) rejection flags)."""
    nt = ticks.size
    empty: Mapping[str, str] = MappingProxyType({})
    bank = pipe.make_monitors()
    per_tick: list[dict[str, str] | None] = [None] * nt
    gs = pipe.config.glitch
    if rejected and gs is not None:
        for stream, flags in rejected.items():
            if not flags.any():
                continue
            st = np.asarray(streams[stream][0], dtype=np.int64)
            j = np.searchsorted(st, ticks, side="right") - 1
            for c, sig in enumerate(pipe.interface.streams_table[stream]):
                if not flags[:, c].any():
                    continue
                on = alarm_runs(flags[:, c], gs)
                for k in np.flatnonzero((j >= 0) & on[np.maximum(j, 0)]).tolist():
                    d = per_tick[k]
                    if d is None:
                        d = per_tick[k] = {}
                    d[sig] = "NOISE_HIGH"
    if bank is None:
        return [MappingProxyType(d) if d else empty for d in per_tick]
    for settings in pipe.monitor_settings:
        sig = settings.signal
        stream, pos = pipe.interface.locate(sig)
        st = np.asarray(streams[stream][0], dtype=np.int64)
        width = len(pipe.interface.streams_table[stream])
        raw = np.asarray(streams[stream][1], dtype=float).reshape(st.size, width)
        col = raw[:, pos] if st.size else np.zeros(0)
        stale_ticks = ticks[status[stream] == 2]
        # samples consumed by some tick
        n_used = int(np.searchsorted(st, ticks[-1], side="right"))
        st, col = st[:n_used], col[:n_used]
        codes = np.full(n_used, WARMUP_CODE, dtype=np.int8)
        if n_used:
            # a restart between two samples when a STALE tick lies between them
            before = np.searchsorted(stale_ticks, st, side="left")
            cuts = np.flatnonzero(before[1:] != np.searchsorted(stale_ticks, st[:-1],
                                                                side="right")) + 1
            starts = np.concatenate(([0], cuts))
            ends = np.concatenate((cuts, [n_used]))
            for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
                codes[a:b] = run_channel(settings, col[a:b])
        j = np.searchsorted(st, ticks, side="right") - 1
        # the verdict at a tick: its last consumed sample's, unless a restart came after it
        last_stale = np.searchsorted(stale_ticks, ticks, side="right")
        after = np.where(j >= 0, np.searchsorted(stale_ticks, st[np.maximum(j, 0)],
                                                 side="right") if n_used else 0, 0)
        v = np.where((j >= 0) & (last_stale == after),
                     codes[np.maximum(j, 0)] if n_used else WARMUP_CODE, WARMUP_CODE)
        for k in np.flatnonzero(np.isin(v, ALARM_CODES)).tolist():
            d = per_tick[k]
            if d is None:
                d = per_tick[k] = {}
            d[sig] = VERDICTS[int(v[k])]      # a monitor's alarm wins over the gate's
        if n_used and pipe.channel_checks.get(sig):
            # the extra channel checks (detection/extensions.py), streamed over the same
            # samples with the same restarts; their alarm where the monitor has none
            chk = _check_alarms(pipe.make_channel_checks(sig), col.tolist(),
                                zip(starts.tolist(), ends.tolist(), strict=True))
            live = (j >= 0) & (last_stale == after) & ~np.isin(v, ALARM_CODES)
            for k in np.flatnonzero(live).tolist():
                a = chk[int(j[k])]
                if a is not None:
                    d = per_tick[k]
                    if d is None:
                        d = per_tick[k] = {}
                    d[sig] = a
        if n_used:
            # NO_DATA: the last frozen_samples consumed raw values all non-finite
            fin = np.isfinite(col)
            idx = np.arange(n_used)
            last_f = np.maximum.accumulate(np.where(fin, idx, -1))
            run = idx - last_f
            lost = (j >= 0) & (run[np.maximum(j, 0)] >= settings.frozen_samples)
            for k in np.flatnonzero(lost).tolist():
                d = per_tick[k]
                if d is None:
                    d = per_tick[k] = {}
                d[sig] = "NO_DATA"
    return [MappingProxyType(d) if d else empty for d in per_tick]


def _check_alarms(checks: Sequence[ChannelCheck], col: list[float],
                  runs: Iterable[tuple[int, int]]) -> list[str | None]:
    """Per sample: the verdict of the first failing check after it (as
    ``ChannelMonitor.check_alarm``: held over non-finite samples, cleared at a restart)."""
    out: list[str | None] = [None] * len(col)
    isfinite = math.isfinite
    for a, b in runs:
        for c in checks:
            c.reset()
        alarm = None
        for k in range(a, b):
            x = col[k]
            if isfinite(x):
                alarm = None
                for c in checks:
                    if c.update(x) and alarm is None:
                        alarm = c.verdict
            out[k] = alarm
    return out


def _gate(pipe: Pipeline, streams: StreamArrays, counts: dict[str, dict[str, int]]
          ) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict[str, np.ndarray],
                     dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The plausibility test and the glitch gate per stream, as :class:`FdiCore` applies
    them: ``(clean (stamps, values with NaN where implausible and replacements where
    rejected), rejected flags, raw (stamps, values as received, replacements where
    rejected) for the monitors)``."""
    cfg = pipe.config
    gs = cfg.glitch
    stale_ns = pipe.stale_ns
    table = pipe.interface.streams_table
    clean: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    raw: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    rejected: dict[str, np.ndarray] = {}
    for s in pipe.interface.stream_names:
        st = np.asarray(streams[s][0], dtype=np.int64)
        rv = np.asarray(streams[s][1], dtype=float).reshape(st.size, len(table[s]))
        v = _plausible(pipe, s, rv)
        if gs is None or not gs.enabled:
            clean[s], raw[s] = (st, v), (st, rv)
            continue
        g, rej, gate = gate_arrays(gs, st, v, bound_ns=stale_ns // 2)
        for c, sig in enumerate(table[s]):
            counts[s][sig] += gate.rejected[c]
        clean[s] = (st, g)
        if rej.any():
            rv = np.where(rej, g, rv)
            rejected[s] = rej
        raw[s] = (st, rv)
    return clean, rejected, raw


class Front:
    """One segment's shared front end (:func:`front_end`): what every pipeline with the same
    :func:`front_key` reads from the samples. ``ticks`` is empty when the segment yields no
    tick."""

    __slots__ = ("gone", "mon_alarms", "picked", "status", "ticks")

    def __init__(self, ticks: np.ndarray, status: dict[str, np.ndarray],
                 picked: dict[str, np.ndarray], gone: dict[str, np.ndarray],
                 mon_alarms: list[Mapping[str, str]]) -> None:
        self.ticks, self.status, self.picked, self.gone = ticks, status, picked, gone
        self.mon_alarms = mon_alarms


def used_streams(pipe: Pipeline) -> list[str]:
    """The streams whose signals the pipeline's residuals read (interface order)."""
    iface = pipe.interface
    return [s for s in iface.stream_names if any(iface.stream_of(n) == s for n in pipe.signals)]


def front_key(pipe: Pipeline) -> tuple[object, ...]:
    """What the front end (stamp guard, plausibility, glitch gate, alignment on the tick grid,
    signal monitors) depends on besides the samples: pipelines with equal keys share it (the
    campaign's configurations differ in their ARRs and thresholds, rarely here)."""
    cfg = pipe.config
    iface = pipe.interface
    return (cfg.eval_rate_hz, cfg.max_staleness_s, cfg.max_time_jump_s, cfg.glitch,
            cfg.monitors, tuple(iface.stream_names),
            tuple((k, tuple(v)) for k, v in iface.streams_table.items()),
            tuple(sorted(pipe.plausibility.items())), pipe.monitor_settings,
            tuple(used_streams(pipe)))


def front_end(pipe: Pipeline, streams: StreamArrays, used: list[str],
              counts: dict[str, dict[str, int]]) -> Front:
    """The segment's front end: plausibility, glitch gate, alignment of every stream on the
    tick grid, and the monitors' alarms per tick (``counts``: the gate's rejections)."""
    cfg = pipe.config
    period = round(_NS / cfg.eval_rate_hz)
    stale_ns = pipe.stale_ns
    clean, rejected, gated_raw = _gate(pipe, streams, counts)
    status: dict[str, np.ndarray] = {}
    picked: dict[str, np.ndarray] = {}
    gone: dict[str, np.ndarray] = {}   # no data for the tick (MISSING or STALE)
    have = [s for s in used if clean[s][0].size]
    ticks = tick_grid([int(clean[s][0][0]) for s in have], [int(clean[s][0][-1]) for s in have],
                      period)
    if not ticks.size:
        return Front(ticks, status, picked, gone, [])
    table = pipe.interface.streams_table
    for s in table:
        st, vals = clean[s]
        v, code, _interp, missing = align_arrays(
            st, vals.reshape(st.size, len(table[s])), ticks, stale_ns=stale_ns,
            default_period_ns=stale_ns, dropped_policy=s in used)
        status[s] = code  # 0 OK, 1 INVALID, 2 STALE
        picked[s] = v
        gone[s] = missing | (code == 2)
    mon_alarms = _monitor_alarms(pipe, gated_raw, ticks, status, rejected)
    return Front(ticks, status, picked, gone, mon_alarms)


class Back:
    """One pipeline's per-tick inputs of the detector over a segment (:func:`back_end`)."""

    __slots__ = ("bad_invalid", "bad_stale", "bounds", "filtered", "invalid", "r", "stale")

    def __init__(self, r: list[list[float]], stale: list[list[bool]],
                 invalid: list[list[bool]], bounds: np.ndarray | None,
                 bad_invalid: np.ndarray, bad_stale: np.ndarray,
                 filtered: list[list[float]] | None = None) -> None:
        self.r, self.stale, self.invalid = r, stale, invalid
        self.bounds = bounds
        """Per tick (rows) the residuals' nonlinear-term bounds, widened into each tick's
        thresholds by :func:`~spacecraft_fdi.detection.detector.widened_rows` (``None``:
        fixed thresholds)."""
        self.bad_invalid, self.bad_stale = bad_invalid, bad_stale
        self.filtered = filtered
        """Per tick the filter states (``None``: no signal-dependent estimator coefficient)."""


def back_end(pipe: Pipeline, front: Front) -> Back:
    """The pipeline's signals held on the ticks, its residuals (filters: ``bank.batch``) and
    each tick's STALE/INVALID flags, from a shared front end."""
    cfg = pipe.config
    ticks, status, picked, gone = front.ticks, front.status, front.picked, front.gone
    nt = ticks.size
    sig = pipe.signals
    x = np.zeros((nt, len(sig)))
    have = np.zeros((nt, len(sig)), dtype=bool)
    valid = np.zeros((nt, len(sig)), dtype=bool)
    stale = np.zeros((nt, len(sig)), dtype=bool)
    cold = np.zeros((nt, len(sig)), dtype=bool)
    tick_no = np.arange(nt)
    warmup = pipe.bank.warmup_ticks
    for j, name in enumerate(sig):
        s, pos = pipe.interface.locate(name)
        col = picked[s][:, pos]
        good = np.isfinite(col)
        # forward fill the last good value (hold)
        last_good = np.where(good, np.arange(nt), -1)
        last_good = np.maximum.accumulate(last_good)
        h = last_good >= 0
        x[h, j] = col[last_good[h]]
        have[:, j] = h
        valid[:, j] = good
        stale[:, j] = status[s] == 2
        # re-warm-up after a data outage: like the start-up, warmup_ticks ticks INVALID
        g = gone[s] | ~good   # dropouts, and non-finite/implausible values alike
        last_gone = np.maximum.accumulate(np.where(g, tick_no, -warmup - 1))
        cold[:, j] = ~g & (tick_no - last_gone <= warmup)
    fcols: list[np.ndarray] | None = [] if pipe.coefficients and cfg.estimates else None
    r, warm, bmat = pipe.bank.batch(x, have, with_bounds=True, filtered=fcols,
                                    engine=cfg.native)
    if not cfg.adaptive_thresholds:
        bmat = None
    uses = pipe.uses
    bad_stale = (stale[:, None, :] & uses[None, :, :]).any(axis=2)
    bad_invalid = ((~valid & ~stale)[:, None, :] & uses[None, :, :]).any(axis=2)
    rewarm = (cold[:, None, :] & uses[None, :, :]).any(axis=2)
    inv = flag_rows(bad_invalid | ~warm | rewarm)
    filt = np.column_stack(fcols).tolist() if fcols else None
    return Back(r.tolist(), flag_rows(bad_stale), inv, bmat, bad_invalid, bad_stale, filt)


def _masked_rows(rows: list[list[float]], bad: np.ndarray) -> list[list[float]]:
    """The published residuals: ``rows`` with NaN where ``bad`` (STALE or INVALID), the
    same floats elsewhere; the rows without a bad residual are ``rows``' own lists."""
    out = list(rows)
    for k in np.flatnonzero(bad.any(axis=1)).tolist():
        row = list(rows[k])
        for j in np.flatnonzero(bad[k]).tolist():
            row[j] = math.nan
        out[k] = row
    return out


def flag_rows(flags: np.ndarray) -> list[list[bool]]:
    """``flags`` (ticks, residuals) as per-tick lists for :meth:`Detector.step`, the ticks
    without a flag sharing one all-False list (read-only: the detector reads them, and most
    ticks have none; ``tolist`` of every row was a quarter of a run's CPU).

    >>> rows = flag_rows(np.array([[False, False], [True, False], [False, False]]))
    >>> rows, rows[0] is rows[2]
    ([[False, False], [True, False], [False, False]], True)
    """
    clean = [False] * flags.shape[1]
    rows = [clean] * flags.shape[0]
    for k in np.flatnonzero(flags.any(axis=1)).tolist():
        rows[k] = flags[k].tolist()
    return rows


_NO_MAP: Mapping[str, tuple[str, ...]] = MappingProxyType({})
"""The empty mapping of an output field (support, exonerated, evidence) that holds nothing."""


def _run_segment(pipe: Pipeline, streams: StreamArrays, used: list[str], det: Detector,
                 out: list[FdiOutput], callback: Callable[[FdiOutput], None] | None,
                 counts: dict[str, dict[str, int]]) -> None:
    front = front_end(pipe, streams, used, counts)
    ticks = front.ticks
    nt = ticks.size
    if not nt:
        return
    back = back_end(pipe, front)
    rl, stl, inv = back.r, back.stale, back.invalid
    tl = widened_rows(det.thresholds, back.bounds) if back.bounds is not None else None
    fl = back.filtered
    bad_invalid, bad_stale = back.bad_invalid, back.bad_stale
    status, mon_alarms = front.status, front.mon_alarms
    thr = tuple(float(v) for v in pipe.thresholds)
    iface = pipe.interface
    names = {0: StreamState.OK, 1: StreamState.INVALID, 2: StreamState.STALE}
    # each tick's stream codes as the index of its distinct row (few: they change rarely)
    code_table, inverse = np.unique(np.column_stack([status[s] for s in iface.stream_names]),
                                    axis=0, return_inverse=True)
    code_rows = [tuple(r) for r in code_table.tolist()]
    code_ids: list[int] = inverse.reshape(-1).tolist()
    # the stream and component status of a tick are functions of its stream codes and
    # candidates, which change rarely: built once per distinct pair (read-only, shared, as
    # FdiCore does), and an empty mapping is one shared empty proxy
    statuses: dict[tuple[int, tuple[tuple[str, ...], ...]],
                   tuple[Mapping[str, StreamState], Mapping[str, ComponentState]]] = {}
    # published residuals: NaN where STALE or INVALID (the same floats as rl elsewhere)
    masked = _masked_rows(rl, bad_invalid | bad_stale) if rl and rl[0] else [()] * nt
    for k in range(nt):
        t = int(ticks[k]) / _NS
        o = det.step(t, rl[k], stale=stl[k], invalid=inv[k], monitors=mon_alarms[k],
                     thresholds=tl[k] if tl is not None else None,
                     filtered=fl[k] if fl is not None else None)
        key = (code_ids[k], o.candidates)
        pair = statuses.get(key)
        if pair is None:
            ss = {s: names[int(c)] for s, c in zip(iface.stream_names, code_rows[code_ids[k]],
                                                   strict=True)}
            pair = (MappingProxyType(ss),
                    MappingProxyType(component_status(ss, o.candidates, iface)))
            if len(statuses) < 1024:
                statuses[key] = pair
        resid = tuple(masked[k])
        fo = FdiOutput(stamp_s=t, residuals=resid,
                       thresholds=thr if tl is None else tuple(tl[k]),
                       states=o.states,
                       fired=o.fired, candidates=o.candidates,
                       support=MappingProxyType(dict(o.support)) if o.support else _NO_MAP,
                       stream_status=pair[0],
                       component_status=pair[1],
                       exonerated=MappingProxyType(dict(o.exonerated)) if o.exonerated
                       else _NO_MAP,
                       evidence=MappingProxyType(dict(o.evidence)) if o.evidence else _NO_MAP,
                       diagnoses=o.diagnoses, monitors=o.monitors,
                       episode_start=o.episode_start, history=o.history,
                       estimates=o.estimates)
        out.append(fo)
        if callback is not None:
            callback(fo)


def run_batch_shared(pipes: Sequence[Pipeline], streams: StreamArrays,
                     sinks: Sequence[Callable[[float, DetectorOutput], None]]) -> None:
    """Every pipeline over one recording in one pass over its samples: the stamp guard, the
    plausibility test, the glitch gate, the alignment on the tick grid and the monitors run
    once per group of pipelines with an equal :func:`front_key` (the campaign's
    configurations: one group), then each pipeline's filters and detector. ``sinks[i]``
    receives pipeline ``i``'s ``(tick stamp s, detector output)`` per tick, in order: the
    detector outputs that :func:`run_batch` wraps into its :class:`FdiOutput` (what a
    summary reads; :class:`~spacecraft_fdi.fdi.replay.SummaryBuilder` ``add_at``), without
    the per-tick stream and component status the summary does not read.

    Raises:
        ValueError: ``pipes`` and ``sinks`` of different lengths.
    """
    if len(pipes) != len(sinks):
        raise ValueError(f"run_batch_shared: {len(pipes)} pipelines but {len(sinks)} sinks")
    groups: dict[tuple[object, ...], list[int]] = {}
    for i, pipe in enumerate(pipes):
        groups.setdefault(front_key(pipe), []).append(i)
    for members in groups.values():
        lead = pipes[members[0]]
        cfg = lead.config
        used = used_streams(lead)
        segments, _counts = guard_streams(streams, used, jump_ns=round(cfg.max_time_jump_s * _NS),
                                          table=lead.interface.streams_table)
        dets = {i: pipes[i].make_detector() for i in members}
        iface = lead.interface
        for seg in segments:
            counts = {s: dict.fromkeys(iface.streams_table[s], 0) for s in iface.stream_names}
            front = front_end(lead, seg, used, counts)
            if not front.ticks.size:
                continue
            stamps = [t / _NS for t in front.ticks.tolist()]
            mon_alarms = front.mon_alarms
            for i in members:
                back = back_end(pipes[i], front)
                step, sink = dets[i].step, sinks[i]
                rl, stl, inv = back.r, back.stale, back.invalid
                tl = widened_rows(dets[i].thresholds, back.bounds) \
                    if back.bounds is not None else None
                fl = back.filtered
                if fl is not None:
                    for k, t in enumerate(stamps):
                        sink(t, step(t, rl[k], stale=stl[k], invalid=inv[k],
                                     monitors=mon_alarms[k],
                                     thresholds=tl[k] if tl is not None else None,
                                     filtered=fl[k]))
                elif tl is None:
                    for k, t in enumerate(stamps):
                        sink(t, step(t, rl[k], stale=stl[k], invalid=inv[k],
                                     monitors=mon_alarms[k]))
                else:
                    for k, t in enumerate(stamps):
                        sink(t, step(t, rl[k], stale=stl[k], invalid=inv[k],
                                     monitors=mon_alarms[k], thresholds=tl[k]))
