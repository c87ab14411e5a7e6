# SPDX-License-Identifier: Apache-2.0
"""Model-driven campaigns (issue 22 item 7): ``model:``/``interface:``/``scenario:`` in a
campaign file drive the model-driven simulator; one-line errors for each bad field; a tiny
campaign of the skewed-gyro example end to end (serial and on a worker process, same records).
"""

from __future__ import annotations

import json
import shutil
import textwrap

import pytest

from spacecraft_fdi.campaign.spec import load_campaign
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import CampaignError
from spacecraft_fdi.resources import config_path

HEAD = """\
model: skewed_gyros
duration: 200.0
onset: 100.0
seeds: [1]
"""

TINY = HEAD + """\
faults:
  - {targets: [gyro_a], type: bias, sizes: {large: 1.0e-4}}
  - {targets: [act_y], type: step, sizes: {large: 5.0e-3}}
  - {targets: [st_x], type: intermittent, sizes: {large: 1.0e-3},
     params: {period_s: 20.0, duty: 0.5}}
pairs:
  - faults: [{target: gyro_b, type: bias, size: 1.0e-4},
             {target: act_z, type: step, size: 5.0e-3, delay: 5.0}]
nominal: {count: 1, duration: 200.0}
"""


def _write(tmp_path, text, name="camp.yaml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def test_a_model_campaign_expands_with_the_interfaces_components(tmp_path):
    c = load_campaign(_write(tmp_path, TINY))
    assert c.model == str(config_path("models", "skewed_gyros.yaml").resolve())
    assert c.interface == str(config_path("interfaces", "skewed_gyros.yaml").resolve())
    assert c.sim_config == str(config_path("scenarios", "skewed_gyros", "nominal.yaml").resolve())
    (setup,) = c.configurations                       # default: the selection beside the model
    assert setup.name == "selection" and setup.arrs.endswith("selections/skewed_gyros.yaml")
    assert setup.thresholds.endswith("thresholds/skewed_gyros.yaml")
    assert setup.model == c.model and setup.interface == c.interface
    ids = [r.run_id for r in c.runs]
    assert ids[:3] == ["faults[0]/gyro_a/bias/large/seed1", "faults[1]/act_y/step/large/seed1",
                       "faults[2]/st_x/intermittent/large/seed1"]
    assert c.runs[2].faults[0].params == (("duty", 0.5), ("period_s", 20.0))
    assert c.runs[3].run_id == "pairs[0]/gyro_b.bias+act_z.step/pair/seed1"
    from spacecraft_fdi.campaign.run import interface_for
    from spacecraft_fdi.campaign.spec import model_scenario_doc
    from spacecraft_fdi.model.loader import read_yaml

    base = read_yaml(c.sim_config)
    doc = model_scenario_doc(base, c.runs[2], interface_for(setup))
    assert (doc["duration"], doc["seed"], doc["inputs"]) == (200.0, 1, base["inputs"])
    assert doc["faults"] == [{"fault": "f_stx", "type": "intermittent", "start": 100.0,
                              "magnitude": 1.0e-3, "duty": 0.5, "period_s": 20.0}]
    assert "model skewed_gyros.yaml, model-driven simulator" in \
        __import__("spacecraft_fdi.campaign.spec", fromlist=["describe"]).describe(c)


def test_the_packaged_probe_model_keeps_the_probe_simulator(tmp_path):
    text = "duration: 300\nfaults:\n  - {targets: [uv_y], type: bias, sizes: {a: 1.0e-3}}\n"
    plain = load_campaign(_write(tmp_path, text, "a.yaml"))
    named = load_campaign(_write(tmp_path, "model: deep_space_probe\n" + text, "b.yaml"))
    assert named.model is None and named.interface is None and named.sim_config is None
    assert named.runs == plain.runs and named.configurations == plain.configurations
    assert named.digest == plain.digest


BAD = [
    ("model: nosuch\n", r"camp.yaml:1: top level: field 'model': no such file "
                        r"'models/nosuch.yaml'"),
    ("model: 3\n", r"field 'model' must be a model file or a packaged model name, got 3"),
    ("interface: interfaces/skewed_gyros.yaml\n", r"field 'interface' needs 'model'"),
    ("scenario: nominal\n", r"field 'scenario' needs 'model'"),
    ("model: skewed_gyros\nsim_config: sim.yaml\n",
     r"field 'sim_config' is the probe simulator's; a model campaign is configured by its "
     r"'scenario'"),
    ("model: deep_space_probe\ninterface: interfaces/deep_space_probe.yaml\n",
     r"field 'interface': the packaged probe model runs the probe's closed-loop simulator"),
    ("model: skewed_gyros\ninterface: interfaces/deep_space_probe.yaml\n",
     r"top level: field 'interface': not an interface of the model: .*deep_space_probe.yaml"),
    ("model: skewed_gyros\nscenario: nosuch\n",
     r"top level: field 'scenario': scenario 'nosuch': no such file, nor .*skewed_gyros/"
     r"nosuch.yaml beside the model"),
    ("model: skewed_gyros\nscenario: gyro_a_bias\n",
     r"field 'scenario': .*gyro_a_bias.yaml: the base scenario has faults"),
    ("model: skewed_gyros\nfaults:\n  - {targets: [gyro1], type: bias, sizes: {a: 1.0}}\n",
     r"camp.yaml:4: faults\[0\]: field 'target': unknown component 'gyro1' \(components of "
     r".*skewed_gyros.yaml: gyro_a, gyro_b"),
    ("model: skewed_gyros\nfaults:\n  - {targets: [act_x], type: friction, sizes: {a: 1.0}}\n",
     r"faults\[0\]: field 'type': unknown fault type 'friction' \(types of .*: bias, drift"),
    ("model: skewed_gyros\nfaults:\n  - {targets: [act_x], type: scale, sizes: {a: 0.1}}\n",
     r"faults\[0\]: field 'type': scale does not apply to act_x \(its fault_types in "
     r".*skewed_gyros.yaml: bias, drift, step, intermittent\)"),
    ("model: skewed_gyros\nfaults:\n  - {targets: [gyro_a], type: intermittent, "
     "sizes: {a: 1.0e-4}}\n",
     r"faults\[0\]: gyro_a intermittent size 0.0001: refused by the model-driven simulator: "
     r".*missing field 'period_s'"),
    ("model: skewed_gyros\nfaults:\n  - {targets: [gyro_a], type: bias, sizes: {a: 1.0e-4}, "
     "params: {period_s: 2.0}}\n",
     r"refused by the model-driven simulator: .*field 'faults\[0\]\.period_s' is for "
     r"intermittent faults only"),
    ("model: skewed_gyros\nfaults:\n  - {targets: [gyro_a], type: bias, sizes: {a: 1.0e-4}, "
     "params: {magnitude: 2.0}}\n",
     r"faults\[0\]: field 'params' sets \['magnitude'\]: the campaign sets those itself"),
    ("model: skewed_gyros\nfaults:\n  - {targets: [gyro_a], type: bias, sizes: {a: 1.0e-4}, "
     "params: [1]}\n", r"faults\[0\]: field 'params' must be a mapping"),
    ("faults:\n  - {targets: [gyro1], type: bias, sizes: {a: 1.0e-4}, params: {x: 1}}\n",
     r"faults\[0\]: field 'params' is for a model campaign \(model:\) only"),
    ("model: skewed_gyros\npairs:\n  - faults: [{target: gyro_a, type: intermittent, size: 1.0}, "
     "{target: act_x, type: step, size: 1.0}]\n",
     r"pairs\[0\]: gyro_a intermittent size 1.0, act_x step size 1.0: refused by the "
     r"model-driven simulator: .*period_s"),
    ("model: skewed_gyros\nconfigurations:\n  - {name: p, arrs: selection.yaml}\n",
     r"configurations\[0\]: field 'arrs': .*selection.yaml: a selection of the model "
     r".*deep_space_probe.yaml, not of the campaign's model .*skewed_gyros.yaml"),
]


@pytest.mark.parametrize("extra, message", BAD)
def test_bad_model_fields_are_one_line_errors(tmp_path, extra, message):
    text = extra if "faults:" in extra or "pairs:" in extra else extra + (
        "faults:\n  - {targets: [gyro_a], type: bias, sizes: {a: 1.0e-5}}\n")
    if not text.startswith("duration"):
        text = "duration: 300\n" + text
    with pytest.raises(CampaignError, match=message) as err:
        load_campaign(_write(tmp_path, text))
    assert "\n" not in str(err.value)


def test_a_model_without_a_selection_beside_it_needs_configurations(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    shutil.copy(config_path("models", "skewed_gyros.yaml"), models / "sk.yaml")
    (tmp_path / "interfaces").mkdir()
    shutil.copy(config_path("interfaces", "skewed_gyros.yaml"), tmp_path / "interfaces" /
                "sk.yaml")
    (tmp_path / "scenarios" / "sk").mkdir(parents=True)
    shutil.copy(config_path("scenarios", "skewed_gyros", "nominal.yaml"),
                tmp_path / "scenarios" / "sk" / "nominal.yaml")
    text = ("duration: 300\nmodel: models/sk.yaml\nfaults:\n"
            "  - {targets: [gyro_a], type: bias, sizes: {a: 1.0e-5}}\n")
    with pytest.raises(CampaignError, match=r"field 'configurations': none given and no "
                       r"selection beside the model \(.*selections/sk.yaml\); give "
                       r"configurations"):
        load_campaign(_write(tmp_path, text))
    c = load_campaign(_write(tmp_path, text + "configurations: [{name: s, arrs: structural}]\n"))
    assert c.configurations[0].arrs == "structural" and c.configurations[0].thresholds is None
    assert c.interface == str((tmp_path / "interfaces" / "sk.yaml").resolve())


def test_the_packaged_model_campaign_validates():
    c = load_campaign("skewed_gyros")
    kinds = [r.kind for r in c.runs]
    assert (kinds.count("fault"), kinds.count("pair"), kinds.count("nominal")) == (333, 9, 40)
    assert c.nominal_hours == pytest.approx(20.0)
    comps = {r.faults[0].target for r in c.runs if r.kind == "fault"}
    assert comps == {"gyro_a", "gyro_b", "gyro_c", "gyro_d", "st_x", "st_y", "st_z", "act_x",
                     "act_y", "act_z"}


@pytest.mark.slow
def test_a_tiny_model_campaign_end_to_end(tmp_path, capsys):
    pytest.importorskip("distributed", reason="the campaign extra is not installed")
    from spacecraft_fdi.campaign.engine import run_campaign
    from spacecraft_fdi.campaign.run import comparable

    path = _write(tmp_path, TINY)
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--serial"]) == 0
    printed = capsys.readouterr().out
    assert "model-driven simulator" in printed and "selection: detection" in printed
    recs = [json.loads(line) for line in (out / "records.jsonl").read_text().splitlines()]
    by = {r["run_id"]: r for r in recs}
    assert all(r["error"] is None for r in recs), [r["error"] for r in recs]
    for rid, fault in (("faults[0]/gyro_a/bias/large/seed1", "f_g1"),
                       ("faults[1]/act_y/step/large/seed1", "f_ay"),
                       ("faults[2]/st_x/intermittent/large/seed1", "f_stx")):
        r = by[rid]
        assert r["faults"] == [fault] and r["detected"] and r["correct_isolation"], r
        assert 0 <= r["detection_delay_s"] < 30
    pair = by["pairs[0]/gyro_b.bias+act_z.step/pair/seed1"]
    assert pair["faults"] == ["f_g2", "f_az"] and pair["detected"]
    nominal = by["nominal/seed1000"]
    assert nominal["false_alarms"] == 0 and nominal["message_time_s"] > 190
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"].endswith("skewed_gyros.yaml") and summary["complete"]
    assert summary["components"][:4] == ["gyro_a", "gyro_b", "gyro_c", "gyro_d"]
    assert set(summary["noise"]) >= {"g1", "q_z"} and summary["noise"]["g1"]["unit"] == "rad/s"
    sel = summary["configurations"]["selection"]
    assert sel["confusion"]["gyro_a"] == {"gyro_a": 1} and sel["nominal"]["false_alarms"] == 0
    assert sel["single_faults"]["detection"]["k"] == 3
    assert (out / "figures" / "detection_selection.png").is_file()
    assert (out / "figures" / "confusion_selection.png").is_file()
    # the same records from a worker process (the model compiled and the pipeline built there)
    c = load_campaign(path)
    remote = run_campaign(c, tmp_path / "remote", workers=1, max_runs=2, progress=False,
                          figures=False)
    assert comparable(remote.records) == comparable(r for r in recs if r["index"] < 2)


def test_the_packaged_thermal_campaign_validates():
    # every sensor x the 9 types its interface lists, the heater's process fault x 2 types,
    # 3 sizes (stuck: last, medium, large) x 2 seeds; 3 pairs x 2 seeds; 40 x 1800 s nominal
    c = load_campaign("thermal_loop")
    assert c.model == str(config_path("models", "thermal_loop.yaml").resolve())
    assert c.sim_config == str(config_path("scenarios", "thermal_loop", "nominal.yaml").resolve())
    kinds = [r.kind for r in c.runs]
    assert (kinds.count("fault"), kinds.count("pair"), kinds.count("nominal")) == (228, 6, 40)
    assert c.nominal_hours == pytest.approx(20.0)
    faults = [r.faults[0] for r in c.runs if r.kind == "fault"]
    assert {f.target for f in faults} == {"thermistor_a", "thermistor_b", "thermistor_r",
                                          "current_sensor", "heater"}
    types = {(f.target, f.type) for f in faults}
    for sensor in ("thermistor_a", "thermistor_b", "thermistor_r", "current_sensor"):
        assert {t for s, t in types if s == sensor} == {
            "bias", "drift", "step", "intermittent", "scale", "stuck", "saturation", "noise",
            "dropout"}
    assert {t for s, t in types if s == "heater"} == {"step", "drift"}


@pytest.mark.slow
def test_a_run_of_the_thermal_campaign_executes_and_isolates():
    # one run of the packaged thermal campaign, shortened to 300 s: simulated by the
    # model-driven simulator (two stream rates) and replayed under the packaged selection
    import dataclasses

    from spacecraft_fdi.campaign.run import execute_run

    c = load_campaign("thermal_loop")
    run = next(r for r in c.runs if r.run_id == "faults[0]/thermistor_a/bias/medium/seed1")
    run = dataclasses.replace(run, duration_s=300.0)
    (rec,) = execute_run(run, c.configurations, c.sim_config)
    assert rec["error"] is None, rec["error"]
    assert rec["faults"] == ["f_Ta"] and rec["detected"] and rec["correct_isolation"], rec
    assert rec["false_alarms"] == 0 and 0 <= rec["detection_delay_s"] < 10
