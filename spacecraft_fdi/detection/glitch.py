# SPDX-License-Identifier: Apache-2.0
"""The robust front end: one sample implausible *relative to its neighbours* is rejected.

A single in-range glitch (a wheel speed of 699 rad/s among 30 rad/s, a torque command of
0.99 N*m among 1e-3) is not out of range, so the plausibility test (``detection/limits.py``)
lets it through; fed to a derivative filter it leaves a transient that kept a residual in FAULT
for minutes and isolated a healthy unit. This gate sits between the plausibility test and
everything else (the residual filters *and* the channel monitors) in ``FdiCore`` and
``fdi/batch.py``, per stream and per channel.

Method: a Hampel (median-of-window) identifier, evaluated only when a cheap one-step test
finds the sample suspicious, so that nominal samples pass at once (no added latency):

1. **Scale.** Per channel, a robust scale of the white part of the noise,
   ``sigma = 1.4826 median(|d|) / sqrt(6)`` over the second differences
   ``d_k = x_k - 2 x_(k-1) + x_(k-2)`` of the last ``scale_window`` samples (as the channel
   monitors' ``noise_sigma``: a ramp cancels, a step or a glitch spoils only 3 of them),
   re-computed after ``scale_first`` samples and then every ``scale_every`` samples. The
   tolerance is ``tol = k * sigma``, never below ``1e-12 |x|`` (round-off). Before the first
   scale the gate passes everything (``scale_first`` samples, 2 s at 10 Hz).
2. **One-step test.** The sample is *consistent* when ``|x_k - y|`` <= ``tol``, ``y`` the
   linear prediction ``2 c_1 - c_2`` from the channel's last two released (clean) finite
   values (the last one alone until there are two): the innovation is the second difference
   the scale is taken from, so a signal that moves faster than its noise (a star tracker's
   quaternion while the body turns) passes at once instead of every sample waiting for the
   median test (issue 23 follow-up: with the last value as ``y`` a smooth, low-noise stream
   was withheld sample after sample, and the live node's outputs came h samples late).
   Consistent samples are released at once.
3. **Median test (suspicious samples only).** The stream's sample is withheld until
   ``half_window`` = h later samples of the stream within ``max_staleness_s / 2`` of its
   stamp have arrived (or a later one beyond that, or the end of the data). Then, for each
   suspicious channel, ``m`` = the median of the symmetric window of the sample, the last
   j clean finite values before it and the next j finite raw values, ``j = min(h, available
   on each side)`` (none on one side, at the end of the data or before a gap: accepted).
   ``|x_k - m| > tol``: **rejected**, replaced by ``m`` for the filters and the monitors,
   and counted.

A step (a fault onset, a saturation, a command stepping to its limit, a frozen sensor) or a
ramp is the median of its own centred window, so it is accepted as it is, with no change to
any value: its samples are only *withheld* for h sample periods (the live node's outputs of
those ticks come h samples later; replay results, in message time, are unchanged). A
deviation is rejected only when it returns within h samples: one or two samples (h = 2)
implausible relative to both sides. A sample-and-hold command that steps to a new level and
holds it for more than h samples is a new level; one that returns at once is a glitch.

**Repeated glitches are an alarm, never a silent mask.** ``alarm_count`` rejections among a
channel's last ``alarm_window`` samples give the channel monitor verdict ``NOISE_HIGH``, and
from the ``alarm_count``-th such rejection on the values are flagged but passed on as they
are (impulsive noise is not masked: the standard campaign showed medians replacing a noisy
gyro's torque commands make the wheel relations fire, turning gyro-noise diagnoses into
gyro+wheel pairs)
(impulsive noise is noise: the same unit, the same evidence ``monitor:<signal>:NOISE_HIGH``
as the variance test, which it precedes when a noise increase starts as spikes); it clears
once fewer remain in the window. It is added by the core beside the monitors' own verdicts
(a monitor's alarm on the channel wins, ``NO_DATA`` wins over both), and applies to every
channel, torque commands included (an alarm on a command names no unit: it is reported, it
opens no diagnosis).

Example:
    >>> s = GlitchSettings()
    >>> gate = StreamGate(s, width=1, bound_ns=250_000_000)
    >>> import random
    >>> rnd = random.Random(1)
    >>> xs = [30.0 + rnd.gauss(0.0, 0.002) for _ in range(100)]
    >>> xs[60] = 699.0                                     # one in-range glitch
    >>> out = [r for i, x in enumerate(xs) for r in gate.push(i * 100_000_000, (x,))]
    >>> out += gate.drain()
    >>> len(out), gate.rejected, round(out[60][1][0])     # released in order, replaced
    (100, [1], 30)
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from spacecraft_fdi.contract import GlitchSettings

GLITCH_METHOD = ("Hampel identifier on suspicious samples: |x - linear prediction from the last "
                 "two clean| > k*sigma sends the "
                 "sample to a centred median test over h clean past, h raw future samples; "
                 "sigma = 1.4826 median|second difference| / sqrt(6) over scale_window")

_MAD = 1.4826
_SQRT6 = math.sqrt(6.0)
_RTOL = 1e-12
MIN_SCALE_DIFFS = 10
"""Fewest finite second differences for a scale (else the channel is not gated yet)."""


def tolerances(window: np.ndarray, k: float) -> list[float]:
    """Per channel ``k * 1.4826 median|d| / sqrt(6)`` over the second differences of
    ``window`` ((n, width) raw samples; NaN where fewer than :data:`MIN_SCALE_DIFFS` finite
    ones). The upper median (a selection: no rounding), so the stream and batch engines,
    which both call this function on the same samples, agree exactly."""
    w = np.asarray(window, dtype=float)
    out: list[float] = []
    if w.shape[0] < 3:
        return [math.nan] * w.shape[1]
    d = np.abs((w[2:] - 2.0 * w[1:-1]) + w[:-2])
    for c in range(w.shape[1]):
        a = d[:, c]
        a = a[np.isfinite(a)]
        if a.size < MIN_SCALE_DIFFS:
            out.append(math.nan)
            continue
        med = float(np.sort(a)[a.size // 2])
        out.append(k * (_MAD * med / _SQRT6))
    return out


def scale_update(n: int, settings: GlitchSettings) -> bool:
    """Whether the scale is re-computed after the ``n``-th pushed sample (1-based)."""
    first = settings.scale_first
    return n == first or (n > first and (n - first) % settings.scale_every == 0)


def _outside(x: float, ref: float, tol: float) -> bool:
    """``|x - ref|`` beyond the tolerance (NaN tolerance or reference: never)."""
    if not (tol == tol and ref == ref):
        return False
    t = tol if tol >= _RTOL * abs(x) else _RTOL * abs(x)
    return abs(x - ref) > t


class StreamGate:
    """The gate of one stream (all its channels): push samples in stamp order, get them back
    released in the same order, each ``(stamp_ns, values, rejected, extra)``; ``rejected``
    is ``None`` or a tuple of bools per channel (the values then hold the replacements).

    Args:
        settings: :class:`GlitchSettings`.
        width: Channels of the stream.
        bound_ns: Later samples within this of a suspicious one are its median window
            (``max_staleness_s / 2``, ns).
    """

    def __init__(self, settings: GlitchSettings, width: int, bound_ns: int) -> None:
        self.settings = settings
        self.width = width
        self.bound_ns = int(bound_ns)
        self.h = settings.half_window
        self.k = float(settings.k)
        self.reset()

    def reset(self) -> None:
        """Forget everything but the counters (a new segment)."""
        w = self.width
        self.n = 0
        self.tol: list[float] = [math.nan] * w
        self.last: list[float] = [math.nan] * w              # last clean finite value
        self.past: list[deque[float]] = [deque(maxlen=self.h) for _ in range(w)]
        self.raw: deque[tuple[float, ...]] = deque(maxlen=self.settings.scale_window)
        # withheld: [stamp_ns, values, extra, tolerances, suspicious channels or None]
        self.queue: deque[list[Any]] = deque()
        # per channel the sample numbers of its last alarm_count rejections: alarm_count of
        # them within alarm_window samples is noise (NOISE_HIGH), no longer masked
        self.recent: list[deque[int]] = [deque(maxlen=self.settings.alarm_count)
                                         for _ in range(w)]
        if not hasattr(self, "rejected"):
            self.rejected = [0] * w
            """Rejected values per channel."""
            self.samples_rejected = 0
            """Stream samples with at least one rejected value."""
            self.samples_withheld = 0
            """Stream samples that failed the one-step test (withheld for the median test)."""

    @property
    def withheld(self) -> int:
        """Samples waiting for their median test."""
        return len(self.queue)

    def head_stamp(self) -> int | None:
        """Stamp of the oldest withheld sample (ns), or ``None``."""
        return self.queue[0][0] if self.queue else None

    def push(self, stamp_ns: int, values: Sequence[float], extra: Any = None
             ) -> list[tuple[int, tuple[float, ...], tuple[bool, ...] | None, Any]]:
        """Take one sample (values after the plausibility test: NaN where implausible);
        return the samples released by it (possibly none, possibly several)."""
        vals = tuple(values)
        if not self.settings.enabled:
            return [(stamp_ns, vals, None, extra)]
        self.raw.append(vals)
        self.n += 1
        if scale_update(self.n, self.settings):
            self.tol = tolerances(np.asarray(self.raw, dtype=float), self.k)
        if not self.queue:
            tol = self.tol
            last = self.last
            past = self.past
            sus = None
            for c, x in enumerate(vals):
                if x == x:
                    t = tol[c]
                    pc = past[c]
                    ref = 2.0 * pc[-1] - pc[-2] if len(pc) == 2 else last[c]
                    if t == t and ref == ref and abs(x - ref) > t and _outside(x, ref, t):
                        if sus is None:
                            sus = [c]
                        else:
                            sus.append(c)
            if sus is None:
                for c, x in enumerate(vals):
                    if x == x:
                        last[c] = x
                        past[c].append(x)
                return [(stamp_ns, vals, None, extra)]
            self.samples_withheld += 1
            self.queue.append([stamp_ns, vals, extra, self.tol, sus])
            return []
        self.queue.append([stamp_ns, vals, extra, self.tol, None])
        return self._release(force=False)

    def drain(self) -> list[tuple[int, tuple[float, ...], tuple[bool, ...] | None, Any]]:
        """Decide and release every withheld sample with the neighbours present (end of the
        data, a new segment, or the arrival-lag bound of the core)."""
        return self._release(force=True)

    # -- internals ------------------------------------------------------------------------
    def _suspicious(self, vals: tuple[float, ...], tol: list[float]) -> list[int] | None:
        sus = None
        last, past = self.last, self.past
        for c, x in enumerate(vals):
            pc = past[c]
            ref = 2.0 * pc[-1] - pc[-2] if len(pc) == 2 else last[c]
            if x == x and _outside(x, ref, tol[c]):
                if sus is None:
                    sus = [c]
                else:
                    sus.append(c)
        return sus

    def _keep(self, vals: tuple[float, ...]) -> None:
        last, past = self.last, self.past
        for c, x in enumerate(vals):
            if x == x:
                last[c] = x
                past[c].append(x)

    def _release(self, *, force: bool
                 ) -> list[tuple[int, tuple[float, ...], tuple[bool, ...] | None, Any]]:
        out: list[tuple[int, tuple[float, ...], tuple[bool, ...] | None, Any]] = []
        q = self.queue
        h = self.h
        while q:
            head = q[0]
            if head[4] is None:
                head[4] = self._suspicious(head[1], head[3]) or ()
                if head[4]:
                    self.samples_withheld += 1
            sus = head[4]
            if not sus:
                q.popleft()
                self._keep(head[1])
                out.append((head[0], head[1], None, head[2]))
                continue
            limit = head[0] + self.bound_ns
            future = []
            ended = False
            for j in range(1, len(q)):
                if q[j][0] > limit:
                    ended = True
                    break
                future.append(q[j][1])
                if len(future) == h:
                    break
            if len(future) < h and not ended and not force:
                break
            q.popleft()
            vals = list(head[1])
            rej = [False] * self.width
            for c in sus:
                x = vals[c]
                past = list(self.past[c])
                ahead = [f[c] for f in future if f[c] == f[c]]
                side = min(len(past), len(ahead))     # a symmetric window: a ramp is its
                if side == 0:                         # median (none on one side: accepted)
                    continue
                win = past[len(past) - side:]
                win.append(x)
                win.extend(ahead[:side])
                m = sorted(win)[side]
                if _outside(x, m, head[3][c]):
                    rej[c] = True
                    self.rejected[c] += 1
                    rec = self.recent[c]
                    rec.append(self.n)
                    # repeated rejections are noise, not glitches: still flagged (the alarm
                    # window counts them: NOISE_HIGH), no longer replaced (a controller's
                    # noisy command replaced by medians no longer matches the wheel it drove)
                    if len(rec) < rec.maxlen or self.n - rec[0] >= self.settings.alarm_window:
                        vals[c] = m
            tv = tuple(vals)
            self._keep(tv)
            if any(rej):
                self.samples_rejected += 1
                out.append((head[0], tv, tuple(rej), head[2]))
            else:
                out.append((head[0], tv, None, head[2]))
        return out


def gate_arrays(settings: GlitchSettings, stamps_ns: np.ndarray, values: np.ndarray, *,
                bound_ns: int) -> tuple[np.ndarray, np.ndarray, StreamGate]:
    """The gate over a whole stream (batch engine): ``(values, rejected (n, width) bool,
    the gate with its counters)``, exactly what :class:`StreamGate` gives sample by sample
    (the same code runs; a stream with no sample that fails the one-step test, checked
    vectorised with a margin, is returned as it is without the loop)."""
    st = np.asarray(stamps_ns, dtype=np.int64)
    v = np.asarray(values, dtype=float)
    n = st.size
    width = v.shape[1] if v.ndim == 2 else 0
    gate = StreamGate(settings, width, bound_ns)
    rejected = np.zeros((n, width), dtype=bool)
    if not settings.enabled or n == 0 or width == 0:
        return v, rejected, gate
    if not _any_rejected(settings, st, v, bound_ns):
        gate.n = n
        return v, rejected, gate
    out = np.array(v, copy=True)
    i = 0
    for k in range(n):
        for _ns, vals, rej, _x in gate.push(int(st[k]), tuple(v[k].tolist())):
            if rej is not None:
                out[i] = vals
                rejected[i] = rej
            i += 1
    for _ns, vals, rej, _x in gate.drain():
        if rej is not None:
            out[i] = vals
            rejected[i] = rej
        i += 1
    return out, rejected, gate


MAX_CANDIDATES = 0.02
"""Share of a stream's samples above which :func:`_any_rejected` stops checking suspicious
samples one by one (the gate's own loop is then as fast)."""


def _any_rejected(settings: GlitchSettings, stamps_ns: np.ndarray, v: np.ndarray,
                  bound_ns: int) -> bool:
    """Whether the gate may reject some sample of the stream; False only when it provably
    rejects none, so that its output is the input.

    Argument: up to the first rejection the gate's clean values are the raw ones, so every
    sample's one-step test (reference from the last two raw finite values, tolerance from the
    raw scale window, as :func:`_tolerance_grid` computes them) and, for a suspicious one,
    its median test (the last h raw finite values of the channel, the next h samples of the
    stream within ``bound_ns``, as :meth:`StreamGate._release` takes them, fewer at the end)
    are those of the gate itself. The candidates come vectorised, with a margin
    (:func:`_suspicious_mask`); each is then decided exactly, with the gate's own
    :func:`_outside`. If no candidate is rejected, the first rejection does not exist.
    """
    n = v.shape[0]
    h = settings.half_window
    if h != 2:
        return True     # the gate's reference is then the last value: no vectorised superset
    tol = _tolerance_grid(settings, v)
    cand = _suspicious_mask(settings, v, tol)
    if cand is None:
        return False
    rows, cols = np.nonzero(cand)
    if rows.size > MAX_CANDIDATES * n + 8:
        return True
    st = np.asarray(stamps_ns, dtype=np.int64)
    for k, c in zip(rows.tolist(), cols.tolist(), strict=True):
        x = float(v[k, c])
        t = float(tol[k, c])
        col = v[:k, c]
        past = col[np.isfinite(col)][-h:].tolist()
        ref = 2.0 * past[-1] - past[-2] if len(past) == 2 else (past[-1] if past else math.nan)
        if not _outside(x, ref, t):
            continue                        # consistent: released at once, as it is
        limit = int(st[k]) + int(bound_ns)
        ahead = []
        for j in range(k + 1, min(k + 1 + h, n)):
            if int(st[j]) > limit:
                break
            f = float(v[j, c])
            if f == f:
                ahead.append(f)
        side = min(len(past), len(ahead))
        if side == 0:
            continue
        win = [*past[len(past) - side:], x, *ahead[:side]]
        if _outside(x, sorted(win)[side], t):
            return True
    return False


def _tolerance_grid(settings: GlitchSettings, v: np.ndarray) -> np.ndarray:
    """Per sample and channel the gate's tolerance when it is pushed ((n, width), NaN before
    the first scale): :func:`tolerances` over the raw window at each scale update."""
    n, width = v.shape
    tol = np.full((n, width), np.nan)
    cur = [math.nan] * width
    start = 0
    for m in range(1, n + 1):
        if scale_update(m, settings):
            tol[start:m - 1] = cur
            cur = tolerances(v[max(0, m - settings.scale_window):m], float(settings.k))
            start = m - 1
    tol[start:] = cur
    return tol


def _suspicious_mask(settings: GlitchSettings, v: np.ndarray, tol: np.ndarray
                     ) -> np.ndarray | None:
    """Which samples may fail the one-step test ((n, width) bool; ``None`` when none):
    vectorised, with a 1e-6 relative margin on the tolerance (``tol``: :func:`_tolerance_grid`),
    against the previous finite value (without a rejection the clean values are the raw ones,
    so this is the stream gate's test)."""
    n, width = v.shape
    finite = np.isfinite(v)
    idx = np.where(finite, np.arange(n)[:, None], -1)
    prev = np.maximum.accumulate(idx, axis=0)
    prev = np.vstack([np.full((1, width), -1), prev[:-1]])
    prev2 = np.where(prev >= 0, np.take_along_axis(prev, np.maximum(prev, 0), axis=0), -1)
    last = np.where(prev >= 0, np.take_along_axis(v, np.maximum(prev, 0), axis=0), np.nan)
    before = np.where(prev2 >= 0, np.take_along_axis(v, np.maximum(prev2, 0), axis=0), np.nan)
    ref = np.where(prev2 >= 0, 2.0 * last - before, last)
    t = np.maximum(tol, _RTOL * np.abs(v)) * (1.0 - 1e-6)
    with np.errstate(invalid="ignore"):
        bad = finite & np.isfinite(ref) & np.isfinite(tol) & (np.abs(v - ref) > t)
    return bad if bool(bad.any()) else None


def alarm_runs(rejected: np.ndarray, settings: GlitchSettings) -> np.ndarray:
    """Per sample (one channel's rejection flags in stamp order): at least ``alarm_count``
    rejections among the last ``alarm_window`` samples, that sample included."""
    r = np.asarray(rejected, dtype=np.int64)
    c = np.concatenate(([0], np.cumsum(r)))
    n = r.size
    idx = np.arange(1, n + 1)
    lo = np.maximum(idx - settings.alarm_window, 0)
    return np.asarray((c[idx] - c[lo]) >= settings.alarm_count, dtype=bool)


class AlarmWindow:
    """Streaming twin of :func:`alarm_runs` for one channel: ``consume(rejected)`` per
    consumed sample, ``alarm`` after it."""

    __slots__ = ("count", "n", "settings", "when")

    def __init__(self, settings: GlitchSettings) -> None:
        self.settings = settings
        self.n = 0
        self.when: deque[int] = deque()
        self.count = 0

    def consume(self, rejected: bool) -> None:
        self.n += 1
        if rejected:
            self.when.append(self.n)
        w = self.when
        while w and w[0] <= self.n - self.settings.alarm_window:
            w.popleft()

    @property
    def alarm(self) -> bool:
        return len(self.when) >= self.settings.alarm_count
