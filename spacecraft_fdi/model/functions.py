# SPDX-License-Identifier: Apache-2.0
"""Non-smooth functions and lookup tables of the model language, as sympy functions.

The model language (``model/expr.py``) writes ``table(x, [x0, x1, ...], [y0, y1, ...])``: a
piecewise-linear lookup table, breakpoints ``x0 < x1 < ...`` strictly increasing, held constant
outside ``[x0, xn]`` (the way Modelica's ``CombiTable1Ds`` extrapolates with ``HoldLastPoint``
and :func:`numpy.interp` evaluates). In sympy it is :class:`Table` ``(x, Tuple(xs), Tuple(ys))``;
its derivative with respect to ``x`` is :class:`TableSlope` with the same arguments, the slope of
the segment holding ``x`` (0 outside the breakpoints; at a breakpoint the right-hand segment's).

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

__all__ = ["MAX_TABLE_POINTS", "Table", "TableSlope", "check_table", "clip", "make_table",
           "slope_numpy", "table_numpy", "table_slope", "table_value"]


def _floats(t: sp.Basic) -> tuple[float, ...]:
    return tuple(float(v) for v in t.args)


class TableSlope(sp.Function):
    """``TableSlope(x, xs, ys)``: the slope of :class:`Table` at ``x`` (piecewise constant)."""

    nargs = 3

    @classmethod
    def eval(cls, x: sp.Expr, xs: sp.Tuple, ys: sp.Tuple) -> sp.Expr | None:
        if x.is_Number:
            return sp.Float(table_slope(float(x), _floats(xs), _floats(ys)))
        return None

    def fdiff(self, argindex: int = 1) -> sp.Expr:
        if argindex == 1:
            return sp.Integer(0)  # piecewise constant (Dirac at breakpoints ignored)
        raise sp.ArgumentIndexError(self, argindex)

    def _eval_derivative(self, s: sp.Symbol) -> sp.Expr:
        # the breakpoints and values are constants: only x carries a derivative
        return self.fdiff(1) * self.args[0].diff(s)


class Table(sp.Function):
    """``Table(x, Tuple(xs), Tuple(ys))``: the model language's ``table(x, [xs], [ys])``."""

    nargs = 3

    @classmethod
    def eval(cls, x: sp.Expr, xs: sp.Tuple, ys: sp.Tuple) -> sp.Expr | None:
        if x.is_Number:
            return sp.Float(table_value(float(x), _floats(xs), _floats(ys)))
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
    return Table(x, sp.Tuple(*(sp.Float(v) for v in xs)), sp.Tuple(*(sp.Float(v) for v in ys)))


def clip(x: sp.Expr, lo: sp.Expr, hi: sp.Expr) -> sp.Expr:
    """``clip(x, lo, hi)`` = ``min(max(x, lo), hi)`` (saturation)."""
    return sp.Min(sp.Max(x, lo), hi)
