# SPDX-License-Identifier: Apache-2.0
"""Replay of broken, edited and odd bags (issue 16, item 7; ``docs/fault-catalogue.md``).

Every bag here is built in the test: simulator samples -> ``sample_to_msg`` -> rclpy
serialisation (``BagWriter.write``, i.e. ``serialize_message``) -> the mcap writer, then
edited as a hostile user would (bytes flipped, cut in half, streams holed or removed, stamps
and log times rewritten, malformed messages mixed in, garbage files).

* CRCs are checked by default: an edited chunk is a one-line error naming the file and the
  chunk's byte offset (exit 2); ``--no-crc-check`` reads it; a corrupt zstd/lz4 chunk is a
  one-line error either way;
* a truncated / gapped / one-stream-missing bag, zero stamps, stamps going back, log times
  reversed: replay goes on, with a warning line on stderr naming what is wrong, ``warnings``
  and ``stream_gaps`` in the JSON; ``--strict`` exits 2;
* malformed messages (the node counts and logs them) are skipped with a count and log times;
* garbage given as BAG is a one-line error naming the file.
"""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from spacecraft_fdi.bag import BagWriter, read_bag_raw
from spacecraft_fdi.bag.reader import bag_files
from spacecraft_fdi.bag.samples import (
    GAP_FACTOR,
    read_bag_checked,
    read_bag_samples,
    replay_bag,
)
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import BagError, MessageError
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.ros.convert import sample_to_msg

DEFAULT_TOPICS = dict(load_interface().topics)

P = 100_000_000            # 10 Hz (ns)
T0 = 1_700_000_000 * 10**9  # epoch-like stamps (ns)
DURATION = 40.0            # s: past the 19 s filter warm-up


@pytest.fixture(scope="module")
def nominal(nominal_epoch_40s) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The session's 40 s nominal run at epoch stamps T0 (conftest), read only."""
    assert DURATION == 40.0 and T0 == 1_700_000_000 * 10**9
    return nominal_epoch_40s


def _rows(streams, *, stamp=None, log=None, skip=None):
    """``(log_ns, topic, msg)`` of every sample, log time = stamp unless ``log`` maps
    ``(stream, i, stamp_ns) -> log_ns``; ``stamp`` maps it to the stamp written; ``skip``
    ``(stream, i, stamp_ns) -> bool`` drops samples."""
    rows = []
    for s, (st, v) in streams.items():
        for i, (ns, vals) in enumerate(zip(st.tolist(), v.tolist(), strict=True)):
            if skip is not None and skip(s, i, ns):
                continue
            written = ns if stamp is None else stamp(s, i, ns)
            lt = ns if log is None else log(s, i, ns)
            rows.append((lt, DEFAULT_TOPICS[s], sample_to_msg(s, written * 1e-9, vals,
                                                              stamp_ns=written)))
    return rows


def _write(path: Path, rows, *, compression="none", chunk_size=1 << 14, sort=True,
           extra=()) -> Path:
    """Write rows (rclpy serialisation) in log-time order (``sort``) or as given."""
    items = sorted(rows, key=lambda r: r[0]) if sort else rows
    with BagWriter(path, compression=compression, chunk_size=chunk_size) as bag:
        for lt, topic, msg in items:
            bag.write(topic, msg, lt)
        for lt, topic, msgtype, data in extra:
            bag.write_serialized(topic, msgtype, data, lt)
    return path


_NOMINAL_BAGS: dict[str, bytes] = {}


def _nominal_bag(path: Path, nominal, *, compression: str = "none") -> Path:
    """``_write(path, _rows(nominal), compression=...)``, the bag's bytes written once per
    module and compression, then copied (each test edits its own copy)."""
    if compression not in _NOMINAL_BAGS:
        _NOMINAL_BAGS[compression] = _write(path, _rows(nominal),
                                            compression=compression).read_bytes()
    path.write_bytes(_NOMINAL_BAGS[compression])
    return path


def _replay(capsys, *argv):
    code = main(["replay", *map(str, argv), "--arrs", "paper"])
    out, err = capsys.readouterr()
    return code, out, err


def _replay_json(capsys, tmp_path, bag, *extra):
    out_json = tmp_path / "summary.json"
    code, out, err = _replay(capsys, bag, "--json", out_json, *extra)
    assert code == 0, err
    return json.loads(out_json.read_text()), out, err


def _kinds(summary) -> list[str]:
    return [w["kind"] for w in summary["warnings"]]


# -- a clean bag: no warning ----------------------------------------------------------------
def test_a_clean_bag_has_no_warning_and_zero_gaps(nominal, tmp_path, capsys):
    bag = _nominal_bag(tmp_path / "ok.mcap", nominal, compression="zstd")
    s, out, err = _replay_json(capsys, tmp_path, bag, "--strict")
    assert s["warnings"] == [] and "warning" not in err
    assert set(s["stream_gaps"]) == set(DEFAULT_TOPICS)
    for g in s["stream_gaps"].values():
        assert g["count"] == 0 and g["samples"] == 400 and g["period_s"] == pytest.approx(0.1)
    assert s["fired"] == [] and "no alarm" in out


# -- 1. CRCs ---------------------------------------------------------------------------------
def _flip_value(path: Path, value: float) -> int:
    """Change the stored float64 ``value`` (once) in an uncompressed bag; return its offset."""
    data = bytearray(path.read_bytes())
    needle = struct.pack("<d", value)
    at = data.find(needle)
    assert at > 0 and data.find(needle, at + 1) < 0
    data[at:at + 8] = struct.pack("<d", value + 1.0)
    path.write_bytes(bytes(data))
    return at


def _chunk_offsets(path: Path) -> list[int]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return sorted(c.chunk_start_offset for c in make_reader(f).get_summary().chunk_indexes)


def test_edited_chunk_is_a_one_line_error_naming_file_and_chunk(nominal, tmp_path, capsys):
    bag = _nominal_bag(tmp_path / "edited.mcap", nominal)
    value = float(nominal["gyro"][1][200, 0])
    at = _flip_value(bag, value)
    chunk = max(c for c in _chunk_offsets(bag) if c < at)
    with pytest.raises(BagError, match=rf"edited\.mcap: chunk at byte {chunk}: CRC mismatch "
                       r"\(stored 0x[0-9a-f]{8}, computed 0x[0-9a-f]{8}\)"):
        read_bag_checked(bag)
    with pytest.raises(BagError, match=rf"chunk at byte {chunk}: CRC mismatch"):
        read_bag_samples(bag)
    code, out, err = _replay(capsys, bag)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and f"chunk at byte {chunk}: CRC mismatch" in err
    assert "--no-crc-check" in err and "Traceback" not in err
    # --no-crc-check: the edited value is read
    code, _out, err = _replay(capsys, bag, "--no-crc-check")
    assert code == 0, err
    got = read_bag_checked(bag, crc_check=False).samples
    gyro = [v for s, _t, v in got.samples if s == "gyro"]
    assert gyro[200][0] == value + 1.0


def test_edited_chunk_of_a_truncated_bag_is_still_an_error(nominal, tmp_path):
    bag = _nominal_bag(tmp_path / "edited.mcap", nominal)
    at = _flip_value(bag, float(nominal["gyro"][1][10, 1]))
    data = bag.read_bytes()
    bag.write_bytes(data[:len(data) // 2])        # no summary: the sequential reader
    assert at < len(data) // 2 - 20_000
    with pytest.raises(BagError, match=r"edited\.mcap: chunk at byte \d+: CRC mismatch"):
        read_bag_checked(bag)
    assert read_bag_checked(bag, crc_check=False).samples.samples


def test_data_section_crc_is_checked_where_present(nominal, tmp_path):
    from mcap.writer import CompressionType, Writer
    from rclpy.serialization import serialize_message

    from spacecraft_fdi.bag.schema import ros2msg_schema

    bag = tmp_path / "datacrc.mcap"
    with open(bag, "wb") as f:
        w = Writer(f, enable_data_crcs=True, enable_crcs=False,   # data CRC, no chunk CRC
                   compression=CompressionType.NONE)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(name="sensor_msgs/msg/Imu", encoding="ros2msg",
                                data=ros2msg_schema("sensor_msgs/msg/Imu").encode())
        cid = w.register_channel(topic="/gyro", message_encoding="cdr", schema_id=sid)
        st, v = nominal["gyro"]
        for ns, vals in zip(st.tolist(), v.tolist(), strict=True):
            msg = sample_to_msg("gyro", ns * 1e-9, vals, stamp_ns=ns)
            w.add_message(cid, log_time=ns, data=serialize_message(msg), publish_time=ns)
        w.finish()
    assert len(read_bag_checked(bag).samples.samples) == 400
    _flip_value(bag, float(v[5, 2]))
    with pytest.raises(BagError, match=r"datacrc\.mcap: data section \(bytes 0-\d+\): CRC "
                       "mismatch"):
        read_bag_checked(bag)
    assert len(read_bag_checked(bag, crc_check=False).samples.samples) == 400


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_corrupt_compressed_chunk_is_a_one_line_error(nominal, tmp_path, capsys, compression):
    bag = _nominal_bag(tmp_path / f"{compression}.mcap", nominal, compression=compression)
    data = bytearray(bag.read_bytes())
    chunk = _chunk_offsets(bag)[1]
    n = struct.unpack_from("<I", data, chunk + 1 + 8 + 8 + 8 + 8 + 4)[0]
    payload = chunk + 41 + n + 8                     # the compressed bytes
    data[payload:payload + 64] = bytes(range(64))    # frame header and first block
    bag.write_bytes(bytes(data))
    for extra in ((), ("--no-crc-check",)):
        code, _out, err = _replay(capsys, bag, *extra)
        assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
        assert f"{compression}.mcap: chunk at byte {chunk}: corrupt {compression} data" in err
    with pytest.raises(BagError, match=rf"chunk at byte {chunk}: corrupt {compression} data"):
        list(read_bag_raw(bag))


@pytest.mark.parametrize(("size", "why"), [
    (1 << 40, r"the header says 1099511627776 bytes uncompressed \(more than 4294967296: "
              r"corrupt\)"),
    (None, r"the zstd frame says \d+ bytes uncompressed, the chunk header says \d+: damaged "
           r"or crafted \(not decompressed\)"),
])
def test_edited_chunk_size_is_a_one_line_error(nominal, tmp_path, size, why):
    bag = _nominal_bag(tmp_path / "size.mcap", nominal, compression="zstd")
    data = bytearray(bag.read_bytes())
    chunk = _chunk_offsets(bag)[0]
    old = struct.unpack_from("<Q", data, chunk + 25)[0]      # uncompressed_size
    struct.pack_into("<Q", data, chunk + 25, old + 8 if size is None else size)
    bag.write_bytes(bytes(data))
    for crc in (True, False):
        with pytest.raises(BagError, match=rf"size\.mcap: chunk at byte {chunk}: {why}"):
            read_bag_checked(bag, crc_check=crc)


# -- 2. warnings, --strict -------------------------------------------------------------------
def _truncated(nominal, tmp_path):
    bag = _nominal_bag(tmp_path / "cut.mcap", nominal)
    data = bag.read_bytes()
    bag.write_bytes(data[:len(data) // 2])
    return bag


def test_truncated_bag_replays_with_a_warning(nominal, tmp_path, capsys):
    bag = _truncated(nominal, tmp_path)
    checked = read_bag_checked(bag)
    n = len(checked.samples.samples)
    assert 400 < n < 1200                           # about half of the 1600 samples
    (w,) = [w for w in checked.report.warnings if w.kind == "truncated"]
    assert w.source == str(bag)
    assert w.message.startswith(f"{bag}: truncated at byte ")
    assert f"{n} messages read" in w.message and "the last logged at" in w.message
    s, _out, err = _replay_json(capsys, tmp_path, bag)
    assert "truncated" in _kinds(s)
    assert f"spacecraft-fdi replay: warning: {bag}: truncated at byte" in err


def _gapped(nominal, tmp_path):
    def hole(s, i, ns):
        return s == "wheels" and 250 <= i < 270           # 2 s missing at t = 25 s
    return _write(tmp_path / "gap.mcap", _rows(nominal, skip=hole))


def test_gapped_stream_is_counted_and_named(nominal, tmp_path, capsys):
    s, _out, err = _replay_json(capsys, tmp_path, _gapped(nominal, tmp_path))
    g = s["stream_gaps"]["wheels"]
    assert g["count"] == 1 and g["missing_samples"] == 20 and g["samples"] == 380
    assert g["longest_s"] == pytest.approx(2.1) and g["gaps"][0]["time"] == pytest.approx(24.9)
    assert all(s["stream_gaps"][x]["count"] == 0 for x in ("gyro", "uv_sensor", "torque_cmd"))
    (w,) = [w for w in s["warnings"] if w["kind"] == "gaps"]
    assert w["source"] == "/wheels" and w["time"] == pytest.approx(24.9)
    assert ("stream 'wheels' (topic /wheels): 1 sample gaps (> 1.5 x its 0.1 s period, ~20 "
            "samples missing), the longest 2.100 s after t=24.900 s") in err


def _missing(nominal, tmp_path):
    return _write(tmp_path / "missing.mcap",
                  _rows(nominal, skip=lambda s, i, ns: s == "torque_cmd"))


def test_missing_stream_is_a_warning(nominal, tmp_path, capsys):
    s, _out, err = _replay_json(capsys, tmp_path, _missing(nominal, tmp_path))
    (w,) = [w for w in s["warnings"] if w["kind"] == "missing_stream"]
    assert w["source"] == "/torque_cmd"
    assert ("warning: stream 'torque_cmd' (topic /torque_cmd): no message in the bag: every "
            "residual that reads it stays STALE") in err
    assert s["stream_gaps"]["torque_cmd"] == {"topic": "/torque_cmd", "samples": 0,
                                              "period_s": None, "count": 0,
                                              "missing_samples": 0, "longest_s": 0.0,
                                              "gaps": []}


def _zero(nominal, tmp_path):
    return _write(tmp_path / "zero.mcap", _rows(nominal, stamp=lambda s, i, ns: 0))


def test_all_zero_stamps_are_a_warning_per_stream(nominal, tmp_path, capsys):
    s, _out, err = _replay_json(capsys, tmp_path, _zero(nominal, tmp_path))
    zero = [w for w in s["warnings"] if w["kind"] == "zero_stamps"]
    assert sorted(w["source"] for w in zero) == sorted(DEFAULT_TOPICS.values())
    assert "stream 'gyro' (topic /gyro): every stamp is 0 (400 messages) (header.stamp " \
        "unset)" in err


def test_a_zero_stamp_among_real_stamps_names_its_log_time(nominal, tmp_path):
    bag = _write(tmp_path / "onezero.mcap", _rows(
        nominal, stamp=lambda s, i, ns: 0 if (s == "uv_sensor" and i == 100) else ns))
    (w,) = [w for w in read_bag_checked(bag).report.warnings if w.kind == "zero_stamps"]
    lt = (T0 + 100 * P) * 1e-9
    assert w.source == "/uv_sensor" and w.count == 1 and w.log_time_s == pytest.approx(lt)
    assert f"1 of 400 stamps are 0 after the first, at log times {lt:.3f} s" in w.message


def test_a_simulation_clock_starting_at_zero_is_not_a_zero_stamp(nominal, tmp_path):
    bag = _write(tmp_path / "sim0.mcap", _rows(nominal, stamp=lambda s, i, ns: ns - T0))
    assert read_bag_checked(bag).report.warnings == ()


def _back(nominal, tmp_path):
    def jump(s, i, ns):   # gyro stamps jump 5 s back at t = 20 s (log times unchanged)
        return ns - 5 * 10**9 if (s == "gyro" and i >= 200) else ns
    return _write(tmp_path / "back.mcap", _rows(nominal, stamp=jump))


def test_stamps_jumping_back_are_a_warning(nominal, tmp_path, capsys):
    s, _out, err = _replay_json(capsys, tmp_path, _back(nominal, tmp_path))
    (w,) = [w for w in s["warnings"] if w["kind"] == "stamps_back"]
    assert w["source"] == "/gyro" and w["count"] == 50 and w["time"] == pytest.approx(15.0)
    assert ("stream 'gyro' (topic /gyro): 50 stamps not newer than an earlier one (going back "
            "or repeated), first at t=15.000 s after t=19.900 s") in err
    assert s["stream_gaps"]["gyro"]["count"] == 0    # the re-advance is not a gap


def _spike(nominal, tmp_path):
    def ahead(s, i, ns):   # one gyro message stamped 1e5 s ahead (issue 16, item 1)
        return ns + 10**14 if (s == "gyro" and i == 100) else ns
    return _write(tmp_path / "spike.mcap", _rows(nominal, stamp=ahead))


def test_one_stamp_far_ahead_is_a_spike_not_a_gap(nominal, tmp_path):
    # the bag layer only (what the core does with the jump is issue 16, item 1)
    report = read_bag_checked(_spike(nominal, tmp_path)).report
    assert [w.kind for w in report.warnings] == ["stamp_spikes", "gaps"]
    w = report.warnings[0]
    assert w.source == "/gyro" and w.count == 1 and w.time_s == pytest.approx(9.9)
    assert w.message == ("stream 'gyro' (topic /gyro): 1 stamps far ahead of both neighbours "
                         "(the largest 100000 s ahead), after t=9.900 s: left out (their place "
                         "is a gap)")
    g = report.stream_gaps["gyro"]          # not a 1e5 s gap, nor 300 stamps going back
    assert g.count == 1 and g.missing_samples == 1 and g.longest_s == pytest.approx(0.2)


def _reversed_log(nominal, tmp_path):
    end = T0 + round(DURATION * 1e9)
    return _write(tmp_path / "revlog.mcap", _rows(nominal, log=lambda s, i, ns: end - ns + T0),
                  sort=False)


def test_reversed_log_times_are_a_warning(nominal, tmp_path, capsys):
    bag = _reversed_log(nominal, tmp_path)
    s, _out, err = _replay_json(capsys, tmp_path, bag)
    back = {w["source"]: w for w in s["warnings"] if w["kind"] == "log_time_back"}
    assert set(back) == set(DEFAULT_TOPICS.values())
    assert back["/gyro"]["count"] == 399
    assert f"{bag}: topic '/gyro': log time goes back 399 times in file order" in err
    # replayed in log-time order: every stamp then goes back
    assert {w["source"] for w in s["warnings"] if w["kind"] == "stamps_back"} == \
        set(DEFAULT_TOPICS.values())


def _late_end(nominal, tmp_path):
    return _write(tmp_path / "early.mcap",
                  _rows(nominal, skip=lambda s, i, ns: s == "uv_sensor" and i >= 300))


def test_a_stream_that_stops_early_is_a_warning(nominal, tmp_path):
    (w,) = read_bag_checked(_late_end(nominal, tmp_path)).report.warnings
    assert w.kind == "early_end" and w.source == "/uv_sensor"
    assert "last sample at t=29.900 s, 10.000 s before the bag ends" in w.message


@pytest.mark.parametrize("make", [_truncated, _gapped, _missing, _zero, _back, _reversed_log,
                                  _late_end, _spike])
def test_strict_makes_every_warning_exit_2(nominal, tmp_path, capsys, make):
    bag = make(nominal, tmp_path)
    code, out, err = _replay(capsys, bag, "--strict", "--json", tmp_path / "s.json")
    assert code == 2 and out == "" and not (tmp_path / "s.json").exists()
    lines = err.splitlines()
    assert lines[-1].startswith(f"spacecraft-fdi replay: error: {bag}: ")
    assert "warning(s) and --strict" in lines[-1]
    assert all(line.startswith("spacecraft-fdi replay: warning: ") for line in lines[:-1])


# -- 3. malformed messages (the node counts and logs them) ----------------------------------
def test_malformed_messages_are_skipped_with_count_and_log_times(nominal, tmp_path, capsys):
    from sensor_msgs.msg import JointState

    rows = _rows(nominal)
    bad_names = JointState()
    bad_names.name, bad_names.velocity = ["wheel1", "wheel2", "wheelX"], [1.0, 2.0, 3.0]
    bad_len = JointState()
    bad_len.name, bad_len.velocity = ["wheel1", "wheel2", "wheel3"], [1.0, 2.0]
    bad_times = [T0 + 50 * P + 1, T0 + 150 * P + 1, T0 + 250 * P + 1]
    rows += [(bad_times[0], "/wheels", bad_names), (bad_times[1], "/wheels", bad_len),
             (bad_times[2], "/wheels", bad_names)]
    garbage = (T0 + 300 * P + 1, "/gyro", "sensor_msgs/msg/Imu", b"\x00\x01\x00\x00\xff")
    bag = _write(tmp_path / "node_log.mcap", rows, extra=[garbage])
    with pytest.raises(MessageError, match=r"topic '/wheels': field 'name' lacks joint "
                       "'wheel3'"):
        read_bag_samples(bag)                       # the strict reading still raises
    s, _out, err = _replay_json(capsys, tmp_path, bag, "--engine", "batch")
    mal = {w["source"]: w for w in s["warnings"] if w["kind"] == "malformed"}
    assert mal["/wheels"]["count"] == 3
    assert mal["/wheels"]["times"] == pytest.approx([t * 1e-9 for t in bad_times])
    assert mal["/gyro"]["count"] == 1 and "5 bytes end inside a sensor_msgs/msg/Imu" in \
        mal["/gyro"]["message"]
    assert ("topic '/wheels': skipped 3 malformed messages (field 'name' lacks joint 'wheel3' "
            "(got ['wheel1', 'wheel2', 'wheelX']; expected ['wheel1', 'wheel2', 'wheel3']); and "
            f"1 other kinds) at log times {bad_times[0] * 1e-9:.3f}, ") in err
    assert s["stream_gaps"]["wheels"]["count"] == 0 and s["stats"]["samples"] == 1600


def test_a_topic_of_the_wrong_type_is_still_an_error(nominal, tmp_path):
    from geometry_msgs.msg import Vector3Stamped

    bag = _write(tmp_path / "wrongtype.mcap", [(T0, "/gyro", Vector3Stamped())])
    with pytest.raises(MessageError, match=r"wrongtype\.mcap: topic '/gyro': expected a "
                       r"sensor_msgs/msg/Imu, got geometry_msgs/msg/Vector3Stamped"):
        read_bag_checked(bag)


def test_a_bag_of_only_malformed_messages_says_so(tmp_path):
    from sensor_msgs.msg import JointState

    j = JointState()
    j.name = ["a"]
    bag = _write(tmp_path / "allbad.mcap", [(T0, "/wheels", j)])
    with pytest.raises(BagError, match=r"allbad\.mcap: none of the topics .* has a message "
                       r"\(1 malformed messages skipped\)"):
        read_bag_checked(bag)


# -- 4. garbage as BAG -----------------------------------------------------------------------
@pytest.mark.parametrize(("content", "why"), [
    (b"", r"not an MCAP file \(bad magic\)"),
    ("équations: \xff".encode("latin-1"), r"not an MCAP file \(bad magic\)"),
    (bytes(range(256)) * 40, r"not an MCAP file \(bad magic\)"),
    (b"\x89MCAP0\r\n" + bytes(range(256)) * 40, r"not an MCAP file \(no header record"),
    (b"\x89MCAP0\r\n\x01", r"not an MCAP file \(ends at byte 9, before its header record\)"),
])
def test_garbage_given_as_bag_is_a_one_line_error_naming_it(tmp_path, capsys, content, why):
    bag = tmp_path / "garbage.mcap"
    bag.write_bytes(content)
    code, _out, err = _replay(capsys, bag)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"spacecraft-fdi replay: error: {bag}")


def test_a_device_or_a_missing_path_as_bag_is_one_line(tmp_path, capsys):
    for bag, why in (("/dev/zero", "not a regular file or directory"),
                     (tmp_path / "nope.mcap", "no such bag file or directory")):
        code, _out, err = _replay(capsys, bag)
        assert code == 2 and err == f"spacecraft-fdi replay: error: {bag}: {why}" + \
            (" (a device or pipe?)" if bag == "/dev/zero" else "") + "\n"


def test_garbage_inside_a_valid_header_is_an_error_naming_the_offset(nominal, tmp_path):
    bag = _nominal_bag(tmp_path / "ok.mcap", nominal)
    data = bytearray(bag.read_bytes())
    chunk = _chunk_offsets(bag)[2]
    data[chunk + 37:chunk + 41] = b"\xff\xff\xff\x7f"   # compression-name length: absurd
    bag.write_bytes(bytes(data[:len(data) * 3 // 4]))   # and no summary
    with pytest.raises(BagError, match=rf"ok\.mcap: (chunk|record) at byte {chunk}"):
        read_bag_checked(bag)


def test_non_utf8_topic_in_the_summary_reads_the_checked_chunks(nominal, tmp_path):
    bag = _nominal_bag(tmp_path / "utf.mcap", nominal)
    data = bytearray(bag.read_bytes())
    at = data.rfind(b"/wheels")                     # the summary's Channel record
    assert at > _chunk_offsets(bag)[-1]
    data[at + 1] = 0xFF
    bag.write_bytes(bytes(data))
    checked = read_bag_checked(bag)
    assert len(checked.samples.samples) == 1600
    (w,) = checked.report.warnings
    assert w.kind == "summary_unreadable"
    assert w.message == (f"{bag}: summary or footer unreadable (damaged?): read sequentially "
                         f"to the end of its data, 1600 messages, the last logged at "
                         f"{(T0 + 399 * P) * 1e-9:.3f} s")


def test_non_utf8_metadata_yaml_is_an_error_naming_it(tmp_path):
    d = tmp_path / "bagdir"
    d.mkdir()
    (d / "metadata.yaml").write_bytes(b"rosbag2_bagfile_information:\n  x: \xff\xfe\n")
    (d / "bagdir_0.mcap").write_bytes(b"")
    with pytest.raises(BagError, match=r"bagdir/metadata\.yaml: not UTF-8 \(byte 34\)"):
        bag_files(d)
    (d / "metadata.yaml").write_text("[unclosed\n")
    with pytest.raises(BagError, match=r"metadata\.yaml: not valid YAML"):
        bag_files(d)
    (d / "metadata.yaml").write_text("version: 9\n")
    with pytest.raises(BagError, match=r"metadata\.yaml: no rosbag2_bagfile_information\."
                       "relative_file_paths list"):
        bag_files(d)


# -- 5. gap counting -------------------------------------------------------------------------
def test_gaps_are_intervals_longer_than_1_5_median_periods(tmp_path):
    jitter = [0, 3, -2, 5, 1, 0, -4, 2, 7, -1]          # ms, never past 1.5 periods
    idx = [i for i in range(200) if i not in (50, 120, 121, 122)]   # 1 + 3 lost
    rows = []
    for k, i in enumerate(idx):
        ns = T0 + i * P + jitter[k % len(jitter)] * 1_000_000
        rows.append((ns, "/gyro", sample_to_msg("gyro", ns * 1e-9, (0.0, 0.0, 0.0),
                                                stamp_ns=ns)))
    checked = read_bag_checked(_write(tmp_path / "g.mcap", rows))
    g = checked.report.stream_gaps["gyro"]
    assert GAP_FACTOR == 1.5
    assert g.period_s == pytest.approx(0.1, abs=2e-3)
    assert g.count == 2 and g.missing_samples == 4 and g.samples == 196
    assert [round(t, 1) for t, _ in g.gaps] == [4.9, 11.9]
    assert [round(x, 1) for _, x in g.gaps] == [0.2, 0.4]


# -- rosbag2 directories (the node's split log) -------------------------------------------------
def _split_dir(nominal, tmp_path, *, metadata=True):
    d = tmp_path / "fdi_log"
    d.mkdir()
    rows = sorted(_rows(nominal), key=lambda r: r[0])
    cut = [0, len(rows) // 3, 2 * len(rows) // 3, len(rows)]
    names = [f"fdi_log_{i}.mcap" for i in range(3)]
    for name, a, b in zip(names, cut, cut[1:], strict=False):
        _write(d / name, rows[a:b], compression="zstd")
    if metadata:
        files = "".join(f"    - {n}\n" for n in names)
        (d / "metadata.yaml").write_text(
            "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"
            f"  relative_file_paths:\n{files}")
    return d, names


def test_a_rosbag2_directory_replays_as_the_single_file(nominal, tmp_path, capsys):
    single = _nominal_bag(tmp_path / "one.mcap", nominal, compression="zstd")
    ref = read_bag_checked(single).samples.samples
    d, names = _split_dir(nominal, tmp_path)
    got = read_bag_checked(d)
    assert got.samples.samples == ref and got.report.warnings == ()
    s, _out, _err = _replay_json(capsys, tmp_path, d, "--strict")
    assert s["warnings"] == [] and s["stats"]["samples"] == 1600
    # without metadata.yaml: every .mcap, in natural order; an unlisted or missing file is
    # a warning
    (d / "metadata.yaml").unlink()
    assert bag_files(d) == [d / n for n in names]
    assert read_bag_checked(d).samples.samples == ref
    # a killed writer: metadata.yaml lists the finished parts; the part in progress is read
    (d / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  relative_file_paths: [fdi_log_0.mcap, "
        "fdi_log_1.mcap]\n")
    got = read_bag_checked(d)
    assert got.samples.samples == ref
    assert [w.message for w in got.report.warnings] == [
        f"{d / names[2]}: not listed in metadata.yaml (read: the part in progress when the "
        "writer stopped?)"]
    # a listed file missing; an unlisted file that is not a later part: not read
    (d / names[1]).rename(d / "results.mcap")
    w = {x.kind: x for x in read_bag_checked(d).report.warnings}
    assert "lists 'fdi_log_1.mcap', which is missing (not read)" in w["missing_file"].message
    unlisted = [x.message for x in read_bag_checked(d).report.warnings
                if x.kind == "unlisted_file"]
    assert f"{d / 'results.mcap'}: not listed in metadata.yaml (not read)" in unlisted
    assert bag_files(d) == [d / names[0], d / names[2]]


def test_the_bag_writers_split_directory_replays(nominal, tmp_path, capsys):
    """``BagWriter(directory=True, max_bytes=...)``: what fdi_node's split log is."""
    import inspect

    if "directory" not in inspect.signature(BagWriter).parameters:
        pytest.skip("BagWriter has no directory mode yet")
    d = tmp_path / "split"
    with BagWriter(d, directory=True, max_bytes=20_000, chunk_size=4000) as bag:
        for lt, topic, msg in sorted(_rows(nominal), key=lambda r: r[0]):
            bag.write(topic, msg, lt)
    assert len(list(d.glob("split_*.mcap"))) >= 3 and (d / "metadata.yaml").is_file()
    s, _out, _err = _replay_json(capsys, tmp_path, d, "--strict")
    assert s["warnings"] == [] and s["stats"]["samples"] == 1600


@pytest.mark.slow
def test_calibrate_reads_a_rosbag2_directory(nominal, tmp_path, capsys):
    from spacecraft_fdi.sim import load_sim_config
    from spacecraft_fdi.sim.scenario import scenario_from_dict
    from spacecraft_fdi.sim.simulator import simulate

    res = simulate(load_sim_config(), scenario_from_dict({"duration": 150.0, "seed": 8}),
                   truth=False)          # calibration needs >= 1000 samples per channel
    d, _names = _split_dir({s: (x.stamps_ns + T0, x.values) for s, x in res.streams.items()},
                           tmp_path)
    out = tmp_path / "thr.yaml"
    code = main(["calibrate", str(d), "--arrs", "paper", "--out", str(out), "--no-sequential",
                 "--strict"])
    _o, err = capsys.readouterr()
    assert code == 0, err
    assert out.is_file() and "warning" not in err
    cut = _truncated(nominal, tmp_path)
    assert main(["calibrate", str(cut), "--arrs", "paper", "--out", str(out),
                 "--no-sequential", "--strict"]) == 2
    assert "truncated at byte" in capsys.readouterr().err


def test_replay_bag_api_carries_warnings_and_gaps(nominal, tmp_path):
    from spacecraft_fdi.fdi import FdiConfig
    from spacecraft_fdi.fdi.pipeline import resolve_arrs

    r = replay_bag(_gapped(nominal, tmp_path),
                   config=FdiConfig.default(arrs=resolve_arrs("paper")))
    assert [w["kind"] for w in r.summary["warnings"]] == ["gaps"]
    assert r.summary["stream_gaps"]["wheels"]["count"] == 1


def test_crc_of_a_chunk_is_the_stored_crc32(nominal, tmp_path):
    """The check compares what the writer stored: crc32 of the uncompressed records."""
    bag = _nominal_bag(tmp_path / "c.mcap", nominal)
    data = bag.read_bytes()
    c = _chunk_offsets(bag)[0]
    _op, _len, _t0, _t1, size, crc, n = struct.unpack_from("<BQQQQII", data, c)
    start = c + 41 + n + 8
    assert crc == zlib.crc32(data[start:start + size]) != 0


# -- the node's own log -------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.ros
def test_the_nodes_own_log_with_malformed_joint_states_replays(tmp_path, ros_env, capsys):
    """fdi_node (a real process over DDS) counts and logs malformed JointStates; replay of its
    log skips exactly those, names them with their log times, and exits 0."""
    import signal

    from hil_tools import Listener, NodeProcess, fdi_node_args, kill_quietly, wait_matched
    from sensor_msgs.msg import JointState

    from spacecraft_fdi.ros.convert import stream_classes
    from spacecraft_fdi.ros.qos import sensor_qos

    feeder = Listener("h4_feeder")
    pubs = {s: feeder.node.create_publisher(c, f"/{s}", sensor_qos(reliable=True, depth=1000))
            for s, c in stream_classes().items()}
    log = tmp_path / "fdi_log.mcap"
    node = NodeProcess("spacecraft_fdi.ros.fdi_node",
                       fdi_node_args(log_path=log, params={"qos_reliability": "reliable",
                                                           "qos_depth": 1000}),
                       env=ros_env, log=tmp_path / "node.log")
    values = {"gyro": (0.0, 0.0, 0.0), "uv_sensor": (0.0, 0.0), "wheels": (0.0, 0.0, 0.0),
              "torque_cmd": (0.0, 0.0, 0.0)}
    bad = JointState()
    bad.name, bad.velocity = ["wheel1", "wheel2"], [1.0, 2.0]
    try:
        wait_matched(feeder, [*pubs.values(), *feeder.subs], timeout=60,
                     what="fdi_node subscriptions and publications")
        for k in range(250):
            for s, vals in values.items():
                pubs[s].publish(sample_to_msg(s, k * 0.1, vals))
            if k in (60, 120, 180):
                bad.header.stamp.sec = k // 10
                pubs["wheels"].publish(bad)
            feeder.spin(0.003)
        feeder.spin_until(lambda: any(r["stamp"] >= 24.0 for r in feeder.isolation)
                          and feeder.node_counters().get("conversion_errors") == "3", 60,
                          "the node's outputs up to 24 s and 3 conversion errors")
    finally:
        try:
            rc = node.stop(signal.SIGINT)
        finally:
            kill_quietly(node)
            feeder.close()
    assert rc == 0, node.text()[-3000:]
    bag = log if log.exists() else tmp_path / "fdi_log"
    s, _out, err = _replay_json(capsys, tmp_path, bag)
    (w,) = [w for w in s["warnings"] if w["kind"] == "malformed"]
    assert w["source"] == "/wheels" and w["count"] == 3 and len(w["times"]) == 3
    assert "field 'name' lacks joint 'wheel3'" in w["message"]
    assert "topic '/wheels': skipped 3 malformed messages" in err
    logged = sum(1 for _m in read_bag_raw(bag, topics=DEFAULT_TOPICS.values()))
    assert s["stats"]["samples"] == logged - 3 and s["ticks"] > 200
    code, _out, err = _replay(capsys, bag, "--strict")
    assert code == 2 and "first: malformed, /wheels" in err


def test_bag_report_median_is_numpy_s():
    # samples._median stands in for numpy.median (whose first call imports numpy.ma)
    from spacecraft_fdi.bag.samples import _median

    rng = np.random.default_rng(3)
    for n in range(1, 40):
        for x in (rng.normal(size=n), rng.integers(0, 10**12, n) * 1e-9):
            assert _median(x) == float(np.median(x))
