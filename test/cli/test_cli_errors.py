# SPDX-License-Identifier: Apache-2.0
"""Bad input on the command line: one clear line naming what is at fault, exit code 2."""

from __future__ import annotations

import pytest

from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import AnalysisError, ConfigError, ScenarioError


@pytest.mark.parametrize("argv", [
    ["analyze", "--json", "/proc/no_such_dir/out.json"],
    ["sensors", "--json", "/proc/no_such_dir/out.json"],
    ["select", "--no-write", "--json", "/proc/no_such_dir/out.json"],
])
def test_unwritable_json_path_is_one_line_error(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "/proc/no_such_dir/out.json: cannot write JSON" in err
    assert "Traceback" not in err


def test_write_json_raises_config_error_naming_the_file(tmp_path):
    from spacecraft_fdi.cli._io import write_json

    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ConfigError, match=r"file/out\.json: cannot write JSON"):
        write_json(str(blocker / "out.json"), {"a": 1})
    assert write_json(str(tmp_path / "sub" / "out.json"), {"a": 1}).is_file()


def test_negative_max_size_is_refused(capsys):
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.sensors import place_sensors

    with pytest.raises(AnalysisError, match=r"max_size \(--max-size\) must be >= 0, got -1"):
        place_sensors(load_model().restrict(), max_size=-1)
    assert main(["sensors", "--max-size", "-1"]) == 2
    assert "--max-size" in capsys.readouterr().err


def test_simulator_refuses_a_non_positive_duration():
    from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config

    with pytest.raises(ScenarioError, match=r"nominal.yaml: field 'duration' must be > 0 s"):
        Simulator(load_sim_config(), load_scenario("nominal"), duration=-1.0)


def test_calibrate_with_bad_duration_is_one_line_error(tmp_path, capsys):
    code = main(["calibrate", "--simulate", "nominal", "--seeds", "1", "--duration", "-1",
                 "--out", str(tmp_path / "t.yaml")])
    assert code == 2
    assert "duration" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["analyze", "select"])
def test_causality_outside_structural_mode_is_refused(command, capsys):
    assert main([command, "--mode", "paper", "--causality", "int", "--json", "-"]) == 2
    assert "--causality applies to --mode structural only" in capsys.readouterr().err


def test_replay_options_default_to_the_core_config():
    import argparse

    from spacecraft_fdi.cli._options import add_core_options, config_from_args
    from spacecraft_fdi.fdi.core import FdiConfig

    parser = argparse.ArgumentParser()
    add_core_options(parser)
    config = config_from_args(parser.parse_args([]))
    default = FdiConfig.default()
    for name in ("eval_rate_hz", "max_staleness_s", "persistence_on", "persistence_off",
                 "latch"):
        assert getattr(config, name) == getattr(default, name), name
    assert config_from_args(parser.parse_args(["--on", "5"])).persistence_on == 5


def test_a_bad_tie_break_budget_is_one_line_error(capsys):
    assert main(["select", "--no-write", "--tie-break", "0"]) == 2
    err = capsys.readouterr().err
    assert "--tie-break must be > 0 (a number in (0, 1e+06], s), got 0" in err
    assert "Traceback" not in err


# -- issue 23: numbers on the command line have ranges ---------------------------------------

@pytest.mark.parametrize(("argv", "message"), [
    (["replay", "x.mcap", "--on", "99999999999999999999"],
     "--on must be <= 100000 (an integer in [1, 100000], ticks), got 99999999999999999999"),
    (["replay", "x.mcap", "--max-time-jump", "1e300"],
     "--max-time-jump must be <= 86400 (a number in [0.01, 86400], s), got 1e300"),
    (["replay", "x.mcap", "--rate", "5000"],
     "--rate must be <= 1000 (a number in [0.1, 1000], Hz), got 5000"),
    (["replay", "x.mcap", "--off", "1.5"], "--off must be an integer in [1, 100000], ticks"),
    (["simulate", "--scenario", "nominal", "--seed", "-1", "--out", "x.mcap"],
     "--seed must be >= 0 (an integer in [0, 9223372036854775807]), got -1"),
    (["simulate", "--scenario", "nominal", "--seed", str(2**63), "--out", "x.mcap"],
     "--seed must be <= 9223372036854775807"),
    (["simulate", "--scenario", "nominal", "--max-messages", "0", "--out", "x.mcap"],
     "--max-messages must be >= 1"),
    (["select", "--no-write", "--time-limit", "0"], "--time-limit must be > 0"),
    (["select", "--no-write", "--seed", "-5"], "--seed must be >= 0"),
    (["calibrate", "--simulate", "nominal", "--margin", "0.5", "--out", "t.yaml"],
     "--margin must be >= 1"),
    (["calibrate", "--simulate", "nominal", "--seeds", "1,-2", "--out", "t.yaml"],
     "calibrate: --seeds must be integers in [0, 9223372036854775807]"),
    (["report", "--workers", "0"], "--workers must be >= 1"),
    (["campaign", "smoke", "--out", "c", "--max-runs", "-1"], "--max-runs must be >= 0"),
    (["sensors", "--max-size", "100000"], "--max-size must be <= 1000"),
])
def test_numeric_options_outside_their_range_are_one_line_errors(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"spacecraft-fdi {argv[0]}: error: {message}"), err


def test_replay_and_fdi_node_take_the_same_ranges():
    from spacecraft_fdi.cli._types import node_range
    from spacecraft_fdi.ros.params import PARAMS, check_value

    for option, name in (("--rate", "eval_rate_hz"), ("--max-staleness", "max_staleness_s"),
                         ("--max-time-jump", "max_time_jump_s"), ("--on", "persistence_on"),
                         ("--off", "persistence_off"),
                         ("--max-cardinality", "max_diagnosis_cardinality")):
        low, high = PARAMS[name].range
        parse = node_range(name)
        for value in (low, high):
            check_value(name, parse(str(value)))       # the node takes what replay takes
        kind = type(PARAMS[name].default)
        step = 1 if kind is int else high * 1e-6
        for value in (low - step, high + step):
            with pytest.raises(ConfigError):
                check_value(name, kind(value))
            assert main(["replay", "x.mcap", option, str(kind(value))]) == 2, option


# -- issue 23: outputs never land on a packaged file -----------------------------------------

def _packaged_link(tmp_path, name="selection.yaml", link="hl.yaml"):
    import os

    from spacecraft_fdi.resources import config_path

    target = config_path(name)
    out = tmp_path / link
    os.link(target, out)
    return target, target.read_bytes(), out


@pytest.mark.parametrize("argv", [
    ["select", "--mode", "paper", "--out", "{out}"],
    ["select", "--no-write", "--json", "{out}"],
    ["analyze", "--json", "{out}"],
    ["sensors", "--json", "{out}"],
    ["residuals", "--json", "{out}"],
    ["interface", "--params-file", "{out}"],
    ["interface", "--json", "{out}"],
    ["calibrate", "--simulate", "nominal", "--duration", "5", "--out", "{out}"],
    ["simulate", "--scenario", "nominal", "--duration", "1", "--out", "{out}"],
    ["replay", "x.mcap", "--out", "{out}"],
    ["replay", "x.mcap", "--json", "{out}"],
])
def test_a_hard_link_to_a_packaged_file_is_refused_as_output(argv, tmp_path, capsys):
    target, before, out = _packaged_link(tmp_path)
    assert main([a.replace("{out}", str(out)) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert f"{out}: " in err and f"is the packaged file {target} under another name" in err, err
    assert target.read_bytes() == before


def test_calibrate_writes_a_packaged_file_only_by_its_own_name(tmp_path, capsys):
    import os

    from spacecraft_fdi.resources import config_path

    target = config_path("thresholds.yaml")
    before = target.read_bytes()
    (tmp_path / "sl.yaml").symlink_to(target)
    os.link(target, tmp_path / "hl.yaml")
    for name in ("sl.yaml", "hl.yaml"):
        assert main(["calibrate", "--simulate", "nominal", "--duration", "5", "--out",
                     str(tmp_path / name)]) == 2
        assert "is the packaged file" in capsys.readouterr().err
    assert target.read_bytes() == before


@pytest.mark.parametrize("command", ["report", "campaign"])
def test_an_output_directory_holding_a_packaged_file_is_refused(command, tmp_path, capsys):
    import os

    from spacecraft_fdi.resources import config_path

    out = tmp_path / "out"
    out.mkdir()
    target = config_path("sim.yaml")
    os.link(target, out / "report.md")
    argv = ["report", "--out", str(out)] if command == "report" else \
        ["campaign", "smoke", "--out", str(out), "--dry-run"]
    assert main(argv) == 2
    assert f"is the packaged file {target}" in capsys.readouterr().err
    assert main([*argv[:-2], "--out", str(config_path("campaigns"))]
                if command == "report" else
                ["campaign", "smoke", "--out", str(config_path("campaigns")), "--dry-run"]) == 2
    assert "is in the package's config directory" in capsys.readouterr().err


# -- issue 23: simulate bounds its output by rates x duration ------------------------------

def test_simulate_refuses_more_messages_than_max_messages_before_writing(tmp_path, capsys):
    from spacecraft_fdi.resources import config_path

    out = tmp_path / "x.mcap"
    assert main(["simulate", "--scenario", "nominal", "--duration", "10", "--max-messages",
                 "100", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "10 s at the rates of" in err and "would write 710 messages on 8 topics, more than " \
        "--max-messages (100)" in err, err
    assert not out.exists()
    fast = tmp_path / "sim.yaml"     # the allowed 10 kHz on every stream, the default bound
    text = config_path("sim.yaml").read_text(encoding="utf-8")
    text = text.replace("model: models/", f"model: {config_path('models')}/")
    for key in ("gyro", "uv_sensor", "wheels", "control", "truth"):
        text = text.replace(f"  {key}: 10.0 ", f"  {key}: 10000.0 ")
    fast.write_text(text, encoding="utf-8")
    assert main(["simulate", "--scenario", "nominal", "--config", str(fast), "--duration",
                 "2000", "--out", str(out)]) == 2
    assert "would write 140002000 messages on 8 topics, more than --max-messages " \
        "(100000000)" in capsys.readouterr().err
    assert not out.exists()


def test_model_simulate_refuses_more_messages_than_max_messages(tmp_path, capsys):
    from spacecraft_fdi.resources import config_path

    out = tmp_path / "x.mcap"
    assert main(["simulate", "--model", str(config_path("models", "skewed_gyros.yaml")),
                 "--scenario", "nominal", "--duration", "10", "--max-messages", "10",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "field 'rate_hz'" in err and "more than --max-messages (10)" in err, err
    assert not out.exists()


def test_help_texts_speak_of_no_probe_in_a_generic_place(capsys):
    """Issue 22 item 8: the commands take any model; their help names no probe topic and no
    packaged file as a default (the probe simulator's own description may name the probe)."""
    from spacecraft_fdi import cli

    for name in cli.SUBCOMMANDS:
        with pytest.raises(SystemExit):
            cli.main([name, "--help"])
        text = capsys.readouterr().out
        for word in ("/gyro", "/uv_sensor", "/wheels", "/torque_cmd", "config/selection.yaml",
                     "config/thresholds.yaml"):
            assert word not in " ".join(text.split()), (name, word)
