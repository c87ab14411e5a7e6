# SPDX-License-Identifier: Apache-2.0
"""Compile generated residuals into one numeric evaluator, run batch or streaming.

Every known signal a residual reads goes through the same state-variable filter (SVF): the
binomial low-pass ``H(s) = wc^n / (s + wc)^n`` realised in companion form, whose states are the
filtered signal and its first ``n-1`` derivatives. The residual is the model relation evaluated
on these consistently filtered signals: for a relation that is linear in the signals the result
is exactly ``H(s)`` applied to the ideal residual. ``n = 3`` (``FilterSpec.order``) for every
bank: first derivatives roll off as ``1/omega^2``, second ones as ``1/omega``;
``wc = 2*pi*cutoff_hz``. The SVF is discretised exactly for a sample-and-hold
input (zero-order hold, by matrix exponential) at the evaluation rate.

``integral(e)`` becomes a leaky integrator ``dI/dt = e - I/tau`` (``tau = leak_time_s``),
discretised by ZOH: ``I[k] = a*I[k-1] + tau*(1-a)*e[k]``, ``a = exp(-dt/tau)``. The unknown
initial value of the integrated state is replaced by "forgotten over tau": the error this
makes is the integrated state's content below ``1/tau`` (its slow mean), small for the regulated
attitude angles and rates it integrates here; a constant gyro bias b gives at most ``tau*b``
instead of a ramp. See ``docs/residuals.md``.

Integrated states (``Residual.states``, ``how = "state"`` in generation) are integrated per
tick from the filtered signals: exact ZOH when the rate is ``a*x + b`` with a constant
``a < 0``, RK4 with linearly interpolated inputs otherwise; they start at the value making the
residual equation hold (one state, linear) or at 0 with a warm-up of ``warmup_factor/|a|``
(or the filters'). Each is an ``ode`` block of ``residuals/program.py``
(:meth:`ResidualBank._batch_states`, :meth:`ResidualStream._step_states`).

Sampling: a measurement sample is the signal's value at its stamp; a command (model input, e.g.
the torque ``u``) is piecewise constant from its stamp (sample and hold). For a relation such as
``ARR1 = J1*der(varpi1) + ux`` the hold makes the discrete relation *exact*: the wheel speed
sampled at tick ``k`` has integrated the commands of ticks ``0 .. k-1``, so
``J1*varpi1[k] + U[k]`` is constant with ``U[k] = dt * sum(u[0..k-1])``. The signals listed in
``held_inputs`` are therefore not filtered themselves: their running sum ``U`` goes through the
same SVF, and the filter's first derivative state stands for the command (its second for the
command's derivative). ``J1*D(varpi1) + D(U)`` is then ``D(J1*varpi1 + U) = 0`` exactly, for
any command profile: steps to the torque limit, saturation and fast manoeuvres leave no
discretisation transient in the wheel relations (an earlier half-sample averaging left one
of about ``J1*dt/2`` times the command's jerk, enough to cross the threshold when a command
jumped to the 0.2 N*m limit). A held input may appear with derivative order up to ``n - 2``.

Evaluators: every numeric function of a bank (the residuals, the nonlinear-term bounds below,
each integrand; a ``math`` form for the streaming tick, a ``numpy`` form for the batch path)
is a block of expression trees in the closed grammar of ``residuals/program.py``, made from
the sympy expressions (lambdify's printed code, translated in-process) and built into a
function by ``program.build``. A bank loaded from the residual cache (:meth:`ResidualBank.
from_state`) builds its functions from the stored blocks by the same code, after validating
them: nothing read from disk is compiled as source, and the same tree gives the same bits.
The bounds' second derivatives are taken on real symbols, and the Dirac impulses of
``min``/``max``/``abs``/``sign``/``heaviside`` at their kinks are dropped.

Two ways to run the same discrete filters: :meth:`ResidualBank.batch` (whole recording,
``scipy.signal.lfilter`` with the transfer functions of the same state-space matrices) and
:meth:`ResidualBank.stream` (one tick at a time, bounded memory). Both start each signal's filter
at rest at its first good value (the filter processes the deviation from that value).

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> from spacecraft_fdi.analysis.result import Arr
    >>> from spacecraft_fdi.residuals import generate_residual
    >>> m = load_model()
    >>> r = generate_residual(m, Arr("ARR1", ("C18", "C21"), ("f_w1",), ()))
    >>> bank = compile_residuals([r], m.parameters, rate_hz=10.0)
    >>> bank.signals, bank.order
    (('ux', 'varpi1'), 3)
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from spacecraft_fdi import native
from spacecraft_fdi.errors import ResidualError
from spacecraft_fdi.residuals import program
from spacecraft_fdi.residuals.filters import (
    filter_kind,
    integrator_kind,
    register_filter_kind,
    register_integrator_kind,
)
from spacecraft_fdi.residuals.generate import (
    DEFAULT_FILTER_ORDER,
    OBSERVER_GAIN,
    substitute_parameters,
)

if TYPE_CHECKING:
    import sympy as sp

    from spacecraft_fdi.residuals.generate import Residual

# sympy and scipy are imported where they are used (compiling a bank, batch filtering), so
# that a bank loaded from the residual cache (residuals/cache.py) runs without them.


@dataclass(frozen=True)
class FilterSpec:
    """Numeric settings of the compiled residuals.

    Attributes:
        cutoff_hz: SVF cutoff ``wc / (2 pi)`` (Hz).
        leak_time_s: Leaky-integrator time constant ``tau`` (s).
        warmup_factor: Residuals are INVALID for ``warmup_factor * n / wc`` seconds after their
            signals' first good sample (filter start-up transient).
        order: SVF order ``n``, the same for every bank so that a residual's numbers (and its
            calibrated threshold) do not depend on which other residuals are evaluated with it;
            derivatives up to order ``n - 1`` are available.
        kind: The state-variable filter, by its registered name (``residuals/filters.py``;
            built in: ``svf``, the binomial low-pass below).
        integrator: The integrator of ``integral(e)``, by its registered name (built in:
            ``leaky``, below).
    """

    cutoff_hz: float = 0.1
    leak_time_s: float = 1000.0
    warmup_factor: float = 4.0
    order: int = DEFAULT_FILTER_ORDER
    kind: str = "svf"
    integrator: str = "leaky"

    @property
    def observer_time_s(self) -> float:
        """Time constant ``tau_o`` (s) of an observer residual's output injection
        (``Residual.observer``, docs/residuals.md "Observer residuals"):
        :data:`OBSERVER_DELAYS` mean delays ``n / wc`` of the state-variable filter (19.1 s
        at the default 0.1 Hz, n = 3: the filters' own warm-up time, so the injection never
        acts faster than the signals it reads are filtered). Such a residual is INVALID for
        ``warmup_factor * tau_o`` after its states start."""
        return OBSERVER_DELAYS * self.order / (2.0 * math.pi * self.cutoff_hz)

    def __post_init__(self) -> None:
        for name in ("kind", "integrator"):
            if not (isinstance(getattr(self, name), str) and getattr(self, name)):
                raise ResidualError(f"FilterSpec: {name} must be a registered name, got "
                                    f"{getattr(self, name)!r}")
        if not (isinstance(self.order, int) and self.order >= 2):
            raise ResidualError(f"FilterSpec: order must be an integer >= 2, got {self.order!r}")
        for name in ("cutoff_hz", "leak_time_s", "warmup_factor"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ResidualError(f"FilterSpec: {name} must be a positive number, got {v!r}")


OBSERVER_DELAYS = 4.0
"""``FilterSpec.observer_time_s`` in mean delays of the state-variable filter."""
OBSERVER_STATE_LIMIT = 1e6
"""Runtime guard of an observer residual's states: a step that leaves a state non-finite or
beyond this magnitude (in the state's unit) is a divergence; the states are held, the
residual is INVALID (NaN) for the tick and the tick is counted (``loop_failures``)."""


def svf_matrices(order: int, cutoff_hz: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH-discretised binomial SVF ``(Ad, Bd)``; the state is ``[y, y', ..., y^(n-1)]``.

    Example:
        >>> ad, bd = svf_matrices(2, 1.0, 0.01)
        >>> ad.shape, bd.shape
        ((2, 2), (2,))
    """
    wc = 2.0 * math.pi * cutoff_hz
    coeffs = np.poly(np.full(order, -wc))  # s^n + c1 s^(n-1) + ... + cn
    a = np.zeros((order, order))
    a[:-1, 1:] = np.eye(order - 1)
    a[-1, :] = -coeffs[1:][::-1]
    b = np.zeros(order)
    b[-1] = wc**order
    m = np.zeros((order + 1, order + 1))
    m[:order, :order] = a
    m[:order, order] = b
    import scipy.linalg

    e = scipy.linalg.expm(m * dt)
    return e[:order, :order], e[:order, order]


LFILTER_MAX_TAPS = 64
"""Most coefficients of ``b`` or ``a`` the native ``lfilter`` takes (``_lfilterc.c``)."""


def lfilter(b: Sequence[float], a: Sequence[float], x: np.ndarray,
            kern: Any | None) -> np.ndarray:
    """``scipy.signal.lfilter(b, a, x)`` of a 1-D float signal from rest, by the native twin
    ``kern`` (:func:`spacecraft_fdi.native.kernel` ``"lfilter"``; the same bits, without
    importing ``scipy.signal``, about 1 s in a fresh process) when it is given and the
    filter is recursive and within :data:`LFILTER_MAX_TAPS`, else by scipy.

    >>> lfilter((0.5,), (1.0, -0.5), np.array([1.0, 0.0, 0.0]), None).tolist()
    [0.5, 0.25, 0.125]
    """
    if kern is not None and 1 < len(a) <= LFILTER_MAX_TAPS and 0 < len(b) <= LFILTER_MAX_TAPS:
        xs = np.ascontiguousarray(x, dtype=float)
        y = np.empty_like(xs)
        kern.lfilter(tuple(float(v) for v in b), tuple(float(v) for v in a), xs, y)
        return y
    import scipy.signal

    return np.asarray(scipy.signal.lfilter(b, a, x), dtype=float)


class BinomialSvf:
    """The built-in filter kind ``svf`` (``residuals/filters.py``): :func:`svf_matrices`."""

    def matrices(self, order: int, cutoff_hz: float, dt: float
                 ) -> tuple[np.ndarray, np.ndarray]:
        return svf_matrices(order, cutoff_hz, dt)


class LeakyIntegrator:
    """The built-in integrator kind ``leaky``: ``dI/dt = e - I/tau`` by zero-order hold,
    ``a = exp(-dt/tau)``, ``b = tau (1 - a)``."""

    def coefficients(self, tau_s: float, dt: float) -> tuple[float, float]:
        a = math.exp(-dt / tau_s)
        return a, tau_s * (1.0 - a)


register_filter_kind("svf", BinomialSvf())
register_integrator_kind("leaky", LeakyIntegrator())


def filter_numbers(spec: FilterSpec, dt: float) -> tuple[np.ndarray, np.ndarray, float, float]:
    """``(Ad, Bd, a, b)`` of ``spec``'s registered filter and integrator kinds at period
    ``dt`` (s), checked (shapes, finite).

    Raises:
        UnknownNameError: a kind that is not registered.
        ResidualError: a kind giving matrices of the wrong shape or non-finite numbers.
    """
    n = spec.order
    ad, bd = filter_kind(spec.kind, where="FilterSpec.kind").matrices(n, spec.cutoff_hz, dt)
    ad, bd = np.asarray(ad, dtype=float), np.asarray(bd, dtype=float)
    if ad.shape != (n, n) or bd.shape != (n,) or not (np.isfinite(ad).all()
                                                     and np.isfinite(bd).all()):
        raise ResidualError(f"filter kind '{spec.kind}': matrices must be finite, Ad {n} x {n} "
                            f"and Bd {n} long, got {ad.shape} and {bd.shape}")
    la, lb = integrator_kind(spec.integrator, where="FilterSpec.integrator").coefficients(
        spec.leak_time_s, dt)
    if not (math.isfinite(la) and math.isfinite(lb)):
        raise ResidualError(f"integrator kind '{spec.integrator}': coefficients must be "
                            f"finite, got {la!r}, {lb!r}")
    return ad, bd, float(la), float(lb)


def _symbol(name: str, k: int) -> sp.Symbol:
    import sympy as sp

    return sp.Symbol(f"{name}__d{k}")


# -- evaluators ------------------------------------------------------------------------------
# Every numeric function of a bank is a block of expression trees in the closed grammar of
# residuals/program.py, built by program.build both when a bank is compiled and when it is
# loaded from the residual cache: the same tree gives the same function, bit for bit.


class ResidualBank:
    """Compiled residuals sharing one SVF per signal and the leaky integrators.

    Attributes:
        ids: Residual ids.
        signals: Known signals read, sorted (column order of :meth:`batch` input).
        order: SVF order ``n``.
        uses: ``(R, S)`` bool, residual ``i`` reads signal ``j``.
        dt: Evaluation period (s).
        warmup_ticks: Ticks after a signal's first good sample before residuals reading it are
            valid.
    """

    exprs: tuple[Any, ...]
    """The compiled expressions (sympy; their text on a bank from the residual cache)."""
    last_loop_failures: list[int] = []  # noqa: RUF012 - replaced per call, never mutated
    """Per residual: ticks of the last :meth:`batch` whose algebraic loop did not converge
    (INVALID there)."""
    bound_exprs: tuple[Any, ...]
    _b_stream: Callable[..., Any] | None
    _b_batch: Callable[..., Any] | None

    def __init__(self, residuals: Sequence[Residual], parameters: Mapping[str, float], *,
                 rate_hz: float, spec: FilterSpec | None = None,
                 held_inputs: Sequence[str] = ()) -> None:
        import sympy as sp

        from spacecraft_fdi.model.expr import der, integral
        from spacecraft_fdi.residuals.generate import derivative_order, max_derivative_order

        if not residuals:
            raise ResidualError("compile_residuals: no residuals to compile")
        if not (rate_hz > 0 and math.isfinite(rate_hz)):
            raise ResidualError(f"compile_residuals: rate_hz must be positive, got {rate_hz!r}")
        self.spec = spec or FilterSpec()
        self.ids = tuple(r.id for r in residuals)
        self.dt = 1.0 / rate_hz
        exprs = [r.numeric(parameters) for r in residuals]
        # integrated states (generate.py, how = "state"): renamed S__j over the bank, in
        # evaluation order per residual; their rates and initial values go through the same
        # substitutions as the residuals
        state_syms: list[sp.Symbol] = []
        state_ren: dict[int, dict[Any, Any]] = {}
        self.state_residual: list[int] = []
        rates: list[Any] = []
        inits: list[Any] = []
        self.state_observer: list[bool] = []
        """Per state: integrated as an observer (``Residual.observer``; joint RK4 with the
        runtime guard :data:`OBSERVER_STATE_LIMIT`)."""
        gain = {sp.Symbol(OBSERVER_GAIN): sp.Float(1.0 / self.spec.observer_time_s)}
        for i, r in enumerate(residuals):
            sts = r.numeric_states(parameters)
            if not sts:
                continue
            obs = bool(getattr(r, "observer", False))
            if obs:
                sts = tuple((name, g.xreplace(gain)) for name, g in sts)
            ren = {sp.Symbol(name): sp.Symbol(f"S__{len(state_syms) + k}")
                   for k, (name, _g) in enumerate(sts)}
            state_ren[i] = ren
            for name, g in sts:
                state_syms.append(ren[sp.Symbol(name)])
                self.state_residual.append(i)
                self.state_observer.append(obs)
                rates.append(g.xreplace(ren))
                inits.append(None)
            if r.state_init is not None and len(sts) == 1:
                inits[-1] = substitute_parameters(r.state_init, parameters).xreplace(ren)
            exprs[i] = exprs[i].xreplace(ren)
        nst = len(state_syms)
        # algebraic loops (generate.py, how = "loop"): unknowns renamed L__k over the bank,
        # one Newton block per loop, solved each tick after the states
        loop_syms: list[sp.Symbol] = []
        self.loop_residual: list[int] = []
        self.loop_sizes: list[int] = []
        lbodies: list[Any] = []
        for i, r in enumerate(residuals):
            lps = r.numeric_loops(parameters)
            if not lps:
                continue
            ren = {}
            for names, _fs in lps:
                for name in names:
                    ren[sp.Symbol(name)] = sp.Symbol(f"L__{len(loop_syms) + len(ren)}")
            for names, fs in lps:
                loop_syms.extend(ren[sp.Symbol(n)] for n in names)
                self.loop_residual.append(i)
                self.loop_sizes.append(len(names))
                lbodies.extend(f.xreplace(ren).xreplace(state_ren.get(i, {})) for f in fs)
            exprs[i] = exprs[i].xreplace(ren)
            for j, owner_i in enumerate(self.state_residual):
                if owner_i == i:
                    rates[j] = rates[j].xreplace(ren)
        extra = rates + [e for e in inits if e is not None] + lbodies
        leftover = set().union(*(e.free_symbols for e in exprs + extra)) - {
            sp.Symbol(n) for r in residuals for n in r.known} - set(state_syms) - set(loop_syms)
        if leftover:
            raise ResidualError(f"compile_residuals: symbols {sorted(map(str, leftover))} are "
                                "neither known signals nor model parameters")
        self.signals = tuple(sorted({n for r in residuals for n in r.known}))
        held = set(held_inputs)
        self.half_delay = np.array([s in held for s in self.signals], dtype=bool)
        kmax = max(max_derivative_order(e) for e in exprs + extra)
        self.order = n = self.spec.order
        owner = [residuals[i] for i in self.state_residual]
        lowner = [residuals[i] for i, m in zip(self.loop_residual, self.loop_sizes,
                                                 strict=True) for _ in range(m)]
        for r, e in [*zip(residuals, exprs, strict=True), *zip(owner, rates, strict=True),
                     *((o, e) for o, e in zip(owner, inits, strict=True) if e is not None),
                     *zip(lowner, lbodies, strict=True)]:
            for app in e.atoms(der):
                name, k = derivative_order(app)
                if name in held and k >= n - 1:
                    raise ResidualError(
                        f"compile_residuals: residual {r.id} needs derivative order {k} of the "
                        f"held input {name}; held inputs go through the filter as their running "
                        f"sum, which gives up to order {n - 2} (FilterSpec.order)")
        if kmax >= n:
            worst = next(r.id for r, e in [*zip(residuals, exprs, strict=True),
                                           *zip(owner, rates, strict=True)]
                         if max_derivative_order(e) == kmax)
            raise ResidualError(f"compile_residuals: residual {worst} needs derivative order "
                                f"{kmax}, the state-variable filter of order {n} gives up to "
                                f"{n - 1} (FilterSpec.order)")
        self.ad, self.bd, self.leak_a, self.leak_b = filter_numbers(self.spec, self.dt)
        # derivative atoms -> filter state symbols
        reps: dict[sp.Expr, sp.Expr] = {}
        for e in exprs + extra:
            for app in e.atoms(der):
                name, k = derivative_order(app)
                reps[app] = _symbol(name, k)
        plain = {sp.Symbol(s): _symbol(s, 0) for s in self.signals}
        nex = len(exprs)
        everything = [e.xreplace(reps).xreplace(plain) for e in exprs + rates] + [
            None if e is None else e.xreplace(reps).xreplace(plain) for e in inits] + [
            e.xreplace(reps).xreplace(plain) for e in lbodies]
        # integrals, innermost first, deduplicated
        self.integrands: list[Any] = []
        int_syms: list[sp.Symbol] = []
        known_int: dict[sp.Expr, sp.Symbol] = {}
        exprs = [e for e in everything if e is not None]
        while any(e.has(integral) for e in exprs):
            inner = {a for e in exprs for a in e.atoms(integral) if not a.args[0].has(integral)}
            step: dict[sp.Expr, sp.Symbol] = {}
            for app in sorted(inner, key=sp.default_sort_key):
                body = sp.expand(app.args[0])
                sym = known_int.get(body)
                if sym is None:
                    sym = sp.Symbol(f"I__{len(int_syms)}")
                    known_int[body] = sym
                    int_syms.append(sym)
                    self.integrands.append(body)
                step[app] = sym
            exprs = [e.xreplace(step) for e in exprs]
            everything = [None if e is None else e.xreplace(step) for e in everything]
        if any(set(state_syms) & b.free_symbols for b in self.integrands):
            raise ResidualError("compile_residuals: an integral of an integrated state (not "
                                "supported: states and integrals are integrated separately)")
        if any(set(loop_syms) & b.free_symbols for b in [*self.integrands, *everything[
                nex + nst:nex + 2 * nst]] if b is not None):
            raise ResidualError("compile_residuals: a loop unknown inside an integral or a "
                                "state's initial value (not supported: loops are solved after "
                                "the integrals of a tick)")
        exprs = everything[:nex]
        rates = everything[nex:nex + nst]
        inits = everything[nex + nst:nex + 2 * nst]
        lbodies = everything[nex + 2 * nst:]
        self.exprs = tuple(exprs)
        self.rates = tuple(rates)
        """Each state's rate (sympy; text on a bank from the residual cache)."""
        self._fsyms = [_symbol(s, k) for s in self.signals for k in range(n)]
        self._isyms = int_syms
        args = self._fsyms + int_syms + state_syms + loop_syms
        programs = [program.from_sympy("residuals", mode, args, list(exprs), cse=True)
                    for mode in program.MODES]
        # discretisation/filtering bound of the nonlinear terms (docs/residuals.md): filtering
        # a product is not the product of the filtered factors; to second order the
        # difference is (s2/2) * sum_jk d2e/dxj dxk * xj' * xk', s2 = n / wc^2 the variance of
        # the filter's delay. Zero for relations linear in the signals.
        wc0 = 2.0 * math.pi * self.spec.cutoff_hz
        s2 = n / wc0**2
        plain0 = [_symbol(sig, 0) for sig in self.signals]
        # the second derivatives are taken on real symbols (the signals are real: |x|' is
        # sign(x), not an expression in re/im) and where they exist: the Dirac impulses of
        # min/max/abs/sign/heaviside at their kinks are dropped, as TableSlope drops the
        # ones at a table's breakpoints (model/functions.py)
        real = {x: sp.Dummy(x.name, real=True) for e in exprs for x in e.free_symbols}
        back = {v: k for k, v in real.items()}
        bounds = []
        for e in exprs:
            er = e.xreplace(real)
            terms = sp.Integer(0)
            for j, xj in enumerate(plain0):
                for k, xk in enumerate(plain0):
                    if xj not in real or xk not in real:
                        continue
                    h = sp.diff(er, real[xj], real[xk])
                    if h.has(sp.DiracDelta):
                        h = h.replace(sp.DiracDelta, lambda *_a: sp.Integer(0))
                    h = h.xreplace(back)
                    if h != 0:
                        terms += h * _symbol(self.signals[j], 1) * _symbol(self.signals[k], 1)
            bounds.append(sp.Abs(sp.expand(terms)) * (s2 / 2.0) if terms != 0 else sp.Integer(0))
        self.nonlinear = tuple(b != 0 for b in bounds)
        self.bound_exprs = tuple(bounds)
        if any(self.nonlinear):
            programs += [program.from_sympy("bounds", mode, args, bounds)
                         for mode in program.MODES]
        programs += [program.from_sympy(f"integrand/{j}", mode, args, e)
                     for j, e in enumerate(self.integrands) for mode in program.MODES]
        # integrated states: the rule by the rate's form (docs/residuals.md)
        wc = 2.0 * math.pi * self.spec.cutoff_hz
        filter_ticks = math.ceil(self.spec.warmup_factor * n / wc / self.dt)
        self.state_warmup: list[int] = []
        nf = len(self._fsyms) + len(int_syms)
        # coupled states (a rate holding a later state of its residual) and states whose rate
        # holds a loop's unknowns are integrated jointly, per residual, by RK4 with the loops
        # solved at every stage (docs/residuals.md)
        lset = set(loop_syms)
        self.state_joint: list[bool] = [False] * nst
        for j, g in enumerate(rates):
            mine = [k for k in range(nst) if self.state_residual[k] == self.state_residual[j]]
            later = {state_syms[k] for k in mine if k > j}
            if g.free_symbols & (lset | later) or self.state_observer[j]:
                for k in mine:
                    self.state_joint[k] = True
        for j, (sym, g, x0) in enumerate(zip(state_syms, rates, inits, strict=True)):
            coeff = sp.diff(g, sym)
            rid = self.ids[self.state_residual[j]]
            a: float | None = None
            if not self.state_joint[j] and not coeff.free_symbols \
                    and not coeff.has(der, integral):
                a = float(coeff)
                if not a < 0:
                    raise ResidualError(
                        f"compile_residuals: residual {rid}: its integrated state "
                        f"{residuals[self.state_residual[j]].states[0][0]} is not stable "
                        f"(rate coefficient {a:g} 1/s >= 0): an initial error would never "
                        "decay")
            rule = "zoh" if a is not None else "rk4"
            ticks = 0 if x0 is not None else (
                filter_ticks if a is None else max(
                    filter_ticks, math.ceil(self.spec.warmup_factor / abs(a) / self.dt)))
            if self.state_joint[j] and x0 is None:
                ticks = max(ticks, self._joint_warmup(j, state_syms, rates, filter_ticks))
            if self.state_observer[j]:      # the injection's own settling
                ticks = max(ticks, filter_ticks, math.ceil(
                    self.spec.warmup_factor * self.spec.observer_time_s / self.dt))
            self.state_warmup.append(ticks)
            programs += [program.ode_from_sympy(f"state/{j}", mode, args, g, x0, state=nf + j,
                                                rule=rule, a=a) for mode in program.MODES]
        # algebraic loops: F and its Jacobian (real_diff: the kinks' impulses dropped, a
        # table's slope its segment's), one newton block each
        from spacecraft_fdi.model.expr import real_diff

        off = 0
        first = nf + nst
        for j, m in enumerate(self.loop_sizes):
            fs = lbodies[off:off + m]
            ys = loop_syms[off:off + m]
            jac = [real_diff(f, y) for f in fs for y in ys]
            programs += [program.newton_from_sympy(
                f"loop/{j}", mode, args, fs, jac, unknowns=range(first + off, first + off + m),
                max_iter=NEWTON_MAX_ITER, tol=NEWTON_TOL) for mode in program.MODES]
            off += m
        self.loop_eqs = tuple(lbodies)
        """Each loop's equations ``F = 0`` (sympy; text on a bank from the residual cache)."""
        self._set_programs(programs)
        # which signals each residual depends on (directly or through its integrals)
        int_uses: list[set[str]] = []
        for body in self.integrands:
            names = set()
            for s in body.free_symbols:
                if str(s).startswith("I__"):
                    names |= int_uses[int(str(s)[3:])]
                else:
                    names.add(str(s).rsplit("__d", 1)[0])
            int_uses.append(names)
        self.uses = np.zeros((len(self.ids), len(self.signals)), dtype=bool)
        syms_of: list[set[Any]] = [set(e.free_symbols) for e in exprs]
        for j, i in enumerate(self.state_residual):
            syms_of[i] |= rates[j].free_symbols
            if inits[j] is not None:
                syms_of[i] |= inits[j].free_symbols
        for i, f in zip([i for i, m in zip(self.loop_residual, self.loop_sizes, strict=True)
                         for _ in range(m)], lbodies, strict=True):
            syms_of[i] |= f.free_symbols
        for i, fs in enumerate(syms_of):
            names = set()
            for s in fs:
                if str(s).startswith(("S__", "L__")):
                    continue
                if str(s).startswith("I__"):
                    names |= int_uses[int(str(s)[3:])]
                else:
                    names.add(str(s).rsplit("__d", 1)[0])
            for j, sig in enumerate(self.signals):
                self.uses[i, j] = sig in names
        self.uses_int = self.uses.astype(np.int64)
        wc = 2.0 * math.pi * self.spec.cutoff_hz
        self.warmup_ticks = math.ceil(self.spec.warmup_factor * n / wc / self.dt)
        # transfer functions of each state output y[k] = Ad x[k] + Bd u[k] (batch path)
        import scipy.signal

        self._tf: list[tuple[np.ndarray, np.ndarray]] = []
        for k in range(n):
            b, a = scipy.signal.ss2tf(self.ad, self.bd[:, None], self.ad[k:k + 1, :],
                                      self.bd[k:k + 1, None])
            self._tf.append((np.ravel(b), np.ravel(a)))

    def _joint_warmup(self, j: int, state_syms: Sequence[Any], rates: Sequence[Any],
                      filter_ticks: int) -> int:
        """Warm-up (ticks) of a joint group starting at 0: ``warmup_factor`` time constants
        of its slowest mode when the coupling is linear with a constant Jacobian (the
        generator admits several states only so, ``generate._hurwitz``), else the filters'."""
        import sympy as sp

        grp = [k for k in range(len(rates)) if self.state_joint[k]
               and self.state_residual[k] == self.state_residual[j]]
        rows = []
        for k in grp:
            row = []
            for m in grp:
                d = sp.diff(rates[k], state_syms[m])
                if d.free_symbols or not d.is_number:
                    return filter_ticks
                row.append(float(d))
            rows.append(row)
        eig = np.linalg.eigvals(np.array(rows))
        slow = float(np.min(np.abs(eig.real))) if len(eig) else 0.0
        if not (np.all(eig.real < 0) and slow > 0):
            return filter_ticks
        return max(filter_ticks, math.ceil(self.spec.warmup_factor / slow / self.dt))

    # -- the residual cache's plain form ----------------------------------------------------
    _ARRAYS = ("half_delay", "ad", "bd", "uses")
    _SCALARS = ("dt", "order", "leak_a", "leak_b", "warmup_ticks")

    def to_state(self) -> dict[str, Any]:
        """Everything the bank runs on as plain data (lists, floats, str): the evaluators as
        blocks of expression trees (``residuals/program.py``), the filter matrices and
        transfer functions, the index tables. Floats are kept exactly (JSON writes ``repr``,
        the shortest string that reads back the same)."""
        return {
            "ids": list(self.ids), "signals": list(self.signals),
            "spec": {"cutoff_hz": self.spec.cutoff_hz, "leak_time_s": self.spec.leak_time_s,
                     "warmup_factor": self.spec.warmup_factor, "order": self.spec.order,
                     "kind": self.spec.kind, "integrator": self.spec.integrator},
            **{k: getattr(self, k) for k in self._SCALARS},
            **{k: getattr(self, k).tolist() for k in self._ARRAYS},
            "nonlinear": list(self.nonlinear),
            "tf": [[b.tolist(), a.tolist()] for b, a in self._tf],
            "programs": [blk.to_state() for blk in self.programs],
            "exprs": [str(e) for e in self.exprs],
            "integrands": [str(e) for e in self.integrands],
            "bound_exprs": [str(e) for e in self.bound_exprs],
            "state_residual": list(self.state_residual),
            "state_warmup": list(self.state_warmup),
            "rates": [str(e) for e in self.rates],
            "state_joint": list(self.state_joint),
            "state_observer": list(self.state_observer),
            "loop_residual": list(self.loop_residual),
            "loop_sizes": list(self.loop_sizes),
            "loop_eqs": [str(e) for e in self.loop_eqs],
        }

    @classmethod
    def from_state(cls, state: Mapping[str, Any]) -> ResidualBank:
        """The bank :meth:`to_state` describes, without sympy or scipy: the evaluators are
        built from their blocks after validation against the grammar
        (:func:`~spacecraft_fdi.residuals.program.build`); nothing is compiled from text.
        ``exprs``, ``integrands`` and ``bound_exprs`` are their text on such a bank (for
        display only).

        Raises:
            ResidualError: a block is outside the grammar (``ProgramError``);
                KeyError/TypeError/ValueError: malformed state.
        """
        self = cls.__new__(cls)
        self.ids = tuple(str(i) for i in state["ids"])
        self.signals = tuple(str(s) for s in state["signals"])
        self.spec = FilterSpec(**state["spec"])
        self.dt = float(state["dt"])
        self.order = int(state["order"])
        self.leak_a = float(state["leak_a"])
        self.leak_b = float(state["leak_b"])
        self.warmup_ticks = int(state["warmup_ticks"])
        self.half_delay = np.array(state["half_delay"], dtype=bool)
        self.ad = np.array(state["ad"], dtype=float)
        self.bd = np.array(state["bd"], dtype=float)
        self.uses = np.array(state["uses"], dtype=bool).reshape(len(self.ids), len(self.signals))
        self.uses_int = self.uses.astype(np.int64)
        self.nonlinear = tuple(bool(b) for b in state["nonlinear"])
        self._tf = [(np.array(b, dtype=float), np.array(a, dtype=float)) for b, a in state["tf"]]
        self.exprs = tuple(str(e) for e in state["exprs"])
        self.integrands = [str(e) for e in state["integrands"]]
        self.bound_exprs = tuple(str(e) for e in state["bound_exprs"])
        self.state_residual = [int(i) for i in state["state_residual"]]
        self.state_warmup = [int(w) for w in state["state_warmup"]]
        self.rates = tuple(str(e) for e in state["rates"])
        self.state_joint = [bool(b) for b in state["state_joint"]]
        self.state_observer = [bool(b) for b in state.get(
            "state_observer", [False] * len(self.state_joint))]
        if not (len(self.state_joint) == len(self.state_observer)
                == len(self.state_residual)):
            raise ValueError("inconsistent bank state")
        self.loop_residual = [int(i) for i in state["loop_residual"]]
        self.loop_sizes = [int(m) for m in state["loop_sizes"]]
        self.loop_eqs = tuple(str(e) for e in state["loop_eqs"])
        if len(self.loop_residual) != len(self.loop_sizes) \
                or any(not 0 <= i < len(self.ids) for i in self.loop_residual) \
                or any(m < 1 for m in self.loop_sizes):
            raise ValueError("inconsistent bank state")
        if not (len(self.state_warmup) == len(self.state_residual) == len(self.rates)) \
                or any(not 0 <= i < len(self.ids) for i in self.state_residual) \
                or any(w < 0 for w in self.state_warmup):
            raise ValueError("inconsistent bank state")
        n = self.order
        if n != self.spec.order or self.ad.shape != (n, n) or self.bd.shape != (n,) \
                or len(self._tf) != n or len(self.nonlinear) != len(self.ids) \
                or self.half_delay.shape != (len(self.signals),):
            raise ValueError("inconsistent bank state")
        progs = state["programs"]
        if not isinstance(progs, list) or len(progs) > 4 + 2 * program.MAX_INPUTS:
            raise ValueError("programs must be a list of blocks")
        self._set_programs([program.Block.from_state(b) for b in progs])
        if (self._b_stream is not None) != any(self.nonlinear) \
                or len(self._int_stream) != len(self.integrands) \
                or len(self._ode_stream) != len(self.state_residual) \
                or [len(nw[1].unknowns) for nw in self._loops] != self.loop_sizes:
            raise ValueError("inconsistent bank state")
        return self

    def _set_programs(self, programs: Sequence[program.Block]) -> None:
        """Build the evaluators from their blocks (:func:`program.build`): ``residuals`` and
        ``bounds`` (optional), ``integrand/0..`` and the ``ode`` blocks ``state/0..``
        (:func:`program.build_ode`), each in both modes; the signal, filter state, integral
        and state inputs in the bank's argument order.

        Raises:
            ProgramError: a block is outside the grammar, missing, repeated or has other
                inputs.
        """
        blocks: dict[tuple[str, str], program.Block] = {}
        for blk in programs:
            if (blk.name, blk.mode) in blocks:
                raise program.ProgramError(f"{blk.name} ({blk.mode}): given twice")
            blocks[(blk.name, blk.mode)] = blk
        nint = sum(1 for name, mode in blocks if name.startswith("integrand/")
                   and mode == "math")
        nst = sum(1 for name, mode in blocks if name.startswith("state/") and mode == "math")
        nloop = sum(1 for name, mode in blocks if name.startswith("loop/") and mode == "math")
        names = ["residuals", "bounds", *(f"integrand/{j}" for j in range(nint)),
                 *(f"state/{j}" for j in range(nst)), *(f"loop/{j}" for j in range(nloop))]
        known = {(n, m) for n in names for m in program.MODES}
        if set(blocks) - known:
            raise program.ProgramError(f"unexpected blocks {sorted(set(blocks) - known)}")
        nf = len(self.signals) * self.order + nint
        loop_math = [blocks.get((f"loop/{j}", "math")) for j in range(nloop)]
        nlv = sum(len(b.newton.unknowns) for b in loop_math
                  if b is not None and b.newton is not None)
        expect = nf + nst + nlv
        fns: dict[tuple[str, str], Callable[..., Any]] = {}
        newtons: dict[tuple[str, str], tuple[Callable[..., Any], program.NewtonSpec]] = {}
        odes: dict[tuple[str, str], tuple[Callable[..., Any], Callable[..., Any] | None,
                                          program.OdeSpec]] = {}
        for key, blk in blocks.items():
            if len(blk.inputs) != expect:
                raise program.ProgramError(f"{blk.name}: {len(blk.inputs)} inputs, the bank "
                                           f"has {expect}")
            if (blk.kind == "ode") != key[0].startswith("state/") \
                    or (blk.kind == "newton") != key[0].startswith("loop/"):
                raise program.ProgramError(f"{blk.name}: a block of kind {blk.kind}")
            if blk.newton is not None:
                newtons[key] = (program.build_newton(blk), blk.newton)
            elif blk.ode is not None:
                if blk.ode.state != nf + int(key[0][6:]):
                    raise program.ProgramError(f"{blk.name}: its state is input "
                                               f"{blk.ode.state}, not its own")
                g, x0 = program.build_ode(blk)
                odes[key] = (g, x0, blk.ode)
            else:
                fns[key] = program.build(blk)
        try:
            self._f_stream = fns[("residuals", "math")]
            self._f_batch = fns[("residuals", "numpy")]
            self._int_stream = [fns[(f"integrand/{j}", "math")] for j in range(nint)]
            self._int_batch = [fns[(f"integrand/{j}", "numpy")] for j in range(nint)]
            self._ode_stream = [odes[(f"state/{j}", "math")] for j in range(nst)]
            self._ode_batch = [odes[(f"state/{j}", "numpy")] for j in range(nst)]
        except KeyError as exc:
            raise program.ProgramError(f"block {exc.args[0]} is missing") from None
        for j in range(nst):
            if self._ode_stream[j][2] != self._ode_batch[j][2]:
                raise program.ProgramError(f"state/{j}: the two modes integrate differently")
        try:
            self._loops = [newtons[(f"loop/{j}", "math")] for j in range(nloop)]
            batch_specs = [newtons[(f"loop/{j}", "numpy")][1] for j in range(nloop)]
        except KeyError as exc:
            raise program.ProgramError(f"block {exc.args[0]} is missing") from None
        at = nf + nst
        for j, (_fj, spec) in enumerate(self._loops):
            if spec != batch_specs[j] or spec.unknowns != tuple(
                    range(at, at + len(spec.unknowns))):
                raise program.ProgramError(f"loop/{j}: its unknowns are not its own inputs")
            at += len(spec.unknowns)
        self._b_stream = fns.get(("bounds", "math"))
        self._b_batch = fns.get(("bounds", "numpy"))
        if (self._b_stream is None) != (self._b_batch is None):
            raise program.ProgramError("bounds: one mode is missing")
        self.programs: tuple[program.Block, ...] = tuple(programs)
        """The evaluators as data (what the residual cache stores)."""

    # -- streaming ---------------------------------------------------------------------------
    def stream(self, *, engine: str | None = None) -> ResidualStream:
        """A fresh streaming evaluator (bounded memory: one filter state per signal;
        ``engine``: :class:`ResidualStream`)."""
        return ResidualStream(self, engine=engine)

    # -- batch -------------------------------------------------------------------------------
    def batch(self, x: np.ndarray, have: np.ndarray | None = None, *,
              with_bounds: bool = False, filtered: list[np.ndarray] | None = None,
              engine: str | None = None) -> Any:
        """Evaluate a whole recording.

        Args:
            x: ``(N, S)`` signal values per tick (columns = :attr:`signals`), finite, with the
                last good value held where a sample was bad (as :class:`FdiCore` does).
            have: ``(N, S)`` bool, a good value has been seen at or before this tick (default:
                all True).

            with_bounds: Also return the nonlinear-term bounds ``(N, R)`` (``None`` when every
                residual is linear in the signals).
            filtered: A list to extend with the filter states' columns ``(N,)``, ``order``
                per signal (:attr:`ResidualStream.filtered` per tick; the fault-size
                estimator's signal-dependent coefficients read them).
            engine: The filters' recursion (:mod:`spacecraft_fdi.native` kernel ``lfilter``,
                ``scipy.signal.lfilter``'s twin, bit for bit): ``auto`` (default: the process
                default), ``native`` or ``python`` (scipy).

        Returns:
            ``(residuals (N, R), warm (N, R) bool)``, plus the bounds with ``with_bounds``.
        """
        x = np.asarray(x, dtype=float)
        nt, ns = x.shape
        if ns != len(self.signals):
            raise ResidualError(f"batch: expected {len(self.signals)} columns "
                                f"({', '.join(self.signals)}), got {ns}")
        have = np.ones_like(x, dtype=bool) if have is None else np.asarray(have, dtype=bool)
        kern = native.kernel("lfilter", engine, what="residual batch filters")
        n = self.order
        cols: list[np.ndarray] = []
        since = np.zeros((nt, ns), dtype=np.int64)
        for j in range(ns):
            idx = np.flatnonzero(have[:, j])
            out = np.zeros((nt, n))
            if idx.size:
                i0 = idx[0]
                off = x[i0, j]
                u = x[i0:, j] - off
                if self.half_delay[j]:
                    # held input: filter its running sum, read one derivative up
                    run = self.dt * np.concatenate(([0.0], np.cumsum(u[:-1])))
                    for k, (b, a) in enumerate(self._tf[1:]):
                        out[i0:, k] = lfilter(b, a, run, kern)
                else:
                    for k, (b, a) in enumerate(self._tf):
                        out[i0:, k] = lfilter(b, a, u, kern)
                out[i0:, 0] += off
                since[i0:, j] = np.arange(1, nt - i0 + 1)
            cols.extend(out[:, k] for k in range(n))
        if filtered is not None:
            filtered.extend(cols)
        ints: list[np.ndarray] = []
        zeros = np.zeros(nt)
        nst = len(self._ode_batch)
        nlv = sum(self.loop_sizes)
        for j, f in enumerate(self._int_batch):
            later = [zeros] * (len(self._int_batch) - j + nst + nlv)
            e = np.broadcast_to(np.asarray(f(*cols, *ints, *later), dtype=float), (nt,))
            ints.append(lfilter((self.leak_b,), (1.0, -self.leak_a), e, kern))
        solver = LoopSolver(self) if self.loop_sizes or any(self.state_observer) else None
        joint_failed: list[tuple[int, int]] = []
        states, st_since = self._batch_states(cols, ints, have, since, solver, joint_failed)
        loops, failed = self._batch_loops(cols, ints, states, since, solver)
        if joint_failed:
            if failed is None:
                failed = np.zeros((nt, len(self.ids)), dtype=bool)
            for k, i in joint_failed:
                failed[k, i] = True
        vals = self._f_batch(*cols, *ints, *states, *loops)
        r = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), (nt,)) for v in vals])
        bmat = None
        if with_bounds and self._b_batch is not None:
            bv = self._b_batch(*cols, *ints, *states, *loops)
            bmat = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), (nt,))
                                    for v in bv])
        warm_sig = since > self.warmup_ticks
        warm = np.ones((nt, len(self.ids)), dtype=bool)
        for i in range(len(self.ids)):
            cols_i = np.flatnonzero(self.uses[i])
            if cols_i.size:
                warm[:, i] = warm_sig[:, cols_i].all(axis=1)
        for j, i in enumerate(self.state_residual):
            warm[:, i] &= st_since[j] > self.state_warmup[j]
        if failed is not None:      # a tick whose loop did not converge: INVALID, NaN
            warm &= ~failed
            r = np.where(failed, np.nan, r)
        if with_bounds:
            return r, warm, bmat
        return r, warm


    def _batch_states(self, cols: list[np.ndarray], ints: list[np.ndarray], have: np.ndarray,
                      since: np.ndarray, solver: LoopSolver | None = None,
                      joint_failed: list[tuple[int, int]] | None = None
                      ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The integrated states over the recording (docs/residuals.md), in order, and the
        ticks since each started (1 at its start tick; 0 before). A state starts at the
        first tick every signal of its residual has started, at its initial value (or 0).
        Joint groups (coupled states, rates holding loop unknowns) are stepped by
        :func:`_joint_step` as in the stream; the ticks whose stage loops failed go to
        ``joint_failed`` as ``(tick, residual)``."""
        nt = since.shape[0]
        states: list[np.ndarray] = [np.zeros(nt) for _ in self._ode_batch]
        st_since: list[np.ndarray] = [np.zeros(nt, dtype=np.int64) for _ in self._ode_batch]
        nlv = sum(self.loop_sizes)
        done: set[int] = set()
        for j, (g, x0f, spec) in enumerate(self._ode_batch):
            if j in done:
                continue
            if self.state_joint[j]:
                grp = [k for k in range(len(self._ode_batch)) if self.state_joint[k]
                       and self.state_residual[k] == self.state_residual[j]]
                done.update(grp)
                cols_i = np.flatnonzero(self.uses[self.state_residual[j]])
                started = (since[:, cols_i] > 0).all(axis=1) if cols_i.size \
                    else np.ones(nt, dtype=bool)
                if not started.any():
                    continue
                k0 = int(np.argmax(started))
                for k in grp:
                    st_since[k][k0:] = np.arange(1, nt - k0 + 1)
                rows = np.column_stack([*cols, *ints, *states, *([np.zeros(nt)] * nlv)]
                                       ).tolist()
                fns = [self._ode_stream[k] for k in grp]
                xs = [float(f[1](*rows[k0])) if f[1] is not None else 0.0 for f in fns]
                outs = np.zeros((nt, len(grp)))
                outs[k0] = xs
                i = self.state_residual[j]
                limit = OBSERVER_STATE_LIMIT if self.state_observer[j] else None
                for k in range(k0 + 1, nt):
                    new = _joint_step(fns, xs, rows[k - 1], rows[k], self.dt, solver, i,
                                      limit)
                    if new is None:
                        if joint_failed is not None:
                            joint_failed.append((k, i))
                        if solver is not None:
                            solver.count(i)
                    else:
                        xs = new
                    outs[k] = xs
                for m, k in enumerate(grp):
                    states[k] = outs[:, m].copy()
                continue
            cols_i = np.flatnonzero(self.uses[self.state_residual[j]])
            started = (since[:, cols_i] > 0).all(axis=1) if cols_i.size \
                else np.ones(nt, dtype=bool)
            if not started.any():
                continue
            k0 = int(np.argmax(started))
            st_since[j][k0:] = np.arange(1, nt - k0 + 1)
            idx = spec.state
            if spec.rule == "zoh":
                assert spec.a is not None
                vin = [*cols, *ints, *states, *([np.zeros(nt)] * sum(self.loop_sizes))]
                vin[idx] = np.zeros(nt)
                b = np.broadcast_to(np.asarray(g(*vin), dtype=float), (nt,)).tolist()
                x = 0.0
                if x0f is not None:
                    x = float(np.broadcast_to(np.asarray(x0f(*vin), dtype=float), (nt,))[k0])
                ea, ca = _zoh(spec.a, self.dt)
                out = [0.0] * nt
                out[k0] = x
                for k in range(k0 + 1, nt):
                    x = ea * x + ca * ((b[k - 1] + b[k]) * 0.5)
                    out[k] = x
                states[j] = np.array(out)
            else:
                gm, x0m, _spec = self._ode_stream[j]
                rows = np.column_stack([*cols, *ints, *states,
                                        *([np.zeros(nt)] * sum(self.loop_sizes))]).tolist()
                x = float(x0m(*rows[k0])) if x0m is not None else 0.0
                out = [0.0] * nt
                out[k0] = x
                for k in range(k0 + 1, nt):
                    x = _rk4(gm, idx, x, rows[k - 1], rows[k], self.dt)
                    out[k] = x
                states[j] = np.array(out)
        return states, st_since

    def _batch_loops(self, cols: list[np.ndarray], ints: list[np.ndarray],
                     states: list[np.ndarray], since: np.ndarray,
                     solver: LoopSolver | None = None
                     ) -> tuple[list[np.ndarray], np.ndarray | None]:
        """Every loop's unknowns over the recording, solved tick by tick by the streaming
        solver (:class:`LoopSolver`: the same warm starts, the same bits), and the ``(N, R)``
        ticks at which a residual's loop did not converge (None without loops). The counts
        are in :attr:`last_loop_failures`."""
        nt = since.shape[0]
        nlv = sum(self.loop_sizes)
        self.last_loop_failures = [0] * len(self.ids)
        if not nlv:     # observer divergences only (counted in the states' pass)
            if solver is not None:
                self.last_loop_failures = list(solver.failures)
            return [], None
        solver = solver if solver is not None else LoopSolver(self)
        rows = np.column_stack([*cols, *ints, *states, *([np.zeros(nt)] * nlv)]).tolist()
        started = [(since[:, np.flatnonzero(self.uses[i])] > 0).all(axis=1)
                   for i in self.loop_residual]
        out = np.zeros((nt, nlv))
        failed = np.zeros((nt, len(self.ids)), dtype=bool)
        for k in range(nt):
            v = rows[k]
            go = [bool(st[k]) for st in started]
            bad = solver.solve(v, go)
            out[k] = v[len(v) - nlv:]
            for i in bad:
                failed[k, i] = True
        self.last_loop_failures = list(solver.failures)
        return [out[:, m] for m in range(nlv)], failed


NEWTON_MAX_ITER = 30
"""Newton iterations at most per loop and tick (then a tick INVALID for its residual)."""
NEWTON_TOL = 1e-10
"""Relative step tolerance of the loops' Newton iteration (``|dy| <= tol*(1 + |y|)``)."""
NEWTON_COLD_STARTS = (1.0, 0.0, -1.0, 10.0, -10.0, 100.0, -100.0, 1000.0, -1000.0)
"""Start points (every unknown at the value) when a loop has no solution to warm-start from:
at its first tick and after a tick that did not converge."""
_HALVINGS = 12


def _lin_solve(a: list[float], b: list[float], m: int) -> list[float] | None:
    """Solve ``A x = b`` (``A`` row-major ``m*m``) by Gaussian elimination with partial
    pivoting; None when singular or not finite."""
    rows = [[*a[i * m:(i + 1) * m], b[i]] for i in range(m)]
    for c in range(m):
        p = max(range(c, m), key=lambda r: abs(rows[r][c]))
        piv = rows[p][c]
        if not (math.isfinite(piv) and piv != 0.0):
            return None
        rows[c], rows[p] = rows[p], rows[c]
        for r in range(c + 1, m):
            f = rows[r][c] / piv
            if f != 0.0:
                rr, rc = rows[r], rows[c]
                for k in range(c, m + 1):
                    rr[k] -= f * rc[k]
    x = [0.0] * m
    for c in range(m - 1, -1, -1):
        acc = rows[c][m]
        for k in range(c + 1, m):
            acc -= rows[c][k] * x[k]
        x[c] = acc / rows[c][c]
    return x if all(map(math.isfinite, x)) else None


def newton_solve(fj: Callable[..., Any], v: list[float], unknowns: Sequence[int],
                 start: Sequence[float], max_iter: int, tol: float) -> list[float] | None:
    """Damped Newton on a loop: ``fj(*v)`` gives ``[F..., J...]`` (``program.build_newton``)
    with the unknowns at ``v[unknowns]``; from ``start``, at most ``max_iter`` iterations,
    each step halved (up to 12 times) until ``sum(F^2)`` decreases. The solution (``v`` holds
    it), or None (no convergence, a singular or non-finite Jacobian, non-finite ``F``).

    Example:
        >>> fj = lambda y, u: [y * y - u, 2.0 * y]
        >>> newton_solve(fj, [0.0, 2.0], (0,), (1.0,), 30, 1e-12)[0]  # doctest: +ELLIPSIS
        1.41421356...
    """
    m = len(unknowns)
    y = [float(s) for s in start]
    for i, k in enumerate(unknowns):
        v[k] = y[i]
    out = fj(*v)
    f = [float(out[i]) for i in range(m)]
    if not all(map(math.isfinite, f)):
        return None
    norm = math.fsum(x * x for x in f)
    for _ in range(max_iter):
        dy = _lin_solve([float(out[m + i]) for i in range(m * m)], f, m)
        if dy is None:
            return None
        done = all(abs(d) <= tol * (1.0 + abs(yi)) for d, yi in zip(dy, y, strict=True))
        lam = 1.0
        for _h in range(_HALVINGS + 1):
            yn = [yi - lam * d for yi, d in zip(y, dy, strict=True)]
            for i, k in enumerate(unknowns):
                v[k] = yn[i]
            outn = fj(*v)
            fn = [float(outn[i]) for i in range(m)]
            if all(map(math.isfinite, fn)):
                nn = math.fsum(x * x for x in fn)
                if nn < norm or nn == 0.0 or done:
                    break
            lam *= 0.5
        else:
            return None
        y, out, f, norm = yn, outn, fn, nn
        if done:
            return y
    return None


class LoopSolver:
    """The loops of a bank, solved tick by tick (stream and batch share it: same bits).

    Each loop warm-starts from its last solution; at its first tick, and after a tick that
    did not converge, it tries :data:`NEWTON_COLD_STARTS` in turn. A loop that does not
    converge leaves its residual INVALID for the tick; :attr:`failures` counts such ticks
    per residual (only ticks at which the residual's signals have all started are solved).
    """

    def __init__(self, bank: ResidualBank) -> None:
        self._loops = bank._loops
        self._owner = list(bank.loop_residual)
        self._last: list[list[float] | None] = [None] * len(self._loops)
        self.failures = [0] * len(bank.ids)
        """Ticks whose loop did not converge, per residual."""

    def solve_residual(self, i: int, v: list[float]) -> bool:
        """Solve the loops of residual ``i`` into ``v`` (an integration stage of its joint
        states, :func:`_joint_step`), warm-started; False if one does not converge."""
        go = [o == i for o in self._owner]
        return not self.solve(v, go, count=False)

    def count(self, i: int) -> None:
        """Count a tick of residual ``i`` as failed (a stage loop of its states)."""
        self.failures[i] += 1

    def solve(self, v: list[float], go: Sequence[bool], *, count: bool = True) -> list[int]:
        """Solve every loop whose residual has started (``go``) into ``v`` (its unknowns'
        inputs; earlier loops' solutions feed later ones); return the residuals whose loop
        failed this tick."""
        bad: list[int] = []
        for j, (fj, spec) in enumerate(self._loops):
            if not go[j]:
                continue
            last = self._last[j]
            starts = [last] if last is not None else [
                [c] * len(spec.unknowns) for c in NEWTON_COLD_STARTS]
            y = None
            for st in starts:
                y = newton_solve(fj, v, spec.unknowns, st, spec.max_iter, spec.tol)
                if y is not None:
                    break
            if y is None:
                self._last[j] = None
                for k in spec.unknowns:
                    v[k] = math.nan
                i = self._owner[j]
                if i not in bad:
                    bad.append(i)
                    if count:
                        self.failures[i] += 1
            else:
                self._last[j] = y
        return bad


@functools.lru_cache(maxsize=8)
def _svf_update(order: int) -> Callable[..., None]:
    """One tick of every signal's SVF, for filters of ``order`` states, as straight-line
    Python (:meth:`ResidualStream.step`).

    ``update(states, x, off, half, run, prev, dt, ad, bd, args)``: per signal ``j`` the input
    is ``u = x[j] - off[j]``; a held input (``half[j]``) first becomes its running sum
    (``run[j] += dt * prev[j]``, ``prev[j] = u``, ``u = run[j]``). The state list
    ``states[j]`` becomes ``Ad s + Bd u`` (in place), summed left to right
    (``((a0 s0 + a1 s1) + ...) + b u``: the same numbers on every platform), and the
    evaluator arguments of the signal are appended to ``args``: ``(s0 + off, s1, ...)``, or
    for a held input ``(s1 + off, s2, ..., 0)`` (its running sum's derivatives). The source
    depends on ``order`` only (an int >= 2, no data), so it is built here rather than read
    from anywhere."""
    n = int(order)
    if n < 2:
        raise ResidualError(f"SVF order must be >= 2, got {order!r}")
    xs = ", ".join(f"x{m}" for m in range(n))
    news = ", ".join(f"n{m}" for m in range(n))
    rows = ", ".join("(" + ", ".join(f"a{k}_{m}" for m in range(n)) + ",)" for k in range(n))
    lines = ["def update(states, x, off, half, run, prev, dt, ad, bd, args):",
             f"    ({rows},) = ad",
             f"    ({', '.join(f'b{k}' for k in range(n))},) = bd",
             "    j = 0",
             "    for s, v, o, h in zip(states, x, off, half):",
             "        u = v - o",
             "        if h:",
             "            r = run[j] + dt * prev[j]",
             "            run[j] = r",
             "            prev[j] = u",
             "            u = r",
             f"        ({xs},) = s"]
    for k in range(n):
        terms = " + ".join(f"a{k}_{m} * x{m}" for m in range(n))
        lines.append(f"        n{k} = {terms} + b{k} * u")
    lines += [f"        s[:] = ({news},)",
              "        if h:",
              f"            args += (n1 + o, {''.join(f'n{m}, ' for m in range(2, n))}0.0)",
              "        else:",
              f"            args += (n0 + o, {', '.join(f'n{m}' for m in range(1, n))})",
              "        j += 1"]
    namespace: dict[str, Any] = {"__builtins__": {"zip": zip}}
    # the source is built above from the order alone: nothing read, nothing of the caller's
    exec(compile("\n".join(lines) + "\n", f"<svf update, order {n}>", "exec"),  # noqa: S102
         namespace)
    return cast("Callable[..., None]", namespace["update"])


class PySvf:
    """The SVF tick of every signal of a bank in Python: the same interface and the same
    numbers as the native ``_svfc.Svf`` (C extension), which it stands in for when that is
    not built. ``start(j, value)`` starts signal ``j`` at rest at ``value``; ``update(x)``
    runs one tick and returns the evaluator arguments (:func:`_svf_update`)."""

    def __init__(self, order: int, ad: Sequence[Sequence[float]], bd: Sequence[float],
                 half: Sequence[bool], dt: float) -> None:
        self._update = _svf_update(order)
        self._n = int(order)
        self._ad = tuple(tuple(float(v) for v in row) for row in ad)
        self._bd = tuple(float(v) for v in bd)
        if len(self._ad) != self._n or any(len(r) != self._n for r in self._ad) \
                or len(self._bd) != self._n:
            raise ValueError(f"Svf: ad must be {self._n} x {self._n} and bd {self._n} long")
        self._half = [bool(h) for h in half]
        ns = len(self._half)
        self._dt = float(dt)
        self._x = [[0.0] * self._n for _ in range(ns)]
        self._off = [0.0] * ns
        self._run = [0.0] * ns
        self._prev = [0.0] * ns

    def start(self, j: int, value: float) -> None:
        self._off[j] = float(value)
        self._x[j][:] = [0.0] * self._n
        self._run[j] = self._prev[j] = 0.0

    def update(self, x: Sequence[float]) -> list[float]:
        if len(x) != len(self._off):
            raise ValueError(f"Svf: x must have {len(self._off)} entries, got {len(x)}")
        args: list[float] = []
        self._update(self._x, [float(v) for v in x], self._off, self._half, self._run,
                     self._prev, self._dt, self._ad, self._bd, args)
        return args


def _rk4(g: Callable[..., Any], idx: int, x: float, pv: Sequence[float],
         v: Sequence[float], h: float) -> float:
    """One classical Runge-Kutta step of ``x' = g(inputs)`` over a sample interval ``h``
    (s), from the inputs ``pv`` at its start to ``v`` at its end, linearly interpolated
    (the midpoint stages see their mean); the state is input ``idx``."""
    mid = [(p + c) * 0.5 for p, c in zip(pv, v, strict=True)]
    w = list(pv)
    w[idx] = x
    k1 = float(g(*w))
    mid[idx] = x + 0.5 * h * k1
    k2 = float(g(*mid))
    mid[idx] = x + 0.5 * h * k2
    k3 = float(g(*mid))
    w = list(v)
    w[idx] = x + h * k3
    k4 = float(g(*w))
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _joint_step(fns: Sequence[tuple[Callable[..., Any], Any, program.OdeSpec]],
                xs: Sequence[float], pv: Sequence[float], v: Sequence[float], h: float,
                solver: LoopSolver | None, owner: int, limit: float | None = None
                ) -> list[float] | None:
    """One classical RK4 step of a residual's states together (coupled states, rates holding
    loop unknowns, observer states), inputs linearly interpolated over the interval as in
    :func:`_rk4`; at every stage the residual's loops are solved first (warm-started). None
    when a stage's loop does not converge, or (``limit``: an observer's guard,
    :data:`OBSERVER_STATE_LIMIT`) a new state is not finite or beyond ``limit`` in
    magnitude (the states are then held for the tick)."""
    idxs = [f[2].state for f in fns]
    mid = [(p + c) * 0.5 for p, c in zip(pv, v, strict=True)]

    def rates(base: Sequence[float], x: Sequence[float]) -> list[float] | None:
        w = list(base)
        for idx, xi in zip(idxs, x, strict=True):
            w[idx] = xi
        if solver is not None and not solver.solve_residual(owner, w):
            return None
        if limit is None:
            return [float(f[0](*w)) for f in fns]
        try:            # a diverging observer stage (x**2 of a huge x raises in math mode)
            return [float(f[0](*w)) for f in fns]
        except (OverflowError, ZeroDivisionError, ValueError):
            return None

    k1 = rates(pv, xs)
    if k1 is None:
        return None
    k2 = rates(mid, [x + 0.5 * h * k for x, k in zip(xs, k1, strict=True)])
    if k2 is None:
        return None
    k3 = rates(mid, [x + 0.5 * h * k for x, k in zip(xs, k2, strict=True)])
    if k3 is None:
        return None
    k4 = rates(v, [x + h * k for x, k in zip(xs, k3, strict=True)])
    if k4 is None:
        return None
    new = [x + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
           for x, a, b, c, d in zip(xs, k1, k2, k3, k4, strict=True)]
    if limit is not None and not all(math.isfinite(x) and abs(x) <= limit for x in new):
        return None
    return new


def _zoh(a: float, dt: float) -> tuple[float, float]:
    """``(exp(a dt), (exp(a dt) - 1)/a)``: the exact discretisation of ``x' = a x + b``
    with ``b`` held over the interval."""
    return math.exp(a * dt), math.expm1(a * dt) / a


def _zeroed(v: Sequence[float], idx: int) -> list[float]:
    w = list(v)
    w[idx] = 0.0
    return w


SVF_ENGINES = native.ENGINES
"""Engines of the streaming SVF tick (:class:`ResidualStream`; ``spacecraft_fdi/native``)."""
SVF_NATIVE_MAX_ORDER = 16
"""Largest filter order of the C tick (_svfc.c MAX_ORDER); beyond it ``auto`` runs PySvf."""


def native_available() -> bool:
    """Whether the C extension ``_svfc`` (the native SVF tick) was built and imports."""
    return native.built("svf") is not None


class ResidualStream:
    """Streaming evaluation of a :class:`ResidualBank`, one tick per :meth:`step`.

    Plain Python floats and lists (a tick is a few hundred flops: NumPy's per-call overhead
    would be most of it). The filter tick runs in the C extension ``_svfc`` when it is built,
    else in :class:`PySvf`; both give the same bits.

    Args:
        bank: What to evaluate.
        engine: ``auto`` (native when built), ``native``, ``python``, or ``None`` for the
            process default (``spacecraft_fdi/native``).

    Raises:
        UnknownEngine: unknown engine, or ``native`` without the extension.
        ResidualError: ``native`` beyond the C filter's order.
    """

    def __init__(self, bank: ResidualBank, *, engine: str | None = None) -> None:
        engine = native.resolve(engine, what="residual stream")
        km = native.kernel("svf", engine, what="residual stream")
        self.bank = bank
        ns = len(bank.signals)
        in_c = km is not None and bank.order <= SVF_NATIVE_MAX_ORDER
        if engine == "native" and not in_c:
            raise ResidualError(f"residual stream: the native SVF takes orders up to "
                                f"{SVF_NATIVE_MAX_ORDER}, got {bank.order} (use 'auto' or "
                                "'python')")
        make = km.Svf if in_c else PySvf
        self.engine = "python" if make is PySvf else "native"
        """``native`` or ``python``: which SVF tick runs."""
        self._svf = make(bank.order, tuple(tuple(float(v) for v in row) for row in bank.ad),
                         tuple(float(v) for v in bank.bd),
                         tuple(bool(h) for h in bank.half_delay), float(bank.dt))
        self._off = [0.0] * ns
        self._started = [False] * ns
        self._since = [0] * ns
        self._ints = [0.0] * len(bank._int_stream)
        nst = len(bank._ode_stream)
        self._states = [0.0] * nst
        self._st_since = [0] * nst
        self._bprev = [0.0] * nst
        self._prev: list[float] = []
        self._nlv = sum(bank.loop_sizes)
        self._loop_solver = LoopSolver(bank) if bank.loop_sizes or any(
            bank.state_observer) else None
        self._loop_cols = [self._cols_of(bank, i) for i in bank.loop_residual]
        self._failed_now: list[int] = []
        self._state_failed: list[int] = []
        self._warm_base = [False] * len(bank.ids)
        self._zoh = [_zoh(spec.a, bank.dt) if spec.a is not None else (0.0, 0.0)
                     for _g, _x0, spec in bank._ode_stream]
        self._all_started = False
        self._all_warm = False
        self._cols = [self._cols_of(bank, i) for i in range(len(bank.ids))]
        self.warm_list = [False] * len(bank.ids)
        """Per residual: every signal it reads is past the filter warm-up."""
        self.bounds: list[float] | None = None
        """Nonlinear-term bound of each residual at the last step (``None``: all linear)."""
        self.filtered: Sequence[float] = [0.0] * (ns * bank.order)
        """The filter states of the last step, ``order`` per signal (the filtered value and
        its derivatives): the evaluator arguments (``fdi/accommodation.py`` reads them)."""

    @staticmethod
    def _cols_of(bank: ResidualBank, i: int) -> tuple[int, ...]:
        return tuple(j for j in range(len(bank.signals)) if bank.uses[i, j])

    @property
    def loop_failures(self) -> list[int]:
        """Ticks at which a residual's algebraic loop did not converge (INVALID), per
        residual."""
        s = self._loop_solver
        return list(s.failures) if s is not None else [0] * len(self.bank.ids)

    @property
    def all_warm(self) -> bool:
        """Every residual is warm (it stays so: a stream's filters never restart) and no
        loop failed at this tick."""
        return self._all_warm and not self._failed_now

    @property
    def warm(self) -> np.ndarray:
        """:attr:`warm_list` as a bool array (R,)."""
        return np.array(self.warm_list, dtype=bool)

    def step(self, x: Sequence[float], have: Sequence[bool] | None = None) -> list[float]:
        """Advance one tick with signal values ``x`` (S,) (held where bad) and ``have`` (S,)
        (a good value has been seen; default all); return the residuals (R,)."""
        b = self.bank
        if not self._all_started:
            off = self._off
            started = self._started
            if len(x) != len(off):
                raise ValueError(f"step: expected {len(off)} signal values, got {len(x)}")
            for j in range(len(off)):
                if not started[j] and (have is None or have[j]):
                    off[j] = float(x[j])
                    self._svf.start(j, off[j])
                    started[j] = True
            self._all_started = all(started)
            # a signal not started yet has input 0 (its offset minus itself)
            x = [float(v) if st else o for v, o, st in zip(x, off, started, strict=True)]
        args = self._svf.update(x)
        self.filtered = args
        if not self._all_warm:      # ticks since start only matter until every one is warm
            since = self._since
            for j, st in enumerate(self._started):
                if st:
                    since[j] += 1
        ints = self._ints
        nint = len(ints)
        states = self._states
        nst = len(states)
        for j, f in enumerate(b._int_stream):
            e = float(f(*args, *ints[:j], *([0.0] * (nint - j + nst + self._nlv))))
            ints[j] = b.leak_a * ints[j] + b.leak_b * e
        if nst:
            self._step_states(args)
        if self._loop_solver is None:
            v = [*args, *ints, *states]
        else:
            v = [*args, *ints, *states, *([0.0] * self._nlv)]
            started = self._started
            go = [all(started[c] for c in cols) for cols in self._loop_cols]
            self._failed_now = self._loop_solver.solve(v, go)
            for i in self._state_failed:
                if i not in self._failed_now:
                    self._failed_now.append(i)
        r = [float(x) for x in b._f_stream(*v)]
        if b._b_stream is not None:
            self.bounds = b._b_stream(*v)
        if not self._all_warm:
            w = b.warmup_ticks
            since = self._since
            warm = [all(since[j] > w for j in cols) for cols in self._cols]
            for j, i in enumerate(b.state_residual):
                if self._st_since[j] <= b.state_warmup[j]:
                    warm[i] = False
            self._warm_base = warm
            self.warm_list = warm
            self._all_warm = all(warm)
        if self._failed_now:        # a loop that did not converge: INVALID for this tick
            warm = list(self._warm_base if not self._all_warm else [True] * len(r))
            for i in self._failed_now:
                warm[i] = False
                r[i] = math.nan
            self.warm_list = warm
        elif self._loop_solver is not None and self._all_warm:
            self.warm_list = [True] * len(r)
        return r

    def _step_states(self, args: Sequence[float]) -> None:
        """Advance every integrated state to this tick (the batch path's rules, in the same
        order: docs/residuals.md)."""
        b = self.bank
        states = self._states
        v = [*args, *self._ints, *states, *([0.0] * self._nlv)]
        self._state_failed = []
        done: set[int] = set()
        for j, (g, x0f, spec) in enumerate(b._ode_stream):
            if j in done:
                continue
            if b.state_joint[j]:
                done.update(self._step_joint(j, v))
                continue
            idx = spec.state
            if self._st_since[j] == 0:
                if not all(self._started[c] for c in self._cols[b.state_residual[j]]):
                    continue
                x = float(x0f(*v)) if x0f is not None else 0.0
                if spec.rule == "zoh":
                    self._bprev[j] = float(g(*_zeroed(v, idx)))
            elif spec.rule == "zoh":
                bnow = float(g(*_zeroed(v, idx)))
                ea, ca = self._zoh[j]
                x = ea * states[j] + ca * ((self._bprev[j] + bnow) * 0.5)
                self._bprev[j] = bnow
            else:
                x = _rk4(g, idx, states[j], self._prev, v, b.dt)
            states[j] = x
            v[idx] = x
            if self._st_since[j] <= b.state_warmup[j]:
                self._st_since[j] += 1
        self._prev = v

    def _step_joint(self, j: int, v: list[float]) -> list[int]:
        """Advance the joint group of state ``j`` (:func:`_joint_step`); its indices."""
        b = self.bank
        i = b.state_residual[j]
        grp = [k for k in range(len(b._ode_stream)) if b.state_joint[k]
               and b.state_residual[k] == i]
        fns = [b._ode_stream[k] for k in grp]
        if self._st_since[j] == 0:
            if not all(self._started[c] for c in self._cols[i]):
                return grp
            xs: list[float] | None = [float(f[1](*v)) if f[1] is not None else 0.0
                                      for f in fns]
        else:
            xs = _joint_step(fns, [self._states[k] for k in grp], self._prev, v, b.dt,
                             self._loop_solver, i,
                             OBSERVER_STATE_LIMIT if b.state_observer[j] else None)
            if xs is None:          # a stage loop failed: states held, the tick INVALID
                self._state_failed.append(i)
                if self._loop_solver is not None:
                    self._loop_solver.count(i)
                xs = [self._states[k] for k in grp]
        for k, x in zip(grp, xs, strict=True):
            self._states[k] = x
            v[fns[grp.index(k)][2].state] = x
            if self._st_since[k] <= b.state_warmup[k]:
                self._st_since[k] += 1
        return grp


def compile_residuals(residuals: Sequence[Residual], parameters: Mapping[str, float], *,
                      rate_hz: float, spec: FilterSpec | None = None,
                      held_inputs: Sequence[str] = ()) -> ResidualBank:
    """Compile residuals for evaluation at ``rate_hz`` (see the module docstring).

    Raises:
        ResidualError: nothing to compile, bad rate, or symbols that are neither signals nor
            parameters.
    """
    return ResidualBank(residuals, parameters, rate_hz=rate_hz, spec=spec,
                        held_inputs=held_inputs)


__all__ = [
    "NEWTON_COLD_STARTS",
    "NEWTON_MAX_ITER",
    "NEWTON_TOL",
    "SVF_ENGINES",
    "FilterSpec",
    "LoopSolver",
    "PySvf",
    "ResidualBank",
    "ResidualStream",
    "compile_residuals",
    "newton_solve",
    "substitute_parameters",
    "svf_matrices",
]
