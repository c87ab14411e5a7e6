"""``fdi_node``: the onboard FDI as a ROS 2 node (rclpy), feeding the same FdiCore as replay.

Subscribes (sensor-data QoS: best effort, KEEP_LAST ``qos_depth``; reliable with
``qos_reliability:=reliable``) to ``/gyro``, ``/uv_sensor``, ``/wheels`` and ``/torque_cmd``
(names from the ``topics.*`` parameters, remappable with ``--ros-args -r``), converts each
message with :mod:`spacecraft_fdi.ros.convert` to a sample ``(stream, stamp_s, values)`` using
the message's header stamp (never arrival time, so the result is the same with or without
``use_sim_time``), and feeds :meth:`FdiCore.ingest` — the code path of ``spacecraft-fdi
replay``. Each evaluation tick is published by
:class:`~spacecraft_fdi.ros.outputs.OutputBuilder` on ``/fdi/flags``, ``/fdi/isolation``,
``/fdi/states``, ``/fdi/residuals`` and (at ``diagnostics_period_s`` and on change)
``/diagnostics``.

Input silence: a wall-clock timer calls :meth:`FdiCore.stale_check` with the message time
extrapolated from the newest stamp (newest stamp + wall time since it arrived), so streams go
STALE even when ``/clock`` stopped with the simulator. A stamp that jumps back after all inputs
went STALE (a restarted simulator) resets the FDI state; any other backward stamp is ignored by
the core and counted.

Run::

    ros2 run spacecraft_fdi fdi_node --ros-args --params-file config/fdi.yaml
    python -m spacecraft_fdi.ros.fdi_node --ros-args -p log_path:=fdi_log.mcap
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

try:
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # pragma: no cover - layout of other rclpy versions
    RCLError = RuntimeError

from spacecraft_fdi.errors import BagError, ConfigError, FdiError
from spacecraft_fdi.ros.convert import msg_to_sample
from spacecraft_fdi.ros.outputs import OUTPUT_TYPES, OutputBuilder, OutputTopics, node_status
from spacecraft_fdi.ros.params import declare_all
from spacecraft_fdi.ros.qos import sensor_qos
from spacecraft_fdi.signals import STREAMS

NODE_NAME = "fdi_node"

WARNING_COUNTERS = frozenset({"nan_samples", "out_of_order", "duplicate", "unknown_stream",
                              "bad_width"})
"""Core counters whose increase is logged as a (throttled) warning."""


def input_types() -> dict[str, type]:
    """Stream -> ROS message class of its topic."""
    from geometry_msgs.msg import Vector3Stamped
    from sensor_msgs.msg import Imu, JointState

    return {"gyro": Imu, "uv_sensor": Vector3Stamped, "wheels": JointState,
            "torque_cmd": Vector3Stamped}


CONFIG_PARAMS = ("eval_rate_hz", "max_staleness_s", "persistence_on", "persistence_off",
                 "latch")
"""Node parameters copied one to one into :class:`~spacecraft_fdi.fdi.core.FdiConfig` fields."""


def make_config(values: Mapping[str, Any]) -> Any:
    """FdiConfig from the node parameters (empty file names keep the packaged defaults).

    Raises:
        ConfigError: a model/selection/thresholds file does not exist, or FdiConfig has no
            field for one of :data:`CONFIG_PARAMS` (the node would silently ignore it).
    """
    from spacecraft_fdi.fdi.core import FdiConfig

    config = FdiConfig.default()
    names = {f.name for f in fields(config)}
    changes: dict[str, Any] = {}
    for key in ("model", "selection", "thresholds"):
        if values[key]:
            path = Path(values[key]).expanduser()
            if not path.is_file():
                raise ConfigError(f"fdi_node parameter '{key}': no such file: {path}")
            changes[key] = path
    for key in CONFIG_PARAMS:
        if key not in names:
            raise ConfigError(f"fdi_node parameter '{key}': spacecraft_fdi.fdi.core.FdiConfig "
                              f"has no field '{key}' (the node and the core disagree)")
        changes[key] = values[key]
    return replace(config, **changes)


def stats_dict(stats: Any) -> dict[str, Any]:
    """Counters of the core as a flat dict (dataclass, mapping or object)."""
    if stats is None:
        return {}
    if isinstance(stats, Mapping):
        return dict(stats)
    if hasattr(stats, "__dataclass_fields__"):
        return {f.name: getattr(stats, f.name) for f in fields(stats)}
    return {k: v for k, v in vars(stats).items() if not k.startswith("_")}


def rss_kib() -> int:
    """Resident set size of this process, KiB (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as handle:
            return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024
    except (OSError, ValueError, IndexError):
        return 0


class FdiNode(Node):
    """The FDI node. Build it after ``rclpy.init()``; call :meth:`close` before shutdown.

    Raises:
        ConfigError: a parameter is of the wrong type or out of range, a file is missing.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.values = declare_all(self)
        from spacecraft_fdi.fdi.core import FdiCore

        self.config = make_config(self.values)
        self.core = FdiCore(self.config)
        signature = {rid: tuple(f) for rid, f in dict(self.core.signature).items()}
        self.builder = OutputBuilder(self.core.residual_ids, signature,
                                     diagnostics_period_s=self.values["diagnostics_period_s"])
        self.topics = OutputTopics()
        self.input_topics = {s: self.values[f"topics.{s}"] for s in STREAMS}
        self.counters: dict[str, int] = {f"received.{s}": 0 for s in STREAMS}
        self.counters.update(conversion_errors=0, outputs=0, resets=0, log_errors=0,
                             internal_errors=0)
        self._last_stats: dict[str, Any] = {}
        self._newest_stamp: float | None = None
        self._newest_arrival = 0.0
        self._all_stale = False
        self.log = self._open_log()

        self._pubs: dict[str, Any] = {}
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        for key, topic in self.topics.items():
            qos = reliable
            if key == "thresholds":
                qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self._pubs[key] = self.create_publisher(OUTPUT_TYPES[key], topic, qos)
            if self.log is not None:
                self.log.add_topic(self._pubs[key].topic_name, OUTPUT_TYPES[key], reliable=True,
                                   depth=qos.depth)
        self._emit("thresholds", self.builder.thresholds_msg(self.core.threshold_values))

        types = input_types()
        reliable_in = self.values["qos_reliability"] == "reliable"
        qos = sensor_qos(reliable=reliable_in, depth=self.values["qos_depth"])
        self._subs = []
        for stream, topic in self.input_topics.items():
            msg_type = types[stream]
            sub = self.create_subscription(
                msg_type, topic,
                lambda data, s=stream, t=msg_type: self._on_input(s, t, data),
                qos, raw=True)
            self._subs.append(sub)
            if self.log is not None:
                self.log.add_topic(sub.topic_name, msg_type, reliable=reliable_in,
                                   depth=self.values["qos_depth"])
        self._resolved = {s: sub.topic_name for s, sub in zip(self.input_topics, self._subs)}
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._stale_timer = self.create_timer(self.values["stale_check_period_s"],
                                              self._on_stale_timer, clock=steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f"fdi_node: {len(self.core.residual_ids)} residuals "
            f"({', '.join(self.core.residual_ids)}), inputs {self.input_topics}, "
            f"eval {self.values['eval_rate_hz']} Hz, log {self.values['log_path'] or 'off'}")

    # -- logging -------------------------------------------------------------------------------
    def _open_log(self) -> Any:
        if not self.values["log_path"]:
            return None
        from spacecraft_fdi.ros.logger import McapLogger

        log = McapLogger(Path(self.values["log_path"]).expanduser(),
                         split_size_bytes=int(self.values["log_split_size_mb"] * 1024 * 1024),
                         max_files=self.values["log_max_files"],
                         chunk_size=self.values["log_chunk_size_kb"] * 1024,
                         flush_period_s=self.values["log_flush_period_s"],
                         compression=self.values["log_compression"])
        return log

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _emit(self, key: str, msg: Any) -> None:
        """Publish one message (and log it at once: for messages outside the tick path)."""
        self._send(key, msg)
        self._log_outputs([(key, msg)], self._now_ns())

    def _send(self, key: str, msg: Any) -> None:
        try:
            self._pubs[key].publish(msg)
        except RCLError:
            if self.context.ok():
                raise
            # shutting down (SIGINT/SIGTERM arrived during this callback): it is still logged

    def _log_write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        # a full disk or an unopenable split file must not kill the onboard FDI: count, warn
        try:
            self.log.write(topic, data, log_time_ns=log_time_ns)
        except (OSError, BagError) as exc:
            self.counters["log_errors"] += 1
            self.get_logger().warning(
                f"MCAP log write failed on {topic}: {exc}; {self.counters['log_errors']} "
                f"log errors so far", throttle_duration_sec=5.0)

    def _log_outputs(self, sent: list[tuple[str, Any]], log_time_ns: int) -> None:
        if self.log is not None:
            for key, msg in sent:
                self._log_write(self._pubs[key].topic_name, serialize_message(msg), log_time_ns)

    # -- inputs --------------------------------------------------------------------------------
    def _on_input(self, stream: str, msg_type: type, data: bytes) -> None:
        self.counters[f"received.{stream}"] += 1
        arrival_ns = self._now_ns()
        try:
            self._process(stream, msg_type, data)
        finally:  # logged after the outputs went out (off the latency path), at arrival time
            if self.log is not None:
                self._log_write(self.input_topics_resolved(stream), data, arrival_ns)

    def _process(self, stream: str, msg_type: type, data: bytes) -> None:
        try:
            msg = deserialize_message(data, msg_type)
            stamp_s, values = msg_to_sample(stream, msg, topic=self.input_topics[stream])
        except (FdiError, ValueError, TypeError, IndexError, KeyError) as exc:
            self.counters["conversion_errors"] += 1
            self.get_logger().warning(
                f"{self.input_topics[stream]}: message ignored ({exc}); "
                f"{self.counters['conversion_errors']} so far", throttle_duration_sec=2.0)
            return
        if self._all_stale and self._newest_stamp is not None \
                and stamp_s < self._newest_stamp - self.values["max_staleness_s"]:
            self._reset(stamp_s)
        if self._newest_stamp is None or stamp_s >= self._newest_stamp:
            self._newest_stamp = stamp_s
            self._newest_arrival = time.monotonic()
            self._all_stale = False
        try:
            self._publish(self.core.ingest(stream, stamp_s, values))
        except (ArithmeticError, ValueError, IndexError, KeyError, TypeError) as exc:
            # a numerical surprise in the core must not kill the onboard FDI: count, report
            self.counters["internal_errors"] += 1
            self.get_logger().error(
                f"{self.input_topics[stream]}: FDI evaluation failed ({type(exc).__name__}: "
                f"{exc}); {self.counters['internal_errors']} so far",
                throttle_duration_sec=5.0)
        self._warn_on_new_counts()

    def input_topics_resolved(self, stream: str) -> str:
        """The resolved (remapped) topic name of a stream's subscription."""
        return self._resolved[stream]

    def _reset(self, stamp_s: float) -> None:
        self.counters["resets"] += 1
        self.get_logger().warning(
            f"message time went back from {self._newest_stamp:.3f} s to {stamp_s:.3f} s after "
            f"all inputs were STALE (restarted source): FDI state reset "
            f"({self.counters['resets']} resets)")
        from spacecraft_fdi.fdi.core import FdiCore

        self.core = FdiCore(self.config)  # the pipeline build is cached: ~0.1 s
        self._newest_stamp = None

    def _publish(self, outputs: Sequence[Any]) -> None:
        for out in outputs:
            self.counters["outputs"] += 1
            sent = []
            for key, msg in self.builder.iter_build(
                    out, extra_diagnostics=lambda: (self._node_status(),)):
                self._send(key, msg)
                sent.append((key, msg))
            self._log_outputs(sent, self._now_ns())

    def _node_status(self) -> Any:
        counters: dict[str, Any] = dict(self.counters)
        counters.update({f"core.{k}": v for k, v in stats_dict(self.core.stats).items()})
        counters["rss_kib"] = rss_kib()
        counters["qos_depth"] = self.values["qos_depth"]
        if self.log is not None:
            counters["log_bytes"] = self.log.bytes_written
            counters["log_file"] = str(self.log.current_path)
        return node_status(counters)

    def _warn_on_new_counts(self) -> None:
        stats = stats_dict(self.core.stats)
        if stats != self._last_stats:
            changed = {k: v for k, v in stats.items()
                       if k in WARNING_COUNTERS and self._last_stats.get(k) != v and v}
            self._last_stats = stats
            if changed:
                self.get_logger().warning(f"input warnings (counts): {changed}",
                                          throttle_duration_sec=2.0)

    def _on_stale_timer(self) -> None:
        if self.log is not None:
            try:
                self.log.tick()
            except (OSError, BagError) as exc:
                self.counters["log_errors"] += 1
                self.get_logger().warning(f"MCAP log flush failed: {exc}",
                                          throttle_duration_sec=5.0)
        if self._newest_stamp is None:
            return
        silence = time.monotonic() - self._newest_arrival
        if silence < self.values["input_timeout_s"]:
            return
        now_s = self._newest_stamp + silence
        outputs = self.core.stale_check(now_s)
        if outputs:
            self._publish(outputs)
            last = outputs[-1]
            self._all_stale = all(str(getattr(v, "name", v)).upper() == "STALE"
                                  for v in dict(last.stream_status).values())
            if self._all_stale:
                self.get_logger().warning("all inputs STALE", throttle_duration_sec=5.0)

    def _on_set_parameters(self, params: list[Any]) -> Any:
        from rcl_interfaces.msg import SetParametersResult

        from spacecraft_fdi.ros.params import check_value

        for param in params:
            if param.name == "use_sim_time":
                continue
            try:
                check_value(param.name, param.value)
            except (FdiError, KeyError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        for param in params:
            if param.name == "diagnostics_period_s":
                self.builder.diagnostics_period_s = float(param.value)
        return SetParametersResult(successful=True)

    def close(self) -> None:
        """Finalize the MCAP log (summary, statistics, footer). Safe to call twice."""
        if self.log is not None:
            self.log.close()
            self.log = None


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``ros2 run spacecraft_fdi fdi_node``; returns the exit code.

    Exit codes: 0 after SIGINT/SIGTERM (log finalized), 2 for bad parameters or files.
    """
    rclpy.init(args=args)
    try:
        node = FdiNode()
    except FdiError as exc:
        print(f"fdi_node: error: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        # SIGINT/SIGTERM while the residuals are still being generated: a clean stop.
        rclpy.try_shutdown()
        return 0
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if node.context.ok():
            raise
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
