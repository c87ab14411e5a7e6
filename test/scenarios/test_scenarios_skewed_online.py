# SPDX-License-Identifier: Apache-2.0
"""The second packaged example's online chain without ROS (docs/examples.md, "Online chain"):
its scenarios, ``calibrate --simulate`` on the model-driven simulator, ``replay --model`` of
each fault case (the figures the docs give), and its report section. The live node over DDS is
test/hil/test_hil_skewed.py."""

from __future__ import annotations

import json

import pytest

from spacecraft_fdi.cli import main
from spacecraft_fdi.contract import FdiConfig
from spacecraft_fdi.detection.thresholds import load_thresholds
from spacecraft_fdi.errors import ScenarioError
from spacecraft_fdi.fdi.calibration import calibrate_recordings, simulate_streams
from spacecraft_fdi.model import load_model
from spacecraft_fdi.modelsim.scenario import load_model_scenario, scenario_path_for
from spacecraft_fdi.resources import config_path

MODEL = config_path("models", "skewed_gyros.yaml")
SCENARIOS = config_path("scenarios", "skewed_gyros")
# docs/examples.md, "Replay": case -> (injected fault, component)
CASES = {"gyro_a_bias": "f_g1", "gyro_c_drift": "f_g3", "act_y_bias": "f_ay",
         "st_x_drift": "f_stx"}


def test_the_packaged_scenarios_fit_the_model_and_share_the_nominal_settings():
    nominal = load_model_scenario(SCENARIOS / "nominal.yaml")
    assert nominal.faults == () and nominal.duration == 300.0
    for case, fault in CASES.items():
        sc = load_model_scenario(scenario_path_for(MODEL, case))
        assert [f.fault for f in sc.faults] == [fault] and sc.faults[0].start == 150.0
        assert (sc.duration, sc.rate_hz, dict(sc.noise), dict(sc.inputs)) == \
            (nominal.duration, nominal.rate_hz, dict(nominal.noise), dict(nominal.inputs))


def test_a_scenario_name_resolves_beside_the_model_and_a_bad_one_says_where_it_looked(tmp_path):
    assert scenario_path_for(MODEL, "nominal") == SCENARIOS / "nominal.yaml"
    assert scenario_path_for(MODEL, "nominal.yaml") == SCENARIOS / "nominal.yaml"
    own = tmp_path / "mine.yaml"
    own.write_text("duration: 1.0\nrate_hz: 10.0\n", encoding="utf-8")
    assert scenario_path_for(MODEL, own) == own
    with pytest.raises(ScenarioError, match=r"'no_such_case': no such file, nor .*scenarios/"
                       r"skewed_gyros/no_such_case\.yaml beside the model"):
        scenario_path_for(MODEL, "no_such_case")
    with pytest.raises(ScenarioError, match=r"'sub/nominal': no such file"):
        scenario_path_for(MODEL, "sub/nominal")   # a path is a path: not looked up by name


@pytest.mark.slow
def test_calibrate_simulate_runs_the_model_driven_simulator_for_the_model():
    """The probe path is unchanged (test_replay_scenarios, test_detection_thresholds); another
    model's --simulate runs modelsim with its interface's streams."""
    config = FdiConfig.for_model(MODEL)
    streams, onset = simulate_streams("act_y_bias", seed=3, duration=20.0, config=config)
    assert set(streams) == {"gyro_bus", "star_tracker", "torque_cmd"} and onset == 150.0
    stamps, values = streams["gyro_bus"]
    assert stamps.shape == (200,) and values.shape == (200, 4)
    thr = calibrate_recordings(config, [("sim", "nominal", 5, 60.0)], sequential=None)
    assert [e.id for e in thr.entries] == [e.id for e in load_thresholds(
        config.thresholds).entries]
    assert thr.recordings == ("simulated nominal seed 5 60 s",)
    with pytest.raises(ScenarioError, match="no_such_case"):
        calibrate_recordings(config, [("sim", "no_such_case", 5, 60.0)])


@pytest.mark.slow
def test_calibrate_cli_simulate_with_model(tmp_path, capsys):
    out = tmp_path / "thr.yaml"
    assert main(["calibrate", "--model", str(MODEL), "--simulate", "nominal", "--seeds", "7",
                 "--duration", "60", "--no-sequential", "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert len(load_thresholds(out).entries) == 9


@pytest.mark.slow
@pytest.mark.parametrize("case", [*CASES, "nominal"])
def test_replay_of_each_case_detects_and_isolates_the_injected_unit(case, tmp_path):
    """``simulate --model M --scenario CASE`` then ``replay BAG --model M``: the figures of
    docs/examples.md ("Replay")."""
    bag = tmp_path / f"{case}.mcap"
    summary = tmp_path / f"{case}.json"
    assert main(["simulate", "--model", str(MODEL), "--scenario", case, "--out", str(bag)]) == 0
    assert main(["replay", str(bag), "--model", str(MODEL), "--json", str(summary)]) == 0
    s = json.loads(summary.read_text())
    if case == "nominal":
        assert s["first_alarm_time"] is None and s["fired"] == [] and s["monitor_alarms"] == []
        return
    fault = CASES[case]
    assert s["candidates"] == [[fault]], s["candidates"]
    assert s["diagnoses"][0]["faults"] == [fault]
    assert 0.0 < s["detection_delay"] <= (40.0 if case == "gyro_c_drift" else 10.0)


@pytest.mark.slow
def test_report_of_the_example_has_its_fault_cases(tmp_path):
    from spacecraft_fdi.report.model_cases_section import run_model_case

    s = run_model_case(load_model(MODEL), "st_x_drift", duration=200.0)
    assert s["candidates"] == [["f_stx"]] and s["injected"][0]["fault"] == "f_stx"
    assert main(["report", str(MODEL), "--out", str(tmp_path / "r"), "--cases",
                 "gyro_a_bias", "--duration", "200", "--no-full-graph"]) == 0
    data = json.loads((tmp_path / "r" / "report.json").read_text())
    assert "Fault cases" not in data["unavailable"]
    assert data["cases"]["verdicts"] == {"gyro_a_bias": "isolated"}
    assert [n["first_alarm_time"] for n in data["cases"]["nominal"]] == [None, None, None]
    md = (tmp_path / "r" / "report.md").read_text()
    assert "| gyro_a_bias | f_g1 bias 2e-05 @ 150 s |" in md


def test_report_of_a_model_rejects_an_unknown_case_before_any_work(tmp_path):
    with pytest.raises(ScenarioError, match="no_such_case"):
        from spacecraft_fdi.report import build_report

        build_report(MODEL, out_dir=tmp_path / "r", cases=["no_such_case"])
