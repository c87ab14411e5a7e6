# SPDX-License-Identifier: Apache-2.0
"""Compile a model file into a simulable system: ``dx/dt = F(x, u, f)``, ``y = H(x, u, f)``.

The model-driven simulator integrates any model of this class (``docs/simulator.md``, section
"Model-driven simulator"), and refuses every other with one :class:`~spacecraft_fdi.errors.
ModelError` naming the file and the equation:

* every equation is **dynamic** or **algebraic**. It is dynamic when ``der(lhs)`` appears in it;
  then, after each ``der(z)`` of an *algebraic* variable ``z`` has been replaced by the time
  derivative of ``z``'s definition (chain rule; again and again, down to derivatives of
  states), it must be linear in ``der(lhs)`` (``a*der(lhs) + b = 0``, ``a`` not containing
  ``der(lhs)``, not identically 0), and the only other derivatives left must be of states.
  Otherwise it is algebraic and must be linear in ``lhs`` (``a*lhs + b = 0``, same rule):
  ``y = sqrt(x)`` is fine for ``lhs: y``, ``x**2 = y`` is not for ``lhs: x``;
* each signal is the ``lhs`` of at most one equation, an input of none (inputs come from the
  scenario's profiles), and every unknown or measured signal of an equation is the ``lhs`` of
  one (no signal is left undetermined);
* no derivative of an input or a fault is needed (``der(u)``, or ``der(y)`` with
  ``y = x + f``), and no second derivative (``der(der(x))``, or ``der(a)`` with ``a = der(v)``):
  write second-order dynamics as two first-order equations;
* the state derivatives form no cycle with each other or the algebraic variables (an implicit
  pair ``der(x) = der(y) + u``, ``der(y) = -der(x)`` is refused). Algebraic variables may form
  **algebraic loops** (strongly connected definitions, ``y = z + 1``, ``z = 2*y``): their
  variables stay symbols (:attr:`CompiledModel.loop_variables`) and :class:`LoopSolver`
  solves them by damped Newton at every evaluation, warm-started from the last solution.

States are the ``lhs`` of the dynamic equations, in equation order; a measured signal can be a
state (a wheel tachometer when the dynamics integrate the wheel speed). Inputs are the model's
inputs, faults its fault symbols, parameters its constants (substituted as numbers). The
right-hand side ``F`` and the outputs ``H`` (every measured and unknown signal) are compiled
with ``sympy.lambdify`` to one numpy function each, with common subexpressions eliminated;
they take the values as flat positional arguments (states, inputs, faults) and accept scalars
(one instant, inside the integrator) or arrays (every sample at once). The expressions are
checked against a closed set of sympy classes first (:data:`SIM_FUNCTIONS`: arithmetic, the
model language's functions and the derivatives of its non-smooth ones); each non-smooth class
is printed as a call of one fixed numpy function of :data:`SIM_NAMESPACE` (``Abs`` ->
``numpy.abs``, ``sign`` -> ``numpy.sign``, ``Min``/``Max`` -> ``numpy.minimum``/``maximum``
folded, ``Heaviside`` -> ``numpy.heaviside``, ``Table``/``TableSlope`` ->
:func:`~spacecraft_fdi.model.functions.table_numpy`/``slope_numpy``). The code is generated
from the sympy trees built in this process, never from text read from disk.

A fault symbol that appears *additively* in exactly one equation, the definition of a measured
signal ``y = h(x, u) + c*f`` (``c`` a nonzero number, ``h`` free of ``f``), also gets its
fault-free ``h`` compiled: that is what a ``scale`` fault multiplies
(:data:`CompiledModel.scale_bases`).

Example (the tank of ``docs/model-format.md``, with a linear outflow):
    >>> from spacecraft_fdi.model import model_from_dict
    >>> tank = model_from_dict({"name": "tank", "parameters": {"A": 2.0, "k": 0.3},
    ...     "signals": {"unknown": ["h", "q_out"], "measured": ["y_h"], "inputs": ["u"]},
    ...     "faults": ["f_h", "f_leak"],
    ...     "equations": [{"id": "E1", "lhs": "y_h", "expr": "y_h = h + f_h"},
    ...                   {"id": "E3", "lhs": "q_out", "expr": "q_out = k*h"},
    ...                   {"id": "E4", "lhs": "h", "expr": "A*der(h) = u - q_out - f_leak"}]})
    >>> system = compile_model(tank)
    >>> system.states, system.algebraic, system.derivatives["h"]
    (('h',), ('y_h', 'q_out'), -0.5*f_leak - 0.15*h + 0.5*u)
    >>> dict(system.scale_bases)
    {'f_h': ('y_h', h, 1.0)}
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
import numpy.typing as npt
import sympy as sp  # untyped: mypy.ini's override makes it Any

from spacecraft_fdi.errors import ModelError
from spacecraft_fdi.model.expr import der, real_diff, time_derivative
from spacecraft_fdi.model.functions import Table, TableSlope, slope_numpy, table_numpy
from spacecraft_fdi.model.model import Equation, Model

FloatArray = npt.NDArray[np.float64]
"""A float64 numpy array."""

VectorFunction = Callable[..., FloatArray]
"""A compiled function: flat positional values (states, inputs, faults) -> stacked results."""


@dataclass(frozen=True)
class CompiledModel:
    """A model compiled for simulation (module docstring for the supported class).

    Attributes:
        name: Model name.
        source: Model file (for messages).
        level: The level the model was restricted to.
        states: State variables (``lhs`` of the dynamic equations), in equation order.
        algebraic: Algebraic variables (``lhs`` of the algebraic equations), in evaluation
            (topological) order.
        inputs: Input signals (given by profiles), in model order.
        faults: Fault symbols (0 unless a scenario injects them), in model order.
        measured: Measured signals, in model order.
        unknown: Unknown signals, in model order.
        derivatives: State -> its derivative as a sympy expression of states, inputs, faults
            (parameters substituted).
        outputs_expr: Output (every measured and unknown signal, :attr:`outputs`) -> sympy
            expression of states, inputs, faults.
        scale_bases: Fault -> ``(measured signal, h, c)`` where the fault is additive in the
            signal's definition ``y = h + c*f`` (``h`` fault-free, sympy; ``c`` a float).
        equation_of: Signal -> id of the equation that defines it.
    """

    name: str
    source: str
    level: str
    states: tuple[str, ...]
    algebraic: tuple[str, ...]
    inputs: tuple[str, ...]
    faults: tuple[str, ...]
    measured: tuple[str, ...]
    unknown: tuple[str, ...]
    derivatives: Mapping[str, sp.Expr] = field(repr=False)
    outputs_expr: Mapping[str, sp.Expr] = field(repr=False)
    scale_bases: Mapping[str, tuple[str, sp.Expr, float]] = field(repr=False)
    equation_of: Mapping[str, str] = field(repr=False)
    _rhs: VectorFunction = field(repr=False, compare=False)
    _out: VectorFunction = field(repr=False, compare=False)
    _scale: VectorFunction = field(repr=False, compare=False)
    loop: LoopSolver | None = field(default=None, repr=False, compare=False)
    """The algebraic loops' Newton solver (``None``: the model has none)."""

    @property
    def loop_variables(self) -> tuple[str, ...]:
        """Algebraic variables solved by Newton (in loops), in solver order."""
        return self.loop.names if self.loop is not None else ()

    def _args(self, x: Any, u: Any, f: Any, n: int) -> list[Any]:
        args = [*x, *u, *f]
        if self.loop is not None:
            args.extend(self.loop.solve(args, n))
        return args

    @property
    def outputs(self) -> tuple[str, ...]:
        """Signals :meth:`outputs_of` returns, in order: measured, then unknown."""
        return (*self.measured, *self.unknown)

    @property
    def scale_faults(self) -> tuple[str, ...]:
        """Faults that a ``scale`` fault can act on (order of :meth:`scale_base_of`)."""
        return tuple(self.scale_bases)

    def rhs(self, x: FloatArray, u: FloatArray, f: FloatArray) -> FloatArray:
        """``dx/dt`` at one instant: states ``x`` [n_states], inputs ``u``, faults ``f``."""
        if not self.states:
            return np.zeros(0)
        if self.loop is not None:
            args = [float(v) for v in (*x, *u, *f)]
            args.extend(self.loop.solve_one(args))
            return np.asarray(self._rhs(*args), dtype=np.float64)
        return np.asarray(self._rhs(*x, *u, *f), dtype=np.float64)

    def outputs_of(self, x: FloatArray, u: FloatArray, f: FloatArray) -> FloatArray:
        """Every output (:attr:`outputs`) for ``N`` instants at once: ``x`` [n_states, N], ``u``
        [n_inputs, N], ``f`` [n_faults, N] -> [n_outputs, N]."""
        n = _width(x, u, f)
        if self.loop is not None:
            xs, us, fs = (_columns(a, n) for a in (x, u, f))
            return _stack(self._out(*self._args(xs, us, fs, n)), len(self.outputs), n)
        return _stack(self._out(*x, *u, *f), len(self.outputs), n)

    def scale_base_of(self, x: FloatArray, u: FloatArray, f: FloatArray) -> FloatArray:
        """``h / c`` of every :attr:`scale_faults` entry (the value a scale fault of magnitude 1
        injects), for ``N`` instants (shapes as :meth:`outputs_of`) or one (1-D arrays)."""
        n = _width(x, u, f)
        if self.loop is not None:
            one = np.ndim(x) == 1 and np.ndim(u) == 1
            xs, us, fs = (_columns(a, n) for a in (x, u, f))
            out = _stack(self._scale(*self._args(xs, us, fs, n)), len(self.scale_bases), n)
            return out[:, 0] if one else out
        out = _stack(self._scale(*x, *u, *f), len(self.scale_bases), n)
        return out[:, 0] if np.ndim(x) == 1 and np.ndim(u) == 1 else out


def _columns(a: Any, n: int) -> FloatArray:
    """``a`` as a [len(a), n] array (one instant's values repeated, or already N wide)."""
    arr = np.asarray(a, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((len(arr), n))
    return np.broadcast_to(arr.reshape(len(arr), -1), (len(arr), n))


def _width(*arrays: FloatArray) -> int:
    for a in arrays:
        if np.ndim(a) == 2:
            return int(np.shape(a)[1])
    return 1


def _stack(values: Sequence[Any] | FloatArray, rows: int, n: int) -> FloatArray:
    out = np.empty((rows, n))
    for i, v in enumerate(values):
        out[i] = v
    return out


def compile_model(model: Model) -> CompiledModel:
    """Compile ``model`` (already restricted to a level) for simulation.

    Raises:
        ModelError: the model is outside the supported class (module docstring); the message
            names the file and the equation.
    """
    src = model.source

    def fail(eq: Equation | None, msg: str) -> ModelError:
        where = f"equation {eq.id}: " if eq is not None else ""
        return ModelError(f"{src}: {where}{msg} (model-driven simulator, docs/simulator.md)")

    by_lhs: dict[str, Equation] = {}
    dynamic: list[Equation] = []
    algebraic: list[Equation] = []
    for eq in model.equations:
        if eq.lhs in by_lhs:
            raise fail(eq, f"'{eq.lhs}' is already the lhs of equation {by_lhs[eq.lhs].id}; "
                       "each signal needs exactly one defining equation")
        if eq.lhs in model.inputs:
            raise fail(eq, f"its lhs '{eq.lhs}' is an input; inputs come from the scenario's "
                       "profiles (simulate a level without this equation)")
        by_lhs[eq.lhs] = eq
        for app in eq.residual.atoms(der):
            if isinstance(app.args[0], der):
                raise fail(eq, f"second derivative {app} is not supported; write it as two "
                           "first-order equations")
        (dynamic if eq.lhs in eq.derivatives else algebraic).append(eq)
    states = tuple(e.lhs for e in dynamic)
    for eq in model.equations:
        for name in sorted(eq.signals):
            if name not in by_lhs and name not in model.inputs:
                raise fail(eq, f"signal '{name}' is the lhs of no equation at level "
                           f"'{model.level}', so it is undetermined")

    sym = {n: sp.Symbol(n) for n in (*model.signals, *model.faults, *model.parameters)}
    dsym = {s: sp.Symbol(f"der({s})") for s in states}   # names print as the model writes them

    # Algebraic definitions: z = expression (may hold der() and other algebraic variables).
    definition: dict[str, sp.Expr] = {}
    for eq in algebraic:
        z = sym[eq.lhs]
        definition[eq.lhs] = _solve_linear(eq.residual, z, _bind(fail, eq), what=f"'{eq.lhs}'")

    raw = dict(definition)
    constants = frozenset(model.parameters)
    memo: dict[str, sp.Expr] = {}

    def rate(name: str, eq: Equation, chain: tuple[str, ...] = ()) -> sp.Expr:
        """d/dt of signal ``name`` as an expression of state-derivative symbols and signals."""
        if name in dsym:
            return dsym[name]
        if name in model.inputs:
            via = f" (through {' -> '.join(chain)})" if chain else ""
            raise fail(eq, f"needs der({name}) of input '{name}'{via}; input profiles are not "
                       "differentiated")
        if name in model.faults:
            via = f" (through {' -> '.join(chain)})" if chain else ""
            raise fail(eq, f"needs der({name}) of fault '{name}'{via}; fault shapes are not "
                       "differentiated")
        if name in memo:
            return memo[name]
        if name in chain:
            raise fail(eq, f"algebraic loop through {' -> '.join((*chain, name))}")
        body = raw[name]
        if body.atoms(der):
            raise fail(eq, f"needs der({name}), and '{name}' = {body} (equation "
                       f"{by_lhs[name].id}) holds a derivative: that is a second derivative")
        out = _replace_ders(time_derivative(body, constants), eq,
                            lambda n, e: rate(n, e, (*chain, name)))
        memo[name] = out
        return out

    for name in list(definition):
        definition[name] = _replace_ders(definition[name], by_lhs[name], rate)

    # Dynamic equations: solve for der(lhs) after the chain rule.
    deriv: dict[str, sp.Expr] = {}
    for eq in dynamic:
        body = _replace_ders(eq.residual, eq, rate)
        d = dsym[eq.lhs]
        deriv[eq.lhs] = _solve_linear(body, d, _bind(fail, eq), what=f"der({eq.lhs})")

    # One topological order over algebraic variables and state derivatives.
    nodes: dict[sp.Symbol, sp.Expr] = {sym[z]: e for z, e in definition.items()}
    nodes.update({dsym[s]: e for s, e in deriv.items()})
    label = {sym[z]: z for z in definition} | {dsym[s]: f"der({s})" for s in deriv}
    eq_of_node = {sym[z]: by_lhs[z] for z in definition} | {dsym[s]: by_lhs[s] for s in deriv}
    # Algebraic loops: strongly connected sets of algebraic definitions, solved together by
    # Newton at every evaluation (their variables stay symbols, the "loop variables").
    loops = [c for c in _components(nodes) if len(c) > 1]
    for comp in loops:
        if any(n in dsym.values() for n in comp):
            first = min(comp, key=lambda n: label[n])
            text = " -> ".join(f"{label[n]} ({eq_of_node[n].id})"
                               for n in sorted(comp, key=lambda n: label[n]))
            raise fail(eq_of_node[first], f"implicit loop between definitions: {text}; the "
                       "simulator solves algebraic loops (Newton), not loops through state "
                       "derivatives")
    loop_nodes = [n for comp in loops for n in sorted(comp, key=str)]
    acyclic = {n: e for n, e in nodes.items() if n not in set(loop_nodes)}
    order = _topological(acyclic, label, eq_of_node, fail)
    resolved: dict[sp.Symbol, sp.Expr] = {}
    params = {sym[p]: sp.Float(v) for p, v in model.parameters.items()}
    for node in order:
        resolved[node] = acyclic[node].xreplace(resolved).xreplace(params)
    loop_defs = [nodes[n].xreplace(resolved).xreplace(params) for n in loop_nodes]

    alg_order = tuple(label[n] for n in (*order, *loop_nodes) if n not in dsym.values())
    derivatives = {s: resolved[dsym[s]] for s in states}
    outputs = (*model.measured, *model.unknown)
    outputs_expr = {n: (sym[n] if n in states else resolved.get(sym[n], sym[n]))
                    for n in outputs}

    scale: dict[str, tuple[str, sp.Expr, float]] = {}
    zero_faults = {sym[f]: sp.Integer(0) for f in model.faults}
    for fault in model.faults:
        eqs = model.fault_equations(fault)
        if len(eqs) != 1:
            continue
        eq = model.equation(eqs[0])
        if eq.lhs not in model.measured or eq.lhs in states:
            continue
        expr = outputs_expr[eq.lhs]
        coeff = real_diff(expr, sym[fault])
        if coeff.free_symbols or coeff == 0:
            continue
        scale[fault] = (eq.lhs, sp.expand(expr.xreplace(zero_faults)), float(coeff))

    for n, e in (*derivatives.items(), *outputs_expr.items()):
        _check_closed(e, _bind(fail, by_lhs[n]))
    for n, e in zip(loop_nodes, loop_defs):
        _check_closed(e, _bind(fail, eq_of_node[n]))
    args = [sym[n] for n in (*states, *model.inputs, *model.faults)]
    solver = None
    if loop_nodes:
        names = tuple(label[n] for n in loop_nodes)
        eqs = tuple(eq_of_node[n].id for n in loop_nodes)
        g = [z - d for z, d in zip(loop_nodes, loop_defs)]
        jac = [real_diff(gi, z) for gi in g for z in loop_nodes]
        solver = LoopSolver(names, eqs, _lambdify([*args, *loop_nodes], g),
                            _lambdify([*args, *loop_nodes], jac))
        args = [*args, *loop_nodes]
    return CompiledModel(
        name=model.name, source=src, level=model.level, states=states, algebraic=alg_order,
        inputs=model.inputs, faults=model.faults, measured=model.measured,
        unknown=model.unknown,
        derivatives=MappingProxyType(derivatives),
        outputs_expr=MappingProxyType(outputs_expr),
        scale_bases=MappingProxyType(scale),
        equation_of=MappingProxyType({n: e.id for n, e in by_lhs.items()}),
        _rhs=_lambdify(args, [derivatives[s] for s in states]),
        _out=_lambdify(args, [outputs_expr[n] for n in outputs]),
        _scale=_lambdify(args, [h / c for _y, h, c in scale.values()]),
        loop=solver,
    )


def _components(nodes: Mapping[sp.Symbol, sp.Expr]) -> list[set[sp.Symbol]]:
    """Strongly connected components of the dependency graph ``node -> symbols of its
    expression that are nodes`` (Tarjan, iterative)."""
    deps = {n: sorted((s for s in e.free_symbols if s in nodes), key=str)
            for n, e in nodes.items()}
    index: dict[sp.Symbol, int] = {}
    low: dict[sp.Symbol, int] = {}
    on: set[sp.Symbol] = set()
    stack: list[sp.Symbol] = []
    out: list[set[sp.Symbol]] = []
    counter = 0
    for root in sorted(nodes, key=str):
        if root in index:
            continue
        work: list[tuple[sp.Symbol, int]] = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on.add(v)
            recurse = False
            for j in range(i, len(deps[v])):
                w = deps[v][j]
                if w not in index:
                    work.append((v, j + 1))
                    work.append((w, 0))
                    recurse = True
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            if recurse:
                continue
            if low[v] == index[v]:
                comp: set[sp.Symbol] = set()
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.add(w)
                    if w == v:
                        break
                out.append(comp)
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
    return out


LOOP_MAX_ITERATIONS = 50
"""Newton iterations per evaluation of an algebraic loop before it counts as failed."""

LOOP_TOLERANCE = 1e-12
"""Newton stops when every loop residual is below this times ``1 + |z|``."""


class LoopSolver:
    """The algebraic loops of a compiled model, solved by damped Newton at every evaluation.

    The loop variables ``z`` satisfy ``G(z) = z - def(z; x, u, f) = 0`` (each loop variable's
    own definition, every other variable substituted); the Jacobian ``I - d def/dz`` is
    differentiated symbolically (a non-smooth function by its derivative almost everywhere,
    ``model.expr.real_diff``) and compiled like the rest. Warm start from the last solution
    (the previous evaluation, so the integrator's stages start next to their answer); the
    first guess is :attr:`guess` (``1.0`` for every variable unless set). A step that does not
    reduce ``max|G|`` is halved, up to 30 times; no convergence within
    :data:`LOOP_MAX_ITERATIONS` raises :class:`~spacecraft_fdi.errors.ScenarioError` naming the
    loop's equations and variables (the simulator adds the time).
    """

    def __init__(self, names: tuple[str, ...], equations: tuple[str, ...],
                 g: VectorFunction, jac: VectorFunction) -> None:
        self.names = names
        self.equations = equations
        self._g = g
        self._jac = jac
        self.guess = np.ones(len(names))
        self.last: FloatArray | None = None
        self.iterations = 0

    def set_guess(self, values: Mapping[str, float]) -> None:
        """First guesses by loop-variable name (a scenario's ``initial`` entries)."""
        for k, name in enumerate(self.names):
            if name in values:
                self.guess[k] = float(values[name])
        self.last = None

    def _residual(self, args: Sequence[Any], z: FloatArray, n: int) -> FloatArray:
        return _stack(self._g(*args, *z), len(self.names), n)

    def solve_one(self, args: Sequence[float]) -> list[float]:
        """The loop variables at one instant (plain floats: the integrator's fast path; the
        same damped Newton as :meth:`solve`, which it falls back to when it stalls)."""
        z = list(self.last if self.last is not None else self.guess)
        g = [float(v) for v in self._g(*args, *z)]
        m = len(z)
        with np.errstate(all="ignore"):
            for it in range(LOOP_MAX_ITERATIONS):
                if all(abs(gi) <= LOOP_TOLERANCE * (1.0 + abs(zi)) for gi, zi in zip(g, z)):
                    self.iterations += it
                    self.last = np.array(z)
                    return z
                jac = np.array([float(v) for v in self._jac(*args, *z)]).reshape(m, m)
                try:
                    step = np.linalg.solve(jac, np.array(g))
                except np.linalg.LinAlgError:
                    break
                norm = max(abs(gi) for gi in g)
                lam = 1.0
                for _ in range(30):
                    trial = [zi - lam * si for zi, si in zip(z, step.tolist())]
                    gt = [float(v) for v in self._g(*args, *trial)]
                    if max(abs(v) for v in gt) < norm:
                        break
                    lam /= 2.0
                z, g = trial, gt
                if not all(math.isfinite(v) for v in (*z, *g)):
                    break
        self.last = None     # the vectorised solver names the failure
        return [float(v[0]) for v in self.solve([np.array([a]) for a in args], 1)]

    def solve(self, args: Sequence[Any], n: int) -> FloatArray:
        """Loop variables [m, n] for ``n`` instants (the compiled functions' flat ``args``)."""
        from spacecraft_fdi.errors import ScenarioError

        m = len(self.names)
        start = self.last if self.last is not None else self.guess
        z = np.repeat(start.reshape(m, 1), n, axis=1)
        with np.errstate(all="ignore"):
            g = self._residual(args, z, n)
            for it in range(LOOP_MAX_ITERATIONS + 1):
                err = np.abs(g) / (1.0 + np.abs(z))
                if np.all(np.isfinite(err)) and float(err.max(initial=0.0)) <= LOOP_TOLERANCE:
                    self.iterations += it
                    self.last = z[:, -1].copy()
                    return z
                if it == LOOP_MAX_ITERATIONS:
                    break
                jac = _stack(self._jac(*args, *z), m * m, n).T.reshape(n, m, m)
                try:
                    step = np.linalg.solve(jac, g.T[:, :, None])[:, :, 0].T
                except np.linalg.LinAlgError:   # a singular instant: least squares there
                    step = np.einsum("nij,nj->in", np.linalg.pinv(jac), g.T)
                norm = np.abs(g).max(axis=0)
                lam = np.ones(n)
                for _ in range(30):
                    trial = z - lam * step
                    gt = self._residual(args, trial, n)
                    worse = ~(np.abs(gt).max(axis=0) < norm) & (norm > 0)
                    if not worse.any():
                        break
                    lam = np.where(worse, lam / 2.0, lam)
                z, g = trial, gt
        bad = int(np.nanargmax(np.where(np.isfinite(err), err, np.inf).max(axis=0)))
        raise ScenarioError(
            f"algebraic loop {' '.join(self.equations)} ({', '.join(self.names)}): Newton did "
            f"not converge in {LOOP_MAX_ITERATIONS} iterations (residual "
            f"{float(np.abs(g[:, bad]).max()):.3g} at z = "
            f"{', '.join(f'{v:.6g}' for v in z[:, bad])})")


def _bind(fail: Callable[[Equation | None, str], ModelError],
          eq: Equation) -> Callable[[str], ModelError]:
    def bound(msg: str) -> ModelError:
        return fail(eq, msg)
    return bound


def _np_min(*args: Any) -> Any:
    return functools.reduce(np.minimum, args)


def _np_max(*args: Any) -> Any:
    return functools.reduce(np.maximum, args)


def _np_heaviside(x: Any, h0: Any = 0.5) -> Any:
    return np.heaviside(x, h0)


SIM_NAMESPACE: dict[str, Callable[..., Any]] = {
    "sim_abs": np.abs, "sim_sign": np.sign, "sim_min": _np_min, "sim_max": _np_max,
    "sim_heaviside": _np_heaviside, "sim_table": table_numpy, "sim_table_slope": slope_numpy,
}
"""The numpy function each non-smooth class is printed as (module docstring)."""

_PRINTED_AS = {sp.Abs: "sim_abs", sp.sign: "sim_sign", sp.Min: "sim_min", sp.Max: "sim_max",
               sp.Heaviside: "sim_heaviside", Table: "sim_table",
               TableSlope: "sim_table_slope"}

SIM_FUNCTIONS: tuple[type, ...] = (
    sp.Add, sp.Mul, sp.Pow, sp.Symbol, sp.Number, sp.NumberSymbol, sp.sin, sp.cos, sp.tan,
    sp.asin, sp.acos, sp.atan, sp.atan2, sp.sinh, sp.cosh, sp.tanh, sp.exp, sp.log,
    *_PRINTED_AS)
"""The sympy classes the simulator compiles (a table's ``Tuple`` lists besides)."""


def _printer() -> Any:
    from sympy.printing.numpy import NumPyPrinter

    class SimPrinter(NumPyPrinter):  # type: ignore[misc]
        def _print_Function(self, expr: Any) -> str:
            name = _PRINTED_AS.get(type(expr))
            if name is None:
                return super()._print_Function(expr)  # type: ignore[no-any-return]
            return f"{name}({', '.join(self._print(a) for a in expr.args)})"

        def _print_TableData(self, expr: Any) -> str:
            return expr._literal()  # type: ignore[no-any-return]

        _print_Abs = _print_sign = _print_Heaviside = _print_Function

        def _print_Min(self, expr: Any) -> str:
            return self._print_Function(expr)

        _print_Max = _print_Min

    return SimPrinter({"fully_qualified_modules": False, "inline": True,
                       "allow_unknown_functions": False, "user_functions": {}})


def _check_closed(expr: sp.Expr, fail: Callable[[str], ModelError]) -> None:
    """Refuse a class outside :data:`SIM_FUNCTIONS` (a table's lists of numbers allowed)."""
    stack: list[Any] = [expr]
    while stack:
        node: Any = stack.pop()
        if isinstance(node, (Table, TableSlope)):
            stack.append(node.args[0])
            continue
        if not issubclass(type(node), SIM_FUNCTIONS):
            raise fail(f"{type(node).__name__} ({node}) is not a function the simulator "
                       "evaluates")
        stack.extend(node.args)


def _lambdify(args: list[sp.Symbol], exprs: list[sp.Expr]) -> VectorFunction:
    fn: VectorFunction = sp.lambdify(args, exprs, modules=[SIM_NAMESPACE, "numpy"],
                                     printer=_printer(), cse=True)
    return fn


def _solve_linear(body: sp.Expr, target: sp.Symbol, fail: Callable[[str], ModelError], *,
                  what: str) -> sp.Expr:
    """Solve ``body = 0`` for ``target``, which it must contain linearly."""
    a = real_diff(body, target)
    if a.has(target):
        raise fail(f"is not linear in {what} ({body} = 0); the simulator solves each equation "
                   f"for its lhs explicitly")
    if a == 0:
        raise fail(f"cannot be solved for {what}: it cancels out of {body} = 0")
    b = body.xreplace({target: sp.Integer(0)})
    return -b / a


def _replace_ders(expr: sp.Expr, eq: Equation,
                  rate: Callable[[str, Equation], sp.Expr]) -> sp.Expr:
    """Replace every ``der(name)`` of ``expr`` by ``rate(name, eq)``."""
    apps = expr.atoms(der)
    if not apps:
        return expr
    return expr.xreplace({app: rate(str(app.args[0]), eq) for app in apps})


def _topological(nodes: Mapping[sp.Symbol, sp.Expr], label: Mapping[sp.Symbol, str],
                 eq_of: Mapping[sp.Symbol, Equation],
                 fail: Callable[[Equation | None, str], ModelError]) -> list[sp.Symbol]:
    """Depth-first topological order of ``nodes`` by the node symbols each expression holds."""
    order: list[sp.Symbol] = []
    state: dict[sp.Symbol, int] = {}  # 1 = on the path, 2 = done
    for root in nodes:
        if state.get(root) == 2:
            continue
        stack: list[tuple[sp.Symbol, list[sp.Symbol]]] = [
            (root, sorted((s for s in nodes[root].free_symbols if s in nodes), key=str))]
        state[root] = 1
        path = [root]
        while stack:
            node, todo = stack[-1]
            if not todo:
                stack.pop()
                path.pop()
                state[node] = 2
                order.append(node)
                continue
            nxt = todo.pop()
            if state.get(nxt) == 2:
                continue
            if state.get(nxt) == 1:
                cycle = [*path[path.index(nxt):], nxt]
                text = " -> ".join(f"{label[n]} ({eq_of[n].id})" for n in cycle)
                kind = "algebraic loop" if all(not label[n].startswith("der(") for n in cycle) \
                    else "implicit loop between definitions"
                raise fail(eq_of[nxt], f"{kind}: {text}; the simulator needs explicit "
                           "definitions in a topological order")
            state[nxt] = 1
            path.append(nxt)
            stack.append((nxt, sorted((s for s in nodes[nxt].free_symbols if s in nodes),
                                      key=str)))
    return order
