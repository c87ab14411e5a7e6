"""``sim_node``: publishes the simulator's samples live, at the sensor rates.

Same code path and samples as ``spacecraft-fdi simulate`` (the :class:`Simulator` event
stream): for one scenario and seed the node publishes exactly what the bag holds. Topics:
``/gyro`` ``/uv_sensor`` ``/wheels`` ``/torque_cmd`` (sensor-data QoS) and ground truth
``/truth/*``; with ``real_time_factor != 1`` it also publishes ``/clock`` (so subscribers can run
with ``use_sim_time``). Exits 0 when the scenario's duration has run, or on SIGINT/SIGTERM
after a clean shutdown; 1 when ``wait_for_subscribers`` times out; 2 on bad parameters.
Before exiting at the end it waits (up to 2 s) until reliable subscribers acknowledged every
message (``qos_reliability:=reliable``), so a test or recorder gets the complete run.

Run: ``ros2 run spacecraft_fdi sim_node --ros-args -p scenario:=case3 -p real_time_factor:=20.0``
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from spacecraft_fdi.bag.schema import message_class
from spacecraft_fdi.errors import FdiError
from spacecraft_fdi.ros.convert import (
    msgtype_of_stream,
    sample_to_msg,
    time_from_ns,
    topic_of,
    truth_to_msg,
)
from spacecraft_fdi.ros.qos import sensor_qos
from spacecraft_fdi.sim import (
    SENSOR_STREAMS,
    TRUTH_STREAMS,
    Simulator,
    load_scenario,
    load_sim_config,
)

NODE_NAME = "sim_node"


def _desc(text: str, ptype: int, *, read_only: bool = True,
          frange: tuple[float, float] | None = None,
          irange: tuple[int, int] | None = None) -> ParameterDescriptor:
    d = ParameterDescriptor(description=text, type=ptype, read_only=read_only)
    if frange is not None:
        d.floating_point_range = [FloatingPointRange(from_value=frange[0], to_value=frange[1])]
    if irange is not None:
        d.integer_range = [IntegerRange(from_value=irange[0], to_value=irange[1], step=1)]
    return d


class SimNode(Node):
    """The simulator node (parameters are read once at start, hence read-only)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        p = self.declare_parameter
        p("scenario", "nominal", _desc("packaged scenario name (nominal, case1..case5) or a "
                                       "scenario YAML file", ParameterType.PARAMETER_STRING))
        p("seed", -1, _desc("noise seed; -1 = the scenario's", ParameterType.PARAMETER_INTEGER,
                            irange=(-1, 2**31 - 1)))
        p("real_time_factor", 1.0, _desc("simulated s per wall s: 1 = real time, > 1 faster "
                                         "(then /clock is published too)",
                                         ParameterType.PARAMETER_DOUBLE, frange=(1e-3, 1e4)))
        p("duration", 0.0, _desc("simulated time, s; 0 = the scenario's",
                                 ParameterType.PARAMETER_DOUBLE, frange=(0.0, 1e9)))
        p("config", "", _desc("simulator configuration file; empty = packaged config/sim.yaml",
                              ParameterType.PARAMETER_STRING))
        p("publish_truth", True, _desc("publish ground truth on /truth/*",
                                       ParameterType.PARAMETER_BOOL))
        p("wait_for_subscribers", 0, _desc("before starting, wait until this many subscriptions "
                                           "match /gyro (0 = do not wait)",
                                           ParameterType.PARAMETER_INTEGER, irange=(0, 1000)))
        p("wait_timeout", 30.0, _desc("s to wait for subscribers before giving up (exit 1)",
                                      ParameterType.PARAMETER_DOUBLE, frange=(0.0, 3600.0)))
        p("qos_reliability", "best_effort",
          _desc("sensor topics' reliability: best_effort (sensor-data QoS) or reliable",
                ParameterType.PARAMETER_STRING))
        p("qos_depth", 5, _desc("sensor topics' keep-last depth", ParameterType.PARAMETER_INTEGER,
                                irange=(1, 100000)))
        get = self.get_parameter
        rel = get("qos_reliability").value
        if rel not in ("best_effort", "reliable"):
            raise FdiError(f"parameter 'qos_reliability' must be best_effort or reliable, "
                           f"got {rel!r}")
        config = load_sim_config(get("config").value or None)
        scenario = load_scenario(get("scenario").value)
        seed = get("seed").value
        duration = get("duration").value
        self.real_time_factor = float(get("real_time_factor").value)
        self.wait_for_subscribers = int(get("wait_for_subscribers").value)
        self.wait_timeout = float(get("wait_timeout").value)
        self.simulator = Simulator(config, scenario, seed=None if seed < 0 else seed,
                                   duration=duration if duration > 0 else None,
                                   truth=bool(get("publish_truth").value))
        qos = sensor_qos(reliable=rel == "reliable", depth=int(get("qos_depth").value))
        streams = (*SENSOR_STREAMS, *(TRUTH_STREAMS if self.simulator.truth else ()))
        self.pubs = {s: self.create_publisher(message_class(msgtype_of_stream(s)), topic_of(s),
                                              qos) for s in streams}
        self.clock_pub = None
        if self.real_time_factor != 1.0:
            self.clock_pub = self.create_publisher(
                Clock, "/clock", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.published = 0
        self.get_logger().info(
            f"scenario {scenario.name} seed {self.simulator.seed}, {self.simulator.duration:g} s "
            f"at x{self.real_time_factor:g} real time")

    def run(self, stop: threading.Event) -> int:
        """Publish every sample on time; return the exit code."""
        if self.wait_for_subscribers > 0:
            deadline = time.monotonic() + self.wait_timeout
            gyro = self.pubs["gyro"]
            while gyro.get_subscription_count() < self.wait_for_subscribers:
                if stop.is_set():
                    return 0
                if time.monotonic() > deadline:
                    self.get_logger().error(
                        f"timed out after {self.wait_timeout:g} s waiting for "
                        f"{self.wait_for_subscribers} subscriber(s) on {gyro.topic_name}")
                    return 1
                stop.wait(0.01)
        start_ns = round(self.simulator.config.start_time * 1e9)
        wall0 = time.monotonic()
        rtf = self.real_time_factor
        reuse: dict[str, Any] = {}
        last_clock = None
        clock = Clock()
        for sample in self.simulator.events():
            if stop.is_set():
                self.get_logger().info("stopped by signal")
                return 0
            due = wall0 + (sample.stamp_ns - start_ns) * 1e-9 / rtf
            delay = due - time.monotonic()
            if delay > 0 and stop.wait(delay):
                self.get_logger().info("stopped by signal")
                return 0
            if self.clock_pub is not None and sample.stamp_ns != last_clock:
                clock.clock = time_from_ns(sample.stamp_ns)
                self.clock_pub.publish(clock)
                last_clock = sample.stamp_ns
            stream = sample.stream
            fill = sample_to_msg if stream in SENSOR_STREAMS else truth_to_msg
            out = reuse.get(stream)
            msg = fill(stream, sample.stamp_s, sample.values, stamp_ns=sample.stamp_ns, out=out)
            if out is None and stream != "truth_faults":
                reuse[stream] = msg
            self.pubs[stream].publish(msg)
            self.published += 1
        # reliable subscribers get everything before the process leaves
        for pub in self.pubs.values():
            pub.wait_for_all_acked(Duration(seconds=2.0))
        self.get_logger().info(f"scenario done: {self.published} messages published")
        return 0


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run spacecraft_fdi sim_node``); returns the exit code."""
    rclpy.init(args=list(args) if args is not None else sys.argv,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()

    def on_signal(signum: int, _frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    code = 0
    node = None
    executor = None
    spinner = None
    try:
        try:
            node = SimNode()
        except FdiError as exc:
            print(f"{NODE_NAME}: error: {exc}", file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(node)

        def spin() -> None:
            try:
                executor.spin()
            except Exception:  # noqa: BLE001, S110 - shutdown while spinning
                pass

        spinner = threading.Thread(target=spin, daemon=True)
        spinner.start()
        code = node.run(stop)
    finally:
        if rclpy.ok():
            rclpy.shutdown()          # wakes the executor
        if spinner is not None:
            spinner.join(timeout=5.0)
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
    return code


if __name__ == "__main__":
    sys.exit(main())
