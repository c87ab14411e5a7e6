"""Read rosbag2 MCAP bags (ours, ``ros2 bag record`` or ``rosbags``) into ROS 2 messages.

``read_bag`` accepts a ``.mcap`` file, a rosbag2 directory (its ``metadata.yaml`` file list, or
every ``*.mcap`` in it), or a list of files (e.g. the parts ``NAME_0.mcap``, ``NAME_1.mcap`` of
a split bag); messages come in log-time order across files. A file without summary (a writer
killed with SIGKILL) is read sequentially up to its last complete record.
"""

from __future__ import annotations

import heapq
import struct
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from spacecraft_fdi.bag.schema import message_class
from spacecraft_fdi.errors import BagError


class BagMessage(NamedTuple):
    """One message: topic, type name (``pkg/msg/Type``), log time (ns), deserialised message
    (or the raw CDR bytes with ``deserialize=False``)."""

    topic: str
    msgtype: str
    log_time_ns: int
    message: Any


def bag_files(paths: str | Path | Sequence[str | Path]) -> list[Path]:
    """Resolve a file, a rosbag2 directory or a list of files to the MCAP files to read."""
    items = [paths] if isinstance(paths, (str, Path)) else list(paths)
    out: list[Path] = []
    for item in items:
        p = Path(item)
        if p.is_dir():
            meta = p / "metadata.yaml"
            files: list[Path] = []
            if meta.is_file():
                import yaml

                try:
                    info = yaml.safe_load(meta.read_text(encoding="utf-8"))
                    rel = info["rosbag2_bagfile_information"]["relative_file_paths"]
                    files = [p / r for r in rel]
                except (KeyError, TypeError, yaml.YAMLError):
                    files = []
            if not files:
                files = sorted(p.glob("*.mcap"))
            if not files:
                raise BagError(f"{p}: no .mcap files in the bag directory")
            out.extend(files)
        elif p.is_file():
            out.append(p)
        else:
            raise BagError(f"{p}: no such bag file or directory")
    return out


def _iter_file(path: Path, topics: frozenset[str] | None) -> Iterator[tuple[int, str, str, bytes]]:
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader, make_reader

    with open(path, "rb") as f:
        if f.read(8) != b"\x89MCAP0\r\n":
            raise BagError(f"{path}: not an MCAP file (bad magic)")
        f.seek(0)
        summary = None
        try:
            reader = make_reader(f)
            summary = reader.get_summary()
        except (McapError, ValueError, EOFError, struct.error):
            summary = None
        if summary is not None:
            for schema, channel, message in reader.iter_messages(
                    topics=list(topics) if topics is not None else None, log_time_order=True):
                _check(path, schema, channel)
                yield message.log_time, channel.topic, schema.name, message.data
            return
        # no summary (writer killed): sequential read up to the last complete record
        f.seek(0)
        rows = []
        try:
            for schema, channel, message in NonSeekingReader(f).iter_messages(
                    log_time_order=False):
                if topics is None or channel.topic in topics:
                    _check(path, schema, channel)
                    rows.append((message.log_time, channel.topic, schema.name, message.data))
        except BagError:
            raise
        except Exception:  # noqa: BLE001, S110 - the truncated tail of a killed writer
            pass
        rows.sort(key=lambda r: r[0])
        yield from rows


def _check(path: Path, schema: Any, channel: Any) -> None:
    if channel.message_encoding != "cdr":
        raise BagError(f"{path}: topic '{channel.topic}' has message encoding "
                       f"'{channel.message_encoding}', not cdr (not a ROS 2 bag?)")
    if schema is None:
        raise BagError(f"{path}: topic '{channel.topic}' has no schema (message type unknown)")


def read_bag(paths: str | Path | Sequence[str | Path], *, topics: Iterable[str] | None = None,
             deserialize: bool = True) -> Iterator[BagMessage]:
    """Yield the messages of a bag in log-time order.

    Args:
        paths: ``.mcap`` file, rosbag2 directory, or list of files (parts of a split bag).
        topics: Only these topics (default: all).
        deserialize: Deserialise with ``rclpy.serialization.deserialize_message`` (default);
            ``False`` yields the raw CDR bytes.

    Raises:
        BagError: missing file, not an MCAP/ROS 2 bag, or a message type with no Python class.
    """
    from rclpy.serialization import deserialize_message

    wanted = frozenset(topics) if topics is not None else None
    streams = [_iter_file(p, wanted) for p in bag_files(paths)]
    merged = streams[0] if len(streams) == 1 else heapq.merge(*streams, key=lambda r: r[0])
    for log_time, topic, msgtype, data in merged:
        if deserialize:
            try:
                msg = deserialize_message(data, message_class(msgtype))
            except BagError:
                raise
            except Exception as exc:  # noqa: BLE001 - rclpy raises plain exceptions
                raise BagError(f"topic '{topic}': cannot deserialise a {msgtype}: {exc}") from None
        else:
            msg = data
        yield BagMessage(topic, msgtype, log_time, msg)


def bag_topics(paths: str | Path | Sequence[str | Path]) -> dict[str, tuple[str, int]]:
    """Return ``{topic: (msgtype, message count)}`` of a bag (from the summary when present)."""
    from mcap.reader import make_reader

    out: dict[str, tuple[str, int]] = {}
    for path in bag_files(paths):
        with open(path, "rb") as f:
            summary = None
            try:
                summary = make_reader(f).get_summary()
            except Exception:  # noqa: BLE001, S110 - fall back to counting
                pass
        if summary is not None and summary.statistics is not None:
            counts = summary.statistics.channel_message_counts
            for cid, ch in summary.channels.items():
                msgtype = summary.schemas[ch.schema_id].name
                prev = out.get(ch.topic, (msgtype, 0))[1]
                out[ch.topic] = (msgtype, prev + counts.get(cid, 0))
        else:
            for m in read_bag(path, deserialize=False):
                prev = out.get(m.topic, (m.msgtype, 0))[1]
                out[m.topic] = (m.msgtype, prev + 1)
    return out
