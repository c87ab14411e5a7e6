# SPDX-License-Identifier: Apache-2.0
"""Scenario and simulator configuration files: packaged ones load, bad ones raise clearly."""

from __future__ import annotations

from pathlib import Path

import pytest

from spacecraft_fdi.errors import ScenarioError
from spacecraft_fdi.sim import load_scenario, load_sim_config
from spacecraft_fdi.sim.scenario import packaged_scenarios

EXPECTED = {"case1": ("uv_x", "stuck"), "case2": ("uv_y", "bias"),
            "case3": ("gyro1", "saturation"), "case4": ("gyro3", "saturation"),
            "case5": ("wheel1", "friction")}


def test_packaged_scenarios_are_the_papers_cases():
    assert set(packaged_scenarios()) >= {"nominal", *EXPECTED}
    assert load_scenario("nominal").faults == ()
    for name, (target, ftype) in EXPECTED.items():
        sc = load_scenario(name)
        assert sc.duration == 2000.0
        assert len(sc.faults) == 1
        f = sc.faults[0]
        assert (f.target, f.type) == (target, ftype)
        assert 0 < f.start < sc.duration and f.end is None


def test_packaged_config_reads_constants_from_the_model(packaged_model):
    cfg = load_sim_config()
    assert dict(cfg.params) == dict(packaged_model.parameters)
    assert cfg.wheel_torque_limit <= 0.2
    assert cfg.rates["gyro"] == 10.0


def test_config_from_the_cached_model_summary_is_the_parsed_ones(tmp_path, monkeypatch,
                                                                 packaged_model):
    """The model's parameters come from the residual cache's summary when it has one (a
    process that only simulates, sim_node, then imports no sympy): the same numbers, keys and
    order as the parsed model's, cold and warm, and a fresh process loads no sympy."""
    import os
    import subprocess
    import sys

    from spacecraft_fdi.residuals import cache

    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "cache"))
    cold, warm = load_sim_config(), load_sim_config()
    for cfg in (cold, warm):
        assert list(cfg.params.items()) == list(packaged_model.parameters.items())
        assert all(type(v) is float for v in cfg.params.values())
    assert cold == warm
    code = ("import sys\n"
            "from spacecraft_fdi.sim import load_sim_config\n"
            "load_sim_config()\n"
            "print('sympy' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ), text=True,
                         capture_output=True, timeout=120, check=True)
    assert out.stdout.strip() == "False", out.stderr


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize(("text", "match"), [
    ("duration: 10\nfaults: [{target: gyro9, type: bias, start: 1, magnitude: 1}]",
     r"bad\.yaml: faults\[0\]: field 'target': unknown component 'gyro9'"),
    ("duration: 10\nfaults: [{target: gyro1, type: bias, start: 1}]",
     r"faults\[0\]: missing field 'magnitude' \(required for bias\)"),
    ("duration: 10\nfaults:\n - {target: gyro1, type: stuck, start: 1}\n"
     " - {target: gyro1, type: wobble, start: 1}", r"faults\[1\]: field 'type': unknown fault"),
    ("duration: 10\nfaults: [{target: gyro1, type: bias, start: 5, end: 2, magnitude: 1}]",
     r"faults\[0\]: field 'end' \(2.0\) must be after start"),
    ("duration: 10\nfaults: [{target: uv_x, type: friction, start: 1, magnitude: 1}]",
     r"faults\[0\]: field 'type': friction applies to wheel1..wheel3"),
    ("duration: 10\nfaults: [{target: gyro1, type: dropout, start: 1, magnitude: 1}]",
     r"faults\[0\]: field 'magnitude': dropout takes none"),
    ("duration: 10\nfaults: [{target: gyro1, type: bias, start: x, magnitude: 1}]",
     r"faults\[0\]: field 'start' must be a finite number"),
    ("duration: 10\nfaults: [{target: gyro1, type: bias, start: 1, magnitude: 1, size: 2}]",
     r"faults\[0\]: unknown field\(s\) \['size'\]"),
    ("duration: -1", r"field 'duration' must be > 0"),
    ("seed: 1", r"missing field 'duration'"),
    ("duration: 10\nseed: -3", r"field 'seed' must be an integer >= 0"),
    ("duration: 10\nfault: []", r"unknown key\(s\) \['fault'\]"),
    ("duration: [", r"bad\.yaml:\d+:\d+: not valid YAML"),
    ("- 1\n- 2", r"a scenario must be a mapping"),
])
def test_bad_scenarios_name_file_entry_and_field(tmp_path, text, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario(_write(tmp_path, text))


def test_unknown_packaged_name_lists_the_packaged_ones():
    with pytest.raises(ScenarioError, match=r"unknown scenario 'case9' \(packaged: case1"):
        load_scenario("case9")
    with pytest.raises(ScenarioError, match=r"no such scenario file"):
        load_scenario("/nonexistent/x.yaml")


def test_bad_sim_configs(tmp_path):
    good = (Path(load_sim_config().path)).read_text(encoding="utf-8")
    model = str(load_sim_config().model_path)
    base = good.replace("model: models/deep_space_probe.yaml", f"model: {model}")
    cases = [
        (base.replace("gyro: 10.0 ", "gyro: -1 "), r"field 'rates.gyro' must be > 0"),
        (base.replace("wheel_gyroscopic_coupling: false", "wheel_gyroscopic_coupling: 3"),
         r"field 'wheel_gyroscopic_coupling' must be true or false"),
        (base.replace("attitude: [1.0e-3, -1.0e-3, 5.0e-4]", "attitude: [1, 2]"),
         r"field 'initial.attitude' must be a list of 3 numbers"),
        (base + "extra: 1\n", r"unknown key\(s\) \['extra'\]"),
        (base.replace(f"model: {model}", "model: /nonexistent.yaml"), r"field 'model'"),
    ]
    for text, match in cases:
        with pytest.raises(ScenarioError, match=match):
            load_sim_config(_write(tmp_path, text))


def test_shortened_moves_every_fault_with_the_first_and_keeps_the_source():
    from spacecraft_fdi.sim.scenario import scenario_from_dict, shortened

    doc = {"duration": 2000.0, "seed": 4, "faults": [
        {"target": "gyro1", "type": "bias", "start": 1000.0, "end": 1500.0, "magnitude": 0.01},
        {"target": "uv_x", "type": "stuck", "start": 1200.0}]}
    short = shortened(doc, onset_s=120.0, tail_s=80.0)
    assert short["duration"] == 200.0
    # the second fault would start at 320 s, after the 200 s run: left out (issue 16)
    assert [(f["start"], f.get("end")) for f in short["faults"]] == [(120.0, 620.0)]
    longer = shortened(doc, onset_s=120.0, tail_s=300.0)
    assert [(f["start"], f.get("end")) for f in longer["faults"]] == [(120.0, 620.0),
                                                                       (320.0, None)]
    assert doc["faults"][0]["start"] == 1000.0          # the source document is untouched
    assert scenario_from_dict(short).duration == 200.0  # still a valid scenario
