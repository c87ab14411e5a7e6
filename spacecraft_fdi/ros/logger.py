# SPDX-License-Identifier: Apache-2.0
"""MCAP logging of a live node on top of :class:`spacecraft_fdi.bag.BagWriter`.

:class:`McapLogger` adds to the bag writer what a long-running process needs:

* **off the executor thread** — :meth:`McapLogger.write` only appends the (already serialized)
  message to a bounded queue (``queue_size`` messages) and returns; one writer thread does the
  MCAP encoding, compression and file I/O. The node's callbacks therefore never wait for the
  disk, and a reliable input stream at x50 is not slowed down by the log (the loss seen in
  issue 16: 2551 of 3000 samples received with logging on). A full queue drops the message and
  counts it (``dropped``), it never blocks the executor; ``dropped`` stays 0 in the documented
  lossless setup (tested, bench/RESULTS.md).
* **rosbag2 layout** — the log is one MCAP file, or, with ``directory``, a rosbag2 bag
  directory ``DIR/DIR_0.mcap``, ``DIR_1.mcap`` ... plus ``metadata.yaml``
  (:func:`log_target` decides from ``log_path`` and the split size), so ``ros2 bag play DIR``
  plays every part. Each channel carries the QoS its publishers offered
  (:func:`offered_qos_yaml`, from ``get_publishers_info_by_topic`` for inputs, the node's own
  profile for outputs) and the topic type hash, as ``ros2 bag record`` writes them.
* **crash tolerance** — a chunk ends after ``chunk_size`` bytes of messages *or*
  ``flush_period_s`` of wall time, and is then handed to the OS (``flush``), so after SIGKILL
  every complete chunk is on disk and readable with a non-seeking reader
  (``mcap.reader.NonSeekingReader``; :func:`spacecraft_fdi.bag.read_bag` does this itself for a
  file without summary). Only the chunk in progress (and the queue) is lost.
* **size bound** — ``split_size_bytes`` > 0 starts a new part past that size, ``max_files``
  > 0 deletes the oldest parts beyond that many (``metadata.yaml`` lists the kept ones).
* **never overwrites** an existing log unless ``overwrite``: :func:`log_target` picks the
  first free numbered name (``NAME-1.mcap``, ``NAME-2.mcap`` ... or ``DIR-1`` ...) and says so
  in :attr:`McapLogger.notice`, which the node logs.
* **failure is a state, not a crash** — a write, flush or finalize error (disk full,
  ``log_path:=/dev/full``, an unopenable split part) stops the log for good: the file is
  abandoned, :attr:`McapLogger.error` holds the reason, later messages are counted as
  ``lost``; the node keeps running and reports ERROR in its status. :meth:`McapLogger.summary`
  says the log's state at shutdown: how many messages reached disk (in flushed chunks or a
  finalized file), how many were dropped or lost.
* **already-serialized input** — the node subscribes with ``raw=True`` and logs the exact CDR
  bytes it received; outputs are serialized once (``rclpy.serialization``).

Everything else (rosbag2 profile, complete ros2msg schemas, cdr channels, zstd chunks, summary,
statistics, message indexes, the ``rosbag2`` metadata record, finalize on close) is the bag
writer's.

Example:
    >>> import tempfile
    >>> from std_msgs.msg import String
    >>> log = McapLogger(Path(tempfile.mkdtemp()) / "out.mcap")
    >>> log.add_topic("/note", String)
    >>> log.write_msg("/note", String(data="hi"), log_time_ns=1)
    >>> log.close()
    >>> log.messages_written, log.files[0].name
    (1, 'out.mcap')
"""

from __future__ import annotations

import re
import threading
import time
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path
from typing import Any

from spacecraft_fdi.bag import msgtype_of
from spacecraft_fdi.bag.writer import BagWriter, qos_profiles_yaml, sensor_qos_yaml
from spacecraft_fdi.errors import BagError

_MAX_NUMBERED = 10000
"""Numbered names tried before giving up (NAME-1 ... NAME-9999)."""


@dataclass(frozen=True)
class LogTarget:
    """Where a log goes.

    Attributes:
        path: the MCAP file, or the bag directory when ``directory``.
        directory: a rosbag2 bag directory (``path/<name>_<i>.mcap`` + ``metadata.yaml``).
        notice: one line for the node's log when the name differs from the one asked for
            (an existing log kept), else None.
    """

    path: Path
    directory: bool
    notice: str | None = None


def _is_existing_log(path: Path) -> bool:
    # a character device such as /dev/null or /dev/full is written as it is, never renamed
    return path.is_file() or path.is_dir()


def log_target(log_path: str | Path, *, split: bool, overwrite: bool) -> LogTarget:
    """Map the ``log_path`` parameter to a file or a bag directory and a free name.

    * ``split`` false and ``log_path`` not ending in ``/``: one MCAP file at ``log_path``.
    * ``split`` (``log_split_size_mb`` > 0), or ``log_path`` ending in ``/``: a rosbag2 bag
      directory; a ``.mcap`` suffix is dropped (``fdi_log.mcap`` -> ``fdi_log/`` holding
      ``fdi_log_0.mcap`` ...), as ``ros2 bag record -o fdi_log`` would name it.
    * An existing regular file or directory of that name is kept unless ``overwrite``: the
      log goes to ``NAME-1.mcap`` (``DIR-1``), ``NAME-2.mcap`` ..., the first free name.

    Raises:
        BagError: ``log_path`` is empty, or no free numbered name is left.
    """
    text = str(log_path)
    if not text.strip():
        raise BagError("log_path: empty")
    directory = split or text.endswith("/")
    path = Path(text).expanduser()
    if directory and path.suffix == ".mcap":
        path = path.with_suffix("")
    if overwrite or not _is_existing_log(path):
        return LogTarget(path, directory)
    stem, suffix = (path.name, "") if directory else (path.stem, path.suffix)
    base = re.sub(r"-\d+$", "", stem) if re.search(r"-\d+$", stem) else stem
    for k in range(1, _MAX_NUMBERED):
        candidate = path.with_name(f"{base}-{k}{suffix}")
        if not _is_existing_log(candidate):
            what = "bag directory" if directory else "file"
            return LogTarget(candidate, directory,
                             f"log_path {path} exists: logging to the {what} {candidate} "
                             f"instead (log_overwrite:=true replaces it)")
    raise BagError(f"log_path {path}: exists, and so do {base}-1 ... {base}-{_MAX_NUMBERED - 1}")


def _ns(duration: Any) -> int:
    return int(getattr(duration, "nanoseconds", duration))


def profile_dict(qos: Any, *, history: Any = None, depth: int | None = None) -> dict[str, Any]:
    """rosbag2's view of an rclpy ``QoSProfile`` (policies as rmw strings, durations in ns).

    ``history``/``depth`` override the profile's (DDS discovery reports ``unknown``/0).
    """
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        ReliabilityPolicy,
    )

    def name(enum: type[IntEnum], value: Any) -> str:
        try:
            return enum(int(value)).name.lower()
        except ValueError:
            return "unknown"

    return {
        "history": name(HistoryPolicy, qos.history if history is None else history),
        "depth": int(qos.depth if depth is None else depth),
        "reliability": name(ReliabilityPolicy, qos.reliability),
        "durability": name(DurabilityPolicy, qos.durability),
        "deadline": _ns(qos.deadline), "lifespan": _ns(qos.lifespan),
        "liveliness": name(LivelinessPolicy, qos.liveliness),
        "liveliness_lease_duration": _ns(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions)}


def offered_qos_yaml(endpoints: Iterable[Any]) -> tuple[str, str]:
    """``(offered_qos_profiles, topic_type_hash)`` of a topic's publishers as rosbag2 records
    them: one profile per publisher endpoint (``node.get_publishers_info_by_topic(topic)``,
    ``TopicEndpointInfo.qos_profile``; history ``unknown`` and depth 0, which DDS discovery
    does not carry) and the ``RIHS01_...`` type hash of the first endpoint that has one."""
    endpoints = list(endpoints)
    text = qos_profiles_yaml(profile_dict(e.qos_profile) for e in endpoints)
    hashes = [str(e.topic_type_hash) for e in endpoints
              if str(getattr(e, "topic_type_hash", "INVALID")) != "INVALID"]
    return text, (hashes[0] if hashes else "")


def own_qos_yaml(qos: Any, endpoints: Iterable[Any] = ()) -> tuple[str, str]:
    """``(offered_qos_profiles, topic_type_hash)`` of one of the node's own publishers: what
    DDS discovery reports for it (``endpoints``: its own entries of
    ``get_publishers_info_by_topic``) with the history and depth of its profile ``qos``, which
    discovery does not carry; the profile alone when discovery has not listed it yet."""
    endpoints = list(endpoints)
    if not endpoints:
        return qos_profiles_yaml([profile_dict(qos)]), ""
    text = qos_profiles_yaml(profile_dict(e.qos_profile, history=qos.history, depth=qos.depth)
                             for e in endpoints[:1])
    return text, offered_qos_yaml(endpoints)[1]


_STOP = object()


class McapLogger:
    """Write serialized ROS 2 messages to a rosbag2-compatible MCAP file or bag directory, from
    a writer thread fed through a bounded queue.

    Args:
        path: ``log_path`` as given (mapped by :func:`log_target`).
        split_size_bytes: start a new part when the current one reaches this size; 0 = never.
            A split log is always a bag directory.
        max_files: keep at most this many parts (oldest deleted); 0 = keep all.
        chunk_size: end a chunk after this many bytes of messages (the SIGKILL loss bound).
        flush_period_s: also end a chunk after this much wall time with messages pending.
        compression: ``zstd``, ``lz4`` or ``none``.
        overwrite: replace an existing log of that name instead of numbering.
        queue_size: messages the queue holds before :meth:`write` drops (and counts) them.

    Raises:
        BagError: the file or directory cannot be created, bad compression.
    """

    def __init__(self, path: str | Path, *, split_size_bytes: int = 0, max_files: int = 0,
                 chunk_size: int = 256 * 1024, flush_period_s: float = 2.0,
                 compression: str = "zstd", overwrite: bool = False,
                 queue_size: int = 100_000) -> None:
        if queue_size < 1:
            raise BagError(f"{path}: log queue_size must be >= 1, got {queue_size}")
        max_bytes = int(split_size_bytes) if split_size_bytes > 0 else None
        target = log_target(path, split=max_bytes is not None, overwrite=overwrite)
        self.target = target
        self.base = target.path
        self.notice = target.notice
        self.max_files = int(max_files)
        self.chunk_size = int(chunk_size)
        self.flush_period_s = float(flush_period_s)
        self.queue_size = int(queue_size)
        # the bag writer's own chunk bound is a backstop; chunks normally end in _maybe_flush
        bag_chunk = 4 * self.chunk_size if max_bytes is None else min(4 * self.chunk_size,
                                                                      max_bytes // 4)
        if target.directory and overwrite and target.path.is_dir():
            _remove_old_parts(target.path)
        self._bag = BagWriter(target.path, compression=compression,
                              chunk_size=max(bag_chunk, 1024), max_bytes=max_bytes,
                              directory=target.directory, max_files=self.max_files)
        self._types: dict[str, str] = {}
        self.messages_written = 0
        """Messages handed to the MCAP writer (in a chunk, flushed or not)."""
        self.messages_on_disk = 0
        """Messages in chunks handed to the OS (flushed) or in the finalized file."""
        self.bytes_written = 0
        self.dropped = 0
        """Messages refused because the queue was full (never blocks the caller)."""
        self.lost = 0
        """Messages not written because the log had failed."""
        self.error: str | None = None
        """Why the log failed (first error), or None."""
        self.max_queued = 0
        self._pending = 0
        self._last_flush = time.monotonic()
        self._queue: deque[Any] = deque()
        self._cond = threading.Condition()
        self._closing = False
        self._finalized = False
        self._thread = threading.Thread(target=self._run, name="mcap-log-writer", daemon=True)
        self._thread.start()

    # -- what the node reads -------------------------------------------------------------------
    @property
    def files(self) -> list[Path]:
        """Files of the log on disk (the last is being written)."""
        return [p for p in self._bag.files if p.exists()]

    @property
    def current_path(self) -> Path:
        """The file being written."""
        return self._bag.paths[-1]

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._bag.closed and not self._thread.is_alive()

    @property
    def failed(self) -> bool:
        """Whether a write error stopped the log."""
        return self.error is not None

    @property
    def queued(self) -> int:
        """Messages waiting in the queue."""
        return len(self._queue)

    def counters(self) -> dict[str, Any]:
        """The log's counters for the node status (``log_*``)."""
        return {"log_state": "FAILED" if self.failed else ("closed" if self._finalized
                                                          else "writing"),
                "log_messages": self.messages_written, "log_on_disk": self.messages_on_disk,
                "log_bytes": self.bytes_written, "log_queued": self.queued,
                "log_max_queued": self.max_queued, "log_dropped": self.dropped,
                "log_lost": self.lost, "log_file": str(self.current_path)}

    def summary(self) -> str:
        """One line on the log's state (for the node's shutdown message)."""
        where = self.base
        extra = ""
        if self.dropped or self.lost:
            extra = f"; {self.dropped} dropped (queue full), {self.lost} lost after the error"
        if self.failed:
            return (f"MCAP log {where} FAILED ({self.error}): {self.messages_on_disk} messages "
                    f"reached disk before the error{extra}")
        state = "finalised" if self._finalized else "not finalised"
        parts = len(self.files)
        files = f" in {parts} files" if self.target.directory else ""
        return f"MCAP log {where} {state}: {self.messages_on_disk} messages on disk{files}{extra}"

    # -- producer side (executor thread) -----------------------------------------------------
    def add_topic(self, topic: str, msg_type: type | str, *, qos: str | None = None,
                  type_hash: str = "", reliable: bool = False, depth: int = 10) -> None:
        """Declare a topic, its type (class or ``pkg/msg/Name``) and the QoS it was offered
        (``qos``: ``offered_qos_profiles`` YAML; without it a keep-last volatile profile from
        ``reliable``/``depth``). Raises BagError at once for an unknown type."""
        name = msg_type if isinstance(msg_type, str) else msgtype_of(msg_type)
        from spacecraft_fdi.bag.schema import ros2msg_schema

        ros2msg_schema(name)
        text = qos if qos is not None else sensor_qos_yaml(reliable=reliable, depth=depth)
        self._types[topic] = name
        self._put(("topic", topic, name, text, type_hash), control=True)

    def declared(self, topic: str) -> bool:
        """Whether :meth:`add_topic` was called for ``topic``."""
        return topic in self._types

    def write(self, topic: str, data: bytes, *, log_time_ns: int) -> None:
        """Queue one serialized (CDR) message on a declared topic; never blocks. A full
        queue drops it (``dropped``), a failed log counts it (``lost``).

        Raises:
            BagError: undeclared topic, or the log is closed.
        """
        name = self._types.get(topic)
        if name is None:
            raise BagError(f"{self.base}: topic '{topic}' was not declared (add_topic)")
        if self._closing:
            raise BagError(f"{self.base}: write to a closed log (topic '{topic}')")
        if self.error is not None:
            self.lost += 1
            return
        self._put((topic, name, bytes(data), int(log_time_ns)), control=False)

    def write_msg(self, topic: str, msg: Any, *, log_time_ns: int) -> None:
        """Serialize an rclpy message and queue it."""
        from rclpy.serialization import serialize_message

        self.write(topic, serialize_message(msg), log_time_ns=log_time_ns)

    def _put(self, item: Any, *, control: bool) -> None:
        with self._cond:
            if not control and len(self._queue) >= self.queue_size:
                self.dropped += 1
                return
            self._queue.append(item)
            n = len(self._queue)
            if n > self.max_queued:
                self.max_queued = n
            self._cond.notify()

    def flush(self) -> None:
        """Ask the writer thread to end the chunk in progress now (returns at once)."""
        self._put(("flush",), control=True)

    def tick(self) -> None:
        """Kept for callers of the synchronous logger: the writer thread flushes by itself."""

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Wait until the queue is empty and what it held is flushed (tests, shutdown)."""
        self.flush()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._cond:
                if not self._queue and not self._busy_item:
                    return True
            time.sleep(0.01)
        return False

    # -- writer thread -----------------------------------------------------------------------
    _busy_item = False

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._queue:
                    if self._closing:
                        return
                    wait = self.flush_period_s - (time.monotonic() - self._last_flush)
                    if self._pending and wait <= 0:
                        break
                    self._cond.wait(timeout=max(wait, 0.01) if self._pending else 0.5)
                batch = list(self._queue)
                self._queue.clear()
                self._busy_item = bool(batch)
            try:
                for item in batch:
                    if item is _STOP:
                        continue
                    self._handle(item)
                if self._pending and (self._pending >= self.chunk_size
                                      or time.monotonic() - self._last_flush
                                      >= self.flush_period_s):
                    self._flush_now()
            finally:
                self._busy_item = False

    def _handle(self, item: tuple[Any, ...]) -> None:
        kind = item[0]
        if kind == "topic":
            if self.error is None:
                _, topic, name, qos, type_hash = item
                self._guard(lambda: self._bag.add_topic(topic, name, qos=qos,
                                                        type_hash=type_hash))
            return
        if kind == "flush":
            if self._pending:
                self._flush_now()
            return
        topic, name, data, log_time_ns = item
        if self.error is not None:
            self.lost += 1
            return
        if self._guard(lambda: self._bag.write_serialized(topic, name, data, log_time_ns)):
            self.messages_written += 1
            self.bytes_written += len(data)
            self._pending += len(data)
            if self._pending >= self.chunk_size:
                self._flush_now()
        else:
            self.lost += 1

    def _flush_now(self) -> None:
        if self._guard(self._bag.flush):
            self.messages_on_disk = self.messages_written
        self._pending = 0
        self._last_flush = time.monotonic()

    def _guard(self, action: Any) -> bool:
        if self.error is not None:
            return False
        try:
            action()
            return True
        except (OSError, BagError) as exc:
            reason = getattr(exc, "strerror", None) or str(exc)
            self.error = f"{type(exc).__name__}: {reason}"
            self._bag.abandon()
            return False

    # -- closing -----------------------------------------------------------------------------
    def close(self, timeout: float = 30.0) -> None:
        """Write what is queued, finalize the file(s) (summary, statistics, footer,
        ``metadata.yaml``) and stop the writer thread. Never raises for a failed log (the
        state is in :attr:`error` and :meth:`summary`). Safe to call twice."""
        with self._cond:
            if self._closing:
                return
            self._closing = True
            self._queue.append(_STOP)
            self._cond.notify()
        self._thread.join(timeout)
        if self._thread.is_alive():          # pragma: no cover - a disk that hangs
            self.error = self.error or f"writer thread still busy after {timeout} s"
            return
        if self.error is None:
            try:
                self._bag.close()
                self.messages_on_disk = self.messages_written
                self._finalized = True
            except (OSError, BagError) as exc:
                reason = getattr(exc, "strerror", None) or str(exc)
                self.error = f"{type(exc).__name__}: {reason}"
                self._bag.abandon()
        else:
            self._bag.abandon()


def _remove_old_parts(directory: Path) -> None:
    """``log_overwrite`` on a bag directory: delete the parts and ``metadata.yaml`` a previous
    log left there (``<name>_<i>.mcap`` only; nothing else in the directory is touched)."""
    pattern = re.compile(re.escape(directory.name) + r"_\d+\.mcap$")
    for child in directory.iterdir():
        if child.is_file() and (pattern.match(child.name) or child.name == "metadata.yaml"):
            child.unlink()
