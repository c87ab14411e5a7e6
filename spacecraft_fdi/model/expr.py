# SPDX-License-Identifier: Apache-2.0
"""The model's expression language: parsed with a whitelist, never evaluated as Python.

An equation is one equality ``left = right`` of arithmetic on numbers and names:
``+ - * / **``, unary minus, parentheses, ``der(x)`` (the time derivative of the signal ``x``)
and the functions in :data:`FUNCTIONS`, among them the non-smooth ``abs sign min max clip`` and
the lookup table ``table(x, [x0, ...], [y0, ...])`` (its two lists literal numbers, checked
here; :mod:`spacecraft_fdi.model.functions`). Derivatives of model expressions are taken for
real signals by :func:`real_diff` (``d|x| = sign(x) dx``, min/max through ``Heaviside``, a
table through ``TableSlope``). The text is parsed with :mod:`ast`, every node is checked
against the whitelist, and the tree is turned into a :mod:`sympy` expression node by node.

Hostile text is bounded before sympy sees it (sympy evaluates numbers eagerly: ``9**9**9`` would
never finish): an equation is at most :data:`MAX_EXPR_CHARS` characters and its syntax tree at
most :data:`MAX_EXPR_DEPTH` deep; integer literals are at most :data:`MAX_INT_LITERAL` (exact in
double precision) and float literals finite; a numeric exponent is at most
:data:`MAX_EXPONENT` in magnitude and an exact power of a number at most
:data:`MAX_POWER_DIGITS` digits. Every number-only subtree is evaluated in double precision
alongside (before the sympy call) and must be a finite real (``sqrt(-1)``, ``log(0)``, ``1/0``,
``exp(1000)`` are refused), and so must every number-only part of the result (``u/(u-u)``,
``log(u-u)`` simplify to ``zoo``). Each refusal is an :class:`ExprSyntaxError` with a column.

In the sympy form every name is a ``sympy.Symbol`` and ``der(x)`` is the undefined function
:data:`der` applied to ``Symbol('x')``; ``der(der(x))`` is a second derivative. Integrals, which
residual generation introduces, use :data:`integral`.

Example:
    >>> left, right = parse_equality("Ix*der(wx) + (Iz - Iy)*wy*wz = -der(hx)")
    >>> sorted(str(s) for s in (left - right).free_symbols)
    ['Ix', 'Iy', 'Iz', 'hx', 'wx', 'wy', 'wz']
    >>> sorted(derivative_names(left - right))
    ['hx', 'wx']
"""

from __future__ import annotations

import ast
import functools
import math
from collections.abc import Callable

import sympy as sp

from spacecraft_fdi.model.functions import (
    MAX_TABLE_POINTS,
    Table,
    TableData,
    TableSlope,
    clip,
    make_table,
    table_value,
)

der = sp.Function("der")
"""``der(x)``: time derivative of the signal ``x`` (an undefined sympy function)."""

integral = sp.Function("integral")
"""``integral(e)``: running time integral of ``e`` (introduced by residual generation)."""

FUNCTIONS: dict[str, Callable[..., sp.Expr]] = {
    "sin": sp.sin,
    "cos": sp.cos,
    "tan": sp.tan,
    "asin": sp.asin,
    "acos": sp.acos,
    "atan": sp.atan,
    "atan2": sp.atan2,
    "sinh": sp.sinh,
    "cosh": sp.cosh,
    "tanh": sp.tanh,
    "exp": sp.exp,
    "log": sp.log,
    "sqrt": sp.sqrt,
    "abs": sp.Abs,
    "sign": sp.sign,
    "min": sp.Min,
    "max": sp.Max,
    "clip": clip,
    "table": make_table,
}
"""Functions allowed in model expressions, by name (arity: :data:`ARITY`)."""

ARITY: dict[str, tuple[int, int | None]] = {
    **{name: (1, 1) for name in FUNCTIONS}, "atan2": (2, 2), "min": (2, None),
    "max": (2, None), "clip": (3, 3), "table": (3, 3),
}
"""Least and most arguments of each function (``None``: no upper bound)."""

NONSMOOTH: dict[type, str] = {
    sp.Abs: "abs", sp.sign: "sign", sp.Min: "min", sp.Max: "max",
    sp.Heaviside: "Heaviside (the derivative of min/max)", Table: "table",
    TableSlope: "TableSlope (the derivative of table)",
}
"""Non-smooth sympy classes of the language (and of its derivatives) -> their name in messages.
``clip`` is ``Min(Max(...))``."""

MAX_TABLE_TEXT_CHARS = 1_000_000
"""Most characters of table lists (``[...]``) in one equation, on top of
:data:`MAX_EXPR_CHARS` for the rest of its text."""

MAX_EXPR_CHARS = 2000
"""Longest equation text, characters (the packaged model's longest is 57)."""

MAX_EXPR_DEPTH = 100
"""Deepest syntax tree of one side of an equation (the packaged model's deepest is 7)."""

MAX_INT_LITERAL = 2**53
"""Largest integer literal (magnitude): integers beyond it are not exact in double precision."""

MAX_EXPONENT = 100
"""Largest magnitude of a numeric exponent in ``a**b``."""

MAX_POWER_DIGITS = 400
"""Largest exact power of a number sympy is let compute, in digits (numerator + denominator)."""

_FLOAT_FUNCTIONS: dict[str, Callable[..., float]] = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
    "atan": math.atan, "atan2": math.atan2, "sinh": math.sinh, "cosh": math.cosh,
    "tanh": math.tanh, "exp": math.exp, "log": math.log, "sqrt": math.sqrt, "abs": abs,
    "sign": lambda v: float((v > 0) - (v < 0)), "min": min, "max": max,
    "clip": lambda v, lo, hi: min(max(v, lo), hi),
}
"""Double-precision twins of :data:`FUNCTIONS`, for the number-only subtrees."""

_FLOAT_BINOPS: dict[type[ast.operator], Callable[[float, float], float]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}

_BINOPS: dict[type[ast.operator], Callable[[sp.Expr, sp.Expr], sp.Expr]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


class ExprSyntaxError(ValueError):
    """A model expression is not in the language; ``column`` is 1-based within the text."""

    def __init__(self, message: str, column: int) -> None:
        super().__init__(f"column {column}: {message}")
        self.column = column
        self.reason = message


def split_equality(text: str) -> tuple[str, str, int]:
    """Split ``text`` at its single ``=``; return both sides and the 0-based offset of the right.

    Raises:
        ExprSyntaxError: no ``=``, more than one, or a comparison operator such as ``==``.
    """
    positions = [i for i, ch in enumerate(text) if ch == "="]
    for i in positions:
        before = text[i - 1] if i > 0 else ""
        after = text[i + 1] if i + 1 < len(text) else ""
        if before in "<>!=" or after == "=":
            raise ExprSyntaxError("comparison operators are not allowed; write one '='", i + 1)
    if not positions:
        raise ExprSyntaxError("an equation needs exactly one '=', found none", 1)
    if len(positions) > 1:
        raise ExprSyntaxError(
            f"an equation needs exactly one '=', found {len(positions)}", positions[1] + 1
        )
    i = positions[0]
    return text[:i], text[i + 1 :], i + 1


def parse_side(text: str, *, offset: int = 0) -> sp.Expr:
    """Parse one side of an equation into sympy; ``offset`` shifts reported columns."""
    stripped = text.strip()
    if not stripped:
        raise ExprSyntaxError("empty side of '='", offset + 1)
    lead = len(text) - len(text.lstrip())
    _check_length(stripped, offset + lead, "expression")
    try:
        tree = ast.parse(stripped, mode="eval")
    except SyntaxError as exc:
        # Python reports offset 0 for an error at the end of the text ("x +")
        col = offset + lead + (exc.offset or len(stripped) + 1)
        raise ExprSyntaxError(f"syntax error: {exc.msg}", col) from None
    except (RecursionError, MemoryError, ValueError):
        raise ExprSyntaxError("expression nested too deeply to parse", offset + lead + 1) \
            from None
    _check_depth(tree.body, offset + lead)
    expr, _value = _convert(tree.body, offset + lead)
    _check_result(expr, offset + lead)
    return expr


def parse_equality(text: str) -> tuple[sp.Expr, sp.Expr]:
    """Parse ``left = right`` into two sympy expressions."""
    _check_length(text, 0, "equation")
    left, right, right_offset = split_equality(text)
    return parse_side(left, offset=0), parse_side(right, offset=right_offset)


def _check_length(text: str, offset: int, what: str) -> None:
    """Refuse ``text`` longer than :data:`MAX_EXPR_CHARS` outside its ``[...]`` lists (a
    lookup table's breakpoints and values), or with more than :data:`MAX_TABLE_TEXT_CHARS`
    inside them; ``offset`` shifts reported columns."""
    if len(text) <= MAX_EXPR_CHARS:
        return
    outside: list[tuple[int, int]] = []     # spans of text outside the lists
    inside = 0
    first_list = -1
    pos = 0
    while pos < len(text):
        start = text.find("[", pos)
        if start < 0:
            outside.append((pos, len(text)))
            break
        end = text.find("]", start)
        end = len(text) if end < 0 else end + 1
        outside.append((pos, start))
        inside += end - start
        first_list = start if first_list < 0 else first_list
        pos = end
    count = 0
    for a, b in outside:
        if count + (b - a) > MAX_EXPR_CHARS:
            total = sum(b2 - a2 for a2, b2 in outside)
            where = " outside table lists" if first_list >= 0 else ""
            raise ExprSyntaxError(f"{what} longer than {MAX_EXPR_CHARS} characters "
                                  f"({total}){where}", offset + a + MAX_EXPR_CHARS - count + 1)
        count += b - a
    if inside > MAX_TABLE_TEXT_CHARS:
        raise ExprSyntaxError(f"table lists longer than {MAX_TABLE_TEXT_CHARS} characters "
                              f"({inside}) in one {what}", offset + first_list + 1)


def _check_depth(root: ast.AST, offset: int) -> None:
    """Refuse a tree deeper than :data:`MAX_EXPR_DEPTH` (iteratively: no recursion)."""
    stack = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_EXPR_DEPTH:
            col = offset + getattr(node, "col_offset", 0) + 1
            raise ExprSyntaxError(f"expression nested deeper than {MAX_EXPR_DEPTH} levels", col)
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(node))


def _real(value: complex | float, what: str, col: int) -> float:
    """Return ``value`` if it is a finite real number, else refuse it."""
    if isinstance(value, complex):
        raise ExprSyntaxError(f"{what} is complex ({value}), not a finite real number", col)
    if not math.isfinite(value):
        raise ExprSyntaxError(f"{what} is {value}, not a finite real number", col)
    return float(value)


def _float_op(func: Callable[..., float], args: list[float], what: str, col: int) -> float:
    """Apply ``func`` in double precision; a domain error or overflow is refused."""
    try:
        value = func(*args)
    except ZeroDivisionError:
        raise ExprSyntaxError(f"{what} divides by zero", col) from None
    except OverflowError:
        raise ExprSyntaxError(f"{what} overflows double precision (not a finite real number)",
                              col) from None
    except ValueError:
        raise ExprSyntaxError(f"{what} is outside the function's real domain (not a finite "
                              "real number)", col) from None
    return _real(value, what, col)


def _text(node: ast.AST) -> str:
    """Source form of ``node`` for messages, shortened."""
    text = ast.unparse(node)
    return text if len(text) <= 40 else text[:37] + "..."


def _digits(n: int) -> int:
    return len(str(abs(n))) if abs(n) < 10**18 else int(abs(n).bit_length() * 0.30103) + 1


def _check_power(base: sp.Expr, exponent: sp.Expr, col: int) -> None:
    """Bound ``base**exponent`` before sympy evaluates it (exact powers grow without limit)."""
    if not isinstance(exponent, sp.Number):
        return
    if isinstance(exponent, sp.Rational):
        big = abs(exponent.p) > MAX_EXPONENT * exponent.q
    else:
        big = not abs(float(exponent)) <= MAX_EXPONENT
    if big:
        raise ExprSyntaxError(f"exponent {exponent} is larger than {MAX_EXPONENT} in magnitude",
                              col)
    if isinstance(base, sp.Rational) and isinstance(exponent, sp.Integer):
        digits = abs(int(exponent)) * (_digits(base.p) + _digits(base.q))
        if digits > MAX_POWER_DIGITS:
            raise ExprSyntaxError(f"power of a number with about {digits} digits (more than "
                                  f"{MAX_POWER_DIGITS})", col)


def _convert(node: ast.AST, offset: int) -> tuple[sp.Expr, float | None]:
    """Return the sympy form of ``node`` and, for a number-only subtree, its double value."""
    col = offset + getattr(node, "col_offset", 0) + 1
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ExprSyntaxError(f"only numbers are allowed as constants, not {value!r}", col)
        if isinstance(value, int):
            if abs(value) > MAX_INT_LITERAL:
                raise ExprSyntaxError(f"integer literal larger than {MAX_INT_LITERAL} "
                                      f"(2**53) in magnitude", col)
            return sp.Integer(value), float(value)
        _real(value, "number literal", col)
        return sp.Float(value), value
    if isinstance(node, ast.Name):
        if node.id in FUNCTIONS or node.id in ("der", "integral"):
            raise ExprSyntaxError(f"'{node.id}' is a function and needs arguments", col)
        return sp.Symbol(node.id), None
    if isinstance(node, ast.BinOp):
        op = _BINOPS.get(type(node.op))
        if op is None:
            raise ExprSyntaxError(f"operator {type(node.op).__name__} is not allowed", col)
        (a, av), (b, bv) = _convert(node.left, offset), _convert(node.right, offset)
        value = None
        if av is not None and bv is not None:
            value = _float_op(_FLOAT_BINOPS[type(node.op)], [av, bv], f"'{_text(node)}'", col)
        elif isinstance(node.op, ast.Div) and bv == 0.0:
            raise ExprSyntaxError("division by zero", col)
        if isinstance(node.op, ast.Pow):
            _check_power(a, b, col)
        return op(a, b), value
    if isinstance(node, ast.UnaryOp):
        if isinstance(node.op, (ast.USub, ast.UAdd)):
            inner, value = _convert(node.operand, offset)
            if isinstance(node.op, ast.USub):
                return -inner, None if value is None else -value
            return inner, value
        raise ExprSyntaxError(f"unary operator {type(node.op).__name__} is not allowed", col)
    if isinstance(node, ast.List):
        raise ExprSyntaxError("a list is allowed only as table()'s breakpoints and values, "
                              "table(x, [x0, x1, ...], [y0, y1, ...])", col)
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise ExprSyntaxError("only named functions can be called", col)
        if node.keywords:
            raise ExprSyntaxError(f"{node.func.id}() takes no keyword arguments", col)
        name = node.func.id
        if name == "table":
            return _table(node, offset, col)
        if name != "der" and name not in FUNCTIONS:
            allowed = ", ".join(sorted([*FUNCTIONS, "der"]))
            raise ExprSyntaxError(f"unknown function '{name}' (allowed: {allowed})", col)
        converted = [_convert(a, offset) for a in node.args]
        args = [c[0] for c in converted]
        if name == "der":
            if len(node.args) != 1:
                raise ExprSyntaxError("der() takes exactly one argument", col)
            inner = node.args[0]
            ok = isinstance(inner, ast.Name) or (
                isinstance(inner, ast.Call)
                and isinstance(inner.func, ast.Name)
                and inner.func.id == "der"
            )
            if not ok:
                raise ExprSyntaxError("der() takes a signal name, e.g. der(wx)", col)
            return der(args[0]), None
        _check_arity(name, len(args), col)
        func = FUNCTIONS[name]
        value = None
        values = [c[1] for c in converted]
        if name == "clip" and values[1] is not None and values[2] is not None \
                and values[1] > values[2]:
            raise ExprSyntaxError(f"clip(): the lower bound {values[1]:g} is above the upper "
                                  f"bound {values[2]:g}", col)
        if values and all(v is not None for v in values):
            value = _float_op(_FLOAT_FUNCTIONS[name], values, f"'{_text(node)}'", col)
        return func(*args), value
    raise ExprSyntaxError(f"{type(node).__name__} is not allowed in a model expression", col)


def _check_arity(name: str, n: int, col: int) -> None:
    least, most = ARITY[name]
    if n < least or (most is not None and n > most):
        takes = (f"exactly {least}" if least == most else
                 f"at least {least}" if most is None else f"{least} to {most}")
        raise ExprSyntaxError(f"wrong number of arguments for {name}(): it takes {takes}, "
                              f"got {n}", col)


def _number_list(node: ast.AST, what: str, offset: int) -> list[float]:
    """The literal numbers of a table's list ``node`` (``-`` allowed before a number)."""
    col = offset + getattr(node, "col_offset", 0) + 1
    if not isinstance(node, ast.List):
        raise ExprSyntaxError(f"table()'s {what} must be a list of numbers [a, b, ...], not "
                              f"'{_text(node)}'", col)
    if len(node.elts) > MAX_TABLE_POINTS:
        raise ExprSyntaxError(f"table has {len(node.elts)} {what} (at most "
                              f"{MAX_TABLE_POINTS})", col)
    out: list[float] = []
    for elt in node.elts:
        ecol = offset + getattr(elt, "col_offset", 0) + 1
        sign, inner = 1.0, elt
        if isinstance(inner, ast.UnaryOp) and isinstance(inner.op, (ast.USub, ast.UAdd)):
            sign, inner = (-1.0 if isinstance(inner.op, ast.USub) else 1.0), inner.operand
        if not (isinstance(inner, ast.Constant) and isinstance(inner.value, (int, float))
                and not isinstance(inner.value, bool)):
            raise ExprSyntaxError(f"table {what} must be literal numbers, not "
                                  f"'{_text(elt)}'", ecol)
        v = inner.value
        if isinstance(v, int) and abs(v) > MAX_INT_LITERAL:
            raise ExprSyntaxError(f"integer literal larger than {MAX_INT_LITERAL} (2**53) in "
                                  "magnitude", ecol)
        out.append(sign * _real(float(v), "number literal", ecol))
    return out


def _table(node: ast.Call, offset: int, col: int) -> tuple[sp.Expr, float | None]:
    """``table(x, [x0, ...], [y0, ...])`` -> :class:`~spacecraft_fdi.model.functions.Table`,
    its lists checked here (literal, finite, 2..MAX_TABLE_POINTS, same length, breakpoints
    strictly increasing) with the column of the offending part."""
    _check_arity("table", len(node.args), col)
    x, xv = _convert(node.args[0], offset)
    xs = _number_list(node.args[1], "breakpoints", offset)
    ys = _number_list(node.args[2], "values", offset)
    xcol = offset + node.args[1].col_offset + 1
    if len(xs) < 2:
        raise ExprSyntaxError(f"table needs at least 2 breakpoints, got {len(xs)}", xcol)
    if len(ys) != len(xs):
        raise ExprSyntaxError(f"table has {len(xs)} breakpoints but {len(ys)} values",
                              offset + node.args[2].col_offset + 1)
    for i in range(1, len(xs)):
        if not xs[i] > xs[i - 1]:
            ecol = offset + node.args[1].elts[i].col_offset + 1  # type: ignore[attr-defined]
            raise ExprSyntaxError(f"table breakpoints must be strictly increasing "
                                  f"({xs[i - 1]:g} then {xs[i]:g})", ecol)
    value = None if xv is None else table_value(xv, xs, ys)
    return make_table(x, xs, ys), value


_SYMPY_FLOAT: dict[type, Callable[..., float]] = {
    sp.sin: math.sin, sp.cos: math.cos, sp.tan: math.tan, sp.asin: math.asin,
    sp.acos: math.acos, sp.atan: math.atan, sp.atan2: math.atan2, sp.sinh: math.sinh,
    sp.cosh: math.cosh, sp.tanh: math.tanh, sp.exp: math.exp, sp.log: math.log, sp.Abs: abs,
    sp.sign: _FLOAT_FUNCTIONS["sign"], sp.Min: min, sp.Max: max,
    sp.Heaviside: lambda v, h0=0.5: 0.0 if v < 0 else 1.0 if v > 0 else h0,
}


def _sympy_value(expr: sp.Expr, col: int) -> float:
    """Double value of a number-only sympy expression (refused unless finite and real)."""
    if expr.has(sp.zoo, sp.oo, sp.nan, sp.I):
        raise ExprSyntaxError(f"evaluates to {expr}, not a finite real number", col)
    if isinstance(expr, (sp.Number, sp.NumberSymbol)):
        return _float_op(float, [expr], f"the number {expr}", col)
    args = [_sympy_value(a, col) for a in expr.args]
    if isinstance(expr, sp.Add):
        return _float_op(math.fsum, [args], f"{expr}", col)
    if isinstance(expr, sp.Mul):
        return _float_op(math.prod, [args], f"{expr}", col)
    if isinstance(expr, sp.Pow):
        return _float_op(pow, args, f"{expr}", col)
    func = _SYMPY_FLOAT.get(type(expr))
    if func is None:
        raise ExprSyntaxError(f"cannot check that {expr} is a finite real number", col)
    return _float_op(func, args, f"{expr}", col)


def _check_result(expr: sp.Expr, offset: int) -> None:
    """Refuse a converted side holding ``I``, ``zoo``, ``oo``, ``nan`` or an unreal constant.

    Number-only parts can appear only after sympy simplified (``log(u - u)``): the parts the
    text spelled out were checked during conversion.
    """
    col = offset + 1
    if expr.has(sp.zoo, sp.oo, sp.nan, sp.I):
        bad = next(a for a in (sp.zoo, sp.oo, sp.nan, sp.I) if expr.has(a))
        raise ExprSyntaxError(f"evaluates to {expr}: {bad} is not a finite real number", col)
    stack = [expr]
    while stack:
        sub = stack.pop()
        if isinstance(sub, TableData):
            continue                        # a table's lists, checked when parsed
        if not sub.free_symbols:
            if not isinstance(sub, sp.Number):
                _sympy_value(sub, col)
            continue
        stack.extend(sub.args)


def display_text(text: str) -> str:
    """``text`` (an equation or expression of the language) with each lookup table's lists
    shortened to their size, for reports and messages: ``table(soc; 5 points)``. Text that does
    not parse is returned unchanged.

    Example:
        >>> display_text("V = table(soc, [0, 0.5, 1], [24, 27, 29]) - R*I")
        'V = table(soc; 3 points) - R*I'
    """
    if "[" not in text:
        return text
    try:
        left, right, offset = split_equality(text)
        sides = [(left, 0), (right, offset)]
    except ExprSyntaxError:
        sides = [(text, 0)]
    raw = text.encode()
    cuts: list[tuple[int, int, bytes]] = []
    for side, start in sides:
        lead = len(side) - len(side.lstrip())
        base = len(text[:start + lead].encode())
        try:
            tree = ast.parse(side.strip(), mode="eval")
        except (SyntaxError, ValueError, RecursionError, MemoryError):
            return text
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                    and node.func.id == "table" and len(node.args) == 3 \
                    and isinstance(node.args[1], ast.List) and node.lineno == node.end_lineno:
                a, last = node.args[0], node.args[2]
                if a.end_col_offset is None or last.end_col_offset is None:
                    continue
                n = len(node.args[1].elts)
                cuts.append((base + a.end_col_offset, base + last.end_col_offset,
                             f"; {n} points".encode()))
    for a, b, new in sorted(cuts, reverse=True):
        raw = raw[:a] + new + raw[b:]
    return raw.decode()


def names_in(expr: sp.Expr) -> frozenset[str]:
    """Return every symbol name in ``expr`` (inside ``der`` and ``integral`` too)."""
    return frozenset(str(s) for s in expr.free_symbols)


def derivative_names(expr: sp.Expr) -> frozenset[str]:
    """Return the names ``x`` for which ``der(x)`` (of any order) appears in ``expr``."""
    out: set[str] = set()
    for app in expr.atoms(der):
        inner = app.args[0]
        while isinstance(inner, der):
            inner = inner.args[0]
        out.add(str(inner))
    return frozenset(out)


def nonsmooth_around(expr: sp.Expr, target: sp.Expr) -> str | None:
    """Name of a non-smooth function (:data:`NONSMOOTH`) of ``expr`` whose arguments hold
    ``target`` (a symbol or a ``der`` application), or ``None``: solving ``expr = 0`` for
    ``target`` would then invert that function, which has no unique inverse (``|x| = 1``)
    or none in closed form (a table).

    Example:
        >>> x, y = sp.symbols("x y")
        >>> nonsmooth_around(y - sp.Abs(x), x), nonsmooth_around(x - sp.Abs(y), x)
        ('abs', None)
    """
    stack = [expr]
    while stack:
        node = stack.pop()
        name = NONSMOOTH.get(type(node))
        if name is not None and any(a.has(target) for a in node.args):
            return name
        stack.extend(node.args)
    return None


def _realify(expr: sp.Expr) -> tuple[sp.Expr, dict[sp.Expr, sp.Dummy], dict[sp.Dummy, sp.Expr]]:
    """``expr`` with every ``der``/``integral`` application and every symbol replaced by a real
    dummy (signals are real: ``d|x|/dx`` is then ``sign(x)``, not sympy's complex form)."""
    atoms = {app: sp.Dummy("D", real=True) for app in expr.atoms(der) | expr.atoms(integral)}
    # xreplace works top-down: der(der(x)) is replaced whole, before its inner der(x).
    body = expr.xreplace(atoms)
    syms = {s: sp.Dummy(s.name, real=True) for s in body.free_symbols
            if s not in atoms.values()}
    body = body.xreplace(syms)
    fwd: dict[sp.Expr, sp.Dummy] = {**atoms, **syms}
    return body, fwd, {d: a for a, d in fwd.items()}


def _drop_impulses(expr: sp.Expr) -> sp.Expr:
    deltas = expr.atoms(sp.DiracDelta)
    return expr.xreplace({d: sp.Integer(0) for d in deltas}) if deltas else expr


def real_diff(expr: sp.Expr, var: sp.Expr) -> sp.Expr:
    """Partial derivative of ``expr`` with respect to the symbol (or ``der``/``integral``
    application) ``var``, every name being a real signal.

    The non-smooth functions differentiate to their derivative almost everywhere:
    ``d|u| = sign(u) du``, ``d sign(u) = 0``, ``d min(u, v) = Heaviside(v - u) du + ...``
    (``Heaviside(0) = 1/2``), ``d table(u) = TableSlope(u) du``; the impulses at switching
    points (sympy's ``DiracDelta``) are dropped. Every place that differentiates a model
    expression (chain rule, fault sensitivity, linearity checks) uses this, never
    ``sympy.diff`` on the plain symbols, whose ``Abs`` derivative is complex
    (``re(x)*Derivative(re(x), x)``...).

    Example:
        >>> x, y = sp.symbols("x y")
        >>> real_diff(sp.Abs(x) * y, x), real_diff(sp.Max(x, y), y)
        (y*sign(x), Heaviside(-x + y))
    """
    body, fwd, back = _realify(expr)
    v = fwd.get(var)
    if v is None:
        return sp.Integer(0)
    return _drop_impulses(sp.diff(body, v)).xreplace(back)


def time_derivative(expr: sp.Expr, constants: frozenset[str] = frozenset()) -> sp.Expr:
    """Return d/dt of ``expr`` by the chain rule; names in ``constants`` have zero derivative.

    Signals are symbols, their derivatives ``der(x)``, ``der(der(x))``...; ``integral(e)``
    differentiates to ``e``. Non-smooth functions differentiate as in :func:`real_diff`
    (``d|x|/dt = sign(x)*der(x)``, ``d table(x)/dt = TableSlope(x)*der(x)``).

    Example:
        >>> x, y = sp.symbols("x y")
        >>> time_derivative(x * y + der(x))
        x*der(y) + y*der(x) + der(der(x))
        >>> time_derivative(sp.Abs(x)), time_derivative(sp.Min(x, y))
        (der(x)*sign(x), der(x)*Heaviside(-x + y) + der(y)*Heaviside(x - y))
    """
    return _time_derivative(expr, frozenset(constants))


@functools.lru_cache(maxsize=4096)
def _time_derivative(expr: sp.Expr, constants: frozenset[str]) -> sp.Expr:
    """:func:`time_derivative`, memoised per process (a pure function of its arguments: the
    residual generator asks for the same derivative in every candidate sharing a step)."""
    body, _fwd, back = _realify(expr)
    result = sp.Integer(0)
    for sym in sorted(body.free_symbols, key=sp.default_sort_key):
        partial = sp.diff(body, sym)
        if partial == 0:
            continue
        app = back[sym]
        if isinstance(app, integral):
            rate = app.args[0]
        elif isinstance(app, der):
            rate = der(app)
        elif str(app) in constants:
            continue
        else:
            rate = der(app)
        result += _drop_impulses(partial).xreplace(back) * rate
    return result
