# SPDX-License-Identifier: Apache-2.0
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
* ``directory=True`` writes a **rosbag2 bag directory** as ``ros2 bag record -o DIR`` does:
  ``DIR/DIR_0.mcap``, ``DIR/DIR_1.mcap``, ... and ``DIR/metadata.yaml`` (format version 9, as
  rosbag2 Jazzy writes it: ``relative_file_paths`` listing every part, ``files`` with each
  part's start, duration and count, ``topics_with_message_count`` with each topic's
  ``offered_qos_profiles`` and ``type_description_hash``, ``ros_distro``). ``metadata.yaml`` is
  rewritten (atomically) whenever a part is finished, so after SIGKILL it lists the finished
  parts; ``max_files`` > 0 deletes the oldest parts beyond that many (and drops them from
  ``metadata.yaml``). ``ros2 bag play DIR`` plays every part; ``rosbags.rosbag2.Reader`` and
  :func:`spacecraft_fdi.bag.read_bag` read it.
* Every file carries what rosbag2_storage_mcap writes besides the messages: a Metadata record
  named ``rosbag2`` with ``ROS_DISTRO`` and ``serialized_metadata`` (the file's own metadata
  YAML; one record when the file is opened, the final one when it is finished, readers take
  the last), and each channel's ``offered_qos_profiles`` (YAML, :func:`qos_profiles_yaml`) and
  ``topic_type_hash`` (``RIHS01_...``, empty when unknown).
"""

from __future__ import annotations

import os
import struct
import threading
from collections.abc import Iterable, Mapping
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
            # the library's private state (checked by _LEAN_ATTRS below): mypy cannot see it
            stats = self._Writer__statistics  # type: ignore[attr-defined]
            cb = self._Writer__chunk_builder  # type: ignore[attr-defined]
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
            if buf.tell() > self._Writer__chunk_size:  # type: ignore[attr-defined]
                self._Writer__finalize_chunk()  # type: ignore[attr-defined]

    writer = _LeanWriter(stream, **kwargs)
    cb = getattr(writer, "_Writer__chunk_builder", None)
    if (all(hasattr(writer, a) for a in _LEAN_ATTRS) and cb is not None
            and hasattr(cb, "record_writer") and hasattr(cb.record_writer, "_buffer")
            and hasattr(cb, "message_indices") and hasattr(cb, "num_messages")):
        return writer
    return Writer(stream, **kwargs)


METADATA_VERSION = 9
"""rosbag2 bag format version written in ``metadata.yaml`` (Jazzy: QoS policies as strings)."""

DURATION_INFINITE_NS = 2**63 - 1
"""``RMW_DURATION_INFINITE`` in ns; rosbag2 writes it as ``{sec: 9223372036, nsec: 854775807}``."""

_QOS_KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan",
             "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions")
_QOS_TIMES = ("deadline", "lifespan", "liveliness_lease_duration")


def _qos_time(value: Any) -> tuple[int, int]:
    """``(sec, nsec)`` of a duration given as ns (int), ``(sec, nsec)`` or a mapping."""
    if isinstance(value, Mapping):
        return int(value["sec"]), int(value["nsec"])
    if isinstance(value, tuple):
        return int(value[0]), int(value[1])
    ns = int(value)
    return ns // 1_000_000_000, ns % 1_000_000_000


def qos_profiles_yaml(profiles: Iterable[Mapping[str, Any]]) -> str:
    """rosbag2 ``offered_qos_profiles`` text of a list of QoS profiles, as rosbag2 Jazzy
    serialises it (``rosbag2_storage/qos.cpp``, format version 9): a YAML sequence, one block
    map per publisher with the keys ``history depth reliability durability deadline lifespan
    liveliness liveliness_lease_duration avoid_ros_namespace_conventions``; policies as the
    rmw strings (``keep_last``, ``reliable``, ``transient_local``, ``automatic``, ``unknown``
    ...), durations as ``{sec, nsec}`` maps (``RMW_DURATION_INFINITE`` = 9223372036 s
    854775807 ns, 0/0 = unspecified). Durations may be given as ns, ``(sec, nsec)`` or maps.

    Raises:
        BagError: a profile lacks one of the keys.
    """
    lines: list[str] = []
    for profile in profiles:
        missing = [k for k in _QOS_KEYS if k not in profile]
        if missing:
            raise BagError(f"offered_qos_profiles: profile {dict(profile)!r} lacks {missing}")
        for i, key in enumerate(_QOS_KEYS):
            lead = "- " if i == 0 else "  "
            value = profile[key]
            if key in _QOS_TIMES:
                sec, nsec = _qos_time(value)
                lines += [f"{lead}{key}:", f"    sec: {sec}", f"    nsec: {nsec}"]
            elif key == "avoid_ros_namespace_conventions":
                lines.append(f"{lead}{key}: {'true' if value else 'false'}")
            else:
                lines.append(f"{lead}{key}: {value}")
    return "\n".join(lines)


def parse_qos_profiles(text: str) -> list[dict[str, Any]]:
    """The profiles of an ``offered_qos_profiles`` text (inverse of :func:`qos_profiles_yaml`;
    also reads the integer policies of format version 8 as they are)."""
    import yaml

    loaded = yaml.safe_load(text) if text.strip() else []
    return [dict(p) for p in (loaded or [])]


def sensor_qos_yaml(*, reliable: bool = False, depth: int = 5,
                    transient_local: bool = False) -> str:
    """rosbag2 ``offered_qos_profiles`` metadata for one keep-last publisher (volatile unless
    ``transient_local``), deadline/lifespan/lease infinite as DDS discovery reports them."""
    return qos_profiles_yaml([{
        "history": "keep_last", "depth": int(depth),
        "reliability": "reliable" if reliable else "best_effort",
        "durability": "transient_local" if transient_local else "volatile",
        "deadline": DURATION_INFINITE_NS, "lifespan": DURATION_INFINITE_NS,
        "liveliness": "automatic", "liveliness_lease_duration": DURATION_INFINITE_NS,
        "avoid_ros_namespace_conventions": False}])


def ros_distro() -> str:
    """``$ROS_DISTRO``, else ``jazzy`` (the distro this package targets)."""
    return os.environ.get("ROS_DISTRO", "").strip() or "jazzy"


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


class _FileStats:
    """Message counts and log-time span of one file (for ``metadata.yaml`` and the
    ``rosbag2`` metadata record)."""

    __slots__ = ("count", "end", "path", "start", "topics")

    def __init__(self, path: Path) -> None:
        self.path = path
        self.count = 0
        self.start = 0
        self.end = 0
        self.topics: dict[str, int] = {}

    def add(self, topic: str, ns: int) -> None:
        if self.count == 0 or ns < self.start:
            self.start = ns
        if ns > self.end or self.count == 0:
            self.end = ns
        self.count += 1
        self.topics[topic] = self.topics.get(topic, 0) + 1


class BagWriter:
    """Write ROS 2 messages to an MCAP file (or a rosbag2 bag directory) in the rosbag2 profile.

    Args:
        path: Output file (``.mcap``); with ``directory`` the bag directory. With ``max_bytes``
            the files are ``<stem>_<i>.mcap`` (directory: ``DIR/DIR_<i>.mcap``).
        compression: ``"zstd"`` (default), ``"lz4"`` or ``"none"``.
        chunk_size: Bytes of uncompressed messages per chunk.
        max_bytes: Start a new file when the current one reaches this size (``None``: one file).
        overwrite: Replace existing files (default); otherwise refuse with :class:`BagError`.
        directory: Write a rosbag2 bag directory with ``metadata.yaml`` (module docstring).
        max_files: Keep at most this many files, deleting the oldest (0 = all).
        distro: ``ROS_DISTRO`` recorded in the files and ``metadata.yaml`` (default
            :func:`ros_distro`).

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
                 max_bytes: int | None = None, overwrite: bool = True, directory: bool = False,
                 max_files: int = 0, distro: str | None = None) -> None:
        from mcap.writer import CompressionType

        if compression not in _COMPRESSION:
            raise BagError(f"{path}: compression must be one of {_COMPRESSION}, "
                           f"got {compression!r}")
        if max_bytes is not None and max_bytes < 4096:
            raise BagError(f"{path}: max_bytes must be >= 4096, got {max_bytes}")
        if max_files < 0:
            raise BagError(f"{path}: max_files must be >= 0, got {max_files}")
        self.path = Path(path)
        self.directory = bool(directory)
        self._compression = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                             "none": CompressionType.NONE}[compression]
        self._chunk_size = chunk_size if max_bytes is None else min(chunk_size, max_bytes // 4)
        self._max_bytes = max_bytes
        self._max_files = int(max_files)
        self._overwrite = overwrite
        self.distro = distro or ros_distro()
        self._topics: dict[str, tuple[str, str, str]] = {}  # topic -> (msgtype, qos, type hash)
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._writer: Any = None
        self._file: BinaryIO | None = None
        self._index = 0
        self._busy = False
        self._close_pending = False
        self._closed = False
        self._lock = threading.Lock()
        self._stats: list[_FileStats] = []     # one per file still on disk, oldest first
        self._current: _FileStats | None = None
        self.paths: list[Path] = []
        """Files written so far (one unless ``max_bytes`` split the bag); deleted ones too."""
        self.message_count = 0
        if self.directory:
            if self.path.exists() and not self.path.is_dir():
                raise BagError(f"{self.path}: exists and is not a directory (bag directory)")
            try:
                self.path.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise BagError(f"{self.path}: cannot create the bag directory: "
                               f"{exc.strerror or exc}") from None
        self._open_next()

    # -- files -------------------------------------------------------------------------------
    @property
    def metadata_path(self) -> Path | None:
        """``DIR/metadata.yaml`` of a bag directory, else None."""
        return self.path / "metadata.yaml" if self.directory else None

    @property
    def files(self) -> list[Path]:
        """The files of the bag still on disk (``max_files`` deletes the oldest), in order."""
        return [st.path for st in self._stats]

    def _next_path(self) -> Path:
        if self.directory:
            return self.path / f"{self.path.name}_{self._index}.mcap"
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
        self._current = _FileStats(path)
        self._stats.append(self._current)
        self._writer.add_metadata("rosbag2", self._record_metadata(self._current))
        for topic in self._topics:          # as rosbag2's split: every part has every topic
            self._channel(topic)
        self._prune()

    def _prune(self) -> None:
        if self._max_files > 0 and len(self._stats) > self._max_files:
            old, self._stats = self._stats[:-self._max_files], self._stats[-self._max_files:]
            for st in old:
                st.path.unlink(missing_ok=True)

    def _finish_file(self) -> None:
        try:
            if self._writer is not None:
                if self._current is not None:
                    self._writer.add_metadata("rosbag2", self._record_metadata(self._current))
                self._writer.finish()
                self._writer = None
        finally:
            if self._file is not None:
                file, self._file = self._file, None
                file.close()
        if self.directory:
            self.write_metadata_yaml()

    # -- rosbag2 metadata --------------------------------------------------------------------
    def metadata(self, files: list[_FileStats] | None = None) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` content (format version 9) of ``files``
        (default: every file still on disk)."""
        chosen = self._stats if files is None else files
        used = [st for st in chosen if st.count]
        start = min((st.start for st in used), default=0)
        end = max((st.end for st in used), default=0)
        counts: dict[str, int] = {}
        for st in chosen:
            for topic, n in st.topics.items():
                counts[topic] = counts.get(topic, 0) + n
        topics = []
        for topic, (msgtype, qos, type_hash) in self._topics.items():
            topics.append({"topic_metadata": {
                "name": topic, "type": msgtype, "serialization_format": "cdr",
                "offered_qos_profiles": parse_qos_profiles(qos),
                "type_description_hash": type_hash}, "message_count": counts.get(topic, 0)})
        root = self.path if self.directory else self.path.parent
        rel = [os.path.relpath(st.path, root) for st in chosen]
        return {
            "version": METADATA_VERSION, "storage_identifier": "mcap",
            "duration": {"nanoseconds": end - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": sum(st.count for st in chosen),
            "topics_with_message_count": topics,
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": rel,
            "files": [{"path": r, "starting_time": {"nanoseconds_since_epoch": st.start},
                       "duration": {"nanoseconds": st.end - st.start},
                       "message_count": st.count} for r, st in zip(rel, chosen)],
            "custom_data": None, "ros_distro": self.distro}

    def _record_metadata(self, st: _FileStats) -> dict[str, str]:
        import yaml

        text = yaml.safe_dump(self.metadata([st]), sort_keys=False, default_flow_style=False)
        return {"ROS_DISTRO": self.distro, "serialized_metadata": text}

    def write_metadata_yaml(self) -> None:
        """(Re)write ``DIR/metadata.yaml`` atomically (bag directories only).

        Raises:
            OSError: it cannot be written.
        """
        import yaml

        target = self.metadata_path
        if target is None:
            return
        text = yaml.safe_dump({"rosbag2_bagfile_information": self.metadata()},
                              sort_keys=False, default_flow_style=False)
        tmp = target.with_name(".metadata.yaml.tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(target)

    # -- topics and messages -----------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, *, qos: str | None = None,
                  type_hash: str = "") -> None:
        """Declare a topic (optional: :meth:`write` declares it on first use).

        ``qos`` is the rosbag2 ``offered_qos_profiles`` YAML (default: sensor-data QoS,
        :func:`sensor_qos_yaml`); ``type_hash`` the topic type's ``RIHS01_...`` hash. A topic
        declared again before its first message takes the new QoS.

        Raises:
            BagError: the topic already has another type, or the type is unknown.
        """
        known = self._topics.get(topic)
        if known is not None and known[0] != msgtype:
            raise BagError(f"{self.path}: topic '{topic}' already has type {known[0]}, "
                           f"not {msgtype}")
        ros2msg_schema(msgtype)  # fail early on unknown types
        if qos is not None:
            parse_qos_profiles(qos)  # fail early on malformed YAML
        self._topics[topic] = (msgtype, qos if qos is not None else sensor_qos_yaml(),
                               type_hash)

    def _channel(self, topic: str) -> int:
        cid = self._channels.get(topic)
        if cid is not None:
            return cid
        msgtype, qos, type_hash = self._topics[topic]
        sid = self._schemas.get(msgtype)
        if sid is None:
            sid = self._writer.register_schema(name=msgtype, encoding="ros2msg",
                                               data=ros2msg_schema(msgtype).encode())
            self._schemas[msgtype] = sid
        new_id: int = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=sid,
            metadata={"offered_qos_profiles": qos, "topic_type_hash": type_hash})
        self._channels[topic] = new_id
        return new_id

    def write(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """Serialise ``msg`` (CDR) and write it on ``topic`` at ``log_time_ns`` (= publish time).

        Raises:
            BagError: the writer is closed, or the topic was declared with another type.
        """
        msgtype, data = serialize(msg)
        self.write_serialized(topic, msgtype, data, log_time_ns)

    def write_serialized(self, topic: str, msgtype: str, data: bytes, log_time_ns: int) -> None:
        """Write an already CDR-serialised message.

        Raises:
            BagError: the writer is closed, or the topic was declared with another type.
            OSError: the file cannot be written (disk full).
        """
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
                assert self._current is not None   # set by _open_next
                self._current.add(topic, ns)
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
        """Finish the file (summary, statistics; ``metadata.yaml`` of a bag directory).
        Idempotent; safe from a signal handler.

        Raises:
            OSError: the file cannot be written (disk full); the writer is closed anyway.
        """
        if self._closed:
            return
        if self._busy:       # interrupted a write in this thread: finish after it
            self._close_pending = True
            return
        self._closed = True
        with self._lock:
            self._finish_file()

    def abandon(self) -> None:
        """Close the file without finishing it (after a write error: nothing more is
        written). Idempotent."""
        self._closed = True
        with self._lock:
            self._writer = None
            if self._file is not None:
                file, self._file = self._file, None
                try:
                    file.close()
                except OSError:
                    pass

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
