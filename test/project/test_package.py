# SPDX-License-Identifier: Apache-2.0
"""The package as users install it: metadata, LICENSE, CLI entry, colcon build, ROS-free core.

Runs in the project venv and under ``colcon test`` on a ROS install alike: executables are
looked up where each installs them (the venv's ``bin/``, ``PATH``, the ament prefix's
``lib/spacecraft_fdi/``), colcon as ``python -m colcon`` or on ``PATH``; a missing venv extra
fails the test in the venv and skips it elsewhere (conftest's ``need_extra``).
"""

from __future__ import annotations

import configparser
import hashlib
import os
import re
import shutil
import signal
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from conftest import ROOT, importable, need_extra, wait_for

from spacecraft_fdi import __version__
from spacecraft_fdi.cli import SUBCOMMANDS, build_parser, main


def test_package_xml_is_format_3_with_the_runtime_dependencies():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == "spacecraft_fdi"
    assert root.findtext("export/build_type") == "ament_python"
    exec_deps = {e.text for e in root.findall("exec_depend")}
    for dep in ("rclpy", "std_msgs", "sensor_msgs", "geometry_msgs", "diagnostic_msgs",
                "builtin_interfaces", "rosgraph_msgs", "python3-numpy", "python3-scipy",
                "python3-sympy", "python3-networkx", "python3-yaml"):
        assert dep in exec_deps, dep
    assert "python3-pytest" in {e.text for e in root.findall("test_depend")}
    assert root.findtext("version") == __version__


def test_setup_cfg_puts_scripts_where_ros2_run_finds_them():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    assert cfg["develop"]["script_dir"] == "$base/lib/spacecraft_fdi"
    assert cfg["install"]["install_scripts"] == "$base/lib/spacecraft_fdi"


def test_version_flag_prints_the_package_xml_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"spacecraft-fdi {__version__}"


def test_help_lists_every_subcommand():
    text = build_parser().format_help()
    for name in SUBCOMMANDS:
        assert name in text, name
    # Every listed subcommand module exists: none is silently missing.
    for name in SUBCOMMANDS:
        assert (ROOT / "spacecraft_fdi" / "cli" / f"{name}.py").is_file(), name


def _console_script(name: str) -> Path | None:
    """The installed console script ``name``: the running venv's ``bin/``, else ``PATH``, else
    the ament prefix's ``lib/spacecraft_fdi/`` (a colcon install, where ``ros2 run`` looks)."""
    candidates = [Path(sys.prefix) / "bin" / name]
    found = shutil.which(name)
    if found:
        candidates.append(Path(found))
    try:
        from ament_index_python.packages import get_package_prefix

        candidates.append(Path(get_package_prefix("spacecraft_fdi")) / "lib" / "spacecraft_fdi"
                          / name)
    except Exception:  # noqa: BLE001 - no ament index entry: not a colcon install
        pass
    return next((c for c in candidates if c.is_file() and os.access(c, os.X_OK)), None)


def test_console_script_runs():
    exe = _console_script("spacecraft-fdi")
    if exe is None:
        need_extra("the spacecraft-fdi console script",
                   "not in the venv's bin/, on PATH or in the ament prefix's lib/spacecraft_fdi")
    out = subprocess.run([str(exe), "--help"], capture_output=True, text=True, check=True)
    assert "usage: spacecraft-fdi" in out.stdout
    # the module form runs the same command line (for environments without the script)
    mod = subprocess.run([sys.executable, "-m", "spacecraft_fdi", "--help"], capture_output=True,
                         text=True, check=True, cwd=ROOT)
    assert mod.stdout == out.stdout


@pytest.mark.parametrize(("flag", "outcome"), [("1", "Failed"), ("0", "Skipped")])
def test_missing_venv_extra_fails_in_the_venv_and_skips_elsewhere(monkeypatch, flag, outcome):
    import conftest

    monkeypatch.setenv("SPACECRAFT_FDI_REQUIRE_EXTRAS", flag)
    assert conftest.extras_required() is (flag == "1")
    expected = pytest.fail.Exception if outcome == "Failed" else pytest.skip.Exception
    with pytest.raises(expected, match=r"rosbags is not installed .*venv's test extras"):
        conftest.need_extra("rosbags", "an independent reader")
    # an unmarked test's ModuleNotFoundError of a venv-only module: the same
    with pytest.raises(expected, match="rosbags is not installed"):
        conftest._skip_missing_venv_module(ModuleNotFoundError("x", name="rosbags.highlevel"))
    # any other missing module is left alone (a real error)
    conftest._skip_missing_venv_module(ModuleNotFoundError("x", name="numpy"))


def test_project_venv_requires_the_extras(monkeypatch):
    import conftest

    monkeypatch.delenv("SPACECRAFT_FDI_REQUIRE_EXTRAS", raising=False)
    assert conftest.extras_required() is (Path(sys.prefix).resolve() == ROOT / ".venv")


APACHE_2_SHA256 = "cfc7749b96f63bd31c3c42b5c471bf756814053e847c10f3eb003417bc523d30"
"""sha256 of the Apache License 2.0 text as the ASF distributes it (LICENSE-2.0.txt)."""


def test_license_file_is_the_apache_2_text_package_xml_declares():
    text = (ROOT / "LICENSE").read_bytes()
    assert hashlib.sha256(text).hexdigest() == APACHE_2_SHA256
    root = ET.parse(ROOT / "package.xml").getroot()
    assert [e.text for e in root.findall("license")] == ["Apache-2.0"]
    assert re.search(r'license="Apache-2.0"', (ROOT / "setup.py").read_text())


def test_every_python_source_carries_the_spdx_license_identifier():
    files = [p for d in ("spacecraft_fdi", "test", "bench", "launch")
             for p in (ROOT / d).rglob("*.py")] + [ROOT / "setup.py"]
    missing = [str(p.relative_to(ROOT)) for p in files
               if "# SPDX-License-Identifier: Apache-2.0" not in
               p.read_text(encoding="utf-8").splitlines()[:2]]
    assert not missing, missing


def test_pytest_config_serves_colcon_test():
    """colcon test runs pytest in the package directory: pytest.ini must find the tests and
    register every marker the suite uses (unknown markers are errors under --strict-markers)."""
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "pytest.ini")
    assert cfg["pytest"]["testpaths"].split() == ["test"]
    registered = {line.split(":")[0].split("(")[0].strip()
                  for line in cfg["pytest"]["markers"].strip().splitlines()}
    used = set()
    for path in (ROOT / "test").rglob("*.py"):
        used |= set(re.findall(r"pytest\.mark\.(\w+)", path.read_text(encoding="utf-8")))
    builtin = {"parametrize", "skip", "skipif", "xfail", "usefixtures", "filterwarnings",
               "xdist_group"}      # pytest-xdist's own, added by conftest under --dist loadgroup
    assert used - builtin <= registered, used - builtin - registered
    assert "venv" in registered


ADAPTERS_AND_ENTRIES = {"bag", "ros", "cli", "demo", "__main__", "__init__"}
CORE_MODULES = sorted(p.stem for p in (ROOT / "spacecraft_fdi").iterdir()
                      if (p.suffix == ".py" or (p / "__init__.py").is_file())
                      and p.stem not in ADAPTERS_AND_ENTRIES)
"""Everything below the bag adapter (docs/ARCHITECTURE.md, "Layers"): found, not listed, so
a new core module or package (report/, budget.py...) is covered the day it is added."""


ROS_PACKAGES = {"rclpy", "rcl_interfaces", "rosidl_runtime_py", "rosidl_parser", "rosgraph_msgs",
                "builtin_interfaces", "std_msgs", "sensor_msgs", "geometry_msgs",
                "diagnostic_msgs", "ament_index_python", "launch", "launch_ros"}


def test_core_sources_import_no_ros_package_even_lazily():
    """An AST scan: function-level imports count too (sys.modules would not see them)."""
    import ast

    allowed = {"resources.py": {"ament_index_python"}}  # share-dir lookup of a colcon install
    offenders = []
    for name in CORE_MODULES:
        base = ROOT / "spacecraft_fdi" / name
        files = sorted(base.rglob("*.py")) if base.is_dir() else [base.with_suffix(".py")]
        for path in files:
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Import):
                    mods = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                    mods = [node.module]
                else:
                    continue
                for mod in mods:
                    top = mod.split(".")[0]
                    if top in ROS_PACKAGES and top not in allowed.get(path.name, set()):
                        offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} {mod}")
    assert not offenders, offenders


def test_core_never_imports_rclpy():
    code = (
        "import importlib, pkgutil, sys\n"
        "import spacecraft_fdi\n"
        f"for name in {CORE_MODULES!r}:\n"
        "    mod = importlib.import_module('spacecraft_fdi.' + name)\n"
        "    for info in pkgutil.walk_packages(getattr(mod, '__path__', []), mod.__name__ + '.'):\n"
        "        importlib.import_module(info.name)\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('rclpy', 'sensor_msgs', 'geometry_msgs', 'std_msgs', 'diagnostic_msgs'))\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr


def _colcon() -> list[str] | None:
    """``python -m colcon`` with this interpreter (what the README's ROS steps run, so the
    installed executables get this interpreter's ``#!``), else ``colcon`` on PATH."""
    if importable("colcon_core"):
        return [sys.executable, "-m", "colcon"]
    found = shutil.which("colcon")
    return [found] if found else None


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory) -> Path:
    colcon = _colcon()
    if colcon is None:
        need_extra("colcon", "pip install colcon-core colcon-ros colcon-bash (the test extras), "
                   "or apt install python3-colcon-common-extensions")
    work = tmp_path_factory.mktemp("colcon")
    src = work / "src" / "spacecraft_fdi"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "install", "log", "__pycache__", "*.egg-info", "demo_out"))
    out = subprocess.run(
        [*colcon, "build", "--merge-install", "--base-paths", str(work / "src"),
         "--build-base", str(work / "build"), "--install-base", str(work / "install")],
        cwd=work, capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return work / "install"


@pytest.mark.slow
def test_colcon_build_installs_executables_index_and_share(colcon_install: Path):
    lib = colcon_install / "lib" / "spacecraft_fdi"
    for exe in ("fdi_node", "sim_node", "spacecraft-fdi"):
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), exe
    index = colcon_install / "share" / "ament_index" / "resource_index" / "packages"
    assert (index / "spacecraft_fdi").is_file()
    share = colcon_install / "share" / "spacecraft_fdi"
    assert (share / "package.xml").is_file()
    for rel in Path(ROOT / "config").rglob("*"):
        if rel.is_file():
            assert (share / "config" / rel.relative_to(ROOT / "config")).is_file(), rel
    launch_files = sorted(p.name for p in (ROOT / "launch").glob("*.launch.py"))
    assert launch_files, "no launch files in launch/"
    for name in launch_files:
        assert (share / "launch" / name).is_file(), name
    # the shipped aggregator configuration and Foxglove layout are where docs/ros.md says
    assert (share / "config" / "diagnostic_aggregator.yaml").is_file()
    assert (share / "config" / "foxglove" / "spacecraft_fdi.json").is_file()


@pytest.mark.slow
def test_colcon_build_from_a_venv_puts_its_interpreter_in_the_executables(colcon_install: Path):
    """The README's ROS steps rely on it: ``python -m colcon build`` run by the venv's python
    (``--system-site-packages``, with the pip-only ``mcap``) writes that python into the
    ``#!`` line, so ``ros2 run``/``ros2 launch`` start the nodes where ``mcap`` imports."""
    if _colcon()[0] != sys.executable:
        pytest.skip("colcon is not importable by this interpreter (colcon from PATH)")
    for exe in ("fdi_node", "sim_node", "spacecraft-fdi"):
        first = (colcon_install / "lib" / "spacecraft_fdi" / exe).read_text().splitlines()[0]
        assert Path(first.removeprefix("#!").split()[0]) == Path(sys.executable), (exe, first)


def _install_env(install: Path) -> dict[str, str]:
    env = dict(os.environ)
    site = next((install / "lib").glob("python3*/site-packages"))
    env["PYTHONPATH"] = f"{site}{os.pathsep}{env.get('PYTHONPATH', '')}"
    env["AMENT_PREFIX_PATH"] = f"{install}{os.pathsep}{sys.prefix}"
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.mark.slow
@pytest.mark.ros
@pytest.mark.parametrize("exe", ["fdi_node", "sim_node"])
def test_installed_nodes_start_and_stop_on_sigint(colcon_install: Path, exe: str, tmp_path):
    import rclpy

    env = _install_env(colcon_install)
    # The installed copy must be the one that runs, with its share/ from the ament index.
    check = subprocess.run(
        [sys.executable, "-c", "import spacecraft_fdi.resources as r; print(r.share_dir())"],
        env=env, capture_output=True, text=True, cwd=tmp_path, check=True)
    assert Path(check.stdout.strip()) == colcon_install / "share" / "spacecraft_fdi"

    proc = subprocess.Popen([str(colcon_install / "lib" / "spacecraft_fdi" / exe)], env=env,
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("test_probe_" + exe, context=context)
    try:
        # Up = in the graph with its first output publisher (fdi_node builds its residuals
        # first); SIGINT during start-up must be clean too, but that is not what this checks.
        topic = {"fdi_node": "/fdi/residuals", "sim_node": "/gyro"}[exe]
        wait_for(lambda: proc.poll() is None and exe in node.get_node_names()
                 and node.count_publishers(topic) >= 1, 60.0,
                 what=f"{exe} to appear in the ROS graph with a publisher on {topic}")
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=20)
        output = proc.stdout.read() if proc.stdout else ""
        assert rc == 0, output
        assert not re.search(r"Traceback", output), output
    finally:
        if proc.poll() is None:
            proc.kill()
        node.destroy_node()
        rclpy.shutdown(context=context)
