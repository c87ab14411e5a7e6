# SPDX-License-Identifier: Apache-2.0
"""Residual evaluators as data: programs of expression trees in a closed grammar.

A compiled residual bank (``residuals/compile.py``) runs a few numeric functions: the
residuals, their nonlinear-term bounds and the integrands of the leaky integrators, each once
for scalars (``math``, the streaming tick) and once for arrays (``numpy``, the batch path).
Each is a :class:`Block` of plain data (lists, strings, floats): the inputs by name, the
common subexpressions (``let``) and the outputs (``out``), every one an expression tree. The
residual cache (``residuals/cache.py``) stores the blocks as JSON, never code; at load
:func:`build` validates a block against the grammar below and builds the function from it.
A fresh compile goes through the very same :func:`build` with the block it has just made from
the sympy expressions (:func:`from_sympy`), so the cached and the fresh evaluator are the same
function of the same tree, and give the same bits.

The grammar (a node is a JSON list, its first item the operator):

* ``["c", v]``: a finite float literal (written by ``repr``, read back exactly); integers
  of the printed code become floats (exact up to 2^53: the same IEEE operations);
* ``["x", i]``: input ``i`` (a filter state ``NAME__dK``, the K-th derivative of signal NAME
  from its state-variable filter, or a leaky integral ``I__k``); ``["t", k]``: the common
  subexpression ``k`` (only earlier ones inside ``let``);
* ``["+", a, b]``, ``["-", a, b]``, ``["*", a, b]``, ``["/", a, b]``, ``["**", a, b]``,
  ``["neg", a]``, ``["pos", a]``: Python's float arithmetic;
* a function of :data:`FUNCTIONS`: ``sin cos tan asin acos atan sinh cosh tanh exp log sqrt
  abs sign`` of one argument, ``atan2`` of two, ``min``/``max`` of two or more (folded left:
  ``min(min(a, b), c)``), ``["heaviside", a, ["c", h0]]`` (the value ``h0`` at 0, sympy's
  default 1/2), ``["table", a, [xs...], [ys...]]`` and ``["table_slope", a, [xs...],
  [ys...]]`` (the model language's lookup tables, ``model/functions.py``).

Each operator maps through a fixed table to one function per mode (:data:`FUNCTIONS`:
``math.sin`` / ``numpy.sin``; ``sign`` -> a scalar twin / ``numpy.sign``; ``min`` -> a
NaN-propagating scalar twin / ``numpy.minimum``; ``heaviside`` -> a scalar twin /
``numpy.heaviside``; ``table`` -> ``table_value`` / ``table_numpy``). Anything else (another
operator, a name, a wrong arity, a non-finite literal, a table that is not one, a tree deeper
than :data:`MAX_DEPTH` or larger than :data:`MAX_NODES`) is a :class:`ProgramError`; the
residual cache counts such an entry as corrupt and rebuilds it. :func:`build` makes a Python
syntax tree from the validated tree (the identifiers are its own: ``a3``, ``t0``, ``F_sin``;
no string of the data ever becomes code) and compiles it in a namespace holding only the
table's functions: no builtins, no defaults, nothing run at definition time.

How the trees are made (:func:`from_sympy`): ``sympy.lambdify`` prints the expressions
(with common subexpressions) exactly as the evaluators did before there was a grammar, with
printers extended for ``sign``, ``Min``, ``Max``, ``Heaviside``, ``Table`` and
``TableSlope``; the printed code is parsed in-process and translated node by node into the
grammar (anything outside it is a :class:`ProgramError` naming the construct). The same
operations in the same order on the same functions: the numbers are those lambdify's own
function gives, bit for bit (test_residuals_cache.py).

Growing it: a bank's stored form is a list of named blocks (``kind: "expr"``, a pure
function of its inputs). Integrated states are the kind ``"ode"`` (:class:`OdeSpec`): one
state, its rate tree over the inputs (the state among them) and optionally its initial-value
tree, an integration rule by name from the fixed list :data:`RULES` (with its coefficient as
a float), validated the same way; :func:`build_ode` builds the two functions, the bank
(``residuals/compile.py``) runs the rule. Algebraic loops can come as a further kind without
changing the grammar of expressions: the kind ``"newton"`` (:class:`NewtonSpec`, issue 22
item 2): the unknowns of one strongly connected block of a residual's matching, given as the
indices of their inputs, the block's equation trees ``F(y) = 0`` followed by their Jacobian
trees ``dF_i/dy_j`` (row-major), an iteration bound (an int) and a step tolerance (a float);
:func:`build_newton` builds the function returning ``F`` and ``J`` together, the bank
(``residuals/compile.py``, :func:`newton_solve`) runs damped Newton from the last tick's
solution. :func:`validate` refuses kinds it does not know.

Example:
    >>> blk = Block("f", "math", ("x", "y"), (), (["+", ["*", ["c", 2.0], ["x", 0]],
    ...                                          ["sin", ["x", 1]]],), single=True)
    >>> f = build(blk)
    >>> f(1.5, 0.0)
    3.0
    >>> Block.from_state(blk.to_state()) == blk
    True
    >>> build(Block("g", "math", ("x",), (), (["open", ["x", 0]],), single=True))
    Traceback (most recent call last):
    ...
    spacecraft_fdi.residuals.program.ProgramError: g: operator 'open' is not in the residual grammar
"""

from __future__ import annotations

import ast
import builtins
import inspect
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from spacecraft_fdi.errors import ResidualError

if TYPE_CHECKING:
    import sympy as sp

MODES = ("math", "numpy")
"""``math``: a function of Python floats (the streaming tick); ``numpy``: of arrays."""
KINDS = ("expr", "ode", "newton")
"""Block kinds :func:`validate` knows (``ode``: an integrated state, :class:`OdeSpec`;
``newton``: an algebraic loop solved numerically each tick, :class:`NewtonSpec`)."""
MAX_NEWTON_ITER = 100
"""Largest iteration bound of a ``newton`` block."""
MAX_LOOP_SIZE = 50
"""Most unknowns of one ``newton`` block (its Jacobian has the square of it as trees)."""
RULES = ("zoh", "rk4")
"""Integration rules of an ``ode`` block (``residuals/compile.py`` runs them; the rules are
code of ours, chosen by name): ``zoh`` the exact discretisation of ``x' = a*x + b(t)``, ``a``
a negative constant; ``rk4`` classical Runge-Kutta on inputs interpolated linearly over the
sample interval."""
MAX_DEPTH = 200
"""Deepest expression tree (the packaged residuals' deepest is 6). A printed sum whose chain
of terms would reach it is regrouped as a balanced tree (:func:`_balanced_sum`)."""
MAX_NODES = 200_000
"""Most nodes of one block (the packaged residual bank has about 300)."""
MAX_INPUTS = 10_000
"""Most inputs of one block."""
MAX_TABLE_POINTS = 10_000
"""Most breakpoints of a lookup table (``model/functions.py``'s limit)."""
MAX_INT = 2**53
"""Largest integer of printed code turned into a float literal (exact)."""


class ProgramError(ResidualError):
    """A block is not in the residual grammar (or cannot be put in it)."""


# -- the fixed table ------------------------------------------------------------------------
def _sign(x: float) -> float:
    """``numpy.sign`` of a float: -1, 0 or 1 (NaN for NaN), sympy's ``sign`` on reals."""
    return 1.0 if x > 0 else (-1.0 if x < 0 else x * 0.0)


def _min2(a: float, b: float) -> float:
    """``numpy.minimum`` of two floats: NaN when either is NaN."""
    return a if a <= b else (b if b < a else a + b)


def _max2(a: float, b: float) -> float:
    """``numpy.maximum`` of two floats: NaN when either is NaN."""
    return a if a >= b else (b if b > a else a + b)


def _heaviside(x: float, h0: float) -> float:
    """``numpy.heaviside`` of a float: 0 below 0, ``h0`` at 0, 1 above (NaN for NaN)."""
    return 1.0 if x > 0 else (0.0 if x < 0 else (h0 if x == 0 else x))


def _table_fns(mode: str) -> tuple[Callable[..., Any], Callable[..., Any]]:
    # model/tables.py holds the one numeric definition of a lookup table (sympy-free: a bank
    # loaded from the cache never imports sympy, tables or not)
    from spacecraft_fdi.model import tables as functions

    if mode == "math":
        return functions.table_value, functions.table_slope
    return functions.table_numpy, functions.slope_numpy


_UNARY_MATH = ("sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "exp",
               "log", "sqrt")
_NUMPY_NAME = {"asin": "arcsin", "acos": "arccos", "atan": "arctan", "atan2": "arctan2"}

FUNCTIONS: dict[str, dict[str, Callable[..., Any]]] = {
    "math": {**{k: getattr(math, k) for k in (*_UNARY_MATH, "atan2")},
             "abs": builtins.abs, "sign": _sign, "min": _min2, "max": _max2,
             "heaviside": _heaviside},
    "numpy": {**{k: getattr(np, _NUMPY_NAME.get(k, k)) for k in (*_UNARY_MATH, "atan2")},
              "abs": np.abs, "sign": np.sign, "min": np.minimum, "max": np.maximum,
              "heaviside": np.heaviside},
}
"""Operator -> function, per mode (``table``/``table_slope`` are added when used)."""
_ARITY: dict[str, tuple[int, int]] = {
    **{k: (1, 1) for k in (*_UNARY_MATH, "abs", "sign")}, "atan2": (2, 2),
    "min": (2, MAX_INPUTS), "max": (2, MAX_INPUTS), "heaviside": (2, 2)}
_TABLES = ("table", "table_slope")
_BINARY: dict[str, type[ast.operator]] = {"+": ast.Add, "-": ast.Sub, "*": ast.Mult,
                                          "/": ast.Div, "**": ast.Pow}
_UNARY: dict[str, type[ast.unaryop]] = {"neg": ast.USub, "pos": ast.UAdd}


# -- blocks ---------------------------------------------------------------------------------
_KEYS = {"kind", "name", "mode", "inputs", "let", "out", "single"}
_ODE_KEYS = {"state", "rule", "a", "init"}
_NEWTON_KEYS = {"unknowns", "max_iter", "tol"}


@dataclass(frozen=True)
class OdeSpec:
    """What makes a block an integrated state (kind ``ode``).

    Attributes:
        state: Index of the state among the block's inputs (its own value).
        rule: Integration rule, one of :data:`RULES`.
        a: ``zoh``: the constant coefficient of the state in its rate (1/s, negative);
            ``rk4``: None.
        init: ``out[1]`` is the state's initial value (a tree over the inputs); else it
            starts at 0.
    """

    state: int
    rule: str
    a: float | None
    init: bool

    def to_state(self) -> dict[str, Any]:
        return {"state": self.state, "rule": self.rule, "a": self.a, "init": self.init}


@dataclass(frozen=True)
class NewtonSpec:
    """What makes a block an algebraic loop (kind ``newton``).

    Attributes:
        unknowns: Indices of the loop's unknowns among the block's inputs (distinct); the
            block's outputs are the ``n`` equation trees then the ``n*n`` Jacobian trees
            (row-major: ``out[n + i*n + j] = dF_i/dy_j``).
        max_iter: Newton iterations at most per solve (1 to :data:`MAX_NEWTON_ITER`).
        tol: Converged when every step satisfies ``|dy_j| <= tol * (1 + |y_j|)`` and every
            ``F_i`` is finite (relative step tolerance, > 0).
    """

    unknowns: tuple[int, ...]
    max_iter: int
    tol: float

    def to_state(self) -> dict[str, Any]:
        return {"unknowns": list(self.unknowns), "max_iter": self.max_iter, "tol": self.tol}


@dataclass(frozen=True)
class Block:
    """One named function as data (see the module docstring).

    Attributes:
        name: What it computes (``residuals``, ``bounds``, ``integrand/0``), for messages.
        mode: ``math`` or ``numpy``.
        inputs: Input names, in argument order (data: never put in code).
        let: Common subexpressions ``t0, t1, ...``, in order.
        out: Output trees.
        single: Return ``out[0]`` itself, not a list.
        kind: ``expr``, or ``ode``: ``out[0]`` is the rate of the state ``inputs[ode.state]``
            (and ``out[1]`` its initial value when ``ode.init``), :func:`build_ode`.
        ode: The state's integration (kind ``ode`` only).
        newton: The loop's unknowns and iteration (kind ``newton`` only).
    """

    name: str
    mode: str
    inputs: tuple[str, ...]
    let: tuple[Any, ...]
    out: tuple[Any, ...]
    single: bool = False
    kind: str = "expr"
    ode: OdeSpec | None = None
    newton: NewtonSpec | None = None

    def to_state(self) -> dict[str, Any]:
        """The block as JSON-ready data."""
        out = {"kind": self.kind, "name": self.name, "mode": self.mode,
               "inputs": list(self.inputs), "let": list(self.let), "out": list(self.out),
               "single": self.single}
        if self.ode is not None:
            out["ode"] = self.ode.to_state()
        if self.newton is not None:
            out["newton"] = self.newton.to_state()
        return out

    @classmethod
    def from_state(cls, state: Any) -> Block:
        """The block :meth:`to_state` wrote, validated (:func:`validate`).

        Raises:
            ProgramError: not a block of the grammar.
        """
        if not isinstance(state, dict):
            raise ProgramError("a residual program block must be a mapping")
        extra = {"ode": {"ode"}, "newton": {"newton"}}.get(str(state.get("kind")), set())
        keys = _KEYS | extra
        if set(state) != keys:
            raise ProgramError(f"a residual program block has the keys {sorted(keys)}, "
                               f"not {sorted(map(str, state))[:10]}")
        name = state.get("name")
        if not isinstance(name, str) or len(name) > 100:
            raise ProgramError("a residual program block needs a name")
        kind, mode, single = state.get("kind"), state.get("mode"), state.get("single")
        inputs, let, out = state.get("inputs"), state.get("let"), state.get("out")
        if not (isinstance(inputs, list) and isinstance(let, list) and isinstance(out, list)
                and isinstance(single, bool) and isinstance(kind, str)
                and isinstance(mode, str)):
            raise ProgramError(f"{name}: malformed block")
        ode = None
        if kind == "ode":
            spec = state["ode"]
            if not (isinstance(spec, dict) and set(spec) == _ODE_KEYS):
                raise ProgramError(f"{name}: an ode block's 'ode' has the keys "
                                   f"{sorted(_ODE_KEYS)}")
            ode = OdeSpec(spec["state"], spec["rule"], spec["a"], spec["init"])
        newton = None
        if kind == "newton":
            spec = state["newton"]
            if not (isinstance(spec, dict) and set(spec) == _NEWTON_KEYS
                    and isinstance(spec["unknowns"], list)):
                raise ProgramError(f"{name}: a newton block's 'newton' has the keys "
                                   f"{sorted(_NEWTON_KEYS)}")
            newton = NewtonSpec(tuple(spec["unknowns"]), spec["max_iter"], spec["tol"])
        blk = cls(name, mode, tuple(inputs), tuple(let), tuple(out), single, kind, ode,
                  newton)
        validate(blk)
        return blk


def validate(block: Block) -> None:
    """Refuse a block outside the grammar (module docstring).

    Raises:
        ProgramError: naming the block and what is wrong.
    """
    where = block.name
    if block.kind not in KINDS:
        raise ProgramError(f"{where}: block kind {block.kind!r} is not known")
    if block.mode not in MODES:
        raise ProgramError(f"{where}: mode {block.mode!r} is not one of {', '.join(MODES)}")
    if len(block.inputs) > MAX_INPUTS or not all(
            isinstance(s, str) and len(s) <= 200 for s in block.inputs):
        raise ProgramError(f"{where}: inputs must be at most {MAX_INPUTS} names")
    if not block.out or (block.single and len(block.out) != 1):
        raise ProgramError(f"{where}: {len(block.out)} outputs")
    if (block.kind == "ode") != (block.ode is not None):
        raise ProgramError(f"{where}: an ode block (and only one) has an integration spec")
    if (block.kind == "newton") != (block.newton is not None):
        raise ProgramError(f"{where}: a newton block (and only one) has a loop spec")
    if block.newton is not None:
        nw = block.newton
        m = len(nw.unknowns)
        if not 1 <= m <= MAX_LOOP_SIZE or not all(
                type(i) is int and 0 <= i < len(block.inputs) for i in nw.unknowns) \
                or len(set(nw.unknowns)) != m:
            raise ProgramError(f"{where}: a loop's unknowns must be 1 to {MAX_LOOP_SIZE} "
                               "distinct inputs")
        if type(nw.max_iter) is not int or not 1 <= nw.max_iter <= MAX_NEWTON_ITER:
            raise ProgramError(f"{where}: a loop's iteration bound must be an int from 1 to "
                               f"{MAX_NEWTON_ITER}")
        if not (_is_float(nw.tol) and nw.tol > 0):
            raise ProgramError(f"{where}: a loop's tolerance must be a positive finite float")
        if block.single or len(block.out) != m + m * m:
            raise ProgramError(f"{where}: a loop of {m} unknowns has {m} equations and "
                               f"{m * m} Jacobian entries as outputs, as a list")
    if block.ode is not None:
        o = block.ode
        if type(o.state) is not int or not 0 <= o.state < len(block.inputs):
            raise ProgramError(f"{where}: the state must be one of the inputs")
        if o.rule not in RULES:
            raise ProgramError(f"{where}: integration rule {str(o.rule)[:20]!r} is not one "
                               f"of {', '.join(RULES)}")
        if o.rule == "zoh" and not (_is_float(o.a) and o.a < 0):
            raise ProgramError(f"{where}: zoh needs a negative finite coefficient a")
        if o.rule != "zoh" and o.a is not None:
            raise ProgramError(f"{where}: only zoh takes a coefficient a")
        if type(o.init) is not bool or block.single or len(block.out) != 1 + o.init:
            raise ProgramError(f"{where}: an ode block has the rate (and the initial value "
                               "when init) as outputs, as a list")
    budget = [MAX_NODES]
    n = len(block.inputs)
    for k, node in enumerate(block.let):
        _check(node, where, n, k, 0, budget)
    for node in block.out:
        _check(node, where, n, len(block.let), 0, budget)


def _is_float(v: Any) -> bool:
    return type(v) is float and math.isfinite(v)


def _check_table(xs: Any, ys: Any, where: str) -> None:
    if not (isinstance(xs, list) and isinstance(ys, list) and len(xs) == len(ys)
            and 2 <= len(xs) <= MAX_TABLE_POINTS and all(map(_is_float, xs))
            and all(map(_is_float, ys))):
        raise ProgramError(f"{where}: a table needs 2 to {MAX_TABLE_POINTS} finite "
                           "breakpoints and as many finite values")
    if not all(b > a for a, b in itertools.pairwise(xs)):
        raise ProgramError(f"{where}: table breakpoints must be strictly increasing")


def _check(node: Any, where: str, n: int, temps: int, depth: int, budget: list[int]) -> None:
    budget[0] -= 1
    if budget[0] < 0:
        raise ProgramError(f"{where}: more than {MAX_NODES} nodes")
    if depth > MAX_DEPTH:
        raise ProgramError(f"{where}: expression deeper than {MAX_DEPTH}")
    if not (isinstance(node, list) and node and isinstance(node[0], str)):
        raise ProgramError(f"{where}: {str(node)[:60]!r} is not an expression node")
    op, args = node[0], node[1:]
    if op == "c":
        if len(args) != 1 or not _is_float(args[0]):
            raise ProgramError(f"{where}: a literal must be one finite float")
        return
    if op in ("x", "t"):
        limit = n if op == "x" else temps
        if len(args) != 1 or type(args[0]) is not int or not 0 <= args[0] < limit:
            what = "input" if op == "x" else "subexpression"
            raise ProgramError(f"{where}: no {what} {str(args)[:30]}")
        return
    if op in _BINARY:
        arity = (2, 2)
    elif op in _UNARY:
        arity = (1, 1)
    elif op in _ARITY:
        arity = _ARITY[op]
    elif op in _TABLES:
        if len(args) != 3:
            raise ProgramError(f"{where}: {op} takes x, breakpoints and values")
        _check_table(args[1], args[2], where)
        _check(args[0], where, n, temps, depth + 1, budget)
        return
    else:
        raise ProgramError(f"{where}: operator {op[:40]!r} is not in the residual grammar")
    if not arity[0] <= len(args) <= arity[1]:
        takes = str(arity[0]) if arity[0] == arity[1] else f"{arity[0]} to {arity[1]}"
        raise ProgramError(f"{where}: {op} takes {takes} argument(s), got {len(args)}")
    if op == "heaviside" and not (isinstance(args[1], list) and len(args[1]) == 2
                                  and args[1][0] == "c"):
        raise ProgramError(f"{where}: heaviside's value at 0 must be a literal")
    for a in args:
        _check(a, where, n, temps, depth + 1, budget)


# -- building -------------------------------------------------------------------------------
def _load(name: str) -> ast.Name:
    return ast.Name(id=name, ctx=ast.Load())


def _expr(node: list[Any], used: set[str]) -> ast.expr:
    op, args = node[0], node[1:]
    if op == "c":
        return ast.Constant(value=float(args[0]))
    if op == "x":
        return _load(f"a{int(args[0])}")
    if op == "t":
        return _load(f"t{int(args[0])}")
    if op in _BINARY:
        return ast.BinOp(left=_expr(args[0], used), op=_BINARY[op](),
                         right=_expr(args[1], used))
    if op in _UNARY:
        return ast.UnaryOp(op=_UNARY[op](), operand=_expr(args[0], used))
    used.add(op)
    if op in _TABLES:
        tup = [ast.Tuple(elts=[ast.Constant(value=float(v)) for v in vs], ctx=ast.Load())
               for vs in args[1:]]
        return ast.Call(func=_load(f"F_{op}"), args=[_expr(args[0], used), *tup], keywords=[])
    if op in ("min", "max"):      # folded left, as reduce(numpy.minimum, [...]) does
        acc = _expr(args[0], used)
        for a in args[1:]:
            acc = ast.Call(func=_load(f"F_{op}"), args=[acc, _expr(a, used)], keywords=[])
        return acc
    return ast.Call(func=_load(f"F_{op}"), args=[_expr(a, used) for a in args], keywords=[])


def build(block: Block) -> Callable[..., Any]:
    """The function of ``block``, after :func:`validate` (see the module docstring).

    Raises:
        ProgramError: the block is not in the grammar.
    """
    validate(block)
    used: set[str] = set()
    body: list[ast.stmt] = [
        ast.Assign(targets=[ast.Name(id=f"t{k}", ctx=ast.Store())], value=_expr(node, used))
        for k, node in enumerate(block.let)]
    outs = [_expr(node, used) for node in block.out]
    body.append(ast.Return(value=outs[0] if block.single
                           else ast.List(elts=outs, ctx=ast.Load())))
    arguments = ast.arguments(posonlyargs=[], args=[ast.arg(arg=f"a{i}")
                                                    for i in range(len(block.inputs))],
                              vararg=None, kwonlyargs=[], kw_defaults=[], kwarg=None,
                              defaults=[])
    fields: dict[str, Any] = {"name": "evaluator", "args": arguments, "body": body,
                              "decorator_list": [], "returns": None}
    if "type_params" in ast.FunctionDef._fields:      # Python >= 3.12
        fields["type_params"] = []
    module = ast.Module(body=[ast.FunctionDef(**fields)], type_ignores=[])
    ast.fix_missing_locations(module)
    table = dict(FUNCTIONS[block.mode])
    if used & set(_TABLES):
        table["table"], table["table_slope"] = _table_fns(block.mode)
    namespace: dict[str, Any] = {"__builtins__": {}}
    namespace.update({f"F_{k}": table[k] for k in sorted(used)})
    try:
        code = compile(module, f"<residual program {block.name} ({block.mode})>", "exec")
    except (RecursionError, MemoryError, ValueError, SyntaxError) as exc:
        raise ProgramError(f"{block.name}: cannot be built ({type(exc).__name__})") from None
    # the module holds one function definition built above from a validated tree: running
    # it defines the function, nothing else
    exec(code, namespace)  # noqa: S102
    fn: Callable[..., Any] = namespace["evaluator"]
    return fn


def build_ode(block: Block) -> tuple[Callable[..., Any], Callable[..., Any] | None]:
    """The rate function and the initial-value function (None: start at 0) of an ``ode``
    block, each built by :func:`build` from the block's trees.

    Raises:
        ProgramError: not an ``ode`` block of the grammar.
    """
    validate(block)
    if block.ode is None:
        raise ProgramError(f"{block.name}: not an ode block")
    fns = [build(Block(block.name, block.mode, block.inputs, block.let, (out,), single=True))
           for out in block.out]
    return fns[0], (fns[1] if block.ode.init else None)


def build_newton(block: Block) -> Callable[..., Any]:
    """The function of a ``newton`` block: inputs -> ``[F_0..F_n-1, J_00, J_01, ...]``,
    built by :func:`build` from the block's trees.

    Raises:
        ProgramError: not a ``newton`` block of the grammar.
    """
    validate(block)
    if block.newton is None:
        raise ProgramError(f"{block.name}: not a newton block")
    return build(Block(block.name, block.mode, block.inputs, block.let, block.out))


def newton_from_sympy(name: str, mode: str, inputs: Sequence[sp.Symbol],
                      equations: Sequence[sp.Expr], jacobian: Sequence[sp.Expr], *,
                      unknowns: Sequence[int], max_iter: int, tol: float) -> Block:
    """The ``newton`` block of a loop's ``equations`` (``F = 0``) and ``jacobian``
    (row-major) over ``inputs`` (:func:`from_sympy`'s translation), validated.

    Raises:
        ProgramError: an expression uses something outside the grammar, or a bad spec.
    """
    blk = from_sympy(name, mode, inputs, [*equations, *jacobian], cse=True)
    out = Block(name, mode, blk.inputs, blk.let, blk.out, False, "newton",
                newton=NewtonSpec(tuple(int(i) for i in unknowns), int(max_iter), float(tol)))
    validate(out)
    return out


# -- from sympy (a fresh compile) -----------------------------------------------------------
def _printer(mode: str) -> Any:
    """lambdify's own printer for ``mode`` with its own settings, extended to print the
    model language's non-smooth functions and tables as calls the grammar has."""
    from sympy.printing.numpy import NumPyPrinter
    from sympy.printing.pycode import PythonCodePrinter

    base: Any = PythonCodePrinter if mode == "math" else NumPyPrinter

    def _args(self: Any, e: Any) -> str:
        return ", ".join(self._print(a) for a in e.args)

    def _table(name: str) -> Callable[[Any, Any], str]:
        def pr(self: Any, e: Any) -> str:
            from spacecraft_fdi.model.functions import table_points

            xs, ys = ([repr(float(v)) for v in t] for t in table_points(e))
            return f"{name}({self._print(e.args[0])}, ({', '.join(xs)},), ({', '.join(ys)},))"
        return pr

    def _heaviside(self: Any, e: Any) -> str:
        h0 = e.args[1] if len(e.args) > 1 else 0.5
        if not getattr(h0, "is_Number", True):
            raise ProgramError(f"Heaviside with a symbolic value at 0: {e}")
        return f"heaviside({self._print(e.args[0])}, {float(h0)!r})"

    ext = type(f"Residual{base.__name__}", (base,), {
        "_print_sign": lambda self, e: f"sign({self._print(e.args[0])})",
        "_print_Min": lambda self, e: f"min({_args(self, e)})",
        "_print_Max": lambda self, e: f"max({_args(self, e)})",
        "_print_Heaviside": _heaviside,
        "_print_Table": _table("table"),
        "_print_TableSlope": _table("table_slope"),
    })
    return ext({"fully_qualified_modules": False, "inline": True,
                "allow_unknown_functions": True, "user_functions": {}})


_PRINTED: dict[str, dict[str, str]] = {
    "math": {**{k: k for k in (*_UNARY_MATH, "atan2", "abs", "sign", "min", "max",
                               "heaviside", *_TABLES)}},
    "numpy": {**{_NUMPY_NAME.get(k, k): k for k in (*_UNARY_MATH, "atan2")},
              **{k: k for k in ("abs", "sign", "min", "max", "heaviside", *_TABLES)}},
}
"""Function names of the printed code -> grammar operator, per mode."""
_CONSTANTS = {"pi": math.pi, "e": math.e}
_AST_BINARY = {v: k for k, v in _BINARY.items()}
_AST_UNARY = {v: k for k, v in _UNARY.items()}


def _literal(node: ast.expr, where: str) -> float:
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return -_literal(node.operand, where)
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        v = node.value
        if type(v) is int and abs(v) > MAX_INT:
            raise ProgramError(f"{where}: integer {v} is beyond 2^53 (not exact as a float)")
        f = float(v)
        if math.isfinite(f):
            return f
    raise ProgramError(f"{where}: {ast.unparse(node)[:60]} is not a finite number")


def _from_ast(node: ast.expr, where: str, mode: str, args: dict[str, int],
              temps: dict[str, int], depth: int = 0) -> list[Any]:
    if depth > MAX_DEPTH:
        raise ProgramError(f"{where}: expression deeper than {MAX_DEPTH}")

    def sub(n: ast.expr) -> list[Any]:
        return _from_ast(n, where, mode, args, temps, depth + 1)

    if isinstance(node, ast.Constant):
        return ["c", _literal(node, where)]
    if isinstance(node, ast.Name):
        if node.id in args:
            return ["x", args[node.id]]
        if node.id in temps:
            return ["t", temps[node.id]]
        if node.id in _CONSTANTS:
            return ["c", _CONSTANTS[node.id]]
    elif isinstance(node, ast.BinOp) and type(node.op) in _AST_BINARY:
        if isinstance(node.op, ast.Add | ast.Sub):
            terms = _sum_terms(node)
            if depth + len(terms) >= MAX_DEPTH:    # the chain as printed would be too deep
                return _balanced_sum(terms, where, mode, args, temps, depth)
        return [_AST_BINARY[type(node.op)], sub(node.left), sub(node.right)]
    elif isinstance(node, ast.UnaryOp) and type(node.op) in _AST_UNARY:
        return [_AST_UNARY[type(node.op)], sub(node.operand)]
    elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
            and not node.keywords and node.func.id in _PRINTED[mode]:
        op = _PRINTED[mode][node.func.id]
        if op in _TABLES and len(node.args) == 3 \
                and all(isinstance(t, ast.Tuple) for t in node.args[1:]):
            xs, ys = ([_literal(v, where) for v in t.elts]  # type: ignore[attr-defined]
                      for t in node.args[1:])
            return [op, sub(node.args[0]), xs, ys]
        if op == "heaviside" and len(node.args) == 2:
            return [op, sub(node.args[0]), ["c", _literal(node.args[1], where)]]
        return [op, *(sub(a) for a in node.args)]
    raise ProgramError(f"{where}: {ast.unparse(node)[:80]} is outside the residual grammar "
                       "(functions: " + ", ".join(sorted(_ARITY) + list(_TABLES)) + ")")


def _sum_terms(node: ast.expr) -> list[tuple[bool, ast.expr]]:
    """The terms of a printed sum ``a + b - c + ...`` (Python nests it to the left, one level
    per term), each with whether it is subtracted."""
    terms: list[tuple[bool, ast.expr]] = []
    while isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add | ast.Sub):
        terms.append((isinstance(node.op, ast.Sub), node.right))
        node = node.left
    terms.append((False, node))
    terms.reverse()
    return terms


def _balanced_sum(terms: list[tuple[bool, ast.expr]], where: str, mode: str,
                  args: dict[str, int], temps: dict[str, int], depth: int) -> list[Any]:
    """A sum too long for :data:`MAX_DEPTH` as printed (an expanded ``T**4`` of a radiator
    has thousands of terms) as a balanced tree: the added terms summed pairwise, minus the
    subtracted ones summed pairwise, so its depth grows with the logarithm of the number of
    terms. Only such sums are regrouped (the order of the additions changes the rounding):
    every sum that fits as printed is translated as printed, operation for operation."""
    plus = [t for neg, t in terms if not neg]
    minus = [t for neg, t in terms if neg]
    levels = 2 + max(len(plus), len(minus), 1).bit_length()

    def tree(group: list[ast.expr]) -> list[Any]:
        if len(group) == 1:
            return _from_ast(group[0], where, mode, args, temps, depth + levels)
        half = len(group) // 2
        return ["+", tree(group[:half]), tree(group[half:])]

    if not plus:
        return ["neg", tree(minus)]
    if not minus:
        return tree(plus)
    return ["-", tree(plus), tree(minus)]


def from_source(name: str, mode: str, source: str, *, single: bool) -> Block:
    """The block of a function printed by lambdify (in-process, from sympy: never text read
    from anywhere), translated into the grammar and validated.

    Raises:
        ProgramError: the printed code holds something outside the grammar.
    """
    tree = ast.parse(source)
    fn = tree.body[0] if len(tree.body) == 1 else None
    if not isinstance(fn, ast.FunctionDef) or not fn.body \
            or not isinstance(fn.body[-1], ast.Return) or fn.body[-1].value is None:
        raise ProgramError(f"{name}: unexpected printed function")
    names = [a.arg for a in fn.args.args]
    args = {a: i for i, a in enumerate(names)}
    temps: dict[str, int] = {}
    let: list[Any] = []
    for stmt in fn.body[:-1]:
        if not (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1
                and isinstance(stmt.targets[0], ast.Name)):
            raise ProgramError(f"{name}: unexpected statement {ast.unparse(stmt)[:60]}")
        let.append(_from_ast(stmt.value, name, mode, args, temps))
        temps[stmt.targets[0].id] = len(temps)
    ret = fn.body[-1].value
    if single:
        out = [_from_ast(ret, name, mode, args, temps)]
    elif isinstance(ret, ast.List):
        out = [_from_ast(e, name, mode, args, temps) for e in ret.elts]
    else:
        raise ProgramError(f"{name}: expected a list of outputs")
    blk = Block(name, mode, tuple(names), tuple(let), tuple(out), single)
    validate(blk)
    return blk


def ode_from_sympy(name: str, mode: str, inputs: Sequence[sp.Symbol], rate: sp.Expr,
                   init: sp.Expr | None, *, state: int, rule: str, a: float | None) -> Block:
    """The ``ode`` block of a state's ``rate`` (and ``init``) over ``inputs``
    (:func:`from_sympy`'s translation), validated.

    Raises:
        ProgramError: an expression uses something outside the grammar, or a bad spec.
    """
    exprs = [rate] if init is None else [rate, init]
    blk = from_sympy(name, mode, inputs, exprs)
    out = Block(name, mode, blk.inputs, blk.let, blk.out, False, "ode",
                OdeSpec(state, rule, None if a is None else float(a), init is not None))
    validate(out)
    return out


def from_sympy(name: str, mode: str, inputs: Sequence[sp.Symbol], exprs: Any, *,
               cse: bool = False) -> Block:
    """The block computing ``exprs`` (one expression, or a list) of ``inputs`` in ``mode``:
    lambdify's printed code with the grammar's printers, translated (module docstring).

    Raises:
        ProgramError: an expression uses something outside the grammar.
    """
    import sympy as sp

    single = not isinstance(exprs, (list, tuple))
    f = sp.lambdify(list(inputs), exprs if single else list(exprs), modules=mode,
                    printer=_printer(mode), cse=cse)
    return from_source(name, mode, inspect.getsource(f), single=single)


__all__ = [
    "FUNCTIONS",
    "KINDS",
    "MAX_DEPTH",
    "MAX_LOOP_SIZE",
    "MAX_NEWTON_ITER",
    "MAX_NODES",
    "MODES",
    "RULES",
    "Block",
    "NewtonSpec",
    "OdeSpec",
    "ProgramError",
    "build",
    "build_newton",
    "build_ode",
    "from_source",
    "from_sympy",
    "newton_from_sympy",
    "ode_from_sympy",
    "validate",
]
