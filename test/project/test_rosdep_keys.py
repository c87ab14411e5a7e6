# SPDX-License-Identifier: Apache-2.0
"""package.xml names only real rosdep keys, and declares everything the sources import.

``test/data/rosdep_keys.yaml`` is the record: each key with the ros/rosdistro file and commit it
was checked against (``rosdep install`` stops at the first key it cannot locate, so one made-up
key breaks the whole install). These tests hold package.xml, the imports of
``spacecraft_fdi/``, ``launch/`` and ``test/``, and the README's pip line to that record.
"""

from __future__ import annotations

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml
from conftest import ROOT, importable, need_extra

KEYS_FILE = ROOT / "test" / "data" / "rosdep_keys.yaml"
DEPEND_TAGS = {"exec": ("exec_depend", "depend"), "test": ("test_depend",),
               "build": ("build_depend", "buildtool_depend", "depend")}
# Dependency elements of package format 3 (every one must name a recorded key).
ALL_DEPEND_TAGS = ("depend", "build_depend", "build_export_depend", "buildtool_depend",
                   "buildtool_export_depend", "exec_depend", "test_depend", "doc_depend")
# ROS-distribution packages (as opposed to Python libraries) are named by these patterns.
MSGTYPE = re.compile(r"^([a-z][a-z0-9_]*)/(?:msg|srv|action)/[A-Z]\w*$")


@pytest.fixture(scope="module")
def record() -> dict:
    return yaml.safe_load(KEYS_FILE.read_text(encoding="utf-8"))


def _package_deps() -> dict[str, set[str]]:
    root = ET.parse(ROOT / "package.xml").getroot()
    return {tag: {e.text.strip() for e in root.findall(tag)} for tag in ALL_DEPEND_TAGS}


def _module_level(tree: ast.AST) -> list[ast.AST]:
    """The nodes of a module outside any function body (what runs at import time)."""
    out: list[ast.AST] = []
    todo = list(ast.iter_child_nodes(tree))
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            continue
        out.append(node)
        todo.extend(ast.iter_child_nodes(node))
    return out


def _imports(paths: list[Path], *, module_level: bool = False) -> dict[str, list[str]]:
    """Top-level module -> ``file:line`` of every absolute import (function-level ones too,
    unless ``module_level``)."""
    found: dict[str, list[str]] = {}
    for path in paths:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in (_module_level(tree) if module_level else ast.walk(tree)):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                mods = [node.module]
            else:
                continue
            for mod in mods:
                found.setdefault(mod.split(".")[0], []).append(
                    f"{path.relative_to(ROOT)}:{node.lineno}")
    return found


def _third_party(found: dict[str, list[str]], local: set[str]) -> dict[str, list[str]]:
    return {m: w for m, w in found.items()
            if m not in sys.stdlib_module_names and m not in local and m != "spacecraft_fdi"}


def _provided(record: dict, kinds: tuple[str, ...]) -> dict[str, str]:
    """Import name -> key, for the keys declared as one of ``kinds``."""
    return {imp: key for key, entry in record["keys"].items() if entry["depend"] in kinds
            for imp in entry.get("imports", [])}


def test_record_names_a_rosdistro_file_and_commit_for_every_key(record):
    sources = record["sources"]
    assert sources, "no sources"
    for name, src in sources.items():
        assert src["repo"] == "ros/rosdistro", name
        assert re.fullmatch(r"[0-9a-f]{40}", src["commit"]), f"{name}: commit must be 40 hex"
        assert src["file"] in ("rosdep/python.yaml", "rosdep/base.yaml",
                               "jazzy/distribution.yaml"), name
    for key, entry in record["keys"].items():
        assert entry["source"] in sources, f"{key}: unknown source {entry['source']!r}"
        assert entry["depend"] in DEPEND_TAGS, f"{key}: depend must be one of {list(DEPEND_TAGS)}"
        file = sources[entry["source"]]["file"]
        if file == "jazzy/distribution.yaml":
            assert entry.get("repository"), f"{key}: name its repository in {file}"
        else:
            # rosdep/python.yaml names apt-backed keys python3-*, pip-backed ones *-pip or by
            # their PyPI name (mcap-ros2-support); a pip key records the PyPI package
            assert key.startswith("python3-") or "pip" in entry, key
    overlap = set(record["keys"]) & (set(record["pip_only"]) | set(record["venv_only"]))
    assert not overlap, overlap


def test_package_xml_uses_only_recorded_keys_as_recorded(record):
    deps = _package_deps()
    used = set().union(*deps.values())
    unknown = used - set(record["keys"])
    assert not unknown, (f"package.xml names keys not checked against ros/rosdistro "
                         f"(add them to {KEYS_FILE.relative_to(ROOT)}): {sorted(unknown)}")
    for key, entry in record["keys"].items():
        tags = DEPEND_TAGS[entry["depend"]]
        assert any(key in deps[t] for t in tags), \
            f"{key}: recorded as a {entry['depend']} dependency but package.xml has no {tags[0]}"


def test_package_xml_is_valid_for_catkin_pkg():
    """What colcon-ros and rosdep parse it with: format 3, no warning, no validation error."""
    import warnings

    if not importable("catkin_pkg"):
        need_extra("catkin_pkg", "colcon-ros's package.xml parser")
    from catkin_pkg.package import parse_package

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        package = parse_package(str(ROOT))
        package.validate()
    assert package.package_format == 3
    recorded = {k for k, e in yaml.safe_load(KEYS_FILE.read_text())["keys"].items()
                if e["depend"] == "exec"}
    assert {d.name for d in package.exec_depends} == recorded


def test_package_xml_declares_the_ros_packages_the_issue_names():
    deps = _package_deps()
    exec_deps = deps["exec_depend"] | deps["depend"]
    for key in ("rclpy", "rcl_interfaces", "lifecycle_msgs", "diagnostic_msgs", "std_msgs",
                "sensor_msgs", "geometry_msgs", "rosgraph_msgs", "builtin_interfaces",
                "launch", "launch_ros", "ament_index_python"):
        assert key in exec_deps, key
    assert "python3-pytest" in deps["test_depend"]
    # the old made-up keys that stopped `rosdep install`
    assert not {k for k in set().union(*deps.values()) if k.startswith("python3-mcap")}


@pytest.mark.slow
def test_every_import_of_the_package_and_launch_file_is_declared_or_pip_only(record):
    sources = sorted((ROOT / "spacecraft_fdi").rglob("*.py")) + sorted(
        (ROOT / "launch").glob("*.py"))
    found = _third_party(_imports(sources), local=set())
    provided = _provided(record, ("exec",))
    optional = record.get("optional", {})
    missing = {m: w[:3] for m, w in found.items()
               if m not in provided and m not in record["pip_only"] and m not in optional}
    assert not missing, (f"imported but neither an exec_depend key nor pip_only/optional in "
                         f"{KEYS_FILE.relative_to(ROOT)}: {missing}")
    venv = {m: w[:3] for m, w in found.items() if m in record["venv_only"]}
    assert not venv, f"the package must not import test-only extras: {venv}"
    # optional extras only inside functions: importing the package never needs them
    eager = {m: w[:3] for m, w in _imports(sources, module_level=True).items() if m in optional}
    assert not eager, f"optional-extra modules imported at module level: {eager}"
    setup = (ROOT / "setup.py").read_text(encoding="utf-8")
    for name, entry in optional.items():
        assert entry.get("extra") and entry.get("pip"), name
        if "key" in entry:
            assert entry["source"] in record["sources"], name
        assert entry["pip"] in setup or entry["extra"] not in setup, \
            f"{name}: setup.py has an extra {entry['extra']!r} without {entry['pip']}"


def test_every_import_of_the_tests_is_declared_pip_only_or_venv_only(record):
    tests = sorted((ROOT / "test").rglob("*.py"))
    local = {p.stem for p in tests}
    found = _third_party(_imports(tests), local=local)
    provided = _provided(record, ("exec", "test"))
    allowed = (set(provided) | set(record["pip_only"]) | set(record["venv_only"])
               | set(record.get("optional", {})))
    missing = {m: w[:3] for m, w in found.items() if m not in allowed}
    assert not missing, (f"tests import packages without a recorded key (test_depend), "
                         f"pip_only or venv_only entry: {missing}")


def test_every_message_package_named_in_the_sources_is_declared(record):
    """Message types named by string (``"sensor_msgs/msg/Imu"``, looked up dynamically by
    ``bag/schema.py``) and launch ``Node(package=...)`` need their package installed too."""
    exec_keys = {k for k, e in record["keys"].items() if e["depend"] == "exec"}
    named: dict[str, list[str]] = {}
    for path in sorted((ROOT / "spacecraft_fdi").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                m = MSGTYPE.match(node.value)
                if m:
                    named.setdefault(m.group(1), []).append(
                        f"{path.relative_to(ROOT)}:{node.lineno}")
    for path in sorted((ROOT / "launch").glob("*.launch.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call)):
            for kw in call.keywords:
                if kw.arg == "package" and isinstance(kw.value, ast.Constant):
                    named.setdefault(kw.value.value, []).append(
                        f"{path.relative_to(ROOT)}:{call.lineno}")
    assert named, "the scan found no message type at all: pattern broken?"
    missing = {pkg: w[:3] for pkg, w in named.items() if pkg not in exec_keys}
    assert not missing, f"ROS packages named but not exec_depend: {missing}"


def test_readme_tells_a_ros_user_how_rosdep_installs_the_pip_keys(record):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Building and running on a ROS 2 Jazzy install", 1)[1]
    section = section.split("\n## ", 1)[0]
    assert "rosdep install" in section
    pip_keys = [key for key, e in record["keys"].items() if "pip" in e]
    assert pip_keys, "no pip key recorded"
    for key in pip_keys:        # named, for the PEP 668 note and the venv route's --skip-keys
        assert key in section, f"README's ROS section does not name the pip key {key}"
    # PEP 668 (Ubuntu Noble): never a bare system-wide pip install
    assert "PIP_BREAK_SYSTEM_PACKAGES=1 rosdep install" in section
    assert "--system-site-packages" in section
    pip_lines = [ln for ln in section.splitlines() if "pip install" in ln]
    direct = [name for name, e in record["pip_only"].items() if "via" not in e]
    for name in direct:
        assert any(re.search(rf"\b{re.escape(record['pip_only'][name]['pip'])}\b", ln)
                   for ln in pip_lines), f"README's ROS section does not pip install {name}"
