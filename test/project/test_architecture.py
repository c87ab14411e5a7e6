# SPDX-License-Identifier: Apache-2.0
"""The core's layer order (docs/ARCHITECTURE.md, "Layers"), enforced on the sources.

The table in docs/ARCHITECTURE.md between ``<!-- layers -->`` and ``<!-- /layers -->`` is the
one declaration: each line is ``LEVEL  NAME  PACKAGES...``. A module may import (at module
level *or inside a function*, the lazy imports count, and ``importlib.import_module`` of a
literal name too) only packages of its own level or below; imports under ``if
TYPE_CHECKING:`` are annotations, never executed, and are exempt. Across every module of the
package the runtime import graph has no cycle at all (a cycle of lazy imports hides a layer
inversion just as well). Every top-level module and package appears in the table once.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "spacecraft_fdi"
DOC = ROOT / "docs" / "ARCHITECTURE.md"


def layers() -> dict[str, int]:
    """Top-level name (package or module stem) -> level, from docs/ARCHITECTURE.md."""
    text = DOC.read_text(encoding="utf-8")
    m = re.search(r"<!-- layers -->(.*?)<!-- /layers -->", text, re.S)
    assert m, f"{DOC}: no <!-- layers --> table"
    out: dict[str, int] = {}
    for line in m.group(1).splitlines():
        line = line.strip().strip("`")
        if not line or not line[0].isdigit():
            continue
        level, _name, *names = line.split()
        for n in names:
            assert n not in out, f"{DOC}: {n} in two layers"
            out[n] = int(level)
    return out


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "spacecraft_fdi"


def _modname(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """Every node not under ``if TYPE_CHECKING:``."""
    skip: set[int] = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.If) and (
                (isinstance(n.test, ast.Name) and n.test.id == "TYPE_CHECKING")
                or (isinstance(n.test, ast.Attribute) and n.test.attr == "TYPE_CHECKING")):
            for b in n.body:
                skip.update(id(x) for x in ast.walk(b))
    return [n for n in ast.walk(tree) if id(n) not in skip]


def _imports(path: Path, modules: set[str]) -> list[tuple[int, str]]:
    """(line, imported spacecraft_fdi module) of every runtime import in ``path``."""
    out: list[tuple[int, str]] = []
    for n in _runtime_nodes(ast.parse(path.read_text(encoding="utf-8"))):
        names: list[str] = []
        if isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
            for a in n.names:
                full = f"{n.module}.{a.name}"
                if (ROOT / (full.replace(".", "/") + ".c")).exists():
                    continue        # a native kernel of that package (a leaf)
                names.append(full if full in modules else n.module)
        elif isinstance(n, ast.Import):
            names = [a.name for a in n.names]
        elif (isinstance(n, ast.Call) and getattr(n.func, "attr", getattr(n.func, "id", ""))
              == "import_module" and n.args and isinstance(n.args[0], ast.Constant)
              and isinstance(n.args[0].value, str)):
            names = [n.args[0].value]
        out.extend((n.lineno, m) for m in names  # type: ignore[attr-defined]
                   if m == "spacecraft_fdi" or m.startswith("spacecraft_fdi."))
    return out


@pytest.fixture(scope="module")
def graph() -> dict[str, list[tuple[int, str]]]:
    files = {_modname(p): p for p in PKG.rglob("*.py")}
    mods = set(files)
    return {m: _imports(p, mods) for m, p in files.items()}


def test_every_top_level_module_has_one_layer():
    table = layers()
    names = {p.stem if p.is_file() else p.name for p in PKG.iterdir()
             if (p.suffix == ".py" or (p.is_dir() and (p / "__init__.py").exists()))}
    names = {"spacecraft_fdi" if n == "__init__" else n for n in names}
    assert names - set(table) == set(), f"not in the layer table of {DOC.name}"
    assert set(table) - names == set(), f"in the layer table of {DOC.name} but not a module"


def test_imports_go_down_the_layers_only_lazy_ones_included(graph):
    table = layers()
    bad = []
    for mod, imports in sorted(graph.items()):
        mine = table[_top(mod)]
        for line, target in imports:
            theirs = table[_top(target)]
            if theirs > mine:
                bad.append(f"{mod.replace('.', '/')}.py:{line}: {_top(mod)} (level {mine}) "
                           f"imports {target} (level {theirs})")
    assert not bad, "layer inversions:\n" + "\n".join(bad)


def test_the_runtime_import_graph_has_no_cycle(graph):
    known = set(graph)
    edges = {m: sorted({t for _l, t in imps if t in known and t != m})
             for m, imps in graph.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:      # Tarjan's strongly connected components
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_scan_sees_lazy_imports_and_skips_type_checking_blocks(tmp_path):
    src = tmp_path / "m.py"
    src.write_text("from typing import TYPE_CHECKING\n"
                   "if TYPE_CHECKING:\n    from spacecraft_fdi.ros import fdi_node\n"
                   "def f():\n    from spacecraft_fdi.fdi import core\n"
                   "    import importlib\n    importlib.import_module('spacecraft_fdi.bag')\n")
    found = [m for _l, m in _imports(src, {"spacecraft_fdi.fdi.core"})]
    assert found == ["spacecraft_fdi.fdi.core", "spacecraft_fdi.bag"]
