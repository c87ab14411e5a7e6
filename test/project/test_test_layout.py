# SPDX-License-Identifier: Apache-2.0
"""The layout of ``test/`` (test/README.md): test files live in a directory per package, their
basenames are unique (pytest's default import mode needs it), and the test files the docs name
exist (a file moved or renamed leaves no stale reference)."""

from __future__ import annotations

import re
from collections import Counter

from conftest import ROOT

TEST = ROOT / "test"
HELPERS = {"conftest.py", "hil_tools.py", "selection_cases.py", "structural_oracle.py"}


def test_test_files_live_in_a_package_directory():
    loose = sorted(p.name for p in TEST.glob("*.py") if p.name not in HELPERS)
    assert not loose, (f"test files at test/ root: {loose}; move each into test/<package>/ as "
                       "test_<package>_<what>.py (test/README.md, 'Layout')")


def test_test_basenames_are_unique_and_there_is_no_init():
    files = [p for p in TEST.rglob("test_*.py") if "data" not in p.relative_to(TEST).parts]
    twice = sorted(n for n, c in Counter(p.name for p in files).items() if c > 1)
    assert not twice, f"test file names used twice (name them test_<package>_<what>.py): {twice}"
    assert not list(TEST.rglob("__init__.py"))


def test_every_test_file_the_docs_name_exists():
    docs = [ROOT / "README.md", TEST / "README.md", *sorted((ROOT / "docs").glob("*.md")),
            ROOT / "bench" / "RESULTS.md"]
    missing = set()
    for doc in docs:
        for ref in re.findall(r"\btest/[\w/]+\.py\b", doc.read_text(encoding="utf-8")):
            if not (ROOT / ref).is_file():
                missing.add(f"{doc.relative_to(ROOT)}: {ref}")
    assert not missing, sorted(missing)
