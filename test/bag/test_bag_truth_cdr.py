# SPDX-License-Identifier: Apache-2.0
"""``/truth/faults`` from raw CDR (bag/cdr.py ``decode_diagnostic_array``, bag/convert.py
``truth_faults_active_cdr``): the same ``(stamp_s, active)`` as rclpy's ``deserialize_message``
+ ``truth_faults_active``, and ``None`` (the caller's fallback to rclpy) for anything else."""

from __future__ import annotations

import pytest

from spacecraft_fdi.bag.cdr import decode_diagnostic_array
from spacecraft_fdi.bag.convert import truth_faults_active, truth_faults_active_cdr

TYPE = "diagnostic_msgs/msg/DiagnosticArray"


def _array(values: list[list[tuple[str, str]]], *, sec: int = 1850, nanosec: int = 7):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    msg = DiagnosticArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = "truth"
    msg.status = [DiagnosticStatus(level=DiagnosticStatus.WARN if i else DiagnosticStatus.OK,
                                   name=f"unit{i}", message="", hardware_id="hw" * i,
                                   values=[KeyValue(key=k, value=v) for k, v in kv])
                  for i, kv in enumerate(values)]
    return msg


@pytest.mark.parametrize("values", [
    [],
    [[("active", "0")], [("active", "0"), ("magnitude", "0.0")]],
    [[("fault", "f1"), ("active", "1")], [("active", "0")], []],
    [[("active", "0.5"), ("note", "")]],
])
def test_raw_cdr_truth_equals_the_rclpy_path(values):
    from rclpy.serialization import serialize_message

    msg = _array(values)
    data = serialize_message(msg)
    r = decode_diagnostic_array(data)
    assert r is not None and r[:2] == (1850, 7)
    assert [list(p) for p in r[2]] == values
    assert truth_faults_active_cdr(TYPE, data) == truth_faults_active(msg)


def test_anything_else_falls_back_to_rclpy():
    from rclpy.serialization import serialize_message

    data = serialize_message(_array([[("active", "yes")]]))
    with pytest.raises(ValueError, match="could not convert"):
        truth_faults_active(_array([[("active", "yes")]]))   # the fallback's error, as before
    assert truth_faults_active_cdr(TYPE, data) is None
    good = serialize_message(_array([[("active", "1")]]))
    assert decode_diagnostic_array(good[:-1]) is None
    assert decode_diagnostic_array(good + b"\x00") is None
    assert truth_faults_active_cdr("std_msgs/msg/String", good) is None


def _truth_bag(path, truth: list[tuple[int, object]]):
    """A bag with one gyro sample per truth message (``truth``: (stamp ns, message))."""
    from spacecraft_fdi.bag import BagWriter, serialize
    from spacecraft_fdi.ros.convert import sample_to_msg

    with BagWriter(path) as bag:
        for ns, msg in truth:
            msgtype, data = serialize(sample_to_msg("gyro", 0.0, (1.0, 2.0, 3.0), stamp_ns=ns))
            bag.write_serialized("/gyro", msgtype, data, ns)
            bag.write("/truth/faults", msg, ns)


def test_repeated_quiet_truth_is_skipped_and_the_onset_is_exact(tmp_path):
    """Quiet truth messages equal but for the stamp are skipped undecoded (bag/samples.py);
    the first active one still gives the onset, on the fast and the generic path alike, and a
    quiet message with other content is decoded (and found quiet) again."""
    from spacecraft_fdi.bag.samples import read_bag_checked

    quiet = [[("active", "0")], [("active", "0"), ("magnitude", "0.0")]]
    other = [[("active", "0")], [("active", "0.0"), ("magnitude", "1.0")]]
    active = [[("active", "0")], [("active", "1"), ("magnitude", "1.0")]]
    truth = [(k * 100_000_000, _array(quiet, sec=k // 10, nanosec=(k % 10) * 100_000_000))
             for k in range(30)]
    truth[12] = (1_200_000_000, _array(other, sec=1, nanosec=200_000_000))
    truth[25] = (2_500_000_000, _array(active, sec=2, nanosec=500_000_000))
    _truth_bag(tmp_path / "t.mcap", truth)
    for fast in (True, False):
        got = read_bag_checked(tmp_path / "t.mcap", fast=fast).samples
        assert got.fault_onset_s == pytest.approx(2.5, abs=1e-12), fast
        assert len(got.samples) == 30


def test_truth_that_differs_only_in_encapsulation_is_decoded(tmp_path):
    """A buffer equal to the last quiet one beyond the stamp but with another encapsulation
    header is not skipped: it takes the generic path, whose error (its length check: the
    counts read big-endian run past the end) is reported as a malformed truth message; the
    onset is still found later."""
    from rclpy.serialization import serialize_message

    from spacecraft_fdi.bag import BagWriter, serialize
    from spacecraft_fdi.bag.samples import read_bag_checked
    from spacecraft_fdi.ros.convert import sample_to_msg

    quiet = serialize_message(_array([[("active", "0")]], sec=0, nanosec=0))
    odd = b"\x00\x00\x00\x00" + quiet[4:]                 # big-endian encapsulation id
    act = serialize_message(_array([[("active", "1")]], sec=0, nanosec=300_000_000))
    with BagWriter(tmp_path / "e.mcap") as bag:
        for k, data in enumerate([quiet, quiet, odd, act]):
            ns = k * 100_000_000
            msgtype, g = serialize(sample_to_msg("gyro", 0.0, (1.0, 2.0, 3.0), stamp_ns=ns))
            bag.write_serialized("/gyro", msgtype, g, ns)
            bag.write_serialized("/truth/faults", TYPE, data, ns)
    checked = read_bag_checked(tmp_path / "e.mcap")
    assert checked.samples.fault_onset_s == pytest.approx(0.3, abs=1e-12)
    # the generic path's length check refuses it first (its counts read big-endian)
    assert "bytes end inside a diagnostic_msgs/msg/DiagnosticArray" in " ".join(
        w.message for w in checked.report.warnings)
