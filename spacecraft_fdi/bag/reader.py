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
from operator import itemgetter
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple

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


def _iter_file(path: Path, topics: frozenset[str] | None
               ) -> Iterator[tuple[int, str, str, bytes, bytes]]:
    """``(log_time, topic, msgtype, data, schema data)`` of one file in log-time order."""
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
            rows = _fast_rows(path, f, summary, topics)
            if rows is not None:
                yield from rows
                return
            for schema, channel, message in reader.iter_messages(
                    topics=list(topics) if topics is not None else None, log_time_order=True):
                _check(path, schema, channel)
                yield message.log_time, channel.topic, schema.name, message.data, schema.data
            return
        # no summary (writer killed): sequential read up to the last complete record
        f.seek(0)
        rows = []
        try:
            for schema, channel, message in NonSeekingReader(f).iter_messages(
                    log_time_order=False):
                if topics is None or channel.topic in topics:
                    _check(path, schema, channel)
                    rows.append((message.log_time, channel.topic, schema.name, message.data,
                                 schema.data))
        except BagError:
            raise
        except Exception:  # noqa: BLE001, S110 - the truncated tail of a killed writer
            pass
        rows.sort(key=lambda r: r[0])
        yield from rows


_CHUNK_HEAD = struct.Struct("<BQQQQII")
_MSG_HEAD = struct.Struct("<HIQQ")
_U64 = struct.Struct("<Q")
_OP_MESSAGE = 0x05


def _decompress(kind: str, data: bytes, size: int) -> bytes | None:
    if kind == "":
        return data
    if kind == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if kind == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    return None


def _fast_rows(path: Path, f: BinaryIO, summary: Any, topics: frozenset[str] | None
               ) -> list[tuple[int, str, str, bytes, bytes]] | None:
    """Every wanted message of a chunked file with summary, read chunk by chunk with one
    tight loop per chunk (the mcap library builds several objects per message).

    Same order as ``iter_messages(log_time_order=True)``: log time, then file position.
    Returns ``None`` (caller uses the mcap library) for anything unusual: no chunk index,
    a message on a channel the summary lacks, unknown compression, a malformed chunk.
    """
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    if not chunks:
        return None
    known = set(summary.channels)
    wanted: dict[int, tuple[str, str, bytes]] = {}
    bad: dict[int, tuple[Any, Any]] = {}   # checked (raise) at their first message, as the
    for cid, ch in summary.channels.items():   # library path does
        if topics is None or ch.topic in topics:
            schema = summary.schemas.get(ch.schema_id)
            if schema is None or ch.message_encoding != "cdr":
                bad[cid] = (schema, ch)
            else:
                wanted[cid] = (ch.topic, schema.name, schema.data)
    rows: list[tuple[int, str, str, bytes, bytes]] = []
    if not wanted and not bad:
        return rows
    unpack_msg = _MSG_HEAD.unpack_from
    unpack_u64 = _U64.unpack_from
    append = rows.append
    try:
        for ci in chunks:
            offsets = ci.message_index_offsets
            if offsets and not any(cid in wanted or cid in bad for cid in offsets):
                continue
            f.seek(ci.chunk_start_offset)
            buf = f.read(ci.chunk_length)
            op, _length, _t0, _t1, size, _crc, n = _CHUNK_HEAD.unpack_from(buf, 0)
            if op != 0x06:
                return None
            pos = _CHUNK_HEAD.size
            kind = buf[pos:pos + n].decode("utf-8")
            pos += n
            rlen = unpack_u64(buf, pos)[0]
            pos += 8
            if pos + rlen > len(buf):
                return None
            recs = _decompress(kind, buf[pos:pos + rlen], size)
            if recs is None or len(recs) != size:
                return None
            pos, end = 0, len(recs)
            while pos < end:
                op = recs[pos]
                start = pos + 9
                pos = start + unpack_u64(recs, pos + 1)[0]
                if op == _OP_MESSAGE:
                    cid, _seq, log_time, _pub = unpack_msg(recs, start)
                    item = wanted.get(cid)
                    if item is not None:
                        append((log_time, item[0], item[1], recs[start + 22:pos], item[2]))
                    elif cid in bad:
                        _check(path, *bad[cid])
                    elif cid not in known:
                        return None
            if pos != end:
                return None
    except BagError:
        raise
    except (struct.error, ValueError, OSError, ImportError):
        return None
    except Exception:  # noqa: BLE001 - zstandard/lz4 errors: let the mcap library report
        return None
    rows.sort(key=itemgetter(0))
    return rows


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
    for log_time, topic, msgtype, data, _schema in merged:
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


class RawMessage(NamedTuple):
    """One undecoded message: topic, type name, log time (ns), CDR bytes, and the channel's
    schema text as stored in the bag (ros2msg, bytes)."""

    log_time_ns: int
    topic: str
    msgtype: str
    data: bytes
    schema: bytes


def read_bag_raw(paths: str | Path | Sequence[str | Path], *,
                 topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
    """Yield the undecoded messages of a bag in log-time order (as :func:`read_bag` with
    ``deserialize=False``, plus each channel's schema text: what a fast decoder checks
    before it trusts its hard-coded layout).

    Raises:
        BagError: missing file, not an MCAP/ROS 2 bag.
    """
    wanted = frozenset(topics) if topics is not None else None
    streams = [_iter_file(p, wanted) for p in bag_files(paths)]
    merged = streams[0] if len(streams) == 1 else heapq.merge(*streams, key=lambda r: r[0])
    for row in merged:
        yield RawMessage(*row)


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
