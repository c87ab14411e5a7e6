# SPDX-License-Identifier: Apache-2.0
"""Sequential change detection on residuals: block CUSUM and the long-horizon window test.

The threshold + persistence test (:mod:`.persistence`) sees a fault once one filtered residual
sample leaves the nominal envelope. A small *persistent* change (a gyro bias of a few 1e-6 rad/s,
a drift of 1e-8 rad/s per s, a weak friction torque) stays inside that envelope for ever; it is
found by accumulating evidence over time (Basseville & Nikiforov, *Detection of Abrupt Changes:
Theory and Application*, 1993, ch. 2: CUSUM; sec. 2.4: GLR for a change in mean). Two tests run
on every residual, side by side with the threshold test; any of the three sets the residual's
FAULT state (its evidence says which, ``FdiOutput.evidence``).

Block means
    The residuals are low-pass filtered at 0.1 Hz (``docs/residuals.md``): consecutive ticks are
    strongly correlated, so a sequential test on raw ticks would be calibrated on a fiction.
    Ticks are averaged over blocks of ``block_s`` (default 10 s, several filter time constants;
    blocks lie on the absolute tick grid, so the live node, replay and the batch engine form
    the same blocks). A block with an INVALID or STALE tick is dropped (the test holds its
    state). The block mean ``m`` is normalised by its calibrated nominal mean ``mu`` and spread
    ``sigma``: ``z = (m - mu) / sigma``.

Two-sided CUSUM (Page 1954; B&N eq. 2.2.11)
    ``S+ = max(0, S+ + z - k)``, ``S- = max(0, S- - z - k)``; alarm while ``max(S+, S-) > h``.
    ``k = delta / 2`` for a minimum change of interest ``delta`` (in block sigmas, default 1).
    ``h`` is set for a mean time between false alarms ``mtbfa_h`` (hours of message time per
    residual, default 10,000 h) with Siegmund's approximation of the in-control run length of
    a one-sided CUSUM on N(0, 1) data (Siegmund 1985; B&N eq. 5.2.44),
    ``ARL0 = (exp(2 k b) - 2 k b - 1) / (2 k^2)``, ``b = h + 1.166``, each side getting twice the
    two-sided target. ``sigma`` is the *long-run* spread of the block means (the spread of sums
    of ``LONG_RUN_BLOCKS`` consecutive blocks over the square root of their number, never below
    half the plain block spread): residuals built on a measured derivative have anti-correlated
    block means (their sum telescopes), residuals reading integrated rates positively
    correlated ones, and the CUSUM statistic behaves like a random walk with the long-run
    variance. ``S`` is capped at ``CAP_FACTOR * h`` (a fault that ends clears in bounded time;
    an absurd value cannot leave ``inf`` behind) and ``z`` is clipped to ``+-Z_CLIP``.

Long-horizon window (windowed GLR for a change in mean, fixed window)
    For residuals in which a fault enters *directly* and a measurement enters only through its
    derivative (the UV/gyro kinematic relations ARR7 ``g1 + ... - der(phi_u)``, ARR8
    ``g2 + w0 - der(theta_u)``; the wheel relations ARR1-3 ``J1*der(varpi1) + ux``), the sum of
    the residual over a window is the *integrated* relation: the derivative telescopes to a
    difference of two (bounded) measurement errors while a bias adds up linearly, so the
    attitude error a small gyro bias or drift builds up is seen directly. The mean of the last
    ``window_s / block_s`` valid blocks is compared with ``lambda = q * sigma_w``, ``sigma_w``
    the calibrated nominal spread of such window means, ``q`` the two-sided normal quantile for
    ``mtbfa_h`` with ``3600 / window_s`` independent windows per hour. Residuals where faults
    enter only through derivatives or products (the Euler relations ARR4-6) integrate to
    nothing useful (a constant bias integrates out of ``der(f)``) and get no window test.

Calibration (:func:`calibrate_sequential`) measures ``mu``, ``sigma``, ``sigma_w`` on nominal
recordings and computes ``h`` and ``lambda``; ``spacecraft-fdi calibrate`` writes them into the
thresholds file (``sequential:`` section and per-residual entries) and reports them.

Example:
    >>> p = SequentialParams(block_ticks=2, k=0.5, h=3.0, mu=0.0, sigma=1.0)
    >>> t = SequentialTest([p])
    >>> [t.step(i, [v], [True])[0] for i, v in enumerate([0, 0, 3, 3, 3, 3, 3, 3])]
    [0, 0, 0, 0, 0, 0, 1, 1]

    (a block is judged when the first tick of the next one arrives: the block of ticks 4-5
    takes the CUSUM to 5 > h at tick 6)
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from statistics import NormalDist
from typing import Any

import numpy as np

from spacecraft_fdi import native
from spacecraft_fdi.detection.extensions import ResidualTestContext, register_residual_test
from spacecraft_fdi.errors import ConfigError

MIN_BLOCKS = 20
"""Fewest valid nominal blocks a residual's sequential calibration needs."""

LONG_RUN_BLOCKS = 10
"""Consecutive block means summed to estimate the long-run spread."""

CAP_FACTOR = 2.0
"""``S`` never exceeds ``CAP_FACTOR * h``."""

Z_CLIP = 50.0
"""Normalised block means are clipped to ``+-Z_CLIP`` (one absurd block cannot dominate)."""

CUSUM, WINDOW = 1, 2
"""Bits of :meth:`SequentialTest.step`'s result: which test alarms."""
_TICK_MAX = 2**62
"""Ticks the native accumulation takes (int64 in C; beyond, the Python step runs)."""


MAX_WINDOW_BLOCKS = 100_000
"""Most blocks in the long-horizon window (``window_s / block_s``, from a thresholds file or
calibrate's options): the window keeps that many block means per residual (the packaged
window is 30 blocks)."""

@dataclass(frozen=True)
class SequentialSettings:
    """Options of the sequential tests (``FdiConfig.sequential``; the thresholds file).

    Attributes:
        block_s: Block length for the block means (s).
        window_s: Long-horizon window (s), a multiple of ``block_s``.
        delta: Minimum change of interest, in long-run block sigmas (CUSUM ``k = delta/2``).
        mtbfa_h: Target mean time between false alarms per residual and per test (hours of
            message time).
        enabled: Run the sequential tests at all.
    """

    block_s: float = 10.0
    window_s: float = 300.0
    delta: float = 1.0
    mtbfa_h: float = 10_000.0
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("block_s", "window_s", "delta", "mtbfa_h"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v <= 0:
                raise ConfigError(f"sequential: {name} must be a positive finite number, "
                                  f"got {v!r}")
        if self.window_s < self.block_s:
            raise ConfigError(f"sequential: window_s ({self.window_s}) must be at least "
                              f"block_s ({self.block_s})")
        if self.window_s / self.block_s > MAX_WINDOW_BLOCKS:
            raise ConfigError(f"sequential: window_s / block_s ({self.window_s:g} / "
                              f"{self.block_s:g}) must be at most {MAX_WINDOW_BLOCKS} blocks")
        if self.mtbfa_h * 3600.0 / self.window_s <= 1.0:
            raise ConfigError(f"sequential: mtbfa_h ({self.mtbfa_h} h) must be longer than "
                              f"one window ({self.window_s} s)")

    def block_ticks(self, eval_rate_hz: float) -> int:
        return max(1, round(self.block_s * eval_rate_hz))

    def window_blocks(self) -> int:
        return max(1, round(self.window_s / self.block_s))


@dataclass(frozen=True)
class SequentialParams:
    """One residual's calibrated sequential-test parameters (residual units unless said).

    Attributes:
        block_ticks: Ticks per block.
        k: CUSUM reference value (in sigmas).
        h: CUSUM decision level (in sigmas); ``inf`` disables the CUSUM.
        mu: Nominal block mean.
        sigma: Nominal long-run block spread (> 0).
        window_blocks: Blocks in the long-horizon window (0: no window test).
        window_limit: Alarm limit on ``|window mean - mu|`` (``inf``: no window test).
    """

    block_ticks: int
    k: float
    h: float
    mu: float
    sigma: float
    window_blocks: int = 0
    window_limit: float = math.inf

    def __post_init__(self) -> None:
        # the C accumulation skips block_ticks <= 0 (its "no test" marker) where the Python
        # step would divide by it
        bt = self.block_ticks
        if isinstance(bt, bool) or not isinstance(bt, (int, np.integer)) or bt < 1:
            raise ConfigError(f"sequential: block_ticks must be an integer >= 1, got "
                              f"{self.block_ticks!r}")


def siegmund_h(k: float, arl: float) -> float:
    """Decision level ``h`` of a one-sided CUSUM on N(0, 1) data with reference ``k`` whose
    in-control average run length is ``arl`` samples (Siegmund's approximation, solved by
    bisection).

    Example:
        >>> round(siegmund_h(0.5, 1e6), 2)
        11.96
    """
    if not (k > 0 and arl > 1):
        raise ConfigError(f"siegmund_h: need k > 0 and arl > 1, got k={k!r} arl={arl!r}")

    def run_length(h: float) -> float:
        b = 2.0 * k * (h + 1.166)
        return (math.exp(min(b, 700.0)) - b - 1.0) / (2.0 * k * k)

    lo, hi = 0.0, 1.0
    while run_length(hi) < arl:
        hi *= 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if run_length(mid) < arl:
            lo = mid
        else:
            hi = mid
    return hi


def window_quantile(mtbfa_h: float, window_s: float) -> float:
    """Two-sided normal quantile so that independent windows of ``window_s`` raise one false
    alarm per ``mtbfa_h`` hours on average."""
    per_hour = 3600.0 / window_s
    p = 1.0 / (mtbfa_h * per_hour)
    return NormalDist().inv_cdf(1.0 - p / 2.0)


class SequentialTest:
    """Block CUSUM + long-horizon window over ``R`` residuals, one tick at a time.

    ``step(tick, values, valid)`` takes the absolute tick number (``round(stamp * rate)``),
    the residual values and whether each is valid this tick; it returns per residual a bit set
    of the tests in alarm (:data:`CUSUM`, :data:`WINDOW`). Memory is bounded (one block
    accumulator and ``window_blocks`` block means per residual).

    A :class:`~spacecraft_fdi.detection.extensions.ResidualTest`: the registered tests
    ``cusum`` and ``window`` (:func:`sequential_test`).
    """

    labels: tuple[str, ...] = ("cusum", "window")
    """Evidence names of the result's bits (:data:`CUSUM`, :data:`WINDOW`)."""

    def __init__(self, params: Sequence[SequentialParams | None], *,
                 engine: str | None = None) -> None:
        self._k: Any = native.kernel("detect", engine, what="sequential test")
        self.params = tuple(params)
        n = len(self.params)
        self._block = [None] * n  # type: list[int | None]
        self._sum = [0.0] * n
        self._count = [0] * n
        self._bad = [False] * n
        self.s_pos = [0.0] * n
        self.s_neg = [0.0] * n
        self._win: list[deque[float]] = [deque(maxlen=max(1, p.window_blocks if p else 1))
                                         for p in self.params]
        self._winsum = [0.0] * n
        self.alarm = [0] * n
        self.blocks = [0] * n          # blocks evaluated
        self.dropped = [0] * n         # blocks dropped (an invalid tick inside)
        self._block_ticks = [p.block_ticks if p is not None else 0 for p in self.params]

    def step(self, tick: int, values: Sequence[float], valid: Sequence[bool]) -> list[int]:
        if self._k is not None and -_TICK_MAX <= tick <= _TICK_MAX:
            # the accumulation in C over the same lists (native/_detectc.c); a block
            # closes in Python (_close), as below
            self._k.sequential(tick, values, valid, self._block_ticks, self._block, self._sum,
                                self._count, self._bad, self._close_at)
            return self.alarm
        return self.step_python(tick, values, valid)

    def _close_at(self, i: int) -> None:
        p = self.params[i]
        assert p is not None
        self._close(i, p)

    def step_python(self, tick: int, values: Sequence[float], valid: Sequence[bool]
                    ) -> list[int]:
        """:meth:`step` in Python (without the C extension, or for ticks beyond int64; the
        reference of the native one)."""
        block, total, count = self._block, self._sum, self._count
        n = len(self.params)
        if len(values) < n or len(valid) < n:   # as the native step, before any change
            raise ValueError("sequential: too few values or valid flags")
        isfinite = math.isfinite
        for i, p in enumerate(self.params):
            if p is None:
                continue
            blk = tick // p.block_ticks
            if block[i] != blk:
                if block[i] is not None:
                    self._close(i, p)
                block[i] = blk
                total[i] = 0.0
                count[i] = 0
                self._bad[i] = False
            if valid[i]:
                v = values[i]
                if isfinite(v):
                    total[i] += v
                    count[i] += 1
                else:
                    self._bad[i] = True
            else:
                self._bad[i] = True
        return self.alarm

    def _close(self, i: int, p: SequentialParams) -> None:
        if self._bad[i] or self._count[i] < p.block_ticks:
            self.dropped[i] += 1
            return
        self.blocks[i] += 1
        m = self._sum[i] / self._count[i]
        z = (m - p.mu) / p.sigma
        z = Z_CLIP if z > Z_CLIP else (-Z_CLIP if z < -Z_CLIP else z)
        bits = 0
        if math.isfinite(p.h):
            cap = CAP_FACTOR * p.h
            self.s_pos[i] = min(cap, max(0.0, self.s_pos[i] + z - p.k))
            self.s_neg[i] = min(cap, max(0.0, self.s_neg[i] - z - p.k))
            if self.s_pos[i] > p.h or self.s_neg[i] > p.h:
                bits |= CUSUM
        if p.window_blocks and math.isfinite(p.window_limit):
            w = self._win[i]
            dev = max(-Z_CLIP, min(Z_CLIP, z)) * p.sigma
            if len(w) == w.maxlen:
                self._winsum[i] -= w[0]
            w.append(dev)
            # re-sum now and then: no drift of the running sum from rounding
            self._winsum[i] = math.fsum(w) if self.blocks[i] % 64 == 0 else \
                self._winsum[i] + dev
            if len(w) == w.maxlen and abs(self._winsum[i] / len(w)) > p.window_limit:
                bits |= WINDOW
        self.alarm[i] = bits

    def statistic(self, i: int) -> dict[str, float]:
        """Current statistics of residual ``i`` (for diagnostics): CUSUM sides in sigmas,
        window mean deviation in residual units."""
        w = self._win[i]
        return {"cusum_pos": self.s_pos[i], "cusum_neg": self.s_neg[i],
                "window_mean": (self._winsum[i] / len(w)) if w else 0.0}


def has_long_horizon_form(sensitivity: Mapping[str, str], derivative_signals: bool) -> bool:
    """Whether a residual gets the window test: some fault enters ``direct`` and a measured
    signal enters through its derivative (the relation integrates to a bounded difference)."""
    return derivative_signals and any(c == "direct" for c in sensitivity.values())


def _block_means(r: np.ndarray, block_ticks: int, tick0: int) -> np.ndarray:
    """Block means of one recording's residual (NaN where invalid): complete blocks only,
    aligned on the absolute tick grid starting at tick ``tick0``."""
    first = (-tick0) % block_ticks
    x = r[first:]
    n = x.size // block_ticks
    if n == 0:
        return np.zeros(0)
    b = x[:n * block_ticks].reshape(n, block_ticks)
    ok = np.isfinite(b).all(axis=1)
    return b[ok].mean(axis=1) if ok.any() else np.zeros(0)


def calibrate_sequential(recordings: Sequence[tuple[int, np.ndarray]], *,
                         settings: SequentialSettings, eval_rate_hz: float,
                         long_horizon: bool, residual_id: str = "?",
                         strict: bool = True) -> dict[str, Any] | None:
    """One residual's sequential parameters from nominal recordings.

    Args:
        recordings: ``(first tick number, residual per tick with NaN where invalid)`` each.
        settings: Block, window, delta, target false-alarm rate.
        eval_rate_hz: Tick rate (Hz).
        long_horizon: Give the residual the window test.
        residual_id: For messages.

    Returns:
        A mapping for the thresholds file: ``block_mean``, ``block_sigma``, ``cusum_sigma``,
        ``cusum_k``, ``cusum_h``, ``window_sigma``, ``window_limit`` (``null`` when absent),
        ``blocks``.

    Raises:
        ConfigError: too few valid blocks to calibrate (fewer than :data:`MIN_BLOCKS`), when
            ``strict``; otherwise ``None`` is returned for that residual.
    """
    bt = settings.block_ticks(eval_rate_hz)
    per = [_block_means(r, bt, t0) for t0, r in recordings]
    allb = np.concatenate(per) if per else np.zeros(0)
    if allb.size < MIN_BLOCKS:
        if not strict:
            return None
        raise ConfigError(f"calibrate: residual {residual_id} has {allb.size} valid "
                          f"{settings.block_s:g} s blocks of nominal data, need at least "
                          f"{MIN_BLOCKS} (longer recordings)")
    mu = float(np.mean(allb))
    sd = float(np.std(allb))
    m = LONG_RUN_BLOCKS
    sums = [np.convolve(b - mu, np.ones(m), mode="valid") for b in per if b.size >= m]
    sums_all = np.concatenate(sums) if sums else np.zeros(0)
    lr = float(np.std(sums_all) / math.sqrt(m)) if sums_all.size > 10 else sd
    sigma = max(lr, 0.5 * sd, np.finfo(float).tiny)
    k = settings.delta / 2.0
    blocks_per_h = 3600.0 / settings.block_s
    h = siegmund_h(k, 2.0 * settings.mtbfa_h * blocks_per_h)
    out: dict[str, Any] = {
        "block_mean": float(f"{mu:.6g}"), "block_sigma": float(f"{sd:.6g}"),
        "cusum_sigma": float(f"{sigma:.6g}"), "cusum_k": float(f"{k:.6g}"),
        "cusum_h": float(f"{h:.6g}"), "window_sigma": None, "window_limit": None,
        "blocks": int(allb.size),
    }
    if long_horizon:
        wb = settings.window_blocks()
        wins = [np.convolve(b - mu, np.ones(wb) / wb, mode="valid") for b in per if b.size >= wb]
        wall = np.concatenate(wins) if wins else np.zeros(0)
        if wall.size >= 10:
            sw = float(np.std(wall))
            # independent windows are few in a calibration set: never trust a spread below
            # that of white block means averaged over the window
            sw = max(sw, sd / math.sqrt(wb) * 0.5, np.finfo(float).tiny)
            q = window_quantile(settings.mtbfa_h, settings.window_s)
            out["window_sigma"] = float(f"{sw:.6g}")
            out["window_limit"] = float(f"{q * sw:.6g}")
    return out


def params_from_entry(entry: Mapping[str, Any] | None, *, settings: SequentialSettings,
                      eval_rate_hz: float) -> SequentialParams | None:
    """The runtime parameters of a thresholds-file entry (``None``: not calibrated)."""
    if not entry or entry.get("cusum_h") is None:
        return None
    wl = entry.get("window_limit")
    return SequentialParams(
        block_ticks=settings.block_ticks(eval_rate_hz), k=float(entry["cusum_k"]),
        h=float(entry["cusum_h"]), mu=float(entry["block_mean"]),
        sigma=float(entry["cusum_sigma"]),
        window_blocks=settings.window_blocks() if wl is not None else 0,
        window_limit=float(wl) if wl is not None else math.inf)


def sequential_test(which: str, context: ResidualTestContext, options: Mapping[str, Any]
                    ) -> SequentialTest | None:
    """The registered residual tests ``cusum`` and ``window`` (``detection/extensions.py``):
    one :class:`SequentialTest` over the calibrated parameters runs both (built by ``cusum``
    when both are selected); a test left out of the selection is switched off in it (``h``
    infinite, no window). ``None`` when no residual is calibrated.

    Raises:
        ConfigError: options given (the parameters are calibrated per residual).
    """
    if options:
        raise ConfigError(f"{context.source}: tests: '{which}' takes no options (its "
                          f"parameters are calibrated per residual), got {sorted(options)}")
    sel = context.selected
    if which == "window" and "cusum" in sel:
        return None
    params = list(context.sequential)
    if "window" not in sel:
        params = [p if p is None else replace(p, window_blocks=0, window_limit=math.inf)
                  for p in params]
    if "cusum" not in sel:
        params = [p if p is None else replace(p, h=math.inf) for p in params]
    if all(p is None for p in params):
        return None
    return SequentialTest(params, engine=context.engine)


register_residual_test("cusum", lambda ctx, opts: sequential_test("cusum", ctx, opts))
register_residual_test("window", lambda ctx, opts: sequential_test("window", ctx, opts))
