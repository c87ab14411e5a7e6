# SPDX-License-Identifier: Apache-2.0
"""The probe's flight software applies recovery actions (``Simulator.reconfigure``; issue 27
item 3): an excluded gyro leaves the rate estimate, an excluded UV channel the attitude
estimate, a switched wheel its friction; bad actions are refused."""

from __future__ import annotations

import math

import pytest

from spacecraft_fdi.errors import ScenarioError
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import Simulator


def _run(fault, action=None, *, at_s=50.5, since_s=50.2, duration=250.0):
    sc = scenario_from_dict({"duration": duration, "seed": 5,
                             "faults": [{**fault, "start": 50.0}]})
    sim = Simulator(load_sim_config(), sc, truth=True)
    worst = 0.0
    done = False
    for smp in sim.events():
        if action is not None and not done and smp.stamp_s >= at_s:
            sim.reconfigure(*action, since_s=since_s)
            done = True
        if smp.stream == "truth_attitude" and smp.stamp_s >= 50.0:
            worst = max(worst, math.sqrt(sum(v * v for v in smp.values)))
    return worst, sim.reconfigurations


def test_an_excluded_saturated_gyro_keeps_the_attitude():
    sat = {"target": "gyro2", "type": "saturation", "magnitude": 0.02}
    without, _ = _run(sat)
    with_rec, applied = _run(sat, ("exclude_sensor", "gyro2"))
    assert without > 0.1            # the loop diverges on the saturated gyro (rad)
    assert with_rec < 0.01          # the momentum-based rate keeps it within mrad
    assert [(k, g) for _t, k, g in applied] == [("exclude_sensor", "gyro2")]
    assert 50.5 <= applied[0][0] <= 50.7     # at the next control cycle


def test_an_excluded_stuck_uv_channel_and_a_switched_wheel():
    stuck = {"target": "uv_x", "type": "stuck"}
    assert _run(stuck, ("exclude_sensor", "uv_x"))[0] < _run(stuck)[0]
    fric = {"target": "wheel1", "type": "friction", "magnitude": 0.002}
    assert _run(fric, ("switch_unit", "wheel1"))[0] < _run(fric)[0]


def test_recorded_only_actions_and_bad_ones():
    sim = Simulator(load_sim_config(), scenario_from_dict({"duration": 1.0, "seed": 1,
                                                           "faults": []}))
    sim.reconfigure("safe_mode")
    sim.reconfigure("command", "gyro1")
    list(sim.events())
    assert [(k, g) for _t, k, g in sim.reconfigurations] == [("safe_mode", ""),
                                                              ("command", "gyro1")]
    with pytest.raises(ScenarioError, match=r"reconfigure: unknown action 'reboot'"):
        sim.reconfigure("reboot", "gyro1")
    with pytest.raises(ScenarioError, match=r"reconfigure: unknown target 'gyro9'"):
        sim.reconfigure("exclude_sensor", "gyro9")
