"""MCAP logging of a live node on top of :class:`spacecraft_fdi.bag.BagWriter`.

:class:`McapLogger` adds to the bag writer what a long-running process needs:

* **crash tolerance** — a chunk ends after ``chunk_size`` bytes of messages *or*
  ``flush_period_s`` of wall time, and is then handed to the OS (``flush``), so after SIGKILL
  every complete chunk is on disk and readable with a non-seeking reader
  (``mcap.reader.NonSeekingReader``; :func:`spacecraft_fdi.bag.read_bag` does this itself for a
  file without summary). Only the chunk in progress is lost.
* **size bound** — ``split_size_bytes`` > 0 splits into ``NAME_0.mcap``, ``NAME_1.mcap``, ...
  (each complete), ``max_files`` > 0 deletes the oldest parts beyond that many.
* **already-serialized input** — the node subscribes with ``raw=True`` and logs the exact CDR
  bytes it received; outputs are serialized once (``rclpy.serialization``).

Everything else (rosbag2 profile, complete ros2msg schemas, cdr channels, zstd chunks, summary,
statistics, message indexes, finalize on close) is the bag writer's.

Example:
    >>> from std_msgs.msg import String                                   # doctest: +SKIP
    >>> log = McapLogger(Path("out.mcap"))                                # doctest: +SKIP
    >>> log.add_topic("/note", String)                                    # doctest: +SKIP
    >>> log.write_msg("/note", String(data="hi"), log_time_ns=1)          # doctest: +SKIP
    >>> log.close()                                                       # doctest: +SKIP
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from spacecraft_fdi.bag import BagWriter, msgtype_of, sensor_qos_yaml
from spacecraft_fdi.errors import BagError


class McapLogger:
    """Write serialized ROS 2 messages to a (split) rosbag2-compatible MCAP file.

    Args:
        path: log file (parent directories are created). With ``split_size_bytes`` the files
            are ``<stem>_0.mcap``, ``<stem>_1.mcap``, ...
        split_size_bytes: start a new file when the current one reaches this size; 0 = never.
        max_files: keep at most this many split files (oldest deleted); 0 = keep all.
        chunk_size: end a chunk after this many bytes of messages (the SIGKILL loss bound).
        flush_period_s: also end a chunk after this much wall time with messages pending.
        compression: ``zstd``, ``lz4`` or ``none``.

    Raises:
        BagError: the file cannot be created, bad compression.
    """

    def __init__(self, path: Path, *, split_size_bytes: int = 0, max_files: int = 0,
                 chunk_size: int = 256 * 1024, flush_period_s: float = 2.0,
                 compression: str = "zstd") -> None:
        self.base = Path(path)
        self.max_files = int(max_files)
        self.chunk_size = int(chunk_size)
        self.flush_period_s = float(flush_period_s)
        max_bytes = int(split_size_bytes) if split_size_bytes > 0 else None
        # the bag writer's own chunk bound is a backstop; chunks normally end in _maybe_flush
        bag_chunk = 4 * self.chunk_size if max_bytes is None else min(4 * self.chunk_size,
                                                                      max_bytes // 4)
        self._bag = BagWriter(self.base, compression=compression,
                              chunk_size=max(bag_chunk, 1024), max_bytes=max_bytes)
        self._types: dict[str, str] = {}
        self.messages_written = 0
        self.bytes_written = 0
        self._pending = 0
        self._last_flush = time.monotonic()
        self._nfiles = 1

    @property
    def files(self) -> list[Path]:
        """Files written so far (existing ones; the last is being written)."""
        return [p for p in self._bag.paths if p.exists()]

    @property
    def current_path(self) -> Path:
        """The file being written."""
        return self._bag.paths[-1]

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._bag.closed

    def add_topic(self, topic: str, msg_type: type | str, *, reliable: bool = False,
                  depth: int = 10) -> None:
        """Declare a topic, its type (class or ``pkg/msg/Name``) and the QoS it was offered."""
        name = msg_type if isinstance(msg_type, str) else msgtype_of(msg_type)
        self._bag.add_topic(topic, name, qos=sensor_qos_yaml(reliable=reliable, depth=depth))
        self._types[topic] = name

    def write(self, topic: str, data: bytes, *, log_time_ns: int) -> None:
        """Append one serialized (CDR) message on a declared topic.

        Raises:
            BagError: undeclared topic, or the log is closed.
        """
        name = self._types.get(topic)
        if name is None:
            raise BagError(f"{self.base}: topic '{topic}' was not declared (add_topic)")
        self._bag.write_serialized(topic, name, data, int(log_time_ns))
        size = len(data)
        self.messages_written += 1
        self.bytes_written += size
        self._pending += size
        if len(self._bag.paths) != self._nfiles:
            self._nfiles = len(self._bag.paths)
            self._prune()
        if self._pending >= self.chunk_size:
            self.flush()

    def write_msg(self, topic: str, msg: Any, *, log_time_ns: int) -> None:
        """Serialize an rclpy message and append it."""
        from rclpy.serialization import serialize_message

        self.write(topic, serialize_message(msg), log_time_ns=log_time_ns)

    def flush(self) -> None:
        """End the chunk in progress and hand the bytes to the OS (survives SIGKILL)."""
        if self._bag.closed:
            return
        self._bag.flush()
        self._pending = 0
        self._last_flush = time.monotonic()

    def tick(self) -> None:
        """Time-based chunk end; call it from a timer so a quiet log still reaches disk."""
        if self._pending and time.monotonic() - self._last_flush >= self.flush_period_s:
            self.flush()

    def _prune(self) -> None:
        if self.max_files > 0:
            for old in self._bag.paths[:-self.max_files]:
                old.unlink(missing_ok=True)

    def close(self) -> None:
        """Finalize the file (summary, statistics, footer). Safe to call twice."""
        self._bag.close()
