# SPDX-License-Identifier: Apache-2.0
"""Non-smooth functions and lookup tables of the model language, as sympy functions.

The model language (``model/expr.py``) writes ``table(x, [x0, x1, ...], [y0, y1, ...])``: a
piecewise-linear lookup table, breakpoints ``x0 < x1 < ...`` strictly increasing, held constant
outside ``[x0, xn]`` (the way Modelica's ``CombiTable1Ds`` extrapolates with ``HoldLastPoint``
and :func:`numpy.interp` evaluates). In sympy it is :class:`Table` ``(x, Tuple(xs), Tuple(ys))``;
its derivative with respect to ``x`` is :class:`TableSlope` with the same arguments, the slope of
the segment holding ``x`` (0 outside the breakpoints; at a breakpoint the right-hand segment's).

Everything numeric about them is here, once: :func:`table_value` and :func:`table_slope`
evaluate one point, :func:`table_numpy` / :func:`slope_numpy` arrays. Evaluators (the residual
evaluator, the model-driven simulator) map the two classes by name to these functions; nothing
is lambdified from text.

Example:
    >>> table_value(0.5, (0.0, 1.0), (0.0, 10.0)), table_value(2.0, (0.0, 1.0), (0.0, 10.0))
    (5.0, 10.0)
    >>> table_slope(0.5, (0.0, 1.0), (0.0, 10.0)), table_slope(-1.0, (0.0, 1.0), (0.0, 10.0))
    (10.0, 0.0)
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import sympy as sp

MAX_TABLE_POINTS = 10000
"""Most breakpoints one lookup table may have."""


def check_table(xs: Sequence[float], ys: Sequence[float]) -> str | None:
    """Return why ``(xs, ys)`` is not a valid table, or ``None`` when it is."""
    if len(xs) != len(ys):
        return f"table has {len(xs)} breakpoints but {len(ys)} values"
    if len(xs) < 2:
        return "table needs at least 2 breakpoints"
    if len(xs) > MAX_TABLE_POINTS:
        return f"table has {len(xs)} breakpoints (at most {MAX_TABLE_POINTS})"
    for seq, what in ((xs, "breakpoint"), (ys, "value")):
        for v in seq:
            if not math.isfinite(v):
                return f"table {what} {v} is not a finite number"
    for a, b in itertools.pairwise(xs):
        if not b > a:
            return f"table breakpoints must be strictly increasing ({a} then {b})"
    return None


def table_value(x: float, xs: Sequence[float], ys: Sequence[float]) -> float:
    """Piecewise-linear interpolation of ``ys`` over ``xs`` at ``x``, held outside."""
    if x != x:
        return math.nan
    if x <= xs[0]:
        return float(ys[0])
    if x >= xs[-1]:
        return float(ys[-1])
    i = bisect.bisect_right(xs, x) - 1
    t = (x - xs[i]) / (xs[i + 1] - xs[i])
    return float(ys[i] + t * (ys[i + 1] - ys[i]))


def table_slope(x: float, xs: Sequence[float], ys: Sequence[float]) -> float:
    """d table / dx at ``x``: the segment's slope, 0 outside ``[xs[0], xs[-1])``."""
    if x != x:
        return math.nan
    if x < xs[0] or x >= xs[-1]:
        return 0.0
    i = bisect.bisect_right(xs, x) - 1
    return float((ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]))


def table_numpy(x: Any, xs: Sequence[float], ys: Sequence[float]) -> Any:
    """Array form of :func:`table_value`."""
    return np.interp(x, np.asarray(xs, float), np.asarray(ys, float))


def slope_numpy(x: Any, xs: Sequence[float], ys: Sequence[float]) -> Any:
    """Array form of :func:`table_slope`."""
    xa = np.asarray(xs, float)
    slopes = np.append(np.diff(np.asarray(ys, float)) / np.diff(xa), 0.0)
    x = np.asarray(x, float)
    i = np.clip(np.searchsorted(xa, x, side="right") - 1, 0, len(xa) - 1)
    out = np.where((x < xa[0]) | (x >= xa[-1]), 0.0, slopes[i])
    return np.where(np.isnan(x), np.nan, out)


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
