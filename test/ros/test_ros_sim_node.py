# SPDX-License-Identifier: Apache-2.0
"""sim_node in its own process, publishing over DDS to a subscriber in this process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest
import yaml
from conftest import ROOT, wait_for, wait_for_matched

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # processes over DDS


def _start(env, *params: str) -> subprocess.Popen:
    args = [sys.executable, "-m", "spacecraft_fdi.ros.sim_node", "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


@pytest.fixture
def node():
    import rclpy

    rclpy.init()
    n = rclpy.create_node("sim_node_test")
    yield n
    n.destroy_node()
    rclpy.shutdown()


def _subscribe_sensors(node, qos, got: dict[str, list]) -> None:
    """Subscribe ``node`` to every sensor topic (sim_node waits for all of them)."""
    from spacecraft_fdi.ros.convert import stream_classes, topic_of

    for stream, cls in stream_classes().items():
        got.setdefault(stream, [])
        node.create_subscription(cls, topic_of(stream), got[stream].append, qos)


@pytest.mark.parametrize("rtf", [5.0, 1.0])
def test_sim_node_publishes_the_simulated_samples_then_exits_0(node, ros_env, rtf):
    import rclpy
    from rosgraph_msgs.msg import Clock

    from spacecraft_fdi.ros.convert import msg_to_sample
    from spacecraft_fdi.ros.qos import sensor_qos
    from spacecraft_fdi.sim import SENSOR_STREAMS, load_scenario, load_sim_config, simulate

    got: dict[str, list] = {"clock": []}
    _subscribe_sensors(node, sensor_qos(reliable=True, depth=100), got)  # reliable: no loss
    node.create_subscription(Clock, "/clock", got["clock"].append, 10)
    duration = 3.0 if rtf > 1 else 1.0
    proc = _start(ros_env, "scenario:=case5", f"duration:={duration}", "seed:=4",
                  f"real_time_factor:={rtf}", "wait_for_subscribers:=1",
                  "qos_reliability:=reliable", "qos_depth:=100", "publish_truth:=false")
    ref = simulate(load_sim_config(), load_scenario("case5"), seed=4, duration=duration)
    expected = {s: len(ref.streams[s].values) for s in SENSOR_STREAMS}
    try:
        wait_for(lambda: (rclpy.spin_once(node, timeout_sec=0.05), proc.poll() is not None)[1],
                 timeout=60, what="sim_node to finish")
        out = proc.stdout.read()
        assert proc.returncode == 0, out
        # every sample of every sensor topic (the reliable writer acked them before exiting)
        wait_for(lambda: (rclpy.spin_once(node, timeout_sec=0.05),
                          all(len(got[s]) >= n for s, n in expected.items()))[1],
                 timeout=20, what=f"the expected counts {expected}")
    finally:
        if proc.poll() is None:
            proc.kill()
    assert {s: len(got[s]) for s in expected} == expected
    assert expected["gyro"] == round(duration * 10)
    for stream, msgs in ((s, got[s]) for s in expected):
        values = [msg_to_sample(stream, m)[1] for m in msgs]
        assert values == [tuple(v) for v in ref.streams[stream].values.tolist()], stream
    # Imu: the gyro noise is known, so the covariance says it (sigma^2 rad^2/s^2 on the
    # diagonal, 0 off it) on every message, not "known, zero"
    var = load_sim_config().gyro.sigma ** 2
    assert var > 0
    for m in got["gyro"]:
        cov = list(m.angular_velocity_covariance)
        assert cov == [var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var]
        assert m.orientation_covariance[0] == -1.0 and m.linear_acceleration_covariance[0] == -1.0
    # /clock at any real-time factor (use_sim_time subscribers get a running clock)
    assert got["clock"] and got["clock"][-1].clock.sec == round(duration) - 1
    assert "scenario done: " in out


def test_sim_node_stops_cleanly_on_sigterm(node, ros_env):
    import rclpy

    from spacecraft_fdi.ros.qos import sensor_qos

    got: dict[str, list] = {}
    _subscribe_sensors(node, sensor_qos(), got)
    proc = _start(ros_env, "scenario:=nominal", "real_time_factor:=1.0",
                  "wait_for_subscribers:=1")
    try:
        wait_for(lambda: (rclpy.spin_once(node, timeout_sec=0.05), len(got["gyro"]) >= 3)[1],
                 timeout=30, what="first /gyro messages")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "stopped by signal" in proc.stdout.read()


@pytest.mark.parametrize(("param", "message"), [
    ("scenario:=no_such_case", "unknown scenario 'no_such_case'"),
    ("qos_reliability:=sometimes", "sim_node parameter 'qos_reliability' = 'sometimes': must be "
                                   "one of best_effort, reliable"),
    ("real_time_factor:=0.0", "sim_node parameter 'real_time_factor' = 0.0 out of range "
                              "[0.001, 10000.0]"),
    ("seed:=1.5", "sim_node parameter 'seed': wrong type, expected int, got 1.5"),
    ("wait_for_subscribers:=-1", "sim_node parameter 'wait_for_subscribers' = -1 out of range"),
])
def test_sim_node_bad_parameters_exit_2(ros_env, param, message):
    proc = _start(ros_env, param)
    assert proc.wait(timeout=30) == 2
    out = proc.stdout.read()
    errors = [line for line in out.splitlines() if line.strip()]
    assert errors == [errors[0]] and errors[0].startswith("sim_node: error: "), out
    assert message in errors[0], out
    assert "Traceback" not in out


def test_sim_node_declares_its_parameter_table():
    from spacecraft_fdi.ros.params import descriptor
    from spacecraft_fdi.ros.sim_node import PARAMS

    d = descriptor("real_time_factor", PARAMS["real_time_factor"])
    assert d.read_only and d.floating_point_range[0].from_value == 1e-3
    assert descriptor("qos_reliability", PARAMS["qos_reliability"]).additional_constraints \
        == "one of: best_effort, reliable"


@pytest.mark.parametrize(("reliability", "depth", "expected"), [
    ("reliable", 5, 5000), ("reliable", 6000, 6000), ("best_effort", 5, 5)])
def test_sim_node_reliable_publishers_keep_the_lossless_depth(reliability, depth, expected):
    """A reliable KEEP_LAST writer promises its last ``depth`` samples only: sim_node's
    reliable sample topics keep ros/qos.py's RELIABLE_MIN_DEPTH at least (a 5-deep one lost
    a few of 3000 at x50 on 2 busy cores), best-effort ones ``qos_depth`` as given."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from spacecraft_fdi.ros.sim_node import SimNode

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = SimNode(context=ctx, parameter_overrides=[
            Parameter("qos_reliability", value=reliability), Parameter("qos_depth", value=depth),
            Parameter("publish_truth", value=True)])
        try:
            assert len(node.pubs) == 8       # four sensor topics and four truth topics
            assert {p.qos_profile.depth for p in node.pubs.values()} == {expected}
        finally:
            node.destroy_node()
    finally:
        ctx.try_shutdown()


def test_sim_node_params_file_lists_every_parameter():
    """config/sim_node.yaml = the defaults of sim_node's table with the demo's choices."""
    from spacecraft_fdi.ros.params import params_file_text
    from spacecraft_fdi.ros.sim_node import PARAMS

    shipped = yaml.safe_load((ROOT / "config" / "sim_node.yaml").read_text())
    expected = params_file_text({"scenario": "case3", "wait_for_subscribers": 1},
                                specs=PARAMS)  # keyed "/**": any name, any namespace
    assert shipped == yaml.safe_load(expected)


def test_sim_node_wait_for_subscribers_times_out_with_exit_1(ros_env):
    env = dict(ros_env)
    env["ROS_DOMAIN_ID"] = str((int(os.environ["ROS_DOMAIN_ID"]) + 50) % 100 + 1)
    proc = _start(env, "wait_for_subscribers:=1", "wait_timeout:=0.5")
    assert proc.wait(timeout=30) == 1
    assert ("timed out after 0.5 s waiting for 1 subscriber(s) on /gyro, /uv_sensor, /wheels, "
            "/torque_cmd") in proc.stdout.read()


def test_sim_node_waits_for_every_sensor_topic(node, ros_env, tmp_path):
    """A subscriber on /gyro alone does not start the run: the node says it waits for the
    other topics (a line each time what is missing changes), publishes nothing, and a stop
    then says what it was waiting for. (It used to wait out a 20 s ``wait_timeout`` to show
    the same: the last 15 s of the whole suite, this test alone on its worker.)"""
    import rclpy
    from sensor_msgs.msg import Imu

    from spacecraft_fdi.ros.qos import sensor_qos

    got: list = []
    sub = node.create_subscription(Imu, "/gyro", got.append, sensor_qos())
    log = tmp_path / "sim.log"
    waiting = "waiting for 1 subscriber(s) on /uv_sensor, /wheels, /torque_cmd (at most 120 s)"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "spacecraft_fdi.ros.sim_node", "--ros-args", "-p",
             "wait_for_subscribers:=1", "-p", "wait_timeout:=120.0"],
            env={**ros_env, "RCUTILS_LOGGING_USE_STDOUT": "0",
                 "RCUTILS_LOGGING_BUFFERED_STREAM": "0"},   # read while the node runs
            stdout=out, stderr=subprocess.STDOUT)
    try:
        wait_for_matched(sub, 1, timeout=60.0)
        # the node's own side of the match: its line naming only the three other topics
        wait_for(lambda: waiting in log.read_text(errors="replace"), 60.0,
                 what=f"sim_node to say {waiting!r}")
        for _ in range(20):   # 1 s more: a started run would have published the gyro's 10 Hz
            rclpy.spin_once(node, timeout_sec=0.05)
        assert got == [] and proc.poll() is None
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    text = log.read_text(errors="replace")
    assert ("stopped by signal while waiting for 1 subscriber(s) on /uv_sensor, /wheels, "
            "/torque_cmd: nothing was published") in text, text
