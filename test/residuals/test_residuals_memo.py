# SPDX-License-Identifier: Apache-2.0
"""The derivation's solve memo (residuals/memo.py, issue 22 item 3): a residual derived with
the memo is the residual derived without it, and an interrupted solve stores nothing."""

from __future__ import annotations

import pytest
import sympy as sp

from spacecraft_fdi.analysis import analyze
from spacecraft_fdi.model import load_model
from spacecraft_fdi.residuals import generate, memo
from spacecraft_fdi.residuals.generate import Residual, generate_residual

# cheap MSOs of the skewed gyros (linear blocks through the Euler equations) and of the probe
# (solve, integrate, states), sharing equations so that the memo hits across MSOs
SAMPLES = (("config/models/skewed_gyros.yaml", ("MSO1", "MSO2", "MSO11", "MSO12", "MSO16")),
           ("config/models/deep_space_probe.yaml", ("MSO1", "MSO2", "MSO3", "MSO4")))


def _fingerprint(r: Residual) -> tuple[object, ...]:
    return (r.residual_equation, r.cost, r.candidates, r.known, r.expr, r.fault_expr,
            str(r.expr), str(r.fault_expr), r.states, r.state_init, r.loops,
            tuple((s.equation, s.variable, s.how, s.value, str(s.value), s.group)
                  for s in r.steps))


def _derive(path: str, ids: tuple[str, ...]) -> list[tuple[object, ...]]:
    model = load_model(path)
    arrs = [a for a in analyze(model, mode="structural", causality="mixed").arrs
            if a.id in ids]
    assert [a.id for a in arrs] == list(ids)
    generate._CACHE.clear()     # the per-process residual cache would answer instead
    return [_fingerprint(generate_residual(model, a)) for a in arrs]


@pytest.mark.slow
@pytest.mark.parametrize(("path", "ids"), SAMPLES)
def test_memo_gives_the_same_residuals(path: str, ids: tuple[str, ...]) -> None:
    with memo.disabled():
        reference = _derive(path, ids)
    memo.clear()
    first = _derive(path, ids)          # fills the memo (and hits across candidates/MSOs)
    again = _derive(path, ids)          # every solve a hit
    assert memo.stats()["hits"] > memo.stats()["misses"] > 0
    assert first == reference
    assert again == reference


def test_an_interrupted_solve_stores_nothing() -> None:
    x, y = sp.symbols("x y")
    memo.clear()

    def interrupted(body: sp.Expr, var: sp.Symbol) -> list[sp.Expr]:
        raise TimeoutError("budget")

    with pytest.raises(TimeoutError, match="budget"):
        memo.solve_one(x - y, x, interrupted)
    assert memo.solve_one(x - y, x, lambda b, v: sp.solve(b, v)) == [y]
    assert memo.stats() == {"hits": 0, "misses": 2}


def test_the_table_is_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    x = sp.Symbol("x")
    memo.clear()
    monkeypatch.setattr(memo, "MAX_ENTRIES", 3)
    for k in range(10):
        memo.solve_one(x - k, x, lambda b, v: sp.solve(b, v))
    assert len(memo._ONE) <= 3
    assert memo.solve_one(x - 9, x, lambda b, v: []) == [9]     # the newest kept


def test_one_dummy_per_target() -> None:
    from spacecraft_fdi.model.expr import der

    x = sp.Symbol("x")
    assert memo.dummy(der(x)) is memo.dummy(der(x))
    assert memo.dummy(der(x)) is not memo.dummy(der(sp.Symbol("y")))
