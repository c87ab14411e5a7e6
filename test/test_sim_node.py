"""sim_node in its own process, publishing over DDS to a subscriber in this process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest
from conftest import wait_for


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


def test_sim_node_publishes_the_simulated_samples_then_exits_0(node, ros_env):
    import rclpy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState

    from spacecraft_fdi.ros.convert import msg_to_sample
    from spacecraft_fdi.ros.qos import sensor_qos
    from spacecraft_fdi.sim import load_scenario, load_sim_config, simulate

    got: dict[str, list] = {"gyro": [], "wheels": [], "clock": []}
    qos = sensor_qos(reliable=True, depth=100)   # reliable end to end: no sample lost
    node.create_subscription(Imu, "/gyro", lambda m: got["gyro"].append(m), qos)
    node.create_subscription(JointState, "/wheels", lambda m: got["wheels"].append(m), qos)
    node.create_subscription(Clock, "/clock", lambda m: got["clock"].append(m), 10)
    proc = _start(ros_env, "scenario:=case5", "duration:=3.0", "seed:=4",
                  "real_time_factor:=5.0", "wait_for_subscribers:=1", "qos_reliability:=reliable",
                  "qos_depth:=100")
    try:
        wait_for(lambda: (rclpy.spin_once(node, timeout_sec=0.05), proc.poll() is not None)[1],
                 timeout=60, what="sim_node to finish")
        for _ in range(20):
            rclpy.spin_once(node, timeout_sec=0.05)
        out = proc.stdout.read()
        assert proc.returncode == 0, out
    finally:
        if proc.poll() is None:
            proc.kill()
    ref = simulate(load_sim_config(), load_scenario("case5"), seed=4, duration=3.0)
    assert len(got["gyro"]) == 30 and len(got["wheels"]) == 30
    gyro = [msg_to_sample("gyro", m)[1] for m in got["gyro"]]
    assert gyro == [tuple(v) for v in ref.streams["gyro"].values.tolist()]
    assert got["clock"] and got["clock"][-1].clock.sec == 2
    assert "scenario done: " in out


def test_sim_node_stops_cleanly_on_sigterm(node, ros_env):
    import rclpy
    from sensor_msgs.msg import Imu

    from spacecraft_fdi.ros.qos import sensor_qos

    got = []
    node.create_subscription(Imu, "/gyro", got.append, sensor_qos())
    proc = _start(ros_env, "scenario:=nominal", "real_time_factor:=1.0",
                  "wait_for_subscribers:=1")
    try:
        wait_for(lambda: (rclpy.spin_once(node, timeout_sec=0.05), len(got) >= 3)[1],
                 timeout=30, what="first /gyro messages")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "stopped by signal" in proc.stdout.read()


def test_sim_node_bad_parameters_exit_2(ros_env):
    proc = _start(ros_env, "scenario:=no_such_case")
    assert proc.wait(timeout=30) == 2
    assert "unknown scenario 'no_such_case'" in proc.stdout.read()
    proc = _start(ros_env, "qos_reliability:=sometimes")
    assert proc.wait(timeout=30) == 2


def test_sim_node_wait_for_subscribers_times_out_with_exit_1(ros_env):
    env = dict(ros_env)
    env["ROS_DOMAIN_ID"] = str((int(os.environ["ROS_DOMAIN_ID"]) + 50) % 100 + 1)
    proc = _start(env, "wait_for_subscribers:=1", "wait_timeout:=0.5")
    assert proc.wait(timeout=30) == 1
    assert "timed out after 0.5 s waiting for 1 subscriber(s) on /gyro" in proc.stdout.read()
