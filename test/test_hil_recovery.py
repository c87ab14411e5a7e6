# SPDX-License-Identifier: Apache-2.0
"""Recovery over DDS (issue 27): sim_node and fdi_node as separate processes; fdi_node fires
the probe's recovery table (config/recovery/deep_space_probe.yaml) on ``fdi/actions``, logs
them, and the replay of its log fires the same actions."""

from __future__ import annotations

import json
import signal
from pathlib import Path

import pytest
import yaml
from hil_tools import Listener, NodeProcess, fdi_node_args, kill_quietly, wait_matched

pytestmark = pytest.mark.ros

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
        listener.spin_until(lambda: bool(listener.isolation) and all(
            v == "STALE" for v in listener.isolation[-1]["streams"].values()), 30,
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
