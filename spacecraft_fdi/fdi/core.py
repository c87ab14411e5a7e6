# SPDX-License-Identifier: Apache-2.0
"""``FdiCore``: stream alignment + residuals + detection + isolation, one code path.

The live ``fdi_node`` and offline ``replay`` both feed raw samples ``(stream, stamp_s, values)``
into :meth:`FdiCore.ingest` and get :class:`FdiOutput` objects back, one per evaluation tick.

Alignment (``docs/residuals.md`` section 3) is :class:`~spacecraft_fdi.fdi.aligner.
StreamAligner`'s: ticks on the absolute grid ``t_k = k / eval_rate_hz``, the watermark and the
``max_staleness_s`` rule for laggards, the dropped-sample policy (:func:`sample_mode`: use,
interpolate, MISSING, STALE), the stamp guard's duplicates, out-of-order stamps and segments
(``fdi/timeguard.py``). The core puts a front end before it (the stamp's type and range, the
plausibility ranges that turn a value into NaN, the glitch gate, ``detection/glitch.py``) and
turns each aligned tick into an output: the signals held for the filters (a STALE, MISSING or
non-finite signal holds its last good value; the residuals reading it are STALE or INVALID,
and after an outage stay INVALID for the filter warm-up time once its data is back), the
residuals, the channel monitors (fed every consumed raw sample), the detector and the
accommodation. ``max_staleness_s`` is :attr:`Pipeline.stale_ns`: the setting, raised to 1.5
nominal periods of the slowest stream the residuals read (its interface ``rate_hz``), so a
1 Hz thermistor beside 10 Hz streams is held between its samples, not STALE. A non-finite or
implausible value is counted (``stats['nan_samples']``, ``stats['implausible']``).

Restart (one rule for the live node and the replay): once every stream has gone STALE (a status
output of :meth:`FdiCore.stale_check`, run by the node's silence timer, found them so; in a
replay, :meth:`FdiCore.note_silence` at a silence in the log times), a sample stamped more
than ``max_staleness_s`` before the newest accepted stamp is a restarted source (a simulator
started again, a recorder replaying from the top): the core resets itself
(:meth:`FdiCore.reset`) before taking it, counted in ``stats['resets']``. Any other backward
stamp is ignored and counted (``fdi/timeguard.py``).

Example:
    >>> core = FdiCore(FdiConfig.default())
    >>> core.ingest("gyro", 0.0, (0.0, 0.0, 0.0))
    []
"""

from __future__ import annotations

import math
import numbers
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, cast

from spacecraft_fdi.contract import (
    ComponentState,
    FdiConfig,
    FdiOutput,
    Interface,
    ResidualState,
    StreamState,
    make_output,
)
from spacecraft_fdi.detection.glitch import StreamGate
from spacecraft_fdi.fdi.aligner import (
    INTERPOLATE,
    MISSING,
    PERIOD_WINDOW,
    STALE,
    USE,
    AlignedTick,
    StreamAligner,
    sample_mode,
)
from spacecraft_fdi.fdi.timeguard import ACCEPT, SEGMENT, StampGuard

if TYPE_CHECKING:
    from spacecraft_fdi.fdi.accommodation import Reconstructor
    from spacecraft_fdi.fdi.pipeline import Pipeline

__all__ = ["COMPONENT_STATES", "INTERPOLATE", "MISSING", "PERIOD_WINDOW", "STALE", "STATES",
           "USE", "FdiCore", "component_status", "sample_mode"]

STATES: tuple[ResidualState, ...] = tuple(ResidualState)
"""Residual states in code order (:class:`~spacecraft_fdi.contract.ResidualState`)."""

COMPONENT_STATES: tuple[ComponentState, ...] = tuple(ComponentState)
"""Component states (:class:`~spacecraft_fdi.contract.ComponentState`)."""

_NS = 1_000_000_000
_NO_MON: Mapping[str, str] = MappingProxyType({})
_NO_MAP: Mapping[str, Any] = MappingProxyType({})


class _Inlet:
    """One stream's front end before the aligner: width, plausibility ranges, glitch gate."""

    __slots__ = ("consumed", "consumes", "gate", "limits", "name", "rejected_at", "width")

    def __init__(self, name: str, width: int) -> None:
        self.name = name
        self.width = width
        self.gate: StreamGate | None = None
        """The stream's glitch gate (``detection/glitch.py``; ``None``: switched off)."""
        self.consumed = 0
        """Samples consumed by ticks (this segment), for the repeated-glitch alarm."""
        self.rejected_at: list[deque[int]] = [deque() for _ in range(width)]
        """Per channel: ``consumed`` numbers of its rejected samples still in the alarm
        window."""
        self.limits: tuple[tuple[float, ...], tuple[float, ...]] = ((), ())
        """Plausibility ``(lo, hi)`` per value (the pipeline's, set by the core)."""
        self.consumes = False
        """The core reads this stream's consumed samples (monitored channels, glitch gate):
        its samples carry ``(raw values, rejected flags)`` through the aligner."""


class FdiCore:
    """Streaming fault detection and isolation over raw stream samples.

    Args:
        config: What to evaluate (:class:`FdiConfig`).

    Raises:
        ConfigError: bad selection/threshold files or options.
        ModelError: bad model file.
        ResidualError: an ARR cannot be turned into a residual.
    """

    def __init__(self, config: FdiConfig) -> None:
        from spacecraft_fdi.fdi.pipeline import build_pipeline

        self._carried: dict[str, int] = {}
        """Counters of the states before the last :meth:`reset` (cumulative ``stats``)."""
        self._resets = 0
        self._start(config, build_pipeline(config))

    def _start(self, config: FdiConfig, pipe: Pipeline) -> None:
        """The state of a just-built core over ``pipe`` (:meth:`reset` runs it again)."""
        self.config = config
        self._pipe = pipe
        self._unestimated = 0       # of the detectors before the last clear_detection()
        self._newest_s: float | None = None     # newest accepted stamp (the restart rule)
        self._all_stale = False                 # the last status output had every stream STALE
        self.residual_ids: tuple[str, ...] = pipe.residual_ids
        self.faults: tuple[str, ...] = pipe.faults
        self.signature: Mapping[str, tuple[str, ...]] = MappingProxyType(dict(pipe.signature))
        self.residual_signals: Mapping[str, tuple[str, ...]] = MappingProxyType(
            dict(pipe.residual_signals))
        self.threshold_values: tuple[float, ...] = tuple(float(v) for v in pipe.thresholds)
        self._period_ns = round(_NS / config.eval_rate_hz)
        self._stale_ns = pipe.stale_ns     # max_staleness_s, or 1.5 periods of a slow stream
        iface = self.interface = pipe.interface
        table = iface.streams_table
        self._inlets = {s: _Inlet(s, len(v)) for s, v in table.items()}
        used = {iface.stream_of(n) for n in pipe.signals}
        self._used = frozenset(used)
        self._used_order = tuple(s for s in table if s in used)
        self._aligner = StreamAligner(
            {s: len(v) for s, v in table.items()}, self._used, period_ns=self._period_ns,
            stale_ns=self._stale_ns,
            guard=StampGuard(self._used, jump_ns=round(config.max_time_jump_s * _NS)))
        self._runner = pipe.bank.stream(engine=pipe.config.native)
        self._detector = pipe.make_detector()
        self._coeffs = bool(pipe.coefficients) and pipe.config.estimates
        """The estimator reads the filter states (signal-dependent coefficients)."""
        self._uses = pipe.uses
        nsig = len(pipe.signals)
        self._held_list = [0.0] * nsig
        self._have_list = [False] * nsig
        self._bad_sig = [0] * nsig          # 0 good, 1 invalid, 2 stale
        self._rewarm = [0] * nsig           # ticks of re-warm-up left after a data outage
        self._warmup_ticks = pipe.bank.warmup_ticks
        self._all_have = False
        self._steady = False    # the last tick left every signal good and nothing re-warming
        self._no_flags = [False] * len(pipe.residual_ids)
        self._sig_table = [(i, *iface.locate(n)) for i, n in enumerate(pipe.signals)]
        self._res_sigs = [[j for j in range(nsig) if pipe.uses[k, j]]
                          for k in range(len(pipe.residual_ids))]
        self._comp_cache: dict[object, Mapping[str, ComponentState]] = {}
        self._ticks = 0
        self._samples = 0
        # "samples" and "ticks" are counted in _samples and _ticks (the hot path), merged by stats;
        # "interpolated" and "missing" are the aligner's (their places keep the stats' order)
        self._stats: dict[str, int] = {"samples": 0, "nan_samples": 0, "implausible": 0,
                                       "unknown_stream": 0, "bad_width": 0, "bad_stamp": 0,
                                       "ticks": 0, "stale_ticks": 0, "interpolated": 0,
                                       "missing": 0, "spilled": 0, "unreconstructed": 0}
        self._adaptive = config.adaptive_thresholds and any(pipe.bank.nonlinear)
        self._last_out: FdiOutput | None = None
        self._last_preview: int | None = None
        self._monitors = pipe.make_monitors()
        # NO_DATA: a channel whose last frozen_samples raw values were all non-finite (a
        # dropped axis inside a stream that still arrives) names its unit like a monitor
        self._nodata = {m.signal: 0 for m in pipe.monitor_settings}
        self._nodata_any = False    # some run in _nodata is not 0
        self._nodata_limit = {m.signal: m.frozen_samples for m in pipe.monitor_settings}
        # accommodation (fdi/accommodation.py): reconstructed values of isolated faulty sensors;
        # routes need the residuals' calibrated noise, so none without a thresholds file
        self._recon: Reconstructor | None = None
        if pipe.threshold_file is not None:
            from spacecraft_fdi.fdi.accommodation import Reconstructor

            self._recon = Reconstructor(pipe)
        self._sig_bad_now: list[bool] | None = None
        self._mon_index: dict[str, list[tuple[int, str, Callable[[float], str]]]] = {}
        for name, b in self._inlets.items():
            b.limits = pipe.limits_of(name)
        # the robust front end (detection/glitch.py): one gate per stream
        gs = config.glitch
        self._glitch = gs if gs is not None and gs.enabled else None
        self._glitch_watch = False     # some channel has rejections in its alarm window
        self._withholding = False      # some gate holds samples for their median test
        if self._glitch is not None:
            for b in self._inlets.values():
                b.gate = StreamGate(self._glitch, b.width, self._stale_ns // 2)
        self._index_monitors()

    # -- public API -------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the state of a just-built core, over the same pipeline (no file is read
        again, nothing is derived again): alignment, filters, warm-up, monitors, glitch gates,
        the stamp guard and the detector all start afresh. The counters carry on
        (``stats`` is cumulative) and ``stats['resets']`` counts the resets. The restart rule
        (module docstring, "Restart") calls it; so may an adapter."""
        carried = dict(self.stats)
        self._start(self.config, self._pipe)
        self._resets += 1
        self._carried = {k: v for k, v in carried.items() if isinstance(v, int)}

    def clear_detection(self) -> None:
        """The operator's reset: clear every latched residual state, the sequential tests and
        the alarm episode (its evidence, candidates, diagnoses, history and estimates), as if
        detection had just started; the residual filters, the channel monitors, the glitch
        gates and the streams' state are kept, so nothing re-warms and a fault still present
        is found again from the next ticks. fdi_node's ``fdi/reset`` service calls it; a
        replay of a log that recorded a reset calls it at the same place in the samples
        (``BagSamples.resets``). Counted in ``stats['detection_resets']``."""
        est = self._detector.estimator
        if est is not None:         # cumulative like every counter: carried over the reset
            self._unestimated += est.no_estimate_count
        self._detector = self._pipe.make_detector()
        self._stats["detection_resets"] = self._stats.get("detection_resets", 0) + 1

    @property
    def resets(self) -> int:
        """How many times this core reset itself or was reset (:meth:`reset`)."""
        return self._resets

    @property
    def newest_stamp_s(self) -> float | None:
        """The newest accepted stamp (s), ``None`` before the first (and after a reset)."""
        return self._newest_s

    @property
    def pipeline(self) -> Pipeline:
        """What this core runs (:func:`~spacecraft_fdi.fdi.pipeline.build_pipeline`)."""
        return self._pipe

    @property
    def stats(self) -> Mapping[str, int]:
        """Counters: samples, nan_samples (non-finite or implausible), implausible (outside
        the signal's plausibility range), out_of_order, duplicate, time_jump (quarantined by
        the stamp guard), segments, bad_stamp (non-finite or beyond the int64 ns range),
        unknown_stream, bad_width, ticks, stale_ticks, interpolated and missing (stream-ticks
        of a used stream whose sample for the tick was dropped: bridged by interpolation, or
        INVALID), spilled (samples consumed before their tick because their stream's queue
        passed ``fdi/aligner.py``'s MAX_PENDING while no tick came), glitches (values
        rejected by the glitch gate, ``detection/glitch.py``), unreconstructed (ticks x
        signals where an isolated faulty sensor got no reconstructed value,
        ``fdi/accommodation.py``), resets (:meth:`reset`), loop_failures
        (residual-ticks INVALID because an algebraic loop's Newton iteration did not converge,
        ``residuals/compile.py``), unestimated (episode x fault pairs of the best diagnosis
        left without a size estimate because their signal-dependent coefficient stayed near
        0, ``fdi/estimation.py``)."""
        now = {**self._stats, "samples": self._samples, "ticks": self._ticks,
               **self._aligner.counts,
               "loop_failures": sum(self._runner.loop_failures),
               "unestimated": self._unestimated + (est.no_estimate_count if (
                   est := self._detector.estimator) is not None else 0),
               "glitches": sum(sum(b.gate.rejected) for b in
                               self._inlets.values() if b.gate is not None),
               **self._aligner.guard.counts}
        if self._carried:
            for k, v in self._carried.items():
                now[k] = now.get(k, 0) + v
        now["resets"] = self._resets
        return MappingProxyType(now)

    @property
    def glitches(self) -> Mapping[str, Mapping[str, int]]:
        """Per stream, per signal: values rejected by the glitch gate (``detection/
        glitch.py``; replaced by their window's median before the filters and monitors)."""
        table = self.interface.streams_table
        return MappingProxyType({
            name: MappingProxyType({sig: (b.gate.rejected[i] if b.gate is not None else 0)
                                    for i, sig in enumerate(table[name])})
            for name, b in self._inlets.items()})

    @property
    def stream_gaps(self) -> Mapping[str, Mapping[str, float]]:
        """Per stream: ``gaps`` (stamp intervals over 1.5 median periods), ``missing_samples``
        (periods lost in them) and ``period_s`` (the current median period; 0 before two
        samples), from the accepted samples' stamps; ``glitches`` (values the glitch gate
        rejected) and ``glitches[<signal>]`` per channel (:attr:`glitches`)."""
        gl = self.glitches
        al = self._aligner
        out: dict[str, Mapping[str, float]] = {}
        for name in al.streams:
            gaps, lost = al.gaps(name)
            period = al.period(name)
            out[name] = {"gaps": gaps, "missing_samples": lost,
                         "period_s": period / _NS if period is not None else 0.0,
                         "glitches": sum(gl[name].values()),
                         **{f"glitches[{sig}]": n for sig, n in gl[name].items()}}
        return MappingProxyType(out)

    @property
    def reconstructed_streams(self) -> tuple[str, ...]:
        """Streams that can carry a reconstructed sensor (``FdiOutput.reconstructed``,
        ``fdi/accommodation.py``), in interface order; empty without a thresholds file."""
        if self._recon is None:
            return ()
        have = set(self._recon.streams)
        return tuple(s for s in self.interface.stream_names if s in have)

    @property
    def signals(self) -> tuple[str, ...]:
        """Model signals the residuals read (from the streams)."""
        return self._pipe.signals

    def ingest(self, stream: str, stamp_s: float, values: Sequence[float]) -> list[FdiOutput]:
        """Accept one sample; return the outputs of the ticks it completed (possibly none).

        ``stream`` is a stream of the interface (``self.interface``); ``values`` its signals in
        order (unknown streams and wrong widths are counted and ignored, never raised: a live
        node must not crash on a bad message).
        """
        inlet = self._inlets.get(stream)
        if inlet is None:
            self._stats["unknown_stream"] += 1
            return []
        if len(values) != inlet.width:
            self._stats["bad_width"] += 1
            return []
        # a finite float in range passes the first test alone (the hot path: one type check
        # and a comparison, no ABC isinstance); anything else gets the full check
        if (type(stamp_s) is not float or not -9.2e9 < stamp_s < 9.2e9) and (
                isinstance(stamp_s, bool) or not isinstance(stamp_s, numbers.Real) or
                not math.isfinite(stamp_s) or abs(stamp_s) >= 9.2e9):
            self._stats["bad_stamp"] += 1
            return []
        if self._all_stale and self._newest_s is not None and \
                stamp_s < self._newest_s - self.config.max_staleness_s:
            self.reset()                            # a restarted source (module docstring)
            inlet = self._inlets[stream]
        ns = round(stamp_s * _NS)
        aligner = self._aligner
        verdict, released = aligner.screen(stream, ns, values)
        if verdict == ACCEPT:
            newest = self._newest_s
            if newest is None or stamp_s >= newest:
                self._newest_s = stamp_s
                self._all_stale = False
            return self._accept(inlet, ns, values)
        if verdict != SEGMENT:
            return []
        out = self.flush()
        self._new_segment()
        for s_name, s_ns, s_vals in released:
            if aligner.screen(s_name, s_ns, s_vals)[0] == ACCEPT:
                # the guard's payloads are the values given to ingest (checked there)
                out.extend(self._accept(self._inlets[s_name], s_ns,
                                        cast("Sequence[float]", s_vals)))
        return out

    def _accept(self, inlet: _Inlet, ns: int, values: Sequence[float]) -> list[FdiOutput]:
        """The front end (plausibility, glitch gate) of one accepted sample, then the
        aligner; the outputs of the ticks it completed."""
        lo, hi = inlet.limits
        raw = tuple(map(float, values))
        arr = raw
        finite = True
        # plausibility limits are finite (detection/limits.py): NaN and +-inf fail this test too
        for v, a, b in zip(raw, lo, hi):
            if not a <= v <= b:
                finite = False
                break
        if not finite:
            vals = []
            for v, a, b in zip(raw, lo, hi):
                if math.isfinite(v) and not a <= v <= b:
                    self._stats["implausible"] += 1
                    v = math.nan
                vals.append(v)
            arr = tuple(vals)
            self._stats["nan_samples"] += 1
        self._samples += 1
        gate = inlet.gate
        if gate is None:
            self._aligner.admit(inlet.name, ns, arr, finite,
                                (raw, None) if inlet.consumes else None)
            return self._run_ready()
        for r_ns, r_vals, rej, extra in gate.push(ns, arr, (finite, raw)):
            self._admit(inlet, r_ns, r_vals, extra[0], extra[1], rej)
        if gate.queue:
            self._withholding = True
        elif not self._withholding:
            return self._run_ready()
        # the arrival-lag bound: a sample withheld for its median test is decided with the
        # neighbours present once any stream is max_staleness_s past it
        self._withholding = False
        for other in self._inlets.values():
            g = other.gate
            if g is not None and g.queue and ns > g.queue[0][0] + self._stale_ns:
                for r_ns, r_vals, rej, extra in g.drain():
                    self._admit(other, r_ns, r_vals, extra[0], extra[1], rej)
            if g is not None and g.queue:
                self._withholding = True
        return self._run_ready()

    def _admit(self, inlet: _Inlet, ns: int, arr: tuple[float, ...], finite: bool,
               raw: tuple[float, ...], rejected: tuple[bool, ...] | None) -> None:
        """One sample past the glitch gate into the aligner."""
        if rejected is not None:
            # the monitors see the replacement too (rejected before filters and monitors)
            raw = tuple(a if r else v for v, a, r in zip(raw, arr, rejected, strict=True))
        # the monitors see the raw values (a value out of its range is their evidence)
        self._aligner.admit(inlet.name, ns, arr, finite,
                            (raw, rejected) if inlet.consumes else None)

    def _new_segment(self) -> None:
        """Restart alignment and filters as at start-up; the detector carries on."""
        self._aligner.new_segment()
        for b in self._inlets.values():
            b.consumed = 0
            for d in b.rejected_at:
                d.clear()
            if b.gate is not None:
                b.gate.reset()
        self._glitch_watch = False
        self._runner = self._pipe.bank.stream(engine=self._pipe.config.native)
        self._monitors = self._pipe.make_monitors()
        self._nodata = dict.fromkeys(self._nodata, 0)
        self._nodata_any = False
        self._index_monitors()
        n = len(self._held_list)
        self._held_list = [0.0] * n
        self._have_list = [False] * n
        self._bad_sig = [0] * n
        self._rewarm = [0] * n
        self._all_have = False
        self._steady = False

    def flush(self) -> list[FdiOutput]:
        """End of input: evaluate every tick up to the latest stamp of any stream."""
        for b in self._inlets.values():
            if b.gate is not None and b.gate.queue:
                for r_ns, r_vals, rej, extra in b.gate.drain():
                    self._admit(b, r_ns, r_vals, extra[0], extra[1], rej)
        take = self._aligner.take
        return [self._evaluate(take(t)) for t in self._aligner.remaining_ticks()]

    def note_silence(self, now_s: float) -> None:
        """What the node's silence timer tells the restart rule, without its status output:
        whether every stream would be STALE at ``now_s`` (its latest sample more than
        ``max_staleness_s`` old). The replay calls it where the log times show a silence
        (:func:`~spacecraft_fdi.fdi.batch.run_streaming` with ``arrivals``); the node's status
        outputs come from a wall-clock timer no recording can reproduce, so none is made."""
        self._all_stale = self._aligner.all_stale_at(round(now_s * _NS))

    def stale_check(self, now_s: float) -> list[FdiOutput]:
        """Live timer hook: a *status* output for the tick ``now_s - max_staleness_s`` when a
        read stream has gone silent. Replay never calls it (it runs :meth:`note_silence`).

        It does not consume ticks: the filters, detector and tick clock only move with data,
        so when inputs resume (a paused simulator whose stamps continue where they stopped,
        a link that was down for less than ``max_time_jump_s``) every tick is evaluated with
        its real samples, and outputs resume with the data. The status output (at most one
        per tick, and only past the last evaluated tick) says each stream's state at that
        time (``INVALID`` once a sample is overdue, ``STALE`` past ``max_staleness_s``),
        gives NaN for the residuals that read a silent stream, and otherwise repeats the
        last evaluated states (``docs/ros.md``).
        """
        al = self._aligner
        if not al.any_used_sample():
            return []
        limit = round(now_s * _NS) - self._stale_ns
        tick = (limit // self._period_ns) * self._period_ns
        nxt = al.next_tick
        if (nxt is not None and tick < nxt) or tick == self._last_preview:
            return []
        stream_status = al.silent_status(tick)
        if all(stream_status[s] is StreamState.OK for s in self._used_order):
            return []     # data is flowing: the ticks will come with it
        # every input silent past max_staleness_s: a stamp far back next is a restarted source
        self._all_stale = all(v is StreamState.STALE for v in stream_status.values())
        self._last_preview = tick
        prev = self._last_out
        n = len(self.residual_ids)
        states = list(prev.states) if prev is not None else [ResidualState.INVALID] * n
        resid = list(prev.residuals) if prev is not None else [math.nan] * n
        for k, sigs in enumerate(self._res_sigs):
            worst = ResidualState.OK
            for i in sigs:
                st = stream_status[self._sig_table[i][1]]
                if st is StreamState.STALE:
                    worst = ResidualState.STALE
                    break
                if st is StreamState.INVALID:
                    worst = ResidualState.INVALID
            if worst is not ResidualState.OK:
                states[k] = worst
                resid[k] = math.nan
        cands = prev.candidates if prev is not None else ()
        return [FdiOutput(
            stamp_s=tick / _NS, residuals=tuple(resid),
            thresholds=prev.thresholds if prev is not None else self.threshold_values,
            states=tuple(states), fired=prev.fired if prev is not None else (),
            candidates=cands, support=prev.support if prev is not None else {},
            stream_status=MappingProxyType(stream_status),
            component_status=MappingProxyType(component_status(stream_status, cands,
                                                               self.interface)),
            diagnoses=prev.diagnoses if prev is not None else (),
            monitors=prev.monitors if prev is not None else {},
            evidence=prev.evidence if prev is not None else {},
            exonerated=prev.exonerated if prev is not None else {},
            episode_start=prev.episode_start if prev is not None else None,
            history=prev.history if prev is not None else (),
            estimates=prev.estimates if prev is not None else {})]

    # -- internals --------------------------------------------------------------------------
    def _index_monitors(self) -> None:
        """Stream -> ``(position, signal, the channel monitor's update)`` of its monitored
        channels: the per-sample call goes straight to the channel's monitor (hot path); and
        the aligner's consumer of each stream whose consumed samples the core reads."""
        index: dict[str, list[tuple[int, str, Callable[[float], str]]]] = {}
        if self._monitors is not None:
            for sig in self._monitors.signals:
                st, pos = self.interface.locate(sig)
                index.setdefault(st, []).append((pos, sig, self._monitors.monitor(sig).update))
        self._mon_index = index
        for name, inlet in self._inlets.items():
            chans = index.get(name)
            inlet.consumes = bool(chans) or inlet.gate is not None
            self._aligner.set_consumer(
                name, self._consumer(inlet, chans or []) if inlet.consumes else None)

    def _consumer(self, inlet: _Inlet, chans: list[tuple[int, str, Callable[[float], str]]]
                  ) -> Callable[[Any], None]:
        """What a consumed sample of ``inlet``'s stream (its ``(raw values, rejected
        flags)``) does: the glitch alarm window, then each monitored channel's monitor and
        NO_DATA run, in stamp order."""
        isfinite = math.isfinite

        def consume(extra: tuple[tuple[float, ...], tuple[bool, ...] | None]) -> None:
            raw, rej = extra
            inlet.consumed += 1
            if rej is not None:
                for c, r in enumerate(rej):
                    if r:
                        inlet.rejected_at[c].append(inlet.consumed)
                self._glitch_watch = True
            if chans:
                runs = self._nodata
                for pos, sig, update in chans:
                    v = raw[pos]
                    update(v)
                    if not isfinite(v):
                        runs[sig] += 1
                        self._nodata_any = True
                    elif runs[sig]:
                        runs[sig] = 0

        return consume

    def _run_ready(self) -> list[FdiOutput]:
        ticks = self._aligner.ready()
        if not ticks:
            return []
        take = self._aligner.take
        return [self._evaluate(take(t)) for t in ticks]

    def _evaluate(self, at: AlignedTick) -> FdiOutput:
        """One aligned tick -> its output: the held signals, the residuals and their flags
        (the aligner's stream states and values), then :meth:`_finish`."""
        tick_ns = at.tick_ns
        stream_status = at.status
        values = at.values
        clean = at.clean
        mons = self._monitors
        if not clean and mons is not None:
            # a STALE stream's monitored channels restart (their next sample starts afresh)
            for name, chans in self._mon_index.items():
                if stream_status[name] is StreamState.STALE:
                    for _pos, sig, _update in chans:
                        mons.reset(sig)
        if clean and self._steady:
            # steady state (every signal good now and at the last tick, every filter past its
            # re-warm-up): what the general path below gives, without its per-signal tests
            held = self._held_list = [values[st][pos]  # type: ignore[index]
                                      for _i, st, pos in self._sig_table]
            rl = self._runner.step(held, None)
            warm = self._runner.warm_list
            resid = rl
            stale_r = self._no_flags
            invalid_r = self._no_flags if self._runner.all_warm else [not w for w in warm]
            self._sig_bad_now = None
            return self._finish(tick_ns, stream_status, rl, resid, stale_r, invalid_r)
        held = self._held_list
        have = self._have_list
        bad_sig = self._bad_sig
        any_stale = False
        rewarm = self._rewarm
        cold_sig = [False] * len(held)
        for i, stream, pos in self._sig_table:
            st = stream_status[stream]
            if st is StreamState.STALE:
                bad_sig[i] = 2
                any_stale = True
                rewarm[i] = self._warmup_ticks
                continue
            vals = values[stream]
            if vals is None:
                bad_sig[i] = 1
                rewarm[i] = self._warmup_ticks
                continue
            if rewarm[i]:
                cold_sig[i] = True
                rewarm[i] -= 1
            v = vals[pos]
            if st is StreamState.OK or math.isfinite(v):
                held[i] = v
                have[i] = True
                bad_sig[i] = 0
            else:
                # non-finite or implausible: like a dropout, the residuals reading it re-warm
                # once good values are back (the held-value transient is masked)
                bad_sig[i] = 1
                rewarm[i] = self._warmup_ticks
        for i, h in enumerate(have):
            if not h and bad_sig[i] == 0:
                bad_sig[i] = 1
        any_cold = any(cold_sig)
        self._sig_bad_now = [b != 0 or c for b, c in zip(bad_sig, cold_sig, strict=True)]
        if any_stale:
            self._stats["stale_ticks"] += 1
        if self._all_have:
            rl = self._runner.step(held, None)
        else:
            self._all_have = all(have)
            rl = self._runner.step(held, have)
        self._steady = self._all_have and not any(bad_sig) and not any(rewarm)
        warm = self._runner.warm_list
        nres = len(rl)
        stale_r = [False] * nres
        invalid_r = [False] * nres
        resid = list(rl)
        nan = float("nan")
        for k, sigs in enumerate(self._res_sigs):
            worst = 0
            for i in sigs:
                if bad_sig[i] > worst:
                    worst = bad_sig[i]
            if worst == 2:
                stale_r[k] = True
                resid[k] = nan
            elif worst == 1:
                invalid_r[k] = True
                resid[k] = nan
            elif not warm[k] or (any_cold and any(cold_sig[i] for i in sigs)):
                invalid_r[k] = True
        return self._finish(tick_ns, stream_status, rl, resid, stale_r, invalid_r)

    def _glitch_alarms(self, alarms: Mapping[str, str]) -> Mapping[str, str]:
        """``alarms`` with ``NOISE_HIGH`` for each channel with ``alarm_count`` rejected
        samples among its last ``alarm_window`` consumed ones (a monitor's own alarm on the
        channel wins; NO_DATA is added after)."""
        gs = self._glitch
        assert gs is not None
        found: dict[str, str] | None = None
        watch = False
        for name, b in self._inlets.items():
            low = b.consumed - gs.alarm_window
            for c, when in enumerate(b.rejected_at):
                while when and when[0] <= low:
                    when.popleft()
                if when:
                    watch = True
                    if len(when) >= gs.alarm_count:
                        sig = self.interface.streams_table[name][c]
                        if sig not in alarms:
                            if found is None:
                                found = dict(alarms)
                            found[sig] = "NOISE_HIGH"
        self._glitch_watch = watch
        return found if found is not None else alarms

    def _finish(self, tick_ns: int, stream_status: dict[str, StreamState], rl: list[float],
                resid: list[float], stale_r: list[bool], invalid_r: list[bool]) -> FdiOutput:
        """The tick's detection and output, from its residuals (``rl``; ``resid`` with NaN
        where a residual is STALE or INVALID) and their flags."""
        mons = self._monitors
        bounds = self._runner.bounds if self._adaptive else None
        alarms: Mapping[str, str] = _NO_MON
        if mons is not None or self._glitch_watch:
            alarms = mons.alarms if mons is not None else _NO_MON
            if self._glitch_watch:
                alarms = self._glitch_alarms(alarms)
            if self._nodata_any:     # some channel has had a non-finite value: count its run
                lost = [sig for sig, n in self._nodata.items() if n >= self._nodata_limit[sig]]
                self._nodata_any = any(self._nodata.values())
                if lost:
                    alarms = {**alarms, **{sig: "NO_DATA" for sig in lost}}
        out = self._detector.step(tick_ns / _NS, rl, stale=stale_r, invalid=invalid_r,
                                  monitors=alarms, bounds=bounds,
                                  filtered=self._runner.filtered if self._coeffs else None)
        self._ticks += 1
        key = (tuple(stream_status.values()), out.candidates)
        comp = self._comp_cache.get(key)
        if comp is None:
            comp = MappingProxyType(component_status(stream_status, out.candidates,
                                                     self.interface))
            if len(self._comp_cache) < 1024:
                self._comp_cache[key] = comp
        recon: Mapping[str, Any] = _NO_MAP
        if self._recon is not None:
            recon = self._recon.step(tick_ns / _NS, rl, self._runner.warm_list,
                                     self._sig_bad_now, self._held_list,
                                     self._runner.filtered, out.candidates,
                                     out.episode_start)
            if recon:
                missing = sum(1 for r in recon.values() if r.value is None)
                if missing:
                    self._stats["unreconstructed"] += missing
                recon = MappingProxyType(dict(recon))
        self._last_out = fo = make_output(
            stamp_s=tick_ns / _NS,
            residuals=tuple(resid),
            thresholds=self.threshold_values if bounds is None else
            tuple(self._detector.current_thresholds),
            states=out.states,
            fired=out.fired,
            candidates=out.candidates,
            support=MappingProxyType(dict(out.support)) if out.support else _NO_MAP,
            stream_status=MappingProxyType(stream_status),
            component_status=comp,
            exonerated=MappingProxyType(dict(out.exonerated)) if out.exonerated else _NO_MAP,
            evidence=MappingProxyType(dict(out.evidence)) if out.evidence else _NO_MAP,
            diagnoses=out.diagnoses,
            monitors=out.monitors,
            episode_start=out.episode_start,
            history=out.history,
            estimates=out.estimates,
            reconstructed=recon,
        )
        return fo


def component_status(stream_status: Mapping[str, str],
                     candidates: tuple[tuple[str, ...], ...],
                     interface: Interface) -> dict[str, ComponentState]:
    """Component -> state: FAULT (sole candidate), SUSPECT (in a candidate group with others),
    else its stream's STALE/INVALID, else OK (the interface's components)."""
    # a unit's sensor hypothesis (``f_w1.sensor``) is that unit too
    flat = [f.split(".", 1)[0] for g in candidates for f in g]
    out: dict[str, ComponentState] = {}
    for c in interface.components:
        st = (stream_status.get(interface.stream_of(c.signal), StreamState.OK) if c.signal
              else StreamState.OK)    # a process fault's unit has no stream of its own
        if c.fault in flat:
            out[c.name] = ComponentState.FAULT if set(flat) == {c.fault} \
                else ComponentState.SUSPECT
        elif st != StreamState.OK:
            out[c.name] = ComponentState(st)
        else:
            out[c.name] = ComponentState.OK
    return out
