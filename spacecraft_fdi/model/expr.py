# SPDX-License-Identifier: Apache-2.0
"""The model's expression language: parsed with a whitelist, never evaluated as Python.

An equation is one equality ``left = right`` of arithmetic on numbers and names:
``+ - * / **``, unary minus, parentheses, ``der(x)`` (the time derivative of the signal ``x``)
and the functions in :data:`FUNCTIONS`. The text is parsed with :mod:`ast`, every node is checked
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
import math
from collections.abc import Callable

import sympy as sp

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
}
"""Functions allowed in model expressions, by name, with their arity checked by sympy."""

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
    if len(stripped) > MAX_EXPR_CHARS:
        raise ExprSyntaxError(f"expression longer than {MAX_EXPR_CHARS} characters "
                              f"({len(stripped)})", offset + lead + MAX_EXPR_CHARS + 1)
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
    if len(text) > MAX_EXPR_CHARS:
        raise ExprSyntaxError(f"equation longer than {MAX_EXPR_CHARS} characters ({len(text)})",
                              MAX_EXPR_CHARS + 1)
    left, right, right_offset = split_equality(text)
    return parse_side(left, offset=0), parse_side(right, offset=right_offset)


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
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise ExprSyntaxError("only named functions can be called", col)
        if node.keywords:
            raise ExprSyntaxError(f"{node.func.id}() takes no keyword arguments", col)
        name = node.func.id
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
        func = FUNCTIONS.get(name)
        if func is None:
            allowed = ", ".join(sorted([*FUNCTIONS, "der"]))
            raise ExprSyntaxError(f"unknown function '{name}' (allowed: {allowed})", col)
        value = None
        values = [c[1] for c in converted]
        if values and all(v is not None for v in values):
            try:
                value = _float_op(_FLOAT_FUNCTIONS[name], values, f"'{_text(node)}'", col)
            except TypeError:
                raise ExprSyntaxError(f"wrong number of arguments for {name}()", col) from None
        try:
            return func(*args), value
        except TypeError:
            raise ExprSyntaxError(f"wrong number of arguments for {name}()", col) from None
    raise ExprSyntaxError(f"{type(node).__name__} is not allowed in a model expression", col)


_SYMPY_FLOAT: dict[type, Callable[..., float]] = {
    sp.sin: math.sin, sp.cos: math.cos, sp.tan: math.tan, sp.asin: math.asin,
    sp.acos: math.acos, sp.atan: math.atan, sp.atan2: math.atan2, sp.sinh: math.sinh,
    sp.cosh: math.cosh, sp.tanh: math.tanh, sp.exp: math.exp, sp.log: math.log, sp.Abs: abs,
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
        if not sub.free_symbols:
            if not isinstance(sub, sp.Number):
                _sympy_value(sub, col)
            continue
        stack.extend(sub.args)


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


def time_derivative(expr: sp.Expr, constants: frozenset[str] = frozenset()) -> sp.Expr:
    """Return d/dt of ``expr`` by the chain rule; names in ``constants`` have zero derivative.

    Signals are symbols, their derivatives ``der(x)``, ``der(der(x))``...; ``integral(e)``
    differentiates to ``e``.

    Example:
        >>> x, y = sp.symbols("x y")
        >>> time_derivative(x * y + der(x))
        x*der(y) + y*der(x) + der(der(x))
    """
    ders = {app: sp.Dummy("D") for app in expr.atoms(der)}
    ints = {app: sp.Dummy("I") for app in expr.atoms(integral)}
    # xreplace works top-down: der(der(x)) is replaced whole, before its inner der(x).
    body = expr.xreplace({**ders, **ints})
    back = {dummy: app for app, dummy in {**ders, **ints}.items()}
    result = sp.Integer(0)
    for sym in body.free_symbols:
        partial = sp.diff(body, sym)
        if partial == 0:
            continue
        if sym in back:
            app = back[sym]
            rate = app.args[0] if isinstance(app, integral) else der(app)
        elif str(sym) in constants:
            continue
        else:
            rate = der(sym)
        result += partial.xreplace(back) * rate
    return result
