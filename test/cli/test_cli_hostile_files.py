# SPDX-License-Identifier: Apache-2.0
"""Issue 16, files and inputs: broken, hostile or absurd files and options get one-line errors.

Every YAML reader (model, scenario, simulator configuration, selection, thresholds) goes through
``model.loader.read_yaml``: UTF-8 with the byte position, duplicate keys at any depth, alias
bombs, deep nesting, oversized files. Scenario fields are checked for types and for faults after
the run's end; the CLI refuses ``inf``/``nan`` options and ``simulate`` runs longer than
``--max-duration``; every CLI writer turns a full disk (``/dev/full``) into one line; ``select``
never writes into the package's config directory unless ``--install-default``.
The catalogue of these inputs and their results is docs/fault-catalogue.md.
"""

from __future__ import annotations

import itertools
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from spacecraft_fdi.cli import main
from spacecraft_fdi.detection.thresholds import load_thresholds
from spacecraft_fdi.errors import ConfigError, FdiError, InterfaceError, ModelError, ScenarioError
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.model import load_model
from spacecraft_fdi.model.loader import MAX_YAML_ALIASES, read_yaml
from spacecraft_fdi.resources import config_path, packaged_model_path
from spacecraft_fdi.selection import load_selection
from spacecraft_fdi.sim import load_scenario, load_sim_config

SCENARIO = "duration: 100.0\nseed: 1\nfaults:\n  - {target: gyro1, type: bias, start: 10.0, " \
           "magnitude: 0.001}\n"

# (loader, error class, packaged file to start from)
READERS: list[tuple[Callable[[Path], Any], type[FdiError], Path]] = [
    (load_model, ModelError, packaged_model_path()),
    (load_scenario, ScenarioError, config_path("scenarios", "case1.yaml")),
    (load_selection, ConfigError, config_path("selection.yaml")),
    (load_thresholds, ConfigError, config_path("thresholds.yaml")),
    (load_interface, InterfaceError, config_path("interfaces", "deep_space_probe.yaml")),
]
IDS = ["model", "scenario", "selection", "thresholds", "interface"]


def _copy(src: Path, tmp_path: Path, extra: bytes = b"") -> Path:
    """Copy a packaged file next to what it refers to (model paths are relative)."""
    out = tmp_path / src.name
    data = src.read_bytes()
    out.write_bytes(data + extra)
    if src.parent == config_path():  # selection and thresholds name models/...
        shutil.copytree(config_path("models"), tmp_path / "models", dirs_exist_ok=True)
    return out


@pytest.mark.parametrize(("load", "error", "src"), READERS, ids=IDS)
def test_every_reader_refuses_non_utf8_naming_file_and_byte(load, error, src, tmp_path):
    lines = src.read_bytes().count(b"\n")
    offset = len(src.read_bytes()) + len(b"# caf")
    path = _copy(src, tmp_path, b"# caf\xe9 latin-1\n")
    message = (re.escape(f"{path}:{lines + 1}:6: not UTF-8: byte 0xe9 at byte offset {offset} ")
               + r"\(invalid continuation byte\)$")
    with pytest.raises(error, match=message):
        load(path)
    assert load(_copy(src, tmp_path)) is not None  # the clean copy loads


def test_sim_config_refuses_non_utf8(tmp_path):
    src = config_path("sim.yaml")
    shutil.copytree(config_path("models"), tmp_path / "models")
    bad = tmp_path / "sim.yaml"
    bad.write_bytes(src.read_bytes().replace(b"model:", b"\xff\xfemodel:", 1))
    with pytest.raises(ScenarioError, match=r"sim\.yaml:\d+:1: not UTF-8: byte 0xff"):
        load_sim_config(bad)


def test_non_utf8_scenario_on_the_command_line_is_one_line(tmp_path, capsys):
    bad = tmp_path / "s.yaml"
    bad.write_bytes(SCENARIO.encode() + b"description: \x80\n")
    assert main(["simulate", "--scenario", str(bad), "--out", str(tmp_path / "x.mcap")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not UTF-8: byte 0x80" in err and "Traceback" not in err


@pytest.mark.parametrize(("text", "where", "key"), [
    ("a: 1\nb: 2\na: 3\n", "3:1", "a"),
    ("top:\n  inner:\n    x: 1\n    y: 2\n    x: 5\n", "5:5", "x"),
    ("list:\n  - {p: 1, q: 2, p: 3}\n", "2:18", "p"),
])
def test_duplicate_keys_are_refused_at_any_depth(tmp_path, text, where, key):
    path = tmp_path / "d.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape(f"d.yaml:{where}: not valid YAML: "
                                                    f"duplicate key '{key}' (first on line")):
        read_yaml(path, error=ConfigError)


def test_second_equations_key_in_a_model_is_refused(tmp_path):
    text = packaged_model_path().read_text(encoding="utf-8")
    path = tmp_path / "m.yaml"
    path.write_text(text + "equations:\n  - {id: X, group: g, lhs: wx, expr: 'wx = 0'}\n",
                    encoding="utf-8")
    line = text.count("\n") + 1
    with pytest.raises(ModelError, match=rf"m\.yaml:{line}:1: not valid YAML: duplicate key "
                                         r"'equations' \(first on line \d+\)"):
        load_model(path)


def test_merge_keys_and_small_aliases_still_work(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text("base: &b {x: 1, y: 2}\nd:\n  <<: *b\n  x: 3\nlist: [*b, *b]\n",
                    encoding="utf-8")
    data = read_yaml(path)
    assert data["d"]["x"] == 3 and data["d"]["y"] == 2 and data["list"][1]["y"] == 2


def _bomb(levels: int = 9, width: int = 8) -> str:
    """Billion laughs: each level holds ``width`` aliases of the one below (8**9 strings)."""
    node = "&a0 [" + ", ".join(['"lol"'] * width) + "]"
    for i in range(1, levels + 1):
        node = f"&a{i} [{node}, " + ", ".join([f"*a{i - 1}"] * (width - 1)) + "]"
    return node


def test_alias_bomb_in_a_scenario_description_is_refused_quickly(tmp_path, capsys):
    path = tmp_path / "bomb.yaml"
    path.write_text(SCENARIO + "description: " + _bomb() + "\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"bomb\.yaml:5:\d+: not valid YAML: aliases expand "
                                            r"the document past 100000 nodes \(alias bomb\?\)"):
        load_scenario(path)
    assert main(["simulate", "--scenario", str(path), "--out", str(tmp_path / "x.mcap")]) == 2
    assert "alias bomb" in capsys.readouterr().err


@pytest.mark.parametrize(("text", "message"), [
    ("a: &x [1, *x]\n", r"1:4: not valid YAML: an alias refers to a collection that contains it"),
    ("a: &x 1\nb: [" + ", ".join(["*x"] * (MAX_YAML_ALIASES + 1)) + "]\n",
     rf"2:\d+: not valid YAML: more than {MAX_YAML_ALIASES} aliases \(alias bomb\?\)"),
    ("a: " + "[" * 70 + "]" * 70 + "\n", r"1:\d+: not valid YAML: nested deeper than 64 levels"),
    ("a: 1\n__line__: 3\n", r"2:1: not valid YAML: key '__line__' is reserved \(line numbers\)"),
    ('a: "\x01"\n', r"1:5: not valid YAML: special characters are not allowed "
                    r"\(character #x0001\)"),
])
def test_hostile_yaml_structures_are_one_line_errors(tmp_path, text, message):
    path = tmp_path / "h.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match=r"h\.yaml:" + message + "$"):
        read_yaml(path, error=ConfigError)


def test_ros_params_files_get_the_same_checks(tmp_path):
    from spacecraft_fdi.ros.paramsfile import check_params_files

    good = config_path("fdi.yaml")
    assert check_params_files(["fdi_node", "--ros-args", "--params-file", str(good), "-p",
                               "x:=1"]) == [good]
    assert check_params_files(["fdi_node", "--params-file", "ignored-outside-ros-args"]) == []
    bad = tmp_path / "p.yaml"
    bad.write_bytes(good.read_bytes() + b"# caf\xe9\n")
    with pytest.raises(ConfigError, match=r"p\.yaml:\d+:6: not UTF-8: byte 0xe9"):
        check_params_files(["n", "--ros-args", "--params-file", str(bad)])
    dup = tmp_path / "d.yaml"
    dup.write_text("fdi_node:\n  ros__parameters:\n    eval_rate_hz: 10.0\n"
                   "    eval_rate_hz: 20.0\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"d\.yaml:4:5: not valid YAML: duplicate key "
                                          r"'eval_rate_hz' \(first on line 3\)"):
        check_params_files(["n", "--ros-args", f"--params-file={dup}"])


def test_endless_or_huge_files_are_not_read_whole():
    with pytest.raises(ModelError, match=r"/dev/zero: larger than 16777216 bytes, not read"):
        load_model("/dev/zero")
    with pytest.raises(ModelError, match=r": cannot read: Is a directory"):
        load_model(config_path())


# -- scenarios -------------------------------------------------------------------------------

@pytest.mark.parametrize(("body", "message"), [
    ("duration: 100\nfaults:\n  - {target: [gyro1], type: bias, start: 1, magnitude: 0.1}\n",
     r"faults\[0\]: field 'target' must be a name \(a string\), got list \['gyro1'\]"),
    ("duration: 100\nfaults:\n  - {target: gyro1, type: {a: 1}, start: 1, magnitude: 0.1}\n",
     r"faults\[0\]: field 'type' must be a name \(a string\), got dict"),
    ("duration: .inf\n", r"field 'duration' must be a finite number, got inf"),
    ("duration: .nan\n", r"field 'duration' must be a finite number, got nan"),
    ("duration: 100\nfaults:\n  - {target: gyro1, type: bias, start: .inf, magnitude: 0.1}\n",
     r"faults\[0\]: field 'start' must be a finite number, got inf"),
    ("duration: 100\nfaults:\n  - {target: gyro1, type: bias, start: 1, end: .nan, "
     "magnitude: 0.1}\n", r"faults\[0\]: field 'end' must be a finite number, got nan"),
    ("duration: 100\nfaults:\n  - {target: gyro1, type: bias, start: 1, magnitude: -.inf}\n",
     r"faults\[0\]: field 'magnitude' must be a finite number, got -inf"),
    ("duration: 100\nfaults:\n  - {target: gyro1, type: bias, start: 100, magnitude: 0.1}\n",
     r"faults\[0\]: field 'start' \(100 s\) is at or after the end of the run \(duration 100 s\)"),
    ("duration: 100\nfaults:\n  - {target: uv_x, type: dropout, start: 1, end: 5}\n"
     "  - {target: gyro1, type: bias, start: 250, magnitude: 0.1}\n",
     r"faults\[1\]: field 'start' \(250 s\) is at or after the end of the run"),
])
def test_bad_scenario_fields_name_file_entry_and_field(tmp_path, body, message):
    path = tmp_path / "sc.yaml"
    path.write_text(body, encoding="utf-8")
    with pytest.raises(ScenarioError, match=re.escape(str(path)) + ": " + message):
        load_scenario(path)


def test_sim_config_refuses_infinite_values(tmp_path):
    shutil.copytree(config_path("models"), tmp_path / "models")
    text = config_path("sim.yaml").read_text(encoding="utf-8")
    bad = tmp_path / "sim.yaml"
    bad.write_text(re.sub(r"(?m)^integration_step:.*$", "integration_step: .inf", text),
                   encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"field 'integration_step' must be a finite number"):
        load_sim_config(bad)


@pytest.mark.parametrize(("pattern", "value", "message"), [
    (r"(?m)^integration_step:.*$", "integration_step: 1.0e-300",
     r"field 'integration_step' must be >= 1e-05 s, got 1e-300"),
    (r"(?m)^  gyro: 10\.0", "  gyro: 1.0e+9",
     r"field 'rates.gyro' must be <= 10000 Hz, got 1e\+09"),
])
def test_sim_config_refuses_absurd_rates_and_steps(tmp_path, pattern, value, message):
    shutil.copytree(config_path("models"), tmp_path / "models")
    text = config_path("sim.yaml").read_text(encoding="utf-8")
    bad = tmp_path / "sim.yaml"
    bad.write_text(re.sub(pattern, value, text, count=1), encoding="utf-8")
    with pytest.raises(ScenarioError, match=re.escape(str(bad)) + ": " + message):
        load_sim_config(bad)


def test_simulate_refuses_runs_beyond_max_duration_before_writing(tmp_path, capsys):
    out = tmp_path / "x.mcap"
    assert main(["simulate", "--scenario", "nominal", "--duration", "1e9", "--out",
                 str(out)]) == 2
    assert ("--duration (1e+09 s) exceeds --max-duration (1e+06 s)"
            in capsys.readouterr().err)
    assert not out.exists()
    long = tmp_path / "long.yaml"
    long.write_text("duration: 5000\n", encoding="utf-8")
    assert main(["simulate", "--scenario", str(long), "--max-duration", "100", "--out",
                 str(out)]) == 2
    assert (f"{long}: field 'duration' (5000 s) exceeds --max-duration (100 s)"
            in capsys.readouterr().err)
    assert not out.exists()
    assert main(["simulate", "--scenario", "nominal", "--duration", "1", "--max-duration",
                 "1", "--out", str(out)]) == 0


# -- command-line options ----------------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["replay", "x.mcap", "--rate", "inf"],
    ["replay", "x.mcap", "--max-staleness", "nan"],
    ["replay", "x.mcap", "--leak", "inf"],
    ["calibrate", "--simulate", "nominal", "--margin", "nan", "--out", "t.yaml"],
    ["calibrate", "--simulate", "nominal", "--duration", "inf", "--out", "t.yaml"],
    ["simulate", "--scenario", "nominal", "--duration", "inf", "--out", "x.mcap"],
    ["simulate", "--scenario", "nominal", "--max-duration", "inf", "--out", "x.mcap"],
    ["select", "--time-limit", "nan", "--no-write"],
    ["select", "--tie-break", "inf", "--no-write"],
    ["report", "--duration", "inf", "--out", "r"],
])
def test_infinite_or_nan_numeric_options_are_refused(argv, capsys):
    option = next(a for a, v in itertools.pairwise(argv) if v in ("inf", "-inf", "nan"))
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert re.fullmatch(rf"spacecraft-fdi {argv[0]}: error: {option} must be a finite number, "
                        r"got (inf|-inf|nan)\n", err), err


# -- outputs on a full disk ------------------------------------------------------------------

def _one_line_error(err: str, needle: str) -> None:
    """The error is one line, the last one; a long command's progress lines (stderr, every
    5 s off a terminal: spacecraft_fdi/progress.py) may come before it, never after."""
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert err.endswith("\n") and lines, err
    assert needle in lines[-1] and ": error: " in lines[-1], err
    assert not any("error" in ln for ln in lines[:-1]), err


@pytest.mark.parametrize(("argv", "needle"), [
    (["analyze", "--json", "/dev/full"], "/dev/full: cannot write JSON: No space left on device"),
    (["select", "--no-write", "--json", "/dev/full"], "/dev/full: cannot write JSON"),
    (["select", "--out", "/dev/full"],
     "/dev/full: cannot write the selection file: No space left on device"),
    (["simulate", "--scenario", "nominal", "--duration", "5", "--out", "/dev/full"],
     "/dev/full: cannot write the MCAP bag: No space left on device"),
])
def test_cli_writers_on_a_full_disk_are_one_line_errors(argv, needle, capsys):
    assert main(argv) == 2
    _one_line_error(capsys.readouterr().err, needle)


def test_write_selection_raises_config_error_naming_the_file():
    from spacecraft_fdi.selection import Selection, write_selection

    sel = load_selection()
    with pytest.raises(ConfigError, match=r"^/dev/full: cannot write the selection file: No "
                                          r"space left on device$"):
        write_selection("/dev/full", Selection(model=sel.model, level=sel.level, mode=sel.mode,
                                               causality=None, solver="x", optimal=False,
                                               arrs=sel.arrs))


@pytest.mark.slow
def test_calibrate_on_a_full_disk(tmp_path, capsys):
    assert main(["calibrate", "--simulate", "nominal", "--seeds", "1", "--duration", "300",
                 "--out", "/dev/full"]) == 2
    _one_line_error(capsys.readouterr().err, "/dev/full: cannot write thresholds: No space left")


@pytest.mark.slow
def test_replay_outputs_on_a_full_disk(tmp_path, capsys):
    bag = tmp_path / "n.mcap"
    assert main(["simulate", "--scenario", "nominal", "--duration", "30", "--out",
                 str(bag)]) == 0
    capsys.readouterr()
    assert main(["replay", str(bag), "--out", "/dev/full"]) == 2
    _one_line_error(capsys.readouterr().err, "/dev/full: cannot write the results MCAP: No "
                    "space left on device")
    assert main(["replay", str(bag), "--json", "/dev/full"]) == 2
    _one_line_error(capsys.readouterr().err, "/dev/full: cannot write JSON")


@pytest.mark.slow
def test_report_on_a_full_disk(tmp_path, capsys):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "report.md").symlink_to("/dev/full")  # the report's own file lands on a full device
    assert main(["report", "--cases", "none", "--no-full-graph", "--out", str(out)]) == 2
    _one_line_error(capsys.readouterr().err, f"{out}: cannot write the report: No space left")
    # before any section: report.md is written first (no figure drawn for nothing)
    assert list((out / "figures").glob("*.png")) == []
    assert main(["report", "--cases", "none", "--out", "/dev/full/r"]) == 2
    _one_line_error(capsys.readouterr().err, "/dev/full/r")


@pytest.mark.slow
def test_stdout_on_a_full_disk_is_one_line(tmp_path):
    code = "import sys; from spacecraft_fdi.cli import main; sys.exit(main(sys.argv[1:]))"
    for args in (["analyze", "--json", "-"], ["analyze"]):
        with open("/dev/full", "w") as full:
            proc = subprocess.run([sys.executable, "-c", code, *args], stdout=full,
                                  stderr=subprocess.PIPE, text=True, timeout=120, check=False)
        assert proc.returncode == 2, proc.stderr
        _one_line_error(proc.stderr, "<stdout>: cannot write")


# -- select never writes into the package ----------------------------------------------------

def test_select_writes_selection_yaml_in_the_cwd_and_leaves_the_packaged_file(
        tmp_path, monkeypatch, capsys):
    packaged = config_path("selection.yaml")
    before = (packaged.read_bytes(), packaged.stat().st_mtime_ns)
    monkeypatch.chdir(tmp_path)
    assert main(["select", "--mode", "paper", "--json", str(tmp_path / "s.json")]) == 0
    assert "selection written to selection.yaml" in capsys.readouterr().out
    assert load_selection(tmp_path / "selection.yaml").selected == (
        "ARR1", "ARR2", "ARR3", "ARR4", "ARR7", "ARR8")
    assert (packaged.read_bytes(), packaged.stat().st_mtime_ns) == before


@pytest.mark.slow
def test_select_refuses_the_package_config_directory_without_install_default(
        tmp_path, monkeypatch, capsys):
    fake_pkg = tmp_path / "share" / "config"
    fake_pkg.mkdir(parents=True)
    monkeypatch.setattr("spacecraft_fdi.selection.default_selection_path",
                        lambda: fake_pkg / "selection.yaml")
    monkeypatch.chdir(fake_pkg)
    assert main(["select", "--mode", "paper", "--no-write"]) == 0
    capsys.readouterr()
    assert main(["select", "--mode", "paper"]) == 2
    assert "is in the package's config directory" in capsys.readouterr().err
    assert main(["select", "--mode", "paper", "--out", str(fake_pkg / "other.yaml")]) == 2
    assert "--install-default" in capsys.readouterr().err
    assert not list(fake_pkg.iterdir())
    assert main(["select", "--mode", "paper", "--criterion", "strong",
                 "--install-default"]) == 0
    assert load_selection(fake_pkg / "selection.yaml") == load_selection()


@pytest.mark.parametrize("node", ["fdi_node", "sim_node"])
@pytest.mark.parametrize("content,message", [
    (b"/**:\n  ros__parameters:\n    log_path: caf\xe9\n", r"not UTF-8: byte 0xe9"),
    (b"/**:\n  ros__parameters:\n    latch: true\n    latch: false\n",
     r"duplicate key 'latch'"),
])
def test_nodes_check_their_params_files_before_rcl(tmp_path, capsys, node, content, message):
    import importlib

    params = tmp_path / "p.yaml"
    params.write_bytes(content)
    mod = importlib.import_module(f"spacecraft_fdi.ros.{node}")
    assert mod.main([node, "--ros-args", "--params-file", str(params)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{node}: error: ") and re.search(message, err)


def _both(text: str) -> tuple[Any, Any]:
    """(PyYAML's loader, the libyaml-event loader) on ``text``: the result or the error."""
    import yaml

    from spacecraft_fdi.model.loader import _FastLineLoader, _LineLoader

    out: list[Any] = []
    for loader in (_LineLoader, _FastLineLoader):
        try:
            out.append(yaml.load(text, Loader=loader))
        except (yaml.YAMLError, RecursionError, ValueError, TypeError) as exc:
            out.append(exc)
    return out[0], out[1]


def _fast_loader_or_skip() -> None:
    from spacecraft_fdi.model.loader import _FastLineLoader

    if _FastLineLoader is None:
        pytest.skip("PyYAML is built without libyaml: read_yaml has one loader")


def _untab(data: Any) -> Any:
    """``data`` with every tab in its strings (keys too) written as a space."""
    if isinstance(data, str):
        return data.replace("\t", " ")
    if isinstance(data, list):
        return [_untab(v) for v in data]
    if isinstance(data, dict):
        return {_untab(k): _untab(v) for k, v in data.items()}
    return data


def test_libyaml_events_load_every_repository_yaml_file_the_same():
    _fast_loader_or_skip()
    root = Path(__file__).resolve().parents[2]
    files = [p for p in root.rglob("*.y*ml") if ".venv" not in p.parts and p.is_file()]
    assert len(files) > 20
    for path in files:
        slow, fast = _both(path.read_text(encoding="utf-8-sig"))
        assert not isinstance(slow, Exception), path
        assert fast == slow, path       # the data and every mapping's __line__


@pytest.mark.slow
def test_libyaml_events_read_what_pyyaml_reads_and_tabs_as_the_spec_says():
    # seeded mutations of packaged files: whenever the faster loader gives a result, PyYAML's
    # gives the same one (read_yaml falls back to it on any error), except for one known
    # PyYAML deviation from the YAML spec: it refuses a tab inside a plain scalar
    # ("durat<TAB>ion: 1"), which libyaml reads, as the spec says, as part of the scalar
    # (that key is then unknown to the file's checks, by name)
    import random

    import yaml

    _fast_loader_or_skip()
    rng = random.Random(7)
    bases = [config_path("thresholds.yaml").read_text(encoding="utf-8"),
             config_path("scenarios/case3.yaml").read_text(encoding="utf-8"),
             config_path("fdi.yaml").read_text(encoding="utf-8")]
    alphabet = [":", "-", " ", "\t", "\n", "[", "]", "{", "}", ",", "&a", "*a", "'", '"', "#",
                "? ", "!!str ", "|", ">", "0x1F", "1e3", ".inf", "~", "yes", "\\", "%"]
    same = tabs = 0
    for _ in range(2000):
        text = rng.choice(bases)[: rng.randrange(200, 1200)]
        for _ in range(rng.randrange(1, 4)):
            i = rng.randrange(len(text) + 1)
            if rng.random() < 0.5:
                text = text[:i] + rng.choice(alphabet) + text[i:]
            else:
                text = text[:i] + text[i + rng.randrange(1, 4):]
        slow, fast = _both(text)
        if isinstance(fast, Exception):
            continue
        if isinstance(slow, yaml.scanner.ScannerError) and \
                slow.problem == "found character '\\t' that cannot start any token":
            # the same as PyYAML on the text with spaces for the tabs, but for the tabs
            assert _untab(fast) == _untab(_both(text.replace("\t", " "))[0]), text
            tabs += 1
        else:
            assert fast == slow, text
            same += 1
    assert same > 300 and tabs > 0


# -- issue 23: every window and count from a file is bounded ---------------------------------

def _probe_interface(tmp_path: Path, old: str, new: str) -> Path:
    text = config_path("interfaces", "deep_space_probe.yaml").read_text(encoding="utf-8")
    assert old in text
    out = tmp_path / "iface.yaml"
    out.write_text(text.replace(old, new, 1), encoding="utf-8")
    return out


def test_a_huge_monitor_window_in_an_interface_is_refused_at_load(tmp_path, capsys):
    path = _probe_interface(tmp_path, "monitor: {rail: 0.02}",
                            "monitor: {rail: 0.02, noise_window: 100000000}")
    with pytest.raises(InterfaceError, match=re.escape(str(path)) + r": streams\.gyro\.fields\."
                       r"g1\.monitor\.noise_window: noise_window must be an integer >= 10 and "
                       r"<= 100000 \(samples\), got 100000000"):
        load_interface(path)
    assert main(["interface", "--interface", str(path)]) == 2     # was: 10 GB, a traceback
    assert capsys.readouterr().err.count("\n") == 1
    for value in ("0", "1.5", "true", "-3"):
        bad = _probe_interface(tmp_path, "monitor: {rail: 0.02}",
                               f"monitor: {{rail: 0.02, frozen_samples: {value}}}")
        with pytest.raises(InterfaceError, match=r"g1\.monitor\.frozen_samples: frozen_samples "
                                                 r"must be an integer"):
            load_interface(bad)


@pytest.mark.parametrize(("text", "message"), [
    ("monitors:\n  g1: {frozen_samples: 1000000000}\n",
     r"monitors\.g1: frozen_samples must be an integer >= 2 and <= 100000"),
    ("monitors:\n  g1: {repeat: 0}\n", r"monitors\.g1: repeat must be an integer >= 1"),
    ("monitors:\n  g1: {windw: 3}\n", r"monitors\.g1: unknown setting\(s\) \['windw'\]"),
])
def test_limits_file_monitor_settings_are_checked_at_load(tmp_path, text, message):
    from spacecraft_fdi.detection.limits import load_limits

    path = tmp_path / "limits.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape(str(path)) + ": " + message):
        load_limits(path)


@pytest.mark.slow
def test_thresholds_file_windows_are_bounded(tmp_path):
    import yaml

    data = yaml.safe_load(config_path("thresholds.yaml").read_text(encoding="utf-8"))
    first = next(iter(data["monitors"]["channels"]))
    data["monitors"]["channels"][first]["noise_window"] = 10**8
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape(str(path)) + r": .*noise_window must be an "
                                          r"integer >= 10 and <= 100000"):
        load_thresholds(path)
    data = yaml.safe_load(config_path("thresholds.yaml").read_text(encoding="utf-8"))
    data["sequential"] = {**data["sequential"], "block_s": 0.001, "window_s": 1.0e6}
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"window_s / block_s .* must be at most 100000 blocks"):
        load_thresholds(path)
    data = yaml.safe_load(config_path("thresholds.yaml").read_text(encoding="utf-8"))
    data["residuals"][0]["ticks"] = "many"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"residuals\[0\] \(\w+\): 'ticks' must be an integer"):
        load_thresholds(path)


@pytest.mark.parametrize(("field", "value", "message"), [
    ("substeps", 10**12, r"field 'substeps' must be an integer >= 1 and <= 1000"),
    ("seed", 2**63, r"field 'seed' must be an integer >= 0 and <= 9223372036854775807"),
])
def test_model_scenario_counts_and_seeds_are_bounded(field, value, message):
    from spacecraft_fdi.modelsim import model_scenario_from_dict

    raw = {"duration": 1.0, "rate_hz": 10.0, field: value}
    with pytest.raises(ScenarioError, match=message):
        model_scenario_from_dict(raw)


def test_probe_scenario_seed_is_bounded(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(f"duration: 10\nseed: {2**63}\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"field 'seed' must be an integer >= 0 and <= "
                                            r"9223372036854775807 \(2\*\*63 - 1\)"):
        load_scenario(path)


# -- issue 23: topic names follow the ROS 2 rules before rclpy sees them ---------------------

@pytest.mark.parametrize(("topic", "rule"), [
    ("/gy ro//", "topic name must not end with a forward slash"),
    ("/gyrö", "topic name must not contain characters other than alphanumerics"),
    ("/1gyro", "topic name token must not start with a number"),
    ("//gyro", "topic name must not contain repeated '/'"),
    ("/a~b", "topic name must not have tilde '~' unless it is the first character"),
])
def test_params_file_topics_are_checked_with_the_ros_rules(tmp_path, capsys, topic, rule):
    from spacecraft_fdi.ros.fdi_node import main as node_main
    from spacecraft_fdi.ros.paramsfile import check_params_files

    params = tmp_path / "p.yaml"
    params.write_text(f'/**:\n  ros__parameters:\n    topics:\n      gyro: "{topic}"\n',
                      encoding="utf-8")
    argv = ["fdi_node", "--ros-args", "--params-file", str(params)]
    with pytest.raises(ConfigError, match=re.escape(f"{params}:4: /**: parameter 'topics.gyro' "
                                                    f"= {topic!r}: not a valid ROS topic "
                                                    f"name: {rule}")):
        check_params_files(argv)
    assert node_main(argv) == 2        # was: rclpy's exception, "internal error"
    err = capsys.readouterr().err
    assert err.startswith("fdi_node: error: ") and err.count("\n") == 1 and rule in err, err


def test_interface_topics_are_checked_with_the_ros_rules(tmp_path):
    path = _probe_interface(tmp_path, "topic: /gyro", 'topic: "/gy ro//"')
    with pytest.raises(InterfaceError, match=re.escape(str(path)) + r": streams\.gyro\.topic: "
                       r"not a ROS topic name: '/gy ro//': topic name must not end "
                       r"with a forward slash"):
        load_interface(path)
    path = _probe_interface(tmp_path, "topic: /gyro", 'topic: "/{node}/gyro"')
    with pytest.raises(InterfaceError, match=r"an interface topic is plain"):
        load_interface(path)


def test_the_topic_name_rules_agree_with_rclpy():
    rclpy = pytest.importorskip("rclpy")
    import random

    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.expand_topic_name import expand_topic_name as ros_expand
    from rclpy.validate_full_topic_name import validate_full_topic_name
    from rclpy.validate_topic_name import validate_topic_name

    from spacecraft_fdi.interface.rosnames import expand_topic_name, topic_name_error

    assert rclpy is not None

    def ros(name: str) -> str | None:
        try:
            validate_topic_name(name)
            full = ros_expand(name, "fdi_node", "/")
            validate_full_topic_name(full)
        except (InvalidTopicNameException, ValueError):
            return None
        return full

    rng = random.Random(23)
    names = ["/gy ro//", "/gyrö", "~x", "~xy", "~/x", "~", "{ns}", "{ns}/x", "{node}/x",
             "{namespace}/a", "/{bad}", "/a{b/c}", "{1a}", "}", "/" + "a" * 246, "/" + "a" * 247,
             "", "/", "a/1b", "_a/__b", "/gyro", "gyro"]
    names += ["".join(rng.choice("ab1_/~{}ö .-") for _ in range(rng.randint(0, 9)))
              for _ in range(5000)]
    for name in names:
        full = ros(name)
        assert (topic_name_error(name) is None) == (full is not None), name
        if full is not None:
            assert expand_topic_name(name) == full, name
