# SPDX-License-Identifier: Apache-2.0
"""Consequence-aware diagnosis (issue 27 item 4): alarms an isolated hard failure explains
through the closed loop join it instead of opening new candidates; a real second fault of
another kind still gives the pair."""

from __future__ import annotations

import pytest

from spacecraft_fdi.detection.diagnosis import closed_loop_reach
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.batch import run_batch
from spacecraft_fdi.fdi.pipeline import build_pipeline
from spacecraft_fdi.fdi.replay import summarize
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate


@pytest.fixture(scope="module")
def pipe():
    return build_pipeline(FdiConfig.default())


def _run(pipe, faults, duration):
    sc = scenario_from_dict({"duration": duration, "seed": 5, "faults": faults})
    res = simulate(load_sim_config(), sc, truth=False)
    streams = {s: (d.stamps_ns, d.values) for s, d in res.streams.items()}
    return summarize(run_batch(pipe, streams), residual_ids=pipe.residual_ids, start_s=0.0,
                     end_s=duration, fault_onset_s=faults[0]["start"])


def test_a_gyro_fault_reaches_the_wheels_and_the_uv_sensor_through_the_loop(pipe):
    reach = closed_loop_reach(pipe.model.equations)
    assert {"g2", "uy", "varpi2", "theta_u"} <= reach["f2"]
    # the wheel speed feeds the dynamics (momentum), the UV sensor fault the estimator
    assert {"varpi1", "g1"} <= reach["f_phi"]
    assert pipe.consequences["f2"] >= {"f_w2.sensor", "f_theta"}
    assert all(not v for f, v in pipe.consequences.items() if f.endswith(".sensor"))


def test_the_saturated_gyro_stays_the_diagnosis_when_the_loop_diverges(pipe):
    """The issue's case: gyro 2 saturates at 0.02 rad/s, the flight software keeps using it,
    the wheel gets noisy (NOISE_HIGH, 116 s later) and the UV sensor leaves its range
    (OUT_OF_RANGE): was `unexplained` (three units named by monitors, bound 2)."""
    s = _run(pipe, [{"target": "gyro2", "type": "saturation", "start": 100.0,
                     "magnitude": 0.02}], 300.0)
    assert s["detection_delay"] <= 0.2
    verdicts = {(a["signal"], a["verdict"]) for a in s["monitor_alarms"]}
    assert {("g2", "RAIL"), ("varpi2", "NOISE_HIGH"), ("theta_u", "OUT_OF_RANGE")} <= verdicts
    assert not s["unexplained"]
    assert s["diagnoses"][0]["faults"] == ["f2"]
    hist = s["episodes"][0]["history"]
    assert [h["best"] for h in hist] == [["f2"]] * len(hist)
    assert "monitor:varpi2:NOISE_HIGH" in s["diagnoses"][0]["support"]["f2"]


def test_a_frozen_second_sensor_is_still_a_second_fault(pipe):
    """FROZEN is no consequence of motion: the UV channel stuck 30 s after the gyro
    saturation gives the pair."""
    s = _run(pipe, [{"target": "gyro2", "type": "saturation", "start": 100.0, "magnitude": 0.02},
                    {"target": "uv_x", "type": "stuck", "start": 130.0}], 170.0)
    assert s["diagnoses"][0]["faults"] == ["f2", "f_phi"]
