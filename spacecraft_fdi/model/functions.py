# SPDX-License-Identifier: Apache-2.0
"""Non-smooth functions and lookup tables of the model language, as sympy functions.

The model language (``model/expr.py``) writes ``table(x, [x0, x1, ...], [y0, y1, ...])``: a
piecewise-linear lookup table, breakpoints ``x0 < x1 < ...`` strictly increasing, held constant
outside ``[x0, xn]`` (the way Modelica's ``CombiTable1Ds`` extrapolates with ``HoldLastPoint``
and :func:`numpy.interp` evaluates). In sympy it is :class:`Table` ``(x, TableData(xs),
TableData(ys))`` (each list one atom, read with :func:`table_points`); its derivative with
respect to ``x`` is :class:`TableSlope` with the same arguments, the slope of the segment
holding ``x`` (0 outside the breakpoints; at a breakpoint the right-hand segment's).

Everything numeric about them is in :mod:`spacecraft_fdi.model.tables` (no sympy), once:
:func:`table_value` and :func:`table_slope` evaluate one point, :func:`table_numpy` /
:func:`slope_numpy` arrays (re-exported here). Evaluators (the residual evaluator, the
model-driven simulator) map the two classes by name to these functions; nothing is lambdified
from text.

Example:
    >>> table_value(0.5, (0.0, 1.0), (0.0, 10.0)), table_value(2.0, (0.0, 1.0), (0.0, 10.0))
    (5.0, 10.0)
    >>> table_slope(0.5, (0.0, 1.0), (0.0, 10.0)), table_slope(-1.0, (0.0, 1.0), (0.0, 10.0))
    (10.0, 0.0)
    >>> x = sp.Symbol("x")
    >>> make_table(x, (0, 1), (0, 10)), make_table(x, range(10), range(10))
    (Table(x, (0.0, 1.0), (0.0, 10.0)), Table(x; 10 points))
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from spacecraft_fdi.model.tables import (
    MAX_TABLE_POINTS,
    check_table,
    slope_numpy,
    table_numpy,
    table_slope,
    table_value,
)

__all__ = ["MAX_TABLE_POINTS", "Table", "TableData", "TableSlope", "check_table", "clip",
           "make_table", "slope_numpy", "table_numpy", "table_points", "table_slope",
           "table_value"]


class TableData(sp.Atom):
    """The breakpoints or the values of a table: one sympy atom holding a tuple of floats.

    An atom, not a ``Tuple`` of ``Float``: sympy walks every argument of an expression in
    each ``atoms``/``xreplace``/``has``, and a 10000-point table as 20000 ``Float`` nodes made
    residual generation take minutes. Evaluators read the numbers with :func:`table_points`.
    Printed (``str`` and the code printers) as a tuple literal."""

    is_number = False
    is_commutative = True

    def __new__(cls, values: Sequence[float] | sp.Tuple) -> TableData:
        vals = values.args if isinstance(values, sp.Tuple) else values
        obj = super().__new__(cls)
        obj.values = tuple(float(v) for v in vals)
        return obj

    values: tuple[float, ...]

    def _hashable_content(self) -> tuple[tuple[float, ...]]:
        return (self.values,)

    def __getnewargs__(self) -> tuple[tuple[float, ...]]:
        return (self.values,)

    def _literal(self, *_printer: object) -> str:
        return "(" + ", ".join(repr(v) for v in self.values) + ("," if len(self.values) == 1
                                                                else "") + ")"

    _sympystr = _pythoncode = _numpycode = _lambdacode = _mpmathcode = _literal

    def __len__(self) -> int:
        return len(self.values)


def table_points(table: sp.Basic) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(breakpoints, values)`` of a :class:`Table` or :class:`TableSlope`, as floats."""
    return table.args[1].values, table.args[2].values


def _data(xs: sp.Basic, ys: sp.Basic) -> tuple[TableData, TableData]:
    return (xs if isinstance(xs, TableData) else TableData(xs),
            ys if isinstance(ys, TableData) else TableData(ys))


SHOW_TABLE_POINTS = 6
"""``str()`` of a :class:`Table` lists its points up to this many, else only their number."""


def _short(self: sp.Function, printer: sp.printing.str.StrPrinter) -> str:
    n = len(self.args[1])
    name = type(self).__name__
    if n <= SHOW_TABLE_POINTS:
        return f"{name}({', '.join(printer.doprint(a) for a in self.args)})"
    return f"{name}({printer.doprint(self.args[0])}; {n} points)"


class TableSlope(sp.Function):
    """``TableSlope(x, xs, ys)``: the slope of :class:`Table` at ``x`` (piecewise constant)."""

    nargs = 3
    _sympystr = _short

    @classmethod
    def eval(cls, x: sp.Expr, xs: sp.Basic, ys: sp.Basic) -> sp.Expr | None:
        if not (isinstance(xs, TableData) and isinstance(ys, TableData)):
            return cls(x, *_data(xs, ys))
        if x.is_Number:
            return sp.Float(table_slope(float(x), xs.values, ys.values))
        return None

    def fdiff(self, argindex: int = 1) -> sp.Expr:
        if argindex == 1:
            return sp.Integer(0)  # piecewise constant (Dirac at breakpoints ignored)
        raise sp.ArgumentIndexError(self, argindex)

    def _eval_derivative(self, s: sp.Symbol) -> sp.Expr:
        # the breakpoints and values are constants: only x carries a derivative
        return self.fdiff(1) * self.args[0].diff(s)


class Table(sp.Function):
    """``Table(x, xs, ys)``: the model language's ``table(x, [xs], [ys])``; ``xs``, ``ys`` are
    :class:`TableData` (a ``Tuple`` or a sequence given is converted)."""

    nargs = 3
    _sympystr = _short

    @classmethod
    def eval(cls, x: sp.Expr, xs: sp.Basic, ys: sp.Basic) -> sp.Expr | None:
        if not (isinstance(xs, TableData) and isinstance(ys, TableData)):
            return cls(x, *_data(xs, ys))
        if x.is_Number:
            return sp.Float(table_value(float(x), xs.values, ys.values))
        return None

    def fdiff(self, argindex: int = 1) -> sp.Expr:
        if argindex == 1:
            return TableSlope(*self.args)
        raise sp.ArgumentIndexError(self, argindex)

    def _eval_derivative(self, s: sp.Symbol) -> sp.Expr:
        # the breakpoints and values are constants: only x carries a derivative
        return self.fdiff(1) * self.args[0].diff(s)


def make_table(x: sp.Expr, xs: Sequence[float], ys: Sequence[float]) -> sp.Expr:
    """Return ``Table(x, xs, ys)`` after :func:`check_table` (``ValueError`` naming the fault)."""
    reason = check_table(xs, ys)
    if reason is not None:
        raise ValueError(reason)
    return Table(x, TableData(xs), TableData(ys))


def clip(x: sp.Expr, lo: sp.Expr, hi: sp.Expr) -> sp.Expr:
    """``clip(x, lo, hi)`` = ``min(max(x, lo), hi)`` (saturation)."""
    return sp.Min(sp.Max(x, lo), hi)
