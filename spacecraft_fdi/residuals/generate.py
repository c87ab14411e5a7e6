# SPDX-License-Identifier: Apache-2.0
"""Residual generation: turn an ARR (a set of model equations) into one residual expression.

For an ARR with equations E and unknowns X (|E| = |X| + 1, or more equations than needed):

1. Every *candidate* is a residual equation ``e_r`` in E plus a perfect matching of |X| other
   equations to the unknowns. Each matched equation computes its variable either
   algebraically (``sympy.solve``; the variable appears undifferentiated; an equation written
   explicitly for it, ``c*x + rest`` with ``c`` a number, is read as written:
   :func:`_explicit_root`) or, when the variable
   appears only as ``der(x)``, by integration (``x = integral(...)``, unknown initial value).
   A candidate that would have to invert a non-smooth function (the unknown inside ``abs``,
   ``sign``, ``min``, ``max``, ``clip`` or ``table``) is refused with a reason naming the
   equation (:class:`NonSmoothInversion`); the reasons end up in the ARR's error when no
   candidate is left (a strictly monotone ``table`` alone is inverted, as the last fallback:
   9.). Derivatives of non-smooth functions are explicit (``sign``,
   ``Heaviside``, ``TableSlope``: :func:`spacecraft_fdi.model.expr.real_diff`).
2. The matched equations are solved in dependency order; a derivative of a computed variable
   is obtained by the chain rule
   (:func:`spacecraft_fdi.model.expr.time_derivative`), of an integrated one by dropping the
   integral.
3. The residual is ``left - right`` of ``e_r`` with every unknown substituted: an expression in
   known signals, their time derivatives and integrals, and the faults (kept symbolically:
   setting them to zero gives the computable residual; keeping them gives its fault response).
   A denominator that depends on signals is kept (issue 22 item 2: multiplying it out left
   residuals in meaningless units, a threshold of 388.9 on a voltage relation, and a sensor
   fault in the denominator never exonerable); such candidates cost more, and among them
   those whose residual equation is a measurement ``y = h(...)`` (the residual in ``y``'s
   unit, its sensor fault entering directly) win.
4. Among the candidates the cheapest wins, by :func:`candidate_cost`: (derivative order above
   one, integrals, signal-dependent denominator, derivative order, operation count, position).
5. Only when no candidate has an acyclic order (an ARR whose unknowns are coupled, such as
   the parity relation of skewed gyros: each gyro reads two body rates), the candidates are
   tried again with **linear algebraic blocks**: the unknowns of a cycle of matched equations
   are solved jointly when every one of them appears undifferentiated and linearly, and the
   block has exactly one solution (``how = "block"``). Nonlinear or differential cycles stay
   refused. Being a fallback, this changes no residual that step 2 could already build.
6. Then (or when the best candidate needs derivatives beyond the state-variable filter), the
   candidates are tried with **integrated states** (``how = "state"``): a matched equation
   holding both ``x`` and ``der(x)`` (``tau*der(x) = u - x``) is solved for ``der(x) = g`` and
   ``x`` becomes the state ``x__state`` of the residual generator (``Residual.states``),
   integrated by the compiled bank (``residuals/compile.py``; ``docs/residuals.md``).
7. Last (a fallback again: no residual buildable before changes), the candidates are tried with
   **algebraic loops solved numerically** (``how = "loop"``, issue 22 item 2): a strongly
   connected block of matched algebraic equations that is not a linear block (nonlinear, a
   constant-power load ``I = P/V`` with ``V`` depending on ``I``), or a single equation
   sympy gives no unique root for (a quadratic, a transcendental relation, an unknown inside
   ``table``/``min``/``max``/``clip``/``abs``), keeps its unknowns as symbols ``y__loop`` and
   its equations as ``F(y) = 0`` (``Residual.loops``); the compiled bank solves ``F`` by damped
   Newton each tick, warm-started from the last tick's solution, within a bounded number of
   iterations; a tick without convergence makes the residual INVALID for that tick (counted,
   never a silent value). Closed forms are what sympy finds within the candidate's time
   budget; a loop never needs sympy to solve anything. A loop unknown may not appear
   differentiated, inside an integral, or in an integrated state's rate (those candidates are
   refused). A fault inside a loop's equations reaches the residual through the loop: its
   response in ``fault_expr`` is kept conservatively as ``y__loop*(1 + f)`` (class
   ``modulated``: sensitive, never exonerating).
8. Last of all (again a fallback: nothing buildable before changes), the **observer pass**
   (:func:`_observer_pass`): the tearing candidates of 7. whose states the loop pass refuses
   because their initial error would never decay (a neutral or signal-dependent coupling:
   the skewed gyros' Euler equations read through two gyro relations) are kept with each
   state integrated as an observer, ``x' = g(x, z) - K * dr/dx * r / |dr/dx|^2``, ``r`` the
   residual itself (``Residual.observer``; gain ``K = 1/tau_o`` from the compiled bank's
   ``FilterSpec``). A fault the injection can absorb is seen only as a transient (class
   ``transient``, never exonerating, ``residuals/sensitivity.py``); candidates with
   algebraic loops are not tried so (docs/residuals.md, "Observer residuals"). When the best
   candidate needs derivatives beyond the filter even with states (it could never run), the
   loop pass and then this pass are tried too, and one within the filter replaces it
   (:func:`_within_filter`).
9. Only when no candidate at all is buildable (after the observer pass), the **table pass**:
   passes 1-7 again (not the observer pass) over the candidates in which a matched equation
   holds its unknown ``x`` as the argument of a strictly monotone lookup table,
   ``G = table(x, [xs], [ys])`` with ``x`` nowhere else in it, and ``x`` is computed by
   the table's exact inverse ``x = table(G, [ys], [xs])`` (both lists reversed for a
   decreasing table; ``how = "inverse"``, :func:`_inverse_table`). Beyond its range the
   forward table holds its end values, so the inverse holds the end breakpoints: a plate
   hotter than the last breakpoint reads as that breakpoint (the residual is blind beyond
   the table, as the table itself is). Only candidates that do invert a table count.
   Why last, after the observer: the inversion is exact and smooth enough for the filter
   (its derivative a :class:`TableSlope`), so by quality it would rank before a Newton loop
   or an observer; but ranked anywhere earlier it could take an ARR some pass already
   derives (the every-function test model has such a candidate) and change a residual that
   thresholds and selections were made with. Last, it changes none: it only adds residuals
   to ARRs that had none (the thermal example's MSO18: the plate temperature from the
   heater's conductance table). A flat stretch (``[0, 1, 1]``) or a non-monotone table, a
   table argument other than ``x`` itself (``table(2*x, ...)``), ``x`` also outside the
   table, or the table entering nonlinearly (two roots) stays refused, naming the equation
   (:class:`NonSmoothInversion`).

**Fast form** (issue 22 item 3, the derivation's numeric fallback; ``Residual.derivation =
"fast"``). A command with a time budget (``residuals``, ``select``: ``spacecraft_fdi/
budget.py``) derives symbolically only within the budget's symbolic share; an ARR whose own
``residual_s`` runs out, or that comes after the share is spent, gets the fast form, within
``fast_s`` and the budget's derivation share (only in a session with a finite total: the
library's derivation never makes one): the same passes and candidate order, but no
``sympy.solve``, no simplification and no expansion. A step linear in its unknown (or in its
reciprocal: ``I = P/V`` read for ``V``) is solved by its coefficients (``-c0/c1``,
:func:`_solve_linear_fast`); anything else is kept for Newton (the loop pass, 7.); a linear
block becomes a Newton loop too, or, on a second sweep for ARRs that need its unknowns
differentiated, is solved by LU elimination (:func:`_block_solution_fast`); the first
buildable candidate is taken instead of the cheapest of several. Unexpanded expressions
can cancel unseen, so a residual, or a coefficient divided by, that vanishes at random points
is refused (:func:`_numerically_zero`). So a fast form is correct but not minimal: where it
picks the symbolic candidate it is the same residual unsimplified
(test/residuals/test_residuals_fast.py), elsewhere another valid one. An ARR the fast form
cannot build (what only sympy solves: ``x = log(y)`` differentiated) is a timeout naming the
fast form, never "no residual". Fast forms live in their session
(``budget.Session.memo``), never in the process cache or the on-disk residual cache: the
node, replay and calibration (no session) always derive the symbolic residuals, so the
forms the thresholds were calibrated on never change with a command's budget.

Nothing here knows the spacecraft: changing the model file changes the residuals.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> from spacecraft_fdi.analysis.result import Arr
    >>> m = load_model()
    >>> r = generate_residual(m, Arr("ARR8", ("C2", "C5", "C16"), ("f2", "f_theta"), ()))
    >>> r.residual_equation, str(r.expr)
    ('C2', 'g2 + w0 - der(theta_u)')
"""

from __future__ import annotations

import contextvars
import functools
import itertools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from spacecraft_fdi import budget as _budget
from spacecraft_fdi.errors import ResidualError

if TYPE_CHECKING:
    import sympy as sp

    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.model.model import Equation, Model

# sympy (and the model's expression classes built on it) is imported inside the functions:
# importing this module for its types and helpers costs nothing, and a pipeline loaded from
# the residual cache (residuals/cache.py) never derives a residual, so never imports sympy.

_MAX_CANDIDATES = 20000
_ENOUGH = 8
_FAST: contextvars.ContextVar[bool] = contextvars.ContextVar("fast_derivation", default=False)
"""True inside :func:`_generate_fast` (module docstring, "Fast form"): no ``sympy.solve``,
no simplification, no expansion; the first buildable candidate is taken."""
_FAST_BLOCKS: contextvars.ContextVar[bool] = contextvars.ContextVar("fast_blocks",
                                                                    default=False)
"""The fast form's second sweep: linear blocks by LU elimination (the first keeps them as
Newton loops, cheaper; the second is for ARRs that need a block's unknowns differentiated)."""
STATE_SUFFIX = "__state"
"""An integrated state ``x`` is the symbol ``x__state`` in a residual (``how = "state"``)."""
LOOP_SUFFIX = "__loop"
"""An unknown ``y`` of an algebraic loop is the symbol ``y__loop`` in a residual
(``how = "loop"``, solved numerically each tick)."""

DEFAULT_FILTER_ORDER = 3
"""Order of the state-variable filter that gives a residual its derivatives (``FilterSpec.order``
in ``residuals/compile.py``): derivatives up to order 2 come from the filter, beyond it a
candidate with integrated states is preferred."""


@dataclass(frozen=True)
class Step:
    """One matched equation: ``equation`` computes ``variable`` by ``how`` (solve, integrate,
    block, state, loop or inverse; for ``loop`` the value is the equation ``F = 0`` it
    contributes and ``group`` the unknowns of its loop; ``inverse``: the inverse of a
    strictly monotone table, the table pass, module docstring 9.)."""

    equation: str
    variable: str
    how: str
    value: sp.Expr = field(compare=False)
    group: tuple[str, ...] = ()


@dataclass(frozen=True)
class Residual:
    """A residual generated from a model and an ARR.

    Attributes:
        id: The ARR id.
        equations: The ARR's equations.
        faults: Faults the ARR is (structurally) sensitive to.
        residual_equation: The equation evaluated as the residual.
        steps: How each unknown was computed, in evaluation order.
        fault_expr: The residual with the fault symbols kept (its fault response).
        expr: The computable residual (faults = 0); symbols are known signals and parameters,
            with ``der(...)`` and ``integral(...)``.
        known: Known signals it reads, sorted.
        states: Integrated states (``how = "state"``), in evaluation order: the state's symbol
            (``x__state``, also in ``expr``) and its rate ``der(x) = g`` (faults zero), an
            expression in known signals, earlier states and the state itself.
        state_init: The state's value making the residual equation hold (faults zero), when
            the residual has exactly one state and is linear in it; else None (start at 0).
        loops: Algebraic loops (``how = "loop"``), in evaluation order: the unknowns' symbols
            (``y__loop``, also in ``expr``) and the equations ``F(y) = 0`` (faults zero), in
            known signals, states, earlier loops' unknowns and its own.
        cost: The :func:`candidate_cost` tuple that chose it.
        candidates: How many (residual equation, matching) candidates were valid.
    """

    id: str
    equations: tuple[str, ...]
    faults: tuple[str, ...]
    residual_equation: str
    steps: tuple[Step, ...]
    fault_expr: sp.Expr = field(compare=False)
    expr: sp.Expr = field(compare=False)
    known: tuple[str, ...] = ()
    cost: tuple[int, ...] = ()
    candidates: int = 0
    states: tuple[tuple[str, sp.Expr], ...] = field(default=(), compare=False)
    state_init: sp.Expr | None = field(default=None, compare=False)
    loops: tuple[tuple[tuple[str, ...], tuple[sp.Expr, ...]], ...] = field(default=(),
                                                                           compare=False)
    derivation: str = "symbolic"
    """``symbolic`` (the passes of the module docstring, with ``sympy.solve`` and
    simplification) or ``fast`` (the fast form, module docstring "Fast form": what a command
    with a time budget derives once the symbolic budget is spent; the same passes with
    linear steps solved by coefficients, nonlinear ones and blocks by Newton, unsimplified)."""
    observer: bool = False
    """The states are integrated with output injection from the residual (``how = "state"``
    in the observer pass, module docstring 8.): each rate in ``states`` holds the injection
    term with the gain symbol :data:`OBSERVER_GAIN` (``1/tau_o``, set by the compiled bank)."""

    def numeric_loops(self, parameters: Mapping[str, float]
                      ) -> tuple[tuple[tuple[str, ...], tuple[sp.Expr, ...]], ...]:
        """``loops`` with the model parameters substituted."""
        return tuple((names, tuple(substitute_parameters(f, parameters) for f in fs))
                     for names, fs in self.loops)

    def numeric_states(self, parameters: Mapping[str, float]
                       ) -> tuple[tuple[str, sp.Expr], ...]:
        """``states`` with the model parameters substituted."""
        return tuple((n, substitute_parameters(g, parameters)) for n, g in self.states)

    def numeric(self, parameters: Mapping[str, float]) -> sp.Expr:
        """``expr`` with the model parameters substituted."""
        return substitute_parameters(self.expr, parameters)

    def describe(self) -> str:
        """One line per step and the residual, for ``spacecraft-fdi residuals``."""
        lines = [f"{self.id}: equations {' '.join(self.equations)}; faults "
                 f"{' '.join(self.faults) or '-'}; residual equation {self.residual_equation}"]
        for s in self.steps:
            if s.how == "state":
                lines.append(f"  {s.variable} from {s.equation} (state): der({s.variable}) = "
                             f"{s.value}")
            elif s.how == "loop":
                lines.append(f"  {s.variable} from {s.equation} (loop {' '.join(s.group)}, "
                             f"Newton): 0 = {s.value}")
            else:
                lines.append(f"  {s.variable} from {s.equation} ({s.how}): {s.value}")
        if self.observer:
            lines.append(f"  observer: {', '.join(n for n, _g in self.states)} integrated with "
                         "output injection from r (gain 1/tau_o, FilterSpec.observer_time_s)")
        lines.append(f"  r = {self.expr}")
        return "\n".join(lines)



def substitute_parameters(expr: sp.Expr, parameters: Mapping[str, float]) -> sp.Expr:
    """Replace parameter symbols (also inside ``der``/``integral``) by their values."""
    import sympy as sp

    subs = {sp.Symbol(k): sp.Float(v) for k, v in parameters.items()}
    return expr.xreplace(subs)


def derivative_order(app: sp.Expr) -> tuple[str, int]:
    """``der(der(x))`` -> ``('x', 2)``; a symbol -> ``(name, 0)``."""
    from spacecraft_fdi.model.expr import der

    k = 0
    while isinstance(app, der):
        app = app.args[0]
        k += 1
    return str(app), k


def max_derivative_order(expr: sp.Expr, names: Iterable[str] | None = None) -> int:
    """Highest derivative order of a signal in ``expr`` (restricted to ``names`` if given)."""
    from spacecraft_fdi.model.expr import der

    keep = None if names is None else set(names)
    best = 0
    for app in expr.atoms(der):
        name, k = derivative_order(app)
        if keep is None or name in keep:
            best = max(best, k)
    return best


def candidate_cost(expr: sp.Expr, known: Iterable[str], *, signal_denominator: bool,
                   order: int, states: int = 0, measured_unit: bool = False
                   ) -> tuple[int, int, int, int, int, int]:
    """Cost of a candidate residual, smallest wins (documented in ``docs/residuals.md``).

    ``(derivative order above 1, number of integrals, signal-dependent denominator (0: none, 1:
    one, the residual in a measured signal's unit (``measured_unit``: its residual equation is a
    measurement), 2: one otherwise), highest derivative order, operation count, position of the
    residual equation in the ARR)``. First derivatives come from the state-variable filter that
    every signal goes through anyway (noise gain ~ bandwidth); each further order multiplies the
    noise by the bandwidth again, so second derivatives are avoided first; then integrals
    (unknown initial values, drift); then divisions by signals (ill-conditioned near zero); then
    keep it small. Integrated states (``states``) count as integrals.
    """
    import sympy as sp

    from spacecraft_fdi.model.expr import integral

    k = max_derivative_order(expr, known)
    den = 0 if not signal_denominator else (1 if measured_unit else 2)
    return (max(k - 1, 0), len(expr.atoms(integral)) + states, den, k,
            int(sp.count_ops(expr)), order)


_CACHE: dict[tuple[object, ...], Residual] = {}


def generate_residual(model: Model, arr: Arr, *, prefer_states: bool = False) -> Residual:
    """Derive the residual of ``arr`` from ``model`` (see the module docstring).

    ``prefer_states``: try candidates with integrated states (``how = "state"``) first (the
    integral causality of FDT's ``SeqResGen``); by default they are tried only when no other
    candidate can be built or the best one needs derivatives beyond the state-variable filter.

    Results are cached per process by content (the ARR's equation texts, the signal classes
    and parameter names), so a changed model file gives a fresh derivation.

    Raises:
        ResidualError: an equation is not in the model, the ARR is not overdetermined, or no
            (residual equation, matching) candidate can be solved.
    """
    eqs, key = _keyed(model, arr, prefer_states)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    # A session (a command with a time budget) remembers its own outcomes, fast forms and
    # failures included, so that its later steps ask again for free and get the same
    # answer; they never enter the process cache: a fast form or a timeout depends on the
    # budget, and a later derivation without one must not inherit it.
    from spacecraft_fdi import budget

    seen = budget.current().memo
    if key in seen:
        out = seen[key]
        if isinstance(out, ResidualError):
            raise out
        assert isinstance(out, Residual)
        return out
    try:
        hit = _bounded(model, arr, eqs, prefer_states)
    except ResidualError as exc:
        seen[key] = exc
        raise
    if hit.derivation == "symbolic":
        _CACHE[key] = hit
    seen[key] = hit
    return hit


def _keyed(model: Model, arr: Arr, prefer_states: bool = False
           ) -> tuple[list[Equation], tuple[object, ...]]:
    """``arr``'s equations and its derivation's cache key (content: a changed model file is a
    fresh derivation)."""
    try:
        eqs = [model.equation(e) for e in arr.equations]
    except KeyError as exc:
        raise ResidualError(f"{arr.id}: {exc.args[0]}") from None
    key = (arr.id, tuple(arr.faults), tuple((e.id, e.lhs, e.expr) for e in eqs),
           model.unknown, model.known, model.faults, tuple(sorted(model.parameters)),
           prefer_states)
    return eqs, key


def session_fast(model: Model, arr: Arr, seconds: float) -> Residual | None:
    """``arr``'s fast form (module docstring, "Fast form") within ``seconds``, remembered in
    the session (``budget.Session.memo``) so that :func:`generate_residual` returns it; or
    the residual the process cache or the session already holds. None when the fast form
    has no candidate or runs out (the caller may try the symbolic derivation).
    ``residuals/cover.py`` covers a command's ARRs so.

    Raises:
        ResidualError: the ARR is not overdetermined (no budget derives it; remembered).
    """
    from spacecraft_fdi import budget
    from spacecraft_fdi.errors import BudgetExceeded

    eqs, key = _keyed(model, arr)
    seen = budget.current().memo
    hit = _CACHE.get(key) or seen.get(key)
    if isinstance(hit, Residual):
        return hit
    if isinstance(hit, ResidualError):
        raise hit
    try:
        _check_overdetermined(model, arr, eqs)
    except ResidualError as exc:
        seen[key] = exc
        raise
    try:
        ok, out = budget.attempt(seconds, f"{arr.id}: fast residual derivation",
                                 _generate_fast, model, arr, eqs)
    except ResidualError:
        return None
    if not ok:
        assert isinstance(out, BudgetExceeded)
        return None
    assert isinstance(out, Residual)
    seen[key] = out
    return out


def session_symbolic(model: Model, arr: Arr, seconds: float,
                     accept: Callable[[Residual], bool] | None = None
                     ) -> tuple[Residual | None, bool]:
    """``(residual, timed_out)``: ``arr``'s symbolic residual within ``seconds``, in place
    of what the session holds (a fast form, or nothing) when ``accept(residual)`` (default:
    always) says so; it then enters the process cache too, as :func:`generate_residual`'s
    symbolic results do. ``(None, True)`` when it runs out, ``(None, False)`` when it is
    refused or not accepted (the session keeps what it had). A symbolic refusal ("no
    residual") is remembered only where the session had nothing: a fast form the symbolic
    rules cannot match stays (``residuals/cover.py``)."""
    from spacecraft_fdi import budget

    eqs, key = _keyed(model, arr)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit, False
    seen = budget.current().memo
    try:
        ok, out = budget.attempt(seconds, f"{arr.id}: residual derivation", _generate, model,
                                 arr, eqs)
    except ResidualError as exc:
        if not isinstance(seen.get(key), Residual):
            seen[key] = exc
        return None, False
    if not ok:
        return None, True
    assert isinstance(out, Residual) and out.derivation == "symbolic"
    if accept is not None and not accept(out):
        return None, False
    _CACHE[key] = out
    seen[key] = out
    return out, False


def _bounded(model: Model, arr: Arr, eqs: list[Equation], prefer_states: bool = False
             ) -> Residual:
    """:func:`_generate` within the session's time budget (``spacecraft_fdi/budget.py``)."""
    from spacecraft_fdi import budget
    from spacecraft_fdi.errors import BudgetExceeded, ResidualTimeout

    ses = budget.current()
    _check_overdetermined(model, arr, eqs)      # structural: no budget derives it
    if ses.symbolic_remaining() > 0:
        seconds = max(min(ses.budget.residual_s, ses.symbolic_remaining()), 1e-3)
        ok, out = budget.attempt(seconds, f"{arr.id}: residual derivation", _generate, model,
                                 arr, eqs, prefer_states)
        if ok:
            assert isinstance(out, Residual)
            return out
        assert isinstance(out, BudgetExceeded)
        if not math.isfinite(ses.budget.total_s):
            # no command budget (build_pipeline: fdi_node, replay, calibrate, campaigns):
            # never a fast form, whose residual would differ from the calibrated one
            raise ResidualTimeout(f"{model.source}: {arr.id}: no residual within its time "
                                  f"budget ({out.seconds:.3g} s)") from None
        why = f"no symbolic residual within its time budget ({out.seconds:.3g} s)"
    else:
        why = (f"the symbolic share ({ses.budget.symbolic_share:g}) of the total time budget "
               f"({ses.budget.total_s:g} s) is spent")
    if ses.fast_remaining() <= 0:
        raise ResidualTimeout(f"{model.source}: {arr.id}: not derived: the derivation share "
                              f"({ses.budget.fast_share:g}) of the total time budget "
                              f"({ses.budget.total_s:g} s) is spent")
    # the fast form (module docstring), within what is left of the derivation share
    try:
        ok, out = budget.attempt(max(min(ses.budget.fast_s, ses.fast_remaining()), 1e-3),
                                 f"{arr.id}: fast residual derivation", _generate_fast, model,
                                 arr, eqs, prefer_states)
    except ResidualError as exc:
        # the fast form's refusal is not the symbolic one's: what sympy could still solve
        # (a quadratic's one admissible root, a bilinear block) must not read as underivable
        raise ResidualTimeout(f"{model.source}: {arr.id}: not derived: {why}, and the fast "
                              "form has no candidate (" + str(exc).split(": ", 2)[-1][:200]
                              + "); a larger --time-budget may derive it symbolically"
                              ) from None
    if not ok:
        assert isinstance(out, BudgetExceeded)
        raise ResidualTimeout(f"{model.source}: {arr.id}: not derived: {why}, and no fast "
                              f"form within its time budget ({out.seconds:.3g} s)") from None
    assert isinstance(out, Residual)
    ses.note(f"{arr.id}: fast form ({why})")
    return out


def _check_overdetermined(model: Model, arr: Arr, eqs: list[Equation]) -> list[str]:
    """``arr``'s unknowns, sorted; :class:`ResidualError` when its equations are not more
    than its unknowns (structural: no budget, fast or symbolic, derives a residual)."""
    xs = sorted(set().union(*(e.signals for e in eqs)) & set(model.unknown))
    if len(eqs) < len(xs) + 1:
        raise ResidualError(f"{model.source}: {arr.id}: {len(eqs)} equations "
                            f"({' '.join(arr.equations)}) for {len(xs)} unknowns ({' '.join(xs)}):"
                            " not overdetermined, no residual")
    return xs


def _generate(model: Model, arr: Arr, eqs: list[Equation], prefer_states: bool = False
              ) -> Residual:
    xs = _check_overdetermined(model, arr, eqs)
    known = set(model.known)
    faults = set(model.faults)
    params = frozenset(model.parameters)
    measured = frozenset(model.measured)
    # Enumerate the structures first (cheap), then solve them fewest integrations first; stop
    # once a candidate without second derivatives, integrals or signal denominators is found
    # and _ENOUGH more have been tried (large non-minimal sets have hundreds of matchings).
    structures: list[tuple[int, int, int, Equation, dict[str, Equation]]] = []
    for order, e_r in enumerate(eqs):
        rest = [e for e in eqs if e is not e_r]
        for matching in _matchings(rest, xs):
            n_int = sum(1 for x, e in matching.items() if not _appearances(e, x)[0])
            structures.append((n_int, order, len(structures), e_r, matching))
            if len(structures) >= _MAX_CANDIDATES:
                break
    structures.sort(key=lambda c: c[:3])
    refused: list[str] = []     # candidates refused with a reason (non-smooth inversions)

    # the table pass (module docstring, 9.) tries only the candidates that could use it
    inverting: list[tuple[int, int, int, Equation, dict[str, Equation]]] = []

    def passes(states: bool, loops: bool = False, tables: bool = False
               ) -> tuple[tuple[tuple[int, ...], Residual] | None, int]:
        pool = inverting if tables else structures
        if loops:
            return _best(arr, pool, xs, known, faults, params, blocks=True,
                         refused=refused, states=states, loops=True,
                         param_values=model.parameters, measured=measured, tables=tables)
        best, valid = _best(arr, pool, xs, known, faults, params, blocks=False,
                            refused=refused, states=states, measured=measured, tables=tables)
        if best is None:
            best, valid = _best(arr, pool, xs, known, faults, params, blocks=True,
                                refused=refused, states=states, measured=measured,
                                tables=tables)
        return best, valid

    limit = DEFAULT_FILTER_ORDER - 1    # derivatives the state-variable filter gives

    def sequence(tables: bool) -> tuple[tuple[tuple[int, ...], Residual] | None, int]:
        best, valid = passes(prefer_states, tables=tables)
        if best is None:
            best, valid = passes(not prefer_states, tables=tables)
        elif not prefer_states and best[0][3] > limit:
            # beyond the filter: a candidate with integrated states that stays within it wins
            alt, n_alt = passes(True, tables=tables)
            if alt is not None and alt[0][3] <= limit:
                best, valid = alt, n_alt
        if best is None:    # algebraic loops solved numerically (module docstring, 7.)
            best, valid = passes(prefer_states, True, tables=tables)
            if best is None:
                best, valid = passes(not prefer_states, True, tables=tables)
        return best, valid

    best, valid = sequence(tables=False)
    if best is None:        # observer-based states (module docstring, 8.)
        best, valid = _observer_pass(arr, structures, xs, known, faults, params, refused,
                                     model.parameters, measured)
    elif order_of(best[1]) > limit:
        best, valid = _within_filter(best, valid, passes, prefer_states, arr, structures, xs,
                                     known, faults, params, refused, model.parameters,
                                     measured, limit)
    if best is None:        # a strictly monotone table inverted (module docstring, 9.)
        inverting.extend(c for c in structures if _may_invert_table(c[4]))
        if inverting:
            best, valid = sequence(tables=True)
    if best is None:
        why = ""
        if refused:
            distinct = list(dict.fromkeys(refused))
            why = "; refused: " + "; ".join(distinct[:3]) + (
                f" (and {len(distinct) - 3} more)" if len(distinct) > 3 else "")
        raise ResidualError(f"{model.source}: {arr.id}: no residual equation and matching of "
                            f"{' '.join(arr.equations)} to the unknowns {' '.join(xs)} can be "
                            "solved (nonlinear or differential algebraic loops, several roots, "
                            "non-smooth functions to invert, only higher derivatives, or states "
                            f"that are not first order in der(x)){why}")
    res = best[1]
    return Residual(id=res.id, equations=res.equations, faults=res.faults,
                    residual_equation=res.residual_equation, steps=res.steps,
                    fault_expr=res.fault_expr, expr=res.expr, known=res.known, cost=res.cost,
                    candidates=valid, states=res.states, state_init=res.state_init,
                    loops=res.loops, observer=res.observer,
                    derivation="fast" if _FAST.get() else "symbolic")


def _generate_fast(model: Model, arr: Arr, eqs: list[Equation], prefer_states: bool = False
                   ) -> Residual:
    """:func:`_generate` in the fast form (module docstring, "Fast form")."""
    # run in a copy of the context: an interrupt (the budget's asynchronous exception) that
    # lands between setting a flag and resetting it cannot leave the caller in the fast form
    def sweep(blocks: bool) -> Residual:
        _FAST.set(True)
        _FAST_BLOCKS.set(blocks)
        return _generate(model, arr, eqs, prefer_states)

    try:
        return contextvars.copy_context().run(sweep, False)
    except ResidualError:
        return contextvars.copy_context().run(sweep, True)


def _best(arr: Arr, structures: Sequence[tuple[int, int, int, Equation, dict[str, Equation]]],
          xs: Sequence[str], known: set[str], faults: set[str], params: frozenset[str], *,
          blocks: bool, refused: list[str] | None = None, states: bool = False,
          loops: bool = False, param_values: Mapping[str, float] | None = None,
          measured: frozenset[str] = frozenset(), observer: bool = False,
          tables: bool = False
          ) -> tuple[tuple[tuple[int, ...], Residual] | None, int]:
    """The cheapest buildable candidate of ``structures`` (and how many were buildable);
    the reasons of candidates refused by :class:`NonSmoothInversion` go to ``refused``.
    ``observer``: the observer pass (:func:`_observer_pass`; with ``loops`` and ``states``).
    ``tables``: the table pass (module docstring, 9.): a strictly monotone table may be
    inverted (``how = "inverse"``), and only candidates that do invert one count."""
    best: tuple[tuple[int, ...], Residual] | None = None
    best_observed: tuple[sp.Expr, sp.Expr, Sequence[Step]] | None = None
    valid = 0
    since_good = None
    for _n_int, order, _i, e_r, matching in structures:
        if since_good is not None:
            since_good += 1
            if since_good > _ENOUGH:
                break
        try:
            ok, built = _budget.attempt(  # a candidate that runs out is skipped with a note
                _budget.current().budget.candidate_s if _FAST.get()   # bounded by fast_s
                else _budget.current().limit(_budget.current().budget.candidate_s),
                f"{arr.id}: candidate with residual equation {e_r.id}", _build, e_r, matching,
                xs, known | faults, params, blocks=blocks, states=states, loops=loops,
                param_values=param_values, observer=observer, tables=tables)
        except NonSmoothInversion as exc:
            if refused is not None:
                refused.append(str(exc))
            continue
        if not ok:
            _budget.current().note(f"{arr.id}: skipped a candidate (residual equation "
                                   f"{e_r.id}): {built}")
            continue
        if built is None:
            continue
        steps, fexpr, denom = built
        if tables and not any(s.how == "inverse" for s in steps):
            continue                    # buildable without the table pass: tried before
        valid += 1
        rexpr = _zero_faults(fexpr, faults)
        if rexpr == 0 or (_FAST.get() and _numerically_zero(rexpr)):
            continue                    # unexpanded (fast form): zero at random points
        sdefs = tuple((f"{s.variable}{STATE_SUFFIX}", _zero_faults(s.value, faults))
                      for s in steps if s.how == "state")
        if sdefs and not {f"{s.variable}{STATE_SUFFIX}" for s in steps if s.how == "state"} \
                & {str(v) for v in rexpr.free_symbols}:
            continue                    # the states cancelled out of the residual
        cost = candidate_cost(rexpr, known, signal_denominator=denom, order=order,
                              states=len(sdefs), measured_unit=e_r.lhs in measured)
        ldefs = _loop_defs(steps, faults)
        if loops and not ldefs and not sdefs:
            continue                    # tried already without loops
        if observer:
            obs = _observer_candidate(rexpr, sdefs, ldefs)
            if obs is None:
                continue
            sdefs = obs
        elif len(sdefs) > 1 and loops and not _hurwitz(sdefs, param_values or {}):
            continue                    # coupled states: only a stable linear coupling
        if loops and not observer and len(sdefs) == 1 and any(str(v).endswith(LOOP_SUFFIX)
                                             for v in sdefs[0][1].free_symbols) \
                and _state_init(rexpr, sdefs) is None:
            continue                    # a loop-fed state must start consistent
        if ldefs and not {n for names, _f in ldefs for n in names} & {
                str(v) for v in rexpr.free_symbols.union(*(g.free_symbols for _n, g in sdefs))}:
            continue                    # the loops cancelled out of the residual
        if sdefs and not observer:
            fexpr = _state_fault_paths(fexpr, steps, faults)
        if ldefs:
            fexpr = _loop_fault_paths(fexpr, steps, faults)
        if since_good is None and cost[0] == cost[2] == 0 and (cost[1] == 0 or states):
            since_good = 0          # with states: integrals/states are expected, stop early
        if since_good is None and _FAST.get():
            since_good = _ENOUGH        # the fast form: the first buildable candidate
        if best is None or cost < best[0]:
            syms = rexpr.free_symbols.union(*(g.free_symbols for _n, g in sdefs),
                                            *(f.free_symbols for _n, fs in ldefs for f in fs))
            names = sorted(str(s) for s in syms if str(s) in known)
            res = Residual(id=arr.id, equations=tuple(arr.equations),
                           faults=tuple(arr.faults), residual_equation=e_r.id,
                           steps=tuple(steps), fault_expr=fexpr, expr=rexpr,
                           known=tuple(names), cost=cost, states=sdefs,
                           state_init=_state_init(rexpr, sdefs), loops=ldefs,
                           observer=observer)
            best = (cost, res)
            best_observed = (rexpr, fexpr, steps) if observer else None
    if best is not None and best_observed is not None:
        best = (best[0], replace(
            best[1], fault_expr=_observer_fault_expr(*best_observed, faults)))
    return best, valid


def generate_residuals(model: Model, arrs: Sequence[Arr]) -> tuple[Residual, ...]:
    """:func:`generate_residual` for each ARR, in order."""
    return tuple(generate_residual(model, a) for a in arrs)


# -- internals -------------------------------------------------------------------------------
class NonSmoothInversion(ResidualError):
    """A candidate would have to invert a non-smooth function (``abs``, ``sign``, ``min``,
    ``max``, ``clip``, ``table``) to compute an unknown: refused, naming the equation; the
    generator tries the other candidates (``docs/model-format.md``)."""


def _check_invertible(e: Equation, x: str, body: sp.Expr, target: sp.Expr) -> None:
    """Raise :class:`NonSmoothInversion` when ``target`` (``x`` or ``der(x)``) sits inside a
    non-smooth function of ``body``: ``sympy.solve`` would have to invert it."""
    from spacecraft_fdi.model.expr import nonsmooth_around

    name = nonsmooth_around(body, target)
    if name is not None:
        raise NonSmoothInversion(f"equation {e.id} would compute {target} by inverting "
                                 f"{name}(), which is not invertible")


def _matchings(eqs: Sequence[Equation], xs: Sequence[str]) -> Iterable[dict[str, Equation]]:
    """Every assignment of distinct equations to the unknowns xs (each containing its var)."""
    if len(eqs) < len(xs):
        return
    options = [[k for k, e in enumerate(eqs) if x in e.signals] for x in xs]
    if any(not o for o in options):
        return
    # Depth-first over the unknowns in order, each taking its options in order: the same
    # assignments in the same (lexicographic) order as filtering itertools.product, without
    # building the product (on 13-unknown sets it was most of a fast derivation). An unknown
    # left without a free option prunes the branch early (forward checking).
    n = len(xs)
    used = [False] * len(eqs)
    chosen = [0] * n

    def feasible(i: int) -> bool:
        return all(any(not used[k] for k in options[j]) for j in range(i, n))

    def walk(i: int) -> Iterable[dict[str, Equation]]:
        if i == n:
            yield {x: eqs[k] for x, k in zip(xs, chosen, strict=True)}
            return
        for k in options[i]:
            if used[k]:
                continue
            used[k] = True
            chosen[i] = k
            if feasible(i + 1):
                yield from walk(i + 1)
            used[k] = False

    yield from walk(0)


def _zero_faults(expr: sp.Expr, faults: set[str]) -> sp.Expr:
    import sympy as sp

    from spacecraft_fdi.model.expr import der

    reps: dict[sp.Expr, sp.Expr] = {}
    for app in expr.atoms(der):
        name, _k = derivative_order(app)
        if name in faults:
            reps[app] = sp.Integer(0)
    expr = expr.xreplace(reps)
    expr = expr.xreplace({sp.Symbol(f): sp.Integer(0) for f in faults})
    return expr if _FAST.get() else sp.expand(expr)


def _appearances(eq: Equation, x: str) -> tuple[bool, set[int]]:
    """(x appears undifferentiated, set of derivative orders of x) in eq."""
    plain, orders = _appearances_in(eq.residual, x)
    return plain, set(orders)


@functools.lru_cache(maxsize=4096)
def _appearances_in(body: sp.Expr, x: str) -> tuple[bool, frozenset[int]]:
    """:func:`_appearances` of one equation body (memoised: every candidate asks again)."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der

    sym = sp.Symbol(x)
    orders = set()
    reps = {}
    for app in body.atoms(der):
        name, k = derivative_order(app)
        if name == x:
            orders.add(k)
        reps[app] = sp.Dummy()
    plain = sym in body.xreplace(reps).free_symbols
    return plain, frozenset(orders)


def _how(matching: Mapping[str, Equation], states: bool = False) -> dict[str, str] | None:
    """How each matched equation computes its variable (solve / integrate / state), or None.
    ``states``: an equation holding ``x`` and ``der(x)`` integrates ``x`` as a state."""
    how: dict[str, str] = {}
    for x, e in matching.items():
        plain, orders = _appearances(e, x)
        if plain and not orders:
            how[x] = "solve"
        elif not plain and orders == {1}:
            how[x] = "integrate"
        elif states and plain and orders == {1}:
            how[x] = "state"
        else:
            return None
    if states and "state" not in how.values():
        return None                 # tried already without states
    return how


def _state_rates(expr: sp.Expr, rates: Mapping[str, sp.Expr]) -> sp.Expr | None:
    """``der(x__state)`` -> its rate ``g``; None for a higher derivative of a state, or a
    state inside an integral (the bank integrates states and integrals separately)."""
    from spacecraft_fdi.model.expr import der, integral

    if not rates:
        return expr
    reps: dict[sp.Expr, sp.Expr] = {}
    for app in expr.atoms(der):
        name, k = derivative_order(app)
        if name in rates:
            if k != 1:
                return None
            reps[app] = rates[name]
    out = expr.xreplace(reps)
    for app in out.atoms(integral):
        if {str(v) for v in app.free_symbols} & set(rates):
            return None
    for app in out.atoms(der):
        if derivative_order(app)[0] in rates:
            return None
    return out


def _state_fault_paths(fexpr: sp.Expr, steps: Sequence[Step], faults: set[str]) -> sp.Expr:
    """The fault response with each state's fault path kept: a fault in a state's rate
    moves the state by (to first order) the integral of its contribution, so the state
    ``S`` stands as ``S + integral(g - g|faults=0)`` in ``fault_expr`` (class ``integral``
    for such a fault: sensitive, never exonerating; ``detection/isolation.py``)."""
    import sympy as sp

    from spacecraft_fdi.model.expr import integral

    reps: dict[sp.Expr, sp.Expr] = {}
    for s in steps:
        if s.how != "state":
            continue
        extra = s.value - _zero_faults(s.value, faults)
        extra = extra if _FAST.get() else sp.expand(extra)
        if extra != 0:
            sym = sp.Symbol(f"{s.variable}{STATE_SUFFIX}")
            reps[sym] = sym + integral(extra)
    return fexpr.xreplace(reps) if reps else fexpr


def _hurwitz(sdefs: Sequence[tuple[str, sp.Expr]], parameters: Mapping[str, float]) -> bool:
    """The states' rates are linear in the states with a constant (after the parameters)
    Jacobian whose eigenvalues all have a negative real part: an initial error of the
    states, which start at 0, decays (``docs/residuals.md``, coupled states)."""
    import numpy as np
    import sympy as sp

    syms = [sp.Symbol(n) for n, _g in sdefs]
    rows = []
    for _n, g in sdefs:
        g = substitute_parameters(g, parameters)
        row = []
        for x in syms:
            d = sp.diff(g, x)
            if d.free_symbols or not d.is_number:
                return False
            row.append(float(d))
        rows.append(row)
    eig = np.linalg.eigvals(np.array(rows))
    return bool(np.all(np.isfinite(eig)) and np.all(eig.real < 0))


def _loop_defs(steps: Sequence[Step], faults: set[str]
               ) -> tuple[tuple[tuple[str, ...], tuple[sp.Expr, ...]], ...]:
    """The loops of ``steps`` (``how = "loop"``), grouped, with the faults zero."""
    out: list[tuple[tuple[str, ...], tuple[sp.Expr, ...]]] = []
    group: tuple[str, ...] | None = None
    bodies: list[sp.Expr] = []
    for s in steps:
        if s.how != "loop":
            continue
        if s.group != group:
            if group is not None:
                out.append((tuple(f"{v}{LOOP_SUFFIX}" for v in group), tuple(bodies)))
            group, bodies = s.group, []
        bodies.append(_zero_faults(s.value, faults))
    if group is not None:
        out.append((tuple(f"{v}{LOOP_SUFFIX}" for v in group), tuple(bodies)))
    return tuple(out)


def _loop_fault_paths(fexpr: sp.Expr, steps: Sequence[Step], faults: set[str]) -> sp.Expr:
    """The fault response with each loop's faults kept conservatively: an unknown ``y`` of a
    loop whose equations hold faults ``f...`` (or read a loop or state that does, to a fixed
    point) stands as ``y__loop*(1 + f + ...)``; a state whose rate reads such a loop likewise
    (the coefficient holds ``y__loop``, not a constant: class ``modulated``, never
    exonerating)."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der

    def names_of(e: sp.Expr) -> set[str]:
        return {str(v) for v in e.free_symbols} | {derivative_order(a)[0]
                                                  for a in e.atoms(der)}

    own: dict[str, set[str]] = {}
    reads: dict[str, set[str]] = {}
    for st in steps:
        if st.how == "loop":
            for v in st.group:
                sym = f"{v}{LOOP_SUFFIX}"
                own.setdefault(sym, set()).update(names_of(st.value) & faults)
                reads.setdefault(sym, set()).update(names_of(st.value))
        elif st.how == "state":
            sym = f"{st.variable}{STATE_SUFFIX}"
            own.setdefault(sym, set())          # its own faults: _state_fault_paths
            reads.setdefault(sym, set()).update(names_of(st.value))
    prop = {k: set(v) for k, v in own.items()}
    changed = True
    while changed:
        changed = False
        for k in prop:
            for d in reads[k] & set(prop):
                if d != k and not prop[d] <= prop[k]:
                    prop[k] |= prop[d]
                    changed = True
    reps: dict[sp.Expr, sp.Expr] = {}
    for k, fs in prop.items():
        if fs:
            reps[sp.Symbol(k)] = sp.Symbol(k) * (1 + sum(sp.Symbol(f) for f in sorted(fs)))
    return fexpr.xreplace(reps) if reps else fexpr


def _state_init(rexpr: sp.Expr, sdefs: Sequence[tuple[str, sp.Expr]]) -> sp.Expr | None:
    """The one state's value making ``rexpr`` zero (linear, unique), else None."""
    import sympy as sp

    if len(sdefs) != 1:
        return None
    sym = sp.Symbol(sdefs[0][0])
    try:
        if sp.Poly(_opaque(rexpr)[0], sym).degree() != 1:
            return None
    except (sp.PolynomialError, sp.GeneratorsNeeded, ValueError, NotImplementedError):
        return None
    sols = _solve(rexpr, sym)
    if len(sols) != 1 or sym in sols[0].free_symbols or any(
            str(v).endswith(LOOP_SUFFIX) for v in sols[0].free_symbols):
        return None
    return sp.expand(sols[0])


def _opaque(expr: sp.Expr) -> tuple[sp.Expr, dict[sp.Expr, sp.Expr]]:
    """``expr`` with der/integral atoms replaced by dummies, and the way back."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral

    atoms = {a: sp.Dummy() for a in expr.atoms(der) | expr.atoms(integral)}
    return expr.xreplace(atoms), {v: k for k, v in atoms.items()}


def _finish(e_r: Equation, values: Mapping[str, sp.Expr], steps: list[Step],
            allowed: set[str], params: frozenset[str]
            ) -> tuple[list[Step], sp.Expr, bool] | None:
    """Substitute the computed unknowns into ``e_r``: the residual, or None."""
    from spacecraft_fdi.model.expr import der

    rates = {f"{s.variable}{STATE_SUFFIX}": s.value for s in steps if s.how == "state"}
    resid = _state_rates(_substitute(e_r.residual, values, params), rates)
    if resid is None:
        return None
    resid, denom = _clear_denominator(resid, allowed)
    lsyms = {f"{s.variable}{LOOP_SUFFIX}" for s in steps if s.how == "loop"}
    names = {str(s) for s in resid.free_symbols}
    if names - allowed - params - set(rates) - lsyms:
        return None
    for g in rates.values():
        if {str(s) for s in g.free_symbols} - allowed - params - set(rates) - lsyms:
            return None
        if any(derivative_order(a)[0] in rates for a in g.atoms(der)):
            return None             # a rate holding another state's derivative
    if lsyms:
        bodies = [resid, *(s.value for s in steps if s.how in ("loop", "state"))]
        if not _loops_plain(bodies, lsyms):
            return None
        for s in steps:
            if s.how == "loop" and ({str(v) for v in s.value.free_symbols} - allowed - params
                                    - set(rates) - lsyms or any(
                                        derivative_order(a)[0] in rates
                                        for a in s.value.atoms(der))):
                return None
    return steps, resid, denom


def _two_valued(expr: sp.Expr, lsyms: set[str]) -> str | None:
    """The name of a two-valued or flat function (``abs``, ``sign``, ``heaviside``, a
    non-monotone ``table``) holding a loop unknown in ``expr``, else None. ``min``/``max``/
    ``clip`` and monotone tables stay: Newton inverts them where their slope is not zero (a
    flat stretch gives a singular Jacobian: that tick is INVALID, counted)."""
    import itertools

    import sympy as sp

    from spacecraft_fdi.model.functions import Table, table_points

    for fn, name in ((sp.Abs, "abs"), (sp.sign, "sign"), (sp.Heaviside, "heaviside")):
        for app in expr.atoms(fn):
            if {str(v) for v in app.free_symbols} & lsyms:
                return name
    for app in expr.atoms(Table):
        if {str(v) for v in app.args[0].free_symbols} & lsyms:
            ys = table_points(app)[1]
            steps = [b - a for a, b in itertools.pairwise(ys)]
            if not (all(d > 0 for d in steps) or all(d < 0 for d in steps)):
                return "table"
    return None


def _loops_plain(exprs: Sequence[sp.Expr], lsyms: set[str]) -> bool:
    """No loop unknown inside a ``der`` or an ``integral`` of ``exprs``."""
    from spacecraft_fdi.model.expr import der, integral

    for e in exprs:
        for app in e.atoms(der) | e.atoms(integral):
            if {str(v) for v in app.free_symbols} & lsyms:
                return False
    return True


def _build(e_r: Equation, matching: Mapping[str, Equation], xs: Sequence[str],
           allowed: set[str], params: frozenset[str], *, blocks: bool = False,
           states: bool = False, loops: bool = False,
           param_values: Mapping[str, float] | None = None, observer: bool = False,
           tables: bool = False) -> tuple[list[Step], sp.Expr, bool] | None:
    """Solve the matching in dependency order and substitute into e_r; None if impossible.
    ``blocks``: solve cycles of algebraic equations jointly when linear (module docstring);
    ``states``: integrate states (``how = "state"``; only candidates with one); ``loops``:
    blocks (and single equations) sympy cannot solve become Newton loops (``how = "loop"``);
    ``tables``: a strictly monotone table may be inverted (``how = "inverse"``)."""
    if blocks:
        return _build_blocks(e_r, matching, xs, allowed, params, states=states, loops=loops,
                             param_values=param_values, observer=observer, tables=tables)

    how = _how(matching, states)
    if how is None:
        return None
    deps = {x: (matching[x].signals & set(xs)) - {x} for x in xs}
    order: list[str] = []
    done: set[str] = set()
    while len(order) < len(xs):
        ready = [x for x in xs if x not in done and deps[x] <= done]
        if not ready:
            return None  # algebraic loop
        for x in ready:
            order.append(x)
            done.add(x)
    values: dict[str, sp.Expr] = {}
    steps: list[Step] = []
    for x in order:
        if not _solve_step(matching[x], x, how[x], values, steps, params, tables=tables):
            return None
    return _finish(e_r, values, steps, allowed, params)


def _solve_step(e: Equation, x: str, how: str, values: dict[str, sp.Expr], steps: list[Step],
                params: frozenset[str], *, linear_rate: bool = False,
                tables: bool = False) -> bool:
    """Compute ``x`` from ``e`` (solve or integrate) with the ``values`` known so far; record
    it in ``values`` and ``steps``. False when it has not exactly one solution. ``tables``
    (the table pass): ``x`` only the argument of a strictly monotone table is computed by
    the table's inverse (:func:`_inverse_table`, ``how = "inverse"``).

    Raises:
        NonSmoothInversion: ``x`` (or ``der(x)``) is inside a non-smooth function of ``e``.
    """
    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral
    from spacecraft_fdi.residuals import memo

    rates = {f"{s.variable}{STATE_SUFFIX}": s.value for s in steps if s.how == "state"}
    body = _state_rates(_substitute(e.residual, values, params), rates)
    if body is None:
        return False
    inverse = _inverse_table(body, sp.Symbol(x)) if tables and how == "solve" else None
    if inverse is not None:
        values[x] = inverse
        steps.append(Step(equation=e.id, variable=x, how="inverse", value=inverse))
        return True
    _check_invertible(e, x, body, sp.Symbol(x) if how == "solve" else der(sp.Symbol(x)))
    if how == "solve":
        sols = _solve(body, sp.Symbol(x))
    elif how == "state":
        # der(x) = g(x, ...): linear in der(x), one solution; x becomes the state x__state
        d = memo.dummy(der(sp.Symbol(x)))   # one per target: memoised solves hit
        flat = body.xreplace({der(sp.Symbol(x)): d})
        if _FAST.get():
            # the fast form: linear in d when d/dd leaves no d (no Poly of the unexpanded
            # body, ~50 ms each); a coefficient that vanishes at random points determines
            # nothing
            c1 = sp.diff(_opaque(flat)[0], d)
            if c1 == 0 or d in c1.free_symbols or _numerically_zero(c1):
                return False
            linear_rate = True
        else:
            try:
                if sp.Poly(_opaque(flat)[0], d).degree() != 1:
                    return False
            except (sp.PolynomialError, sp.GeneratorsNeeded, ValueError,
                    NotImplementedError):
                return False
        if linear_rate:
            # the tearing pass: degree 1 in d, so d = -c0/c1 without sympy.solve (whose
            # simplification of the torn trigonometric bodies took seconds per candidate)
            c1 = sp.diff(flat, d)
            if c1 == 0 or d in c1.free_symbols:
                return False
            sols = [-flat.xreplace({d: sp.Integer(0)}) / c1]
        else:
            sols = _solve(flat, d)
        if len(sols) != 1 or d in sols[0].free_symbols or sols[0].has(der(sp.Symbol(x))):
            return False
        state = sp.Symbol(f"{x}{STATE_SUFFIX}")
        rate = sols[0].xreplace({sp.Symbol(x): state})
        values[x] = state
        steps.append(Step(equation=e.id, variable=x, how=how, value=rate))
        return True
    else:
        d = memo.dummy(der(sp.Symbol(x)))   # one per target: memoised solves hit
        sols = [integral(s) for s in _solve(body.xreplace({der(sp.Symbol(x)): d}), d)]
    if len(sols) != 1:
        return False
    values[x] = sols[0]
    steps.append(Step(equation=e.id, variable=x, how=how, value=sols[0]))
    return True


def _build_blocks(e_r: Equation, matching: Mapping[str, Equation], xs: Sequence[str],
                  allowed: set[str], params: frozenset[str], *, states: bool = False,
                  loops: bool = False, param_values: Mapping[str, float] | None = None,
                  observer: bool = False, tables: bool = False
                  ) -> tuple[list[Step], sp.Expr, bool] | None:
    """:func:`_build` with the matching's dependency cycles solved as linear blocks (and,
    with ``loops``, the others as Newton loops; with ``observer``, a torn state need not
    decay: its error is damped by output injection, :func:`_observer_pass`)."""
    import networkx as nx
    import sympy as sp


    how = _how(matching, states) if not (loops and states) else _how(matching, True) or \
        _how(matching, False)
    if how is None:
        return None
    # with loops (the last pass), a state's value is its symbol from the start and only its
    # rate needs the other unknowns: no edge into a state, the rates are derived last (a
    # state whose equation holds unknowns of a loop, coupled states integrated together)
    converted: set[str] = set()
    if loops and states:
        # an integration whose integrand would hold a loop's unknowns is a state (its
        # value a symbol, its rate derived last); kept only where the rate does hold them
        converted = {x for x in xs if how[x] == "integrate"}
        how = {x: "state" if x in converted else h for x, h in how.items()}
        if "state" not in how.values():
            return None
    deferred = [x for x in xs if how[x] == "state"] if loops else []
    graph = nx.DiGraph()
    graph.add_nodes_from(xs)
    for x in xs:
        if x in deferred:
            continue
        for y in (matching[x].signals & set(xs)) - {x}:
            graph.add_edge(y, x)            # x needs y
    cond = nx.condensation(graph)
    values: dict[str, sp.Expr] = {x: sp.Symbol(f"{x}{STATE_SUFFIX}") for x in deferred}
    steps: list[Step] = []
    for comp in nx.topological_sort(cond):
        block = sorted(cond.nodes[comp]["members"])
        if len(block) == 1 and block[0] in deferred:
            continue
        if len(block) == 1:
            x0 = block[0]
            if loops and how[x0] == "solve":
                # a non-smooth inversion stays refused (NonSmoothInversion): one equation
                # through a flat or two-valued function does not determine its unknown
                ok = _solve_step(matching[x0], x0, how[x0], values, steps, params,
                                 tables=tables)
                if not ok and not _loop_step(block, matching, values, steps, params):
                    return None
                continue
            if not _solve_step(matching[x0], x0, how[x0], values, steps, params,
                               tables=tables):
                return None
            continue
        if any(how[x] != "solve" for x in block):
            return None                     # a differential loop: not a linear block
        if loops:
            try:
                ok = _linear_block(block, matching, values, steps, params)
            except NonSmoothInversion:
                ok = False
            if not ok and not _loop_step(block, matching, values, steps, params):
                return None
            continue
        if not _linear_block(block, matching, values, steps, params):
            return None
    for x in deferred:
        rest = {k: v for k, v in values.items() if k != x}
        if not _solve_step(matching[x], x, "state", rest, steps, params, linear_rate=True):
            return None
        rate = steps[-1].value
        if x in converted and not any(str(v).endswith((LOOP_SUFFIX, STATE_SUFFIX))
                                      for v in rate.free_symbols):
            return None             # a plain integral: the integrate form has it
        if len(deferred) == 1 and not observer \
                and not _decays(rate, x, params, param_values or {}):
            return None
    return _finish(e_r, values, steps, allowed, params)


def _decays(rate: sp.Expr, x: str, params: frozenset[str],
            param_values: Mapping[str, float]) -> bool:
    """A torn state's initial error decays: its rate holds a loop's unknowns (no symbolic
    check: such a state must start consistent, ``state_init``, checked by the caller), or it
    is ``a*x + b`` with ``a`` a negative constant after the parameters. A neutral or
    signal-dependent coefficient (the skewed gyros' Euler equations through two gyro
    relations) is refused: an initial error would stay or grow (docs/residuals.md)."""
    import sympy as sp

    if any(str(v).endswith(LOOP_SUFFIX) for v in rate.free_symbols):
        return True
    a = substitute_parameters(sp.diff(_opaque(rate)[0], sp.Symbol(f"{x}{STATE_SUFFIX}")),
                              param_values)
    if a.free_symbols or not a.is_number:
        return False
    try:
        return float(a) < 0
    except TypeError:
        return False


def _loop_step(block: Sequence[str], matching: Mapping[str, Equation],
               values: dict[str, sp.Expr], steps: list[Step], params: frozenset[str]) -> bool:
    """Keep ``block``'s unknowns as loop symbols ``y__loop`` and their equations as
    ``F(y) = 0`` (``how = "loop"``), solved numerically by the compiled bank. False when an
    equation cannot be written in them (a state's higher derivative)."""
    import sympy as sp

    rates = {f"{s.variable}{STATE_SUFFIX}": s.value for s in steps if s.how == "state"}
    trial = dict(values)
    for x in block:
        trial[x] = sp.Symbol(f"{x}{LOOP_SUFFIX}")
    bodies = []
    for x in block:
        b = _state_rates(_substitute(matching[x].residual, trial, params), rates)
        if b is None or sp.Symbol(f"{x}{LOOP_SUFFIX}") not in b.free_symbols:
            return False
        bodies.append(b)
    lsyms = {f"{x}{LOOP_SUFFIX}" for x in block}
    if not _loops_plain(bodies, lsyms):
        return False
    for x, b in zip(block, bodies, strict=True):
        bad = _two_valued(b, lsyms)
        if bad is not None:
            raise NonSmoothInversion(f"equation {matching[x].id} would compute the loop "
                                     f"{' '.join(block)} through {bad}(), which is not "
                                     "invertible")
    values.update(trial)
    group = tuple(block)
    for x, b in zip(block, bodies, strict=True):
        steps.append(Step(equation=matching[x].id, variable=x, how="loop", value=b,
                          group=group))
    return True


def _linear_block(block: Sequence[str], matching: Mapping[str, Equation],
                  values: dict[str, sp.Expr], steps: list[Step], params: frozenset[str]
                  ) -> bool:
    """Solve ``block`` jointly when linear with one solution (``how = "block"``; in the fast
    form by LU elimination, unsimplified: :func:`_block_solution_fast`)."""
    import sympy as sp

    from spacecraft_fdi.residuals import memo

    syms = [sp.Symbol(x) for x in block]
    rates = {f"{s.variable}{STATE_SUFFIX}": s.value for s in steps if s.how == "state"}
    maybe = [_state_rates(_substitute(matching[x].residual, values, params), rates)
             for x in block]
    if any(b is None for b in maybe):
        return False
    bodies = [b for b in maybe if b is not None]
    for x, b in zip(block, bodies, strict=True):
        for sym in syms:
            _check_invertible(matching[x], x, b, sym)
    if _FAST.get() and not _FAST_BLOCKS.get():
        return False                # the fast form's first sweep: Newton loops instead
    sol = _block_solution_fast(bodies, syms) if _FAST.get() else \
        memo.solve_linear(bodies, syms, lambda: _block_solution(bodies, syms))
    if sol is None:
        return False
    for x, sym in zip(block, syms, strict=True):
        value = sol[sym]
        values[x] = value
        steps.append(Step(equation=matching[x].id, variable=x, how="block", value=value))
    return True


def _block_solution(bodies: Sequence[sp.Expr], syms: Sequence[sp.Symbol]
                    ) -> dict[sp.Symbol, sp.Expr] | None:
    """The one solution of the linear block ``bodies = 0`` in ``syms``, else None."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral

    atoms = {a: sp.Dummy() for b in bodies for a in b.atoms(der) | b.atoms(integral)}
    if any(any(s in a.free_symbols for s in syms) for a in atoms):
        return None                      # a block unknown inside der()/integral()
    back = {v: k for k, v in atoms.items()}
    flat = [b.xreplace(atoms) for b in bodies]
    try:
        if any(sp.Poly(b, *syms).total_degree() > 1 for b in flat):
            return None
        sols = sp.solve(flat, syms, dict=True)
    except (NotImplementedError, ValueError, sp.PolynomialError):
        return None
    if len(sols) != 1 or set(sols[0]) != set(syms):
        return None
    return {sym: sols[0][sym].xreplace(back) for sym in syms}


def _block_solution_fast(bodies: Sequence[sp.Expr], syms: Sequence[sp.Symbol]
                         ) -> dict[sp.Symbol, sp.Expr] | None:
    """The fast form's linear block: ``A y = b`` by LU elimination without simplification
    (``sympy.linear_eq_to_matrix`` refuses a nonlinear block: None, the loop pass then keeps
    it for Newton); None as well for a singular block (sympy's LU swaps rows where a pivot is
    zero).

    Example:
        >>> import sympy as sp
        >>> x, y, a = sp.symbols("x y a")
        >>> _block_solution_fast([x + y - a, x - y], [x, y])
        {x: a/2, y: a/2}
    """
    import sympy as sp

    flat, back = _opaque(sp.Tuple(*bodies))     # one dummy per atom across the block
    if any(any(s in a.free_symbols for s in syms) for a in back.values()):
        return None                      # a block unknown inside der()/integral()
    try:
        mat, rhs = sp.linear_eq_to_matrix(list(flat.args), list(syms))
        if any(any(s in e.free_symbols for s in syms) for e in mat):
            return None
        sol = mat.LUsolve(rhs)
    except (ValueError, ZeroDivisionError, NotImplementedError, sp.PolynomialError):
        return None     # NonlinearError and NonInvertibleMatrixError are ValueErrors
    if any(v.has(sp.zoo, sp.nan, sp.oo) for v in sol):
        return None
    return {sym: v.xreplace(back) for sym, v in zip(syms, sol, strict=True)}


def _monotone(ys: Sequence[float]) -> int:
    """1 for strictly increasing values, -1 for strictly decreasing, else 0."""
    steps = [b - a for a, b in itertools.pairwise(ys)]
    if all(d > 0 for d in steps):
        return 1
    if all(d < 0 for d in steps):
        return -1
    return 0


def _may_invert_table(matching: Mapping[str, Equation]) -> bool:
    """Some matched equation holds its unknown ``x`` as the argument of a strictly monotone
    table (``table(x, ...)``): a candidate for the table pass (module docstring, 9.)."""
    import sympy as sp

    from spacecraft_fdi.model.functions import Table, table_points

    return any(t.args[0] == sp.Symbol(x) and _monotone(table_points(t)[1]) != 0
               for x, e in matching.items() for t in e.residual.atoms(Table))


def _inverse_table(body: sp.Expr, var: sp.Symbol) -> sp.Expr | None:
    """``var`` from ``body = 0`` when ``var`` appears only as the argument of one strictly
    monotone lookup table (``G = table(T, [xs], [ys])``): ``T = table(G, [ys], [xs])`` (both
    lists reversed for a decreasing table), the exact inverse of the piecewise-linear table
    on its range. Outside the range the forward table is flat (its end values), so any ``T``
    beyond an end breakpoint gives the same ``G``: the inverse holds that end breakpoint,
    the one value of the flat stretch nearest the table. ``None`` when the form does not
    apply (the caller then refuses the inversion naming the equation, as before).

    Example:
        >>> import sympy as sp
        >>> from spacecraft_fdi.model.functions import make_table
        >>> T, G = sp.symbols("T G")
        >>> inv = _inverse_table(G - make_table(T, [0.0, 10.0], [5.0, 1.0]), T)
        >>> float(inv.subs(G, 3.0))
        5.0
    """
    from spacecraft_fdi.model.functions import Table, make_table, table_points
    from spacecraft_fdi.residuals import memo

    tables = [t for t in body.atoms(Table) if t.has(var)]
    if len(tables) != 1 or tables[0].args[0] != var:
        return None
    table = tables[0]
    xs, ys = table_points(table)
    direction = _monotone(ys)
    if direction == 0:
        return None                     # flat or non-monotone: no unique inverse
    inv_x, inv_y = (list(ys), list(xs)) if direction > 0 else \
        (list(reversed(ys)), list(reversed(xs)))
    g = memo.dummy(table)               # one per table: memoised solves hit
    flat = body.xreplace({table: g})
    if flat.has(var):
        return None
    sols = _solve(flat, g)
    if len(sols) != 1 or sols[0].has(g):
        return None
    return make_table(sols[0], inv_x, inv_y)


def _solve(body: sp.Expr, var: sp.Symbol) -> list[sp.Expr]:
    """The roots of ``body = 0`` in ``var`` (memoised per process: residuals/memo.py)."""
    from spacecraft_fdi.residuals import memo

    if _FAST.get():
        return _solve_linear_fast(body, var)
    return memo.solve_one(body, var, _solve_afresh)


def _solve_linear_fast(body: sp.Expr, var: sp.Symbol) -> list[sp.Expr]:
    """The fast form's solve: ``var = -c0/c1`` when ``body`` is ``c1*var + c0`` with ``c1``
    free of ``var`` (the coefficients by differentiation and substitution, unsimplified);
    else no root (the loop pass then keeps the equation for Newton).

    Example:
        >>> import sympy as sp
        >>> x, a, b = sp.symbols("x a b")
        >>> _solve_linear_fast(a*x - b, x)
        [b/a]
        >>> _solve_linear_fast(a/x - b, x)
        [a/b]
        >>> _solve_linear_fast(x**2 - b, x)
        []
    """
    import sympy as sp

    flat, back = _opaque(body)
    c1 = sp.diff(flat, var)
    if c1 != 0 and var not in c1.free_symbols:
        # coefficients as written are unsimplified: one that is zero at random points is
        # zero (x*(a+1)**2 - x*(a**2+2*a+1) does not determine x)
        if _numerically_zero(c1):
            return []
        root = -flat.xreplace({var: sp.Integer(0)}) / c1
    else:
        # linear in 1/var (a conductance, a constant-power load read for its voltage)
        u = sp.Dummy("u")
        inv = flat.xreplace({var: 1 / u})
        if var in inv.free_symbols:
            return []
        d1 = sp.diff(inv, u)
        if d1 == 0 or u in d1.free_symbols or _numerically_zero(d1):
            return []
        d0 = inv.xreplace({u: sp.Integer(0)})
        if d0 == 0 or _numerically_zero(d0):
            return []
        root = -d1 / d0
    if root.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        return []
    return [root.xreplace(back)]


_ZERO_POINTS = 4
"""Random points at which the fast form tests an unsimplified expression for zero."""


def finite_value(expr: sp.Expr, digits: int = 30) -> complex | None:
    """``expr`` (every symbol already given a number) evaluated to ``digits`` digits, as a
    finite complex; None where it is no number, not finite, or cannot be evaluated (a pole,
    a branch cut, a function without a numeric value): the one evaluation of the numeric
    checks at random points (:func:`_numerically_zero`, ``residuals/sensitivity.py``
    ``_surely_varies``).

    Example:
        >>> import sympy as sp
        >>> finite_value(sp.sqrt(sp.Integer(-4))), finite_value(1 / sp.Integer(0))
        (2j, None)
    """
    try:
        v = complex(expr.evalf(digits))
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    return v if math.isfinite(v.real) and math.isfinite(v.imag) else None


def _numerically_zero(expr: sp.Expr) -> bool:
    """``expr`` (der/integral atoms and symbols drawn independently, magnitude in [0.5, 2],
    either sign) is zero at every one of :data:`_ZERO_POINTS` random points: the fast form's
    test for an expression that cancels without being expanded. A non-zero rational or
    analytic expression vanishes at random points with probability zero; points where it is
    undefined are dropped, and with none left it is not known to be zero (False).

    Example:
        >>> import sympy as sp
        >>> a, x = sp.symbols("a x")
        >>> _numerically_zero((a + 1)**2 - a**2 - 2*a - 1), _numerically_zero(a*x - 1)
        (True, False)
        >>> _numerically_zero(abs(x) - x)
        False
    """
    import random

    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral

    rng = random.Random(str(expr))

    def draw() -> sp.Float:     # either sign: abs(x) - x is not zero
        return sp.Float(rng.choice((-1.0, 1.0)) * rng.uniform(0.5, 2.0))

    atoms = sorted(expr.atoms(der) | expr.atoms(integral), key=str)
    evaluated = 0
    for _ in range(_ZERO_POINTS):
        point: dict[sp.Expr, sp.Expr] = {a: draw() for a in atoms}
        flat = expr.xreplace(point)
        flat = flat.xreplace({s: draw() for s in flat.free_symbols})
        v = finite_value(flat)
        if v is None:
            continue
        evaluated += 1
        scale = max(1.0, max((abs(complex(t.evalf(30))) for t in sp.Add.make_args(flat)
                              if t.is_number), default=1.0))
        if abs(v) > 1e-12 * scale:
            return False
    return evaluated > 0


def _explicit_root(body: sp.Expr, var: sp.Symbol) -> sp.Expr | None:
    """The root of ``body = 0`` when ``var`` is one term ``c*var`` of the sum, ``c`` a non-zero
    number and no other term holding ``var`` (an equation written explicitly for its unknown,
    ``Q_r = k_rad*T_r**4``): ``-(the other terms)/c``, as they stand; else None.

    Why not ``sympy.solve``: its root is the same up to form, but it simplifies it, and on
    the thermal loop's radiator relation (the plate temperature through an inverted table,
    under ``min``/``max``) that one call took 20 s of CPU, 60 % of MSO18's derivation.
    Compared on every MSO of the three packaged models (both ``prefer_states``, 508
    derivations), this change alone: the same candidate and matching in each, 63 residuals
    in another (often shorter) form of the same expression, the whole set in 310 s of CPU
    instead of 535 s (with the observer's two changes, about 80 s: docs/residuals.md,
    "Three sympy calls that bought nothing").

    Example:
        >>> import sympy as sp
        >>> x, a, b = sp.symbols("x a b")
        >>> _explicit_root(2*x - a*b, x)
        a*b/2
        >>> _explicit_root(a*x - b, x) is None, _explicit_root(x + sp.sin(x), x) is None
        (True, True)
    """
    import sympy as sp

    terms = sp.Add.make_args(body)
    holding = [t for t in terms if t.has(var)]
    if len(holding) != 1:
        return None
    c, rest = holding[0].as_independent(var, as_Add=False)
    if rest != var or not c.is_number or c == 0 or not c.is_finite:
        return None
    return -sp.Add(*(t for t in terms if t is not holding[0])) / c


def _solve_afresh(body: sp.Expr, var: sp.Symbol) -> list[sp.Expr]:
    # Isolate der/integral atoms so sympy treats them as opaque symbols.
    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral

    root = _explicit_root(body, var)
    if root is not None:
        return [root]
    atoms = {a: sp.Dummy() for a in body.atoms(der) | body.atoms(integral)}
    back = {v: k for k, v in atoms.items()}
    if var in atoms:
        return []
    try:
        sols = sp.solve(body.xreplace(atoms), var, dict=False)
    except (NotImplementedError, ValueError):
        return []
    return [s.xreplace(back) for s in sols]


def _substitute(expr: sp.Expr, values: Mapping[str, sp.Expr],
                params: frozenset[str]) -> sp.Expr:
    """Replace computed unknowns and their derivatives (chain rule) in ``expr``."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der, time_derivative

    reps: dict[sp.Expr, sp.Expr] = {}
    for app in expr.atoms(der):
        name, k = derivative_order(app)
        if name in values:
            v = values[name]
            for _ in range(k):
                v = time_derivative(v, params)
            reps[app] = v
    out = expr.xreplace(reps)
    out = out.xreplace({sp.Symbol(n): v for n, v in values.items()})
    return out


def _clear_denominator(expr: sp.Expr, allowed: set[str]) -> tuple[sp.Expr, bool]:
    """The residual expanded, and whether a denominator depends on signals. Such a
    denominator is kept, not multiplied out (module docstring, 3.): the residual stays in
    its equation's unit. (Its zero set is the same; a numerator that cancels to 0 is 0.)
    Memoised per process (residuals/memo.py)."""
    from spacecraft_fdi.residuals import memo

    if _FAST.get():
        return expr, _signal_denominator(expr, allowed)
    return memo.pure("clear_denominator", _clear_denominator_afresh, expr, frozenset(allowed))


def _signal_denominator(expr: sp.Expr, allowed: set[str]) -> bool:
    """Some power with a negative exponent has a base holding a signal (the fast form's
    denominator test, without ``together``)."""
    import sympy as sp

    for p in expr.atoms(sp.Pow):
        if p.exp.is_number and p.exp.is_negative and \
                {str(v) for v in p.base.free_symbols} & allowed:
            return True
    return False


def _clear_denominator_afresh(expr: sp.Expr, allowed: frozenset[str]) -> tuple[sp.Expr, bool]:
    import sympy as sp

    from spacecraft_fdi.model.expr import der, integral

    atoms = {a: sp.Dummy() for a in expr.atoms(der) | expr.atoms(integral)}
    back = {v: k for k, v in atoms.items()}
    body = sp.together(expr.xreplace(atoms))
    num, den = sp.fraction(body)
    den_names = {str(s) for s in den.xreplace(back).free_symbols}
    if den_names & allowed:
        if sp.expand(num) == 0:
            return sp.Integer(0), True
        return sp.expand(expr), True
    return sp.expand(body.xreplace(back)), False


# -- the observer pass (issue 22 item 2: differential loops) --------------------------------
# Kept apart from the passes above (a merge with the derivation-speed work touches those):
# _observer_pass is called once, last, from _generate; _observer_candidate post-processes a
# candidate of the tearing pass in _best.
OBSERVER_GAIN = "observer__gain"
"""Symbol of the observer gain ``1/tau_o`` (1/s) in an observer residual's state rates; the
compiled bank substitutes it from ``FilterSpec.observer_time_s`` (``residuals/compile.py``)."""
OBSERVER_FLOOR = 1e-300
"""Added to the injection's denominator so that a tick at which the residual's gradient
vanishes exactly (at the very start) divides by no zero."""
OBSERVER_LEVENBERG = 0.25
"""Where ``|dr/dx|^2`` falls below this fraction of its running mean ``m`` (over ``tau_o``,
the observer's extra state :data:`OBSERVER_SCALE`) the injection's denominator is ``0.25 m``
instead of ``|dr/dx|^2`` (Levenberg): the state is then nearly unobservable from the
residual and the correction stays bounded by ``K |r| / sqrt(0.25 m)`` instead of amplifying
noise (a gradient crossing zero)."""
OBSERVER_SCALE = "observer_scale__state"
"""The running mean ``m`` of ``|dr/dx|^2``: ``m' = K (|dr/dx|^2 - m)``, from 0."""


@functools.lru_cache(maxsize=1)
def observer_functions() -> tuple[type, type]:
    """``(transient, observed)``: the markers of an observer residual's fault response.

    ``transient(e)``: a fault term the observer absorbs (a constant fault there is explained
    by another state value: seen as a transient of about ``tau_o``, class ``transient``,
    ``residuals/sensitivity.py``); ``observed(e)``: a term reaching the residual through a
    state's rate (sustained, through the observer's signal-dependent gain: class
    ``modulated``). Both are 0 at 0 (another fault zeroed leaves no term)."""
    import sympy as sp

    class transient(sp.Function):
        nargs = 1

        @classmethod
        def eval(cls, x: sp.Expr) -> sp.Expr | None:
            return sp.S.Zero if x.is_zero else None

    class observed(sp.Function):
        nargs = 1

        @classmethod
        def eval(cls, x: sp.Expr) -> sp.Expr | None:
            return sp.S.Zero if x.is_zero else None

    return transient, observed


def _observer_pass(arr: Arr,
                   structures: Sequence[tuple[int, int, int, Equation, dict[str, Equation]]],
                   xs: Sequence[str], known: set[str], faults: set[str],
                   params: frozenset[str], refused: list[str],
                   param_values: Mapping[str, float], measured: frozenset[str]
                   ) -> tuple[tuple[tuple[int, ...], Residual] | None, int]:
    """The last fallback (module docstring, 8.): the tearing candidates whose states the
    loop pass refused (a neutral or signal-dependent coupling: the skewed gyros' Euler
    equations through two gyro relations), with the states integrated as an observer."""
    return _best(arr, structures, xs, known, faults, params, blocks=True, refused=refused,
                 states=True, loops=True, param_values=param_values, measured=measured,
                 observer=True)


def _observer_candidate(rexpr: sp.Expr, sdefs: tuple[tuple[str, sp.Expr], ...],
                        ldefs: tuple[tuple[tuple[str, ...], tuple[sp.Expr, ...]], ...]
                        ) -> tuple[tuple[str, sp.Expr], ...] | None:
    """The observer form of a candidate's states, or None; its fault response is
    :func:`_observer_fault_expr`, computed for the winning candidate only (``_best``: the
    expansion it needs took 7 s of CPU per candidate on the skewed gyros' MSO126).

    Each state rate ``g_i`` becomes ``g_i - K * dr/dx_i * r / max(|dr/dx|^2, 0.25 m)`` with
    ``r`` the residual itself (faults zero, a function of the states and the filtered
    signals), ``K`` the gain symbol :data:`OBSERVER_GAIN` and ``m`` the running mean of
    ``|dr/dx|^2`` (one more state, :data:`OBSERVER_SCALE`; :data:`OBSERVER_LEVENBERG`): along
    the flow ``dr/dt = (open-loop rate of r) - K r`` wherever ``|dr/dx|^2 >= 0.25 m``, so an
    initial error of the states decays in ``r`` with the time constant ``1/K``
    (docs/residuals.md, "Observer residuals").
    Refused: candidates with algebraic loops (the gradient would need the loop's implicit
    derivative) and states the residual does not depend on."""
    import sympy as sp

    if ldefs or not sdefs:
        return None
    fast = _FAST.get()     # the fast form: nothing expanded, zero tested numerically
    syms = [sp.Symbol(n) for n, _g in sdefs]
    grads = [sp.diff(rexpr, s) if fast else sp.expand(sp.diff(rexpr, s)) for s in syms]
    if all(g == 0 or (fast and _numerically_zero(g)) for g in grads):
        return None
    g2 = sum((g * g for g in grads), sp.Integer(0))
    scale = sp.Symbol(OBSERVER_SCALE)
    # unevaluated: evaluating would only try to prove one argument the larger, which it
    # cannot (``scale`` is a free symbol in the second alone, without assumptions), and the
    # attempt (sympy's _find_localzeros on a sum of squared gradients) took 14 of the 50 s of
    # CPU of the probe's MSO47; the arguments are kept in the same canonical order
    norm = sp.Max(g2, sp.Float(OBSERVER_LEVENBERG) * scale, evaluate=False) \
        + sp.Float(OBSERVER_FLOOR)
    gain = sp.Symbol(OBSERVER_GAIN)
    return (*((n, g - gain * d * rexpr / norm) for (n, g), d in zip(sdefs, grads, strict=True)),
            (OBSERVER_SCALE, gain * (g2 - scale)))


def _observer_fault_expr(rexpr: sp.Expr, fexpr: sp.Expr, steps: Sequence[Step],
                         faults: set[str]) -> sp.Expr:
    """An observer candidate's fault response (:func:`_observer_candidate`): the open-loop
    one (a fault in a state's rate kept as its integral, :func:`_state_fault_paths`), its
    terms split: a term holding such an integral is ``observed(...)`` (the observer turns
    the ramp of a constant fault into a sustained offset), any other term ``transient(...)``
    (a step in ``r`` that the injection removes with ``1/K``)."""
    import sympy as sp

    from spacecraft_fdi.model.expr import integral

    transient, observed = observer_functions()
    open_loop = _state_fault_paths(fexpr, steps, faults) - rexpr
    if not _FAST.get():    # unexpanded, a term mixing both kinds is observed: never exonerates
        open_loop = sp.expand(open_loop)
    fset = {sp.Symbol(f) for f in faults}
    out = rexpr
    for term in sp.Add.make_args(open_loop):
        through_rate = any(a.free_symbols & fset for a in term.atoms(integral))
        out = out + (observed(term) if through_rate else transient(term))
    return out


def beyond_filter_why(r: Residual, order: int, limit: int) -> str:
    """Why a residual needing derivatives of ``order`` > ``limit`` is left out: a fast form
    took the first buildable candidate (the symbolic derivation ranks them and may find one
    within the filter, given time)."""
    why = (f"needs a derivative of order {order}, beyond the state-variable filter "
           f"(order <= {limit})")
    if r.derivation == "fast":
        why += (" in its fast form; a larger time budget (--time-budget) may derive a "
                "symbolic residual within the filter")
    return why


def order_of(r: Residual) -> int:
    """Highest derivative order a residual needs (its expression and its states' rates)."""
    return max(max_derivative_order(e) for e in (r.expr, *(g for _n, g in r.states)))


def _within_filter(best: tuple[tuple[int, ...], Residual], valid: int, passes: Any,
                   prefer_states: bool, arr: Arr,
                   structures: Sequence[tuple[int, int, int, Equation, dict[str, Equation]]],
                   xs: Sequence[str], known: set[str], faults: set[str],
                   params: frozenset[str], refused: list[str],
                   param_values: Mapping[str, float], measured: frozenset[str], limit: int
                   ) -> tuple[tuple[tuple[int, ...], Residual], int]:
    """The best candidate needs derivatives beyond the state-variable filter (so it can never
    run: the compiled bank refuses it, ``resolve_arrs`` leaves the MSO out) even with
    integrated states: the loop pass, then the observer pass, may give one within the filter
    (the probe's MSOs whose derivative form needs ``der^3``). Only such unusable residuals are
    replaced; otherwise ``best`` is returned unchanged."""
    alt, n_alt = passes(prefer_states, True)
    if alt is None or order_of(alt[1]) > limit:
        alt, n_alt = _observer_pass(arr, structures, xs, known, faults, params, refused,
                                    param_values, measured)
    if alt is not None and order_of(alt[1]) <= limit:
        return alt, n_alt
    return best, valid
