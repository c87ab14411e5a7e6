# SPDX-License-Identifier: Apache-2.0
"""Covering a command's ARRs within its time budget: every ARR first, the best form after.

Issue 22 item 3 asks that ``residuals --mode structural`` and ``select --criterion strong``
finish within 60 s on any model of up to 30 equations and fall back to numeric work when
the symbolic step runs out. Deriving ARR by ARR, symbolic first, spent the budget on the
first few: within the default 40 s the symbolic derivation reached 56 of the power model's
888 MSOs, 32 of the probe's 55, and the fast form (``residuals/generate.py``, "Fast form")
only had what was left. Yet the fast form derives all 168 skewed-gyro MSOs in ~17 s of CPU
and classifies them numerically in ~7 s, the probe's 55 in ~10 s, the thermal loop's 18 in
~3 s. So a command that derives a whole ARR set (the structural analysis'
``resolve_arrs``, the strong selection's ``strong_sensitivity``) calls :func:`cover` first:

1. **Cover**: each ARR in order gets its fast form (``fast_s`` each) and every model fault
   its numeric classification (``residuals/sensitivity.py``), until the budget's derivation
   share (``fast_share``) is spent; an ARR reached after it is skipped with that reason,
   as before. An ARR the process cache already holds (symbolic) is taken as it is. The
   fast form takes the first buildable candidate, which may need a derivative beyond the
   state-variable filter; the symbolic derivation ranks the candidates.
2. **Upgrade**: with what is left of the same share, the ARRs are derived symbolically in
   order, those without a usable fast form first (what only ``sympy.solve`` solves, or a
   fast form beyond the filter), each within :data:`UPGRADE_FIRST_S`, then those that ran
   out again within ``residual_s``, then those still without a usable residual within
   what is left of the share; a symbolic residual replaces
   the fast form once all its faults are classified (symbolically while the symbolic
   share lasts, numerically after) and none of them had to be left ``unclassified``, so
   an ARR is never left half upgraded. A symbolic refusal keeps the fast form; where
   there was none, it is the ARR's reason.

The command's own loop then asks :func:`~spacecraft_fdi.residuals.generate.
generate_residual` and :func:`~spacecraft_fdi.residuals.sensitivity.classify_fault` again
and gets the session's answers (``budget.Session.memo``) for free. Without a finite total
(the library: fdi_node, replay, calibration) :func:`cover` does nothing: those derive the
symbolic residuals the thresholds were calibrated on, unbounded as before. On a small model
the upgrade reaches every ARR and the command's results are the symbolic ones, as without
a budget; on a large one every ARR still gets a residual, in the fast form where time ran
out (bench/bench_budgets.py).

Example:
    >>> from spacecraft_fdi import budget
    >>> from spacecraft_fdi.analysis.result import Arr
    >>> from spacecraft_fdi.model import load_model
    >>> m = load_model()
    >>> arr = Arr("ARR8", ("C2", "C5", "C16"), ("f2", "f_theta"), ())
    >>> with budget.session(budget.TimeBudget.interactive(40.0)):
    ...     done = cover(m, [arr])
    ...     (done.covered, done.symbolic, done.fast)
    (1, 1, 0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from spacecraft_fdi import budget
from spacecraft_fdi.errors import ResidualError

if TYPE_CHECKING:
    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.model.model import Model
    from spacecraft_fdi.residuals.generate import Residual


UPGRADE_FIRST_S = 2.0
"""s: one ARR's symbolic derivation in the upgrade's first round (then ``residual_s``)."""


@dataclass
class Coverage:
    """What :func:`cover` did (counts of ARRs)."""

    covered: int = 0
    """ARRs with a residual in the session (fast or symbolic)."""
    symbolic: int = 0
    """Of them, symbolic (taken from the process cache or upgraded)."""
    fast: int = 0
    """Of them, still in the fast form."""
    missing: list[str] = field(default_factory=list)
    """ARR ids left without a residual (no candidate, or the share spent)."""


def cover(model: Model, arrs: Sequence[Arr]) -> Coverage:
    """Give every ARR of ``arrs`` a residual within the session's budget (module docstring):
    fast forms first, symbolic upgrades with the time left. A no-op (empty counts) without
    a finite total."""
    from spacecraft_fdi.residuals.generate import (
        DEFAULT_FILTER_ORDER,
        order_of,
        session_fast,
        session_symbolic,
    )

    ses = budget.current()
    done = Coverage()
    if not math.isfinite(ses.budget.total_s) or not arrs:
        return done
    best: dict[str, Residual | None] = {}
    with budget.task("residuals, fast forms", len(arrs)) as step:
        for k, a in enumerate(arrs):
            step(k, a.id)
            left = ses.fast_remaining()
            if left <= 0:
                break
            try:
                r = session_fast(model, a, max(min(ses.budget.fast_s, left), 1e-3))
            except ResidualError:          # not overdetermined: no budget derives it
                continue
            best[a.id] = r
            if r is not None:
                _classify_all(model, r)
    # first what has no usable residual: no fast form, or one beyond the state-variable
    # filter (the first buildable candidate; the symbolic derivation ranks them)
    limit = DEFAULT_FILTER_ORDER - 1
    usable = {i for i, r in best.items() if r is not None and order_of(r) <= limit}
    fast = [a for a in arrs if (r := best.get(a.id)) is not None and r.derivation == "fast"]
    order = [a for a in arrs if a.id in best and best[a.id] is None] + \
        [a for a in fast if a.id not in usable] + [a for a in fast if a.id in usable]

    def complete(r: Residual) -> bool:
        return all(how != "unclassified" for how in _classify_all(model, r))

    # three rounds: a short limit for every ARR first, so that a few slow ones cannot take
    # the time of many quick ones; then the ARR's own limit for those that ran out (what
    # the first round solved stays memoised: residuals/memo.py); then what is left of the
    # share for those still without a usable residual (the probe's MSO51 needs ~16 s)
    rounds = dict.fromkeys((min(UPGRADE_FIRST_S, ses.budget.residual_s),
                            ses.budget.residual_s, math.inf))
    for seconds in rounds:
        if math.isinf(seconds):
            order = [a for a in order if a.id not in usable]
        again: list[Arr] = []
        with budget.task(f"residuals, symbolic forms ({seconds:g} s each)"
                         if math.isfinite(seconds) else "residuals, symbolic forms (the rest)",
                         len(order)) as step:
            for k, a in enumerate(order):
                step(k, a.id)
                left = ses.fast_remaining()
                if left <= 0:
                    break
                r, timed_out = session_symbolic(model, a, max(min(seconds, left), 1e-3),
                                                accept=complete)
                if r is not None:
                    best[a.id] = r
                    if order_of(r) <= limit:
                        usable.add(a.id)
                elif timed_out:
                    again.append(a)
        order = again
    for a in arrs:
        r = best.get(a.id)
        if r is None:
            done.missing.append(a.id)
            continue
        done.covered += 1
        if r.derivation == "fast":
            done.fast += 1
        else:
            done.symbolic += 1
    return done


def _classify_all(model: Model, r: Residual) -> list[str]:
    """Classify every model fault in ``r`` (remembered by the session); the methods."""
    from spacecraft_fdi.residuals.sensitivity import classify_fault

    return [classify_fault(r, f, faults=model.faults, parameters=model.parameters)[1]
            for f in model.faults]
