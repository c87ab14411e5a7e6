# SPDX-License-Identifier: Apache-2.0
"""The examples in the package's docstrings run, one test per module (issue 14).

Every module of ``spacecraft_fdi`` is imported by name (found on disk, so a module nobody
imports is not forgotten) and its doctests run with :mod:`doctest`'s default options; a
mismatch fails the test with doctest's own report: file, line, example, expected and got.
Examples marked ``# doctest: +SKIP`` stay skipped (each says why in its docstring: a live ROS
graph, a long simulation). A module needing a third-party package that is not installed (the
campaign or ROS extras on a ROS install) is skipped with the reason outside the project venv
and fails inside it (:func:`conftest.need_extra`). ``spacecraft_fdi.__main__`` is left out:
importing it runs the command line.
"""

from __future__ import annotations

import doctest
import importlib
import io
from pathlib import Path

import pytest
from conftest import need_extra

PACKAGE = "spacecraft_fdi"
ROOT = Path(__file__).resolve().parents[2]
_NOT_IMPORTED = frozenset({f"{PACKAGE}.__main__"})


def _module_names() -> list[str]:
    names = []
    for path in sorted((ROOT / PACKAGE).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        name = ".".join(parts)
        if name not in _NOT_IMPORTED:
            names.append(name)
    return names


MODULES = _module_names()


def test_modules_found() -> None:
    assert f"{PACKAGE}.contract" in MODULES and f"{PACKAGE}.interface.fieldpath" in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        top = (exc.name or "").split(".")[0]
        if not top or top == PACKAGE:
            raise
        need_extra(top, f"imported by {name}")
    try:
        tests = doctest.DocTestFinder(exclude_empty=True).find(module, name)
    except ValueError as exc:   # an example doctest cannot parse (its indentation)
        unparsable = str(exc)
    else:
        unparsable = ""
    if unparsable:
        pytest.fail(f"{name}: {unparsable}", pytrace=False)
    runner = doctest.DocTestRunner(optionflags=0)
    report = io.StringIO()
    for test in sorted(tests, key=lambda t: t.name):
        runner.run(test, out=report.write, clear_globs=True)
    failed, attempted = runner.summarize(verbose=False)
    if failed:
        pytest.fail(f"{name}: {failed} of {attempted} docstring example(s) failed\n"
                    f"{report.getvalue()}", pytrace=False)
