# SPDX-License-Identifier: Apache-2.0
"""launch/fdi_demo.launch.py: compiles, names declared executables and existing params files.

``launch``/``launch_ros`` are not installable in the venv, so the file is checked statically
(it runs on a ROS 2 Jazzy install: ``ros2 launch spacecraft_fdi fdi_demo.launch.py``).
"""

from __future__ import annotations

import ast
import py_compile
import re

import yaml
from conftest import ROOT

LAUNCH = ROOT / "launch" / "fdi_demo.launch.py"


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, "id", getattr(n.func, "attr", None)) == name]


def _kw(call: ast.Call, key: str):
    for kw in call.keywords:
        if kw.arg == key and isinstance(kw.value, ast.Constant):
            return kw.value.value
    return None


def test_launch_file_compiles(tmp_path):
    py_compile.compile(str(LAUNCH), cfile=str(tmp_path / "launch.pyc"), doraise=True)
    tree = ast.parse(LAUNCH.read_text())
    names = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert "generate_launch_description" in names


def test_launch_file_names_declared_executables():
    setup = (ROOT / "setup.py").read_text()
    scripts = set(re.findall(r'"(\w+) = spacecraft_fdi\.[\w.]+:main"', setup))
    tree = ast.parse(LAUNCH.read_text())
    nodes = [n for n in _calls(tree, "Node") if _kw(n, "package") is None]  # package=PACKAGE
    executables = {_kw(n, "executable") for n in nodes}
    assert executables == {"sim_node", "fdi_node"}
    assert executables <= scripts
    assert 'PACKAGE = "spacecraft_fdi"' in LAUNCH.read_text()


def test_launch_file_starts_the_aggregator_only_on_request():
    tree = ast.parse(LAUNCH.read_text())
    args = {c.args[0].value: _kw(c, "default_value") for c in _calls(tree, "DeclareLaunchArgument")}
    assert args["aggregator"] == "false"
    others = [n for n in _calls(tree, "Node") if _kw(n, "package") is not None]
    assert [(_kw(n, "package"), _kw(n, "executable")) for n in others] == [
        ("diagnostic_aggregator", "aggregator_node")]
    (agg,) = others
    cond = next(kw.value for kw in agg.keywords if kw.arg == "condition")
    assert getattr(cond.func, "id", None) == "IfCondition"
    (config,) = cond.args
    assert getattr(config.func, "id", None) == "LaunchConfiguration"
    assert config.args[0].value == "aggregator"
    # its params file is the packaged aggregator configuration
    params = next(kw.value for kw in agg.keywords if kw.arg == "parameters")
    assert ast.unparse(params) == "[aggregator_params]"
    assert "PathJoinSubstitution([share, 'config', 'diagnostic_aggregator.yaml'])" in \
        ast.unparse(tree)


def test_launch_file_params_files_exist_and_match_node_names():
    tree = ast.parse(LAUNCH.read_text())
    files = [c.value for c in ast.walk(tree)
             if isinstance(c, ast.Constant) and isinstance(c.value, str)
             and c.value.endswith(".yaml")]
    assert sorted(files) == ["diagnostic_aggregator.yaml", "fdi.yaml", "sim_node.yaml"]
    for name in files:
        path = ROOT / "config" / name
        assert path.is_file(), f"launch file names a missing params file {path}"
        doc = yaml.safe_load(path.read_text())
        # keyed "/**" (any node name, any namespace: docs/ros.md)
        assert list(doc) == ["/**"], f"{path}: not keyed '/**'"
        assert "ros__parameters" in doc["/**"], f"{path}: not a ROS params file"
