"""The model's expression language: parsed with a whitelist, never evaluated as Python.

An equation is one equality ``left = right`` of arithmetic on numbers and names:
``+ - * / **``, unary minus, parentheses, ``der(x)`` (the time derivative of the signal ``x``)
and the functions in :data:`FUNCTIONS`. The text is parsed with :mod:`ast`, every node is checked
against the whitelist, and the tree is turned into a :mod:`sympy` expression node by node.

In the sympy form every name is a ``sympy.Symbol`` and ``der(x)`` is the undefined function
:data:`der` applied to ``Symbol('x')``; ``der(der(x))`` is a second derivative. Integrals, which
residual generation introduces, use :data:`integral`.

Example:
    >>> left, right = parse_equality("Ix*der(wx) + (Iz - Iy)*wy*wz = -der(hx)")
    >>> sorted(str(s) for s in (left - right).free_symbols)
    ['Ix', 'Iy', 'Iz', 'hx', 'wx', 'wy', 'wz']
    >>> derivative_names(left - right)
    frozenset({'hx', 'wx'})
"""

from __future__ import annotations

import ast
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
    try:
        tree = ast.parse(stripped, mode="eval")
    except SyntaxError as exc:
        # Python reports offset 0 for an error at the end of the text ("x +")
        col = offset + lead + (exc.offset or len(stripped) + 1)
        raise ExprSyntaxError(f"syntax error: {exc.msg}", col) from None
    return _convert(tree.body, offset + lead)


def parse_equality(text: str) -> tuple[sp.Expr, sp.Expr]:
    """Parse ``left = right`` into two sympy expressions."""
    left, right, right_offset = split_equality(text)
    return parse_side(left, offset=0), parse_side(right, offset=right_offset)


def _convert(node: ast.AST, offset: int) -> sp.Expr:
    col = offset + getattr(node, "col_offset", 0) + 1
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise ExprSyntaxError(f"only numbers are allowed as constants, not {node.value!r}", col)
        return sp.Integer(node.value) if isinstance(node.value, int) else sp.Float(node.value)
    if isinstance(node, ast.Name):
        if node.id in FUNCTIONS or node.id in ("der", "integral"):
            raise ExprSyntaxError(f"'{node.id}' is a function and needs arguments", col)
        return sp.Symbol(node.id)
    if isinstance(node, ast.BinOp):
        op = _BINOPS.get(type(node.op))
        if op is None:
            raise ExprSyntaxError(f"operator {type(node.op).__name__} is not allowed", col)
        return op(_convert(node.left, offset), _convert(node.right, offset))
    if isinstance(node, ast.UnaryOp):
        if isinstance(node.op, ast.USub):
            return -_convert(node.operand, offset)
        if isinstance(node.op, ast.UAdd):
            return _convert(node.operand, offset)
        raise ExprSyntaxError(f"unary operator {type(node.op).__name__} is not allowed", col)
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise ExprSyntaxError("only named functions can be called", col)
        if node.keywords:
            raise ExprSyntaxError(f"{node.func.id}() takes no keyword arguments", col)
        name = node.func.id
        args = [_convert(a, offset) for a in node.args]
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
            return der(args[0])
        func = FUNCTIONS.get(name)
        if func is None:
            allowed = ", ".join(sorted([*FUNCTIONS, "der"]))
            raise ExprSyntaxError(f"unknown function '{name}' (allowed: {allowed})", col)
        try:
            return func(*args)
        except TypeError:
            raise ExprSyntaxError(f"wrong number of arguments for {name}()", col) from None
    raise ExprSyntaxError(f"{type(node).__name__} is not allowed in a model expression", col)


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
