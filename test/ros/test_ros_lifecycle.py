# SPDX-License-Identifier: Apache-2.0
"""fdi_node as a managed (lifecycle) node: transitions driven from another process.

fdi_node runs as a child process with ``autostart:=false``; this test process is the lifecycle
manager: it calls ``/fdi_node/change_state`` and ``/fdi_node/get_state`` (lifecycle_msgs) and
watches the ROS graph, the outputs and the MCAP log after each transition.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
from hil_tools import Listener, NodeProcess, fdi_node_args, kill_quietly, wait_matched

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # processes over DDS

VALUES = {"gyro": (0.0, 0.0, 0.0), "uv_sensor": (0.0, 0.0), "wheels": (0.0, 0.0, 0.0),
          "torque_cmd": (0.0, 0.0, 0.0)}


class Manager(Listener):
    """A listener that also drives fdi_node's lifecycle and feeds its inputs."""

    def __init__(self) -> None:
        super().__init__("test_lifecycle_manager")
        from lifecycle_msgs.srv import ChangeState, GetState
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64MultiArray

        from spacecraft_fdi.ros.convert import stream_classes
        from spacecraft_fdi.ros.qos import sensor_qos

        self.change = self.node.create_client(ChangeState, "/fdi_node/change_state")
        self.get = self.node.create_client(GetState, "/fdi_node/get_state")
        self.thresholds: list = []
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.subs.append(self.node.create_subscription(
            Float64MultiArray, "/fdi/thresholds", self.thresholds.append, latched))
        self.pubs = {s: self.node.create_publisher(c, f"/{s}", sensor_qos(reliable=True,
                                                                           depth=100))
                     for s, c in stream_classes().items()}

    def call(self, client, request, what: str):
        import time

        self.spin_until(client.service_is_ready, 60, f"the {what} service")
        # a request sent right after discovery can be lost while the server's reply writer
        # is not matched yet (DDS service race, worse under load): ask again, bounded. Each
        # attempt waits 30 s: a transition (configure builds the pipeline from its files) can
        # take several seconds on a loaded machine, and a second request for a transition that
        # did happen would be refused (the test would fail on a machine that is merely slow)
        for _attempt in range(4):
            future = client.call_async(request)
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline and not future.done():
                self.spin(0.05)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
        pytest.fail(f"no {what} response after 4 requests of 30 s")

    def state(self) -> str:
        from lifecycle_msgs.srv import GetState

        return self.call(self.get, GetState.Request(), "get_state").current_state.label

    def transition(self, name: str) -> bool:
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        ids = {"configure": Transition.TRANSITION_CONFIGURE,
               "activate": Transition.TRANSITION_ACTIVATE,
               "deactivate": Transition.TRANSITION_DEACTIVATE,
               "cleanup": Transition.TRANSITION_CLEANUP,
               "shutdown": Transition.TRANSITION_ACTIVE_SHUTDOWN}
        request = ChangeState.Request(transition=Transition(id=ids[name]))
        return self.call(self.change, request, f"change_state ({name})").success

    def fdi_subscriptions(self, topic: str = "/gyro") -> int:
        return sum(1 for i in self.node.get_subscriptions_info_by_topic(topic)
                   if i.node_name == "fdi_node")

    def publish(self, k0: int, k1: int) -> None:
        from spacecraft_fdi.ros.convert import sample_to_msg

        for k in range(k0, k1):
            for stream, vals in VALUES.items():
                self.pubs[stream].publish(sample_to_msg(stream, k * 0.1, vals))
            self.spin(0.005)


@pytest.fixture
def manager():
    node = Manager()
    yield node
    node.close()


def _summary(path: Path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return make_reader(f).get_summary()


def test_lifecycle_transitions_over_services(tmp_path, ros_env, manager):
    log = tmp_path / "fdi_log.mcap"
    log.write_bytes(b"an earlier run")             # never overwritten (log_overwrite false)
    fdi = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(
        log_path=log, params={"autostart": False, "qos_depth": 100, "input_timeout_s": 5.0}),
        env=ros_env, log=tmp_path / "fdi.log")
    try:
        assert manager.state() == "unconfigured"
        assert manager.node.count_publishers("/fdi/residuals") == 0
        assert not manager.transition("activate")   # not a transition of 'unconfigured'
        assert manager.state() == "unconfigured"

        # configure: residuals built, publishers exist (matched but silent), no inputs yet
        assert manager.transition("configure")
        assert manager.state() == "inactive"
        manager.spin_until(lambda: manager.node.count_publishers("/fdi/residuals") == 1, 30,
                           "the fdi/residuals lifecycle publisher")
        assert manager.fdi_subscriptions() == 0 and manager.thresholds == []

        # activate: subscribed, outputs flow, the latched thresholds arrive, log opened
        assert manager.transition("activate")
        assert manager.state() == "active"
        wait_matched(manager, [*manager.pubs.values(), *manager.subs], timeout=60,
                     what="fdi_node subscriptions and publications")
        manager.publish(0, 40)
        manager.spin_until(lambda: any(r["stamp"] >= 3.0 for r in manager.isolation), 30,
                           "outputs while active")
        manager.spin_until(lambda: len(manager.thresholds) == 1, 10, "the latched thresholds")
        assert log.read_bytes() == b"an earlier run"
        first = tmp_path / "fdi_log-1.mcap"
        assert first.is_file()

        # deactivate: inputs dropped from the graph, outputs stop
        assert manager.transition("deactivate")
        assert manager.state() == "inactive"
        manager.spin_until(lambda: manager.fdi_subscriptions() == 0, 30,
                           "fdi_node's /gyro subscription to leave the graph")

        # activate again: a fresh FDI state on new samples (stamps need not continue)
        n_before = len(manager.isolation)
        assert manager.transition("activate")
        manager.spin_until(lambda: manager.fdi_subscriptions("/torque_cmd") == 1, 30,
                           "fdi_node's subscriptions back in the graph")
        wait_matched(manager, list(manager.pubs.values()), timeout=60, what="re-subscription")
        manager.publish(100, 140)
        manager.spin_until(lambda: any(r["stamp"] >= 13.0 for r in manager.isolation[n_before:]),
                           30, "outputs after re-activation")
        # outputs of the first activation may still be in flight to this (loaded) listener:
        # the new ones are told apart by their stamps (the new samples start at 10 s)
        assert all(r["stamp"] < 4.0 or r["stamp"] >= 10.0 - 1e-9
                   for r in manager.isolation[n_before:])
        again = [r for r in manager.isolation[n_before:] if r["stamp"] >= 10.0 - 1e-9]
        assert "INVALID" in again[0]["states"].values()           # filters re-warm up

        # cleanup: everything released, the log finalised while the process lives on
        assert manager.transition("deactivate")
        assert manager.transition("cleanup")
        assert manager.state() == "unconfigured"
        manager.spin_until(lambda: manager.node.count_publishers("/fdi/residuals") == 0, 30,
                           "the publishers to be destroyed")
        summary = _summary(first)
        assert summary is not None and summary.statistics.message_count > 0
        topics = {c.topic for c in summary.channels.values()}
        assert {"/gyro", "/fdi/isolation", "/fdi/thresholds", "/diagnostics"} <= topics
        assert fdi.alive()

        # configure + activate once more: a new log file next to the kept ones
        assert manager.transition("configure") and manager.transition("activate")
        second = tmp_path / "fdi_log-2.mcap"
        assert second.is_file()
        # shutdown from active: finalized, the process exits 0 with the log finalised
        assert manager.transition("shutdown")
        assert fdi.wait(30) == 0, fdi.text()[-3000:]
    finally:
        kill_quietly(fdi)
    assert _summary(second) is not None
    text = fdi.text()
    assert "log_path" in text and "exists: logging to" in text and "fdi_log-1.mcap" in text
    assert "Traceback" not in text


def test_failed_configure_stays_unconfigured(tmp_path, ros_env, manager):
    missing = tmp_path / "missing_model.yaml"
    fdi = NodeProcess("spacecraft_fdi.ros.fdi_node",
                      ["-p", "autostart:=false", "-p", f"model:={missing}"],
                      env=ros_env, log=tmp_path / "fdi.log")
    try:
        assert manager.state() == "unconfigured"
        assert not manager.transition("configure")
        assert manager.state() == "unconfigured"
        assert fdi.alive()
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        request = ChangeState.Request(
            transition=Transition(id=Transition.TRANSITION_UNCONFIGURED_SHUTDOWN))
        assert manager.call(manager.change, request, "change_state (shutdown)").success
        assert fdi.wait(30) == 0, fdi.text()[-3000:]
    finally:
        kill_quietly(fdi)
    assert f"configure failed: fdi_node parameter 'model': no such file: {missing}" in fdi.text()


def test_the_nav2_lifecycle_manager_example_disables_the_bond():
    """The stated contract for nav2's lifecycle_manager (docs/ros.md): no bond, so
    ``bond_timeout: 0.0``; fdi_node named as the node it manages."""
    import yaml

    from spacecraft_fdi.resources import config_path

    doc = yaml.safe_load(config_path("nav2_lifecycle_manager.yaml").read_text(encoding="utf-8"))
    (params,) = (v["ros__parameters"] for v in doc.values())
    assert params["bond_timeout"] == 0.0 and params["node_names"] == ["fdi_node"]
    assert params["autostart"] is True


# -- issue 25 item 2: parameters written through the lifecycle; qos_overrides -----------------
def _set_parameter(manager: Manager, name: str, value):
    """``ros2 param set /fdi_node NAME VALUE``: the SetParameters service's one result."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = manager.node.create_client(SetParameters, "/fdi_node/set_parameters")
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return manager.call(client, request, f"set_parameters ({name})").results[0]


def _stamp_steps(records: list, t0: float) -> set[float]:
    stamps = sorted({r["stamp"] for r in records if r["stamp"] >= t0})
    return {round(b - a, 6) for a, b in itertools.pairwise(stamps)}


def test_parameters_are_read_at_configure_and_refused_while_active(tmp_path, ros_env, manager):
    """eval_rate_hz (with a thresholds file calibrated at that rate) written after cleanup
    takes effect on the next configure; while active it is refused with the reason."""
    import yaml

    from spacecraft_fdi.resources import config_path

    doc = yaml.safe_load(config_path("thresholds.yaml").read_text(encoding="utf-8"))
    doc["eval_rate_hz"] = 20.0            # the same thresholds, said to be at 20 Hz
    at20 = tmp_path / "thresholds_20hz.yaml"
    at20.write_text(yaml.safe_dump(doc), encoding="utf-8")
    fdi = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(
        params={"autostart": False, "qos_depth": 100, "input_timeout_s": 5.0}),
        env=ros_env, log=tmp_path / "fdi.log")
    try:
        assert manager.state() == "unconfigured"
        assert manager.transition("configure") and manager.transition("activate")
        wait_matched(manager, [*manager.pubs.values(), *manager.subs], timeout=60,
                     what="fdi_node subscriptions and publications")
        manager.publish(0, 40)
        manager.spin_until(lambda: any(r["stamp"] >= 3.0 for r in manager.isolation), 30,
                           "outputs at 10 Hz")
        assert _stamp_steps(manager.isolation, 0.0) == {0.1}

        refused = _set_parameter(manager, "eval_rate_hz", 20.0)
        assert not refused.successful
        assert refused.reason == "'eval_rate_hz' is read at configure: deactivate and cleanup first"
        assert manager.transition("deactivate")
        refused = _set_parameter(manager, "eval_rate_hz", 20.0)
        assert refused.reason == "'eval_rate_hz' is read at configure: cleanup first"
        assert manager.transition("cleanup")
        for name, value in (("eval_rate_hz", 20.0), ("thresholds", str(at20))):
            result = _set_parameter(manager, name, value)
            assert result.successful, result.reason     # was "Trying to set a read-only ..."
        assert manager.transition("configure") and manager.transition("activate")
        manager.spin_until(lambda: manager.fdi_subscriptions("/torque_cmd") == 1, 30,
                           "fdi_node's subscriptions back in the graph")
        wait_matched(manager, list(manager.pubs.values()), timeout=60, what="re-subscription")
        manager.publish(100, 140)
        manager.spin_until(lambda: any(r["stamp"] >= 13.0 for r in manager.isolation), 30,
                           "outputs at 20 Hz")
        assert _stamp_steps(manager.isolation, 10.0 - 1e-9) == {0.05}
        assert manager.transition("shutdown")
        assert fdi.wait(30) == 0, fdi.text()[-3000:]
    finally:
        kill_quietly(fdi)
    text = fdi.text()
    assert "eval 10.0 Hz" in text and "eval 20.0 Hz" in text and "Traceback" not in text


def test_qos_overrides_apply_to_subscriptions_and_publishers(tmp_path, ros_env, manager):
    """``qos_overrides./gyro.subscription.reliability:=reliable`` (the standard rclpy
    parameter) makes fdi_node's /gyro subscription reliable, the others keep the sensor-data
    QoS; a publisher's override likewise."""
    from rclpy.qos import ReliabilityPolicy

    fdi = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(params={
        "qos_overrides./gyro.subscription.reliability": "reliable",
        "qos_overrides./fdi/flags.publisher.reliability": "best_effort",
        "qos_overrides./fdi/flags.publisher.depth": 7}),
        env=ros_env, log=tmp_path / "fdi.log")

    def mine(infos):
        return [i for i in infos if i.node_name == "fdi_node"]

    try:
        manager.spin_until(lambda: mine(manager.node.get_subscriptions_info_by_topic("/gyro"))
                           and mine(manager.node.get_subscriptions_info_by_topic("/wheels")),
                           90, "fdi_node's input subscriptions")
        (gyro,) = mine(manager.node.get_subscriptions_info_by_topic("/gyro"))
        (wheels,) = mine(manager.node.get_subscriptions_info_by_topic("/wheels"))
        assert gyro.qos_profile.reliability == ReliabilityPolicy.RELIABLE
        assert wheels.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        manager.spin_until(lambda: mine(manager.node.get_publishers_info_by_topic("/fdi/flags")),
                           30, "fdi_node's /fdi/flags publisher")
        (flags,) = mine(manager.node.get_publishers_info_by_topic("/fdi/flags"))
        (states,) = mine(manager.node.get_publishers_info_by_topic("/fdi/states"))
        assert flags.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        # (DDS discovery does not carry the history depth: the depth override is checked in
        # process, test_settings.py)
        assert states.qos_profile.reliability == ReliabilityPolicy.RELIABLE
        assert fdi.alive()
    finally:
        kill_quietly(fdi)
    assert "unknown parameter" not in fdi.text()
