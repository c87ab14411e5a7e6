# SPDX-License-Identifier: Apache-2.0
"""Judging one run's replay summary: detection, ambiguity groups, diagnoses (issue 11 keys),
false-alarm events, strict JSON records. Synthetic summaries; the real pipelines' analysis."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from spacecraft_fdi.campaign.run import diagnosed_label, jsonable, judge
from spacecraft_fdi.campaign.spec import FdiSetup, InjectedFault, RunSpec
from spacecraft_fdi.resources import config_path

PAPER = FdiSetup("paper", "paper")
SEPARATING = FdiSetup("sep", str(config_path("selection_gyro_separating.yaml")))


def _run(*faults: tuple[str, str, float], kind: str = "fault") -> RunSpec:
    fs = tuple(InjectedFault(t, ty, start, None, 1.0, 1.0) for t, ty, start in faults)
    return RunSpec(0, "r", kind if faults else "nominal", "faults[0]", "medium", 1, 300.0, fs)


def _summary(alarms, candidates=(), diagnoses=None, **extra):
    s = {"duration": 299.9, "alarms": [{"residual": r, "time": t} for r, t in alarms],
         "fired": sorted({r for r, _t in alarms}), "candidates": [list(c) for c in candidates]}
    if diagnoses is not None:
        s["diagnoses"] = [{"faults": d, "evidence": {}} for d in diagnoses]
    s.update(extra)
    return s


def test_ambiguity_group_of_the_configuration_counts_as_correct():
    run = _run(("gyro1", "bias", 100.0))
    s = _summary([("ARR4", 100.2), ("ARR7", 100.4)], candidates=[["f1", "f3"]])
    j = judge(run, PAPER, s)
    assert j["detected"] and j["detection_delay_s"] == pytest.approx(0.2)
    assert j["first_residual"] == "ARR4" and j["isolation_source"] == "candidates"
    assert j["correct_isolation"] and j["exact_isolation"]
    # the best diagnosis names only gyro 3: the paper ARRs cannot separate it from gyro 1
    s = _summary([("ARR4", 100.2)], diagnoses=[["f3"], ["f1"]])
    j = judge(run, PAPER, s)
    assert j["isolation_source"] == "diagnoses" and j["best_diagnosis"] == ["f3"]
    assert j["correct_isolation"] and j["exact_isolation"]
    # ... while the gyro-separating set can: naming f3 is then wrong
    j = judge(run, SEPARATING, s)
    assert j["correct_isolation"] is False and j["exact_isolation"] is False


def test_extra_faults_make_isolation_inexact_and_misses_are_not_correct():
    run = _run(("uv_y", "bias", 100.0))
    j = judge(run, PAPER, _summary([("ARR8", 100.5)], candidates=[["f_theta"], ["f2"]]))
    assert j["correct_isolation"] and not j["exact_isolation"]
    j = judge(run, PAPER, _summary([]))
    assert j["detected"] is False and j["correct_isolation"] is False
    assert j["detection_delay_s"] is None and j["first_residual"] is None


def test_alarm_before_onset_is_a_false_alarm_not_a_detection():
    run = _run(("uv_y", "bias", 100.0))
    s = _summary([("ARR1", 40.0), ("ARR2", 42.0), ("ARR1", 70.0), ("ARR8", 100.5)],
                 candidates=[["f_theta"]])
    j = judge(run, PAPER, s)
    assert j["false_alarms"] == 2          # 40 and 42 s are one event, 70 s another
    assert j["detection_delay_s"] == pytest.approx(0.5) and j["first_residual"] == "ARR8"
    # with the episodes of issue 11, those count instead
    s["episodes"] = [{"start": 40.0}, {"start": 41.0}, {"start": 70.0}, {"start": 100.5}]
    assert judge(run, PAPER, s)["false_alarms"] == 3


def test_nominal_run_has_no_detection_fields():
    j = judge(_run(), PAPER, _summary([("ARR3", 10.0)]))
    assert j["detected"] is None and j["correct_isolation"] is None
    assert j["false_alarms"] == 1 and j["message_time_s"] == 299.9


def test_pair_needs_both_faults_in_one_diagnosis():
    run = _run(("uv_x", "bias", 100.0), ("wheel2", "friction", 105.0), kind="pair")
    s = _summary([("ARR7", 100.5), ("ARR2", 106.0)], diagnoses=[["f_phi", "f_w2"], ["f_phi"]])
    j = judge(run, PAPER, s)
    assert j["pair_in_diagnoses"] and j["correct_isolation"] and j["exact_isolation"]
    s = _summary([("ARR7", 100.5)], diagnoses=[["f_phi"]])
    j = judge(run, PAPER, s)
    assert j["pair_in_diagnoses"] is False and j["correct_isolation"] is False
    assert diagnosed_label(["f_phi", "f_w2"]) == "uv_x+wheel2" and diagnosed_label([]) == "none"


def test_records_are_strict_json():
    rec = jsonable({"a": np.float64(1.5), "b": np.int64(3), "c": math.nan, "d": [np.inf, 1],
                    "e": np.bool_(True), "f": {"x": (1, 2)}})
    assert rec == {"a": 1.5, "b": 3, "c": None, "d": [None, 1], "e": True, "f": {"x": [1, 2]}}
    json.dumps(rec, allow_nan=False)


def test_signal_monitor_alarms_count_as_detections_and_false_alarms():
    run = _run(("gyro1", "stuck", 100.0))
    s = _summary([], diagnoses=[["f1"]],
                 monitor_alarms=[{"signal": "g1", "verdict": "FROZEN", "time": 104.0}])
    j = judge(run, SEPARATING, s)
    assert j["detected"] and j["detection_delay_s"] == pytest.approx(4.0)
    assert j["first_residual"] == "monitor:g1:FROZEN" and j["exact_isolation"]
    nominal = _summary([], monitor_alarms=[{"signal": "varpi2", "verdict": "NOISE_HIGH",
                                            "time": 50.0}])
    assert judge(_run(), PAPER, nominal)["false_alarms"] == 1
