# SPDX-License-Identifier: Apache-2.0
"""Covering a command's ARRs within its budget (residuals/cover.py): every ARR gets its fast
form and its classifications first, then symbolic upgrades with the time left; the command's
own loops read the session's answers. Checked: the packaged thermal loop is covered whole
within a few seconds; what the library derives without a total is untouched; an upgrade is
all or nothing; the numeric classification differentiates the non-smooth functions (fast
forms are classified numerically, and ``abs``/``min`` made ``sympy.diff`` leave a
``Derivative`` that failed at ``f = 0``)."""

from __future__ import annotations

from pathlib import Path

import pytest
import sympy as sp

from spacecraft_fdi import budget
from spacecraft_fdi.analysis import analyze
from spacecraft_fdi.model import load_model
from spacecraft_fdi.residuals import generate as gen
from spacecraft_fdi.residuals.cover import cover
from spacecraft_fdi.residuals.generate import Residual, generate_residual
from spacecraft_fdi.residuals.sensitivity import classify_fault, numeric_sensitivity

ROOT = Path(__file__).resolve().parents[2]
THERMAL = ROOT / "config" / "models" / "thermal_loop.yaml"


def _arrs(model):
    return tuple(analyze(model, mode="structural", causality="mixed").arrs)


def _forget(model, arrs) -> None:
    """Drop these ARRs from the process cache (only these: other tests of the worker keep
    theirs), so that the session derives them."""
    for a in arrs:
        gen._CACHE.pop(gen._keyed(model, a)[1], None)


@pytest.mark.slow
def test_a_small_budget_covers_every_arr_and_the_loops_read_the_session() -> None:
    model = load_model(THERMAL)
    arrs = _arrs(model)
    _forget(model, arrs)
    # 12 s: the 18 fast forms and their classifications take ~3 s of CPU here, the rest
    # of the derivation share (9 s) upgrades some of them
    with budget.session(budget.TimeBudget.interactive(12.0)) as ses:
        done = cover(model, arrs)
        assert done.covered == len(arrs) == 18 and not done.missing
        assert done.fast + done.symbolic == 18
        for a in arrs:
            r = generate_residual(model, a)          # the session's answer, no new work
            assert r is generate_residual(model, a)
            assert r.derivation in ("fast", "symbolic")
            for f in model.faults:
                key = ("classify", id(r), f, model.faults, tuple(sorted(model.parameters)))
                assert ses.memo[key][0] is r         # classified by the cover already
                assert classify_fault(r, f, faults=model.faults,
                                      parameters=model.parameters) == ses.memo[key][1]
                if r.derivation == "fast":
                    assert ses.memo[key][1][1] in ("numeric", "symbolic")  # none: symbolic
    # what a command upgraded is symbolic and enters the process cache; fast forms never do
    assert all(v.derivation == "symbolic" for v in gen._CACHE.values())


def test_without_a_total_cover_does_nothing() -> None:
    model = load_model(THERMAL)
    with budget.session(budget.TimeBudget()) as ses:
        done = cover(model, _arrs(model))
        assert (done.covered, done.fast, done.symbolic, done.missing) == (0, 0, 0, [])
        assert not ses.memo


def test_an_upgrade_not_accepted_keeps_the_fast_form() -> None:
    model = load_model(THERMAL)
    arr = _arrs(model)[0]
    _forget(model, [arr])
    with budget.session(budget.TimeBudget.interactive(40.0)) as ses:
        fast = gen.session_fast(model, arr, 5.0)
        assert fast is not None and fast.derivation == "fast"
        assert gen.session_symbolic(model, arr, 10.0, accept=lambda r: False) == (None, False)
        assert generate_residual(model, arr) is fast
        assert gen._keyed(model, arr)[1] not in gen._CACHE
        up, timed_out = gen.session_symbolic(model, arr, 10.0)
        assert up is not None and up.derivation == "symbolic" and not timed_out
        assert generate_residual(model, arr) is up
        assert any(v is up for v in ses.memo.values())


def test_numeric_classification_of_non_smooth_functions() -> None:
    y, u, f = sp.symbols("y u f")
    both = {"y": (-2.0, 2.0), "u": (-2.0, 2.0)}          # ranges of either sign
    cases = {sp.Abs(y + f) - sp.Abs(y): ("direct", "modulated"),   # d/df = sign(y)
             sp.Min(u, y + f) - sp.Min(u, y): ("modulated", "modulated"),
             sp.Abs(u) * (y + f) - sp.Abs(u) * y: ("modulated", "modulated"),
             sp.Max(u, 3) + (y + f) - y - sp.Max(u, 3): ("direct", "direct")}
    for expr, (positive, signed) in cases.items():
        r = Residual("R", (), ("f",), "E", (), fault_expr=expr, expr=sp.Integer(0))
        assert numeric_sensitivity(r, "f", faults=("f",)) == positive, expr
        assert numeric_sensitivity(r, "f", faults=("f",), ranges=both) == signed, expr


def test_a_fast_form_beyond_the_filter_says_a_larger_budget_may_help() -> None:
    from spacecraft_fdi.residuals.generate import beyond_filter_why

    base = dict(id="R", equations=(), faults=(), residual_equation="E", steps=(),
                fault_expr=sp.Integer(0), expr=sp.Integer(0))
    sym = beyond_filter_why(Residual(**base), 3, 2)
    fast = beyond_filter_why(Residual(**base, derivation="fast"), 3, 2)
    assert sym == "needs a derivative of order 3, beyond the state-variable filter (order <= 2)"
    assert fast.startswith(sym) and "time budget (--time-budget)" in fast
