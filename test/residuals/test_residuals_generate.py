# SPDX-License-Identifier: Apache-2.0
"""Residuals generated from the model equal the paper's eq. 11 (up to sign and scale)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp
import yaml

from spacecraft_fdi.analysis import analyze
from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.errors import ResidualError
from spacecraft_fdi.model import der, integral, load_model, model_from_dict
from spacecraft_fdi.model.functions import TableData, TableSlope, make_table
from spacecraft_fdi.residuals import generate_residual

S = sp.Symbol


def _paper_eq11() -> dict[str, sp.Expr]:
    """Eq. 11 of the paper with hx = J1*varpi1 etc. substituted, faults kept."""
    g1, g2, g3, phi_u, theta_u = S("g1"), S("g2"), S("g3"), S("phi_u"), S("theta_u")
    f1, f2, f3, fphi, fth = S("f1"), S("f2"), S("f3"), S("f_phi"), S("f_theta")
    fw = [S("f_w1"), S("f_w2"), S("f_w3")]
    u = [S("ux"), S("uy"), S("uz")]
    dh = [S(f"J{i}") * der(S(f"varpi{i}")) for i in (1, 2, 3)]
    ix, iy, iz, w0 = S("Ix"), S("Iy"), S("Iz"), S("w0")
    return {
        "ARR1": dh[0] + u[0] - fw[0],
        "ARR2": dh[1] + u[1] - fw[1],
        "ARR3": dh[2] + u[2] - fw[2],
        "ARR4": ix * (der(g1) - der(f1)) + (iz - iy) * (g2 - f2) * (g3 - f3) + dh[0],
        "ARR5": iy * (der(g2) - der(f2)) + (ix - iz) * (g3 - f3) * (g1 - f1) + dh[1],
        "ARR6": iz * (der(g3) - der(f3)) + (iy - ix) * (g1 - f1) * (g2 - f2) + dh[2],
        "ARR7": der(phi_u) - der(fphi) - g1 + f1
        - w0 * integral(g3 - f3 - w0 * phi_u + w0 * fphi),
        "ARR8": der(theta_u) - der(fth) - g2 + f2 - w0,
    }


def _canon(e: sp.Expr) -> sp.Expr:
    return sp.expand(e.replace(integral, lambda a: integral(sp.expand(a))))


def _zero(e: sp.Expr, faults: list[str]) -> sp.Expr:
    reps = {der(S(f)): 0 for f in faults}
    return e.xreplace(reps).xreplace({S(f): 0 for f in faults})


def _ratio(a: sp.Expr, b: sp.Expr) -> sp.Expr:
    return sp.simplify(_canon(a) / _canon(b))


@pytest.fixture(scope="module")
def paper_residuals():
    model = load_model()
    arrs = analyze(model, mode="paper").arrs
    return model, {a.id: generate_residual(model, a) for a in arrs}


@pytest.mark.parametrize("arr_id", [f"ARR{i}" for i in range(1, 9)])
def test_generated_equals_eq11(paper_residuals, arr_id):
    model, res = paper_residuals
    r = res[arr_id]
    paper = _paper_eq11()[arr_id]
    # computable residual (faults zero) and the fault response, same constant factor
    k = _ratio(r.expr, _zero(paper, list(model.faults)))
    assert k.is_number and k != 0, (arr_id, r.expr)
    assert abs(float(k)) == 1.0
    kf = _ratio(r.fault_expr, paper)
    assert kf.is_number and sp.simplify(kf - k) == 0


def test_arr7_keeps_the_integral_form(paper_residuals):
    _, res = paper_residuals
    r = res["ARR7"]
    assert r.expr.atoms(integral), r.expr
    assert max(len(a.args) for a in r.expr.atoms(der)) == 1
    assert [s.how for s in r.steps if s.variable == "psi"] == ["integrate"]


def test_arr8_is_the_derivative_form(paper_residuals):
    _, res = paper_residuals
    assert not res["ARR8"].expr.atoms(integral)
    assert res["ARR8"].expr.atoms(der) == {der(S("theta_u"))}


def test_changing_the_model_changes_the_residual():
    base = load_model()
    data = {
        "name": "tweaked", "parameters": dict(base.parameters),
        "signals": {"unknown": ["hx"], "measured": ["varpi1"], "inputs": ["ux"]},
        "faults": ["f_w1"],
        "equations": [
            {"id": "C18", "lhs": "varpi1", "expr": "J1*der(varpi1) = -ux - 0.5*varpi1 + f_w1"},
            {"id": "C21", "lhs": "hx", "expr": "hx = J1*varpi1"},
        ],
    }
    m = model_from_dict(data)
    r = generate_residual(m, Arr("ARR1", ("C18", "C21"), ("f_w1",), ()))
    assert sp.simplify(r.expr - (S("J1") * der(S("varpi1")) + S("ux") + 0.5 * S("varpi1"))) == 0


@pytest.mark.slow
def test_structural_mso_separating_gyros():
    model = load_model()
    r = generate_residual(model, Arr("M", ("C1", "C2", "C12", "C13", "C21", "C22"),
                                     ("f1", "f2"), ()))
    names = {str(s) for s in r.expr.free_symbols}
    assert "g3" not in names and {"g1", "g2"} <= names
    assert S("f3") not in r.fault_expr.free_symbols


def test_not_overdetermined_is_refused():
    model = load_model()
    with pytest.raises(ResidualError, match="not overdetermined"):
        generate_residual(model, Arr("X", ("C1", "C12"), ("f1",), ()))


def test_unknown_equation_is_refused():
    model = load_model()
    with pytest.raises(ResidualError, match="no equation 'C99'"):
        generate_residual(model, Arr("X", ("C1", "C99"), ("f1",), ()))


def test_residuals_command_prints_and_writes_json(tmp_path, capsys):
    import json

    from spacecraft_fdi.cli import main

    out = tmp_path / "r.json"
    assert main(["residuals", "--steps", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ARR7  equations {C1 C3 C4 C15 C17}" in text
    assert "psi = integral(" in text and "fault response: f1 direct" in text
    doc = json.loads(out.read_text())
    assert [r["id"] for r in doc["residuals"]] == [f"ARR{i}" for i in range(1, 9)]
    assert doc["residuals"][0]["sensitivity"] == {"f_w1": "direct"}


def _coupled_model(third: str) -> object:
    """Two sensors each reading two unknowns (a linear 2x2 block) and a third closing it."""
    return model_from_dict({
        "name": "coupled", "parameters": {"a": 2.0},
        "signals": {"unknown": ["x", "y"], "measured": ["m1", "m2", "m3"], "inputs": []},
        "faults": ["f1", "f2", "f3"],
        "equations": [
            {"id": "E1", "lhs": "m1", "expr": "m1 = x + y + f1"},
            {"id": "E2", "lhs": "m2", "expr": "m2 = x - a*y + f2"},
            {"id": "E3", "lhs": "m3", "expr": third},
        ]})


def test_a_linear_algebraic_block_is_solved_jointly():
    """Each equation reads both unknowns: no acyclic order exists, so the unknowns are solved
    as one linear block (how = block); the parity relation comes out exact."""
    model = _coupled_model("m3 = 2*x + 3*y + f3")
    r = generate_residual(model, Arr("P", ("E1", "E2", "E3"), ("f1", "f2", "f3"), ()))
    assert [s.how for s in r.steps] == ["block", "block"]
    m1, m2, m3, x, y = sp.symbols("m1 m2 m3 x y")
    expr = r.numeric({"a": 2.0})
    exact = expr.subs({m1: x + y, m2: x - 2 * y, m3: 2 * x + 3 * y})
    assert sp.simplify(exact) == 0                  # zero whatever the unknowns
    assert expr.subs({m1: 1.0, m2: 1.0, m3: 0.0}) != 0


def test_the_probe_needs_no_block_and_its_residuals_are_unchanged():
    """Blocks are a fallback: every residual of the probe's ARRs is built without one."""
    model = load_model()
    for a in analyze(model, mode="paper").arrs:
        assert all(s.how != "block" for s in generate_residual(model, a).steps), a.id


def test_a_nonlinear_block_is_a_newton_loop():
    # issue 22 item 2: refused before (no closed form), now solved numerically each tick
    nonlinear = model_from_dict({
        "name": "coupled_nl", "parameters": {"a": 2.0},
        "signals": {"unknown": ["x", "y"], "measured": ["m1", "m2", "m3"], "inputs": []},
        "faults": ["f1", "f2", "f3"],
        "equations": [
            {"id": "E1", "lhs": "m1", "expr": "m1 = x*y + f1"},
            {"id": "E2", "lhs": "m2", "expr": "m2 = x - a*y*y + f2"},
            {"id": "E3", "lhs": "m3", "expr": "m3 = x + y + f3"},
        ]})
    r = generate_residual(nonlinear, Arr("P", ("E1", "E2", "E3"), ("f1", "f2", "f3"), ()))
    assert "loop" in {s.how for s in r.steps} and r.loops
    assert "(loop " in r.describe() and "Newton" in r.describe()


# -- non-smooth functions and lookup tables (issue 22) -----------------------------------------
POWER_THERMAL = Path(__file__).parent.parent / "data" / "models" / "power_thermal.yaml"


def _rate_model(definition: str) -> object:
    """An actuator position ``z`` defined by ``definition`` and a rate sensor ``y = der(z)``:
    the only finite-cost residual differentiates the definition."""
    return model_from_dict({
        "name": "rate", "parameters": {"k": 2.0},
        "signals": {"unknown": ["z"], "measured": ["y"], "inputs": ["u"]}, "faults": ["f"],
        "equations": [{"id": "E1", "lhs": "z", "expr": f"z = {definition}"},
                      {"id": "E2", "lhs": "y", "expr": "y = der(z) + f"}]})


@pytest.mark.parametrize(
    ("definition", "rate"),
    [
        ("abs(u)", lambda u: sp.sign(u) * der(u)),
        ("k*min(u, 1)", lambda u: 2 * sp.Heaviside(1 - u) * der(u)),
        ("max(u, -1)", lambda u: sp.Heaviside(u + 1) * der(u)),
        ("clip(u, -1, 1)",
         lambda u: sp.Heaviside(1 - sp.Max(-1, u)) * sp.Heaviside(u + 1) * der(u)),
        ("table(u, [0, 1, 3], [0, 2, 3])",
         lambda u: TableSlope(u, TableData((0, 1, 3)), TableData((0, 2, 3))) * der(u)),
    ],
)
def test_a_derivative_causality_differentiates_nonsmooth_functions_explicitly(definition, rate):
    from spacecraft_fdi.analysis.result import Arr

    m = _rate_model(definition)
    r = generate_residual(m, Arr("A", ("E1", "E2"), ("f",), ()))
    u = sp.Symbol("u")
    expected = sp.Symbol("y") - rate(u).xreplace({sp.Symbol("k"): 2})
    assert sp.simplify(r.numeric(m.parameters) - expected) == 0, r.expr
    assert not r.expr.has(sp.Derivative, sp.re, sp.im, sp.DiracDelta)


def test_real_diff_and_time_derivative_of_each_function():
    from spacecraft_fdi.model.expr import real_diff, time_derivative

    x, y = sp.symbols("x y")
    t = make_table(x, (0, 1, 2), (0, 1, 4))
    assert real_diff(sp.Abs(x), x) == sp.sign(x)
    assert real_diff(sp.sign(x), x) == 0
    assert real_diff(sp.Heaviside(x), x) == 0
    assert real_diff(sp.Min(x, y), x) == sp.Heaviside(y - x)
    assert real_diff(sp.Max(x, y), y) == sp.Heaviside(y - x)
    assert real_diff(t, x) == TableSlope(*t.args) and real_diff(TableSlope(*t.args), x) == 0
    assert time_derivative(sp.Abs(x) * y) == sp.Abs(x) * der(y) + y * sp.sign(x) * der(x)
    assert time_derivative(t) == TableSlope(*t.args) * der(x)


def test_inverting_a_nonsmooth_function_is_refused_naming_the_equation():
    from spacecraft_fdi.analysis.result import Arr

    # a strictly monotone table alone is inverted (the table pass); a non-monotone one or
    # one with a flat stretch has no unique inverse and stays refused
    for fn in ("abs(x)", "table(x, [0, 1, 2], [0, 2, 0])", "table(x, [0, 1, 2], [0, 1, 1])",
               "clip(x, 0, 1)", "min(x, 1)", "sign(x)"):
        m = model_from_dict({
            "name": "inv", "signals": {"unknown": ["x"], "measured": ["y1", "y2"]},
            "faults": ["f1", "f2"],
            "equations": [{"id": "E1", "lhs": "y1", "expr": f"y1 = {fn} + f1"},
                          {"id": "E2", "lhs": "y2", "expr": f"y2 = 3*{fn} + f2"}]})
        name = fn.split("(")[0]
        name = "min" if name == "clip" else name
        with pytest.raises(ResidualError, match=rf"A: no residual equation .* refused: equation "
                                                rf"E\d would compute x by inverting {name}\(\), "
                                                "which is not invertible"):
            generate_residual(m, Arr("A", ("E1", "E2"), ("f1", "f2"), ()))


def test_a_refused_inversion_falls_back_to_another_candidate():
    from spacecraft_fdi.analysis.result import Arr

    m = model_from_dict({
        "name": "fallback", "signals": {"unknown": ["x"], "measured": ["y1", "y2"]},
        "faults": ["f1", "f2"],
        "equations": [{"id": "E1", "lhs": "y1", "expr": "y1 = abs(x) + f1"},
                      {"id": "E2", "lhs": "y2", "expr": "y2 = x + f2"}]})
    r = generate_residual(m, Arr("A", ("E1", "E2"), ("f1", "f2"), ()))
    assert r.residual_equation == "E1" and r.expr == sp.Symbol("y1") - sp.Abs(sp.Symbol("y2"))


def test_linear_block_with_a_nonsmooth_unknown_is_refused_not_a_traceback():
    from spacecraft_fdi.analysis.result import Arr

    m = model_from_dict({
        "name": "blk", "signals": {"unknown": ["a", "b"], "measured": ["y1", "y2", "y3"]},
        "faults": ["f1"],
        "equations": [{"id": "E1", "lhs": "y1", "expr": "y1 = a + abs(b) + f1"},
                      {"id": "E2", "lhs": "y2", "expr": "y2 = abs(a) + b"},
                      {"id": "E3", "lhs": "y3", "expr": "y3 = abs(a) + abs(b)"}]})
    with pytest.raises(ResidualError, match=r"refused: equation E\d would compute [ab] by "
                                            r"inverting abs\(\)"):
        generate_residual(m, Arr("A", ("E1", "E2", "E3"), ("f1",), ()))


def test_residuals_cli_on_a_model_with_every_function(capsys):
    from spacecraft_fdi.cli import main

    assert main(["residuals", str(POWER_THERMAL), "--mode", "structural"]) == 0
    out = capsys.readouterr().out
    assert "r = y_I - Min(I_load, I_max)" in out
    assert "Abs(T_env - y_T)" in out and "Max(0, u_h)" in out and "Table(" in out
    assert "Traceback" not in out


def test_residuals_cli_refusal_is_one_line_exit_2(tmp_path, capsys):
    from spacecraft_fdi.cli import main

    path = tmp_path / "inv.yaml"
    path.write_text(yaml.safe_dump({
        "name": "inv", "signals": {"unknown": ["x"], "measured": ["y1", "y2"]},
        "faults": ["f1", "f2"],
        "equations": [{"id": "E1", "lhs": "y1", "expr": "y1 = abs(x) + f1"},
                      {"id": "E2", "lhs": "y2", "expr": "y2 = abs(x) + f2"}]}))
    # (structural mode leaves an MSO without a residual out, fdi/pipeline.py SKIPPED_MSOS)
    assert main(["residuals", str(path), "--mode", "paper", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "inverting abs()" in err and "Traceback" not in err


# End-to-end through the residual evaluator (residuals/compile.py). These assert behaviour only
# (the compiled residual's numbers against the sympy expression evaluated on the filtered
# signals), so they hold for the lambdify evaluator and for the closed-grammar one replacing it.
@pytest.mark.parametrize(
    ("definition", "measured"),
    [
        ("table(u, [0, 1, 3, 6], [0, 2, 3, 0]) + abs(u - 2)", "0"),
        ("clip(u, 0, 4)", "max(u, 1, k)"),    # Heaviside in the derivative: the grammar has it
    ],
)
def test_compiled_nonsmooth_residual_values_match_sympy_on_a_ramp(definition, measured):
    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.residuals.compile import compile_residuals

    m = model_from_dict({
        "name": "ramp", "parameters": {"k": 2.0},
        "signals": {"unknown": ["z"], "measured": ["y"], "inputs": ["u"]}, "faults": ["f"],
        "equations": [{"id": "E1", "lhs": "z", "expr": f"z = {definition}"},
                      {"id": "E2", "lhs": "y", "expr": f"y = der(z) + {measured} + f"}]})
    r = generate_residual(m, Arr("A", ("E1", "E2"), ("f",), ()))
    rate, c, cutoff = 10.0, 0.01, 0.1
    bank = compile_residuals([r], m.parameters, rate_hz=rate)
    t = np.arange(0, 520.0, 1 / rate)
    u = c * t                                   # 0 .. 5.2 through every segment and kink
    cols = {"u": u, "y": np.full_like(t, 0.7)}
    res, warm = bank.batch(np.column_stack([cols[s] for s in bank.signals]))
    # on a ramp the SVF output lags by n/wc and its derivative is the slope exactly
    lag = bank.order / (2 * np.pi * cutoff)
    expr = r.numeric(m.parameters)
    us, ys = sp.symbols("u y")
    checked = 0
    for i in range(len(t) // 4, len(t), 97):
        uf = c * (t[i] - lag)
        if min(abs(uf - b) for b in (0.0, 1.0, 2.0, 3.0, 4.0)) < 0.05:
            continue                                # the filter's transient at a kink
        want = float(expr.xreplace({der(us): c}).xreplace({us: uf, ys: 0.7}))
        assert warm[i, 0]
        assert res[i, 0] == pytest.approx(want, abs=2e-3), (t[i], uf)
        checked += 1
    assert checked > 20
    stream = bank.stream()
    out = [stream.step([cols[s][i] for s in bank.signals]) for i in range(len(t))]
    assert np.allclose(np.array(out)[:, 0], res[:, 0], atol=1e-9)


def test_every_analysis_mode_treats_the_nonsmooth_functions_like_any_function():
    m = load_model(POWER_THERMAL)
    counts = {mode: len(analyze(m, mode=mode).arrs) for mode in ("paper", "complete")}
    counts["structural"] = len(analyze(m, mode="structural", causality="mixed").arrs)
    assert counts == {"paper": 4, "complete": 8, "structural": 6}
    mso = {a.equations for a in analyze(m, mode="structural", causality="mixed").arrs}
    assert ("E1", "E2", "E3") in mso and ("E5", "E7", "E8", "E9") in mso   # clip/abs, min/table


@pytest.mark.slow
def test_calibrate_cli_on_a_model_with_every_function(tmp_path, capsys):
    from spacecraft_fdi.cli import main

    out = tmp_path / "thr.yaml"
    code = main(["calibrate", "--model", str(POWER_THERMAL), "--arrs", "structural", "--rate",
                 "2", "--simulate", "nominal", "--seeds", "1", "--duration", "300",
                 "--no-sequential", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    doc = yaml.safe_load(out.read_text())
    assert len(doc["residuals"]) == 6
    assert all(r["threshold"] > 0 for r in doc["residuals"])


@pytest.mark.parametrize(("xs", "ys"), [([0.0, 1.0, 3.0], [0.0, 10.0, 20.0]),
                                         ([223.15, 273.15, 348.15], [0.0246, 0.0201, 0.0152])])
def test_a_monotone_table_is_inverted_exactly_with_its_ends_held(xs, ys):
    """Increasing and decreasing: the unknown from ``y1 = table(x, ...)`` is the table's exact
    inverse (a numeric root of the forward table inside its range; beyond the range of its
    values, the end breakpoint, where the forward table's flat stretch starts), used only
    because no other candidate derives (``y2 = abs(x)`` cannot be inverted)."""
    from scipy.optimize import brentq

    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.model.functions import table_value

    m = model_from_dict({
        "name": "tinv", "signals": {"unknown": ["x"], "measured": ["y1", "y2"]},
        "faults": ["f1", "f2"],
        "equations": [{"id": "E1", "lhs": "y1", "expr": f"y1 = table(x, {xs}, {ys}) + f1"},
                      {"id": "E2", "lhs": "y2", "expr": "y2 = abs(x) + f2"}]})
    r = generate_residual(m, Arr("A", ("E1", "E2"), ("f1", "f2"), ()))
    (step,) = r.steps
    assert (step.equation, step.variable, step.how) == ("E1", "x", "inverse")
    assert r.residual_equation == "E2"
    lo, hi = min(ys), max(ys)
    span = hi - lo
    x_of_lo, x_of_hi = (xs[0], xs[-1]) if ys[0] < ys[-1] else (xs[-1], xs[0])
    for g in np.linspace(lo - 0.5 * span, hi + 0.5 * span, 41):
        got = float(step.value.subs({sp.Symbol("y1"): g, sp.Symbol("f1"): 0}))
        if lo <= g <= hi:
            want = brentq(lambda x, g=g: table_value(x, tuple(xs), tuple(ys)) - g,
                          xs[0], xs[-1], xtol=1e-14, rtol=1e-14)
        else:
            want = x_of_lo if g < lo else x_of_hi       # the ends held
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12), g
        # the residual is zero on consistent data inside the range
        if lo <= g <= hi:
            val = r.expr.subs({sp.Symbol("y1"): g, sp.Symbol("y2"): abs(want)})
            assert abs(float(val)) < 1e-9


def test_a_monotone_table_is_inverted_a_flat_or_shared_one_is_not():
    """``G = table(T, ...)`` for ``T``: the table with its lists swapped (reversed when
    decreasing); a table with a flat stretch, or ``T`` also outside the table, stays refused."""
    import sympy as sp

    from spacecraft_fdi.model.functions import make_table
    from spacecraft_fdi.residuals.generate import _inverse_table

    T, G, u = sp.symbols("T G u")
    up = _inverse_table(2 * G - make_table(T, [0.0, 1.0, 3.0], [0.0, 10.0, 20.0]), T)
    assert [float(up.subs(G, g)) for g in (2.5, 7.5)] == [0.5, 2.0]
    down = _inverse_table(G - make_table(T, [0.0, 10.0], [5.0, 1.0]), T)
    assert float(down.subs(G, 2.0)) == 7.5 and float(down.subs(G, 9.0)) == 0.0  # flat end
    assert _inverse_table(G - make_table(T, [0.0, 1.0, 2.0], [0.0, 1.0, 1.0]), T) is None
    assert _inverse_table(G - T * make_table(T, [0.0, 1.0], [0.0, 1.0]), T) is None
    assert _inverse_table(G - make_table(2 * T, [0.0, 1.0], [0.0, 1.0]), T) is None
    assert _inverse_table(G - make_table(u, [0.0, 1.0], [0.0, 1.0]), T) is None


class _Form:
    """A fault response alone (what the sensitivity classification reads)."""

    def __init__(self, fault_expr: sp.Expr) -> None:
        self.fault_expr = fault_expr


@pytest.mark.parametrize(("expr", "expected"), [
    ("k*f", "direct"),                                   # no signal: simplified as before
    ("x*f", "modulated"),                                # varies at the two points
    ("k*(sin(x)**2 + cos(x)**2)*f", "direct"),           # constant in x: simplify decides
    ("k*g(x)*f", "modulated"),                           # no numeric value: simplify decides
    ("f/(x - 1)", "modulated"),                          # a pole near the points
    ("k*der(f) + x*f", "modulated"),
    ("(1 + x - x)*der(f)", "derivative"),
])
def test_the_sensitivity_shortcut_changes_no_class(expr, expected, monkeypatch):
    """``_surely_varies`` only skips a ``simplify`` whose answer was ``modulated``: each class
    with the shortcut equals the class without it (every coefficient simplified)."""
    from spacecraft_fdi.residuals import sensitivity

    e = sp.sympify(expr, locals={"der": der, "g": sp.Function("g")})
    form = _Form(e)

    def classify() -> str:
        return sensitivity._symbolic_sensitivity(form, "f", faults=("f",), parameters=("k",))

    with_shortcut = classify()
    monkeypatch.setattr(sensitivity, "_surely_varies", lambda c, params: False)
    assert with_shortcut == classify() == expected
