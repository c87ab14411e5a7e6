# SPDX-License-Identifier: Apache-2.0
"""Lookup tables of the model language, numerically: no sympy here.

``table(x, [x0, x1, ...], [y0, y1, ...])`` interpolates linearly between breakpoints
``x0 < x1 < ...`` and holds the end values outside ``[x0, xn]`` (as :func:`numpy.interp`, and
Modelica's ``CombiTable1Ds`` with ``HoldLastPoint``); its slope is that of the segment holding
``x`` (the right-hand one at a breakpoint, 0 outside). :func:`table_value` and
:func:`table_slope` evaluate one point, :func:`table_numpy` / :func:`slope_numpy` arrays.
The sympy classes built on them are in :mod:`spacecraft_fdi.model.functions`; this module is
what evaluators import, so that a pipeline loaded from the residual cache runs without sympy.

Example:
    >>> table_value(0.5, (0.0, 1.0), (0.0, 10.0)), table_slope(0.5, (0.0, 1.0), (0.0, 10.0))
    (5.0, 10.0)
    >>> check_table((0.0, 0.0), (1.0, 2.0))
    'table breakpoints must be strictly increasing (0.0 then 0.0)'
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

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
