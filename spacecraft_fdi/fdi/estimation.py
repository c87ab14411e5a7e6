# SPDX-License-Identifier: Apache-2.0
"""Fault identification: size and shape of each fault of the best diagnosis, from the residuals.

A residual generated from the model responds to a fault ``f`` through its fault expression
(``Residual.fault_expr``). Two responses are simple enough to invert, and the exonerating
classes of :mod:`spacecraft_fdi.detection.isolation` are exactly those:

* ``direct``: ``r - mu = c * f`` (``ARR7 = ... - f1``, ``ARR1 = ... - f_w1``), so
  ``y = (r - mu) / c`` *is* the fault's profile;
* ``derivative``: ``r - mu = c * der(f)`` (``ARR4 = Ix*der(f1) + ...``, ``ARR8 = ... -
  der(f_theta)``), so ``y = (1/c) * integral(r - mu)`` is the profile's change since the
  integration started; the integral starts :data:`PRE_S` before the episode opened, so a step
  that the filtered residual shows as a transient is integrated whole;
* ``integral``: ``r - mu = c * I(f)`` with ``I`` the residual's leaky integral
  (``dI/dt = f - I/tau``, ``tau`` the filter's ``leak_time_s``; ``ARR7 = ... - w0*integral(f3)``),
  so ``y = ((r - mu) + (1/tau) * integral(r - mu)) / c`` is the integral of the fault since the
  integration started, and its *slope* is the fault: reported as a ``bias`` of that size (a
  drift comes out as its mean over the fit window; the shape cannot be told from one slope).

* ``modulated``: ``r - mu = c(signals) * f`` with ``f`` plain and linear (the thermal loop's
  MSO7, heater power ``V_bus * (y_I - f_I)``). The coefficient is derived by sympy at
  derivation time (``fdi/derivation.estimator_coefficients``, within the session's
  ``sensitivity_s``), stored as a program tree over the bank's filter states
  (``residuals/program.py``: nothing from disk is compiled, a warm start imports no sympy)
  and evaluated every tick on the filtered signals the residual reads (:meth:`Estimator.step`
  ``filtered``); weighted least squares ``f = sum(c dev) / sum(c^2)`` for a bias, regressors
  ``c`` and ``c t`` for a drift (:class:`_WFit`), so ticks where ``|c|`` is small weigh
  little. When the coefficient's RMS over the fit window is below
  :data:`OBSERVABLE_FRACTION` of the largest ``|c|`` of the run's episodes (or it has been 0
  throughout) the fault is not observable through that residual: no estimate, the reason in
  :attr:`Estimator.no_estimate`, counted (:attr:`Estimator.no_estimate_count`). Used only when
  no supporting residual has a constant coefficient for the fault (those come first and their
  numbers do not change).

``mu`` is the residual's calibrated nominal block mean (``sequential`` calibration; 0 without).
``c`` is the constant coefficient, with the model parameters' values. For each fault of the best
diagnosis the estimator picks, among the episode's fired residuals, one that responds
``direct`` (else ``derivative``, else ``integral``, else ``modulated``) and fits
``y = b + a * (t - t1)`` by least squares over the ticks from ``t1`` = episode start +
:data:`SETTLE_S` (after the 0.1 Hz filters' transient) on.
Shape: ``drift`` when the slope is significant (``|a| > 4 sigma_a`` and it explains the
change over the fit window, ``|a| T > 0.5 |b|``), reported as its rate ``a`` (per s); else
``bias`` (a step in friction torque for a wheel, N·m), reported as the mean of ``y``.
Uncertainties come from the fit's residual scatter with the samples thinned to one per
:data:`DECORRELATION_S` (the filtered residual is correlated over several seconds).
A scale-factor fault is not identified (its profile depends on the unknown true signal); it
comes out as the bias or drift that best matches it over the episode, which is what the
numbers say and the docs state.

All sums are running sums (bounded memory, O(1) per tick and fitted residual), in the same
order in the streaming core and the batch engine, which share :class:`Estimator`.

Example (a signal-dependent coefficient: ``c`` = filter state 0, 2 then 4):
    >>> from spacecraft_fdi.residuals.program import Block
    >>> c = Block("R:f", "math", ("V__d0",), (), (["x", 0],), single=True).to_state()
    >>> e = Estimator({}, ("R",), mu=(0.0,), rate_hz=10.0, coefficients={"R": {"f": c}})
    >>> for k in range(2000):
    ...     v = 2.0 if k < 1000 else 4.0
    ...     e.step(k / 10.0, [v * 0.25], [True], episode_start=0.0, filtered=[v])
    >>> est = e.estimate({"f": ("R",)})["f"]
    >>> est["shape"], est["response"], round(est["value"], 3)
    ('bias', 'modulated', 0.25)

A constant one:
    >>> e = Estimator({"R": {"f": ("direct", -1.0)}}, ("R",), mu=(0.0,), rate_hz=10.0)
    >>> for k in range(2000):
    ...     e.step(k / 10.0, [-0.5], [True], episode_start=0.0)
    >>> est = e.estimate({"f": ("R",)})["f"]
    >>> est["shape"], round(est["value"], 3)
    ('bias', 0.5)
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Any

PRE_S = 30.0
"""The integral of a derivative-response residual starts this long before the episode (s)."""

SETTLE_S = 20.0
"""Fits start this long after the episode opened (filter transient, s)."""

DECORRELATION_S = 10.0
"""One effectively independent sample per this long, for the uncertainties (s)."""


_RANK = {"direct": 0, "derivative": 1, "integral": 2, "modulated": 3}
"""Response classes the estimator inverts, in order of preference (a constant coefficient
first: ``modulated`` is ``r = c(signals) f``, weighted least squares)."""

OBSERVABLE_FRACTION = 1e-3
"""A signal-dependent coefficient whose RMS over the fit window is below this fraction of the
largest ``|c|`` it has had in the run's episodes (or that has been 0 throughout) leaves the
fault unobservable through that residual: no estimate, with the reason, counted."""

NOT_OBSERVABLE = ("not observable: its coefficient {c} stayed near 0 over the fit window "
                  "(RMS {rms:.3g}, largest {peak:.3g})")
"""The reason recorded in :attr:`Estimator.no_estimate`."""


class _WFit:
    """Running weighted least-squares sums of ``dev = c * (b + a t)`` (module docstring):
    the regressors ``c`` and ``c t`` of a signal-dependent coefficient."""

    __slots__ = ("n", "scc", "sct", "sctt", "scty", "scy", "syy")

    def __init__(self) -> None:
        self.n = 0
        self.scc = self.sct = self.sctt = self.scy = self.scty = self.syy = 0.0

    def add(self, t: float, c: float, dev: float) -> None:
        self.n += 1
        cc = c * c
        self.scc += cc
        self.sct += cc * t
        self.sctt += cc * t * t
        self.scy += c * dev
        self.scty += c * t * dev
        self.syy += dev * dev

    def solve(self, thin: float) -> dict[str, float] | None:
        n = self.n
        if n < 3 or self.scc <= 0:
            return None
        mean = self.scy / self.scc
        s2b = max(self.syy - mean * self.scy, 0.0) / max(n - 1, 1)
        # thinning as _Fit: n / thin effective samples (at least 2)
        mean_sigma = math.sqrt(s2b / self.scc * min(thin, n / 2.0))
        den = self.scc * self.sctt - self.sct * self.sct
        span = self.sct / self.scc * 2.0
        if den <= 1e-12 * self.scc * max(self.sctt, 1e-300):
            return {"mean": mean, "mean_sigma": mean_sigma, "a": 0.0, "a_sigma": math.inf,
                    "b": mean, "span": 0.0}
        a = (self.scc * self.scty - self.sct * self.scy) / den
        b = (self.sctt * self.scy - self.sct * self.scty) / den
        sse = max(self.syy - b * self.scy - a * self.scty, 0.0)
        s2 = sse / max(n - 2, 1)
        a_sigma = math.sqrt(s2 * self.scc / den * thin)
        return {"mean": mean, "mean_sigma": mean_sigma, "a": a, "a_sigma": a_sigma,
                "b": b, "span": span}


class _Fit:
    """Running least-squares sums of ``y`` against ``t`` (times relative to ``t1``)."""

    __slots__ = ("n", "st", "stt", "sty", "sy", "syy")

    def __init__(self) -> None:
        self.n = 0
        self.st = self.stt = self.sy = self.sty = self.syy = 0.0

    def add(self, t: float, y: float) -> None:
        self.n += 1
        self.st += t
        self.stt += t * t
        self.sy += y
        self.sty += t * y
        self.syy += y * y

    def solve(self, thin: float) -> dict[str, float] | None:
        n = self.n
        if n < 3:
            return None
        den = n * self.stt - self.st * self.st
        mean = self.sy / n
        var_y = max(self.syy / n - mean * mean, 0.0)
        eff = max(n / thin, 2.0)
        if den <= 0:
            return {"mean": mean, "mean_sigma": math.sqrt(var_y / eff), "a": 0.0,
                    "a_sigma": math.inf, "b": mean, "span": 0.0}
        a = (n * self.sty - self.st * self.sy) / den
        b = (self.sy - a * self.st) / n
        sse = max(self.syy - 2 * a * self.sty - 2 * b * self.sy + a * a * self.stt
                  + 2 * a * b * self.st + n * b * b, 0.0)
        s2 = sse / max(n - 2, 1)
        a_sigma = math.sqrt(s2 * n / den * thin)
        span = self.st / n * 2.0
        return {"mean": mean, "mean_sigma": math.sqrt(var_y / eff), "a": a, "a_sigma": a_sigma,
                "b": b, "span": span}


class Estimator:
    """Least-squares fault estimates over an alarm episode (module docstring).

    Args:
        response: Residual id -> fault -> ``(class, coefficient)`` for the ``direct``,
            ``derivative`` and ``integral`` responses with a constant coefficient.
        ids: Residual ids, in the detector's order.
        mu: Nominal mean per residual.
        rate_hz: Tick rate (Hz).
        leak_time_s: The residuals' leaky-integrator time constant (s; ``inf``: a pure
            integral), for the ``integral`` responses.
        coefficients: Residual id -> fault -> the signal-dependent coefficient of a
            ``modulated`` response ``r = c(signals) f``: a program block state
            (``residuals/program.py``) over the filter states :meth:`step` is given
            (``fdi/derivation.estimator_coefficients``), or a callable of them (tests).
    """

    def __init__(self, response: Mapping[str, Mapping[str, tuple[str, float]]],
                 ids: Sequence[str], *, mu: Sequence[float], rate_hz: float,
                 leak_time_s: float = math.inf,
                 coefficients: Mapping[str, Mapping[str, Any]] | None = None) -> None:
        from spacecraft_fdi.residuals import program

        self.response = {r: dict(v) for r, v in response.items()}
        self._cfn: dict[tuple[str, str], Callable[..., Any]] = {}
        for rid, fs in (coefficients or {}).items():
            for f, st in fs.items():
                if f in self.response.get(rid, {}):
                    continue            # a constant coefficient through the same residual
                self._cfn[(rid, f)] = st if callable(st) else \
                    program.build(program.Block.from_state(st))
                self.response.setdefault(rid, {})[f] = ("modulated", math.nan)
        self.ids = tuple(ids)
        self.mu = [float(m) for m in mu]
        self.dt = 1.0 / float(rate_hz)
        self.thin = max(1.0, DECORRELATION_S * float(rate_hz))
        self._pre: list[deque[float]] = [deque(maxlen=max(1, round(PRE_S * rate_hz)))
                                         for _ in self.ids]
        self._episode: float | None = None
        self._int: list[float] = [0.0] * len(self.ids)
        self._fits: dict[tuple[int, str], _Fit] = {}
        self._wanted = [r in self.response and any(cls != "modulated" for cls, _c in
                                                   self.response[r].values())
                        for r in self.ids]
        self.inv_leak = 0.0 if not math.isfinite(leak_time_s) else 1.0 / float(leak_time_s)
        # per residual: (fault, class index, coefficient) of its responses (None: none)
        self._resp: list[tuple[tuple[str, int, float], ...] | None] = [
            tuple((f, _RANK[cls], c) for f, (cls, c) in self.response[r].items()
                  if cls in _RANK and cls != "modulated")
            if r in self.response else None for r in self.ids]
        # per residual: (fault, coefficient function) of its signal-dependent responses
        self._mod: list[tuple[tuple[str, Callable[..., Any]], ...]] = [
            tuple((f, self._cfn[(r, f)]) for f in self.response.get(r, {})
                  if (r, f) in self._cfn) for r in self.ids]
        for i, m in enumerate(self._mod):
            if m and self._resp[i] is None:
                self._resp[i] = ()
        self._wfits: dict[tuple[int, str], _WFit] = {}
        self._peak: dict[tuple[int, str], float] = {}
        self.no_estimate: dict[str, str] = {}
        """Fault -> why the last :meth:`estimate` gave none through a signal-dependent
        coefficient (:data:`NOT_OBSERVABLE`)."""
        self._no_now: set[str] = set()
        """Faults of the current episode whose last :meth:`estimate` gave none (not
        observable); an estimate later in the episode takes the fault out again."""
        self._no_before = 0
        """Such (episode, fault) pairs of the episodes that have ended."""
        self._index = {r: i for i, r in enumerate(self.ids)}

    @property
    def no_estimate_count(self) -> int:
        """(Episode, fault) pairs left without an estimate as not observable: counted once per
        episode, and only while no later tick of the episode gave one (bounded memory)."""
        return self._no_before + len(self._no_now)

    def step(self, stamp_s: float, r: Sequence[float], valid: Sequence[bool], *,
             episode_start: float | None, filtered: Sequence[float] | None = None) -> None:
        """Advance one tick (``valid``: the residual is neither STALE nor INVALID;
        ``filtered``: the bank's filter states, :attr:`ResidualStream.filtered`, for the
        signal-dependent coefficients: without them those responses are not fitted)."""
        if episode_start != self._episode:
            self._episode = episode_start
            self._fits = {}
            self._wfits = {}
            self._no_before += len(self._no_now)
            self._no_now = set()
            if episode_start is not None:
                self._int = [math.fsum(p) * self.dt for p in self._pre]
        if episode_start is None:       # outside an episode: the pre-episode windows only
            pre, mu = self._pre, self.mu
            for i, want in enumerate(self._wanted):
                if want:
                    v = r[i]
                    pre[i].append(v - mu[i] if valid[i] and math.isfinite(v) else 0.0)
            return
        dt = self.dt
        t1 = episode_start + SETTLE_S
        fits, integ, mu = self._fits, self._int, self.mu
        for i, resp in enumerate(self._resp):
            if resp is None:
                continue
            v = r[i]
            ok = valid[i] and math.isfinite(v)
            dev = (v - mu[i]) if ok else 0.0
            total = integ[i] = integ[i] + dev * dt
            if stamp_s < t1 or not ok:
                continue
            t = stamp_s - t1
            if filtered is not None and self._mod[i]:
                self._step_modulated(i, t, dev, filtered)
            for fault, kind, c in resp:
                y = dev / c if kind == 0 else total / c if kind == 1 else \
                    (dev + total * self.inv_leak) / c
                fit = fits.get((i, fault))
                if fit is None:
                    fit = fits[(i, fault)] = _Fit()
                fit.add(t, y)

    def _step_modulated(self, i: int, t: float, dev: float, filtered: Sequence[float]) -> None:
        wfits, peak = self._wfits, self._peak
        for fault, fn in self._mod[i]:
            try:
                c = float(fn(*filtered))
            except (ArithmeticError, ValueError):   # math mode: 1/0, overflow, domain
                continue                            # (c = 1/V with V filtered to 0.0)
            if not math.isfinite(c):
                continue
            key = (i, fault)
            if abs(c) > peak.get(key, 0.0):
                peak[key] = abs(c)
            fit = wfits.get(key)
            if fit is None:
                fit = wfits[key] = _WFit()
            fit.add(t, c, dev)

    def estimate(self, support: Mapping[str, Sequence[str]]) -> dict[str, dict[str, Any]]:
        """Fault -> ``{shape, value, sigma, residual, response, samples}`` for the faults given
        with the residuals supporting them (the best diagnosis); faults that no supporting
        residual responds to with a constant coefficient are left out."""
        out: dict[str, dict[str, Any]] = {}
        index = self._index
        self.no_estimate = {}
        for fault, rids in support.items():
            best: tuple[int, str, _Fit | _WFit] | None = None
            unobs: tuple[str, float, float] | None = None
            for rid in rids:
                i = index.get(rid)
                resp = self.response.get(rid, {}).get(fault)
                if i is None or resp is None:
                    continue
                fit: _Fit | _WFit | None = self._fits.get((i, fault)) \
                    if resp[0] != "modulated" else self._wfits.get((i, fault))
                if fit is None or fit.n < 3:
                    continue
                rank = _RANK.get(resp[0], 9)
                if isinstance(fit, _WFit):
                    p = self._peak.get((i, fault), 0.0)
                    rms = math.sqrt(fit.scc / fit.n)
                    if p <= 0.0 or rms < OBSERVABLE_FRACTION * p:
                        if unobs is None:
                            unobs = (rid, rms, p)
                        continue
                if best is None or rank < best[0] or (rank == best[0] and fit.n > best[2].n):
                    best = (rank, rid, fit)
            if best is None:
                if unobs is not None:
                    self.no_estimate[fault] = NOT_OBSERVABLE.format(
                        c=f"in {unobs[0]}", rms=unobs[1], peak=unobs[2])
                    self._no_now.add(fault)
                continue
            sol = best[2].solve(self.thin)
            if sol is None:
                continue
            drift = (math.isfinite(sol["a_sigma"]) and abs(sol["a"]) > 4 * sol["a_sigma"]
                     and abs(sol["a"]) * max(sol["span"], 1e-9) > 0.5 * abs(sol["b"]))
            cls = self.response[best[1]][fault][0]
            est: dict[str, Any]
            if cls == "integral":      # the fit is of the fault's integral: its slope
                if not math.isfinite(sol["a_sigma"]):
                    continue
                est = {"shape": "bias", "value": sol["a"], "sigma": sol["a_sigma"]}
            elif drift:
                est = {"shape": "drift", "value": sol["a"], "sigma": sol["a_sigma"],
                       "offset": sol["b"]}
            else:
                est = {"shape": "bias", "value": sol["mean"], "sigma": sol["mean_sigma"]}
            est.update({"residual": best[1], "response": cls, "samples": best[2].n})
            self._no_now.discard(fault)
            out[fault] = {k: (float(f"{v:.6g}") if isinstance(v, float) else v)
                          for k, v in est.items()}
        return out
