# SPDX-License-Identifier: Apache-2.0
"""Memo of the residual derivation's ``sympy.solve`` calls, per process (issue 22 item 3).

Profiling ``spacecraft-fdi residuals MODEL --mode structural`` (cProfile, residual cache off)
showed some 80 % of the CPU inside ``sympy.solve``, most of it in the ``simplify`` (and its
``trigsimp``/``factor``) that ``solve`` applies to every root: one closed form of a gyro
relation through the Euler equations took 1-2 s. And the same question comes back again and
again: every (residual equation, matching) candidate of an MSO solves its first matched
equations for the same unknowns from the same bodies, and every MSO holding that equation
does too (an MSO of a 13-equation model shares most of its equations with dozens of others).

So the two solves of ``residuals/generate.py`` go through this memo (and, by :func:`pure`,
the expansion of a candidate's residual over its denominator, the next cost): :func:`solve_one` (one
equation for one unknown, ``_solve``) and :func:`solve_linear` (a linear block jointly,
``_linear_block``). The key is the *input* expression (sympy expressions hash and compare by
structure) before the ``der``/``integral`` atoms are replaced by fresh dummies, the value the
roots after the way back: a hit returns exactly what the first computation returned, so a
residual derived with the memo is the residual derived without it (``test/residuals/
test_residuals_memo.py`` compares them). A computation interrupted by its time budget
(``spacecraft_fdi/budget.py`` raises into the thread) stores nothing; a solve that raised
(sympy's ``NotImplementedError``, ...) is stored as "no root", as the caller treats it.

The tables are bounded (:data:`MAX_ENTRIES`, emptied when full: a memo, never a leak in a
long-running node) and hold only sympy expressions: nothing is written to disk (the residual
cache, ``residuals/cache.py``, stores whole derivations across processes).

Example:
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> calls = []
    >>> def roots(body, var):
    ...     calls.append(1)
    ...     return sp.solve(body, var)
    >>> clear()
    >>> solve_one(2*x - y, x, roots), solve_one(2*x - y, x, roots), len(calls)
    ([y/2], [y/2], 1)
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    import sympy as sp

MAX_ENTRIES = 20000
"""Entries per table before it is emptied."""

T = TypeVar("T")

_ONE: dict[tuple[object, ...], object] = {}
_LINEAR: dict[tuple[object, ...], object] = {}
_STATS = {"hits": 0, "misses": 0}
_OFF: list[bool] = []


def _lookup(table: dict[tuple[object, ...], object], key: tuple[object, ...],
            compute: Callable[[], T]) -> T:
    if _OFF:
        return compute()
    if key in table:
        _STATS["hits"] += 1
        return table[key]  # type: ignore[return-value]
    _STATS["misses"] += 1
    value = compute()       # a budget interruption propagates: nothing stored
    if len(table) >= MAX_ENTRIES:
        table.clear()
    table[key] = value
    return value


def solve_one(body: sp.Expr, var: sp.Symbol,
              compute: Callable[[sp.Expr, sp.Symbol], list[sp.Expr]]) -> list[sp.Expr]:
    """``compute(body, var)`` (the roots of ``body = 0`` in ``var``), memoised."""
    return list(_lookup(_ONE, (body, var), lambda: tuple(compute(body, var))))


def solve_linear(bodies: Sequence[sp.Expr], syms: Sequence[sp.Symbol],
                 compute: Callable[[], T]) -> T:
    """``compute()`` (the joint solution of ``bodies = 0`` in ``syms``), memoised by
    ``(bodies, syms)``."""
    return _lookup(_LINEAR, (tuple(bodies), tuple(syms)), compute)


_DUMMIES: dict[object, object] = {}


def dummy(target: sp.Expr) -> sp.Dummy:
    """The one dummy ``d`` standing for ``target`` (``der(x)``) in the bodies solved for it:
    fresh dummies would make every key new. (Named ``d`` like the fresh ones; a dummy sorts
    by its name first, so the roots do not depend on which ``d`` it is.)"""
    import sympy as sp

    d = _DUMMIES.get(target)
    if d is None:
        d = _DUMMIES[target] = sp.Dummy("d")
    assert isinstance(d, sp.Dummy)
    return d


def stats() -> dict[str, int]:
    """Hits and misses since the last :func:`clear` (for the benchmark)."""
    return dict(_STATS)


_PURE: dict[tuple[object, ...], object] = {}


def pure(name: str, fn: Callable[..., T], *args: object) -> T:
    """``fn(*args)`` memoised by ``(name, args)``: for a pure function of sympy expressions
    (and hashable values) that the candidates repeat, such as the residual's expansion over
    its denominator (``_clear_denominator``)."""
    return _lookup(_PURE, (name, *args), lambda: fn(*args))


@contextmanager
def disabled() -> Iterator[None]:
    """Every solve computed afresh inside (the reference of the memo's test)."""
    _OFF.append(True)
    try:
        yield
    finally:
        _OFF.pop()


def clear() -> None:
    """Empty the tables (tests comparing with and without the memo)."""
    _ONE.clear()
    _LINEAR.clear()
    _PURE.clear()
    _STATS.update(hits=0, misses=0)


__all__ = ["MAX_ENTRIES", "clear", "disabled", "dummy", "pure", "solve_linear", "solve_one",
           "stats"]
