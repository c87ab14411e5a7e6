# SPDX-License-Identifier: Apache-2.0
"""The fast form of a residual (residuals/generate.py, "Fast form"; docs/residuals.md "Time
budgets"): what a command with a time budget derives once the symbolic share is spent. The
same passes without ``sympy.solve``, simplification or expansion, the first buildable
candidate taken. Checked here: where it picks the symbolic derivation's candidate it is the
same residual (equal at random points); it never enters the process cache; what only sympy
can solve is a timeout naming the fast form, never "no residual"; and the depth-first
matching enumeration gives the matchings in the order the product filter did."""

from __future__ import annotations

import itertools
import random
from pathlib import Path
from typing import Any

import pytest
import sympy as sp

from spacecraft_fdi import budget
from spacecraft_fdi.analysis import analyze
from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.errors import ResidualTimeout
from spacecraft_fdi.model import load_model, model_from_dict
from spacecraft_fdi.model.expr import der, integral
from spacecraft_fdi.residuals import generate as gen
from spacecraft_fdi.residuals.generate import generate_residual, substitute_parameters

ROOT = Path(__file__).resolve().parents[2]
POWER = ROOT / "test" / "data" / "power_subsystem.yaml"


def _spin() -> None:
    n = 0
    while True:
        n += 1


def _shape(r: Any) -> tuple[object, ...]:
    return (r.residual_equation, tuple((s.equation, s.variable, s.how) for s in r.steps))


def _value(expr: sp.Expr, point: dict[str, float], rng: random.Random) -> complex:
    atoms = {a: sp.Float(rng.uniform(0.5, 2.0)) for a in
             sorted(expr.atoms(der) | expr.atoms(integral), key=str)}
    e = expr.xreplace(atoms)
    return complex(e.xreplace({s: sp.Float(point.setdefault(str(s), rng.uniform(0.5, 2.0)))
                               for s in e.free_symbols}).evalf())


@pytest.mark.slow
def test_where_the_fast_form_picks_the_symbolic_candidate_it_is_the_same_residual() -> None:
    """The first 20 power-subsystem MSOs (algebraic, with integrals, loops): every fast form
    whose residual equation and steps are the symbolic derivation's evaluates to the same
    value at random points (the symbolic one is simplified and expanded, the fast one not).
    The others take another candidate: the fast form takes the first buildable one, the
    symbolic derivation the cheapest of several."""
    m = load_model(POWER)
    arrs = analyze(m, mode="structural", causality="mixed").arrs[:20]
    same = 0
    for a in arrs:
        sym = generate_residual(m, a)
        fast = gen._generate_fast(m, a, [m.equation(e) for e in a.equations])
        assert fast.derivation == "fast" and sym.derivation == "symbolic"
        assert not gen._numerically_zero(fast.expr), a.id
        if _shape(fast) != _shape(sym) or sym.loops:
            continue
        same += 1
        rng = random.Random(a.id)
        for _ in range(3):
            point: dict[str, float] = {}
            state = rng.getstate()
            v_sym = _value(substitute_parameters(sym.expr, m.parameters), point, rng)
            rng.setstate(state)
            v_fast = _value(substitute_parameters(fast.expr, m.parameters), point, rng)
            assert abs(v_fast - v_sym) <= 1e-9 * max(1.0, abs(v_sym)), (a.id, v_fast, v_sym)
    assert same >= 4, same          # 5 of the 20 when written (the rest: another candidate)


def test_a_fast_form_stays_in_its_session_and_never_reaches_the_process_cache() -> None:
    m = load_model()
    arr = Arr("ARRF", ("C2", "C5", "C16"), ("f2", "f_theta"), ())
    gen._CACHE.clear()
    with budget.session(budget.TimeBudget(total_s=1e3, symbolic_share=1e-12)) as ses:
        budget.attempt(0.01, "burn", _spin)
        r = generate_residual(m, arr)
        assert r.derivation == "fast"
        assert generate_residual(m, arr) is r            # the session remembers it
    assert any("ARRF: fast form" in n for n in ses.notes)
    again = generate_residual(m, arr)
    assert again.derivation == "symbolic"
    assert str(again.expr) == "g2 + w0 - der(theta_u)"


def test_what_only_sympy_solves_is_a_timeout_naming_the_fast_form() -> None:
    """``y1 = exp(x)``, ``y2 = der(der(x))``: sympy computes ``x = log(y1)`` and the residual
    ``y2 - der(der(log(y1)))`` by the chain rule; the fast form keeps the exponential for
    Newton, and a loop unknown cannot be differentiated, so it has no candidate. That must
    read as a timeout (a larger budget derives it), never as an ARR without a residual."""
    m = model_from_dict({
        "name": "exp_sensor",
        "signals": {"unknown": ["x"], "measured": ["y1", "y2"], "inputs": []},
        "faults": ["f1", "f2"],
        "equations": [{"id": "E1", "lhs": "y1", "expr": "y1 = exp(x) + f1"},
                      {"id": "E2", "lhs": "y2", "expr": "y2 = der(der(x)) + f2"}]})
    arr = Arr("MSO1", ("E1", "E2"), ("f1", "f2"), ())
    assert str(generate_residual(m, arr).expr) == "y2 - der(der(y1))/y1 + der(y1)**2/y1**2"
    gen._CACHE.clear()
    with budget.session(budget.TimeBudget(total_s=1e3, symbolic_share=1e-12)):
        budget.attempt(0.01, "burn", _spin)
        with pytest.raises(ResidualTimeout, match=r"MSO1: not derived: the symbolic share "
                           r".* and the fast form has no candidate .* a larger --time-budget"):
            generate_residual(m, arr)


def test_a_fast_form_that_cancels_without_expansion_is_no_residual() -> None:
    """E1 and E2 state the same relation (``x1 = u*x2 + u``) written differently: the
    solved candidates' residuals are ``u*y - u*(y + 1) + u``-like, zero for every input once
    expanded. The fast form expands nothing, so it tests for zero at random points and
    refuses them, rather than a residual that never fires (and faults counted as detected by
    it); what is left is what the symbolic derivation gives too: the loop of E1 and E2
    (singular: INVALID at every tick, counted)."""
    m = model_from_dict({
        "name": "same_relation_twice",
        "signals": {"unknown": ["x1", "x2"], "measured": ["y"], "inputs": ["u"]},
        "faults": ["f1", "f2", "f3"],
        "equations": [{"id": "E1", "lhs": "x1", "expr": "x1 = u*(x2 + 1) + f1"},
                      {"id": "E2", "lhs": "x1", "expr": "x1 = u*x2 + u + f2"},
                      {"id": "E3", "lhs": "y", "expr": "y = x2 + f3"}]})
    arr = Arr("MSO1", ("E1", "E2", "E3"), ("f1", "f2", "f3"), ())
    fast = gen._generate_fast(m, arr, [m.equation(e) for e in arr.equations])
    assert not gen._numerically_zero(fast.expr)
    assert _shape(fast) == _shape(generate_residual(m, arr))
    assert {s.how for s in fast.steps} == {"loop"}


def test_an_unsimplified_zero_coefficient_determines_nothing() -> None:
    x, a, b = sp.symbols("x a b")
    zero = (a + 1)**2 - a**2 - 2 * a - 1
    assert gen._solve_linear_fast(x * zero - b, x) == []
    assert gen._solve_linear_fast(zero / x - b, x) == []
    assert gen._numerically_zero(zero) and not gen._numerically_zero(zero + der(x))


def test_linear_steps_and_blocks_of_the_fast_form() -> None:
    x, y, a, b = sp.symbols("x y a b")
    assert gen._solve_linear_fast(a * x + b, x) == [-b / a]
    assert gen._solve_linear_fast(a / x - b, x) == [a / b]
    assert gen._solve_linear_fast(x**2 - b, x) == []
    assert gen._solve_linear_fast(sp.exp(x) - b, x) == []
    assert gen._solve_linear_fast(der(x) - b, x) == []
    assert gen._block_solution_fast([x + y - a, x - y], [x, y]) == {x: a / 2, y: a / 2}
    assert gen._block_solution_fast([x * y - a, x - y], [x, y]) is None      # nonlinear
    assert gen._block_solution_fast([x + y - a, 2 * x + 2 * y], [x, y]) is None  # singular


def test_the_matchings_come_in_the_order_of_the_product_filter() -> None:
    class Eq:
        def __init__(self, i: int, signals: list[str]) -> None:
            self.id = f"e{i}"
            self.signals = set(signals)

    def product_filter(eqs: list[Eq], xs: list[str]) -> list[dict[str, str]]:
        options = [[e for e in eqs if x in e.signals] for x in xs]
        if len(eqs) < len(xs) or any(not o for o in options):
            return []
        return [{x: e.id for x, e in zip(xs, combo, strict=True)}
                for combo in itertools.product(*options) if len(set(map(id, combo))) == len(xs)]

    rng = random.Random(7)
    for _ in range(300):
        xs = [f"x{i}" for i in range(rng.randint(1, 6))]
        eqs = [Eq(j, rng.sample(xs, rng.randint(1, len(xs)))) for j in range(rng.randint(1, 8))]
        got = [{x: e.id for x, e in mt.items()} for mt in gen._matchings(eqs, xs)]  # type: ignore[arg-type]
        assert got == product_filter(eqs, xs)
