# SPDX-License-Identifier: Apache-2.0
"""The model file format (docs/model-format.md): loading, validation messages, levels."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from spacecraft_fdi.errors import ModelError
from spacecraft_fdi.model import FULL_LEVEL, load_model, model_from_dict

BASE = {
    "name": "tiny",
    "parameters": {"a": 2.0},
    "signals": {"unknown": ["x"], "measured": ["y1", "y2"], "inputs": ["u"]},
    "faults": ["f1", "f2"],
    "levels": {"sensors": ["sensor"]},
    "default_level": "sensors",
    "equations": [
        {"id": "E1", "group": "sensor", "lhs": "y1", "expr": "y1 = x + f1"},
        {"id": "E2", "group": "sensor", "lhs": "y2", "expr": "y2 = x + f2"},
        {"id": "E3", "group": "plant", "lhs": "x", "expr": "der(x) = -a*x + u"},
    ],
}


def _write(tmp_path: Path, data: dict | str) -> Path:
    path = tmp_path / "model.yaml"
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def _with_eq(index: int, **fields: str) -> dict:
    data = yaml.safe_load(yaml.safe_dump(BASE))
    data["equations"][index].update(fields)
    return data


def test_tiny_model_loads(tmp_path: Path) -> None:
    model = load_model(_write(tmp_path, BASE))
    assert model.name == "tiny"
    assert model.known == ("y1", "y2", "u")
    assert model.equation("E3").derivatives == frozenset({"x"})
    assert model.equation("E1").rhs_vertices == frozenset({"x", "f1"})
    assert model.path == tmp_path / "model.yaml"
    assert model.restrict().equation_ids == ("E1", "E2")
    assert model.restrict(FULL_LEVEL).equation_ids == ("E1", "E2", "E3")


@pytest.mark.parametrize(
    ("index", "fields", "message"),
    [
        (0, {"expr": "y1 = x + zz"}, r"equation E1: unknown name 'zz' in 'y1 = x \+ zz'"),
        (0, {"lhs": "y2"}, r"equation E1: lhs 'y2' does not appear in its expr"),
        (0, {"lhs": "f1"}, r"equation E1: lhs 'f1' must be a signal \(a fault\)"),
        (0, {"lhs": "a"}, r"equation E1: lhs 'a' must be a signal \(a parameter\)"),
        (0, {"expr": "y1 = x = f1"}, r"equation E1: column 8: an equation needs exactly one '=', "
                                     r"found 2"),
        (0, {"expr": "y1 = x + f1 +"}, r"equation E1: column 14: syntax error"),
        (0, {"expr": "y1 = x + * f1"}, r"equation E1: column 10: syntax error"),
        (0, {"expr": "y1 = foo(x) + f1"}, r"equation E1: column 6: unknown function 'foo' "
                                          r"\(allowed: abs, .*sqrt"),
        (0, {"expr": "y1 = der(x + 1) + f1"}, r"equation E1: column 6: der\(\) takes a signal "
                                              r"name"),
        (0, {"expr": "y1 == x + f1"}, r"equation E1: column 4: comparison operators are not "
                                     r"allowed; write one '=' in 'y1 == x \+ f1'"),
        (0, {"expr": "y1 = x + f1 + 'text'"}, r"equation E1: column 15: only numbers are "
                                              r"allowed as constants"),
        (0, {"expr": "y1 = x.real + f1"}, r"equation E1: column 6: Attribute is not "
                                          r"allowed in a model expression"),
        (0, {"expr": "y1 = sin(x, x) + f1"}, r"equation E1: column 6: wrong number of "
                                             r"arguments for sin\(\)"),
        (0, {"expr": "y1 = x + f1", "note": 3, "colour": "red"}, r"equation E1: unknown field\(s\) "
                                                     r"\['colour'\] \(allowed: expr, group, id, "
                                                     r"lhs, note\)"),
        (0, {"expr": ""}, r"equation E1: missing or empty 'expr'"),
        (2, {"expr": "der(x) = a*x"}, r"equation E3: relates 'x' to nothing else"),
    ],
)
def test_equation_errors_name_file_line_and_id(tmp_path: Path, index: int, fields: dict,
                                               message: str) -> None:
    path = _write(tmp_path, _with_eq(index, **fields))
    with pytest.raises(ModelError, match=re.escape(str(path)) + r":\d+: " + message):
        load_model(path)


def test_duplicate_id(tmp_path: Path) -> None:
    data = _with_eq(1, id="E1")
    with pytest.raises(ModelError, match=r"model.yaml:\d+: equation E1: duplicate id "
                                         r"\(first defined on line \d+\)"):
        load_model(_write(tmp_path, data))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"signals": {"unknown": ["x", "y1"], "measured": ["y1", "y2"], "inputs": ["u"]}},
         r"name 'y1' is declared in both unknown and measured"),
        ({"signals": {"unknown": ["x", "x"], "measured": ["y1", "y2"], "inputs": ["u"]}},
         r"name 'x' is declared twice"),
        ({"faults": ["f1", "f2", "a"]}, r"name 'a' is declared in both faults and parameters"),
        ({"faults": ["f1", "f2", "f9"]}, r"fault 'f9' is never used in an equation"),
        ({"faults": ["f1", "f2", "der"]}, r"'der' in faults is a reserved name"),
        ({"levels": {"sensors": ["nope"]}}, r"level 'sensors' names group\(s\) \['nope'\] that no "
                                            r"equation has"),
        ({"levels": {"full": ["sensor"]}}, r"level 'full' is built in"),
        ({"default_level": "plantwide"}, r"default_level 'plantwide' is not a level"),
        ({"colour": 1}, r"unknown top-level key\(s\) \['colour'\]"),
        ({"parameters": {"a": "two"}}, r"parameter 'a' must be a finite number"),
        ({"signals": {"unknown": ["x"], "weird": ["q"]}},
         r"unknown signal class\(es\) \['weird'\]"),
        ({"signals": {"unknown": ["x", "y1", "y2", "u"]}}, r"the model has no known signals"),
        ({"equations": []}, r"'equations' must be a non-empty list"),
        ({"faults": ["f1", "2bad"]}, r"'faults' holds '2bad', which is not a valid name"),
    ],
)
def test_model_errors(tmp_path: Path, change: dict, message: str) -> None:
    data = yaml.safe_load(yaml.safe_dump(BASE))
    data.update(change)
    path = _write(tmp_path, data)
    with pytest.raises(ModelError, match=re.escape(str(path)) + r": " + message):
        load_model(path)


def test_missing_key_and_bad_yaml_and_unreadable(tmp_path: Path) -> None:
    data = yaml.safe_load(yaml.safe_dump(BASE))
    del data["faults"]
    with pytest.raises(ModelError, match=r"missing top-level key 'faults'"):
        load_model(_write(tmp_path, data))
    with pytest.raises(ModelError, match=r"model.yaml:2:\d+: not valid YAML"):
        load_model(_write(tmp_path, "name: x\n  bad: [\n"))
    with pytest.raises(ModelError, match=r"nothere.yaml: cannot read"):
        load_model(tmp_path / "nothere.yaml")
    with pytest.raises(ModelError, match=r"<memory>: a model file must be a mapping"):
        model_from_dict([1, 2])


def test_unknown_level() -> None:
    model = load_model()
    with pytest.raises(ModelError, match=r"deep_space_probe.yaml: unknown level 'nope' "
                                         r"\(levels: assembly, subsystem, system, full\)"):
        model.restrict("nope")


def test_model_without_levels_is_analysed_whole(tmp_path: Path) -> None:
    data = yaml.safe_load(yaml.safe_dump(BASE))
    del data["levels"], data["default_level"]
    model = load_model(_write(tmp_path, data))
    assert model.default_level == FULL_LEVEL
    assert model.restrict().equation_ids == ("E1", "E2", "E3")


def test_packaged_model_ids_names_and_levels() -> None:
    model = load_model()
    ids = model.equation_ids
    assert [i for i in ids if not i.endswith("a")] == [f"C{k}" for k in range(1, 24)]
    assert set(ids) - {f"C{k}" for k in range(1, 24)} == {"C9a", "C10a", "C11a"}
    assert model.measured == ("g1", "g2", "g3", "phi_u", "theta_u", "varpi1", "varpi2", "varpi3")
    assert model.inputs == ("ux", "uy", "uz")
    assert model.faults == ("f1", "f2", "f3", "f_phi", "f_theta", "f_w1", "f_w2", "f_w3")
    assert model.default_level == "system"
    assert list(model.levels) == ["assembly", "subsystem", "system"]


def test_full_level_adds_estimator_and_controller() -> None:
    model = load_model()
    system, full = model.restrict("system"), model.restrict(FULL_LEVEL)
    assert system.level == "system" and full.level == FULL_LEVEL
    assert system.equation_ids == tuple(f"C{k}" for k in (*range(1, 6), *range(12, 24)))
    added = [e for e in full.equation_ids if e not in system.equation_ids]
    assert added == ["C6", "C7", "C8", "C9", "C10", "C11", "C9a", "C10a", "C11a"]
    assert {full.equation(e).group for e in added} == {"estimator", "controller"}
    # the added equations carry no fault and add only the onboard-computed unknowns
    assert all(not full.equation(e).faults for e in added)
    assert set(full.unknown) - set(system.unknown) == {
        "phi_hat", "theta_hat", "psi_hat", "eta_x", "eta_y", "eta_z"}
    assert full.known == system.known and full.faults == system.faults
    assert model.restrict().equation_ids == system.equation_ids  # default level


# -- issue 16: hostile expressions are refused at load, fast, naming the equation -------------

@pytest.mark.parametrize(
    ("expr", "message"),
    [
        ("y1 = x + f1 + 0*9**9**9", r"column 17: '9 \*\* 9 \*\* 9' overflows double precision"),
        ("y1 = x + f1*sqrt(-1)", r"column 13: 'sqrt\(-1\)' is outside the function's real "
                                 r"domain"),
        ("y1 = x/0 + f1", r"column 6: division by zero"),
        ("y1 = x/(1 - 1) + f1", r"column 6: division by zero"),
        ("y1 = 1e999*x + f1", r"column 6: number literal is inf, not a finite real number"),
        ("y1 = x + f1 + log(0)", r"column 15: 'log\(0\)' is outside the function's real domain"),
        ("y1 = x + f1 + exp(1000)", r"column 15: 'exp\(1000\)' overflows double precision"),
        ("y1 = x + f1 + log(x - x)", r"column 6: evaluates to .*zoo.*: zoo is not a finite real"),
        ("y1 = x/(x - x) + f1", r"column 6: evaluates to f1 \+ zoo\*x: zoo is not a finite"),
        ("y1 = x + f1 + sqrt(x - x - 1)", r"column 6: evaluates to .*I: I is not a finite real"),
        ("y1 = x + f1 + acos(x - x + 2)", r"column 6: acos\(2\) is outside the function's real "
                                          r"domain"),
        ("y1 = x + f1 + atan2(x - x, 0)", r"column 6: evaluates to nan: nan is not a finite"),
        ("y1 = x + f1 + (-8)**(1/3)", r"column 15: '\(-8\) \*\* \(1 / 3\)' is complex"),
        ("y1 = x + f1 + x**(10**9)", r"column 15: exponent 1000000000 is larger than 100 in "
                                     r"magnitude"),
        ("y1 = x + f1 + ((1 + 1/10**15)**100)**100",
         r"column 16: power of a number with about \d+ digits \(more than 400\)"),
        ("y1 = x + f1 + 99999999999999999999*x", r"column 15: integer literal larger than "
                                                 r"9007199254740992 \(2\*\*53\)"),
        ("y1 = x + f1" + " + x" * 700, r"column 2001: equation longer than 2000 characters "
                                       r"\(2811\)"),
        ("y1 = x + f1 + " + "-(" * 150 + "x" + ")" * 150,
         r"column \d+: expression nested deeper than 100 levels"),
        ("y1 = x + f1 + der(a)", r"der\(\) of parameter 'a' in 'y1 = x \+ f1 \+ der\(a\)'"),
    ],
)
def test_hostile_expressions_name_the_equation(tmp_path: Path, expr: str, message: str) -> None:
    path = _write(tmp_path, _with_eq(0, expr=expr))
    with pytest.raises(ModelError, match=re.escape(str(path)) + r":\d+: equation E1: " + message):
        load_model(path)


def test_long_expressions_are_shortened_in_messages(tmp_path: Path) -> None:
    path = _write(tmp_path, _with_eq(0, expr="y1 = x + f1 + zz" + " + x" * 60))
    with pytest.raises(ModelError, match=r"unknown name 'zz' in 'y1 = x \+ f1 \+ zz \+ x .*\.\.\.' "
                                         r"\(not a declared"):
        load_model(path)


def test_numbers_and_powers_within_the_bounds_still_load(tmp_path: Path) -> None:
    expr = "y1 = x + f1 + 2**10*x**2 + (1/2)**100*u - 1e300*a + sqrt(2) + exp(-1000) + abs(-3)"
    eq = load_model(_write(tmp_path, _with_eq(0, expr=expr))).equation("E1")
    assert eq.parameters == frozenset({"a"})


def test_packaged_model_parses_as_plain_sympy_would() -> None:
    """The hardened parser builds the same sympy trees as evaluating the (trusted) text."""
    import sympy as sp

    from spacecraft_fdi.model.expr import FUNCTIONS, der, split_equality

    model = load_model()
    for eq in model.equations:
        left, right, _ = split_equality(eq.expr)
        names = {n: sp.Symbol(n) for n in eq.signals | eq.faults | eq.parameters}
        scope = {**names, **FUNCTIONS, "der": der}
        assert eq.left == sp.sympify(left.strip(), locals=scope), eq.id
        assert eq.right == sp.sympify(right.strip(), locals=scope), eq.id


# -- issue 23: a parameter value outside a function's domain is found at load ---------------

@pytest.mark.parametrize(
    ("params", "expr", "message"),
    [
        ({"a": -1.0}, "y1 = x*log(a) + f1",
         r"'log\(a\)' is outside the function's real domain with a = -1"),
        ({"a": 1.0, "b": 3.0}, "y1 = x + sqrt(a - b) + f1",
         r"'sqrt\(a - b\)' is complex .* with a = 1, b = 3"),
        ({"a": 2.0, "b": 2.0}, "y1 = x/(a - b) + f1",
         r"'1/\(a - b\)' divides by zero with a = 2, b = 2"),
        ({"a": 2.0}, "y1 = x + asin(a) + f1",
         r"'asin\(a\)' is outside the function's real domain with a = 2"),
        ({"a": 800.0}, "y1 = x*exp(a) + f1", r"'exp\(a\)' overflows double precision"),
        ({"a": -8.0}, "y1 = x + a**(1/3) + f1", r"'a\*\*\(1/3\)' is complex"),
        ({"a": 1.0}, "y1 = x/(a*x - x) + f1", r"evaluates to .*zoo.* with a = 1"),
    ],
)
def test_parameter_values_outside_a_domain_name_the_equation(
        tmp_path: Path, params: dict, expr: str, message: str) -> None:
    data = _with_eq(0, expr=expr)
    data["parameters"] = params
    path = _write(tmp_path, data)
    with pytest.raises(ModelError, match=re.escape(str(path)) + r":\d+: equation E1: " + message):
        load_model(path)


# -- non-smooth functions and lookup tables (issue 22) -----------------------------------------
def test_nonsmooth_functions_and_tables_parse_to_their_sympy_forms(tmp_path: Path) -> None:
    import sympy as sp

    from spacecraft_fdi.model.functions import Table, table_points

    expr = ("y1 = abs(x) + sign(u) + min(x, u, a) + max(x, 2) + clip(x, -1, 1) + f1"
            " + table(x, [0, 1, 2.5], [-1, 0, 3e2])")
    eq = load_model(_write(tmp_path, _with_eq(0, expr=expr))).equation("E1")
    x, u, a = sp.symbols("x u a")
    tables = list(eq.right.atoms(Table))
    assert len(tables) == 1 and tables[0].args[0] == x
    assert table_points(tables[0]) == ((0.0, 1.0, 2.5), (-1.0, 0.0, 300.0))
    rest = eq.right - tables[0]
    assert rest == (sp.Abs(x) + sp.sign(u) + sp.Min(x, u, a) + sp.Max(x, 2)
                    + sp.Min(sp.Max(x, -1), 1) + sp.Symbol("f1"))
    assert eq.signals == frozenset({"y1", "x", "u"}) and eq.parameters == frozenset({"a"})


def test_number_only_calls_of_the_new_functions_are_evaluated(tmp_path: Path) -> None:
    import sympy as sp

    expr = ("y1 = x + f1 + min(1, 2) + max(-3, -4, 0.5) + sign(-3) + clip(5, 0, 1)"
            " + table(0.25, [0, 1], [0, 10]) + abs(-2)")
    eq = load_model(_write(tmp_path, _with_eq(0, expr=expr))).equation("E1")
    assert sp.simplify(eq.right - sp.Symbol("x") - sp.Symbol("f1")) == 6.0


@pytest.mark.parametrize(
    ("expr", "message"),
    [
        ("y1 = x + f1 + min(x)", r"column 15: wrong number of arguments for min\(\): it takes "
                                 r"at least 2, got 1"),
        ("y1 = x + f1 + max()", r"column 15: wrong number of arguments for max\(\)"),
        ("y1 = x + f1 + sign(x, u)", r"column 15: wrong number of arguments for sign\(\): it "
                                     r"takes exactly 1, got 2"),
        ("y1 = x + f1 + clip(x, 1)", r"column 15: wrong number of arguments for clip\(\)"),
        ("y1 = x + f1 + clip(x, 2, 1)", r"column 15: clip\(\): the lower bound 2 is above the "
                                        r"upper bound 1"),
        ("y1 = x + f1 + table(x, [0, 1])", r"column 15: wrong number of arguments for "
                                           r"table\(\): it takes exactly 3, got 2"),
        ("y1 = x + f1 + table(x, [0, 0], [1, 2])", r"column 28: table breakpoints must be "
                                                   r"strictly increasing \(0 then 0\)"),
        ("y1 = x + f1 + table(x, [0, 2, 1], [1, 2, 3])", r"column 31: table breakpoints must "
                                                         r"be strictly increasing \(2 then 1\)"),
        ("y1 = x + f1 + table(x, [0, 1], [1, 2, 3])", r"column 32: table has 2 breakpoints "
                                                      r"but 3 values"),
        ("y1 = x + f1 + table(x, [0], [1])", r"column 24: table needs at least 2 breakpoints, "
                                             r"got 1"),
        ("y1 = x + f1 + table(x, [], [])", r"column 24: table needs at least 2 breakpoints"),
        ("y1 = x + f1 + table(x, [0, a], [1, 2])", r"column 28: table breakpoints must be "
                                                   r"literal numbers, not 'a'"),
        ("y1 = x + f1 + table(x, [0, 1], [1, 1 + 1])", r"column 36: table values must be "
                                                       r"literal numbers, not '1 \+ 1'"),
        ("y1 = x + f1 + table(x, [0, 1e999], [1, 2])", r"column 28: number literal is inf"),
        ("y1 = x + f1 + table(x, (0, 1), [1, 2])", r"column 24: table\(\)'s breakpoints must "
                                                   r"be a list of numbers"),
        ("y1 = x + f1 + table(x, 0, [1, 2])", r"column 24: table\(\)'s breakpoints must be a "
                                              r"list"),
        ("y1 = x + f1 + [1, 2]", r"column 15: a list is allowed only as table\(\)'s "
                                 r"breakpoints and values"),
        ("y1 = x + f1 + min([1, 2], x)", r"column 19: a list is allowed only as table"),
        ("y1 = x + f1 + lookup(x)", r"column 15: unknown function 'lookup' \(allowed: abs, "
                                    r"acos, asin, atan, atan2, clip, cos, cosh, der, exp, log, "
                                    r"max, min, sign, sin, sinh, sqrt, table, tan, tanh\)"),
        ("y1 = x + f1 + table", r"column 15: 'table' is a function and needs arguments"),
        ("y1 = x + f1 + table(x, [0, 1], [1, 2], x)", r"column 15: wrong number of arguments"),
    ],
)
def test_bad_nonsmooth_calls_and_tables_name_the_column(tmp_path: Path, expr: str,
                                                       message: str) -> None:
    path = _write(tmp_path, _with_eq(0, expr=expr))
    with pytest.raises(ModelError, match=re.escape(str(path)) + r":\d+: equation E1: " + message):
        load_model(path)


def test_analyze_refuses_a_negative_parameter_in_log(tmp_path: Path, capsys) -> None:
    from spacecraft_fdi.cli import main

    data = _with_eq(0, expr="y1 = x*log(a) + f1")
    data["parameters"] = {"a": -1.0}
    path = _write(tmp_path, data)
    assert main(["analyze", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "equation E1: 'log(a)' is outside" in err, err


def test_signal_dependent_arguments_and_the_packaged_models_still_load(tmp_path: Path) -> None:
    from spacecraft_fdi.resources import config_path

    # the sign of log(a*x) is the data's, not the file's: not judged
    data = _with_eq(0, expr="y1 = log(a*x) + f1")
    data["parameters"] = {"a": -1.0}
    assert load_model(_write(tmp_path, data)).equation("E1")
    for path in sorted(config_path("models").glob("*.yaml")):
        assert load_model(path).equations


@pytest.mark.slow
def test_a_table_of_10000_points_loads_and_10001_is_refused(tmp_path: Path) -> None:
    from spacecraft_fdi.model.functions import Table, table_points

    def text(n: int) -> str:
        xs = ", ".join(f"{i / 1000:.3f}" for i in range(n))
        ys = ", ".join(f"{(i % 7) * 0.5:.1f}" for i in range(n))
        return f"y1 = x + f1 + table(x, [{xs}], [{ys}])"

    eq = load_model(_write(tmp_path, _with_eq(0, expr=text(10000)))).equation("E1")
    (table,) = eq.right.atoms(Table)
    assert len(table_points(table)[0]) == 10000
    assert "10000 points" in str(table)
    path = _write(tmp_path, _with_eq(0, expr=text(10001)))
    with pytest.raises(ModelError, match=r"column 24: table has 10001 breakpoints \(at most "
                                         r"10000\)"):
        load_model(path)
    # the 2000-character bound still holds for the text outside the lists
    long = text(3)[:-1] + ")" + " + x" * 600
    with pytest.raises(ModelError, match=r"equation longer than 2000 characters \(\d+\) outside "
                                         r"table lists"):
        load_model(_write(tmp_path, _with_eq(0, expr=long)))


def test_table_display_text_and_sympy_str() -> None:
    from spacecraft_fdi.model.expr import display_text, parse_equality

    text = "V = table(soc, [0, 0.5, 1], [24, 27, 29]) - R*I"
    assert display_text(text) == "V = table(soc; 3 points) - R*I"
    assert display_text("y = x + 1") == "y = x + 1"
    _left, right = parse_equality(text)
    assert str(right) == "-I*R + Table(soc, (0.0, 0.5, 1.0), (24.0, 27.0, 29.0))"


def test_parsed_documents_are_kept_as_copies_and_an_edit_is_parsed_again(tmp_path: Path) -> None:
    """parse_yaml's per-process memo (model/loader.py): each call returns its own copy, an
    edited file (other bytes) is parsed again, and an error is raised on every call."""
    from spacecraft_fdi.model import loader

    path = tmp_path / "doc.yaml"
    path.write_text("a: [1, 2]\nb: {c: 3}\n", encoding="utf-8")
    first = loader.read_yaml(path)
    first["a"].append(99)
    first["b"]["c"] = -1
    second = loader.read_yaml(path)
    assert second["a"] == [1, 2] and second["b"]["c"] == 3 and second["__line__"] == 1
    assert second is not first and second["a"] is not first["a"]
    path.write_text("a: [5]\n", encoding="utf-8")
    assert loader.read_yaml(path)["a"] == [5]
    path.write_text("a: [1\n", encoding="utf-8")
    for _ in range(2):
        with pytest.raises(ModelError, match=r"doc\.yaml:.*not valid YAML"):
            loader.read_yaml(path)
    for k in range(loader.PARSED_MEMO_ENTRIES + 5):      # bounded
        (tmp_path / f"d{k}.yaml").write_text(f"k: {k}\n", encoding="utf-8")
        assert loader.read_yaml(tmp_path / f"d{k}.yaml")["k"] == k
    assert len(loader._parsed) <= loader.PARSED_MEMO_ENTRIES
