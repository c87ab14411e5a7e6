# SPDX-License-Identifier: Apache-2.0
"""Read rosbag2 MCAP bags (ours, ``ros2 bag record`` or ``rosbags``) into ROS 2 messages.

``read_bag`` accepts a ``.mcap`` file, a rosbag2 directory (its ``metadata.yaml`` file list, or
every ``*.mcap`` in it, sorted), or a list of files (e.g. the parts ``NAME_0.mcap``,
``NAME_1.mcap`` of a split bag); messages come in log-time order across files (ties: file
order).

Integrity (``crc_check=True``, the default): every chunk read is checked against its stored
CRC-32 of the uncompressed records, and the data and summary sections against theirs when the
writer stored them (a stored 0 means "none"); a mismatch, a chunk that does not decompress
(zstd/lz4) or a record that cannot be parsed raises :class:`~spacecraft_fdi.errors.BagError`
naming the file and the byte offset. An edited bag is an error, not a warning: its contents
are not what was recorded, and skipping the chunk would hide a hole in every stream it held
(``crc_check=False`` reads it anyway).

A file without summary (a writer killed with SIGKILL, a file cut short) is read sequentially
up to its last complete record, and, when the caller passes ``issues``, a ``truncated``
:class:`ReadIssue` says where it stops and what was read. ``issues`` also collects topics
whose log times go back in file order (``log_time_back``), and files of a rosbag2 directory
that ``metadata.yaml`` does not list or lists but that are missing.

The summary is an index, the data section the record (issue 23): the summary path reads the
chunks a walk over the data section's record heads finds, each length bounded by the file,
and checks the summary against them: a chunk index that names another offset, length,
compression, size or time range than its chunk, lists other channels than the chunk holds,
or misses a chunk (``chunk_index``), or Schema/Channel records that differ from the data
section's (``summary_channels``, e.g. two channels' topics swapped), make the file read from
the data section record by record, with the issue naming the chunk or channel. A chunk
with CRC 0 ("none", allowed) among chunks with one is a ``chunk_crc_missing`` issue.
Every size taken from the file is bounded before anything is allocated: record lengths by
the file (the summary section walked before the mcap library parses it), a chunk's output
by its header's uncompressed size (:func:`_decompress`: a frame stating another size is
refused, decompression streams in bounded blocks and stops one byte past the header's size),
that size by :data:`_MAX_CHUNK_BYTES`. The mcap library reads only the summary, never
messages (its decompression has no bound).

The loop over a chunk's records (:func:`_chunk_messages_python`) has a C twin (``_mcapc.c``,
an optional extension): when it is built and imports (:func:`mcap_native_available`) the C
scan reads every chunk, and hands the rest of a chunk to the Python loop at the first record
it leaves to it (a header cut short, a message on a channel that is an error, an argument of
an unusual type); otherwise the Python loop reads them all. Either way the rows, the result
and the errors are the same (test_bag_mcap_native.py compares them on real bags and on damaged
chunks).
"""

from __future__ import annotations

import heapq
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from functools import partial
from operator import itemgetter
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple, Protocol

from spacecraft_fdi import native
from spacecraft_fdi.bag.schema import message_class
from spacecraft_fdi.errors import BagError

MAGIC = b"\x89MCAP0\r\n"


class BagMessage(NamedTuple):
    """One message: topic, type name (``pkg/msg/Type``), log time (ns), deserialised message
    (or the raw CDR bytes with ``deserialize=False``)."""

    topic: str
    msgtype: str
    log_time_ns: int
    message: Any


@dataclass(frozen=True)
class ReadIssue:
    """Something wrong with a bag that does not stop it being read.

    ``kind``: ``truncated`` (no summary: read up to the last complete record),
    ``summary_unreadable`` (complete data section, summary or footer damaged: read
    sequentially),
    ``log_time_back`` (a topic's log times decrease in file order), ``unlisted_file`` (an
    ``.mcap`` in a rosbag2 directory that ``metadata.yaml`` does not list: read if it is a
    later part ``DIR_<i>.mcap``, else not),
    ``missing_file`` (listed but absent). ``message`` is the one-line text (names the file).
    """

    kind: str
    path: str
    message: str
    topic: str | None = None
    log_time_ns: int | None = None
    count: int = 1


def bag_files(paths: str | Path | Sequence[str | Path], *,
              issues: list[ReadIssue] | None = None) -> list[Path]:
    """Resolve a file, a rosbag2 directory or a list of files to the MCAP files to read.

    A directory: the files ``metadata.yaml`` lists (``relative_file_paths``, relative to the
    directory, or, as older rosbag2 wrote them, to its parent), then any part ``DIR_<i>.mcap``
    numbered after them (the part a killed writer had open: ``metadata.yaml`` is rewritten
    when a part is finished); other unlisted files are not read. Without ``metadata.yaml``,
    every ``*.mcap`` in it, sorted by name (``NAME_2.mcap`` before ``NAME_10.mcap``).

    Raises:
        BagError: no such file or directory, no MCAP file in a directory, a ``metadata.yaml``
            that is not UTF-8 YAML with a ``relative_file_paths`` list.
    """
    items = [paths] if isinstance(paths, (str, Path)) else list(paths)
    out: list[Path] = []
    for item in items:
        p = Path(item)
        if p.is_dir():
            meta = p / "metadata.yaml"
            files = (_listed_files(p, meta, issues) if meta.is_file()
                     else sorted(p.glob("*.mcap"), key=_natural_key))
            if not files:
                raise BagError(f"{p}: no .mcap files in the bag directory")
            out.extend(files)
        elif p.is_file():
            out.append(p)
        elif p.exists():
            raise BagError(f"{p}: not a regular file or directory (a device or pipe?)")
        else:
            raise BagError(f"{p}: no such bag file or directory")
    return out


def _natural_key(p: Path) -> tuple[Any, ...]:
    import re

    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.name))


def _listed_files(d: Path, meta: Path, issues: list[ReadIssue] | None) -> list[Path]:
    import yaml

    try:
        text = meta.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BagError(f"{meta}: not UTF-8 (byte {exc.start})") from None
    except OSError as exc:
        raise BagError(f"{meta}: cannot read: {exc.strerror or exc}") from None
    try:
        info = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise BagError(f"{meta}: not valid YAML{where}") from None
    rel = (info.get("rosbag2_bagfile_information") or {}).get("relative_file_paths") \
        if isinstance(info, dict) else None
    if not isinstance(rel, list) or not all(isinstance(r, str) for r in rel):
        raise BagError(f"{meta}: no rosbag2_bagfile_information.relative_file_paths list "
                       "(not a rosbag2 metadata file?)")
    files: list[Path] = []
    for r in rel:
        f = d / r
        if not f.is_file() and (d.parent / r).is_file():
            f = d.parent / r   # rosbag2 before Humble: paths relative to the parent
        if f.is_file():
            files.append(f)
        elif issues is not None:
            issues.append(ReadIssue("missing_file", str(d), f"{meta}: lists '{r}', which is "
                                    "missing (not read)"))
    # parts after the listed ones (DIR_<i>.mcap, i above every listed i): the part a killed
    # writer had open (metadata.yaml is rewritten when a part is finished): read them
    import re

    part = re.compile(rf"{re.escape(d.name)}_(\d+)\.mcap")
    listed = {f.resolve() for f in files}
    last = max((int(m.group(1)) for f in files if (m := part.fullmatch(f.name))), default=-1)
    for extra in sorted(d.glob("*.mcap"), key=_natural_key):
        if extra.resolve() in listed:
            continue
        m = part.fullmatch(extra.name)
        later = m is not None and int(m.group(1)) > last
        if later:
            files.append(extra)
        if issues is not None:
            what = ("read: the part in progress when the writer stopped?" if later
                    else "not read")
            issues.append(ReadIssue("unlisted_file", str(d), f"{extra}: not listed in "
                                    f"{meta.name} ({what})"))
    return files


# -- record layouts (https://mcap.dev/spec) ---------------------------------------------------
_CHUNK_HEAD = struct.Struct("<BQQQQII")
_MSG_HEAD = struct.Struct("<HIQQ")
_U64 = struct.Struct("<Q")
_U32 = struct.Struct("<I")
_U16 = struct.Struct("<H")
_FOOTER = struct.Struct("<BQQQI")
_OP_HEADER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x01, 0x03, 0x04, 0x05, 0x06
_OP_FOOTER, _OP_DATA_END, _OP_MESSAGE_INDEX = 0x02, 0x0F, 0x07

_MAX_CHUNK_BYTES = 1 << 32
"""Largest uncompressed chunk accepted (the mcap library's record size limit, 4 GiB)."""
Row = tuple[int, str, str, bytes, bytes]
"""``(log_time_ns, topic, msgtype, CDR data, schema data)``."""


def _iter_file(path: Path, topics: frozenset[str] | None, *, crc_check: bool = True,
               issues: list[ReadIssue] | None = None) -> Iterator[Row]:
    """The rows of one file in log-time order (ties: file order)."""
    try:
        f = open(path, "rb")
    except OSError as exc:
        raise BagError(f"{path}: cannot read: {exc.strerror or exc}") from None
    with f:
        if f.read(8) != MAGIC:
            raise BagError(f"{path}: not an MCAP file (bad magic)")
        tally = _CrcTally()
        found: list[ReadIssue] = []
        rows = _summary_rows(path, f, topics, crc_check, found, tally)
        if rows is None or rows is _UNCHUNKED:
            # no summary (writer killed, file cut), an unreadable one, one that the data
            # section contradicts (found says so), or no chunk: read the data section record
            # by record
            tally = _CrcTally()
            f.seek(0)
            rows = _sequential_rows(path, f.read(), topics, crc_check, issues,
                                    contradicted=bool(found) or rows is _UNCHUNKED,
                                    tally=tally)
    if issues is not None:
        issues.extend(found)
        tally.report(path, issues)
        _log_time_issues(path, rows, issues)
    rows.sort(key=itemgetter(0))
    yield from rows


class _CrcTally:
    """Chunks read with and without a stored CRC (0 = "none", allowed by the spec): one chunk
    without among chunks with one is what an edit that zeroes the CRC leaves (issue 23)."""

    def __init__(self) -> None:
        self.with_crc = 0
        self.without: list[int] = []

    def add(self, offset: int, crc: int) -> None:
        if crc:
            self.with_crc += 1
        else:
            self.without.append(offset)

    def report(self, path: Path, issues: list[ReadIssue]) -> None:
        if not (self.without and self.with_crc):
            return
        n = len(self.without)
        at = ", ".join(map(str, self.without[:5])) + (", ..." if n > 5 else "")
        issues.append(ReadIssue(
            "chunk_crc_missing", str(path),
            f"{path}: {n} of {n + self.with_crc} chunks have no CRC (stored 0), at byte(s) "
            f"{at}, while the others have one: their records are not checked (edited?)",
            count=n))


_UNCHUNKED: list[Row] = []
"""What :func:`_summary_rows` returns for a file with a summary but no chunk index (read
sequentially, with no issue: such a file is legal)."""


class _Contradiction(Exception):
    """The summary contradicts the data section (the message says where)."""


def _summary_rows(path: Path, f: BinaryIO, topics: frozenset[str] | None,
                  crc_check: bool, found: list[ReadIssue], tally: _CrcTally
                  ) -> list[Row] | None:
    """Rows (file order) of a file with a readable summary, or ``None`` without one (or
    when the data section contradicts it: then ``found`` gets the issue), or
    :data:`_UNCHUNKED`."""
    from mcap.reader import make_reader

    if not _summary_fits(f):
        return None
    try:
        f.seek(0)
        summary = make_reader(f).get_summary()
    except Exception:  # noqa: BLE001 - any failure: no usable summary (read sequentially)
        return None
    if summary is None:
        return None
    if crc_check:
        _check_section_crcs(path, f)
    try:
        rows = _fast_rows(path, f, summary, topics, crc_check, tally)
        if rows is None:
            return _UNCHUNKED
    except _Contradiction as exc:
        kind, text = exc.args
        found.append(ReadIssue(kind, str(path), f"{path}: {text}: read from the data section, "
                               "record by record"))
        return None
    return rows


def _summary_fits(f: BinaryIO) -> bool:
    """Whether the footer's summary section lies inside the file and each of its records
    fits in it (a walk over the record heads), so that the mcap library, which allocates
    what a record length says, never gets a length from the file that the file cannot
    hold. ``False``: read sequentially (``summary_unreadable``)."""
    size = f.seek(0, 2)
    fpos = size - 8 - _FOOTER.size
    if fpos < 8:
        return False
    f.seek(fpos)
    op, _len, start, _offsets, _crc = _FOOTER.unpack(f.read(_FOOTER.size))
    if op != _OP_FOOTER or start > fpos or (start and start < 8):
        return False
    pos = start or fpos
    while pos < fpos:
        f.seek(pos)
        head = f.read(9)
        if len(head) < 9:
            return False
        pos += 9 + _U64.unpack_from(head, 1)[0]
    return pos == fpos


def _check_section_crcs(path: Path, f: BinaryIO) -> None:
    """Check the summary CRC (footer) and the data section CRC (DataEnd) when stored."""
    size = f.seek(0, 2)
    fpos = size - 8 - _FOOTER.size
    if fpos < 8:
        return
    f.seek(fpos)
    op, _len, summary_start, _offsets, summary_crc = _FOOTER.unpack(f.read(_FOOTER.size))
    if op != _OP_FOOTER:
        return
    if summary_start > fpos:
        return       # a footer pointing past itself: the mcap library found no summary
    if summary_start and summary_crc:
        f.seek(summary_start)
        got = zlib.crc32(f.read(fpos + _FOOTER.size - 4 - summary_start))
        if got != summary_crc:
            raise BagError(f"{path}: summary section at byte {summary_start}: CRC mismatch "
                           f"(stored 0x{summary_crc:08x}, computed 0x{got:08x}): the file was "
                           "modified or damaged (--no-crc-check reads it anyway)")
    dpos = (summary_start or fpos) - 13
    if dpos < 8:
        return
    f.seek(dpos)
    head = f.read(13)
    if len(head) != 13 or head[0] != _OP_DATA_END:
        return
    data_crc = _U32.unpack_from(head, 9)[0]
    if not data_crc:
        return
    f.seek(0)
    got, left = 0, dpos
    while left > 0:
        block = f.read(min(left, 1 << 24))
        if not block:
            break
        got = zlib.crc32(block, got)
        left -= len(block)
    if got != data_crc:
        raise BagError(f"{path}: data section (bytes 0-{dpos}): CRC mismatch (stored "
                       f"0x{data_crc:08x}, computed 0x{got:08x}): the file was modified or "
                       "damaged (--no-crc-check reads it anyway)")


def _decompress(path: Path, offset: int, kind: str, data: bytes, size: int, crc: int,
                crc_check: bool) -> bytes:
    """A chunk's records, decompressed and (``crc_check``) checked against ``crc``.

    The chunk header's uncompressed ``size`` bounds the output before anything is allocated:
    a zstd/lz4 frame that states another size is refused without decompressing it, and the
    decompression streams in blocks of at most :data:`_BLOCK_BYTES` and stops one byte past
    ``size`` (zstandard's one-shot ``decompress`` trusts the frame's own size over
    ``max_output_size``, and lz4's has no bound: a 1 kB frame of 3 GiB of zeros took 3-6 GB
    before the length check, issue 23).
    """
    where = f"{path}: chunk at byte {offset}"
    if size > _MAX_CHUNK_BYTES:
        raise BagError(f"{where}: the header says {size} bytes uncompressed (more than "
                       f"{_MAX_CHUNK_BYTES}: corrupt)")
    if kind == "":
        recs = data
    elif kind in ("zstd", "lz4"):
        try:
            recs = _inflate(where, kind, data, size)
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - zstandard.ZstdError, lz4's RuntimeError
            raise BagError(f"{where}: corrupt {kind} data ({exc})") from None
    else:
        raise BagError(f"{where}: unsupported compression {kind!r}")
    if len(recs) != size:
        raise BagError(f"{where}: {len(recs)} bytes uncompressed, the chunk header says {size}")
    if crc_check and crc:
        got = zlib.crc32(recs)
        if got != crc:
            raise BagError(f"{where}: CRC mismatch (stored 0x{crc:08x}, computed 0x{got:08x}): "
                           "the file was modified or damaged (--no-crc-check reads it anyway)")
    return recs


_BLOCK_BYTES = 1 << 24
"""Largest block a chunk is decompressed in (16 MiB; chunks of our writer are 256 KiB)."""


def _inflate(where: str, kind: str, data: bytes, size: int) -> bytes:
    """At most ``size`` + 1 bytes of a zstd or lz4 frame, in bounded blocks (the caller
    compares the length with ``size``); :class:`BagError` when the frame states, or holds,
    more than ``size``."""
    read: Callable[[int], bytes]
    if kind == "zstd":
        import zstandard

        try:
            stated = zstandard.frame_content_size(data)
        except zstandard.ZstdError:
            stated = -1            # no frame header: the decompression says what is wrong
        reader = zstandard.ZstdDecompressor().stream_reader(data)
        read = reader.read
    else:
        import lz4.frame

        try:
            stated = int(lz4.frame.get_frame_info(data)["content_size"]) or -1
        except Exception:  # noqa: BLE001 - RuntimeError: the decompression says it again
            stated = -1
        dec = lz4.frame.LZ4FrameDecompressor()
        feed = [data]

        def read(n: int) -> bytes:
            if dec.eof:
                return b""
            chunk = feed.pop() if feed else b""
            return bytes(dec.decompress(chunk, max_length=n))
    if stated >= 0 and stated != size:
        raise BagError(f"{where}: the {kind} frame says {stated} bytes uncompressed, the "
                       f"chunk header says {size}: damaged or crafted (not decompressed)")
    parts: list[bytes] = []
    got = 0
    while got < size:
        block = read(min(size - got, _BLOCK_BYTES))
        if not block:
            break
        parts.append(block)
        got += len(block)
    if got >= size and read(1):
        raise BagError(f"{where}: the {kind} data holds more than the {size} bytes the chunk "
                       "header says (decompression stopped there): damaged or crafted")
    return parts[0] if len(parts) == 1 else b"".join(parts)


def _fast_rows(path: Path, f: BinaryIO, summary: Any, topics: frozenset[str] | None,
               crc_check: bool, tally: _CrcTally) -> list[Row] | None:
    """Every wanted message of a chunked file with summary (file order), read chunk by chunk
    with one tight loop per chunk (the mcap library builds several objects per message).

    The chunks read are the ones the data section holds (a walk over its record headers,
    :func:`_data_records`), not the ones the summary's chunk index says it holds: an index
    that names another offset, length, compression, size or time range than the chunk's own
    header, or misses a chunk, raises :class:`_Contradiction` (the caller reads the data
    section sequentially, with a ``chunk_index`` warning naming the chunk). A chunk is
    skipped only when its index lists no wanted channel *and* that list is the one of the
    MessageIndex records written after the chunk in the data section; Schema and Channel
    records met in the data section must be the summary's (else ``summary_channels``).

    Returns ``None`` only for a file without chunk index (the caller reads it sequentially:
    an unchunked file). A chunk that does not decompress, fails its CRC or whose records do
    not parse raises :class:`BagError` naming it; a message on a channel the summary lacks
    raises :class:`_Contradiction` (``summary_channels``). The mcap library's own reading is
    never used for messages: its decompression is unbounded (issue 23).
    """
    indexes = summary.chunk_indexes
    if not indexes:
        return None
    known = set(summary.channels)
    wanted, bad = _channel_tables(summary, topics)
    rows: list[Row] = []
    if not wanted and not bad:
        return rows
    check = _SummaryCheck(summary)
    size = f.seek(0, 2)
    f.seek(size - 8 - _FOOTER.size)
    end = _FOOTER.unpack(f.read(_FOOTER.size))[2] or size   # the summary's start
    walked = _data_records(path, f, min(end, size))
    _compare_index(indexes, walked)
    by_offset = {ci.chunk_start_offset: ci for ci in indexes}
    offset = 0
    try:
        for offset, length, op, idx in walked:
            f.seek(offset)
            if op != _OP_CHUNK:     # a Schema, Channel or Message record outside any chunk
                _scan(path, offset, f.read(length), wanted, bad, known, rows, check)
                continue
            buf = f.read(min(length, 1024))
            _op, _length, t0, t1, usize, crc, n = _CHUNK_HEAD.unpack_from(buf, 0)
            pos = _CHUNK_HEAD.size + n
            if pos + 8 > length:
                raise struct.error("the compression name runs past the chunk record")
            if pos + 8 > len(buf):
                buf += f.read(pos + 8 - len(buf))
            kind = buf[_CHUNK_HEAD.size:pos].decode("utf-8")
            rlen = _U64.unpack_from(buf, pos)[0]
            pos += 8
            if pos + rlen > length:
                raise struct.error("the records run past the chunk record")
            ci = by_offset[offset]
            said = (ci.compression, ci.uncompressed_size, ci.compressed_size,
                    ci.message_start_time, ci.message_end_time)
            if said != (kind, usize, rlen, t0, t1):
                raise _Contradiction("chunk_index", f"chunk at byte {offset}: its chunk index "
                                     f"says (compression, size, compressed size, start, end "
                                     f"time) {said}, its header {(kind, usize, rlen, t0, t1)}:"
                                     " the summary contradicts the data")
            listed = ci.message_index_offsets
            if listed and listed == idx and not any(c in wanted or c in bad for c in listed):
                continue
            if len(buf) < length:
                buf += f.read(length - len(buf))
            tally.add(offset, crc)
            recs = _decompress(path, offset, kind, buf[pos:pos + rlen], usize, crc, crc_check)
            before = len(rows)
            _scan(path, offset, recs, wanted, bad, known, rows, check)
            if listed and len(rows) > before:
                _check_listed(offset, listed, wanted, rows, before)
    except (BagError, _Contradiction):
        raise
    except (struct.error, UnicodeDecodeError) as exc:
        raise BagError(f"{path}: chunk at byte {offset}: malformed records ({exc})") from None
    except OSError as exc:
        raise BagError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return rows


def _scan(path: Path, offset: int, recs: bytes, wanted: dict[int, tuple[str, str, bytes]],
          bad: dict[int, tuple[Any, Any]], known: set[int], rows: list[Row],
          check: _SummaryCheck) -> None:
    """:func:`_chunk_messages` on the summary path: a record running past the end is a
    :class:`BagError`, a message on a channel the summary lacks a :class:`_Contradiction`."""
    if _chunk_messages(path, recs, wanted, bad, known, rows, check):
        return
    pos, end = 0, len(recs)
    while pos + 9 <= end:
        pos += 9 + _U64.unpack_from(recs, pos + 1)[0]
    if pos != end:
        raise BagError(f"{path}: chunk at byte {offset}: malformed records (a record runs "
                       "past the end of the chunk)")
    raise _Contradiction("summary_channels", f"chunk at byte {offset} holds messages on a "
                         "channel that the summary does not list: the summary contradicts the "
                         "data")


def _check_listed(offset: int, listed: dict[int, int],
                  wanted: dict[int, tuple[str, str, bytes]], rows: list[Row],
                  before: int) -> None:
    """Raise :class:`_Contradiction` when a chunk held messages on wanted topics that its
    index does not list (only checked when the index lists fewer wanted channels than
    there are)."""
    named = {wanted[c][0] for c in listed if c in wanted}
    if len(named) == len({t for t, *_r in wanted.values()}):
        return
    got = {r[1] for r in rows[before:]} - named
    if got:
        raise _Contradiction("chunk_index", f"chunk at byte {offset}: its chunk index "
                             f"lists channels {sorted(listed)}, but the chunk holds messages "
                             f"on {sorted(got)}: the summary contradicts the data")


class _SummaryCheck:
    """The registry of the chunk scan on the summary path: each Schema and Channel record
    met in the data section must be the summary's (:class:`_Contradiction`
    ``summary_channels`` otherwise: a summary whose channels were swapped or edited)."""

    def __init__(self, summary: Any) -> None:
        self.schemas = {sid: (sc.name, sc.encoding, bytes(sc.data))
                        for sid, sc in summary.schemas.items()}
        self.channels = {cid: (ch.schema_id, ch.topic, ch.message_encoding)
                         for cid, ch in summary.channels.items()}

    def add(self, op: int, body: bytes) -> None:
        if op == _OP_SCHEMA:
            sid = _U16.unpack_from(body, 0)[0]
            name, pos = _string(body, 2)
            enc, pos = _string(body, pos)
            n = _U32.unpack_from(body, pos)[0]
            sc = (name, enc, bytes(body[pos + 4:pos + 4 + n]))
            other = self.schemas.get(sid)
            if other is not None and other != sc:
                how = (f"'{name}' in the data section but '{other[0]}' in the summary"
                       if name != other[0] else "another text in the data section than in the "
                       "summary")
                raise _Contradiction("summary_channels", f"schema {sid} is {how}: the summary "
                                     "contradicts the data")
            return
        cid, sid = struct.unpack_from("<HH", body, 0)
        topic, pos = _string(body, 4)
        enc, pos = _string(body, pos)
        got = self.channels.get(cid)
        if got is not None and got != (sid, topic, enc):
            raise _Contradiction("summary_channels", f"channel {cid} is topic '{topic}' (schema "
                                 f"{sid}, {enc}) in the data section but topic '{got[1]}' "
                                 f"(schema {got[0]}, {got[2]}) in the summary: the summary "
                                 "contradicts the data")


_DataRecord = tuple[int, int, int, dict[int, int]]
"""``(offset, record length with its 9-byte head, opcode, {channel id: offset of its
MessageIndex record after the chunk})`` (the dict is empty but for chunks)."""


def _data_records(path: Path, f: BinaryIO, size: int) -> list[_DataRecord]:
    """The chunks of the data section, and the Schema, Channel and Message records outside
    them, from a walk over the record heads (opcode, length) from the magic to DataEnd (or
    to ``size``, the summary's start), each length bounded by ``size``; the MessageIndex
    records after a chunk are noted with it. :class:`_Contradiction` (``chunk_index``) when
    a record runs past ``size`` (the summary then describes a file that is not this one)."""
    out: list[_DataRecord] = []
    last: dict[int, int] | None = None
    pos = 8
    read, seek = f.read, f.seek
    while True:
        if pos == size:
            return out
        seek(pos)
        head = read(11)
        if len(head) < 9 or pos + 9 > size:
            raise _Contradiction("chunk_index", f"the data section ends inside a record head "
                                 f"at byte {pos} (the summary starts at byte {size})")
        op = head[0]
        length = 9 + _U64.unpack_from(head, 1)[0]
        if pos + length > size:
            raise _Contradiction("chunk_index", f"record at byte {pos} (opcode 0x{op:02x}) "
                                 f"says {length} bytes, past the end of the data section "
                                 f"(byte {size})")
        if op == _OP_DATA_END:
            return out
        if op == _OP_CHUNK:
            last = {}
            out.append((pos, length, op, last))
        elif op == _OP_MESSAGE_INDEX and last is not None and len(head) == 11:
            last[_U16.unpack_from(head, 9)[0]] = pos
        elif op in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE):
            out.append((pos, length, op, {}))
        pos += length


def _compare_index(indexes: Sequence[Any], walked: list[_DataRecord]) -> None:
    """:class:`_Contradiction` (``chunk_index``) naming the first chunk whose index entry
    is not the chunk the data section holds there (offset, length), or a chunk without
    an index entry."""
    chunks = {off: length for off, length, op, _i in walked if op == _OP_CHUNK}
    seen: set[int] = set()
    for ci in sorted(indexes, key=lambda c: c.chunk_start_offset):
        off = ci.chunk_start_offset
        if chunks.get(off) != ci.chunk_length:
            what = ("no chunk starts there" if off not in chunks else
                    f"the chunk there is {chunks[off]} bytes long")
            raise _Contradiction("chunk_index", f"the chunk index says a chunk of "
                                 f"{ci.chunk_length} bytes at byte {off}, but {what}: the "
                                 "summary contradicts the data")
        seen.add(off)
    missing = sorted(set(chunks) - seen)
    if missing:
        raise _Contradiction("chunk_index", f"chunk at byte {missing[0]} "
                             f"({len(missing)} chunk(s) in all) has no chunk index entry: "
                             "the summary contradicts the data")


def _channel_tables(summary: Any, topics: frozenset[str] | None
                    ) -> tuple[dict[int, tuple[str, str, bytes]], dict[int, tuple[Any, Any]]]:
    """``wanted`` (channel id -> topic, schema name, schema data: a CDR channel with its
    schema, on a topic asked for) and ``bad`` (channel id -> schema or ``None``, channel: the
    other channels asked for, checked (raise) at their first message, as the library path
    does) of a file's summary."""
    wanted: dict[int, tuple[str, str, bytes]] = {}
    bad: dict[int, tuple[Any, Any]] = {}
    for cid, ch in summary.channels.items():
        if topics is None or ch.topic in topics:
            schema = summary.schemas.get(ch.schema_id)
            if schema is None or ch.message_encoding != "cdr":
                bad[cid] = (schema, ch)
            else:
                wanted[cid] = (ch.topic, schema.name, schema.data)
    return wanted, bad


class _Sink(Protocol):
    """What the chunk scan hands the Schema and Channel records it meets (``add(op, body)``):
    the sequential reader's :class:`_Registry`, the summary path's :class:`_SummaryCheck`."""

    def add(self, op: int, body: bytes) -> None: ...


def _chunk_messages_python(path: Path, recs: bytes,
                           wanted: dict[int, tuple[str, str, bytes]],
                           bad: dict[int, tuple[Any, Any]], known: set[int] | None,
                           rows: list[Row], registry: _Sink | None, pos: int = 0) -> bool:
    """Append the wanted messages of one chunk's records to ``rows``; ``False`` if a record
    does not parse or names an unknown channel. ``registry`` (sequential reading) takes the
    Schema and Channel records found in the chunk. ``pos``: the record to start at (where the
    C scan stopped; 0 otherwise). The reference of the C twin (module docstring)."""
    unpack_msg = _MSG_HEAD.unpack_from
    unpack_u64 = _U64.unpack_from
    append = rows.append
    end = len(recs)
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
            elif known is not None and cid not in known:
                return False
        elif registry is not None and op in (_OP_SCHEMA, _OP_CHANNEL):
            registry.add(op, recs[start:pos])
    return pos == end


def _chunk_messages(path: Path, recs: bytes, wanted: dict[int, tuple[str, str, bytes]],
                    bad: dict[int, tuple[Any, Any]], known: set[int] | None,
                    rows: list[Row], registry: _Sink | None) -> bool:
    """:func:`_chunk_messages_python` by the C scan when the switch says so
    (``spacecraft_fdi/native``, asked once per chunk), which returns its result, or the offset
    of the record from which the Python loop does the rest of the chunk."""
    km = native.kernel("mcap", what="MCAP chunk scan")
    if km is None:
        return _chunk_messages_python(path, recs, wanted, bad, known, rows, registry)
    got = km.chunk_messages(recs, wanted, bad, known, rows, registry)
    if got is True or got is False:
        return got
    return _chunk_messages_python(path, recs, wanted, bad, known, rows, registry, got)


def mcap_native_available() -> bool:
    """Whether the C extension ``_mcapc`` was built and imports (then the chunk records are
    scanned by it, a twin of :func:`_chunk_messages_python`: module docstring)."""
    return native.built("mcap") is not None




class _Registry:
    """Schemas and channels met while reading sequentially; fills ``wanted`` and ``bad`` as
    :func:`_fast_rows` does from the summary."""

    def __init__(self, path: Path, topics: frozenset[str] | None) -> None:
        self.path, self.topics = path, topics
        self.schemas: dict[int, tuple[str, bytes]] = {}
        self.wanted: dict[int, tuple[str, str, bytes]] = {}
        self.bad: dict[int, tuple[Any, Any]] = {}

    def add(self, op: int, body: bytes) -> None:
        if op == _OP_SCHEMA:
            sid = _U16.unpack_from(body, 0)[0]
            name, pos = _string(body, 2)
            _enc, pos = _string(body, pos)
            n = _U32.unpack_from(body, pos)[0]
            self.schemas[sid] = (name, body[pos + 4:pos + 4 + n])
            return
        cid, sid = struct.unpack_from("<HH", body, 0)
        topic, pos = _string(body, 4)
        encoding, pos = _string(body, pos)
        if self.topics is not None and topic not in self.topics:
            return
        schema = self.schemas.get(sid)
        if schema is None or encoding != "cdr":
            self.bad[cid] = (None if schema is None else _Named(*schema),
                             _Channel(topic, encoding))
        else:
            self.wanted[cid] = (topic, schema[0], schema[1])


class _Named(NamedTuple):
    name: str
    data: bytes


class _Channel(NamedTuple):
    topic: str
    message_encoding: str


def _string(buf: bytes, pos: int) -> tuple[str, int]:
    n = _U32.unpack_from(buf, pos)[0]
    end = pos + 4 + n
    if end > len(buf):
        raise struct.error("string runs past the record")
    return buf[pos + 4:end].decode("utf-8"), end


def _sequential_rows(path: Path, data: bytes, topics: frozenset[str] | None, crc_check: bool,
                     issues: list[ReadIssue] | None, *, contradicted: bool = False,
                     tally: _CrcTally | None = None) -> list[Row]:
    """Rows (file order) of a file read record by record, up to the last complete one.
    ``contradicted``: the file has a summary that the data section contradicts (already
    reported): no ``summary_unreadable`` issue when the data section is complete."""
    reg = _Registry(path, topics)
    rows: list[Row] = []
    n = len(data)
    pos = 8
    stop = ""   # why reading stopped before DataEnd ("" = it reached DataEnd)
    header = False
    while True:
        if pos + 9 > n:
            stop = "file ends" if pos == n else "incomplete record"
            break
        op = data[pos]
        end = pos + 9 + _U64.unpack_from(data, pos + 1)[0]
        if end > n:
            stop = "incomplete record"
            break
        if not header:
            if op != _OP_HEADER:
                raise BagError(f"{path}: not an MCAP file (no header record after the magic)")
            header = True
        body = data[pos + 9:end]
        try:
            if op in (_OP_SCHEMA, _OP_CHANNEL):
                reg.add(op, body)
            elif op == _OP_MESSAGE:
                cid, _seq, log_time, _pub = _MSG_HEAD.unpack_from(body, 0)
                item = reg.wanted.get(cid)
                if item is not None:
                    rows.append((log_time, item[0], item[1], body[22:], item[2]))
                elif cid in reg.bad:
                    _check(path, *reg.bad[cid])
            elif op == _OP_CHUNK:
                _t0, _t1, size, crc = struct.unpack_from("<QQQI", body, 0)
                kind, p = _string(body, 28)
                rlen = _U64.unpack_from(body, p)[0]
                if p + 8 + rlen > len(body):
                    raise struct.error("the records run past the chunk record")
                if tally is not None:
                    tally.add(pos, crc)
                recs = _decompress(path, pos, kind, body[p + 8:p + 8 + rlen], size, crc,
                                   crc_check)
                if not _chunk_messages(path, recs, reg.wanted, reg.bad, None, rows, reg):
                    raise struct.error("a record runs past the chunk")
            elif op == _OP_DATA_END:
                dcrc = _U32.unpack_from(body, 0)[0]
                if crc_check and dcrc and zlib.crc32(memoryview(data)[:pos]) != dcrc:
                    raise BagError(f"{path}: data section (bytes 0-{pos}): CRC mismatch: the "
                                   "file was modified or damaged (--no-crc-check reads it "
                                   "anyway)")
                break
        except (struct.error, UnicodeDecodeError) as exc:
            if op == _OP_CHUNK:
                raise BagError(f"{path}: chunk at byte {pos}: malformed records ({exc})"
                               ) from None
            raise BagError(f"{path}: record at byte {pos} (opcode 0x{op:02x}) is malformed "
                           f"({exc})") from None
        pos = end
    if not header:
        raise BagError(f"{path}: not an MCAP file (ends at byte {n}, before its header record)")
    if issues is not None and (stop or not contradicted):
        last = max((r[0] for r in rows), default=None)
        tail = "" if last is None else f", the last logged at {last * 1e-9:.3f} s"
        if stop:
            text = (f"{path}: truncated at byte {pos} of {n} ({stop}; no summary: the writer "
                    f"was killed, or the file was cut or damaged): {len(rows)} messages "
                    f"read{tail}; anything later is lost")
        else:
            text = (f"{path}: summary or footer unreadable (damaged?): read sequentially to "
                    f"the end of its data, {len(rows)} messages{tail}")
        issues.append(ReadIssue("truncated" if stop else "summary_unreadable", str(path),
                                text, log_time_ns=last))
    return rows


def _log_time_issues(path: Path, rows: list[Row], issues: list[ReadIssue]) -> None:
    """A ``log_time_back`` issue for each topic whose log times decrease in file order."""
    if len(rows) < 2:
        return
    import numpy as np

    lt = np.fromiter(map(itemgetter(0), rows), dtype=np.uint64, count=len(rows))
    if not np.any(lt[1:] < lt[:-1]):
        return
    last: dict[str, int] = {}
    back: dict[str, list[int]] = {}
    for t, topic, *_rest in rows:
        prev = last.get(topic)
        if prev is not None and t < prev:
            back.setdefault(topic, []).append(t)
        last[topic] = t if prev is None else max(prev, t)
    for topic, times in back.items():
        issues.append(ReadIssue(
            "log_time_back", str(path),
            f"{path}: topic '{topic}': log time goes back {len(times)} times in file order "
            f"(first to {times[0] * 1e-9:.3f} s): replayed in log-time order, not as recorded",
            topic=topic, log_time_ns=times[0], count=len(times)))


def _check(path: Path, schema: Any, channel: Any) -> None:
    if channel.message_encoding != "cdr":
        raise BagError(f"{path}: topic '{channel.topic}' has message encoding "
                       f"'{channel.message_encoding}', not cdr (not a ROS 2 bag?)")
    if schema is None:
        raise BagError(f"{path}: topic '{channel.topic}' has no schema (message type unknown)")


def _merged(paths: str | Path | Sequence[str | Path], topics: Iterable[str] | None,
            crc_check: bool, issues: list[ReadIssue] | None) -> Iterator[Row]:
    wanted = frozenset(topics) if topics is not None else None
    streams = [_iter_file(p, wanted, crc_check=crc_check, issues=issues)
               for p in bag_files(paths, issues=issues)]
    return streams[0] if len(streams) == 1 else heapq.merge(*streams, key=itemgetter(0))


def read_bag(paths: str | Path | Sequence[str | Path], *, topics: Iterable[str] | None = None,
             deserialize: bool = True, crc_check: bool = True) -> Iterator[BagMessage]:
    """Yield the messages of a bag in log-time order.

    Args:
        paths: ``.mcap`` file, rosbag2 directory, or list of files (parts of a split bag).
        topics: Only these topics (default: all).
        deserialize: Deserialise with ``rclpy.serialization.deserialize_message`` (default);
            ``False`` yields the raw CDR bytes.
        crc_check: Check chunk (and stored data/summary) CRCs (default).

    Raises:
        BagError: missing file, not an MCAP/ROS 2 bag, a CRC mismatch, a corrupt chunk, or a
            message type with no Python class.
    """
    from rclpy.serialization import deserialize_message

    for log_time, topic, msgtype, data, _schema in _merged(paths, topics, crc_check, None):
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


_raw_message: Callable[[Row], RawMessage] = partial(tuple.__new__, RawMessage)


def read_bag_raw(paths: str | Path | Sequence[str | Path], *,
                 topics: Iterable[str] | None = None, crc_check: bool = True,
                 issues: list[ReadIssue] | None = None) -> Iterator[RawMessage]:
    """Yield the undecoded messages of a bag in log-time order (as :func:`read_bag` with
    ``deserialize=False``, plus each channel's schema text: what a fast decoder checks
    before it trusts its hard-coded layout).

    ``issues``: a list that receives a :class:`ReadIssue` for each non-fatal problem
    (truncated file, log time going back, unlisted or missing files of a directory).

    Raises:
        BagError: missing file, not an MCAP/ROS 2 bag, a CRC mismatch, a corrupt chunk.
    """
    # RawMessage(*row) without the Python-level namedtuple __new__ (rows are 5-tuples)
    yield from map(_raw_message, _merged(paths, topics, crc_check, issues))


def bag_topics(paths: str | Path | Sequence[str | Path]) -> dict[str, tuple[str, int]]:
    """Return ``{topic: (msgtype, message count)}`` of a bag (from the summary when present)."""
    from mcap.reader import make_reader

    out: dict[str, tuple[str, int]] = {}
    for path in bag_files(paths):
        with open(path, "rb") as f:
            summary = None
            try:
                if _summary_fits(f):
                    f.seek(0)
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
