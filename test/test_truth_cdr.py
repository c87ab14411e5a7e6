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
