# SPDX-License-Identifier: Apache-2.0
"""Stream samples <-> ROS 2 messages (both directions; strict on the way in).

========== ====================== ================================================ ==========
stream     topic                  message                                          frame_id
========== ====================== ================================================ ==========
gyro       /gyro                  sensor_msgs/msg/Imu: angular_velocity x,y,z =    body
                                  g1,g2,g3 rad/s; orientation_covariance[0] = -1
                                  (no orientation), linear_acceleration_covariance
                                  [0] = -1 (no accelerometer), angular_velocity_
                                  covariance diagonal = sigma^2 when given
uv_sensor  /uv_sensor             geometry_msgs/msg/Vector3Stamped: x = phi_u,     uv_sensor
                                  y = theta_u (rad), z = 0
wheels     /wheels                sensor_msgs/msg/JointState: name wheel1..wheel3, body
                                  velocity = varpi1..3 rad/s (position, effort
                                  empty)
torque_cmd /torque_cmd            geometry_msgs/msg/Vector3Stamped: ux,uy,uz N·m   body
========== ====================== ================================================ ==========

Ground truth (simulator only):

====================== ========================= ============================================
/truth/angular_velocity geometry_msgs/Vector3Stamped wx, wy, wz (rad/s), frame body
/truth/attitude        geometry_msgs/Vector3Stamped phi, theta, psi (rad, small angles about
                                                 the frame rotating at w0), frame body
/truth/wheels          sensor_msgs/JointState    velocity = true varpi (rad/s), effort =
                                                 applied wheel torque (N·m)
/truth/faults          diagnostic_msgs/DiagnosticArray one status per component gyro1..wheel3
                                                 (name "truth/<component>", hardware_id the
                                                 component), level ERROR when a fault is
                                                 active else OK, values "active" (1/0) and
                                                 "deviation" (what the fault adds to the
                                                 output; friction: added torque N·m)
====================== ========================= ============================================

Stamps are ``builtin_interfaces/Time`` built from integer nanoseconds (exact).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import Imu, JointState

from spacecraft_fdi.errors import MessageError
from spacecraft_fdi.signals import COMPONENTS, DEFAULT_TOPICS, STREAMS, WHEEL_JOINTS

FRAME_BODY = "body"
"""frame_id of body-axis quantities (gyro, wheels, torque, truth)."""
FRAME_UV = "uv_sensor"
"""frame_id of the UV sensor angles."""

STREAM_MSGTYPES: dict[str, str] = {
    "gyro": "sensor_msgs/msg/Imu",
    "uv_sensor": "geometry_msgs/msg/Vector3Stamped",
    "wheels": "sensor_msgs/msg/JointState",
    "torque_cmd": "geometry_msgs/msg/Vector3Stamped",
}
"""Stream -> ROS message type."""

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

_CLASSES = {"gyro": Imu, "uv_sensor": Vector3Stamped, "wheels": JointState,
            "torque_cmd": Vector3Stamped}


def topic_of(stream: str) -> str:
    """Default topic of a stream or truth stream."""
    if stream in DEFAULT_TOPICS:
        return DEFAULT_TOPICS[stream]
    if stream in TRUTH_TOPICS:
        return TRUTH_TOPICS[stream]
    raise KeyError(f"unknown stream '{stream}' (streams: {[*DEFAULT_TOPICS, *TRUTH_TOPICS]})")


def msgtype_of_stream(stream: str) -> str:
    """ROS message type name of a stream or truth stream."""
    if stream in STREAM_MSGTYPES:
        return STREAM_MSGTYPES[stream]
    if stream in TRUTH_MSGTYPES:
        return TRUTH_MSGTYPES[stream]
    raise KeyError(f"unknown stream '{stream}'")


def time_from_ns(ns: int) -> Time:
    """``builtin_interfaces/Time`` from integer nanoseconds (>= 0)."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


def time_to_ns(t: Any) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _ns(stamp_s: float, stamp_ns: int | None) -> int:
    return round(stamp_s * 1e9) if stamp_ns is None else int(stamp_ns)


def sample_to_msg(stream: str, stamp_s: float, values: Sequence[float], *,
                  stamp_ns: int | None = None, frame_id: str | None = None,
                  gyro_sigma: float | None = None, out: Any = None) -> Any:
    """Build the message of one stream sample.

    Args:
        stream: ``gyro``, ``uv_sensor``, ``wheels`` or ``torque_cmd``.
        stamp_s: Stamp, s (``stamp_ns`` overrides it exactly).
        values: The stream's values in ``signals.STREAMS`` order.
        frame_id: Overrides the documented frame id.
        gyro_sigma: Gyro noise sigma (rad/s) for the Imu angular_velocity_covariance diagonal.
        out: A message of the right type to fill in place and return (saves allocations on
            hot paths; the caller must not keep references to earlier contents).

    Example:
        >>> sample_to_msg("uv_sensor", 1.5, (0.01, -0.02)).vector.y
        -0.02
    """
    names = STREAMS.get(stream)
    if names is None:
        raise MessageError(f"unknown stream '{stream}' (streams: {', '.join(STREAMS)})")
    if len(values) != len(names):
        raise MessageError(f"stream '{stream}': {len(values)} values, expected {len(names)} "
                           f"({', '.join(names)})")
    sec, nsec = divmod(_ns(stamp_s, stamp_ns), 1_000_000_000)
    if out is not None:
        msg = out
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        if stream == "gyro":
            av = msg.angular_velocity
            av.x, av.y, av.z = float(values[0]), float(values[1]), float(values[2])
        elif stream == "wheels":
            msg.velocity = [float(v) for v in values]
        else:
            v = msg.vector
            v.x, v.y = float(values[0]), float(values[1])
            if stream == "torque_cmd":
                v.z = float(values[2])
        return msg
    stamp = Time(sec=sec, nanosec=nsec)
    if stream == "gyro":
        msg = Imu()
        msg.header.stamp = stamp
        msg.header.frame_id = frame_id or FRAME_BODY
        msg.angular_velocity.x = float(values[0])
        msg.angular_velocity.y = float(values[1])
        msg.angular_velocity.z = float(values[2])
        msg.orientation_covariance[0] = -1.0
        msg.linear_acceleration_covariance[0] = -1.0
        if gyro_sigma is not None:
            var = float(gyro_sigma) ** 2
            msg.angular_velocity_covariance[0] = var
            msg.angular_velocity_covariance[4] = var
            msg.angular_velocity_covariance[8] = var
        return msg
    if stream == "wheels":
        msg = JointState()
        msg.header.stamp = stamp
        msg.header.frame_id = frame_id or FRAME_BODY
        msg.name = list(WHEEL_JOINTS)
        msg.velocity = [float(v) for v in values]
        return msg
    msg = Vector3Stamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id or (FRAME_UV if stream == "uv_sensor" else FRAME_BODY)
    msg.vector.x = float(values[0])
    msg.vector.y = float(values[1])
    if stream == "torque_cmd":
        msg.vector.z = float(values[2])
    return msg


def msg_to_sample(stream: str, msg: Any, *,
                  topic: str | None = None) -> tuple[float, tuple[float, ...]]:
    """Return ``(stamp_s, values)`` of a stream message (strict).

    NaN and inf values pass through (the FDI core marks them INVALID); structural problems
    raise.

    Raises:
        MessageError: wrong message type, a JointState without one of wheel1..3 or with
            mismatched name/velocity lengths (the message names the topic and the field).

    Example:
        >>> m = sample_to_msg("wheels", 2.0, (1.0, 2.0, 3.0))
        >>> msg_to_sample("wheels", m)
        (2.0, (1.0, 2.0, 3.0))
    """
    stamp_ns, values = msg_to_sample_ns(stream, msg, topic=topic)
    return stamp_ns * 1e-9, values


def msg_to_sample_ns(stream: str, msg: Any, *,
                     topic: str | None = None) -> tuple[int, tuple[float, ...]]:
    """Like :func:`msg_to_sample` with the stamp in integer nanoseconds."""
    where = topic or DEFAULT_TOPICS.get(stream, stream)
    cls = _CLASSES.get(stream)
    if cls is None:
        raise MessageError(f"unknown stream '{stream}' (streams: {', '.join(STREAMS)})")
    if not isinstance(msg, cls):
        raise MessageError(f"topic '{where}': expected a {STREAM_MSGTYPES[stream]}, "
                           f"got {type(msg).__module__}.{type(msg).__name__}")
    ns = time_to_ns(msg.header.stamp)
    if stream == "gyro":
        av = msg.angular_velocity
        return ns, (float(av.x), float(av.y), float(av.z))
    if stream == "uv_sensor":
        return ns, (float(msg.vector.x), float(msg.vector.y))
    if stream == "torque_cmd":
        v = msg.vector
        return ns, (float(v.x), float(v.y), float(v.z))
    names = list(msg.name)
    vel = list(msg.velocity)
    if len(vel) != len(names):
        raise MessageError(f"topic '{where}': field 'velocity' has {len(vel)} entries for "
                           f"{len(names)} names in field 'name'")
    out = []
    for joint in WHEEL_JOINTS:
        if joint not in names:
            raise MessageError(f"topic '{where}': field 'name' lacks joint '{joint}' "
                               f"(got {names}; expected {list(WHEEL_JOINTS)})")
        out.append(float(vel[names.index(joint)]))
    return ns, tuple(out)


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
        msg.header.frame_id = FRAME_BODY
        msg.vector.x, msg.vector.y, msg.vector.z = (float(v) for v in values)
        return msg
    if stream == "truth_wheels":
        msg = JointState()
        msg.header.stamp = stamp
        msg.header.frame_id = FRAME_BODY
        msg.name = list(WHEEL_JOINTS)
        msg.velocity = [float(v) for v in values[:3]]
        msg.effort = [float(v) for v in values[3:6]]
        return msg
    if stream == "truth_faults":
        n = len(COMPONENTS)
        msg = DiagnosticArray()
        msg.header.stamp = stamp
        msg.header.frame_id = FRAME_BODY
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


def cdr_sample_decoder(stream: str, msgtype: str, schema: str | bytes | None = None
                       ) -> Any:
    """A fast ``data -> (stamp_ns, values) | None`` for raw CDR of a stream message, or
    ``None`` when there is none for this stream/type/schema.

    The decoder gives exactly ``msg_to_sample_ns(stream, deserialize_message(data, cls))``
    for the buffers it accepts; it returns ``None`` for anything else (other encapsulation,
    a buffer that is not exactly the encoded length, JointState names other than
    wheel1..wheel3 in that order or velocity of another length...), and the caller takes
    the generic path (``deserialize_message`` + :func:`msg_to_sample_ns`), which also
    raises the errors. ``schema`` is the bag's ros2msg text for the channel: unless it is
    the installed definition (comments ignored) there is no fast decoder.

    Example:
        >>> from spacecraft_fdi.bag import serialize
        >>> dec = cdr_sample_decoder("uv_sensor", "geometry_msgs/msg/Vector3Stamped",
        ...                          ros2msg_schema_of("uv_sensor"))
        >>> dec(serialize(sample_to_msg("uv_sensor", 2.0, (0.5, -0.25)))[1])
        (2000000000, (0.5, -0.25))
    """
    from spacecraft_fdi.bag import cdr

    if STREAM_MSGTYPES.get(stream) != msgtype or not cdr.schema_matches(msgtype, schema):
        return None
    giga = 1_000_000_000
    if stream == "gyro":
        imu = cdr.decode_imu_angular_velocity

        def gyro(data: bytes) -> tuple[int, tuple[float, ...]] | None:
            r = imu(data)
            if r is None:
                return None
            return r[0] * giga + r[1], (r[2], r[3], r[4])
        return gyro
    if stream in ("uv_sensor", "torque_cmd"):
        v3s = cdr.decode_vector3_stamped
        if stream == "uv_sensor":
            def uv(data: bytes) -> tuple[int, tuple[float, ...]] | None:
                r = v3s(data)
                if r is None:
                    return None
                return r[0] * giga + r[1], (r[2], r[3])
            return uv

        def torque(data: bytes) -> tuple[int, tuple[float, ...]] | None:
            r = v3s(data)
            if r is None:
                return None
            return r[0] * giga + r[1], (r[2], r[3], r[4])
        return torque
    js = cdr.decode_joint_state
    joints = tuple(WHEEL_JOINTS)

    def wheels(data: bytes) -> tuple[int, tuple[float, ...]] | None:
        r = js(data)
        if r is None or r[2] != joints or len(r[4]) != len(joints):
            return None
        return r[0] * giga + r[1], r[4]
    return wheels


def ros2msg_schema_of(stream: str) -> str:
    """The installed ros2msg schema text of a stream's message type."""
    from spacecraft_fdi.bag.schema import ros2msg_schema

    return ros2msg_schema(msgtype_of_stream(stream))
