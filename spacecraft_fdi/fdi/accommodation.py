# SPDX-License-Identifier: Apache-2.0
"""Accommodation: the true value of an isolated faulty sensor, from the healthy ones.

FDI names the failed unit; the controller still needs the quantity that unit measured. For an
isolated **sensor** fault (a component whose hypothesis is the only candidate, so its
:class:`~spacecraft_fdi.contract.ComponentState` is FAULT, and the hypothesis is a measurement
fault: the model's own sensor fault ``g1 = wx + f1`` or a unit's sensor hypothesis
``f_w1.sensor``), every other signal is taken as healthy and a residual that reads the faulty
signal ``s`` is **solved for it**, through the model, each tick.

**The residual equation, solved numerically.** Write the measurement as ``s = s_true + d``.
Every signal goes through the same state-variable filter ``H`` before the residual, so for a
residual that depends on ``s`` linearly with constant coefficients,

    r - mu = sum_k a_k y^(k) + sum_j b_j I_j,     I_j' = c_j y - I_j / tau,     y = H d

(``y^(k)`` the k-th derivative, ``I_j`` the residual's leaky integrals of ``s``, ``mu`` its
calibrated nominal mean). The coefficients are read **numerically** from the compiled residual
programs of the bank (central differences of the residual and its integrands with respect to
the filter states of ``s``, at three operating points, which must agree: the dependence is
linear with constant coefficients, else the residual is no route for ``s``). No sympy, no names:
the same code for any model and interface. With ``m`` the highest order whose ``a_m`` is not
zero, the relation is a linear ODE for ``y`` driven by ``r - mu``; it is integrated exactly
(zero-order hold, matrix exponential) from :data:`PRE_S` before the alarm episode opened (a
fault starts after that; ``y = 0`` before it). ``m = 0`` is the direct case (ARR8 ``g2 + w0 -
der(theta_u)``); ``m = 1`` integrates (ARR4 ``Ix*der(g1) + ...``: a gyro rate from the wheel
momentum). A route is kept only if the ODE is not unstable (eigenvalues with real part at most
0) and reproduces a synthetic cubic (:func:`_delays`).

**The value.** ``z = H(s) - y`` (the signal's filtered value, a filter state of the bank, less
the correction aligned with it) is ``H(s_true)``: the fault's own transient cancels (a step, a
saturation), and so does the faulty sensor's own noise. The filter is then undone,

    s_hat = z + L z' + K z'' + M z^(3)          (differences of z over the tick)

the inverse of the order-3 SVF, ``(1 + s/wc)^3``, with ``L``, ``K``, ``M`` (and each route's
alignment) measured on a cubic fed through a fresh stream of the bank: the SVF's delay and its
discretisation's, about ``3/wc``, ``3/wc^2``, ``1/wc^3`` (without it the value lagged the
truth by 4.7 s).

**Uncertainty** (1 sigma, the signal's unit): the residual's nominal noise propagated through
the same discrete system, ``P <- Ad P Ad' + Bd Bd' q`` with ``q = N sigma_L^2`` (``sigma_L`` the
calibrated long-run spread of its ``N``-tick block means: ``detection/sequential.py``), the
tick-level nominal spread of the direct part and of the rate, acceleration and jerk the inverse
uses (``3 wc^2`` per derivative order, filtered noise), and the last order's term
``M z^(3)`` itself as the truncation estimate (a kink of the true signal the filter cannot
follow, noise the inverse amplifies). Without a sequential calibration ``q = (rate / cutoff)
nominal_sigma^2``; without ``nominal_sigma`` the threshold over ``k_sigma``. A residual with
neither (no thresholds file) gives no route.

**Choice.** Every route of a signal runs during an episode; each tick the valid route (the
residual warm, every *other* signal it reads good this tick, never interrupted since its
start) with the smallest sigma gives the value. An integrating route interrupted by an invalid
tick after the episode opened stays out until the next episode (its integral lost data).

**None is never silent.** When a sensor's unit is FAULT but no value can be given (no route
for the signal, every route invalid or interrupted, or the unit's candidates mix a process
fault and a measurement fault), the output still carries a :class:`Reconstruction` for the
signal, with ``value = None`` and the reason, and the core counts the tick
(``stats['unreconstructed']``). A process fault (wheel friction ``f_w1``) has a healthy
measurement: nothing is reconstructed.

Limits: a fault that started more than :data:`PRE_S` before its episode opened (a slow drift
found late) leaves its value at that time uncorrected; the true signal's content above the
SVF cutoff is not recovered; a wrong isolation gives a wrong value (the accommodation trusts
the isolation). docs/accommodation.md; ``bench/bench_accommodation.py``.

Example:
    >>> import math
    >>> a, b = _discretise([[0.0]], [1.0], 0.1)        # y' = e
    >>> round(a[0][0], 6), round(b[0], 6)
    (1.0, 0.1)
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from spacecraft_fdi.errors import ConfigError

if TYPE_CHECKING:
    from spacecraft_fdi.fdi.pipeline import Pipeline

PRE_S = 30.0
"""Routes integrate from this long before the episode opened (s), as the fault estimates."""

_H = 1e-2
"""Central-difference step on the filter states (the dependence is linear: any step)."""

_REL_TOL = 1e-6
"""Coefficients at the operating points must agree within this (relative to the largest)."""


@dataclass(frozen=True)
class Reconstruction:
    """The reconstructed true value of one faulty sensor signal at a tick.

    Attributes:
        signal: Model signal (``g2``).
        stream: Its stream (``gyro``).
        component: Its unit (``gyro2``).
        fault: The isolated hypothesis (``f2``, ``f_w1.sensor``).
        value: Estimate of the true signal (the signal's unit); ``None``: none this tick.
        sigma: 1-sigma uncertainty (the signal's unit); ``None`` with ``value``.
        measured: The value the filters were fed (the measurement, held during a dropout).
        residual: The residual solved for it ('' when none).
        order: Highest derivative of the correction solved for (0 direct, 1 integrated; -1).
        reason: Why there is no value ('' when there is one).
        sample: The stream's sample at the tick, the values the filters were fed in channel
            order, this signal's replaced by ``value`` (NaN for a channel no residual reads);
            empty without a value. What ``fdi/reconstructed/<stream>`` carries.
    """

    signal: str
    stream: str
    component: str
    fault: str
    value: float | None
    sigma: float | None
    measured: float
    residual: str = ""
    order: int = -1
    reason: str = ""
    sample: tuple[float, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (numbers rounded to 9 significant digits; NaN as ``None``)."""
        def num(v: float | None) -> float | None:
            return None if v is None or not math.isfinite(v) else float(f"{v:.9g}")
        return {"signal": self.signal, "stream": self.stream, "component": self.component,
                "fault": self.fault, "value": num(self.value), "sigma": num(self.sigma),
                "measured": num(self.measured), "residual": self.residual, "order": self.order,
                "reason": self.reason}


@dataclass(frozen=True)
class Route:
    """One residual solved for one signal's correction ``y`` (module docstring).

    Attributes:
        residual: Residual id; ``index`` its position in the bank.
        signal: Model signal; ``sig_index`` its position in the bank's signals.
        order: ``m``, the highest derivative order of ``y`` with a non-zero coefficient.
        ad, bd: The discrete system ``x <- ad x + bd e`` (``e = r - mu``).
        c, d: Output ``y = c x + d e``.
        q: Per-tick variance of ``e`` driving the states; ``v``: tick-level variance of ``e``.
        mu: The residual's nominal mean.
    """

    residual: str
    index: int
    signal: str
    sig_index: int
    order: int
    ad: tuple[tuple[float, ...], ...]
    bd: tuple[float, ...]
    c: tuple[float, ...]
    d: float
    q: float
    v: float
    mu: float
    a: tuple[tuple[float, ...], ...] = ()
    """The continuous system ``x' = a x + b e`` (for the rate of ``y``)."""
    b: tuple[float, ...] = ()
    lag_s: float = 0.0
    """The filter's delay compensation, first order (s; measured: :func:`_delays`)."""
    lag2_s2: float = 0.0
    """Its second-order coefficient (s^2): ``x = z + lag_s z' + lag2_s2 z''`` for
    ``z = H x``."""
    lag3_s3: float = 0.0
    """Third order (s^3): with it the SVF's inverse, ``(1 + s/wc)^3``, near exactly."""
    align_s: float = 0.0
    """The solver's alignment with the filter (s): ``y + align_s y' + align2_s2 y''``."""
    align2_s2: float = 0.0
    v_rate: float = 0.0
    """Tick-level variance of the first difference of ``e`` over ``dt`` (``3 wc^2 v``)."""
    v_acc: float = 0.0
    """Tick-level variance of its second difference over ``dt^2`` (``(3 wc^2)^2 v``)."""
    v_jerk: float = 0.0
    """Of its third difference over ``dt^3`` (``(3 wc^2)^3 v``)."""
    others: tuple[int, ...] = ()
    """Bank indices of the other signals the residual reads (they must be good)."""


def _expm(m: Sequence[Sequence[float]]) -> list[list[float]]:
    """Matrix exponential of a small matrix: scaling and squaring of an 18-term Taylor sum
    (the route systems have at most a few states; no scipy call per route)."""
    n = len(m)
    norm = max((sum(abs(float(v)) for v in row) for row in m), default=0.0)
    sq = 0
    while norm > 0.5:
        norm /= 2.0
        sq += 1
    a = [[float(v) / 2.0 ** sq for v in row] for row in m]

    def mul(x: list[list[float]], y: list[list[float]]) -> list[list[float]]:
        return [[sum(x[i][k] * y[k][j] for k in range(n)) for j in range(n)] for i in range(n)]

    out = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    term = [row[:] for row in out]
    for k in range(1, 18):
        term = [[v / k for v in row] for row in mul(term, a)]
        out = [[out[i][j] + term[i][j] for j in range(n)] for i in range(n)]
    for _ in range(sq):
        out = mul(out, out)
    return out


def _discretise(a: Sequence[Sequence[float]], b: Sequence[float], dt: float
                ) -> tuple[tuple[tuple[float, ...], ...], tuple[float, ...]]:
    """Zero-order-hold discretisation of ``x' = a x + b e`` over ``dt``: ``(ad, bd)``."""
    n = len(a)
    aug = [[*(float(a[i][j]) * dt for j in range(n)), float(b[i]) * dt] for i in range(n)]
    aug.append([0.0] * (n + 1))
    e = _expm(aug)
    return (tuple(tuple(e[i][:n]) for i in range(n)), tuple(e[i][n] for i in range(n)))


def _stable(a: Sequence[Sequence[float]]) -> bool:
    import numpy as np

    if not a:
        return True
    ev = np.linalg.eigvals(np.asarray(a, dtype=float))
    scale = max(1.0, float(np.max(np.abs(ev))))
    return bool(np.all(ev.real <= 1e-9 * scale))


def _partials(f: Any, point: list[float], cols: Sequence[int]) -> list[float] | None:
    """Central differences of ``f(*point)`` (a scalar) along ``cols``; ``None`` if not finite."""
    out = []
    for j in cols:
        hi = list(point)
        lo = list(point)
        hi[j] += _H
        lo[j] -= _H
        try:
            v = (float(f(*hi)) - float(f(*lo))) / (2 * _H)
        except (ArithmeticError, ValueError):
            return None
        if not math.isfinite(v):
            return None
        out.append(v)
    return out


def _constant(samples: list[list[float]]) -> list[float] | None:
    """The common value of the partials at every point (``None``: they differ)."""
    first = samples[0]
    scale = max([abs(v) for s in samples for v in s] + [0.0])
    for s in samples[1:]:
        for x, y in zip(first, s, strict=True):
            if abs(x - y) > _REL_TOL * max(scale, 1e-300):
                return None
    return [0.0 if abs(v) <= 1e-12 * scale else v for v in first]


def linear_routes(pipe: Pipeline) -> tuple[dict[str, list[Route]], dict[str, str]]:
    """Every route of every measured signal the residuals read (module docstring).

    Returns:
        ``(routes, why)``: signal -> its routes (best first by their steady sigma), and
        signal -> why it has none (for the signals with none).
    """
    bank = pipe.bank
    n = bank.order
    sigs = bank.signals
    nargs = len(sigs) * n
    f_all = bank._f_stream
    integ = bank._int_stream
    nint = len(integ)
    nst = len(bank._ode_stream)
    with_states = set(bank.state_residual)
    rng = random.Random(20261223)
    points = [[0.0] * (nargs + nint + nst)] + [
        [rng.uniform(-1.0, 1.0) for _ in range(nargs + nint + nst)] for _ in range(2)]
    dt = bank.dt
    tau = bank.spec.leak_time_s
    thr = pipe.threshold_file
    measured = set(pipe.model.measured)
    routes: dict[str, list[Route]] = {}
    why: dict[str, str] = {}
    for i, rid in enumerate(bank.ids):
        cols_used = [j for j in range(len(sigs)) if bank.uses[i, j]]
        for j in cols_used:
            s = sigs[j]
            if s not in measured:
                continue
            if i in with_states:
                why.setdefault(s, f"{rid} integrates a state")
                continue

            def r_i(*x: float, _i: int = i) -> float:
                return float(f_all(*x)[_i])

            cols = [j * n + k for k in range(n)]
            got = [_partials(r_i, p, cols) for p in points]
            if any(g is None for g in got):
                why.setdefault(s, f"{rid}: not finite at the test points")
                continue
            a = _constant([g for g in got if g is not None])
            if a is None:
                why.setdefault(s, f"{rid} is not linear in {s} with constant coefficients")
                continue
            icols = [nargs + q for q in range(nint)]
            gb = [_partials(r_i, p, icols) for p in points]
            beta = _constant([g for g in gb if g is not None]) if all(
                g is not None for g in gb) else None
            if beta is None:
                why.setdefault(s, f"{rid}: its integrals enter nonlinearly")
                continue
            ok = True
            ints: list[tuple[float, float]] = []
            for q, bq in enumerate(beta):
                if bq == 0.0:
                    continue

                def e_q(*x: float, _q: int = q) -> float:
                    return float(integ[_q](*x[:nargs], *x[nargs:nargs + _q],
                                           *([0.0] * (nint - _q + nst))))

                gq = [_partials(e_q, p, cols + [nargs + w for w in range(q)]) for p in points]
                gamma = _constant([g for g in gq if g is not None]) if all(
                    g is not None for g in gq) else None
                if gamma is None or any(gamma[1:]):
                    ok = False     # a derivative of s or another integral inside: unsupported
                    break
                if gamma[0] != 0.0:
                    ints.append((bq, gamma[0]))
            if not ok:
                why.setdefault(s, f"{rid}: an integral of {s} this solver does not take")
                continue
            m = max((k for k in range(n) if a[k] != 0.0), default=-1)
            if m < 0:
                why.setdefault(s, f"{rid} reads {s} only through an integral")
                continue
            noise = _noise(pipe, i, thr)
            if noise is None:
                why.setdefault(s, f"{rid} has no calibrated noise (thresholds file)")
                continue
            q_long, v_tick = noise
            p = len(ints)
            am = a[m]
            if m == 0:
                # y = (e - sum b I) / a0;  I_j' = c_j y - I_j / tau
                amat = [[ints[r][1] * (-ints[c][0]) / am - (1.0 / tau if r == c else 0.0)
                         for c in range(p)] for r in range(p)]
                bvec = [ints[r][1] / am for r in range(p)]
                cvec = tuple(-ints[c][0] / am for c in range(p))
                dval = 1.0 / am
            else:
                size = m + p
                amat = [[0.0] * size for _ in range(size)]
                bvec = [0.0] * size
                for k in range(m - 1):
                    amat[k][k + 1] = 1.0
                for k in range(m):
                    amat[m - 1][k] = -a[k] / am
                for c, (bq, _g) in enumerate(ints):
                    amat[m - 1][m + c] = -bq / am
                bvec[m - 1] = 1.0 / am
                for c, (_b, g) in enumerate(ints):
                    amat[m + c][0] = g
                    amat[m + c][m + c] = -1.0 / tau
                cvec = tuple(1.0 if k == 0 else 0.0 for k in range(size))
                dval = 0.0
            if not _stable(amat):
                why.setdefault(s, f"{rid}: solved for {s} it is unstable")
                continue
            if amat:
                ad, bd = _discretise(amat, bvec, dt)
            else:
                ad, bd = (), ()
            mu = 0.0
            if pipe.sequential and pipe.sequential[i] is not None:
                mu = float(pipe.sequential[i].mu)  # type: ignore[union-attr]
            wc = 2.0 * math.pi * bank.spec.cutoff_hz
            routes.setdefault(s, []).append(Route(
                residual=rid, index=i, signal=s, sig_index=j, order=m, ad=ad, bd=bd, c=cvec,
                d=dval, q=q_long, v=v_tick, mu=mu, a=tuple(tuple(row) for row in amat),
                b=tuple(bvec), lag_s=n / wc, v_rate=3.0 * wc * wc * v_tick,
                v_acc=(3.0 * wc * wc) ** 2 * v_tick, v_jerk=(3.0 * wc * wc) ** 3 * v_tick,
                others=tuple(c for c in cols_used if c != j)))
    baseline = _baseline(bank) if routes else []
    for s in list(routes):
        base, fits = _delays(bank, routes[s], baseline)
        kept = []
        for r, fitted in zip(routes[s], fits, strict=True):
            if fitted is None or base is None:
                why.setdefault(s, f"{r.residual} solved for {s} does not follow a cubic")
            else:
                kept.append(replace(r, align_s=fitted[0], align2_s2=fitted[1], lag_s=base[0],
                                    lag2_s2=base[1], lag3_s3=base[2]))
        if kept:
            routes[s] = kept
        else:
            del routes[s]
    for s, rs in routes.items():
        rs.sort(key=lambda r: (r.order, math.sqrt(r.v) * abs(r.d)))
        why.pop(s, None)
    return routes, why


CAL_S = 60.0
"""Length of the synthetic cubic each route is checked and timed on (s)."""

_CAL_JERK = 1e-5
"""Its third derivative (signal units per s^3; the dependence is linear: any size)."""


def _baseline(bank: Any) -> list[list[float]]:
    """The bank's residuals over :data:`CAL_S` with every signal 0 (for :func:`_delays`)."""
    st = bank.stream()
    x0 = [0.0] * len(bank.signals)
    return [list(st.step(x0)) for _ in range(max(10, round(CAL_S / bank.dt)))]


def _fit(target: Sequence[float], feats: Sequence[Sequence[float]], scale: float
         ) -> tuple[float, ...] | None:
    """Least squares ``target = sum_i p_i feats[i]``; ``None`` when it does not fit (a
    residual above 1e-4 of ``scale``, the input's size) or is degenerate; zeros when the
    target is 0 within 1e-9 of ``scale`` (nothing to compensate)."""
    import numpy as np

    t = np.asarray(target, dtype=float)
    if float(np.max(np.abs(t))) <= 1e-9 * scale:
        return (0.0,) * len(feats)
    m = np.asarray(feats, dtype=float).T
    if not (np.all(np.isfinite(m)) and np.all(np.isfinite(t))):
        return None
    coef, _res, rank, _sv = np.linalg.lstsq(m, t, rcond=None)
    if rank < len(feats):
        return None
    worst = float(np.max(np.abs(t - m @ coef)))
    if not np.all(np.isfinite(coef)) or worst > 1e-4 * scale:
        return None
    return tuple(float(c) for c in coef)


def _delays(bank: Any, routes: Sequence[Route], baseline: Sequence[Sequence[float]]
            ) -> tuple[tuple[float, ...] | None, list[tuple[float, ...] | None]]:
    """The delay compensations, measured on a parabola ``d = a t^2 / 2`` fed to the signal
    (every other signal 0) through a fresh stream of the bank and each route's own solver,
    fitted over the settled second half. The signal's filtered value ``f = H d`` gives the
    first item: ``d - f = L f' + K f''`` with ``f'``, ``f''`` its first and second differences
    (``L`` about ``n / wc``, ``K`` about ``n (n - 1) / (2 wc^2)``: the SVF's delay with its
    discretisation). Each route gives its alignment with the filter: with the parabola as the
    fault, ``f - y = Lr y' + Kr y''`` (rate and acceleration as at run time; ``Lr`` is a
    fraction of a tick). ``None``: no fit (a route that does not invert the residual)."""
    if not routes:
        return None, []
    j = routes[0].sig_index
    n = bank.order
    n_sig = len(bank.signals)
    ticks = len(baseline)
    dt = bank.dt
    ramp = bank.stream()
    states = [_RouteState(r) for r in routes]
    rows: list[list[tuple[float, float, float]]] = [[] for _ in routes]
    base_rows: list[tuple[float, float, float, float]] = []
    x0 = [0.0] * n_sig
    diff = _Diff(dt)
    for k in range(ticks):
        rb = baseline[k]
        xr = list(x0)
        t = k * dt
        d = _CAL_JERK * t * t * t / 6.0
        xr[j] = d
        rr = ramp.step(xr)
        f0 = float(ramp.filtered[j * n])
        rate0, acc0, jerk0 = diff.step(f0)
        for q, st in enumerate(states):
            i = st.route.index
            e = float(rr[i]) - float(rb[i])
            st.advance(e)
            y, rate, acc = st.solution(e, dt)
            if k >= ticks // 2:
                rows[q].append((f0 - y, rate, acc))
        if k >= ticks // 2:
            base_rows.append((d - f0, rate0, acc0, jerk0))
    size = _CAL_JERK * ((ticks - 1) * dt) ** 3 / 6.0
    base = _fit([r[0] for r in base_rows], [[r[q] for r in base_rows] for q in (1, 2, 3)],
                size)
    if base is not None and not 0.0 <= base[0] < 1e4:
        base = None
    return base, [_fit([r[0] for r in rw], [[r[q] for r in rw] for q in (1, 2)], size)
                  for rw in rows]


class _Diff:
    """First, second and third differences of a sequence over ``dt`` (0 until known)."""

    __slots__ = ("acc_prev", "dt", "prev", "rate_prev")

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.prev: float | None = None
        self.rate_prev: float | None = None
        self.acc_prev: float | None = None

    def step(self, v: float) -> tuple[float, float, float]:
        prev, rp, ap = self.prev, self.rate_prev, self.acc_prev
        self.prev = v
        if prev is None:
            return 0.0, 0.0, 0.0
        rate = (v - prev) / self.dt
        self.rate_prev = rate
        if rp is None:
            return rate, 0.0, 0.0
        acc = (rate - rp) / self.dt
        self.acc_prev = acc
        if ap is None:
            return rate, acc, 0.0
        return rate, acc, (acc - ap) / self.dt

    def reset(self) -> None:
        self.prev = self.rate_prev = self.acc_prev = None


def _noise(pipe: Pipeline, i: int, thr: Any) -> tuple[float, float] | None:
    """``(q, v)``: per-tick variance driving the states and tick-level variance of residual
    ``i`` (module docstring); ``None`` without a calibration."""
    if thr is None:
        return None
    entry = thr.entry(pipe.arrs[i].equations)
    if entry is None:
        return None
    sd = float(entry.nominal_sigma)
    if not (math.isfinite(sd) and sd > 0):
        t = float(entry.threshold)
        if not (math.isfinite(t) and t > 0):
            return None
        sd = t / float(thr.k_sigma)
    v = sd * sd
    seq = pipe.sequential[i] if pipe.sequential else None
    if seq is not None and math.isfinite(seq.sigma) and seq.sigma > 0:
        q = seq.block_ticks * seq.sigma ** 2
    else:
        q = max(1.0, pipe.config.eval_rate_hz / pipe.bank.spec.cutoff_hz) * v
    return q, v


class _RouteState:
    """One route's running solution: states ``x``, their covariance ``P``, interrupted?"""

    __slots__ = ("broken", "e_prev", "p", "rate_prev", "route", "sol", "x", "zdiff")

    def __init__(self, route: Route) -> None:
        self.route = route
        self.reset()

    def reset(self) -> None:
        k = len(self.route.bd)
        self.x = [0.0] * k
        self.p = [[0.0] * k for _ in range(k)]
        self.broken = False
        self.e_prev: float | None = None
        self.rate_prev: float | None = None
        self.sol: tuple[float, float, float, float] | None = None
        self.zdiff = _Diff(1.0)

    def advance(self, e: float) -> None:
        r = self.route
        ad, bd, x, p = r.ad, r.bd, self.x, self.p
        k = len(x)
        if not k:
            return
        if k == 1:      # the common case (one integral): scalars
            a0, b0 = ad[0][0], bd[0]
            x[0] = a0 * x[0] + b0 * e
            p[0][0] = a0 * a0 * p[0][0] + b0 * b0 * r.q
            return
        nx = [sum(ad[i][j] * x[j] for j in range(k)) + bd[i] * e for i in range(k)]
        ap = [[sum(ad[i][m] * p[m][j] for m in range(k)) for j in range(k)] for i in range(k)]
        self.p = [[sum(ap[i][m] * ad[j][m] for m in range(k)) + bd[i] * bd[j] * r.q
                   for j in range(k)] for i in range(k)]
        self.x = nx

    def solution(self, e: float, dt: float) -> tuple[float, float, float]:
        """``(y, y', y'')`` after this tick's ``e`` (call once per tick, after
        :meth:`advance`): the rate from the system (``m >= 1``) or the difference of ``e``
        (``m = 0``), the acceleration the difference of the rate."""
        r = self.route
        c, x = r.c, self.x
        k = len(c)
        ep, rp = self.e_prev, self.rate_prev
        if k == 1 and r.order == 1:     # one integrator, the common case: scalars
            y = c[0] * x[0]
            rate = r.a[0][0] * x[0] + r.b[0] * e
            self.e_prev, self.rate_prev = e, rate
            return y, rate, (0.0 if rp is None else (rate - rp) / dt)
        if not k:                       # direct, no integral: y = d e
            y = r.d * e
            rate = 0.0 if ep is None else r.d * (e - ep) / dt
            self.e_prev, self.rate_prev = e, rate
            return y, rate, (0.0 if rp is None else (rate - rp) / dt)
        y = sum(ci * xi for ci, xi in zip(c, x, strict=True)) + r.d * e
        if r.order >= 1:
            row = r.a[0]
            rate = sum(row[j] * x[j] for j in range(k)) + r.b[0] * e
        else:
            xdot = [sum(r.a[i][j] * x[j] for j in range(k)) + r.b[i] * e for i in range(k)]
            de = 0.0 if self.e_prev is None else (e - self.e_prev) / dt
            rate = sum(ci * xi for ci, xi in zip(c, xdot, strict=True)) + r.d * de
        acc = 0.0 if self.rate_prev is None else (rate - self.rate_prev) / dt
        self.e_prev = e
        self.rate_prev = rate
        return y, rate, acc

    def track(self, e: float, f0: float, dt: float) -> tuple[float, float, float, float]:
        """One tick (after :meth:`advance`): ``z = f0 - y_aligned``, the filtered measurement
        less the aligned correction (``H s_true``, module docstring), and its differences."""
        r = self.route
        y, rate, acc = self.solution(e, dt)
        z = f0 - (y + r.align_s * rate + r.align2_s2 * acc)
        self.zdiff.dt = dt
        return (z, *self.zdiff.step(z))

    def sigma(self) -> float:
        """1-sigma of ``z + L z' + K z'' + M z^(3)`` from the residual's noise (module
        docstring)."""
        r = self.route
        c, p = r.c, self.p
        k = len(c)
        var = sum(c[i] * p[i][j] * c[j] for i in range(k) for j in range(k))
        var += r.d * r.d * r.v
        if r.order >= 1:
            row = r.a[0]
            b2 = r.b[0] * r.b[0]
            var_rate = b2 * r.v + sum(
                row[i] * p[i][j] * row[j] for i in range(k) for j in range(k))
            var_acc, var_jerk = b2 * r.v_rate, b2 * r.v_acc
        else:
            d2 = r.d * r.d
            var_rate, var_acc, var_jerk = d2 * r.v_rate, d2 * r.v_acc, d2 * r.v_jerk
        return math.sqrt(max(var + r.lag_s ** 2 * var_rate + r.lag2_s2 ** 2 * var_acc
                             + r.lag3_s3 ** 2 * var_jerk, 0.0))


def sensor_streams(pipe: Pipeline) -> tuple[str, ...]:
    """The streams carrying a measured signal of a component (those a reconstruction can be
    published on), in interface order."""
    iface = pipe.interface
    measured = set(pipe.model.measured)
    have = {iface.stream_of(c.signal) for c in iface.components if c.signal in measured}
    return tuple(s for s in iface.stream_names if s in have)


class Reconstructor:
    """Per tick: the reconstructed value of each isolated faulty sensor (module docstring).

    Args:
        pipe: The pipeline (bank, thresholds, interface, sensor hypotheses).

    Raises:
        ConfigError: the pipeline's bank and interface disagree (a bug, not an input).
    """

    def __init__(self, pipe: Pipeline) -> None:
        from spacecraft_fdi.fdi.derivation import SENSOR_SUFFIX

        self.routes, self.why = linear_routes(pipe)
        iface = pipe.interface
        self.signals = pipe.signals
        self._sig_pos = {s: k for k, s in enumerate(self.signals)}
        faults = set(pipe.faults)
        # hypothesis -> (component, signal) for the measurement faults of the units
        self.sensor: dict[str, tuple[str, str]] = {}
        self.process: set[str] = set()
        measured = set(pipe.model.measured)
        for comp in iface.components:
            if not comp.signal or comp.signal not in measured:
                if comp.fault:
                    self.process.add(comp.fault)
                continue
            pseudo = comp.fault + SENSOR_SUFFIX
            if pseudo in faults:
                self.sensor[pseudo] = (comp.name, comp.signal)
                self.process.add(comp.fault)
            else:
                self.sensor[comp.fault] = (comp.name, comp.signal)
        for s in self.routes:
            if s not in self._sig_pos:
                raise ConfigError(f"accommodation: route signal {s} not in the bank")
        self._stream = {s: iface.stream_of(s) for _c, s in self.sensor.values()}
        self._stream_signals = dict(iface.streams_table)
        self._unit_of = dict(iface.fault_component)
        self.streams: tuple[str, ...] = sensor_streams(pipe)
        """Streams carrying a sensor that can be reconstructed (a route or not)."""
        self._states = {s: [_RouteState(r) for r in rs] for s, rs in self.routes.items()}
        used = sorted({r.index for rs in self.routes.values() for r in rs})
        self._used = used
        self._route_sigs = sorted({r.sig_index for rs in self.routes.values() for r in rs})
        self._dt = pipe.bank.dt
        self._order = pipe.bank.order
        self._n_res = len(pipe.bank.ids)
        rate = 1.0 / pipe.bank.dt
        self._pre: deque[tuple[list[float], list[bool], list[float]]] = deque(
            maxlen=max(1, round(PRE_S * rate)))
        self._episode: float | None = None
        self.unreconstructed = 0
        """Ticks x signals where a faulty sensor got no value (``value None``)."""

    def _route_ok(self, st: _RouteState, warm: Sequence[bool],
                  sig_bad: Sequence[bool] | None) -> bool:
        r = st.route
        if not warm[r.index]:
            return False
        return sig_bad is None or not any(sig_bad[c] for c in r.others)

    def step(self, stamp_s: float, rl: Sequence[float], warm: Sequence[bool],
             sig_bad: Sequence[bool] | None, held: Sequence[float],
             filtered: Sequence[float], candidates: tuple[tuple[str, ...], ...],
             episode_start: float | None) -> Mapping[str, Reconstruction]:
        """Advance one tick; return signal -> :class:`Reconstruction` for the faulty sensors.

        Args:
            rl: Every residual as computed (finite even where flagged INVALID by the faulty
                signal itself: the filters hold its last good value).
            warm: Per residual: past the filter warm-up.
            sig_bad: Per bank signal: bad this tick (non-finite, stale, re-warming);
                ``None``: all good.
            held: Per bank signal: the value the filters were fed.
            filtered: The filter states, ``order`` per bank signal (the residuals' inputs).
        """
        if len(rl) != self._n_res or len(warm) != self._n_res:
            raise ValueError(f"accommodation: {len(rl)} residual values, expected "
                             f"{self._n_res} ({len(warm)} warm flags)")
        n_sig = len(self.signals)
        if len(held) != n_sig or (sig_bad is not None and len(sig_bad) != n_sig):
            raise ValueError(f"accommodation: {len(held)} signal values, expected {n_sig}")
        if len(filtered) != n_sig * self._order:
            raise ValueError(f"accommodation: {len(filtered)} filter states, expected "
                             f"{n_sig * self._order} ({self._order} per signal)")
        if episode_start != self._episode:
            self._episode = episode_start
            if episode_start is not None:
                self._start()
        if episode_start is None:
            n = self._order
            self._pre.append(([rl[i] for i in self._used], [warm[i] for i in self._used],
                              [filtered[j * n] for j in self._route_sigs]))
            return {}
        n = self._order
        for rs in self._states.values():
            for st in rs:
                r = st.route
                e = float(rl[r.index]) - r.mu
                if not self._route_ok(st, warm, sig_bad) or not math.isfinite(e):
                    if r.bd:        # an integral lost data; a direct route has no memory
                        st.broken = True
                    st.sol = None
                    st.e_prev = st.rate_prev = None
                    st.zdiff.reset()
                    continue
                if st.broken:
                    st.sol = None
                    continue
                st.advance(e)
                st.sol = st.track(e, float(filtered[r.sig_index * n]), self._dt)
        return self._answer(held, filtered, candidates)

    def _start(self) -> None:
        """A new episode: every route restarts from zero at the start of the pre-window."""
        pos = {idx: k for k, idx in enumerate(self._used)}
        spos = {j: k for k, j in enumerate(self._route_sigs)}
        for rs in self._states.values():
            for st in rs:
                st.reset()
                k = pos[st.route.index]
                q = spos[st.route.sig_index]
                for vals, ok, f0s in self._pre:
                    e = float(vals[k]) - st.route.mu
                    if not ok[k] or not math.isfinite(e):
                        st.reset()      # not usable yet: start after it
                        continue
                    st.advance(e)
                    st.track(e, float(f0s[q]), self._dt)

    def _answer(self, held: Sequence[float], filtered: Sequence[float],
                candidates: tuple[tuple[str, ...], ...]) -> Mapping[str, Reconstruction]:
        flat = {f for g in candidates for f in g}
        if not flat:
            return {}
        units = {self.sensor[f][0] if f in self.sensor else self._unit_of.get(f, f)
                 for f in flat}
        sensors = [f for f in flat if f in self.sensor]
        if len(units) != 1 or not sensors:
            return {}
        hyp = sensors[0]
        comp, sig = self.sensor[hyp]
        stream = self._stream[sig]
        j = self._sig_pos.get(sig)
        meas = float(held[j]) if j is not None else math.nan
        if len(flat) > 1:
            reason = (f"the candidates {sorted(flat)} mix a measurement and a process fault "
                      f"of {comp}")
            return self._none(sig, stream, comp, hyp, meas, reason)
        best: tuple[float, float, Route] | None = None
        states = self._states.get(sig, [])
        for st in states:
            if st.sol is None:
                continue
            r = st.route
            z, zr, za, zj = st.sol
            sd = st.sigma()
            # z = H s_true (the fault's transient cancels), the filter undone
            value = z + r.lag_s * zr + r.lag2_s2 * za + r.lag3_s3 * zj
            # the last order's term as an error estimate (successive orders): a kink in the
            # true signal the filter cannot follow, noise the inverse amplifies
            sd = math.hypot(sd, r.lag3_s3 * zj)
            if not (math.isfinite(value) and math.isfinite(sd)):
                continue
            if best is None or sd < best[1]:
                best = (value, sd, r)
        if best is None:
            if not states:
                reason = f"no residual can be solved for {sig}: " + self.why.get(
                    sig, "no residual reads it")
            else:
                reason = (f"every route for {sig} is invalid or interrupted this tick "
                          f"({', '.join(st.route.residual for st in states)})")
            return self._none(sig, stream, comp, hyp, meas, reason)
        value, sd, r = best
        pos = self._sig_pos
        sample = tuple(value if c == sig else (float(held[pos[c]]) if c in pos else math.nan)
                       for c in self._stream_signals[stream])
        return {sig: Reconstruction(sig, stream, comp, hyp, value, sd, meas, r.residual,
                                    r.order, sample=sample)}

    def _none(self, sig: str, stream: str, comp: str, hyp: str, meas: float,
              reason: str) -> Mapping[str, Reconstruction]:
        self.unreconstructed += 1
        return {sig: Reconstruction(sig, stream, comp, hyp, None, None, meas, reason=reason)}
