# SPDX-License-Identifier: Apache-2.0
"""Signal-level monitoring of every sensor channel (frozen, noise level, rail, range).

Residuals see a fault only through the model: a sensor frozen at its last value while the
attitude is steady, or one whose noise grew five-fold, leaves every relation satisfied. These
monitors look at each raw channel on its own, in the manner of the on-board parameter
monitoring of ECSS-E-ST-70-41C (PUS service 12, "on-board monitoring"): every check has a
*check type*, *limits* and a *repetition number* — the number of consecutive samples with the
same check result before the reported status changes (PUS 12 "checking status" transitions;
here the same number in both directions). A verdict names one unit directly (a frozen ``g1`` is
gyro 1), which is the evidence the residuals cannot give (``[f1, f3]``).

Checks, per channel (a model signal; this module knows no names, it gets
:class:`ChannelSettings` per channel), evaluated on every finite sample in stamp order:

``OUT_OF_RANGE``
    the sample is outside the configured plausibility ``range`` (lo, hi).
``RAIL``
    ``|x| >= rail`` (the configured full-scale limit, less ``max(lsb, 1e-12 rail)``), or the
    *flat-top* pattern: the last ``flat_samples`` samples equal (within the quantisation step)
    and ``|x| >= flat_fraction * rail`` — a channel clipping near, not exactly at, the
    configured limit.
``FROZEN``
    no change beyond the quantisation step over the last ``frozen_samples`` samples:
    ``max - min <= max(lsb, 1e-12 * max(|max|, |min|))`` (with ``lsb = 0`` exact equality up to
    float round-off; white sensor noise never repeats a value). Default 50 samples = 5 s at
    10 Hz: the last good value is the first of the 50 equal samples, so with the repetition (3)
    a channel frozen at its last value is reported 5.0 s after its last good sample.
``NOISE_HIGH`` / ``NOISE_LOW``
    a variance test of the white part of the noise against the calibrated nominal
    ``noise_sigma``, both directions. Statistic: second differences
    ``d_k = x_k - 2 x_(k-1) + x_(k-2)`` (they remove a constant and a ramp exactly and a slow
    motion almost entirely: a sinusoid of period T loses a factor ``(2 pi dt / T)^2``); for
    white noise ``var d = 6 sigma^2``. The window sum ``S = sum min(d^2, c^2 6 sigma^2)`` over
    the last ``noise_window`` second differences (each clipped at ``noise_clip = c`` = 4
    statistic sigmas, so one outlier or a command step seen by a tachometer moves ``S`` by at
    most ``16 / N`` of its mean; a five-fold noise increase still raises the mean of ``S``
    about ten-fold) is compared with bounds at a false-alarm probability ``noise_pfa`` per
    window and per side, derived from a false-alarm *rate* budget (below).

Noise bounds. Consecutive second differences are correlated (lags 0, 1, 2: ``6, -4, 1``
``sigma^2``), so ``S`` is not a chi-square with ``N`` degrees of freedom; it is a Gaussian
quadratic form whose cumulants are exact: ``k_j = 2^(j-1) (j-1)! tr(C^j)`` with ``C`` the
``N x N`` Toeplitz covariance of the ``d``. The bounds are the quantiles of Pearson's
three-moment approximation ``a + b chi2(nu)`` (mean, variance and skewness matched; for large
``N`` ``nu = 0.40 N``), which follows the heavier-than-chi-square upper tail of a quadratic form
better than a two-moment (Satterthwaite) fit (Imhof 1961; Liu, Tang & Zhang 2009).

Noise false-alarm budget. The window slides: the test is evaluated at every sample, so the
number of windows tested per hour is ``3600 f`` (``f`` the channel rate), not ``3600 f / N``.
With ``noise_pfa`` fixed per window (it was 1e-7) the false-alarm rate grows with the rate and
the mission time; measured (importance sampling, exact for white Gaussian noise): 3.4e-4 /h
per channel on the low side, 2.0e-4 /h on the high side at N = 300, 10 Hz, 1e-7 — 4.3
expected false alarms in a 1000-h, 8-channel campaign. So the per-window probability is
*derived* from a rate: ``noise_pfa = noise_rate_per_h / (3600 f)`` (:func:`noise_pfa_for`), a
union bound over every window tested (an excursion of ``S`` beyond a bound holds at least one
tested window, so the rate of excursions is at most the rate of windows beyond it; with the
repetition rule it is about 0.09 of it: the derivation is conservative by that factor). The
rate per channel and per side, :data:`NOISE_RATE_PER_H`, comes from the flight budget
declared once here: :data:`NOISE_BUDGET_ALARMS` (0.01) expected false alarms of the noise test
in :data:`NOISE_BUDGET_HOURS` (1000 h) over :data:`NOISE_BUDGET_CHANNELS` (8) channels and
both sides: 6.25e-7 /h; at 10 Hz ``noise_pfa`` = 1.74e-11 (:data:`NOISE_PFA`), bounds
``[0.44, 1.97] x 6 N sigma^2`` (the Pearson fit's lower tail is 2x heavier than designed at
this level, within the union bound's margin: measured rate 1.1e-7 /h low, 4.0e-8 /h high).
Defaults: ``noise_window`` 300 (30 s at 10 Hz), ``noise_pfa`` :data:`NOISE_PFA`; a x5 increase
is reported about 4 s after onset, a x0.1 decrease after about 20 s (bench/bench_monitors.py).

Verdict. The *raw* status of a sample is the first of ``OUT_OF_RANGE, RAIL, FROZEN,
NOISE_HIGH, NOISE_LOW`` whose check is ready and fails; else ``WARMUP`` while a configured check
lacks samples (the frozen window, or ``noise_window + 2`` samples), else ``OK``. The reported
verdict becomes a raw status once it has been raw for ``repeat`` consecutive samples (PUS 12
repetition), and holds otherwise; it starts as ``WARMUP``. Equivalently: the verdict after
sample ``k`` is the raw status at the last sample ``j <= k`` that ended a run of ``repeat``
equal raw statuses — the form :func:`run_channel` vectorises.

Cost and determinism. Per channel the memory is bounded (deques of ``frozen_samples``,
``flat_samples`` and ``noise_window`` entries); an update is O(1) amortised: monotonic deques
for the window extremes, a running sum for ``S``, re-synchronised with an exactly rounded sum
(``math.fsum``) every ``noise_window`` second differences so round-off cannot build up (a large
outlier leaving the window would otherwise leave its round-off behind). :func:`run_channel`
performs the same floating-point operations in the same order (``numpy.cumsum`` is a
sequential sum), so its verdicts equal the streaming ones exactly. Non-finite samples are
ignored and counted (the core counts them too and never feeds them).

Example:
    >>> import numpy as np
    >>> s = ChannelSettings("g1", noise_sigma=1.0, frozen_samples=20, noise_window=50)
    >>> x = np.random.default_rng(0).standard_normal(200)
    >>> x[100:] = x[99]                                   # frozen at its last value
    >>> codes = run_channel(s, x)
    >>> VERDICTS[codes[60]], VERDICTS[codes[-1]]
    ('OK', 'FROZEN')
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import KW_ONLY, dataclass, fields
from functools import lru_cache
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from spacecraft_fdi import native
from spacecraft_fdi.errors import ConfigError

if TYPE_CHECKING:
    from spacecraft_fdi.detection.extensions import ChannelCheck

ENGINES = native.ENGINES
"""Monitor engines (:class:`ChannelMonitor`; the switch: ``spacecraft_fdi/native``)."""


def native_available() -> bool:
    """Whether the C extension ``_monitorc`` (the native channel monitor) was built and
    imports."""
    return native.built("monitor") is not None

VERDICTS: tuple[str, ...] = ("OK", "WARMUP", "FROZEN", "NOISE_HIGH", "NOISE_LOW", "RAIL",
                             "OUT_OF_RANGE")
"""Monitor verdicts; :func:`run_channel` returns their indices (``VERDICTS[code]``)."""

OK, WARMUP, FROZEN, NOISE_HIGH, NOISE_LOW, RAIL, OUT_OF_RANGE = range(len(VERDICTS))
CODES: Mapping[str, int] = MappingProxyType({v: i for i, v in enumerate(VERDICTS)})
ALARMS: frozenset[str] = frozenset(VERDICTS[2:])
"""Verdicts that are evidence of a fault of the channel's unit."""
_NO_ALARMS: Mapping[str, str] = MappingProxyType({})

FROZEN_RTOL = 1e-12
"""Relative floor of the 'no change' tolerance when ``lsb = 0`` (float round-off of a value
passed through unit conversions; every sensor's noise is at least 1e-5 of its value)."""

MONITOR_METHOD = ("PUS-12 style checks per channel: FROZEN (range over frozen_samples <= lsb), "
                  "NOISE_HIGH/LOW (clipped second-difference variance vs 6 noise_sigma^2, "
                  "Pearson 3-moment bounds at noise_pfa per window = false alarms per hour "
                  "and side / (3600 rate_hz)), RAIL, OUT_OF_RANGE; "
                  "verdict after `repeat` equal results; noise_sigma = 1.4826 MAD(d)/sqrt(6)")

NOISE_CLIP_MAX = 1000.0
"""Largest ``noise_clip``: a bounded term keeps the running sum's round-off negligible (an
unbounded outlier of 1e9 sigma would leave ~1e-16 x its square behind in the sum)."""

MAX_WINDOW_SAMPLES = 100_000
"""Largest ``frozen_samples``, ``noise_window``, ``flat_samples`` and ``repeat`` (samples; an
interface, limits or thresholds file giving more is refused at load). The noise test's bounds
come from an ``N x N`` sparse covariance: 140 MB and 1.7 s at this bound, 410 MB at 1e6, 10 GB
and a MemoryError at 1e8 (a red-team interface file). 100 000 samples is 10 s at 10 kHz,
100 s at 1 kHz; the packaged windows are 50 and 300."""

_SEP = 6.0
"""Variance of a second difference of unit white noise."""


def _is_int(v: Any) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


NOISE_BUDGET_ALARMS = 0.01
"""Flight budget of the noise test: expected false alarms (both sides, every channel) in
:data:`NOISE_BUDGET_HOURS` of nominal flight over :data:`NOISE_BUDGET_CHANNELS` channels: a
1000-h campaign that must show zero false alarms (bound 0.003 /h) then gets one from the
noise test with probability under 1 % (module docstring, "Noise false-alarm budget")."""

NOISE_BUDGET_HOURS = 1000.0
"""Nominal hours of the noise test's flight budget (h)."""

NOISE_BUDGET_CHANNELS = 8
"""Monitored channels of the noise test's flight budget (the probe's g1..g3, phi_u, theta_u,
varpi1..3)."""

NOISE_RATE_PER_H = NOISE_BUDGET_ALARMS / (NOISE_BUDGET_HOURS * NOISE_BUDGET_CHANNELS * 2)
"""Design false-alarm rate of the noise test per channel and per side (1/h): 6.25e-7."""

NOISE_RATE_HZ = 10.0
"""Channel rate the default :data:`NOISE_PFA` is derived for (Hz; :func:`calibrate_channels`
derives it for each channel's own rate)."""


def noise_pfa_for(rate_per_h: float, rate_hz: float) -> float:
    """False-alarm probability per window and side giving at most ``rate_per_h`` false alarms
    per hour per side when the sliding window is tested at every sample of a ``rate_hz``
    channel: ``rate_per_h / (3600 rate_hz)`` (union bound over the windows tested; see the
    module docstring).

    Example:
        >>> f"{noise_pfa_for(NOISE_RATE_PER_H, 10.0):.3g}"
        '1.74e-11'
    """
    if not (_is_real(rate_per_h) and _is_real(rate_hz) and rate_per_h > 0 and rate_hz > 0
            and math.isfinite(rate_per_h) and math.isfinite(rate_hz)):
        raise ConfigError(f"noise false-alarm rate {rate_per_h!r} /h and channel rate "
                          f"{rate_hz!r} Hz must be finite and positive")
    return min(float(rate_per_h) / (3600.0 * float(rate_hz)), 0.25)


NOISE_PFA = noise_pfa_for(NOISE_RATE_PER_H, NOISE_RATE_HZ)
"""Default ``noise_pfa`` (per window and side): :data:`NOISE_RATE_PER_H` at 10 Hz, 1.74e-11."""


@dataclass(frozen=True)
class ChannelSettings:
    """Monitoring settings of one channel (units of the channel's signal: rad/s, rad).

    Attributes:
        signal: Model signal name (e.g. ``g1``).
        lsb: Quantisation step (0 = unquantised).
        noise_sigma: Calibrated nominal sigma of the white part of the noise, per sample
            (``None``: no noise test).
        frozen_samples: Window of the FROZEN check (samples, >= 2).
        noise_window: Second differences in the noise window (>= 10).
        noise_pfa: False-alarm probability per window and per side of the noise test
            (default :data:`NOISE_PFA`, from the flight budget; :func:`noise_pfa_for`).
        rail: Full-scale limit, symmetric ``+-rail`` (``None``: no RAIL check).
        range: Plausibility range ``(lo, hi)`` (``None``: no OUT_OF_RANGE check).
        repeat: Consecutive equal check results before the verdict changes (>= 1).
        flat_samples: Consecutive equal samples of the flat-top pattern (>= 2).
        flat_fraction: A flat top counts as RAIL at ``|x| >= flat_fraction * rail``.
        noise_clip: Clip of each second difference, in statistic sigmas ``sqrt(6) sigma``
            (at most :data:`NOISE_CLIP_MAX`).
    """

    signal: str
    _: KW_ONLY
    lsb: float = 0.0
    noise_sigma: float | None = None
    frozen_samples: int = 50
    noise_window: int = 300
    noise_pfa: float = NOISE_PFA
    rail: float | None = None
    range: tuple[float, float] | None = None
    repeat: int = 3
    flat_samples: int = 5
    flat_fraction: float = 0.9
    noise_clip: float = 4.0

    def __post_init__(self) -> None:
        if not isinstance(self.signal, str) or not self.signal:
            raise ConfigError(f"monitor settings: signal must be a non-empty name, got "
                              f"{self.signal!r}")

        def bad(name: str, what: str) -> ConfigError:
            return ConfigError(f"monitor settings of channel '{self.signal}': {name} must be "
                               f"{what}, got {getattr(self, name)!r}")

        def real(v: Any) -> bool:
            return _is_real(v) and math.isfinite(v)

        if not (real(self.lsb) and self.lsb >= 0):
            raise bad("lsb", "a finite number >= 0")
        if self.noise_sigma is not None and not (real(self.noise_sigma) and self.noise_sigma > 0):
            raise bad("noise_sigma", "a finite number > 0 or null")
        for name, low in (("frozen_samples", 2), ("noise_window", 10), ("repeat", 1),
                          ("flat_samples", 2)):
            v = getattr(self, name)
            if not (_is_int(v) and low <= v <= MAX_WINDOW_SAMPLES):
                raise bad(name, f"an integer >= {low} and <= {MAX_WINDOW_SAMPLES} (samples)")
        if not (real(self.noise_pfa) and 0 < self.noise_pfa < 0.5):
            raise bad("noise_pfa", "a probability in (0, 0.5)")
        if self.rail is not None and not (real(self.rail) and self.rail > 0):
            raise bad("rail", "a finite number > 0 or null")
        if self.range is not None:
            r = self.range
            ok = (isinstance(r, (tuple, list)) and len(r) == 2 and all(real(v) for v in r)
                  and r[0] < r[1])
            if not ok:
                raise bad("range", "a pair [lo, hi] of finite numbers with lo < hi, or null")
            object.__setattr__(self, "range", (float(r[0]), float(r[1])))
        if not (real(self.flat_fraction) and 0 < self.flat_fraction <= 1):
            raise bad("flat_fraction", "in (0, 1]")
        if not (real(self.noise_clip) and 1 < self.noise_clip <= NOISE_CLIP_MAX):
            raise bad("noise_clip", f"a number in (1, {NOISE_CLIP_MAX:g}]")


# -- noise bounds --------------------------------------------------------------------------

def _second_difference_traces(n: int) -> tuple[float, float, float]:
    """``tr(C), tr(C^2), tr(C^3)`` of the ``n x n`` covariance of ``n`` consecutive second
    differences of unit white noise (Toeplitz, diagonals ``6, -4, 1``)."""
    from scipy import sparse

    c = sparse.diags([1.0, -4.0, 6.0, -4.0, 1.0], [-2, -1, 0, 1, 2], shape=(n, n),
                     format="csr")
    c2 = c @ c
    return 6.0 * n, float(c.multiply(c).sum()), float(c2.multiply(c).sum())


@lru_cache(maxsize=64)
def noise_bounds(window: int, pfa: float) -> tuple[float, float]:
    """Lower and upper bounds of ``S / (6 N sigma^2)`` for nominal white Gaussian noise.

    ``S`` is the sum of ``window`` = N squared consecutive second differences. Pearson's
    three-moment approximation of the quadratic form (see the module docstring); the lower
    bound is 0 when the approximation puts it there (NOISE_LOW then never fires).

    Example:
        >>> lo, hi = noise_bounds(300, 1e-7)
        >>> round(lo, 2), round(hi, 2)
        (0.53, 1.72)
    """
    # scipy.stats takes about 1 s to import: the two numbers are kept in the residual cache
    # (residuals/cache.py), so a node starting from it does not import scipy
    from spacecraft_fdi.residuals.cache import cached_values

    lo, hi = cached_values("noise", {"window": int(window), "pfa": float(pfa)},
                           lambda: _noise_bounds(int(window), float(pfa)))
    return lo, hi


def _noise_bounds(window: int, pfa: float) -> tuple[float, float]:
    from scipy.stats import chi2

    t1, t2, t3 = _second_difference_traces(int(window))
    k1, k2, k3 = t1, 2.0 * t2, 8.0 * t3
    nu = 8.0 * k2 ** 3 / k3 ** 2
    b = k3 / (4.0 * k2)
    a = k1 - b * nu
    lo = (a + b * float(chi2.ppf(pfa, nu))) / k1
    hi = (a + b * float(chi2.isf(pfa, nu))) / k1
    return max(lo, 0.0), hi


# -- streaming ------------------------------------------------------------------------------

class _Extremes:
    """Max and min of the last ``size`` pushed values (monotonic deques, O(1) amortised)."""

    __slots__ = ("hi", "lo", "n", "size")

    def __init__(self, size: int) -> None:
        self.size = size
        self.n = 0
        self.hi: deque[tuple[int, float]] = deque()
        self.lo: deque[tuple[int, float]] = deque()

    def push(self, v: float) -> None:
        i = self.n
        self.n += 1
        hi, lo = self.hi, self.lo
        while hi and hi[-1][1] <= v:
            hi.pop()
        hi.append((i, v))
        while lo and lo[-1][1] >= v:
            lo.pop()
        lo.append((i, v))
        first = i - self.size
        if hi[0][0] <= first:
            hi.popleft()
        if lo[0][0] <= first:
            lo.popleft()

    def flat_within(self, lsb: float) -> bool:
        """The window is full and its range is within ``max(lsb, FROZEN_RTOL * |extreme|)``."""
        if self.n < self.size:
            return False
        h, lo = self.hi[0][1], self.lo[0][1]
        return h - lo <= max(lsb, FROZEN_RTOL * max(abs(h), abs(lo)))


class ChannelMonitor:
    """Streaming monitor of one channel (see the module docstring).

    ``update(value) -> verdict`` feeds one raw sample (stamp order) and returns the verdict
    after it. Two engines run the same checks with the same floating-point operations, so
    their verdicts are equal sample for sample: the C extension ``_monitorc`` (built on
    install, :func:`native_available`) and the Python :meth:`update_python`.

    Extra channel checks (``checks``, :class:`~spacecraft_fdi.detection.extensions.
    ChannelCheck`, registered by name and resolved by the pipeline) see every finite sample
    after the monitor; the first failing one's verdict (:attr:`check_alarm`) is the channel's
    alarm when the monitor's own verdict is none (:data:`ALARMS`). Without checks ``update``
    is the engine's own callable, as before.

    Args:
        settings: The channel's :class:`ChannelSettings`.
        engine: ``auto`` (the C monitor when built, else Python), ``native``, ``python``, or
            ``None`` for the process default (``spacecraft_fdi/native``).
        checks: Extra checks of this channel.

    Raises:
        UnknownEngine: unknown engine, or ``native`` without the extension.
    """

    update: Callable[[float], str]
    """Feed one raw sample (stamp order); return the verdict after it (the engine's own
    callable: no Python frame in between on the native engine)."""

    check_alarm: str | None
    """The verdict of the first extra check failing after the last finite sample (``None``:
    none fails, or no checks)."""

    def __init__(self, settings: ChannelSettings, *, engine: str | None = None,
                 checks: Sequence[ChannelCheck] = ()) -> None:
        engine = native.resolve(engine, what="monitors")
        km = native.kernel("monitor", engine, what="monitors")
        self.settings = settings
        s = settings
        self._rail_at = (s.rail - max(s.lsb, FROZEN_RTOL * s.rail)) if s.rail is not None \
            else math.inf
        self._flat_at = s.flat_fraction * s.rail if s.rail is not None else math.inf
        self._s_lo = self._s_hi = self._clip = 0.0
        if s.noise_sigma is not None:
            lo, hi = noise_bounds(s.noise_window, s.noise_pfa)
            var = _SEP * s.noise_sigma * s.noise_sigma
            self._s_lo = lo * var * s.noise_window
            self._s_hi = hi * var * s.noise_window
            self._clip = s.noise_clip * s.noise_clip * var
        self._nonfinite = 0
        self._native: Any = None
        if km is not None:
            r = s.range
            try:
                self._native = km.Monitor(
                    VERDICTS, s.frozen_samples, s.flat_samples if s.rail is not None else 0,
                    float(s.lsb), self._rail_at, self._flat_at, r is not None,
                    r[0] if r is not None else 0.0, r[1] if r is not None else 0.0,
                    s.noise_window if s.noise_sigma is not None else 0,
                    self._s_lo, self._s_hi, self._clip, s.repeat, FROZEN_RTOL)
            except (ValueError, OverflowError, MemoryError) as exc:
                # windows or counts beyond the C monitor's int64 rings (valid settings, if
                # absurd ones): 'auto' runs the Python monitor, which takes any size
                if engine == "native":
                    raise ConfigError(f"monitors: channel '{s.signal}': the native monitor "
                                      f"cannot take these settings ({exc}); use engine "
                                      "'auto' or 'python'") from exc
                self._native = None
        self.update = self._native.update if self._native is not None else self.update_python
        self.checks: tuple[ChannelCheck, ...] = tuple(checks)
        self.check_alarm = None
        if self.checks:
            self._base_update = self.update
            self.update = self._update_checked
        self.reset()

    def _update_checked(self, value: float) -> str:
        """:meth:`update` with the extra checks after the monitor (finite samples only)."""
        verdict = self._base_update(value)
        x = float(value)
        if math.isfinite(x):
            alarm = None
            for c in self.checks:
                if c.update(x) and alarm is None:
                    alarm = c.verdict
            self.check_alarm = alarm
        if self.check_alarm is None or verdict in ALARMS:
            return verdict
        return self.check_alarm

    @property
    def engine(self) -> str:
        """``native`` or ``python``: which engine this monitor runs."""
        return "python" if self._native is None else "native"

    @property
    def nonfinite(self) -> int:
        """Non-finite samples given to :meth:`update` (ignored)."""
        return self._nonfinite if self._native is None else int(self._native.nonfinite)

    def reset(self) -> None:
        """Forget the history (after a data outage): WARMUP again."""
        if self.checks:
            for c in self.checks:
                c.reset()
            self.check_alarm = None
        if self._native is not None:
            self._native.reset()
            return
        s = self.settings
        self._n = 0
        self._x1 = self._x2 = 0.0
        self._frozen = _Extremes(s.frozen_samples)
        self._flat = _Extremes(s.flat_samples) if s.rail is not None else None
        self._q: deque[float] = deque()
        self._m = 0
        self._sum = 0.0
        self._raw = WARMUP
        self._run = 0
        self._verdict = WARMUP

    @property
    def code(self) -> int:
        """The current verdict's index in :data:`VERDICTS`."""
        return self._verdict if self._native is None else int(self._native.code)

    @property
    def verdict(self) -> str:
        """The current verdict (:data:`VERDICTS`)."""
        return VERDICTS[self.code]

    @property
    def noise_ratio(self) -> float:
        """Current window estimate of ``(sigma / noise_sigma)^2`` (NaN before the window is
        full or without ``noise_sigma``); clipped statistic, for diagnostics."""
        s = self.settings
        m, total = (self._m, self._sum) if self._native is None else \
            (self._native.m, self._native.sum)
        if s.noise_sigma is None or m < s.noise_window:
            return math.nan
        return float(total) / (_SEP * s.noise_sigma ** 2 * s.noise_window)

    def update_python(self, value: float) -> str:
        """:meth:`update` in Python (the engine without the C extension; the reference the
        native one is tested against)."""
        x = float(value)
        if not math.isfinite(x):
            self._nonfinite += 1
            return VERDICTS[self._verdict]
        s = self.settings
        self._n += 1
        n = self._n
        self._frozen.push(x)
        flat = self._flat
        if flat is not None:
            flat.push(x)
        raw = OK
        lo_hi = s.range
        if lo_hi is not None and (x < lo_hi[0] or x > lo_hi[1]):
            raw = OUT_OF_RANGE
        elif flat is not None:
            ax = abs(x)
            if ax >= self._rail_at or (ax >= self._flat_at and flat.flat_within(s.lsb)):
                raw = RAIL
        ready = n >= s.frozen_samples
        if raw == OK and ready and self._frozen.flat_within(s.lsb):
            raw = FROZEN
        if s.noise_sigma is not None:
            if n >= 3:
                d = (x - 2.0 * self._x1) + self._x2
                q = d * d
                if q > self._clip:
                    q = self._clip
                qs = self._q
                qs.append(q)
                if len(qs) > s.noise_window:
                    self._sum = self._sum + (q - qs.popleft())
                else:
                    self._sum = self._sum + (q - 0.0)
                self._m += 1
                if self._m % s.noise_window == 0:
                    self._sum = math.fsum(qs)
            self._x2, self._x1 = self._x1, x
            if self._m >= s.noise_window:
                if raw == OK:
                    if self._sum > self._s_hi:
                        raw = NOISE_HIGH
                    elif self._sum < self._s_lo:
                        raw = NOISE_LOW
            else:
                ready = False
        if raw == OK and not ready:
            raw = WARMUP
        if raw == self._raw:
            self._run += 1
        else:
            self._raw = raw
            self._run = 1
        if self._run >= s.repeat:
            self._verdict = raw
        return VERDICTS[self._verdict]


class MonitorBank:
    """Monitors of several channels, addressed by signal name.

    Args:
        settings: One :class:`ChannelSettings` per channel (distinct signals).
        engine: The monitors' engine (:class:`ChannelMonitor`).
        checks: Signal -> its extra channel checks (:class:`ChannelMonitor`).

    Raises:
        ConfigError: two settings for one signal; a bad engine; checks of a channel without
            settings.
    """

    def __init__(self, settings: Sequence[ChannelSettings], *, engine: str | None = None,
                 checks: Mapping[str, Sequence[ChannelCheck]] | None = None) -> None:
        self._mon: dict[str, ChannelMonitor] = {}
        checks = checks or {}
        for s in settings:
            if not isinstance(s, ChannelSettings):
                raise ConfigError(f"monitors: expected ChannelSettings, got {s!r}")
            if s.signal in self._mon:
                raise ConfigError(f"monitors: channel '{s.signal}' is configured twice")
            self._mon[s.signal] = ChannelMonitor(s, engine=engine,
                                                 checks=checks.get(s.signal, ()))
        extra = sorted(set(checks) - set(self._mon))
        if extra:
            raise ConfigError(f"monitors: checks given for {extra}, which are not monitored "
                              f"(monitored: {', '.join(self._mon) or 'none'})")
        self._codes: tuple[tuple[str, Any], ...] = tuple(
            (k, m if m._native is None else m._native) for k, m in self._mon.items())
        self._checked: tuple[tuple[str, ChannelMonitor], ...] = tuple(
            (k, m) for k, m in self._mon.items() if m.checks)

    @property
    def signals(self) -> tuple[str, ...]:
        """Monitored signals, in settings order."""
        return tuple(self._mon)

    def monitor(self, signal: str) -> ChannelMonitor:
        """The channel's monitor.

        Raises:
            ConfigError: the signal is not monitored.
        """
        m = self._mon.get(signal)
        if m is None:
            raise ConfigError(f"monitors: no channel settings for signal '{signal}' "
                              f"(monitored: {', '.join(self._mon) or 'none'})")
        return m

    def update(self, signal: str, value: float) -> str:
        """Feed one raw sample of ``signal``; return its verdict."""
        return self.monitor(signal).update(value)

    def reset(self, signal: str) -> None:
        """Restart a channel's monitor (after a data outage)."""
        self.monitor(signal).reset()

    @property
    def verdicts(self) -> Mapping[str, str]:
        """Signal -> current verdict."""
        return MappingProxyType({k: m.verdict for k, m in self._mon.items()})

    @property
    def alarms(self) -> Mapping[str, str]:
        """Signal -> verdict, for the channels whose verdict is an alarm (:data:`ALARMS`)."""
        # the codes of ALARMS are FROZEN and above (a tick asks this of every channel; the
        # native monitors' codes are read straight from the C objects)
        found = {k: VERDICTS[c] for k, m in self._codes if (c := m.code) >= FROZEN}
        for k, m in self._checked:        # the extra checks: where the monitor is quiet
            if m.check_alarm is not None and k not in found:
                found[k] = m.check_alarm
        return MappingProxyType(found) if found else _NO_ALARMS

    def evidence(self) -> tuple[str, ...]:
        """Evidence ids of the current alarms, ``monitor:<signal>:<VERDICT>`` (settings order)."""
        return tuple(evidence_id(k, v) for k, v in self.alarms.items())

    @property
    def nonfinite(self) -> Mapping[str, int]:
        """Signal -> non-finite samples ignored."""
        return MappingProxyType({k: m.nonfinite for k, m in self._mon.items()})


def evidence_id(signal: str, verdict: str) -> str:
    """The evidence id of a monitor alarm, e.g. ``monitor:g1:FROZEN``."""
    return f"monitor:{signal}:{verdict}"


# -- vectorised -----------------------------------------------------------------------------

def _window_flat(x: np.ndarray, size: int, lsb: float) -> np.ndarray:
    """Per sample: the last ``size`` samples are all within the 'no change' tolerance."""
    out = np.zeros(len(x), dtype=bool)
    if len(x) < size:
        return out
    win = np.lib.stride_tricks.sliding_window_view(x, size)
    hi = win.max(axis=1)
    lo = win.min(axis=1)
    tol = np.maximum(lsb, FROZEN_RTOL * np.maximum(np.abs(hi), np.abs(lo)))
    out[size - 1:] = (hi - lo) <= tol
    return out


def _window_sums(q: np.ndarray, window: int) -> np.ndarray:
    """The streaming running sum of the last ``window`` entries of ``q`` after each entry,
    bit for bit (same increments, same order, same fsum re-synchronisations)."""
    m = len(q)
    old = np.zeros(m)
    if m > window:
        old[window:] = q[:-window]
    inc = q - old
    out = np.empty(m)
    start, base = 0, 0.0
    while start < m:
        # entries start .. stop-1 accumulate from base; entry stop-1 (1-based count a multiple
        # of the window) is then replaced by the exact sum of its window
        stop = min(m, (start // window + 1) * window)
        seg = np.cumsum(np.concatenate(([base], inc[start:stop])))[1:]
        out[start:stop] = seg
        if stop % window == 0:
            base = math.fsum(q[stop - window:stop].tolist())
            out[stop - 1] = base
        start = stop
    return out


def _confirm(raw: np.ndarray, repeat: int) -> np.ndarray:
    """Repetition filter: the raw status at the last index ending a run of ``repeat`` equal
    raw statuses (WARMUP before any)."""
    n = len(raw)
    if n == 0:
        return raw.copy()
    idx = np.arange(n)
    change = np.ones(n, dtype=bool)
    change[1:] = raw[1:] != raw[:-1]
    run_start = np.maximum.accumulate(np.where(change, idx, 0))
    confirmed = idx - run_start + 1 >= repeat
    last = np.maximum.accumulate(np.where(confirmed, idx, -1))
    out = np.full(n, WARMUP, dtype=np.int8)
    ok = last >= 0
    out[ok] = raw[last[ok]]
    return out


def run_channel(settings: ChannelSettings, values: np.ndarray) -> np.ndarray:
    """Verdict codes (indices into :data:`VERDICTS`, int8) after each sample of ``values``.

    Exactly what feeding :meth:`ChannelMonitor.update` one sample at a time gives (non-finite
    samples ignored: their verdict is the previous one).

    Raises:
        ConfigError: ``values`` is not one-dimensional.
    """
    s = settings
    v = np.asarray(values, dtype=float)
    if v.ndim != 1:
        raise ConfigError(f"run_channel: values of channel '{s.signal}' must be 1-D, got shape "
                          f"{v.shape}")
    finite = np.isfinite(v)
    x = v[finite]
    n = len(x)
    raw = np.full(n, OK, dtype=np.int8)
    ready = np.arange(1, n + 1) >= s.frozen_samples
    frozen = _window_flat(x, s.frozen_samples, s.lsb)
    noise_hi = np.zeros(n, dtype=bool)
    noise_lo = np.zeros(n, dtype=bool)
    if s.noise_sigma is not None:
        mon = ChannelMonitor(s)        # the same bounds and clip as the streaming monitor
        noise_ready = np.zeros(n, dtype=bool)
        if n >= 3:
            d = (x[2:] - 2.0 * x[1:-1]) + x[:-2]
            q = np.minimum(d * d, mon._clip)
            sums = _window_sums(q, s.noise_window)
            full = np.arange(1, n - 1) >= s.noise_window
            noise_ready[2:] = full
            noise_hi[2:] = full & (sums > mon._s_hi)
            noise_lo[2:] = full & (sums < mon._s_lo)
        ready &= noise_ready
    raw[noise_lo] = NOISE_LOW
    raw[noise_hi] = NOISE_HIGH
    raw[frozen] = FROZEN
    raw[(raw == OK) & ~ready] = WARMUP
    if s.rail is not None:
        ax = np.abs(x)
        rail_at = s.rail - max(s.lsb, FROZEN_RTOL * s.rail)
        flat = _window_flat(x, s.flat_samples, s.lsb)
        raw[(ax >= rail_at) | ((ax >= s.flat_fraction * s.rail) & flat)] = RAIL
    if s.range is not None:
        raw[(x < s.range[0]) | (x > s.range[1])] = OUT_OF_RANGE
    verdict = _confirm(raw, s.repeat)
    out = np.full(len(v), WARMUP, dtype=np.int8)
    if n:
        pos = np.cumsum(finite) - 1                 # index of the last finite sample so far
        have = pos >= 0
        out[have] = verdict[pos[have]]
    return out


# -- calibration and file form --------------------------------------------------------------

def _recordings(signal: str, data: Any) -> list[np.ndarray]:
    if isinstance(data, np.ndarray):
        arrays = [data]
    elif isinstance(data, (list, tuple)) and data and all(
            isinstance(a, (np.ndarray, list, tuple)) for a in data):
        arrays = list(data)
    else:
        arrays = [data]
    out = []
    for a in arrays:
        arr = np.asarray(a, dtype=float)
        if arr.ndim != 1:
            raise ConfigError(f"calibrate_channels: nominal samples of channel '{signal}' must "
                              f"be 1-D arrays (one per recording), got shape {arr.shape}")
        out.append(arr)
    return out


def nominal_sigma(samples: np.ndarray | Sequence[np.ndarray]) -> float:
    """Robust white-noise sigma of nominal samples: ``1.4826 MAD(d) / sqrt(6)`` over the
    second differences ``d`` of consecutive finite samples (within each recording).

    Example:
        >>> x = np.random.default_rng(1).normal(0.0, 2e-3, 20000) + 30.0
        >>> round(nominal_sigma(x) / 2e-3, 1)
        1.0
    """
    ds = []
    for a in _recordings("?", samples):
        d = (a[2:] - 2.0 * a[1:-1]) + a[:-2]
        ds.append(d[np.isfinite(d)])
    d = np.concatenate(ds) if ds else np.zeros(0)
    if len(d) == 0:
        return math.nan
    mad = float(np.median(np.abs(d - np.median(d))))
    return 1.4826 * mad / math.sqrt(_SEP)


def calibrate_channels(signals: Mapping[str, np.ndarray | Sequence[np.ndarray]], *,
                       lsb: Mapping[str, float] | None = None,
                       rails: Mapping[str, float] | None = None,
                       ranges: Mapping[str, tuple[float, float]] | None = None,
                       rate_hz: float = 10.0, frozen_s: float = 5.0,
                       noise_window_s: float = 30.0, noise_pfa: float | None = None,
                       noise_rate_per_h: float = NOISE_RATE_PER_H,
                       repeat: int = 3, min_samples: int = 1000) -> list[ChannelSettings]:
    """Settings per channel from nominal samples (the order of ``signals``).

    Args:
        signals: Signal -> nominal raw samples (one array, or a list of arrays: one per
            recording; second differences are taken within each).
        lsb: Signal -> quantisation step (missing: 0).
        rails: Signal -> full-scale limit (missing: no RAIL check).
        ranges: Signal -> plausibility range (missing: no OUT_OF_RANGE check).
        rate_hz: Sample rate of the channels (Hz), to turn the windows into samples.
        frozen_s: FROZEN window (s); the default 5 s reports a frozen channel in 5.0 s.
        noise_window_s: Noise-test window (s).
        noise_pfa: False-alarm probability per window and side of the noise test
            (``None``: derived from ``noise_rate_per_h`` at ``rate_hz``, :func:`noise_pfa_for`).
        noise_rate_per_h: Design false-alarm rate of the noise test per channel and side (1/h;
            default :data:`NOISE_RATE_PER_H`, the flight budget).
        repeat: Repetition number of every check.
        min_samples: Fewest finite second differences per channel.

    Raises:
        ConfigError: a mapping names a signal not calibrated, too few samples, or a channel
            whose nominal second differences have zero spread (constant or too coarsely
            quantised: its noise cannot be monitored).
    """
    if not (_is_real(rate_hz) and rate_hz > 0 and math.isfinite(rate_hz)):
        raise ConfigError(f"calibrate_channels: rate_hz must be positive (Hz), got {rate_hz!r}")
    for name, mp in (("lsb", lsb), ("rails", rails), ("ranges", ranges)):
        extra = sorted(set(mp or {}) - set(signals))
        if extra:
            raise ConfigError(f"calibrate_channels: {name} names {extra}, which are not among "
                              f"the calibrated channels {sorted(signals)}")
    pfa = noise_pfa_for(noise_rate_per_h, rate_hz) if noise_pfa is None else noise_pfa
    out = []
    for sig, data in signals.items():
        recs = _recordings(sig, data)
        count = sum(int(np.isfinite((a[2:] - 2.0 * a[1:-1]) + a[:-2]).sum()) for a in recs)
        if count < min_samples:
            raise ConfigError(f"calibrate_channels: channel '{sig}' has {count} finite second "
                              f"differences, fewer than min_samples={min_samples}")
        sigma = nominal_sigma(recs)
        if not sigma > 0:
            raise ConfigError(f"calibrate_channels: channel '{sig}' has no nominal noise "
                              f"(MAD of second differences is 0): constant or quantised "
                              f"coarser than its noise")
        out.append(ChannelSettings(
            sig, lsb=float((lsb or {}).get(sig, 0.0)), noise_sigma=sigma,
            frozen_samples=min(MAX_WINDOW_SAMPLES, max(2, math.ceil(frozen_s * rate_hz - 1e-9))),
            noise_window=min(MAX_WINDOW_SAMPLES,
                             max(10, math.ceil(noise_window_s * rate_hz - 1e-9))),
            noise_pfa=pfa, rail=(rails or {}).get(sig), range=(ranges or {}).get(sig),
            repeat=repeat))
    return out


_FIELDS = tuple(f.name for f in fields(ChannelSettings) if f.name not in ("signal", "_"))


def settings_to_dict(settings: Iterable[ChannelSettings]) -> dict[str, Any]:
    """The ``monitors:`` section of the thresholds file: ``{method, channels: {signal:
    {field: value}}}`` (plain YAML types)."""
    channels: dict[str, Any] = {}
    for s in settings:
        entry: dict[str, Any] = {}
        for name in _FIELDS:
            v = getattr(s, name)
            if isinstance(v, tuple):
                v = [float(x) for x in v]
            elif isinstance(v, (float, np.floating)):
                v = float(v)
            elif isinstance(v, (int, np.integer)):
                v = int(v)
            entry[name] = v
        channels[s.signal] = entry
    return {"method": MONITOR_METHOD, "channels": channels}


def settings_from_dict(data: Any, *, source: str = "thresholds file") -> list[ChannelSettings]:
    """Inverse of :func:`settings_to_dict`.

    Raises:
        ConfigError: not a mapping with ``channels``, an unknown field, or a bad value (the
            message names ``source``, the channel and the field).
    """
    if not isinstance(data, Mapping) or not isinstance(data.get("channels"), Mapping):
        raise ConfigError(f"{source}: monitors must be a mapping with 'channels' "
                          f"(signal -> settings), got {type(data).__name__}")
    out = []
    for sig, entry in data["channels"].items():
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{source}: monitors.channels.{sig} must be a mapping")
        unknown = sorted(set(entry) - set(_FIELDS))
        if unknown:
            raise ConfigError(f"{source}: monitors.channels.{sig}: unknown field(s) {unknown} "
                              f"(known: {', '.join(_FIELDS)})")
        kwargs = dict(entry)
        if isinstance(kwargs.get("range"), list):
            kwargs["range"] = tuple(kwargs["range"])
        try:
            out.append(ChannelSettings(str(sig), **kwargs))
        except ConfigError as e:
            raise ConfigError(f"{source}: {e}") from None
    return out
