# SPDX-License-Identifier: Apache-2.0
"""fdi_node's MCAP log, apart from its lifecycle: what is logged, with which QoS, and failures.

:class:`NodeLog` owns the node's :class:`~spacecraft_fdi.ros.logger.McapLogger` (opened at
activate when ``log_path`` is set, finalised by :meth:`NodeLog.close`: on deactivate, cleanup,
shutdown, SIGINT/SIGTERM). It registers each topic once with the QoS a rosbag2 reader expects
(inputs with what their publishers *offered*, read at the first message; the node's own
outputs with what they offer), writes inputs at their arrival time after the outputs they
caused went out, and turns every failure (a full disk, a split file that cannot be opened, the
writer thread dying) into a counted warning and a log error the node reports in
``/diagnostics``, never an exception in a callback: the onboard FDI must not stop because its
recorder did. The node (``fdi_node.py``) keeps the lifecycle and the FDI; this class needs from
it only its logger, its graph queries and its counters.

Example (no ROS graph needed to build one; it logs nothing until opened):
    >>> log = NodeLog(None, {"log_path": ""}, {"log_errors": 0})
    >>> log.active, log.name
    (False, 'off')
"""

from __future__ import annotations

from collections.abc import Mapping, MutableMapping, Sequence
from typing import Any

from rclpy.serialization import serialize_message

try:  # rclpy's C-level error (what the graph queries raise while the context shuts down)
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # pragma: no cover - another rclpy layout
    RCLError = RuntimeError

from spacecraft_fdi.errors import BagError


class NodeLog:
    """The node's MCAP log (module docstring).

    Args:
        node: The node (its ``get_logger``, ``get_publishers_info_by_topic``, ``get_name``,
            ``get_namespace``).
        values: The node's parameter values (``log_*``).
        counters: The node's counters (``log_errors`` is counted here).
    """

    def __init__(self, node: Any, values: Mapping[str, Any],
                 counters: MutableMapping[str, int]) -> None:
        self.node = node
        self.values = values
        self.counters = counters
        self.logger: Any = None
        """The open :class:`~spacecraft_fdi.ros.logger.McapLogger`, or ``None``."""
        self.error: str | None = None
        """The last failure (one line), or ``None``."""
        self._topics: set[str] = set()
        self._offered: set[str] = set()

    @property
    def active(self) -> bool:
        """Whether a log is open."""
        return self.logger is not None

    @property
    def name(self) -> str:
        """The current file, or ``off``."""
        return str(self.logger.current_path) if self.logger is not None else "off"

    def open(self) -> None:
        """Open the log (``log_path``; an existing one is kept unless ``log_overwrite``)."""
        from spacecraft_fdi.ros.logger import McapLogger

        self._topics = set()
        self._offered = set()
        self.error = None
        v = self.values
        log = McapLogger(v["log_path"],
                         split_size_bytes=int(v["log_split_size_mb"] * 1024 * 1024),
                         max_files=v["log_max_files"], chunk_size=v["log_chunk_size_kb"] * 1024,
                         flush_period_s=v["log_flush_period_s"],
                         compression=v["log_compression"], overwrite=v["log_overwrite"],
                         queue_size=v["log_queue_size"])
        if log.notice:
            self.node.get_logger().warning(log.notice)
        self.logger = log

    def add_topic(self, topic: str, msg_type: type, *, reliable: bool, depth: int,
                  qos: str | None = None, type_hash: str = "") -> None:
        """Register ``topic`` once (a subscription's or publisher's QoS)."""
        if self.logger is not None and topic not in self._topics:
            self.logger.add_topic(topic, msg_type, reliable=reliable, depth=depth, qos=qos,
                                  type_hash=type_hash)
            self._topics.add(topic)

    def add_output(self, pub: Any, msg_type: type) -> None:
        """Register one of the node's publishers, with the QoS DDS offers for it."""
        if self.logger is None:
            return
        from spacecraft_fdi.ros.logger import own_qos_yaml

        node = self.node
        mine = [i for i in node.get_publishers_info_by_topic(pub.topic_name)
                if i.node_name == node.get_name() and i.node_namespace == node.get_namespace()]
        qos_text, type_hash = own_qos_yaml(pub.qos_profile, mine)
        self.add_topic(pub.topic_name, msg_type, reliable=True, depth=pub.qos_profile.depth,
                       qos=qos_text, type_hash=type_hash)

    def input(self, topic: str, msg_type: type, data: bytes, log_time_ns: int) -> None:
        """Log one input message; at a topic's first, record the QoS its publishers offered
        (as rosbag2 does)."""
        if self.logger is None:
            return
        if topic not in self._offered:
            from spacecraft_fdi.ros.logger import offered_qos_yaml

            self._offered.add(topic)
            try:
                infos = self.node.get_publishers_info_by_topic(topic)
            except (RCLError, RuntimeError):   # shutting down: keep the subscription's QoS
                infos = None
            if infos:
                qos, type_hash = offered_qos_yaml(infos)
                self.logger.add_topic(topic, msg_type, qos=qos, type_hash=type_hash)
        self.write(topic, data, log_time_ns)

    def outputs(self, sent: Sequence[tuple[str, Any]], log_time_ns: int) -> None:
        """Log published messages: ``(topic, message)`` pairs, the message as the node
        published it (its serialised bytes, or a message object, serialised here)."""
        if self.logger is not None:
            for topic, msg in sent:
                self.write(topic, msg if isinstance(msg, bytes) else serialize_message(msg),
                           log_time_ns)

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Write one serialised message; a failure is counted and warned, never raised."""
        try:
            self.logger.write(topic, data, log_time_ns=log_time_ns)
        except (OSError, BagError) as exc:
            self.failed(f"write on {topic}", exc)

    def check(self) -> None:
        """A failure of the writer thread becomes the log error (the node's status ERROR)."""
        if self.logger is not None and self.logger.failed and self.error is None:
            self.failed("write", self.logger.error)

    def failed(self, what: str, exc: BaseException) -> None:
        """Count a failure and warn (throttled)."""
        self.counters["log_errors"] += 1
        self.error = f"{what}: {exc}"
        self.node.get_logger().warning(
            f"MCAP log {what} failed: {exc}; {self.counters['log_errors']} log errors so far",
            throttle_duration_sec=5.0)

    def flush(self) -> None:
        """Flush to disk (a failure counted)."""
        if self.logger is not None:
            try:
                self.logger.flush()
            except (OSError, BagError) as exc:
                self.failed("flush", exc)

    def status(self) -> dict[str, Any]:
        """The logger's counters for the node's status (empty when no log is open)."""
        if self.logger is None:
            return {}
        self.check()
        return dict(self.logger.counters())

    def close(self) -> str:
        """Finalise the log (summary, statistics, footer). Safe to call twice.

        Returns:
            One line saying what became of the log ("" when there was none). A log that
            cannot be finalised (disk full) is reported, never raised.
        """
        if self.logger is None:
            return ""
        log, self.logger = self.logger, None
        name = log.current_path
        log.close()          # never raises: a failure is in log.error
        if log.failed:
            self.error = self.error or log.error
            line = f"MCAP log {name} NOT finalised ({log.error}); {log.messages_on_disk} " \
                   f"messages reached disk before the failure, {log.lost} lost, " \
                   f"{log.dropped} dropped (recover the rest with `mcap recover`)"
        else:
            line = log.summary()
            if self.error is not None:
                line += f", but {self.counters['log_errors']} log errors (last: {self.error})"
        self._topics = set()
        self._offered = set()
        return line
