"""rosbag2-compatible MCAP writer: profile ``ros2``, CDR messages, complete ros2msg schemas.

* Messages are serialised with ``rclpy.serialization.serialize_message``; ``log_time`` =
  ``publish_time`` = the time you pass (the message stamp, ns). Buffers are trimmed to the
  encoded length (rmw_fastrtps can return unused tail bytes after sequences, which strict
  readers such as rosbags refuse).
* Chunked, zstd (default) or lz4 compressed, with summary, message indexes and statistics.
* Incremental: open, ``write(...)`` any number of times, ``close()``; ``close()`` is idempotent
  and may be called from a signal handler that interrupted a ``write`` (the close then happens
  as soon as that write returns), so SIGINT/SIGTERM handlers can finalize the file.
* ``max_bytes`` bounds each file: the bag is split into ``NAME_0.mcap``, ``NAME_1.mcap``, ...
  (each a complete MCAP with its own schemas, channels and summary).
* After SIGKILL a file has no summary; every chunk written before the kill is still readable
  by a sequential reader (:func:`spacecraft_fdi.bag.read_bag` falls back to one). Messages
  still in the chunk being built are lost: call :meth:`BagWriter.flush` periodically, or use
  a small ``chunk_size``, to bound the loss.
"""

from __future__ import annotations

import struct
import threading
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

from spacecraft_fdi.bag.schema import cdr_length, has_sequence, msgtype_of, ros2msg_schema
from spacecraft_fdi.errors import BagError

_COMPRESSION = ("zstd", "lz4", "none")
_LEAN = True
"""Use the lean ``add_message`` (:func:`_make_writer`); ``False``: the plain mcap writer."""
_MSG_RECORD = struct.Struct("<BQHIQQ")   # opcode 0x05, record length, channel, seq, times
_LEAN_ATTRS = ("_Writer__statistics", "_Writer__chunk_builder", "_Writer__chunk_size",
               "_Writer__finalize_chunk")


def _make_writer(stream: BinaryIO, **kwargs: Any) -> Any:
    """An ``mcap.writer.Writer`` whose ``add_message`` appends the Message record to the
    chunk in one step (the library builds a record object and writes it field by field, a few
    microseconds a message). The file is byte-for-byte what the library writes (tested);
    if this mcap version lacks the internals it relies on, the plain library writer."""
    from mcap.records import MessageIndex
    from mcap.writer import Writer

    class _LeanWriter(Writer):
        def add_message(self, channel_id: int, log_time: int, data: bytes,
                        publish_time: int, sequence: int = 0) -> None:
            stats = self._Writer__statistics
            cb = self._Writer__chunk_builder
            if cb is None:
                super().add_message(channel_id, log_time, data, publish_time, sequence)
                return
            if stats.message_count == 0:
                stats.message_start_time = log_time
            elif log_time < stats.message_start_time:
                stats.message_start_time = log_time
            if log_time > stats.message_end_time:
                stats.message_end_time = log_time
            stats.channel_message_counts[channel_id] += 1
            stats.message_count += 1
            if cb.num_messages == 0:
                cb.message_start_time = log_time
            elif log_time < cb.message_start_time:
                cb.message_start_time = log_time
            if log_time > cb.message_end_time:
                cb.message_end_time = log_time
            buf = cb.record_writer._buffer
            index = cb.message_indices.get(channel_id)
            if not index:
                index = cb.message_indices[channel_id] = MessageIndex(channel_id=channel_id,
                                                                      records=[])
            index.records.append((log_time, buf.tell()))
            cb.num_messages += 1
            buf.write(_MSG_RECORD.pack(0x05, 22 + len(data), channel_id, sequence, log_time,
                                       publish_time))
            buf.write(data)
            if buf.tell() > self._Writer__chunk_size:
                self._Writer__finalize_chunk()

    writer = _LeanWriter(stream, **kwargs)
    cb = getattr(writer, "_Writer__chunk_builder", None)
    if (all(hasattr(writer, a) for a in _LEAN_ATTRS) and cb is not None
            and hasattr(cb, "record_writer") and hasattr(cb.record_writer, "_buffer")
            and hasattr(cb, "message_indices") and hasattr(cb, "num_messages")):
        return writer
    return Writer(stream, **kwargs)


def sensor_qos_yaml(*, reliable: bool = False, depth: int = 5) -> str:
    """rosbag2 ``offered_qos_profiles`` metadata for a keep-last, volatile publisher."""
    rel = "reliable" if reliable else "best_effort"
    never = "{sec: 9223372036, nsec: 854775807}"
    return (f"- history: keep_last\n  depth: {depth}\n  reliability: {rel}\n"
            f"  durability: volatile\n  deadline: {never}\n  lifespan: {never}\n"
            f"  liveliness: automatic\n  liveliness_lease_duration: {never}\n"
            f"  avoid_ros_namespace_conventions: false\n")


def serialize(msg: Any) -> tuple[str, bytes]:
    """``(msgtype, CDR bytes)`` of a message via ``rclpy.serialization.serialize_message``,
    trimmed to the encoded length (what :meth:`BagWriter.write` stores). Use it instead of a
    bare ``serialize_message`` before :meth:`BagWriter.write_serialized`."""
    from rclpy.serialization import serialize_message

    msgtype = msgtype_of(msg)
    data = serialize_message(msg)
    if has_sequence(msgtype):
        n = cdr_length(msgtype, data)
        if n < len(data):
            data = data[:n]
    return msgtype, data


class BagWriter:
    """Write ROS 2 messages to an MCAP file in the rosbag2 profile.

    Args:
        path: Output file (``.mcap``). With ``max_bytes`` the files are ``<stem>_<i>.mcap``.
        compression: ``"zstd"`` (default), ``"lz4"`` or ``"none"``.
        chunk_size: Bytes of uncompressed messages per chunk.
        max_bytes: Start a new file when the current one reaches this size (``None``: one file).
        overwrite: Replace existing files (default); otherwise refuse with :class:`BagError`.

    Example:
        >>> from geometry_msgs.msg import Vector3Stamped
        >>> import tempfile, os
        >>> path = os.path.join(tempfile.mkdtemp(), "t.mcap")
        >>> with BagWriter(path) as bag:
        ...     bag.write("/uv_sensor", Vector3Stamped(), 0)
        >>> bag.message_count
        1
    """

    def __init__(self, path: str | Path, *, compression: str = "zstd", chunk_size: int = 1 << 20,
                 max_bytes: int | None = None, overwrite: bool = True) -> None:
        from mcap.writer import CompressionType

        if compression not in _COMPRESSION:
            raise BagError(f"{path}: compression must be one of {_COMPRESSION}, "
                           f"got {compression!r}")
        if max_bytes is not None and max_bytes < 4096:
            raise BagError(f"{path}: max_bytes must be >= 4096, got {max_bytes}")
        self.path = Path(path)
        self._compression = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                             "none": CompressionType.NONE}[compression]
        self._chunk_size = chunk_size if max_bytes is None else min(chunk_size, max_bytes // 4)
        self._max_bytes = max_bytes
        self._overwrite = overwrite
        self._topics: dict[str, tuple[str, str]] = {}   # topic -> (msgtype, qos yaml)
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._writer: Any = None
        self._file: BinaryIO | None = None
        self._index = 0
        self._busy = False
        self._close_pending = False
        self._closed = False
        self._lock = threading.Lock()
        self.paths: list[Path] = []
        """Files written so far (one unless ``max_bytes`` split the bag)."""
        self.message_count = 0
        self._open_next()

    # -- files -------------------------------------------------------------------------------
    def _next_path(self) -> Path:
        if self._max_bytes is None:
            return self.path
        return self.path.with_name(f"{self.path.stem}_{self._index}{self.path.suffix or '.mcap'}")

    def _open_next(self) -> None:
        from mcap.writer import Writer

        path = self._next_path()
        if path.exists() and not self._overwrite:
            raise BagError(f"{path}: exists (overwrite=False)")
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._file = open(path, "wb")
        except OSError as exc:
            raise BagError(f"{path}: cannot write: {exc.strerror or exc}") from None
        self._writer = (_make_writer if _LEAN else Writer)(
            self._file, chunk_size=self._chunk_size, compression=self._compression,
            use_statistics=True, use_summary_offsets=True)
        self._writer.start(profile="ros2", library="spacecraft_fdi")
        self._channels, self._schemas = {}, {}
        self.paths.append(path)
        self._index += 1

    def _finish_file(self) -> None:
        if self._writer is not None:
            self._writer.finish()
            self._writer = None
        if self._file is not None:
            self._file.close()
            self._file = None

    # -- topics and messages -----------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, *, qos: str | None = None) -> None:
        """Declare a topic (optional: :meth:`write` declares it on first use).

        ``qos`` is the rosbag2 ``offered_qos_profiles`` YAML (default: sensor-data QoS).
        """
        known = self._topics.get(topic)
        if known is not None and known[0] != msgtype:
            raise BagError(f"{self.path}: topic '{topic}' already has type {known[0]}, "
                           f"not {msgtype}")
        ros2msg_schema(msgtype)  # fail early on unknown types
        self._topics[topic] = (msgtype, qos if qos is not None else sensor_qos_yaml())

    def _channel(self, topic: str) -> int:
        cid = self._channels.get(topic)
        if cid is not None:
            return cid
        msgtype, qos = self._topics[topic]
        sid = self._schemas.get(msgtype)
        if sid is None:
            sid = self._writer.register_schema(name=msgtype, encoding="ros2msg",
                                               data=ros2msg_schema(msgtype).encode())
            self._schemas[msgtype] = sid
        cid = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=sid,
                                            metadata={"offered_qos_profiles": qos})
        self._channels[topic] = cid
        return cid

    def write(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """Serialise ``msg`` (CDR) and write it on ``topic`` at ``log_time_ns`` (= publish time).

        Raises:
            BagError: the writer is closed, or the topic was declared with another type.
        """
        msgtype, data = serialize(msg)
        self.write_serialized(topic, msgtype, data, log_time_ns)

    def write_serialized(self, topic: str, msgtype: str, data: bytes, log_time_ns: int) -> None:
        """Write an already CDR-serialised message."""
        if self._closed:
            raise BagError(f"{self.path}: write to a closed bag (topic '{topic}')")
        known = self._topics.get(topic)
        if known is None:
            self.add_topic(topic, msgtype)
        elif known[0] != msgtype:
            raise BagError(f"{self.path}: topic '{topic}' has type {known[0]}, got a {msgtype}")
        self._busy = True
        try:
            with self._lock:
                if (self._max_bytes is not None and self._file is not None
                        and self._file.tell() >= self._max_bytes):
                    self._finish_file()
                    self._open_next()
                ns = int(log_time_ns)
                self._writer.add_message(self._channel(topic), log_time=ns, data=data,
                                         publish_time=ns, sequence=self.message_count)
                self.message_count += 1
        finally:
            self._busy = False
        if self._close_pending:
            self.close()

    def flush(self) -> None:
        """End the chunk in progress and flush it to the file (no fsync): everything written
        so far survives a SIGKILL. Call it periodically (e.g. once a second) for durability;
        each call costs some compression ratio. Idempotent (no messages since the last call:
        nothing is written); a no-op on a closed writer or when it interrupted a write.

        Raises:
            OSError: the file cannot be written (e.g. disk full).
        """
        if self._closed or self._busy:
            return
        with self._lock:
            writer = self._writer
            if writer is not None:
                if hasattr(writer, "flush"):
                    writer.flush()            # finishes the chunk, writes, flushes the stream
                else:                         # mcap versions without Writer.flush
                    writer._Writer__finalize_chunk()
            if self._file is not None:
                self._file.flush()

    # -- closing -----------------------------------------------------------------------------
    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    def close(self) -> None:
        """Finish the file (summary, statistics). Idempotent; safe from a signal handler."""
        if self._closed:
            return
        if self._busy:       # interrupted a write in this thread: finish after it
            self._close_pending = True
            return
        self._closed = True
        with self._lock:
            self._finish_file()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:  # noqa: BLE001, S110
            pass
