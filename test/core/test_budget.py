# SPDX-License-Identifier: Apache-2.0
"""Time budgets of the symbolic steps (spacecraft_fdi/budget.py, docs/residuals.md "Time
budgets"): the interrupt, the numeric sensitivity fallback, progress lines, --quiet and the
refusal of bad budget values. Tests assert behaviour, not timing: the budgets are small so the
tests are quick, and what is checked is what comes out, not how long it took."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from spacecraft_fdi import budget
from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.errors import BudgetExceeded, OptionError, ResidualTimeout

ROOT = Path(__file__).resolve().parents[2]
POWER = ROOT / "test" / "data" / "power_subsystem.yaml"


def _spin() -> None:
    n = 0
    while True:
        n += 1


def _cli(*args: str, env_extra: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    import os

    env = dict(os.environ, SPACECRAFT_FDI_CACHE="off", **(env_extra or {}))
    code = "import sys; from spacecraft_fdi.cli import main; sys.exit(main())"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=600)


def test_a_deadline_interrupts_a_pure_python_loop() -> None:
    ok, exc = budget.attempt(0.05, "spin", _spin)
    assert not ok and isinstance(exc, BudgetExceeded) and "spin" in str(exc)


def test_nested_deadlines_name_the_scope_that_ran_out() -> None:
    def inner() -> None:
        budget.attempt(10.0, "inner", _spin)   # the outer one runs out first
        raise AssertionError("the outer deadline must be raised through attempt()")

    outer = budget.Deadline(0.1, "outer")
    with pytest.raises(BudgetExceeded, match="outer") as info:
        with outer:
            inner()
    assert info.value.scope is outer
    # the thread is clean afterwards: nothing pending, no deadline open
    assert budget.attempt(1.0, "after", lambda: 7) == (True, 7)


@pytest.mark.slow
def test_the_hanging_sympy_gcd_is_interrupted(monkeypatch: pytest.MonkeyPatch) -> None:
    """The call that ran for 42 minutes on the power model: solve -> simplify -> cancel ->
    heugcd. One of the candidate solves of MSO30 never returns within 0.5 s here."""
    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.residuals import generate as gen
    from spacecraft_fdi.residuals import memo
    from spacecraft_fdi.residuals.generate import generate_residual

    m = load_model(POWER)
    arrs = {a.id: a for a in analyze(m, mode="structural", causality="mixed").arrs}
    # what this worker derived before must not answer: MSO30's solves memoised by an earlier
    # test in the same process (test_residuals_fast) let its symbolic derivation finish in 1 s
    gen._CACHE.pop(gen._keyed(m, arrs["MSO30"])[1], None)
    with memo.disabled():      # every solve afresh, as in a process that derived nothing
        with budget.session(budget.TimeBudget(residual_s=1.0, candidate_s=0.5)) as ses:
            # no command total (the library's build_pipeline): an error naming the ARR, never
            # a fast form whose residual would differ from the calibrated one
            with pytest.raises(ResidualTimeout, match="MSO30: no residual within its time budget"):
                generate_residual(m, arrs["MSO30"])
        assert ses.remaining() == float("inf")
        with budget.session(budget.TimeBudget(total_s=600, residual_s=1.0, candidate_s=0.5)) as ses:
            r = generate_residual(m, arrs["MSO30"])     # a command: then its fast form
        assert r.derivation == "fast"
        assert any(n.startswith("MSO30: fast form (no symbolic residual within its time budget")
                   for n in ses.notes)
        # a fast form that cannot finish (a loop the deadline interrupts: a tiny fast_s alone
        # let the memoised fast form finish before a loaded machine's watchdog ran)
        monkeypatch.setattr(gen, "_generate_fast", lambda *a, **k: _spin())
        with budget.session(budget.TimeBudget(total_s=600, residual_s=1.0, candidate_s=0.5,
                                              fast_s=0.2)):
            with pytest.raises(ResidualTimeout, match=r"MSO30: not derived: no symbolic residual "
                               r"within its time budget .*, and no fast form within its time "
                               r"budget"):
                generate_residual(m, arrs["MSO30"])


def test_total_budget_spent_skips_with_a_reason() -> None:
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.residuals.generate import generate_residual

    m = load_model()
    arr = Arr("ARRX", ("C2", "C5", "C16"), ("f2", "f_theta"), ())
    with budget.session(budget.TimeBudget(total_s=1e-9)):
        budget.attempt(0.01, "burn", _spin)
        with pytest.raises(ResidualTimeout, match=r"total time budget .* is spent"):
            generate_residual(m, arr)


@pytest.mark.slow
def test_numeric_sensitivity_agrees_with_the_symbolic_rule_on_the_packaged_models() -> None:
    from spacecraft_fdi.fdi.pipeline import resolve_arrs
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.residuals.generate import generate_residual
    from spacecraft_fdi.residuals.sensitivity import _symbolic_sensitivity, numeric_sensitivity

    checked = 0
    for path, mode in ((None, "complete"), (ROOT / "config/models/skewed_gyros.yaml", "paper")):
        m = load_model(path)
        for a in resolve_arrs(mode, model=m)[:8]:
            r = generate_residual(m, a)
            for f in m.faults:
                sym = _symbolic_sensitivity(r, f, faults=m.faults, parameters=m.parameters)
                num = numeric_sensitivity(r, f, faults=m.faults, parameters=m.parameters)
                assert num == sym, (a.id, f, str(r.fault_expr))
                checked += 1
    assert checked > 50


def test_a_symbolic_sensitivity_out_of_time_is_numeric_and_said_so() -> None:
    import sympy as sp

    from spacecraft_fdi.residuals.generate import Residual
    from spacecraft_fdi.residuals.sensitivity import classify_fault

    y, v, f = sp.symbols("y V f")
    r = Residual("R", (), ("f",), "E", (), fault_expr=(y + f) * v / v - y, expr=sp.Integer(0))
    with budget.session(budget.TimeBudget(total_s=1e3, symbolic_share=1e-12)) as ses:
        budget.attempt(0.01, "burn", _spin)    # the symbolic share is spent: numeric at once
        cls, how = classify_fault(r, "f", faults=("f",))
    assert (cls, how) == ("direct", "numeric")
    assert any("classified numerically" in n for n in ses.notes)
    assert classify_fault(r, "f", faults=("f",)) == ("direct", "symbolic")


def test_a_sensitivity_after_the_whole_total_is_unclassified_and_never_exonerates() -> None:
    import sympy as sp

    from spacecraft_fdi.residuals.generate import Residual
    from spacecraft_fdi.residuals.sensitivity import classify_fault

    y, f = sp.symbols("y f")
    r = Residual("R", (), ("f",), "E", (), fault_expr=y + f - y, expr=sp.Integer(0))
    with budget.session(budget.TimeBudget(total_s=1e-9)) as ses:
        budget.attempt(0.01, "burn", _spin)
        assert classify_fault(r, "f", faults=("f", "g")) == ("modulated", "unclassified")
        # a fault the response does not hold is none, whatever the budget
        assert classify_fault(r, "g", faults=("f", "g")) == ("none", "symbolic")
    assert any("unclassified, counted as modulated" in n for n in ses.notes)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"symbolic_share": 0}, r"symbolic_share must be a fraction in \(0, 1\], got 0"),
    ({"symbolic_share": 1.5}, r"symbolic_share must be a fraction"),
    ({"symbolic_share": True}, r"symbolic_share must be a fraction"),
    ({"symbolic_share": 0.5, "fast_share": 0.25},
     r"fast_share must be a fraction in \[symbolic_share = 0.5, 1\], got 0.25"),
    ({"fast_share": "1"}, r"fast_share must be a fraction"),
    ({"fast_s": -1}, r"fast_s must be a positive number of seconds"),
])
def test_bad_budget_shares_are_refused(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(OptionError, match=match):
        budget.TimeBudget(**kwargs)  # type: ignore[arg-type]


def test_the_interactive_budget_splits_the_total() -> None:
    b = budget.TimeBudget.interactive(40.0)
    assert (b.symbolic_share, b.fast_share) == (budget.INTERACTIVE_SYMBOLIC_SHARE,
                                                budget.INTERACTIVE_FAST_SHARE)
    assert 0 < b.symbolic_share <= b.fast_share <= 1
    assert budget.TimeBudget.interactive(40.0, fast_share=1.0).fast_share == 1.0
    assert budget.TimeBudget().symbolic_share == budget.TimeBudget().fast_share == 1.0


def test_progress_lines_when_not_a_tty_and_quiet() -> None:
    buf = io.StringIO()
    p = budget.Progress(buf, interval_s=0.0)
    with p.task("deriving residuals", 3) as step:
        for k, name in enumerate(("A", "B", "C")):
            step(k, name)
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("deriving residuals: A (1 of 3), ")
    assert lines[-1].startswith("deriving residuals: 3 of 3 done in ")
    quiet = io.StringIO()
    with budget.Progress(quiet, enabled=False).task("x", 3) as step:
        step(0, "A")
    assert quiet.getvalue() == ""


@pytest.mark.slow
@pytest.mark.parametrize("value", ["0", "-3", "nan", "inf", "two"])
def test_bad_budget_values_are_refused_in_one_line(value: str) -> None:
    out = _cli("residuals", "--time-budget", value)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    last = out.stderr.strip().splitlines()[-1]     # argparse puts its usage above the error
    assert "error:" in last and "time-budget" in last


def test_check_seconds_refuses() -> None:
    with pytest.raises(OptionError, match="positive number of seconds"):
        budget.check_seconds(0, "--time-budget")
    with pytest.raises(OptionError, match="positive number of seconds"):
        budget.TimeBudget(candidate_s=-1.0)


@pytest.mark.slow
def test_power_model_residuals_within_a_small_budget_progress_and_quiet(tmp_path: Path) -> None:
    """A model that would take sympy for ever: with --time-budget 2 the command ends, says what
    was skipped on time, marks numeric sensitivities, and prints progress lines (stderr is a
    pipe here, not a TTY); --quiet silences the progress."""
    js = tmp_path / "r.json"
    out = _cli("residuals", str(POWER), "--mode", "structural", "--time-budget", "2",
               "--json", str(js), env_extra={"SPACECRAFT_FDI_PROGRESS_INTERVAL": "0"})
    assert out.returncode == 0, out.stderr
    assert "residuals, fast forms: MSO1 (1 of 888)" in out.stderr    # residuals/cover.py
    assert "deriving residuals: MSO1 (1 of 888)" in out.stderr
    assert "note: time budget 2 s" in out.stderr
    doc = json.loads(js.read_text())
    assert any("time budget" in why for why in doc["skipped"].values())
    assert doc["residuals"], "the cheap MSOs come first and are derived"
    assert doc["time_budget_s"] == 2
    # every ARR gets its fast form first (residuals/cover.py): 2 s are spent before any
    # symbolic upgrade, and the fast forms are marked as such
    forms = {r["derivation"] for r in doc["residuals"]}
    assert forms == {"fast"}, forms
    assert "(fast form)" in out.stdout and "in the fast form (marked 'fast form')" in out.stderr
    assert all(not why.startswith("no residual") for why in doc["skipped"].values()
               if "fast form" in why)
    quiet = _cli("residuals", str(POWER), "--mode", "structural", "--time-budget", "2",
                 "--quiet")
    assert quiet.returncode == 0
    assert "deriving residuals" not in quiet.stderr and "note: time budget" in quiet.stderr


@pytest.mark.slow
def test_power_model_strong_selection_within_a_small_budget(tmp_path: Path) -> None:
    js = tmp_path / "s.json"
    out = _cli("select", str(POWER), "--mode", "structural", "--criterion", "strong",
               "--time-budget", "2", "--no-write", "--json", str(js), "--quiet")
    assert out.returncode == 0, out.stderr
    doc = json.loads(js.read_text())
    assert doc["count"] >= 1
    assert any("time budget" in why for why in doc["unusable"].values())
    assert "note: time budget 2 s" in out.stderr
    # what was rated on a fast form is listed, and said when it was selected
    assert doc["fast_form"], "every ARR covered by its fast form first (residuals/cover.py)"
    assert f"{len(doc['fast_form'])} rated on their fast form" in out.stderr
    assert set(doc["fast_form_selected"]) <= set(doc["fast_form"]) & set(doc["selected"])
    if doc["fast_form_selected"]:
        assert "rated on their fast form" in out.stderr
