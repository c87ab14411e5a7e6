# SPDX-License-Identifier: Apache-2.0
"""``StreamAligner``: asynchronous stream samples -> aligned ticks on the absolute grid.

The alignment of ``docs/residuals.md`` section 3, stated once, for both engines: the streaming
:class:`StreamAligner` (``FdiCore`` feeds it sample by sample, live and in replay) and the
vectorised :func:`align_arrays` / :func:`tick_grid` / :func:`sample_periods` (the batch engine,
``fdi/batch.py``, over a whole recording). ``test/fdi/test_fdi_aligner.py`` runs one against the
other. The aligner knows stamps, values and streams only: nothing of residuals, detection or
ROS.

The rules (stamps in integer nanoseconds):

* **Grid.** Ticks lie on ``t_k = k * period_ns``; the first is the first grid point at or after
  the earliest first stamp of the *used* streams (those the caller reads; others are aligned
  but never hold the clock back).
* **Readiness** (:meth:`StreamAligner.ready`). Tick ``t`` is handed out once every used stream
  has a sample stamped ``>= t`` (watermark), or once some used stream is more than
  ``stale_ns`` past ``t`` and every laggard's value at ``t`` is *decided*: a sample at ``t``,
  STALE, or no bridging sample can still come (another stream is ``2 stale_ns`` past the
  laggard's latest sample: the arrival-lag bound).
* **Value at a tick** (:meth:`StreamAligner.take`). Each stream contributes its latest sample
  ``p <= t``. Older than ``t - stale_ns`` (or none): STALE. For a used stream,
  :func:`sample_mode` applies the dropped-sample policy with the stream's own period ``P``
  (the median of its last :data:`PERIOD_WINDOW` stamp intervals; ``stale_ns`` at its first
  sample): USE ``p``, INTERPOLATE linearly to the next sample ``n`` (``n - p <= stale_ns``;
  counted ``interpolated``) or MISSING (INVALID, no value; counted ``missing``). A sample
  with a non-finite value (``finite=False``) makes the stream INVALID for the tick but its
  values are still handed out (the caller decides per signal).
* **Stamps** (:meth:`StreamAligner.screen`, the stamp guard of ``fdi/timeguard.py``).
  Duplicates and out-of-order stamps within a stream are ignored and counted; a jump by more
  than the guard's ``jump_ns`` is quarantined until a majority of the used streams agree,
  then a new *segment* starts: the caller takes the old segment's last ticks
  (:meth:`StreamAligner.remaining`), calls :meth:`StreamAligner.new_segment` and feeds the
  released samples again.
* **Silence** (:meth:`StreamAligner.silent_status`, :meth:`StreamAligner.all_stale_at`): each
  stream's state at a time without new samples (OK within 1.5 periods of its latest sample,
  INVALID after, STALE past ``stale_ns``).

The caller-facing samples carry an opaque ``extra`` (``FdiCore``: the raw values for the
channel monitors and the glitch gate's rejections) handed to the stream's *consumer*
(:meth:`StreamAligner.set_consumer`) when a tick consumes the sample, in stamp order.
:meth:`StreamAligner.push` composes screen, admit, ready and take for a caller with no front
end of its own (tests, tools).

**Bounded pending.** A stream's unconsumed samples wait for the ticks, and ticks wait for the
used streams: a stream that floods while every used stream is silent (none has delivered
yet, or the clock is held) would queue without bound. Past :data:`MAX_PENDING` samples the
oldest is *spilled*: consumed as a tick would consume it (its consumer runs, in stamp order,
so the channel monitors still see every sample), and counted (``counts["spilled"]``). No
sample a tick will still need is lost: a tick reads only its stream's latest sample at or
before it, and the spilled ones are the oldest.

Example:
    >>> from spacecraft_fdi.fdi.timeguard import StampGuard
    >>> P = 100_000_000
    >>> al = StreamAligner({"a": 1, "b": 1}, ("a", "b"), period_ns=P, stale_ns=5 * P,
    ...                    guard=StampGuard(("a", "b"), jump_ns=60 * 10**9))
    >>> al.push("a", 0, (1.0,)), al.push("a", P, (2.0,))
    ([], [])
    >>> [(t.tick_ns, dict(t.values)) for t in al.push("b", P, (5.0,))]
    [(0, {'a': (1.0,), 'b': None}), (100000000, {'a': (2.0,), 'b': (5.0,)})]
    >>> al.push("b", 2 * P, (6.0,))      # a at P still; the watermark waits for it
    []
    >>> [str(s) for s in al.remaining()[0].status.values()]
    ['OK', 'OK']
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from spacecraft_fdi.contract import StreamState
from spacecraft_fdi.errors import MessageError, UnknownNameError
from spacecraft_fdi.fdi.timeguard import ACCEPT, SEGMENT, StampGuard

MAX_PENDING = 65536
"""Unconsumed samples a stream may hold before its oldest is spilled (module docstring,
"Bounded pending"): ~11 min at 100 Hz, 65 s at 1 kHz, far beyond the staleness window the
ticks wait at most in normal operation."""
PERIOD_WINDOW = 9
"""Stamp intervals (the latest ones, up to and including a sample's) whose median is the
stream's sample period ``P`` at that sample. A stream's first sample has no period yet; it gets
``P = max_staleness_s`` (nothing can be judged missing before the second sample)."""

USE, INTERPOLATE, MISSING, STALE = 0, 1, 2, 3
"""Modes of :func:`sample_mode`."""

_OK, _INVALID, _STALE = StreamState.OK, StreamState.INVALID, StreamState.STALE
_NO_TICKS: list[int] = []


def sample_mode(age_ns: int, gap_ns: int | None, period_ns: int, stale_ns: int) -> int:
    """How a stream's value at a tick is formed (the dropped-sample policy, both engines).

    Args:
        age_ns: Tick minus the stamp of the stream's latest sample at or before it (ns).
        gap_ns: Stamp interval from that sample to the stream's next one when it is at most
            ``stale_ns``, else ``None`` (no usable next sample: stopped, or a long gap) (ns).
        period_ns: The stream's sample period ``P`` at that sample (ns).
        stale_ns: ``max_staleness_s`` (ns).

    Returns:
        ``USE`` the latest sample (at the tick, or no sample missing), ``INTERPOLATE`` between
        it and the next, ``MISSING`` (INVALID: a sample is missing, nothing later to bridge
        with) or ``STALE``.

    Example:
        >>> P = 100_000_000
        >>> cases = ((0, P), (P, 2 * P), (2 * P, None), (6 * P, None))
        >>> [sample_mode(a, g, P, 5 * P) for a, g in cases]
        [0, 1, 2, 3]
    """
    if age_ns > stale_ns:
        return STALE
    if 10 * age_ns <= period_ns:
        return USE
    if gap_ns is not None:
        return USE if 2 * gap_ns <= 3 * period_ns else INTERPOLATE
    return USE if 2 * age_ns <= 3 * period_ns else MISSING


Sample = tuple[int, tuple[float, ...], bool, int, Any]
"""``(stamp_ns, values, finite, period_ns, extra)`` as the aligner holds it."""


class AlignedTick:
    """One tick handed out by :meth:`StreamAligner.take`.

    Attributes:
        tick_ns: The tick (ns, on the grid).
        status: Stream -> OK, INVALID (a sample missing, or a non-finite value) or STALE, in
            the aligner's stream order.
        values: Stream -> its values at the tick (the held sample, or interpolated), ``None``
            when STALE or MISSING.
        modes: Stream -> :func:`sample_mode` result (``USE`` for an unused stream unless
            STALE).
        ages_ns: Stream -> tick minus the stamp of its latest sample at or before it (ns),
            ``None`` without one.
        clean: Every stream OK with its own sample (``USE``): the caller's fast path.
    """

    __slots__ = ("ages_ns", "clean", "modes", "status", "tick_ns", "values")

    def __init__(self, tick_ns: int, status: dict[str, StreamState],
                 values: dict[str, tuple[float, ...] | None], modes: dict[str, int],
                 ages_ns: dict[str, int | None], clean: bool) -> None:
        self.tick_ns, self.status, self.values = tick_ns, status, values
        self.modes, self.ages_ns, self.clean = modes, ages_ns, clean

    def __repr__(self) -> str:
        states = ", ".join(f"{k}: {v!s}" for k, v in self.status.items())
        return f"AlignedTick({self.tick_ns}, {{{states}}})"


class _Stream:
    """One stream's samples not yet consumed by a tick (at most :data:`MAX_PENDING`)."""

    __slots__ = ("consumer", "current", "first_ns", "gaps", "intervals", "last_ns",
                 "last_period", "name", "pending", "used", "width")

    def __init__(self, name: str, width: int, used: bool) -> None:
        self.name = name
        self.width = width
        self.used = used
        self.pending: deque[Sample] = deque()
        self.current: Sample | None = None
        self.consumer: Callable[[Any], None] | None = None
        self.last_ns: int | None = None                       # latest admitted stamp
        self.first_ns: int | None = None
        self.intervals: deque[int] = deque(maxlen=PERIOD_WINDOW)
        self.last_period = 0
        self.gaps = [0, 0]      # stamp intervals over 1.5 periods, periods lost in them

    def clear(self) -> None:
        self.pending.clear()
        self.current = None
        self.last_ns = self.first_ns = None
        self.intervals.clear()
        self.last_period = 0


class StreamAligner:
    """The streaming alignment of the module docstring.

    Args:
        streams: Stream -> number of values per sample, in output order.
        used: The streams that drive the clock and get the dropped-sample policy.
        period_ns: Tick period (``1 / eval_rate_hz``, ns).
        stale_ns: ``max_staleness_s`` (ns).
        guard: The stamp guard (:class:`~spacecraft_fdi.fdi.timeguard.StampGuard`; its
            ``used`` should be ``used``). It lives as long as the aligner: a new segment keeps
            it.

    Raises:
        UnknownNameError: a used stream that is not one of ``streams``.
    """

    def __init__(self, streams: Mapping[str, int], used: Iterable[str], *, period_ns: int,
                 stale_ns: int, guard: StampGuard) -> None:
        used = frozenset(used)
        unknown = sorted(used - set(streams))
        if unknown:
            raise UnknownNameError(f"StreamAligner: used stream(s) {unknown} not among the "
                                   f"streams {list(streams)}")
        self.period_ns = int(period_ns)
        self.stale_ns = int(stale_ns)
        self.guard = guard
        self._streams = {s: _Stream(s, int(w), s in used) for s, w in streams.items()}
        self._wm = [b for b in self._streams.values() if b.used]
        self._next_tick: int | None = None
        self.counts = {"interpolated": 0, "missing": 0, "spilled": 0}
        """Stream-ticks of a used stream whose sample was dropped: bridged by interpolation,
        or MISSING (INVALID); samples consumed before their tick because their stream's
        pending queue was full (``spilled``, module docstring "Bounded pending")."""

    # -- the state ----------------------------------------------------------------------------
    @property
    def streams(self) -> tuple[str, ...]:
        """The streams, in output order."""
        return tuple(self._streams)

    @property
    def next_tick(self) -> int | None:
        """The next tick to hand out (ns); ``None`` before the clock starts (each segment)."""
        return self._next_tick

    def width(self, stream: str) -> int:
        """Values per sample of ``stream`` (``KeyError`` for an unknown one)."""
        return self._streams[stream].width

    def last_stamp(self, stream: str) -> int | None:
        """``stream``'s latest admitted stamp (ns) this segment, ``None`` before its first."""
        return self._streams[stream].last_ns

    def period(self, stream: str) -> int | None:
        """``stream``'s current median sample period (ns), ``None`` before two samples."""
        b = self._streams[stream]
        return b.last_period if b.intervals else None

    def gaps(self, stream: str) -> tuple[int, int]:
        """``(gaps, missing_samples)`` of ``stream`` since the aligner was built: stamp
        intervals over 1.5 median periods, and the periods lost in them."""
        g = self._streams[stream].gaps
        return g[0], g[1]

    def set_consumer(self, stream: str, consumer: Callable[[Any], None] | None) -> None:
        """Call ``consumer(extra)`` for each of ``stream``'s samples as a tick consumes it (in
        stamp order); ``None``: no call. A new segment keeps it."""
        self._streams[stream].consumer = consumer

    # -- samples in ---------------------------------------------------------------------------
    def screen(self, stream: str, stamp_ns: int, payload: object = None
               ) -> tuple[str, Sequence[tuple[str, int, object]]]:
        """The stamp guard's verdict on a sample (``StampGuard.accept``): ``accept`` (then
        :meth:`admit` it), ``reject`` / ``quarantine`` (drop it), or ``segment`` (take
        :meth:`remaining`, call :meth:`new_segment`, then screen and admit the released
        ``(stream, stamp_ns, payload)`` in order)."""
        return self.guard.accept(stream, stamp_ns, payload)

    def admit(self, stream: str, stamp_ns: int, values: tuple[float, ...], finite: bool = True,
              extra: Any = None) -> None:
        """Queue one sample the guard accepted (``finite``: every value finite and plausible;
        ``extra`` goes to the stream's consumer when a tick consumes it): its stream's period
        and gap count, then pending."""
        buf = self._streams[stream]
        last = buf.last_ns
        iv = buf.intervals
        if last is not None:
            step = stamp_ns - last
            if iv and 2 * step > 3 * buf.last_period:
                # a gap in this stream's own sample sequence (stamps vs its median period)
                g = buf.gaps
                g[0] += 1
                g[1] += max(0, round(step / max(buf.last_period, 1)) - 1)
            iv.append(step)
            period = sorted(iv)[len(iv) // 2]
        else:
            period = sorted(iv)[len(iv) // 2] if iv else self.stale_ns
            buf.first_ns = stamp_ns
        buf.last_ns = stamp_ns
        buf.last_period = period
        pend = buf.pending
        pend.append((stamp_ns, values, finite, period, extra))
        if len(pend) > MAX_PENDING:         # module docstring, "Bounded pending"
            got = buf.current = pend.popleft()
            if buf.consumer is not None:
                buf.consumer(got[4])
            self.counts["spilled"] += 1

    def new_segment(self) -> None:
        """Restart the alignment as at start-up (a new segment): pending samples, periods and
        the clock go; the guard, the gap counts, ``counts`` and the consumers stay."""
        for b in self._streams.values():
            b.clear()
        self._next_tick = None

    # -- ticks out ----------------------------------------------------------------------------
    def _init_clock(self) -> None:
        if self._next_tick is None:
            firsts = [b.first_ns for b in self._wm if b.first_ns is not None] or [
                b.first_ns for b in self._streams.values() if b.first_ns is not None]
            first = min(firsts)
            self._next_tick = -((-first) // self.period_ns) * self.period_ns

    def ready(self) -> list[int]:
        """The ticks that can be handed out now, in order (none consumed: :meth:`take` each)."""
        lasts = [b.last_ns for b in self._wm]
        if None in lasts:
            known = [x for x in lasts if x is not None]
            if not known:
                return _NO_TICKS
            low = None
        else:
            known = lasts  # type: ignore[assignment]
            low = min(known)
        newest = max(known)
        if self._next_tick is None:
            if low is None and newest <= min(known) + self.stale_ns:
                return _NO_TICKS
            self._init_clock()
        t = self._next_tick
        assert t is not None
        out: list[int] | None = None
        # watermark: every stream has reached t; or the lagging ones are decided
        while (low is not None and low >= t) or (newest > t + self.stale_ns and
                                                 self._decided(t, newest)):
            if out is None:
                out = [t]
            else:
                out.append(t)
            t += self.period_ns
        return out if out is not None else _NO_TICKS

    def _decided(self, t: int, newest: int) -> bool:
        """Whether every stream behind ``t`` has a known value mode at ``t``: a sample at ``t``,
        STALE, or no next sample within ``stale_ns`` of its latest one can still come
        (another stream is ``2 stale_ns`` past it: the arrival-lag bound)."""
        stale = self.stale_ns
        for b in self._wm:
            last = b.last_ns
            if last is None or last >= t:
                continue
            age = t - last
            if age > stale or 10 * age <= b.last_period or newest > last + 2 * stale:
                continue
            return False
        return True

    def remaining(self) -> list[AlignedTick]:
        """End of input (or of a segment): every tick up to the latest stamp of any used
        stream, taken."""
        return [self.take(t) for t in self.remaining_ticks()]

    def remaining_ticks(self) -> list[int]:
        """The ticks :meth:`remaining` takes (not consumed: :meth:`take` each)."""
        latest = max((b.last_ns for b in self._wm if b.last_ns is not None), default=None)
        if latest is None:
            return _NO_TICKS
        self._init_clock()
        t = self._next_tick
        assert t is not None
        return list(range(t, latest + 1, self.period_ns))

    def take(self, tick_ns: int) -> AlignedTick:
        """Consume the samples up to ``tick_ns`` (their consumers are called) and hand out the
        tick; the clock moves on to ``tick_ns + period_ns``."""
        status: dict[str, StreamState] = {}
        values: dict[str, tuple[float, ...] | None] = {}
        modes: dict[str, int] = {}
        ages: dict[str, int | None] = {}
        stale_ns = self.stale_ns
        counts = self.counts
        clean = True        # every stream at this tick: its own sample, all finite (USE, OK)
        for name, buf in self._streams.items():
            pend = buf.pending
            if pend and pend[0][0] <= tick_ns:
                fn = buf.consumer
                if fn is None:
                    while pend and pend[0][0] <= tick_ns:
                        buf.current = pend.popleft()
                else:
                    while pend and pend[0][0] <= tick_ns:
                        got = buf.current = pend.popleft()
                        fn(got[4])
            cur = buf.current
            if cur is None:
                status[name] = _STALE
                values[name] = None
                modes[name] = STALE
                ages[name] = None
                clean = False
                continue
            age = ages[name] = tick_ns - cur[0]
            if age > stale_ns:
                status[name] = _STALE
                values[name] = None
                modes[name] = STALE
                clean = False
                continue
            mode = USE
            if buf.used and 10 * age > cur[3]:     # not at the tick: sample_mode decides
                nxt = pend[0] if pend and pend[0][0] - cur[0] <= stale_ns else None
                mode = sample_mode(age, None if nxt is None else nxt[0] - cur[0],
                                   cur[3], stale_ns)
            modes[name] = mode
            if mode == USE:
                values[name] = cur[1]
                if cur[2]:
                    status[name] = _OK
                else:
                    status[name] = _INVALID
                    clean = False
            elif mode == INTERPOLATE:
                assert nxt is not None
                w = float(tick_ns - cur[0]) / float(nxt[0] - cur[0])
                v = tuple(a + (b - a) * w for a, b in zip(cur[1], nxt[1], strict=True))
                values[name] = v
                clean = False
                status[name] = _OK if all(map(math.isfinite, v)) else _INVALID
                counts["interpolated"] += 1
            else:
                values[name] = None
                clean = False
                status[name] = _INVALID
                counts["missing"] += 1
        self._next_tick = tick_ns + self.period_ns
        return AlignedTick(tick_ns, status, values, modes, ages, clean)

    # -- silence ------------------------------------------------------------------------------
    def silent_status(self, tick_ns: int) -> dict[str, StreamState]:
        """Each stream's state at ``tick_ns`` from its latest admitted sample alone (no
        sample consumed, nothing counted): OK at or within 1.5 periods of it, INVALID later
        (a sample overdue), STALE past ``stale_ns`` or without one."""
        out: dict[str, StreamState] = {}
        for name, buf in self._streams.items():
            last = buf.last_ns
            if last is None or tick_ns - last > self.stale_ns:
                out[name] = _STALE
            elif 10 * (tick_ns - last) <= buf.last_period or \
                    2 * (tick_ns - last) <= 3 * max(buf.last_period, 1):
                out[name] = _OK
            else:
                out[name] = _INVALID
        return out

    def all_stale_at(self, now_ns: int) -> bool:
        """Some stream has a sample and every stream's latest is more than ``stale_ns`` older
        than ``now_ns`` (or it has none)."""
        bufs = self._streams.values()
        return any(b.last_ns is not None for b in bufs) and all(
            b.last_ns is None or now_ns - b.last_ns > self.stale_ns for b in bufs)

    def any_used_sample(self) -> bool:
        """Whether some used stream has a sample this segment."""
        return any(b.last_ns is not None for b in self._wm)

    # -- the whole chain, for a caller without a front end of its own -------------------------
    def push(self, stream: str, stamp_ns: int, values: Sequence[float]) -> list[AlignedTick]:
        """Screen and admit one sample (non-finite values make it INVALID); return the ticks
        it completed, taken (a new segment: the old one's last ticks first).

        Raises:
            UnknownNameError: ``stream`` is not one of the aligner's.
            MessageError: ``values`` of the wrong width.
        """
        buf = self._streams.get(stream)
        if buf is None:
            raise UnknownNameError(f"StreamAligner.push: stream {stream!r} is not one of "
                                   f"{list(self._streams)}")
        if len(values) != buf.width:
            raise MessageError(f"StreamAligner.push: stream {stream!r} has {buf.width} "
                               f"value(s), got {len(values)}")
        verdict, released = self.screen(stream, int(stamp_ns), values)
        if verdict == ACCEPT:
            return self._admit_and_take(stream, int(stamp_ns), values)
        if verdict != SEGMENT:
            return []
        out = self.remaining()
        self.new_segment()
        for s, ns, v in released:
            if self.screen(s, ns, v)[0] == ACCEPT:
                out.extend(self._admit_and_take(s, ns, v))   # type: ignore[arg-type]
        return out

    def _admit_and_take(self, stream: str, ns: int, values: Sequence[float]
                        ) -> list[AlignedTick]:
        vals = tuple(map(float, values))
        self.admit(stream, ns, vals, all(map(math.isfinite, vals)))
        return [self.take(t) for t in self.ready()]


# -- the same rules over whole arrays (the batch engine) --------------------------------------
def tick_grid(first_ns: Sequence[int], last_ns: Sequence[int], period_ns: int) -> np.ndarray:
    """A segment's ticks (ns, int64): from the first grid point at or after the earliest
    first stamp of the used streams (``first_ns``) to the latest stamp (``last_ns``), as
    :class:`StreamAligner` hands them out over the same samples (empty without any)."""
    if not len(first_ns):
        return np.zeros(0, dtype=np.int64)
    t0 = -((-int(min(first_ns))) // period_ns) * period_ns
    last = int(max(last_ns))
    if last < t0:
        return np.zeros(0, dtype=np.int64)
    return np.arange(t0, last + 1, period_ns, dtype=np.int64)


def sample_periods(stamps_ns: np.ndarray, default_ns: int) -> np.ndarray:
    """Per sample: the median of the stream's last :data:`PERIOD_WINDOW` stamp intervals up to
    that sample (the upper median of fewer at the start; ``default_ns`` for the first sample),
    as :meth:`StreamAligner.admit` computes it (ns, int64)."""
    st = np.asarray(stamps_ns, dtype=np.int64)
    n = st.size
    out = np.full(n, default_ns, dtype=np.int64)
    d = np.diff(st)
    for i in range(1, min(n, PERIOD_WINDOW)):
        w = np.sort(d[:i])
        out[i] = w[i // 2]
    if n > PERIOD_WINDOW:
        win = np.lib.stride_tricks.sliding_window_view(d, PERIOD_WINDOW)
        out[PERIOD_WINDOW:] = np.sort(win, axis=1)[:, PERIOD_WINDOW // 2]
    return out


def align_arrays(st: np.ndarray, vals: np.ndarray, ticks: np.ndarray, *, stale_ns: int,
                 default_period_ns: int, dropped_policy: bool
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One stream's values at the ticks and its status code (0 OK, 1 INVALID, 2 STALE), with
    the masks of interpolated and missing ticks: :meth:`StreamAligner.take` over a whole
    segment (vectorised :func:`sample_mode`; ``st`` strictly increasing, the guard's accepted
    stamps; ``dropped_policy``: a used stream)."""
    nt = ticks.size
    n = st.size
    idx = np.searchsorted(st, ticks, side="right") - 1
    ok = idx >= 0
    ic = np.where(ok, idx, 0)
    age = np.where(ok, ticks - (st[ic] if n else 0), 0)
    live = ok & (age <= stale_ns)
    use = live.copy()
    interp = np.zeros(nt, dtype=bool)
    missing = np.zeros(nt, dtype=bool)
    if dropped_policy and n:
        period = sample_periods(st, default_period_ns)[ic]
        inext = np.minimum(ic + 1, n - 1)
        gap = st[inext] - st[ic]
        has_next = ok & (ic + 1 < n) & (gap <= stale_ns)
        exact = 10 * age <= period
        normal = np.where(has_next, 2 * gap <= 3 * period, 2 * age <= 3 * period)
        use = live & (exact | normal)
        interp = live & ~use & has_next
        missing = live & ~use & ~has_next
    v = np.full((nt, vals.shape[1] if vals.ndim == 2 else 0), np.nan)
    v[use] = vals[idx[use]]
    if interp.any():
        a = vals[ic[interp]]
        b = vals[ic[interp] + 1]
        w = (ticks[interp] - st[ic[interp]]).astype(float) / (
            st[ic[interp] + 1] - st[ic[interp]]).astype(float)
        v[interp] = a + (b - a) * w[:, None]
    finite = np.isfinite(v).all(axis=1)
    code = np.where(~live, 2, np.where(finite, 0, 1))
    return v, code, interp, missing
