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
