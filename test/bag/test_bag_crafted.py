# SPDX-License-Identifier: Apache-2.0
"""Bags crafted against the reader and the decoders (issue 23; ``docs/fault-catalogue.md``,
"Issue 23: bags").

* finding 4, strict decoding: bytes that are not one whole message of the declared type (an
  Imu under a Vector3Stamped channel, bytes appended to a JointState, a JointState cut
  short) and JointStates that name a joint twice are skipped and counted per topic with
  the reason, never decoded into values; rclpy's own serialisation of every supported type
  (and more) is whole;
* finding 7 (and 9, sizes): a zstd or lz4 chunk holding far more than its header says stops
  at the header's size (checked with tracemalloc: no large allocation); a chunk index, a
  chunk record or a summary record claiming 2^40 bytes is a warning or a one-line error,
  never a MemoryError;
* finding 8: a chunk index that contradicts its chunk (other channels, another offset,
  another time range) is a ``chunk_index`` warning naming the chunk, and every chunk is
  read (no sample gap); a summary whose channels contradict the data section's
  (``summary_channels``) is read from the data section;
* finding 10: a chunk with CRC 0 among chunks with a CRC is a ``chunk_crc_missing`` warning.

Bags are written by ``BagWriter`` from simulator samples and edited in place (the summary
CRC recomputed, as an editor who knows the format would), or built record by record with
the mcap library's record classes (the bombs).
"""

from __future__ import annotations

import json
import random
import re
import struct
import tracemalloc
import zlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from spacecraft_fdi.bag import BagWriter, cdr
from spacecraft_fdi.bag.samples import read_bag_checked, read_bag_samples
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import BagError, MessageError
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.ros.convert import sample_to_msg

TOPICS = dict(load_interface().topics)
T0 = 1_700_000_000 * 10**9  # epoch-like stamps (ns)
MAGIC = b"\x89MCAP0\r\n"
OP_CHANNEL, OP_CHUNK, OP_CHUNK_INDEX, OP_FOOTER = 0x04, 0x06, 0x08, 0x02


@pytest.fixture(scope="module")
def nominal(nominal_epoch_40s) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The session's 40 s nominal run at epoch stamps T0 (conftest), read only."""
    assert T0 == 1_700_000_000 * 10**9
    return nominal_epoch_40s


def _write(path: Path, nominal, *, compression: str = "none", extra=()) -> Path:
    rows = []
    for s, (st, v) in nominal.items():
        for ns, vals in zip(st.tolist(), v.tolist(), strict=True):
            rows.append((ns, TOPICS[s], sample_to_msg(s, ns * 1e-9, vals, stamp_ns=ns)))
    rows.sort(key=lambda r: r[0])
    with BagWriter(path, compression=compression, chunk_size=1 << 14) as bag:
        for lt, topic, msg in rows:
            bag.write(topic, msg, lt)
        for lt, topic, msgtype, data in extra:
            bag.write_serialized(topic, msgtype, data, lt)
    return path


def _replay(capsys, *argv: object) -> tuple[int, str, str]:
    code = main(["replay", *map(str, argv), "--arrs", "paper"])
    out, err = capsys.readouterr()
    return code, out, err


def _kinds(checked) -> list[str]:
    return [w.kind for w in checked.report.warnings]


# -- MCAP surgery ------------------------------------------------------------------------

def _records(data: bytes | bytearray, pos: int, end: int) -> Iterator[tuple[int, int, int]]:
    """``(offset, opcode, end)`` of the records from ``pos`` to ``end``."""
    while pos < end:
        op = data[pos]
        stop = pos + 9 + struct.unpack_from("<Q", data, pos + 1)[0]
        yield pos, op, stop
        pos = stop


def _footer(data: bytes | bytearray) -> tuple[int, int]:
    """``(footer offset, summary start)``."""
    fpos = len(data) - 8 - 29
    assert data[fpos] == OP_FOOTER
    return fpos, struct.unpack_from("<Q", data, fpos + 9)[0]


def _summary(data: bytes | bytearray) -> Iterator[tuple[int, int, int]]:
    fpos, start = _footer(data)
    yield from _records(data, start, fpos)


def _data_section(data: bytes | bytearray) -> Iterator[tuple[int, int, int]]:
    _fpos, start = _footer(data)
    yield from _records(data, 8, start)


def _fix_summary_crc(data: bytearray) -> None:
    fpos, start = _footer(data)
    struct.pack_into("<I", data, fpos + 25, zlib.crc32(data[start:fpos + 25]))


def _fix_chunk_crcs(data: bytearray) -> None:
    """Recompute the CRC of every uncompressed chunk (after an edit inside its records)."""
    for pos, op, _end in _data_section(data):
        if op == OP_CHUNK:
            n = struct.unpack_from("<I", data, pos + 37)[0]
            assert n == 0, "uncompressed chunks only"
            rlen = struct.unpack_from("<Q", data, pos + 41)[0]
            struct.pack_into("<I", data, pos + 33, zlib.crc32(data[pos + 49:pos + 49 + rlen]))


def _chunks(data: bytes | bytearray) -> list[int]:
    return [pos for pos, op, _e in _data_section(data) if op == OP_CHUNK]


def _chunk_indexes(data: bytes | bytearray) -> list[int]:
    return [pos for pos, op, _e in _summary(data) if op == OP_CHUNK_INDEX]


def _channel_id_at(data: bytes | bytearray, topic: str, start: int, end: int) -> int:
    """Offset of the channel id of the Channel record of ``topic`` between two offsets."""
    needle = struct.pack("<I", len(topic)) + topic.encode()
    at = data.find(needle, start, end)
    assert at > 0 and data.find(needle, at + 1, end) < 0
    return at - 4


def _swap_channel_ids(data: bytearray, a: str, b: str, *, summary: bool, chunks: bool) -> None:
    fpos, start = _footer(data)
    spans = ([(8, start)] if chunks else []) + ([(start, fpos)] if summary else [])
    for lo, hi in spans:
        pa, pb = _channel_id_at(data, a, lo, hi), _channel_id_at(data, b, lo, hi)
        data[pa:pa + 2], data[pb:pb + 2] = data[pb:pb + 2], data[pa:pa + 2]


# -- finding 4: strict decoding ----------------------------------------------------------

@pytest.mark.slow
def test_imu_bytes_on_a_vector3stamped_channel_are_refused_not_decoded(nominal, tmp_path,
                                                                         capsys):
    """A bag whose channels /gyro and /uv_sensor swapped ids (summary and data section
    alike: a writer's mistake): the Imu bytes under the Vector3Stamped topic were decoded
    by the generic path (272 bytes ignored) into wrong values; now every one is refused and
    counted, and so are the Vector3Stamped bytes under the Imu topic (too short)."""
    bag = _write(tmp_path / "swapped.mcap", nominal)
    data = bytearray(bag.read_bytes())
    _swap_channel_ids(data, "/gyro", "/uv_sensor", summary=True, chunks=True)
    _fix_chunk_crcs(data)
    _fix_summary_crc(data)
    bag.write_bytes(bytes(data))
    for fast in (True, False):
        checked = read_bag_checked(bag, fast=fast)
        streams = {s for s, _t, _v in checked.samples.samples}
        assert streams == {"wheels", "torque_cmd"}       # nothing decoded from the others
        assert checked.report.skipped == {"/uv_sensor": 400, "/gyro": 400}
        mal = {w.source: w for w in checked.report.warnings if w.kind == "malformed"}
        assert mal["/uv_sensor"].count == 400
        assert re.search(r"skipped 400 malformed messages \(272 bytes after the end of the "
                         r"geometry_msgs/msg/Vector3Stamped \(324 bytes, the message ends at "
                         r"byte 52\): not that type, or damaged\)", mal["/uv_sensor"].message)
        assert "bytes end inside a sensor_msgs/msg/Imu" in mal["/gyro"].message
        assert _kinds(checked).count("missing_stream") == 2
    with pytest.raises(MessageError, match=r"swapped\.mcap: topic '/(uv_sensor|gyro)': "):
        read_bag_samples(bag)
    code, _out, err = _replay(capsys, bag)
    assert code == 0
    assert "warning: topic '/uv_sensor': skipped 400 malformed messages (272 bytes after" in err


def test_a_summary_that_swaps_two_channels_is_read_from_the_data_section(nominal, tmp_path):
    """Only the summary swapped (an edited summary, its CRC recomputed): the data section's
    Channel records say otherwise; a ``summary_channels`` warning, and the data section is
    read: the samples of the clean bag."""
    clean = _write(tmp_path / "clean.mcap", nominal)
    data = bytearray(clean.read_bytes())
    _swap_channel_ids(data, "/gyro", "/uv_sensor", summary=True, chunks=False)
    _fix_summary_crc(data)
    bag = tmp_path / "summary_swapped.mcap"
    bag.write_bytes(bytes(data))
    checked = read_bag_checked(bag)
    assert checked.samples.samples == read_bag_checked(clean).samples.samples
    (w,) = checked.report.warnings
    assert w.kind == "summary_channels"
    assert re.fullmatch(rf"{re.escape(str(bag))}: channel (\d+) is topic '/(gyro|uv_sensor)' "
                        r"\(schema \d+, cdr\) in the data section but topic "
                        r"'/(uv_sensor|gyro)' \(schema \d+, cdr\) in the summary: the summary "
                        r"contradicts the data: read from the data section, record by record",
                        w.message), w.message


@pytest.mark.slow
def test_joint_states_with_bytes_appended_cut_or_a_repeated_name_are_skipped(nominal, tmp_path):
    good = cdr.encode_joint_state(1, 0, "", ("wheel1", "wheel2", "wheel3"), (), (1.0, 2.0, 3.0),
                                  ())
    twice = cdr.encode_joint_state(1, 0, "", ("wheel1", "wheel1", "wheel2", "wheel3"), (),
                                   (9.0, 1.0, 2.0, 3.0), ())
    t = T0 + 10**8 + 1
    extra = [(t, "/wheels", "sensor_msgs/msg/JointState", good + bytes(range(16))),
             (t + 1, "/wheels", "sensor_msgs/msg/JointState", good[:-4]),
             (t + 2, "/wheels", "sensor_msgs/msg/JointState", twice)]
    bag = _write(tmp_path / "joints.mcap", nominal, extra=extra)
    for fast in (True, False):
        checked = read_bag_checked(bag, fast=fast)
        wheels = [v for s, _t, v in checked.samples.samples if s == "wheels"]
        assert len(wheels) == 400 and (9.0, 2.0, 3.0) not in wheels
        (w,) = [w for w in checked.report.warnings if w.kind == "malformed"]
        assert w.source == "/wheels" and w.count == 3
        assert "and 2 other kinds" in w.message
    with pytest.raises(MessageError, match=r"topic '/wheels': 16 bytes after the end of the "
                       r"sensor_msgs/msg/JointState"):
        read_bag_samples(bag)
    only_twice = _write(tmp_path / "twice.mcap", {"wheels": nominal["wheels"]},
                        extra=extra[2:])
    with pytest.raises(MessageError, match=r"topic '/wheels': field 'name' repeats joint\(s\) "
                       r"\['wheel1'\] \(got \['wheel1', 'wheel1', 'wheel2', 'wheel3'\]\)"):
        read_bag_samples(only_twice)


def _random_messages(rng: random.Random) -> Iterator[object]:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from sensor_msgs.msg import Imu, JointState, MagneticField
    from std_msgs.msg import Bool, Float64MultiArray, MultiArrayDimension, String

    def text() -> str:
        return "".join(rng.choice("abcdé_") for _ in range(rng.randrange(9)))

    def floats() -> list[float]:
        return [rng.uniform(-9, 9) for _ in range(rng.randrange(4))]

    for _ in range(150):
        j = JointState()
        j.header.frame_id = text()
        j.name = [text() for _ in range(rng.randrange(5))]
        j.position, j.velocity, j.effort = floats(), floats(), floats()
        yield j
        for cls in (Imu, Vector3Stamped, WrenchStamped, MagneticField):
            m = cls()
            m.header.frame_id = text()
            yield m
        a = Float64MultiArray()
        a.layout.dim = [MultiArrayDimension(label=text(), size=2, stride=2)
                        for _ in range(rng.randrange(3))]
        a.data = floats()
        yield a
        d = DiagnosticArray()
        d.status = [DiagnosticStatus(name=text(), message=text(), hardware_id=text(),
                                     values=[KeyValue(key=text(), value=text())
                                             for _ in range(rng.randrange(3))])
                    for _ in range(rng.randrange(3))]
        yield d
        yield String(data=text())
        yield Bool(data=True)


def test_rclpy_serialisation_is_a_whole_message_and_nothing_past_it_is():
    """What counts as trailing, checked against rclpy: its serialisation of every supported
    type (and others with sequences, strings, nested sequences, 1-byte bodies) is accepted,
    with the tail it leaves (padding to 4, rmw_fastrtps's size estimate after empty
    sequences: up to 12 bytes on a JointState); one byte less, or one byte past the last
    offset a writer fills, is refused."""
    from rclpy.serialization import serialize_message

    from spacecraft_fdi.bag.schema import msgtype_of

    tails = set()
    for msg in _random_messages(random.Random(23)):
        data, msgtype = serialize_message(msg), msgtype_of(msg)
        assert cdr.length_problem(msgtype, data) is None, (msgtype, data.hex())
        end, allowed = cdr.message_extent(msgtype, data)
        assert allowed >= len(data) >= end and allowed - end < 16
        tails.add(len(data) - end)
        assert cdr.length_problem(msgtype, data[:end]) is None
        assert "end inside" in str(cdr.length_problem(msgtype, data[:end - 1]))
        past = data + bytes(allowed - len(data) + 1)
        assert "after the end" in str(cdr.length_problem(msgtype, past))
    assert {0, 3, 4, 8, 12} <= tails
    assert "is not plain CDR" in str(cdr.length_problem("std_msgs/msg/String",
                                                        b"\x00\x07\x00\x00abcd"))


# -- finding 7 (and 9): bounded sizes ----------------------------------------------------

def _zstd_zeros(n: int, *, stated: bool) -> bytes:
    """A zstd frame of ``n`` zero bytes from RLE blocks (a few bytes per 128 KiB, built
    without allocating ``n``), stating its size in the frame header or not."""
    head = (bytes([0b11100000]) + struct.pack("<Q", n)) if stated else bytes([0, 7 << 3])
    blocks, left = [], n
    while left:
        k = min(left, 1 << 17)
        left -= k
        blocks.append(struct.pack("<I", int(not left) | 2 | k << 3)[:3] + b"\x00")
    return struct.pack("<I", 0xFD2FB528) + head + b"".join(blocks)


def _lz4_zeros(n: int, *, stated: bool) -> bytes:
    import lz4.frame

    return lz4.frame.compress(bytes(n), store_size=stated)


def _crafted_bag(path: Path, kind: str, payload: bytes, size: int, *,
                 summary: bool) -> tuple[Path, int]:
    """A ROS 2 MCAP file with one Imu channel and one chunk whose compressed records are
    ``payload`` and whose header says ``size`` bytes uncompressed (CRC 0); with a summary
    (schema, channel, chunk index) or without. Returns the path and the chunk's offset."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Schema

    from spacecraft_fdi.bag.schema import ros2msg_schema

    schema = Schema(id=1, name="sensor_msgs/msg/Imu", encoding="ros2msg",
                    data=ros2msg_schema("sensor_msgs/msg/Imu").encode())
    channel = Channel(id=1, schema_id=1, topic="/gyro", message_encoding="cdr", metadata={})
    b = RecordBuilder()
    b.write(MAGIC)
    Header(profile="ros2", library="test").write(b)
    schema.write(b)
    channel.write(b)
    offset = b.count
    Chunk(compression=kind, data=payload, message_start_time=T0, message_end_time=T0,
          uncompressed_crc=0, uncompressed_size=size).write(b)
    length = b.count - offset
    DataEnd(data_section_crc=0).write(b)
    start = 0
    if summary:
        start = b.count
        schema.write(b)
        channel.write(b)
        ChunkIndex(chunk_length=length, chunk_start_offset=offset, compression=kind,
                   compressed_size=len(payload), message_end_time=T0, message_index_length=0,
                   message_index_offsets={}, message_start_time=T0,
                   uncompressed_size=size).write(b)
    Footer(summary_start=start, summary_offset_start=0, summary_crc=0).write(b)
    b.write(MAGIC)
    path.write_bytes(b.end())
    return path, offset


BOMBS = {
    "zstd_stated": ("zstd", lambda: _zstd_zeros(3 << 30, stated=True),
                    r"the zstd frame says 3221225472 bytes uncompressed, the chunk header says "
                    r"1000: damaged or crafted \(not decompressed\)"),
    "zstd_unstated": ("zstd", lambda: _zstd_zeros(3 << 30, stated=False),
                      r"the zstd data holds more than the 1000 bytes the chunk header says "
                      r"\(decompression stopped there\): damaged or crafted"),
    "lz4_stated": ("lz4", lambda: _lz4_zeros(1 << 25, stated=True),
                   r"the lz4 frame says 33554432 bytes uncompressed, the chunk header says 1000"),
    "lz4_unstated": ("lz4", lambda: _lz4_zeros(1 << 25, stated=False),
                     r"the lz4 data holds more than the 1000 bytes the chunk header says"),
}


@pytest.mark.parametrize("summary", [True, False])
@pytest.mark.parametrize("bomb", sorted(BOMBS))
def test_a_chunk_holding_more_than_its_header_says_stops_before_allocating(
        tmp_path, capsys, bomb, summary):
    """A zstd frame of 3 GiB (98 kB of RLE blocks) or an lz4 frame of 32 MiB in a chunk whose
    header says 1000 bytes took 3.2-6.4 GB before the length check (zstandard trusts the
    frame's size over max_output_size, lz4 has no bound); now a one-line error naming the
    chunk, with a few MB at most allocated (tracemalloc)."""
    kind, make, why = BOMBS[bomb]
    payload = make()
    bag, chunk = _crafted_bag(tmp_path / "bomb.mcap", kind, payload, 1000, summary=summary)
    del payload
    tracemalloc.start()
    try:
        with pytest.raises(BagError, match=rf"bomb\.mcap: chunk at byte {chunk}: {why}"):
            read_bag_checked(bag)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 32 << 20, peak
    code, out, err = _replay(capsys, bag)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"spacecraft-fdi replay: error: {bag}: chunk at byte {chunk}: ")


def test_a_bounded_chunk_of_the_stated_size_still_reads(tmp_path):
    """The bound is the header's size: a chunk that decompresses to exactly it is read (the
    records: one Imu message), in zstd and lz4, stated or not, with and without summary."""
    import lz4.frame
    import zstandard
    from mcap.data_stream import RecordBuilder
    from mcap.records import Message
    from sensor_msgs.msg import Imu

    from spacecraft_fdi.bag import serialize

    b = RecordBuilder()
    Message(channel_id=1, log_time=T0, publish_time=T0, sequence=0,
            data=serialize(Imu())[1]).write(b)
    recs = b.end()
    for kind, payload in (("zstd", zstandard.ZstdCompressor().compress(recs)),
                          ("zstd", zstandard.ZstdCompressor(write_content_size=False)
                           .compress(recs)),
                          ("lz4", lz4.frame.compress(recs)),
                          ("lz4", lz4.frame.compress(recs, store_size=False))):
        for summary in (True, False):
            bag, _off = _crafted_bag(tmp_path / "ok.mcap", kind, payload, len(recs),
                                     summary=summary)
            assert len(read_bag_checked(bag).samples.samples) == 1


@pytest.mark.parametrize("where", ["chunk_index_length", "chunk_record_length",
                                   "summary_record_length"])
def test_sizes_of_2_40_from_the_file_are_warnings_not_memory_errors(nominal, tmp_path, capsys,
                                                                    where):
    """A length of 2^40 in the summary's chunk index (was: MemoryError), in a chunk record of
    the data section, or in a summary record: no allocation of it; the bag reads with a
    warning (or to the damaged record), and the CLI's last word is one line."""
    bag = _write(tmp_path / "big.mcap", nominal, compression="zstd")
    data = bytearray(bag.read_bytes())
    if where == "chunk_index_length":
        struct.pack_into("<Q", data, _chunk_indexes(data)[1] + 33, 1 << 40)
        _fix_summary_crc(data)
        kind = "chunk_index"
    elif where == "chunk_record_length":
        struct.pack_into("<Q", data, _chunks(data)[3] + 1, 1 << 40)
        kind = "truncated"
    else:
        struct.pack_into("<Q", data, _chunk_indexes(data)[0] + 1, 1 << 40)
        _fix_summary_crc(data)
        kind = "summary_unreadable"
    bag.write_bytes(bytes(data))
    tracemalloc.start()
    try:
        checked = read_bag_checked(bag)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 256 << 20
    assert kind in _kinds(checked)
    if where != "chunk_record_length":
        assert len(checked.samples.samples) == 1600
    code, out, err = _replay(capsys, bag, "--strict")
    assert code == 2 and out == "" and "MemoryError" not in err
    assert err.splitlines()[-1].startswith(f"spacecraft-fdi replay: error: {bag}: ")


# -- finding 8: a chunk index that contradicts its chunk -----------------------------------

def _edit_index(data: bytearray, how: str) -> int:
    """Edit the summary's chunk index of the third chunk; return that chunk's offset."""
    at = _chunk_indexes(data)[2]
    chunk = struct.unpack_from("<Q", data, at + 25)[0]
    if how == "channels":              # its message index offsets name another channel
        n = struct.unpack_from("<I", data, at + 41)[0]
        for e in range(at + 45, at + 45 + n, 10):
            struct.pack_into("<H", data, e, 99)
    elif how == "offset":              # it points 16 bytes into the chunk
        struct.pack_into("<Q", data, at + 25, chunk + 16)
    else:                              # another time range
        struct.pack_into("<Q", data, at + 9, 5)
    _fix_summary_crc(data)
    return chunk


@pytest.mark.parametrize("how", ["channels", "offset", "times"])
def test_a_chunk_index_that_contradicts_its_chunk_is_a_warning_and_the_chunk_is_read(
        nominal, tmp_path, capsys, how):
    """Both readers skipped the chunk (an index listing other channels) or fell over, and
    the loss showed only as sample gaps; now a ``chunk_index`` warning names the chunk and
    every chunk is read: the samples of the clean bag, no gap."""
    clean = _write(tmp_path / "clean.mcap", nominal, compression="zstd")
    data = bytearray(clean.read_bytes())
    chunk = _edit_index(data, how)
    bag = tmp_path / "index.mcap"
    bag.write_bytes(bytes(data))
    checked = read_bag_checked(bag)
    assert checked.samples.samples == read_bag_checked(clean).samples.samples
    (w,) = checked.report.warnings
    assert w.kind == "chunk_index" and w.source == str(bag)
    named = chunk + 16 if how == "offset" else chunk
    assert f"at byte {named}" in w.message and "read from the data section" in w.message
    assert all(g.count == 0 for g in checked.report.stream_gaps.values())
    out_json = tmp_path / "s.json"
    code, _out, err = _replay(capsys, bag, "--json", out_json)
    assert code == 0 and f"warning: {bag}: " in err
    summary = json.loads(out_json.read_text())
    assert [x["kind"] for x in summary["warnings"]] == ["chunk_index"]


# -- finding 10: a chunk without CRC among chunks with one ----------------------------------

def test_a_chunk_whose_crc_was_zeroed_is_a_warning(nominal, tmp_path, capsys):
    bag = _write(tmp_path / "crc0.mcap", nominal, compression="zstd")
    data = bytearray(bag.read_bytes())
    chunks = _chunks(data)
    assert struct.unpack_from("<I", data, chunks[4] + 33)[0] != 0
    struct.pack_into("<I", data, chunks[4] + 33, 0)
    bag.write_bytes(bytes(data))
    checked = read_bag_checked(bag)
    (w,) = checked.report.warnings
    assert w.kind == "chunk_crc_missing" and w.count == 1
    assert w.message == (f"{bag}: 1 of {len(chunks)} chunks have no CRC (stored 0), at byte(s) "
                         f"{chunks[4]}, while the others have one: their records are not "
                         "checked (edited?)")
    code, _out, err = _replay(capsys, bag, "--strict")
    assert code == 2 and "chunk_crc_missing" in err.splitlines()[-1]
    # no summary (the sequential reader): the same warning
    cut = tmp_path / "crc0_cut.mcap"
    cut.write_bytes(bytes(data[:_footer(data)[1]]))
    assert "chunk_crc_missing" in _kinds(read_bag_checked(cut))


def test_a_writer_that_stores_no_crc_at_all_is_not_warned(nominal, tmp_path):
    from mcap.writer import CompressionType, Writer
    from rclpy.serialization import serialize_message

    from spacecraft_fdi.bag.schema import ros2msg_schema

    bag = tmp_path / "nocrc.mcap"
    with open(bag, "wb") as f:
        w = Writer(f, enable_crcs=False, compression=CompressionType.ZSTD, chunk_size=4096)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(name="sensor_msgs/msg/Imu", encoding="ros2msg",
                                data=ros2msg_schema("sensor_msgs/msg/Imu").encode())
        cid = w.register_channel(topic="/gyro", message_encoding="cdr", schema_id=sid)
        st, v = nominal["gyro"]
        for ns, vals in zip(st.tolist(), v.tolist(), strict=True):
            msg = sample_to_msg("gyro", ns * 1e-9, vals, stamp_ns=ns)
            w.add_message(cid, log_time=ns, data=serialize_message(msg), publish_time=ns)
        w.finish()
    checked = read_bag_checked(bag)
    assert "chunk_crc_missing" not in _kinds(checked)
    assert len(checked.samples.samples) == 400


# -- what the summary path now reads itself -------------------------------------------------------

def _library_bag(path: Path, nominal, *, chunked: bool, stray: bool = False) -> Path:
    """A /gyro bag of the mcap library's writer; ``stray``: plus a message on channel 7,
    which no Channel record defines, in the first chunk."""
    from mcap.writer import CompressionType, Writer
    from rclpy.serialization import serialize_message

    from spacecraft_fdi.bag.schema import ros2msg_schema

    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.LZ4, use_chunking=chunked, chunk_size=4096)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(name="sensor_msgs/msg/Imu", encoding="ros2msg",
                                data=ros2msg_schema("sensor_msgs/msg/Imu").encode())
        cid = w.register_channel(topic="/gyro", message_encoding="cdr", schema_id=sid)
        st, v = nominal["gyro"]
        for k, (ns, vals) in enumerate(zip(st.tolist(), v.tolist(), strict=True)):
            msg = sample_to_msg("gyro", ns * 1e-9, vals, stamp_ns=ns)
            w.add_message(cid, log_time=ns, data=serialize_message(msg), publish_time=ns)
            if stray and k == 3:
                w.add_message(7, log_time=ns, data=b"\x00\x01\x00\x00", publish_time=ns)
        w.finish()
    return path


def test_an_unchunked_bag_reads_without_warning(nominal, tmp_path):
    checked = read_bag_checked(_library_bag(tmp_path / "flat.mcap", nominal, chunked=False))
    assert len(checked.samples.samples) == 400
    assert _kinds(checked) == ["missing_stream"] * 3      # uv_sensor, wheels, torque_cmd


def test_a_message_on_a_channel_the_summary_lacks_is_a_warning(nominal, tmp_path):
    """(Was: handed to the mcap library, whose decompression has no bound.)"""
    bag = _library_bag(tmp_path / "stray.mcap", nominal, chunked=True, stray=True)
    checked = read_bag_checked(bag)
    assert len(checked.samples.samples) == 400
    (w,) = [w for w in checked.report.warnings if w.kind == "summary_channels"]
    assert "holds messages on a channel that the summary does not list" in w.message


def test_fast_and_generic_paths_agree_on_damaged_buffers():
    """On damaged sensor buffers (cut, lengthened, counts and lengths rewritten, bytes
    flipped) the fast decoder and the generic path (length check, ``deserialize_message``,
    ``StreamCodec.decode``) agree: whatever the fast one accepts the generic one accepts
    with the same stamp and values; what the generic one refuses the fast one refuses."""
    from rclpy.serialization import deserialize_message

    from spacecraft_fdi.bag.convert import codecs, default_interface
    from spacecraft_fdi.bag.schema import message_class, ros2msg_schema

    rng = random.Random(5)
    table = codecs(default_interface())
    both = fast_only = refused = 0
    for stream, codec in table.items():
        fast = codec.cdr_decoder(codec.msgtype, ros2msg_schema(codec.msgtype))
        assert fast is not None
        cls = message_class(codec.msgtype)
        enc = codec.cdr_encoder()
        assert enc is not None
        base = enc(T0 + 123, tuple(rng.uniform(-1, 1) for _ in range(codec.width)))
        muts = [base[:k] for k in range(len(base))] + [base + bytes(k) for k in range(1, 17)]
        for _ in range(400):
            b = bytearray(base)
            i = rng.randrange(4, len(b) - 3)
            if rng.random() < 0.5:
                struct.pack_into("<I", b, i, rng.choice([0, 1, 2, 3, 4, 5, 7, 8, 255, 2**31]))
            else:
                b[i] ^= 1 << rng.randrange(8)
            muts.append(bytes(b))
        for m in muts:
            got = fast(m)
            try:
                if cdr.length_problem(codec.msgtype, m) is not None:
                    raise MessageError("length")
                ref = codec.decode(deserialize_message(m, cls), receipt_ns=0)
            except (MessageError, Exception):  # noqa: BLE001 - rclpy's RMWError included
                ref = None
            if got is not None:
                assert ref is not None and ref[0] == got[0], (stream, m.hex())
                assert struct.pack(f"<{len(ref[1])}d", *ref[1]) == \
                    struct.pack(f"<{len(got[1])}d", *got[1])
                both += 1
            elif ref is not None:
                fast_only += 1       # e.g. nonzero padding or a name other than the keys
            else:
                refused += 1
    assert both > 100 and refused > 100
