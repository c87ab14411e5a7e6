# SPDX-License-Identifier: Apache-2.0
"""ROS message conversion for the nodes: the interface-driven stream codecs, and the probe
simulator's ground truth.

Stream samples <-> messages are :mod:`spacecraft_fdi.bag.convert` (driven by the interface
file: topics, types, field paths; re-exported here). What is left here is the ground truth the
probe's simulator publishes (``sim_node``, ``simulate``), read back by the tests and the report:

======================= ================================ ======================================
/truth/angular_velocity geometry_msgs/Vector3Stamped     true body rates (rad/s), frame body
/truth/attitude         geometry_msgs/Vector3Stamped     phi, theta, psi (rad, small angles
                                                         about the frame rotating at w0)
/truth/wheels           sensor_msgs/JointState           velocity = true wheel speeds (rad/s),
                                                         effort = applied torque (N·m)
/truth/faults           diagnostic_msgs/DiagnosticArray  one status per component (name
                                                         ``truth/<component>``, hardware_id the
                                                         component), ERROR when its fault is
                                                         active else OK, values ``active``
                                                         (1/0) and ``deviation`` (what the
                                                         fault adds to the output; friction:
                                                         added torque N·m)
======================= ================================ ======================================

Stamps are ``builtin_interfaces/Time`` built from integer nanoseconds (exact).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import JointState

from spacecraft_fdi.bag.convert import (
    StreamCodec,
    codecs,
    default_interface,
    msg_to_sample,
    msg_to_sample_ns,
    sample_to_msg,
    time_from_ns,
    time_to_ns,
)
from spacecraft_fdi.contract import Interface
from spacecraft_fdi.errors import MessageError, UnknownNameError
from spacecraft_fdi.sim.names import COMPONENTS, WHEEL_JOINTS

__all__ = ["TRUTH_MSGTYPES", "TRUTH_TOPICS", "StreamCodec", "cdr_sample_decoder", "codecs",
           "msg_to_sample", "msg_to_sample_ns", "msg_to_truth", "msgtype_of_stream",
           "ros2msg_schema_of", "sample_to_msg", "stream_classes", "time_from_ns",
           "time_to_ns", "topic_of", "truth_to_msg"]

FRAME_TRUTH = "body"
"""frame_id of the ground-truth messages."""

TRUTH_TOPICS: dict[str, str] = {
    "truth_angular_velocity": "/truth/angular_velocity",
    "truth_attitude": "/truth/attitude",
    "truth_wheels": "/truth/wheels",
    "truth_faults": "/truth/faults",
}
"""Ground-truth stream -> topic."""

TRUTH_MSGTYPES: dict[str, str] = {
    "truth_angular_velocity": "geometry_msgs/msg/Vector3Stamped",
    "truth_attitude": "geometry_msgs/msg/Vector3Stamped",
    "truth_wheels": "sensor_msgs/msg/JointState",
    "truth_faults": "diagnostic_msgs/msg/DiagnosticArray",
}
"""Ground-truth stream -> ROS message type."""


def _iface(interface: Interface | None) -> Interface:
    return interface if interface is not None else default_interface()


def stream_classes(interface: Interface | None = None) -> dict[str, Any]:
    """Stream -> message class (``interface``: default the packaged probe's)."""
    return {name: c.cls for name, c in codecs(_iface(interface)).items()}


def topic_of(stream: str, interface: Interface | None = None) -> str:
    """Default topic of a stream or truth stream."""
    iface = _iface(interface)
    if stream in iface.topics:
        return iface.topics[stream]
    if stream in TRUTH_TOPICS:
        return TRUTH_TOPICS[stream]
    raise UnknownNameError(f"unknown stream '{stream}' (streams: {[*iface.topics, *TRUTH_TOPICS]})")


def msgtype_of_stream(stream: str, interface: Interface | None = None) -> str:
    """ROS message type name of a stream or truth stream."""
    iface = _iface(interface)
    if stream in iface.topics:
        return iface.stream(stream).msgtype
    if stream in TRUTH_MSGTYPES:
        return TRUTH_MSGTYPES[stream]
    raise UnknownNameError(f"unknown stream '{stream}'")


def _ns(stamp_s: float, stamp_ns: int | None) -> int:
    return round(stamp_s * 1e9) if stamp_ns is None else int(stamp_ns)


def truth_to_msg(stream: str, stamp_s: float, values: Sequence[float], *,
                 stamp_ns: int | None = None, out: Any = None) -> Any:
    """Build the message of one ground-truth sample (see the module table).

    ``out``: a message of the right type to fill in place (as in :func:`sample_to_msg`).
    """
    if out is not None and stream != "truth_faults":
        out.header.stamp.sec, out.header.stamp.nanosec = divmod(_ns(stamp_s, stamp_ns),
                                                                1_000_000_000)
        if stream == "truth_wheels":
            out.velocity = [float(v) for v in values[:3]]
            out.effort = [float(v) for v in values[3:6]]
        else:
            v = out.vector
            v.x, v.y, v.z = float(values[0]), float(values[1]), float(values[2])
        return out
    stamp = time_from_ns(_ns(stamp_s, stamp_ns))
    if stream in ("truth_angular_velocity", "truth_attitude"):
        msg = Vector3Stamped()
        msg.header.stamp = stamp
        msg.header.frame_id = FRAME_TRUTH
        msg.vector.x, msg.vector.y, msg.vector.z = (float(v) for v in values)
        return msg
    if stream == "truth_wheels":
        msg = JointState()
        msg.header.stamp = stamp
        msg.header.frame_id = FRAME_TRUTH
        msg.name = list(WHEEL_JOINTS)
        msg.velocity = [float(v) for v in values[:3]]
        msg.effort = [float(v) for v in values[3:6]]
        return msg
    if stream == "truth_faults":
        n = len(COMPONENTS)
        msg = DiagnosticArray()
        msg.header.stamp = stamp
        msg.header.frame_id = FRAME_TRUTH
        for i, comp in enumerate(COMPONENTS):
            active = float(values[i]) != 0.0
            msg.status.append(DiagnosticStatus(
                level=DiagnosticStatus.ERROR if active else DiagnosticStatus.OK,
                name=f"truth/{comp}", hardware_id=comp,
                message="fault active" if active else "no fault",
                values=[KeyValue(key="active", value="1" if active else "0"),
                        KeyValue(key="deviation", value=repr(float(values[n + i])))]))
        return msg
    raise MessageError(f"unknown truth stream '{stream}' (streams: {', '.join(TRUTH_TOPICS)})")


def msg_to_truth(stream: str, msg: Any) -> tuple[float, tuple[float, ...]]:
    """Inverse of :func:`truth_to_msg`: ``(stamp_s, values)``."""
    if stream in ("truth_angular_velocity", "truth_attitude"):
        v = msg.vector
        return time_to_ns(msg.header.stamp) * 1e-9, (v.x, v.y, v.z)
    if stream == "truth_wheels":
        return time_to_ns(msg.header.stamp) * 1e-9, (*msg.velocity, *msg.effort)
    if stream == "truth_faults":
        by_key = [{kv.key: kv.value for kv in st.values} for st in msg.status]
        active = tuple(float(d["active"]) for d in by_key)
        dev = tuple(float(d["deviation"]) for d in by_key)
        return time_to_ns(msg.header.stamp) * 1e-9, (*active, *dev)
    raise MessageError(f"unknown truth stream '{stream}'")


def cdr_sample_decoder(stream: str, msgtype: str, schema: str | bytes | None, *,
                       interface: Interface | None = None) -> Any:
    """:meth:`StreamCodec.cdr_decoder` of a stream of ``interface`` (default the probe's).

    Example:
        >>> from spacecraft_fdi.bag import serialize
        >>> dec = cdr_sample_decoder("uv_sensor", "geometry_msgs/msg/Vector3Stamped",
        ...                          ros2msg_schema_of("uv_sensor"))
        >>> dec(serialize(sample_to_msg("uv_sensor", 2.0, (0.5, -0.25)))[1])
        (2000000000, (0.5, -0.25))
    """
    table = codecs(_iface(interface))
    if stream not in table:
        return None
    return table[stream].cdr_decoder(msgtype, schema)


def ros2msg_schema_of(stream: str, interface: Interface | None = None) -> str:
    """The installed ros2msg schema text of a stream's message type."""
    from spacecraft_fdi.bag.schema import ros2msg_schema

    return ros2msg_schema(msgtype_of_stream(stream, interface))
