# SPDX-License-Identifier: Apache-2.0
"""The error hierarchy (issue 14): every bad-input error is a ValueError through the project's
classes (unknown modes, solvers, engines and names included); no bare KeyError or RuntimeError
reaches a user."""

from __future__ import annotations

import ast

import pytest
from conftest import ROOT

from spacecraft_fdi import errors
from spacecraft_fdi.analysis import analyze
from spacecraft_fdi.analysis.structure.mso import find_mso_masks
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.model import load_model
from spacecraft_fdi.selection.select import select_arrs


def test_unknown_options_are_bad_input():
    model = load_model()
    with pytest.raises(ValueError, match=r"unknown analysis mode 'nope'") as exc:
        analyze(model, mode="nope")
    assert isinstance(exc.value, errors.AnalysisError)
    with pytest.raises(ValueError, match=r"unknown causality 'x'"):
        analyze(model, mode="structural", causality="x")
    res = analyze(model, mode="paper")
    with pytest.raises(ValueError, match=r"unknown solver 'cplex'") as exc:
        select_arrs(res.arrs, model.faults, solver="cplex")
    assert isinstance(exc.value, errors.SelectionError)
    with pytest.raises(ValueError, match=r"unknown engine 'fast'"):
        find_mso_masks([0b11, 0b01], engine="fast")


def test_unknown_names_are_bad_input_and_read_cleanly():
    model = load_model()
    with pytest.raises(ValueError, match=r"no equation 'C99'") as exc:
        model.equation("C99")
    assert isinstance(exc.value, KeyError) and not str(exc.value).startswith("'")
    iface = load_interface()
    with pytest.raises(errors.UnknownNameError, match=r"no stream 'star_tracker' \(streams: "):
        iface.stream("star_tracker")
    with pytest.raises(ValueError, match=r"no component 'gyro9'"):
        iface.component("gyro9")


def test_every_project_error_is_an_fdi_error_and_bad_input_is_a_value_error():
    for name in dir(errors):
        cls = getattr(errors, name)
        if isinstance(cls, type) and issubclass(cls, Exception) and cls is not errors.FdiError:
            assert issubclass(cls, errors.FdiError), name
            assert issubclass(cls, (ValueError, RuntimeError)), name


def test_the_package_raises_no_bare_key_or_runtime_error():
    """``raise KeyError(...)``/``raise RuntimeError(...)`` with a message is a user-facing error
    in the wrong class: the package raises its own (a bare re-raise of a caught lookup
    inside a helper is fine: ``raise KeyError(key)`` of a mapping protocol)."""
    bad = []
    for path in sorted((ROOT / "spacecraft_fdi").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call) and \
                    isinstance(node.exc.func, ast.Name) and \
                    node.exc.func.id in ("KeyError", "RuntimeError") and \
                    any(isinstance(a, ast.JoinedStr) or
                        (isinstance(a, ast.Constant) and isinstance(a.value, str))
                        for a in node.exc.args):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.exc.func.id}")
    assert not bad, "\n".join(bad)
