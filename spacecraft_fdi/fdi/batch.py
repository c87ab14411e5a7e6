"""Whole-recording evaluation: the same alignment, filters and detection as ``FdiCore``, batch.

:func:`run_streaming` feeds samples one by one through :class:`FdiCore` (what the node does);
:func:`run_batch` aligns every stream on the tick grid with ``numpy.searchsorted``, filters the
whole recording with ``scipy.signal.lfilter`` and runs the same :class:`Detector`. With all
samples known in advance (a recording) both give the same outputs (``test_replay_*``).

Streams are given as ``{stream: (stamps_ns (n,) int64, values (n, k) float)}``.

Example:
    >>> from spacecraft_fdi.fdi.core import FdiConfig
    >>> from spacecraft_fdi.fdi.setup import resolve_arrs
    >>> import numpy as np
    >>> t = np.arange(0, 30_000_000_000, 100_000_000)
    >>> data = {s: (t, np.zeros((t.size, k))) for s, k in
    ...         (("gyro", 3), ("uv_sensor", 2), ("wheels", 3), ("torque_cmd", 3))}
    >>> outs = run_batch(FdiConfig.default(arrs=resolve_arrs("paper")[:1], thresholds=None), data)
    >>> len(outs), outs[-1].states
    (300, ('OK',))
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from types import MappingProxyType

import numpy as np

from spacecraft_fdi.fdi.core import (
    PERIOD_WINDOW,
    FdiConfig,
    FdiCore,
    FdiOutput,
    component_status,
)
from spacecraft_fdi.fdi.setup import Pipeline, build_pipeline
from spacecraft_fdi.signals import STREAMS, stream_of

_NS = 1_000_000_000
StreamArrays = Mapping[str, tuple[np.ndarray, np.ndarray]]


def interleave(streams: StreamArrays) -> list[tuple[str, float, tuple[float, ...]]]:
    """All samples ``(stream, stamp_s, values)`` in stamp order (ties: STREAMS order)."""
    order = {s: i for i, s in enumerate(STREAMS)}
    rows = []
    for name, (stamps, values) in streams.items():
        if name not in STREAMS:
            continue
        for ns, vals in zip(np.asarray(stamps).tolist(), np.asarray(values).tolist(),
                            strict=True):
            rows.append((int(ns), order[name], name, tuple(vals)))
    rows.sort(key=lambda r: (r[0], r[1]))
    return [(name, ns / _NS, vals) for ns, _o, name, vals in rows]


def run_streaming(config: FdiConfig | FdiCore, samples: Iterable[tuple[str, float, object]],
                  callback: Callable[[FdiOutput], None] | None = None) -> list[FdiOutput]:
    """Feed samples through :class:`FdiCore` and flush; return (and pass to ``callback``)
    every output."""
    core = config if isinstance(config, FdiCore) else FdiCore(config)
    out: list[FdiOutput] = []
    for stream, stamp, values in samples:
        got = core.ingest(stream, stamp, values)  # type: ignore[arg-type]
        if got:
            out.extend(got)
            if callback is not None:
                for o in got:
                    callback(o)
    tail = core.flush()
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


def sample_periods(stamps_ns: np.ndarray, default_ns: int) -> np.ndarray:
    """Per sample: the median of the stream's last :data:`PERIOD_WINDOW` stamp intervals up to
    that sample (the upper median of fewer at the start; ``default_ns`` for the first sample),
    as ``FdiCore`` computes it while ingesting (ns, int64)."""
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


def _align(st: np.ndarray, vals: np.ndarray, ticks: np.ndarray, *, stale_ns: int,
           default_period_ns: int, dropped_policy: bool) -> tuple[np.ndarray, np.ndarray,
                                                                   np.ndarray, np.ndarray]:
    """One stream's values at the ticks and its status code (0 OK, 1 INVALID, 2 STALE), with
    the masks of interpolated and missing ticks (vectorised :func:`core.sample_mode`)."""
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


def run_batch(config: FdiConfig | Pipeline, streams: StreamArrays,
              callback: Callable[[FdiOutput], None] | None = None) -> list[FdiOutput]:
    """Evaluate a whole recording at once (same outputs as :func:`run_streaming`)."""
    pipe = config if isinstance(config, Pipeline) else build_pipeline(config)
    cfg = pipe.config
    period = round(_NS / cfg.eval_rate_hz)
    stale_ns = round(cfg.max_staleness_s * _NS)
    clean = {s: _clean(*streams[s]) if s in streams else
             (np.zeros(0, dtype=np.int64), np.zeros((0, len(STREAMS[s])))) for s in STREAMS}
    used = [s for s in STREAMS if any(stream_of(n) == s for n in pipe.signals)]
    firsts = [clean[s][0][0] for s in used if clean[s][0].size]
    if not firsts:
        return []
    first = min(firsts)
    last = max(clean[s][0][-1] for s in used if clean[s][0].size)
    t0 = -((-first) // period) * period
    if last < t0:
        return []
    ticks = np.arange(t0, last + 1, period, dtype=np.int64)
    nt = ticks.size
    status: dict[str, np.ndarray] = {}
    picked: dict[str, np.ndarray] = {}
    gone: dict[str, np.ndarray] = {}   # no data for the tick (MISSING or STALE)
    for s in STREAMS:
        st, vals = clean[s]
        v, code, _interp, missing = _align(
            st, vals.reshape(st.size, len(STREAMS[s])), ticks, stale_ns=stale_ns,
            default_period_ns=stale_ns, dropped_policy=s in used)
        status[s] = code  # 0 OK, 1 INVALID, 2 STALE
        picked[s] = v
        gone[s] = missing | (code == 2)
    sig = pipe.signals
    x = np.zeros((nt, len(sig)))
    have = np.zeros((nt, len(sig)), dtype=bool)
    valid = np.zeros((nt, len(sig)), dtype=bool)
    stale = np.zeros((nt, len(sig)), dtype=bool)
    cold = np.zeros((nt, len(sig)), dtype=bool)
    tick_no = np.arange(nt)
    warmup = pipe.bank.warmup_ticks
    for j, name in enumerate(sig):
        s = stream_of(name)
        col = picked[s][:, STREAMS[s].index(name)]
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
        g = gone[s]
        last_gone = np.maximum.accumulate(np.where(g, tick_no, -warmup - 1))
        cold[:, j] = ~g & (tick_no - last_gone <= warmup)
    r, warm = pipe.bank.batch(x, have)
    uses = pipe.uses
    bad_stale = (stale[:, None, :] & uses[None, :, :]).any(axis=2)
    bad_invalid = ((~valid & ~stale)[:, None, :] & uses[None, :, :]).any(axis=2)
    det = pipe.make_detector()
    thr = tuple(float(v) for v in pipe.thresholds)
    names = {0: "OK", 1: "INVALID", 2: "STALE"}
    codes = np.column_stack([status[s] for s in STREAMS])
    out: list[FdiOutput] = []
    rl = r.tolist()
    rewarm = (cold[:, None, :] & uses[None, :, :]).any(axis=2)
    inv = (bad_invalid | ~warm | rewarm).tolist()
    stl = bad_stale.tolist()
    nan = float("nan")
    for k in range(nt):
        t = int(ticks[k]) / _NS
        o = det.step(t, rl[k], stale=stl[k], invalid=inv[k])
        ss = {s: names[int(c)] for s, c in zip(STREAMS, codes[k], strict=True)}
        resid = tuple(nan if (bad_invalid[k, i] or bad_stale[k, i]) else rl[k][i]
                      for i in range(len(rl[k])))
        fo = FdiOutput(stamp_s=t, residuals=resid, thresholds=thr, states=o.states,
                       fired=o.fired, candidates=o.candidates,
                       support=MappingProxyType(dict(o.support)),
                       stream_status=MappingProxyType(ss),
                       component_status=MappingProxyType(component_status(ss, o.candidates)),
                       exonerated=MappingProxyType(dict(o.exonerated)))
        out.append(fo)
        if callback is not None:
            callback(fo)
    return out
