# SPDX-License-Identifier: Apache-2.0
"""How a fault moves a generated residual: its sensitivity class and constant coefficient.

This is analysis of one residual (:class:`spacecraft_fdi.residuals.generate.Residual`), done
at build time, so it lives with the residuals and below every consumer: the isolator
(``detection/isolation.py``, which exonerates only through the classes in
:data:`EXONERATING`), the derivation (``fdi/derivation.py``), the fault-size estimator
(``fdi/estimation.py``, through :func:`fault_coefficients`) and the selection's
fault-to-noise ranking (``selection/sensitivity.py``).

Classes (:data:`SENSITIVITY_CLASSES`):

* ``direct``: the fault enters additively with a constant coefficient (``r = c f``);
* ``derivative``: only through ``der(f)`` with a constant coefficient (``r = c der(f)``);
* ``modulated``: the coefficient depends on signals (it vanishes when they are small);
* ``integral``: only inside an integral;
* ``transient``: only through an observer's output injection (``Residual.observer``,
  ``residuals/generate.py`` step 8): a constant fault is explained by another state value and
  seen for about the observer's time constant after its onset; never exonerating, no constant
  coefficient (never estimated, unrated in the selection's fault-to-noise ranking);
* ``none``: the residual does not respond.

The symbolic classification runs under a time budget (``spacecraft_fdi/budget.py``); when it
runs out, :func:`numeric_sensitivity` decides from the residual's partial derivatives at
sampled operating points.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> from spacecraft_fdi.analysis.result import Arr
    >>> from spacecraft_fdi.residuals import generate_residual
    >>> m = load_model()
    >>> r = generate_residual(m, Arr("ARR7", ("C1", "C3", "C4", "C15", "C17"),
    ...                              ("f1", "f3", "f_phi"), ()))
    >>> [fault_sensitivity(r, f, faults=m.faults, parameters=m.parameters) for f in ("f1", "f3")]
    ['direct', 'integral']
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:  # sympy only to classify (build time)
    import sympy as sp


class FaultForm(Protocol):
    """What the classification reads of a residual: its relation with the faults kept
    (:attr:`spacecraft_fdi.residuals.generate.Residual.fault_expr`, zero when it holds), also
    the sensor-hypothesis rewrites of ``fdi/derivation.py``."""

    @property
    def fault_expr(self) -> sp.Expr: ...

SENSITIVITY_CLASSES: tuple[str, ...] = ("direct", "derivative", "modulated", "integral",
                                        "transient", "none")
"""How a fault enters a residual; the first two exonerate (see the module docstring)."""

EXONERATING: frozenset[str] = frozenset({"direct", "derivative"})

ESTIMABLE: tuple[str, ...] = ("direct", "derivative", "integral")
"""Classes whose constant coefficient :func:`fault_coefficients` gives (the fault-size
estimator inverts them, ``fdi/estimation.py``), in its order of preference."""


def fault_sensitivity(residual: FaultForm, fault: str, *, faults: Iterable[str],
                      parameters: Iterable[str] = (),
                      ranges: Mapping[str, tuple[float, float]] | None = None) -> str:
    """Classify how ``fault`` (alone, the other ``faults`` zero) enters ``residual.fault_expr``.

    Symbolic within the session's ``sensitivity_s`` budget, numeric after it
    (:func:`classify_fault`, which also says which).

    Example:
        >>> from spacecraft_fdi.model import load_model
        >>> from spacecraft_fdi.analysis.result import Arr
        >>> from spacecraft_fdi.residuals import generate_residual
        >>> m = load_model()
        >>> r = generate_residual(m, Arr("ARR7", ("C1", "C3", "C4", "C15", "C17"), (), ()))
        >>> [fault_sensitivity(r, f, faults=m.faults, parameters=m.parameters)
        ...  for f in ("f1", "f3", "f_phi")]
        ['direct', 'integral', 'derivative']
    """
    return classify_fault(residual, fault, faults=faults, parameters=parameters,
                          ranges=ranges)[0]


def classify_fault(residual: FaultForm, fault: str, *, faults: Iterable[str],
                   parameters: Iterable[str] | Mapping[str, float] = (),
                   ranges: Mapping[str, tuple[float, float]] | None = None
                   ) -> tuple[str, str]:
    """``(class, method)``: :func:`fault_sensitivity`'s class and ``"symbolic"``,
    ``"numeric"`` or ``"unclassified"`` (the session's total spent: ``modulated``, the class
    that never exonerates).

    The symbolic rule (simplification of each coefficient) runs within the session's
    ``sensitivity_s`` (``spacecraft_fdi/budget.py``); when it runs out, or the total's symbolic
    share is spent,
    :func:`numeric_sensitivity` decides the same question from the residual's partial
    derivatives evaluated at sampled points. ``parameters`` may map names to values (used by
    the numeric rule; names only: fixed sampled values).
    """
    from spacecraft_fdi import budget

    faults = tuple(faults)
    ses = budget.current()
    # a session remembers its classifications (residuals/cover.py classifies what it
    # covers, the command's loops ask again), by the residual object itself
    key = ("classify", id(residual), fault, faults,
           tuple(sorted(map(str, parameters))))
    hit = ses.memo.get(key) if ranges is None else None
    if isinstance(hit, tuple) and hit[0] is residual:
        return hit[1]
    out = _classify(residual, fault, faults, parameters, ranges, ses)
    if ranges is None:
        ses.memo[key] = (residual, out)
    return out


def _classify(residual: FaultForm, fault: str, faults: tuple[str, ...],
              parameters: Iterable[str] | Mapping[str, float],
              ranges: Mapping[str, tuple[float, float]] | None, ses: Any
              ) -> tuple[str, str]:
    from spacecraft_fdi import budget

    marked = _observer_class(residual, fault)
    if marked is not None:
        return marked, "symbolic"
    if fault not in {str(v) for v in residual.fault_expr.free_symbols}:
        return "none", "symbolic"       # not in the response at all (der/integral included)
    rid = getattr(residual, "id", "sensor hypothesis")   # shifted residuals have no id
    # a fast form (residuals/generate.py) is classified numerically: the symbolic rule would
    # simplify its unexpanded expression, the very work the fast form avoids
    if ses.symbolic_remaining() > 0 and getattr(residual, "derivation", "") != "fast":
        ok, out = budget.attempt(max(min(ses.budget.sensitivity_s, ses.symbolic_remaining()),
                                     1e-3),
                                 f"{rid}: sensitivity to {fault}", _symbolic_sensitivity,
                                 residual, fault, faults=faults, parameters=parameters)
        if ok:
            assert isinstance(out, str)
            return out, "symbolic"
    if ses.remaining() <= 0:
        ses.note(f"{rid}: sensitivity to {fault}: the total time budget is spent; "
                 "unclassified, counted as modulated (never exonerates)")
        return "modulated", "unclassified"
    ok, out = budget.attempt(ses.budget.numeric_s, f"{rid}: numeric sensitivity to "
                             f"{fault}", numeric_sensitivity, residual, fault, faults=faults,
                             parameters=parameters, ranges=ranges)
    if ok:
        assert isinstance(out, str)
        ses.note(f"{rid}: sensitivity to {fault} classified numerically ({out})")
        return out, "numeric"
    ses.note(f"{rid}: sensitivity to {fault}: numeric classification out of time too; "
             "counted as modulated (never exonerates)")
    return "modulated", "numeric"


def _observer_class(residual: FaultForm, fault: str) -> str | None:
    """The class of ``fault`` in an observer residual's response (the markers of
    ``generate.observer_functions``), None for any other residual: ``modulated`` when it
    enters an ``observed(...)`` term (through a state's rate: sustained, with the observer's
    signal-dependent gain), else ``transient`` when it enters a ``transient(...)`` term, else
    ``none``. Decided from the markers alone: the coefficient rules would read a derivative
    of a marker at 0 as a constant and call the response ``direct``."""
    transient, observed = _markers()
    expr = residual.fault_expr
    seen = expr.atoms(transient)
    kept = expr.atoms(observed)
    if not seen and not kept:
        return None
    if any(fault in {str(v) for v in m.free_symbols} for m in kept):
        return "modulated"
    if any(fault in {str(v) for v in m.free_symbols} for m in seen):
        return "transient"
    import sympy as sp

    rest = expr.xreplace({m: sp.Integer(0) for m in seen | kept})
    return "modulated" if fault in {str(v) for v in rest.free_symbols} else "none"


def _markers() -> tuple[type, type]:
    from spacecraft_fdi.residuals.generate import observer_functions

    return observer_functions()


_POINTS = 6
"""Sampled points of the numeric sensitivity rule."""


def numeric_sensitivity(residual: FaultForm, fault: str, *, faults: Iterable[str],
                        parameters: Iterable[str] | Mapping[str, float] = (),
                        ranges: Mapping[str, tuple[float, float]] | None = None,
                        seed: int = 0) -> str:
    """The classes of :func:`fault_sensitivity` decided numerically, without simplification.

    The same structure as the symbolic rule (other faults set to zero, ``der(f)`` and the
    integrals holding ``f`` set apart), but each coefficient -- the partial derivative of the
    residual with respect to ``f`` or ``der(f)`` at ``f = 0``, by ``real_diff`` without
    simplification -- is evaluated at ``_POINTS`` sampled points: every signal, signal
    derivative and integral in it drawn *independently* as an exact rational inside
    ``ranges[name]`` (the interface's plausibility range of the signal) or ``[0.5, 2]``
    (parameters: their model values when ``parameters`` is a mapping). A coefficient equal at
    every point is constant (a non-constant rational or analytic function agrees at
    independent random points with probability zero), zero at every point is zero; points
    where it is undefined (a zero denominator) are dropped, and with fewer than three
    points left the class is ``modulated``: uncertainty always ends on the side that never
    exonerates. Independent draws, not a nominal trajectory, because along a trajectory the
    measured signals satisfy the model's relations, and a coefficient that depends on them
    can look constant there.

    Example:
        >>> import sympy as sp
        >>> from spacecraft_fdi.residuals.generate import Residual
        >>> y, V, f = sp.symbols("y V f")
        >>> r = Residual("R", (), ("f",), "E", (), fault_expr=(y + f) * V / V - y,
        ...              expr=sp.Integer(0))
        >>> numeric_sensitivity(r, "f", faults=("f",))
        'direct'
    """
    import random

    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral, real_diff
    from spacecraft_fdi.residuals.generate import derivative_order

    values = dict(parameters) if isinstance(parameters, Mapping) else {}
    params = {str(p) for p in parameters}
    rng = random.Random(seed)
    names = set(faults)
    f = sp.Symbol(fault)
    expr = residual.fault_expr
    zero: dict[sp.Expr, sp.Expr] = {a: sp.Integer(0) for a in expr.atoms(der)
                                    if derivative_order(a)[0] in names - {fault}}
    zero.update({sp.Symbol(n): sp.Integer(0) for n in names - {fault}})
    expr = expr.xreplace(zero)
    if f not in expr.free_symbols:
        return "none"
    ints = [a for a in expr.atoms(integral) if f in a.free_symbols]
    ders = [a for a in expr.atoms(der) if derivative_order(a)[0] == fault]
    dummies = {a: sp.Dummy() for a in ints + ders}
    body = expr.xreplace(dummies)
    at_zero: dict[sp.Expr, sp.Expr] = {d: sp.Integer(0) for d in dummies.values()}
    for a in ints:   # an integral keeps the rest of its integrand at f = 0
        z = a.args[0].xreplace({app: 0 for app in a.args[0].atoms(der)
                                if derivative_order(app)[0] == fault}).xreplace({f: 0})
        at_zero[dummies[a]] = integral(z) if z != 0 else sp.Integer(0)

    def rational(lo: float, hi: float) -> sp.Rational:
        u = sp.Rational(rng.randint(100, 900), 1000)
        return sp.Rational(repr(float(lo))) + (sp.Rational(repr(float(hi)))
                                               - sp.Rational(repr(float(lo)))) * u

    fixed: dict[str, sp.Expr] = {}

    def evaluate(c: sp.Expr) -> str:
        """'zero', 'constant' or 'varies' for a coefficient."""
        atoms = sorted(c.atoms(der) | c.atoms(integral), key=str)
        if any(f in a.free_symbols for a in atoms):
            return "varies"
        vals: list[sp.Expr] = []
        for _ in range(_POINTS):
            point: dict[sp.Expr, sp.Expr] = {}
            for a in atoms:
                point[a] = rational(*(ranges or {}).get(str(a), (0.5, 2.0)))
            flat = c.xreplace(point)
            for s in flat.free_symbols:
                n = str(s)
                if n in values:
                    point[s] = sp.Rational(repr(float(values[n])))
                elif n in params and not isinstance(s, sp.Dummy):   # fixed across points
                    point[s] = fixed.setdefault(n, rational(0.5, 2.0))
                else:
                    point[s] = rational(*(ranges or {}).get(n, (0.5, 2.0)))
            v = flat.xreplace(point)
            if v.is_number and v.is_finite:
                vals.append(v)
        if len(vals) < 3:
            return "varies"
        if all(v.is_Rational for v in vals):
            if all(v == 0 for v in vals):
                return "zero"
            return "constant" if all(v == vals[0] for v in vals) else "varies"
        fl = [complex(sp.N(v, 30)) for v in vals]
        scale = max(abs(x) for x in fl)
        if scale < 1e-25:
            return "zero"
        return "constant" if all(abs(x - fl[0]) <= 1e-15 * scale for x in fl) else "varies"

    # real_diff, not sympy.diff: a non-smooth function (abs, min, table) differentiates to
    # its derivative almost everywhere, never to an unevaluated Derivative
    plain = evaluate(real_diff(body, f).xreplace({f: 0, **at_zero}))
    if plain != "zero":
        return "direct" if plain == "constant" else "modulated"
    if ders:
        kinds = [evaluate(real_diff(body, dummies[a]).xreplace({f: 0, **at_zero}))
                 for a in ders]
        if any(k != "zero" for k in kinds):
            return "derivative" if all(k in ("constant", "zero") for k in kinds) \
                else "modulated"
        return "modulated"
    return "integral" if ints else "modulated"


def _symbolic_sensitivity(residual: FaultForm, fault: str, *, faults: Iterable[str],
                          parameters: Iterable[str] = ()) -> str:
    """The symbolic rule of :func:`fault_sensitivity` (unbounded: call it within a budget)."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral, real_diff
    from spacecraft_fdi.residuals.generate import derivative_order

    params = {str(p) for p in parameters}
    expr = residual.fault_expr
    names = set(faults)
    others = {s for s in expr.free_symbols if str(s) != fault and str(s) in names}
    # other faults to zero (their derivatives too)
    reps: dict[sp.Expr, sp.Expr] = {}
    for app in expr.atoms(der):
        name, _ = derivative_order(app)
        if sp.Symbol(name) in others:
            reps[app] = sp.Integer(0)
    expr = sp.expand(expr.xreplace(reps).xreplace({s: sp.Integer(0) for s in others}))
    f = sp.Symbol(fault)
    if f not in expr.free_symbols:
        return "none"
    # separate: integrals containing f, der-chains of f, plain f
    ints = [a for a in expr.atoms(integral) if f in a.free_symbols]
    ders = [a for a in expr.atoms(der) if derivative_order(a)[0] == fault]
    dummies = {a: sp.Dummy() for a in ints + ders}
    body = expr.xreplace(dummies)

    def plainly_constant(c: sp.Expr) -> bool:
        names = {str(s) for s in c.free_symbols}
        return c != 0 and names <= params and not c.has(integral) and not c.has(der)

    def constant(c: sp.Expr) -> bool:
        # ``simplify`` (seconds on a long coefficient) only for a coefficient that could be
        # constant: one that surely varies with the signals simplifies to no constant
        return not _surely_varies(c, params) and plainly_constant(sp.simplify(c))

    # value of each der/integral atom at f = 0 (a der-chain of f vanishes, an integral keeps
    # the rest of its integrand)
    at_zero = {}
    for a, d in dummies.items():
        if isinstance(a, integral):
            z = a.args[0].xreplace({app: 0 for app in a.args[0].atoms(der)
                                    if derivative_order(app)[0] == fault}).xreplace({f: 0})
            at_zero[d] = integral(sp.expand(z)) if z != 0 else sp.Integer(0)
        else:
            at_zero[d] = sp.Integer(0)
    plain = real_diff(body, f).xreplace({f: 0, **at_zero})
    if plain != 0:
        return "direct" if constant(plain) else "modulated"
    if ders:
        coeffs = [real_diff(body, dummies[a]).xreplace({f: 0, **at_zero}) for a in ders]
        if any(c != 0 for c in coeffs):
            return "derivative" if all(c == 0 or constant(c) for c in coeffs) \
                else "modulated"
        return "modulated"
    return "integral" if ints else "modulated"


VARIES_POINTS = 2
"""Operating points at which :func:`_surely_varies` evaluates a coefficient."""
VARIES_DIGITS = 30
"""Its working precision, digits: roundoff stays far below :data:`VARIES_RTOL`."""
VARIES_RTOL = 1e-12
"""Relative difference between the points' values above which a coefficient varies."""


def _surely_varies(c: sp.Expr, params: set[str]) -> bool:
    """Whether ``c`` takes different values at two operating points (its signals, ``der`` and
    ``integral`` atoms at deterministic pseudo-random values in [0.3, 1.7], its parameters
    at one such value each): then no simplification makes it a function of the parameters
    alone. False decides nothing (the caller simplifies); a point where ``c`` is not a
    finite number (a pole, a branch cut) decides nothing either.

    >>> import sympy as sp
    >>> x, k = sp.symbols("x k")
    >>> _surely_varies(k * x, {"k"}), _surely_varies(k * (sp.sin(x)**2 + sp.cos(x)**2), {"k"})
    (True, False)
    """
    import random

    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral
    from spacecraft_fdi.residuals.generate import finite_value

    atoms = sorted(c.atoms(der) | c.atoms(integral), key=sp.default_sort_key)
    if atoms:
        c = c.xreplace({a: sp.Dummy(f"atom{i}") for i, a in enumerate(atoms)})
    symbols = sorted(c.free_symbols, key=sp.default_sort_key)
    varying = [s for s in symbols if str(s) not in params or isinstance(s, sp.Dummy)]
    if not varying:
        return False
    rng = random.Random(0)
    fixed = {s: sp.Float(rng.uniform(0.3, 1.7), VARIES_DIGITS) for s in symbols
             if s not in varying}
    values = []
    for _ in range(VARIES_POINTS):
        point = {**fixed, **{s: sp.Float(rng.uniform(0.3, 1.7), VARIES_DIGITS)
                             for s in varying}}
        z = finite_value(c.xreplace(point), VARIES_DIGITS)
        if z is None:
            return False
        values.append(z)
    scale = max(abs(z) for z in values)
    return any(abs(z - values[0]) > VARIES_RTOL * max(scale, 1e-300) for z in values[1:])


def fault_coefficients(residual: FaultForm, fault: str, *, faults: Sequence[str],
                       parameters: Mapping[str, float], cls: str) -> float | None:
    """The constant coefficient ``c`` of a ``direct`` (``r = c f``), ``derivative``
    (``r = c der(f)``) or ``integral`` (``r = c integral(f)``: one integral holding ``f``,
    linear in it) response, with the parameters' values; ``None`` otherwise."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral, real_diff
    from spacecraft_fdi.residuals.generate import derivative_order

    if cls not in ESTIMABLE:
        return None
    expr = _only_fault(residual.fault_expr, fault, faults)
    # fault_expr is the relation with the faults kept, zero when it holds: the measured
    # residual is what the fault terms leave, r = -(fault terms)
    f = sp.Symbol(fault)
    if cls == "direct":
        c = -real_diff(expr, f)
    elif cls == "integral":
        ints = [a for a in expr.atoms(integral) if f in a.free_symbols]
        if len(ints) != 1:
            return None
        inner = real_diff(ints[0].args[0], f)
        if inner.has(f):
            return None
        c = -real_diff(expr.xreplace({ints[0]: sp.Symbol("_I_")}), sp.Symbol("_I_")) * inner
        if c.has(sp.Symbol("_I_")):
            return None
    else:
        atoms = [a for a in expr.atoms(der) if derivative_order(a) == (fault, 1)]
        if not atoms:
            return None
        c = -real_diff(expr, atoms[0])
    c = c.xreplace({sp.Symbol(k): v for k, v in parameters.items()})
    try:
        value = float(c)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) and value != 0 else None


def _only_fault(expr: sp.Expr, fault: str, faults: Sequence[str]) -> sp.Expr:
    """``expr`` expanded with every other fault (and its ``der``) set to zero."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der
    from spacecraft_fdi.residuals.generate import derivative_order

    names = set(faults)
    others = {s for s in expr.free_symbols if str(s) != fault and str(s) in names}
    reps: dict[Any, Any] = {}
    for app in expr.atoms(der):
        name, _k = derivative_order(app)
        if sp.Symbol(name) in others:
            reps[app] = sp.Integer(0)
    return sp.expand(expr.xreplace(reps).xreplace({s: sp.Integer(0) for s in others}))


def signal_coefficient(residual: FaultForm, fault: str, *, faults: Sequence[str],
                       parameters: Mapping[str, float]) -> sp.Expr | None:
    """The coefficient ``c(signals)`` of a ``modulated`` response that is linear in a plain
    ``f`` (``r = c(signals) f``: ``r = ... - V_bus*f_I``), with the parameters' values: an
    expression in the known signals and their ``der(...)`` only (the filter states the
    residual reads); ``None`` when the fault enters otherwise (through ``der``, an integral,
    nonlinearly) or the coefficient reads a state, a loop unknown or an integral. Unbounded:
    call it within a budget (``fdi/derivation.py`` does)."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral, real_diff
    from spacecraft_fdi.residuals.generate import derivative_order

    expr = _only_fault(residual.fault_expr, fault, faults)
    f = sp.Symbol(fault)
    if any(f in a.free_symbols for a in expr.atoms(integral)) or \
            any(derivative_order(a)[0] == fault for a in expr.atoms(der)):
        return None
    c = -real_diff(expr, f)
    if c == 0 or c.has(f) or c.has(integral):
        return None
    c = c.xreplace({sp.Symbol(k): sp.Float(v) for k, v in parameters.items()})
    if any("__" in str(s) for s in c.free_symbols):     # a state or a loop unknown
        return None
    if not c.free_symbols:          # constant after all: the constant classes cover it
        return None
    return c
