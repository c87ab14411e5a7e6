# SPDX-License-Identifier: Apache-2.0
"""Recovery over DDS (issue 27): sim_node and fdi_node as separate processes; fdi_node fires
the probe's recovery table (config/recovery/deep_space_probe.yaml) on ``fdi/actions``, logs
them, and the replay of its log fires the same actions."""

from __future__ import annotations

import json
import re
import signal
from pathlib import Path

import pytest
import yaml
from hil_tools import Listener, NodeProcess, fdi_node_args, kill_quietly, wait_matched

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # processes over DDS

RTF = 20.0


def write_scenario(tmp_path: Path, name: str, fault: dict, *, onset: float = 100.0,
                   duration: float = 160.0, seed: int = 5) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"duration": duration, "seed": seed,
                                    "faults": [{**fault, "start": onset}]}, sort_keys=False))
    return path


class ActionListener(Listener):
    """The HIL listener, also collecting ``fdi/actions``."""

    def __init__(self) -> None:
        super().__init__("hil_recovery_listener")
        from std_msgs.msg import String

        self.actions: list[dict] = []
        self.subs.append(self.node.create_subscription(
            String, "/fdi/actions", lambda m: self.actions.append(json.loads(m.data)), 100))


@pytest.fixture
def listener():
    node = ActionListener()
    yield node
    node.close()


def log_actions(path: Path) -> list[dict]:
    from spacecraft_fdi.bag import read_bag

    return [json.loads(m.message.data) for m in read_bag(path, topics=["/fdi/actions"])]


def test_live_actions_are_logged_and_the_replay_reproduces_them(tmp_path, ros_env, listener):
    from spacecraft_fdi.bag.samples import replay_bag
    from spacecraft_fdi.fdi import FdiConfig
    from spacecraft_fdi.results import ACTION_SCHEMA, validate

    scenario = write_scenario(tmp_path, "sat2", {"target": "gyro2", "type": "saturation",
                                                 "magnitude": 0.02})
    log = tmp_path / "fdi_log.mcap"
    fdi = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(log_path=log, params={
        "qos_depth": 200, "input_timeout_s": 2.0, "qos_reliability": "reliable"}),
        env=ros_env, log=tmp_path / "fdi.log")
    sim = NodeProcess("spacecraft_fdi.ros.sim_node", [
        "-p", f"scenario:={scenario}", "-p", f"real_time_factor:={RTF}",
        "-p", "wait_for_subscribers:=1", "-p", "wait_timeout:=90.0",
        "-p", "publish_truth:=false", "-p", "qos_depth:=200", "-p", "qos_reliability:=reliable"],
        env=ros_env, log=tmp_path / "sim.log")
    try:
        # the listener's actions subscription matched with fdi_node's publisher first
        wait_matched(listener, [listener.subs[-1]], 60, what="fdi/actions publisher")
        assert sim.wait(timeout=160 / RTF + 120) == 0, sim.text()[-3000:]
        # a poll: fdi_node may be behind the simulator on a loaded machine
        listener.spin_until(lambda: bool(listener.isolation) and all(
            v == "STALE" for v in listener.isolation[-1]["streams"].values()), 120,
            "fdi_node to report STALE after the simulator ended")
        assert fdi.stop(signal.SIGINT) == 0, fdi.text()[-3000:]
    finally:
        kill_quietly(fdi, sim)
    logged = log_actions(log)
    assert logged, fdi.text()[-3000:]
    for doc in logged:
        validate(doc, ACTION_SCHEMA)
    assert listener.actions == logged
    assert (logged[0]["action"], logged[0]["target"]) == ("exclude_sensor", "gyro2")
    replayed = [a.to_json() for a in replay_bag(log, config=FdiConfig.default()).actions]
    assert replayed == logged


_ERRORS = re.compile(
    r"truth errors from \S+ s: pointing rms (?P<p>\S+) max (?P<pmax>\S+) rad, rate rms "
    r"(?P<r>\S+) max (?P<rmax>\S+) rad/s; from \S+ s: pointing rms (?P<pf>\S+) rad, "
    r"rate rms (?P<rf>\S+) rad/s")


def truth_errors(sim_log: str) -> dict[str, float]:
    """The pointing and rate errors sim_node computed from every truth sample it published
    (``sim/pointing.py``; no transport loss): rms/max from the onset, rms of the last
    quarter (``pf``, ``rf``)."""
    m = _ERRORS.search(sim_log)
    assert m is not None, sim_log[-3000:]
    return {k: float(v) for k, v in m.groupdict().items()}


def closed_loop_run(tmp_path: Path, env: dict, scenario: Path, *, recovery: bool,
                    duration: float) -> dict:
    """sim_node (truth on, ``recovery``) and fdi_node over DDS, to the end of the scenario:
    the actions, sim_node's log (its truth errors) and the last best diagnosis."""
    tag = "on" if recovery else "off"
    node = ActionListener()
    fdi = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(params={
        "qos_depth": 200, "input_timeout_s": 2.0, "qos_reliability": "reliable"}),
        env=env, log=tmp_path / f"fdi_{tag}.log")
    sim = None
    try:
        wait_matched(node, [node.subs[-1]], 60, what="fdi/actions publisher")
        sim = NodeProcess("spacecraft_fdi.ros.sim_node", [
            "-p", f"scenario:={scenario}", "-p", f"real_time_factor:={LOOP_RTF}",
            "-p", "wait_for_subscribers:=1", "-p", "wait_timeout:=90.0",
            "-p", "publish_truth:=true", "-p", "qos_depth:=200",
            "-p", "qos_reliability:=reliable", "-p", f"recovery:={str(recovery).lower()}"],
            env=env, log=tmp_path / f"sim_{tag}.log")
        # with recovery, sim_node starts only once its fdi/actions subscription matched
        # fdi_node's publisher (wait_for_subscribers)
        assert sim.wait(timeout=duration / LOOP_RTF + 120) == 0, sim.text()[-3000:]
        node.spin_until(lambda: bool(node.isolation) and all(
            v == "STALE" for v in node.isolation[-1]["streams"].values()), 120,
            "fdi_node to report STALE after the simulator ended")
        node.spin(0.2)
        assert fdi.stop(signal.SIGINT) == 0, fdi.text()[-3000:]
        return {"actions": list(node.actions), "sim_log": sim.text(),
                "best": node.isolation[-1]["diagnoses"][0]["faults"]
                if node.isolation[-1]["diagnoses"] else []}
    finally:
        kill_quietly(fdi, *(p for p in (sim,) if p is not None))
        node.close()


ONSET = 40.0
LOOP_DURATION = 200.0
"""Simulated s of each closed-loop run (fault at :data:`ONSET`): the rate errors are compared
over the last quarter, 110 s after the onset, past the recovery's transient. The in-process
closed loop with the action applied 0, 2 and 5 simulated s late (fdi_node's lag over DDS)
keeps every comparison below with a margin: recovered/unrecovered pointing rms 0.68-0.74
(gyro bias, wheel friction), 0.31 (UV stuck), 0.02 (gyro saturation); rate rms 0.41-0.86
(onset 100 s, 300 s: 0.61-0.94 and 0.22-0.80)."""
LOOP_RTF = 10.0
"""Simulated s per wall s of the closed-loop runs: slower than the open-loop test's, so that
fdi_node's lag behind the simulator (the action's latency in simulated time: 0.5 s of wall
lag is 5 simulated s, within the margins of :data:`LOOP_DURATION`) stays short on a loaded
2-core machine."""
CLOSED_LOOP_CASES = {
    "gyro_saturation": ({"target": "gyro2", "type": "saturation", "magnitude": 0.02},
                        "exclude_sensor", "gyro2"),
    "gyro_bias": ({"target": "gyro2", "type": "bias", "magnitude": 2.0e-5},
                  "exclude_sensor", "gyro2"),
    "uv_stuck": ({"target": "uv_x", "type": "stuck"}, "exclude_sensor", "uv_x"),
    "wheel_friction": ({"target": "wheel1", "type": "friction", "magnitude": 0.002},
                       "switch_unit", "wheel1"),
}


def _bench_recovery():
    """bench/bench_recovery.py, loaded by path (bench/ is not a package): its in-process
    closed loop is the reference the runs without recovery are checked against."""
    import importlib.util
    import sys

    bench = Path(__file__).resolve().parents[2] / "bench"
    sys.path.insert(0, str(bench))        # its own ``from results import ...``
    try:
        spec = importlib.util.spec_from_file_location("bench_recovery",
                                                      bench / "bench_recovery.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(bench))
    return module


def open_loop_reference(fault: dict, duration: float) -> dict:
    """The run without recovery, in-process: the same Simulator (scenario, seed) as sim_node
    runs, every sensor sample through FdiCore and the recovery table, no action applied. The
    truth does not depend on fdi_node then, so its errors are sim_node's to the printed digit
    (checked over DDS on the saturation case)."""
    ref = _bench_recovery().closed_loop(fault, recovery=False, duration=duration, onset=ONSET)
    action, _, target = (ref["first_action"] or "").partition(" ")
    return {"actions": [{"action": action, "target": target}] if action else [],
            "sim_log": ref["truth_line"], "best": ref["best"]}


@pytest.mark.parametrize("case", sorted(CLOSED_LOOP_CASES))
def test_closed_loop_recovery_against_none(case, tmp_path, ros_env):
    """One run without recovery and one with (sim_node applies fdi_node's actions): the
    action fires, sim_node applies it, and the pointing and rate errors after the onset are
    smaller with recovery.

    Without recovery nothing flows back from fdi_node, so that run's truth is the simulator's
    alone: it is computed in-process (:func:`open_loop_reference`, seconds of CPU instead of
    half a minute of DDS per case), checked against a run over DDS by
    :func:`test_without_recovery_the_dds_run_equals_the_in_process_reference`."""
    fault, kind, target = CLOSED_LOOP_CASES[case]
    duration = LOOP_DURATION
    scenario = write_scenario(tmp_path, case, fault, onset=ONSET, duration=duration)
    off = open_loop_reference(fault, duration)
    on = closed_loop_run(tmp_path, ros_env, scenario, recovery=True, duration=duration)
    for run in (off, on):
        assert (run["actions"][0]["action"], run["actions"][0]["target"]) == (kind, target)
    assert f"recovery action 1: {kind} {target}" in on["sim_log"]
    e_off, e_on = truth_errors(off["sim_log"]), truth_errors(on["sim_log"])
    # pointing error from the onset on; rate error over the last quarter of the run (after
    # the recovery's transient), except for the wheel, whose friction the integrator absorbs
    # in the end either way: from the onset on
    assert e_on["p"] < e_off["p"], (case, e_on, e_off)
    rate = "r" if case == "wheel_friction" else "rf"
    assert e_on[rate] < e_off[rate], (case, e_on, e_off)
    if case == "gyro_saturation":
        # without recovery the attitude diverges (radians), with it it stays far below; the
        # diagnosis stays gyro 2 either way (consequence-aware, item 4)
        assert e_off["pmax"] > 0.1 and e_on["p"] < 0.2 * e_off["p"], (e_off, e_on)
        assert off["best"] == ["f2"] and on["best"] == ["f2"]


def test_without_recovery_the_dds_run_equals_the_in_process_reference(tmp_path, ros_env):
    """The saturation case without recovery over DDS (sim_node with ``recovery:=false``,
    fdi_node): sim_node's truth errors and fdi_node's first action and last diagnosis equal
    :func:`open_loop_reference`'s, the stand-in for every case's run without recovery (a test
    of its own: a unit of its own for the workers)."""
    fault, kind, target = CLOSED_LOOP_CASES["gyro_saturation"]
    scenario = write_scenario(tmp_path, "gyro_saturation", fault, onset=ONSET,
                              duration=LOOP_DURATION)
    off = open_loop_reference(fault, LOOP_DURATION)
    live = closed_loop_run(tmp_path, ros_env, scenario, recovery=False, duration=LOOP_DURATION)
    assert "recovery action" not in live["sim_log"]
    assert truth_errors(live["sim_log"]) == truth_errors(off["sim_log"])
    assert (live["actions"][0]["action"], live["actions"][0]["target"]) == (kind, target)
    assert live["best"] == off["best"] == ["f2"]


def test_sim_node_refuses_a_malformed_action_and_goes_on():
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from spacecraft_fdi.ros.sim_node import SimNode

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = SimNode(context=ctx, parameter_overrides=[Parameter("recovery", value=True)])
        try:
            node._on_action(String(data="{}"))
            node._on_action(String(data="not json"))
            good = {"schema": "spacecraft_fdi/action/1", "seq": 1, "stamp": 1.0, "rule": "r",
                    "action": "exclude_sensor", "target": "gyro2", "to": "", "command": "",
                    "priority": 0, "fault": "f2", "diagnosis": ["f2"], "posterior": 1.0,
                    "margin": None, "episode_start": 0.5, "confirmed_s": 0.5}
            node._on_action(String(data=json.dumps({**good, "target": "gyro9"})))
            node._on_action(String(data=json.dumps(good)))
            assert (node.actions_refused, node.actions_received) == (3, 1)
            assert node.actions_sub is not None and node.actions_sub.topic_name == "/fdi/actions"
        finally:
            node.destroy_node()
    finally:
        ctx.try_shutdown()
