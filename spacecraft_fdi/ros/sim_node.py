# SPDX-License-Identifier: Apache-2.0
"""``sim_node``: publishes the simulator's samples live, at the sensor rates.

Same code path and samples as ``spacecraft-fdi simulate`` (the :class:`Simulator` event
stream): for one scenario and seed the node publishes exactly what the bag holds. Topics:
``/gyro`` (``angular_velocity_covariance`` diagonal = the configured gyro noise sigma^2,
rad^2/s^2) ``/uv_sensor`` ``/wheels`` ``/torque_cmd`` (sensor-data QoS) and ground truth
``/truth/*``, and ``/clock`` (every new sample time, at any ``real_time_factor``, so subscribers
can run with ``use_sim_time``). With ``wait_for_subscribers:=N`` it starts once every sensor
topic has N matched subscriptions, saying on its log what it waits for each time that changes
(a stop meanwhile says so too, and publishes nothing). Exit codes: 0 when the scenario's
duration has run, or on SIGINT/SIGTERM after a clean shutdown; 1 when ``wait_for_subscribers``
times out; 2 on bad parameters (one line naming the parameter); 3 when a callback of its
executor raised.
Before exiting at the end it waits (up to 2 s) until reliable subscribers acknowledged every
message (``qos_reliability:=reliable``), so a test or recorder gets the complete run.

Run: ``ros2 run spacecraft_fdi sim_node --ros-args -p scenario:=case3 -p real_time_factor:=20.0``
"""

from __future__ import annotations

import signal
import sys
import threading
import time
import traceback
from collections.abc import Sequence
from typing import Any

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from spacecraft_fdi import gcpolicy
from spacecraft_fdi.bag.schema import message_class
from spacecraft_fdi.errors import FdiError
from spacecraft_fdi.ros.convert import (
    msgtype_of_stream,
    sample_to_msg,
    time_from_ns,
    topic_of,
    truth_to_msg,
)
from spacecraft_fdi.ros.params import ParamSpec, declare_all, refuse_unknown
from spacecraft_fdi.ros.qos import history_depth, sensor_qos
from spacecraft_fdi.sim import (
    SENSOR_STREAMS,
    TRUTH_STREAMS,
    Simulator,
    load_scenario,
    load_sim_config,
)
from spacecraft_fdi.sim.names import message_extras

NODE_NAME = "sim_node"


PARAMS: dict[str, ParamSpec] = {
    "scenario": ParamSpec("nominal", "packaged scenario name (nominal, case1..case5) or a "
                          "scenario YAML file"),
    "seed": ParamSpec(-1, "noise seed; -1 = the scenario's", (-1, 2**31 - 1)),
    "real_time_factor": ParamSpec(1.0, "simulated s per wall s: 1 = real time, > 1 faster",
                                  (1e-3, 1e4)),
    "duration": ParamSpec(0.0, "simulated time, s; 0 = the scenario's", (0.0, 1e9)),
    "config": ParamSpec("", "simulator configuration file; empty = packaged config/sim.yaml"),
    "publish_truth": ParamSpec(True, "publish ground truth on /truth/*"),
    "wait_for_subscribers": ParamSpec(0, "before starting, wait until every sensor topic has "
                                      "this many matched subscriptions (0 = do not wait)",
                                      (0, 1000)),
    "wait_timeout": ParamSpec(30.0, "s to wait for subscribers before giving up (exit 1)",
                              (0.0, 3600.0)),
    "qos_reliability": ParamSpec("best_effort", "sensor topics' reliability: best_effort "
                                 "(sensor-data QoS) or reliable",
                                 choices=("best_effort", "reliable")),
    "qos_depth": ParamSpec(5, "sensor topics' keep-last depth, messages (raised to 5000 when "
                           "reliable: a reliable writer keeps only its last depth samples)",
                           (1, 100000)),
    "recovery": ParamSpec(False, "close the FDIR loop: the flight software applies the "
                          "recovery actions received on fdi/actions (docs/recovery.md)"),
}
"""sim_node parameter name -> spec (read-only: read once at start), in declaration order."""

EXIT_TIMEOUT = 1
"""Exit code: ``wait_for_subscribers`` timed out."""
EXIT_CONFIG = 2
"""Exit code: bad parameter, scenario or configuration."""
EXIT_CALLBACK = 3
"""Exit code: a callback of the node's executor raised (logged)."""


class SimNode(Node):
    """The simulator node (parameters are read once at start, hence read-only)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        values = declare_all(self, PARAMS)
        refuse_unknown(self)  # a misspelled -p is an error, not a silent default
        rel = values["qos_reliability"]
        config = load_sim_config(values["config"] or None)
        scenario = load_scenario(values["scenario"])
        seed = values["seed"]
        duration = values["duration"]
        self.real_time_factor = float(values["real_time_factor"])
        self.wait_for_subscribers = int(values["wait_for_subscribers"])
        self.wait_timeout = float(values["wait_timeout"])
        self.spin_error: BaseException | None = None
        """Set by :func:`main` when the executor thread died on a callback error."""
        self.simulator = Simulator(config, scenario, seed=None if seed < 0 else seed,
                                   duration=duration if duration > 0 else None,
                                   truth=bool(values["publish_truth"]))
        reliable = rel == "reliable"
        qos = sensor_qos(reliable=reliable,
                         depth=history_depth(int(values["qos_depth"]), reliable=reliable))
        streams = (*SENSOR_STREAMS, *(TRUTH_STREAMS if self.simulator.truth else ()))
        self.pubs = {s: self.create_publisher(message_class(msgtype_of_stream(s)), topic_of(s),
                                              qos) for s in streams}
        self.clock_pub = self.create_publisher(
            Clock, "/clock", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.published = 0
        self.actions_received = 0
        self.sim_time_s = 0.0
        """Stamp (s) of the latest sample published."""
        self.actions_refused = 0
        self.recovery = bool(values["recovery"])
        self.actions_sub = None
        if self.recovery:
            from std_msgs.msg import String

            # relative, like fdi_node's fdi/actions: the same namespace closes the loop
            self.actions_sub = self.create_subscription(
                String, "fdi/actions", self._on_action,
                QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self.get_logger().info(
            f"scenario {scenario.name} seed {self.simulator.seed}, {self.simulator.duration:g} s "
            f"at x{self.real_time_factor:g} real time")

    def _on_action(self, msg: Any) -> None:
        """One recovery action (``spacecraft_fdi/action/1`` JSON): queued for the flight
        software's next control cycle (:meth:`Simulator.reconfigure`); a bad one is refused,
        logged and counted, never fatal."""
        import json

        from spacecraft_fdi.recovery import FiredAction

        try:
            action = FiredAction.from_json(json.loads(msg.data))
            self.simulator.reconfigure(action.kind.value, action.target,
                                       since_s=action.episode_start_s)
        except (ValueError, TypeError) as exc:
            self.actions_refused += 1
            self.get_logger().warning(f"fdi/actions: action refused ({exc}); "
                                      f"{self.actions_refused} so far")
            return
        self.actions_received += 1
        self.get_logger().info(f"recovery action {action.seq}: {action.kind.value} "
                               f"{action.target} (rule {action.rule}, fired at "
                               f"{action.stamp_s:.3f} s) received at simulated "
                               f"{self.sim_time_s:.3f} s")

    def run(self, stop: threading.Event) -> int:
        """Publish every sample on time; return the exit code."""
        if self.wait_for_subscribers > 0:
            # every sensor topic: a subscription matched on /gyro only would lose the first
            # samples of the other topics
            # (a line each time what is missing changes: the operator sees what it waits for)
            deadline = time.monotonic() + self.wait_timeout
            sensors = [self.pubs[s] for s in SENSOR_STREAMS]
            said: list[str] = []
            while True:
                missing = [p.topic_name for p in sensors
                           if p.get_subscription_count() < self.wait_for_subscribers]
                if self.actions_sub is not None and self.actions_sub.get_publisher_count() < 1:
                    # recovery: the loop is closed only once fdi/actions has its publisher
                    missing.append(self.actions_sub.topic_name)
                if not missing:
                    break
                if missing != said:
                    self.get_logger().info(
                        f"waiting for {self.wait_for_subscribers} subscriber(s) on "
                        f"{', '.join(missing)} (at most {self.wait_timeout:g} s)")
                    said = missing
                if stop.is_set():
                    return self._stopped(waiting=missing)
                if time.monotonic() > deadline:
                    self.get_logger().error(
                        f"timed out after {self.wait_timeout:g} s waiting for "
                        f"{self.wait_for_subscribers} subscriber(s) on {', '.join(missing)}")
                    return EXIT_TIMEOUT
                stop.wait(0.01)
        start_ns = round(self.simulator.config.start_time * 1e9)
        wall0 = time.monotonic()
        rtf = self.real_time_factor
        reuse: dict[str, Any] = {}
        # Imu.angular_velocity_covariance diagonal = the configured white noise per sample,
        # sigma^2 in rad^2/s^2 (sigma = ARW * sqrt(gyro rate), sim/config.py); set once on the
        # first message, kept by the in-place refills of the reused one
        extras = message_extras(self.simulator.config.gyro.sigma)
        last_clock = None
        clock = Clock()
        stats = self._error_stats()
        for sample in self.simulator.events():
            if stop.is_set():
                return self._stopped()
            due = wall0 + (sample.stamp_ns - start_ns) * 1e-9 / rtf
            delay = due - time.monotonic()
            if delay > 0 and stop.wait(delay):
                return self._stopped()
            if sample.stamp_ns != last_clock:
                clock.clock = time_from_ns(sample.stamp_ns)
                self.clock_pub.publish(clock)
                last_clock = sample.stamp_ns
            stream = sample.stream
            fill = sample_to_msg if stream in SENSOR_STREAMS else truth_to_msg
            out = reuse.get(stream)
            if out is None and stream in extras:
                msg = sample_to_msg(stream, sample.stamp_s, sample.values,
                                    stamp_ns=sample.stamp_ns, extra=extras[stream])
            else:
                msg = fill(stream, sample.stamp_s, sample.values, stamp_ns=sample.stamp_ns,
                           out=out)
            if out is None and stream != "truth_faults":
                reuse[stream] = msg
            self.pubs[stream].publish(msg)
            self.published += 1
            self.sim_time_s = sample.stamp_s
            if stream == "truth_attitude":
                stats.attitude(sample.stamp_s, sample.values)
            elif stream == "truth_angular_velocity":
                stats.rate(sample.stamp_s, sample.values)
        # reliable subscribers get everything before the process leaves
        for pub in self.pubs.values():
            pub.wait_for_all_acked(Duration(seconds=2.0))
        self.get_logger().info(f"scenario done: {self.published} messages published")
        if self.simulator.truth:
            self.get_logger().info(stats.line())
        return 0

    def _error_stats(self) -> Any:
        """Pointing and rate errors of the truth from the first fault's onset (or the start),
        and over the last quarter of the run (``sim/pointing.py``)."""
        from spacecraft_fdi.sim.pointing import ErrorStats

        sim = self.simulator
        start = sim.config.start_time
        onset = min((f.start for f in sim.scenario.faults), default=0.0)
        return ErrorStats(w0=dict(sim.config.params)["w0"], start_s=start + onset,
                          final_from_s=start + 0.75 * sim.duration)

    def _stopped(self, waiting: Sequence[str] = ()) -> int:
        if self.spin_error is not None:
            self.get_logger().error(f"stopped: the executor failed after {self.published} "
                                    f"messages")
            return EXIT_CALLBACK
        if waiting:
            self.get_logger().info(
                f"stopped by signal while waiting for {self.wait_for_subscribers} "
                f"subscriber(s) on {', '.join(waiting)}: nothing was published")
        else:
            self.get_logger().info("stopped by signal")
        return 0


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run spacecraft_fdi sim_node``); returns the exit code."""
    from spacecraft_fdi.ros.paramsfile import check_params_files

    try:   # rcl parses params files in C: check them first for one-line errors
        check_params_files(list(args) if args is not None else sys.argv)
        gcpolicy.apply()
    except FdiError as exc:
        print(f"sim_node: error: {exc}", file=sys.stderr, flush=True)
        return 2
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
            print(f"{NODE_NAME}: error: {exc}", file=sys.stderr, flush=True)
            return EXIT_CONFIG
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        sim_node = node

        def spin() -> None:
            try:
                executor.spin()
            except ExternalShutdownException:
                pass                  # rclpy.shutdown() in main's finally: the normal end
            except Exception as exc:  # noqa: BLE001 - reported, and the exit code says so
                if not rclpy.ok():
                    return            # raised while shutting down
                sim_node.get_logger().error(f"executor callback failed: "
                                            f"{type(exc).__name__}: {exc}\n"
                                            f"{traceback.format_exc()}")
                sim_node.spin_error = exc
                stop.set()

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
    if node is not None and node.spin_error is not None and code == 0:
        code = EXIT_CALLBACK          # the executor died even though the run completed
    return code


if __name__ == "__main__":
    sys.exit(main())
