# SPDX-License-Identifier: Apache-2.0
"""The field layout of the ROS 2 message types an interface file may name (ROS-free).

The interface loader checks every field path against these layouts without importing a ROS
message package, so a typo in ``angular_velocity.y`` is a one-line error on a machine without
ROS too. The built-in layouts (:data:`SUPPORTED`) are the Jazzy definitions
(``ros2/common_interfaces``) of the types a spacecraft bus commonly publishes;
``test/interface/test_interface_files.py`` compares them with the installed message classes
where those import.

Any other type is allowed when its definition is installed: its layout is then read from the
``.msg`` files of its package (:mod:`spacecraft_fdi.interface.msgdef`: ``share/<pkg>/msg/``
under ``AMENT_PREFIX_PATH``, text only, no ROS import), and :func:`unsupported_reason` says
why a type is refused (no definition found, a malformed one).

A layout maps each field to its kind: ``float64``, ``string``, a nested type name, or an array
``float64[9]`` (fixed) / ``float64[]`` (sequence) / ``string[]``.

Example:
    >>> field_kind("sensor_msgs/msg/Imu", ("angular_velocity", "x"))
    'float64'
    >>> has_header("std_msgs/msg/Float64MultiArray")
    False
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cache
from types import MappingProxyType

from spacecraft_fdi.errors import MessageError, UnknownNameError
from spacecraft_fdi.interface import msgdef

_V3 = {"x": "float64", "y": "float64", "z": "float64"}
_TYPES: dict[str, dict[str, str]] = {
    "std_msgs/msg/Header": {"stamp": "builtin_interfaces/msg/Time", "frame_id": "string"},
    "builtin_interfaces/msg/Time": {"sec": "int32", "nanosec": "uint32"},
    "geometry_msgs/msg/Vector3": dict(_V3),
    "geometry_msgs/msg/Point": dict(_V3),
    "geometry_msgs/msg/Quaternion": {**_V3, "w": "float64"},
    "geometry_msgs/msg/Twist": {"linear": "geometry_msgs/msg/Vector3",
                                "angular": "geometry_msgs/msg/Vector3"},
    "geometry_msgs/msg/Accel": {"linear": "geometry_msgs/msg/Vector3",
                                "angular": "geometry_msgs/msg/Vector3"},
    "geometry_msgs/msg/Wrench": {"force": "geometry_msgs/msg/Vector3",
                                 "torque": "geometry_msgs/msg/Vector3"},
    "geometry_msgs/msg/Vector3Stamped": {"header": "std_msgs/msg/Header",
                                         "vector": "geometry_msgs/msg/Vector3"},
    "geometry_msgs/msg/PointStamped": {"header": "std_msgs/msg/Header",
                                       "point": "geometry_msgs/msg/Point"},
    "geometry_msgs/msg/QuaternionStamped": {"header": "std_msgs/msg/Header",
                                            "quaternion": "geometry_msgs/msg/Quaternion"},
    "geometry_msgs/msg/TwistStamped": {"header": "std_msgs/msg/Header",
                                       "twist": "geometry_msgs/msg/Twist"},
    "geometry_msgs/msg/AccelStamped": {"header": "std_msgs/msg/Header",
                                       "accel": "geometry_msgs/msg/Accel"},
    "geometry_msgs/msg/WrenchStamped": {"header": "std_msgs/msg/Header",
                                        "wrench": "geometry_msgs/msg/Wrench"},
    "sensor_msgs/msg/Imu": {
        "header": "std_msgs/msg/Header",
        "orientation": "geometry_msgs/msg/Quaternion", "orientation_covariance": "float64[9]",
        "angular_velocity": "geometry_msgs/msg/Vector3",
        "angular_velocity_covariance": "float64[9]",
        "linear_acceleration": "geometry_msgs/msg/Vector3",
        "linear_acceleration_covariance": "float64[9]"},
    "sensor_msgs/msg/JointState": {"header": "std_msgs/msg/Header", "name": "string[]",
                                   "position": "float64[]", "velocity": "float64[]",
                                   "effort": "float64[]"},
    "sensor_msgs/msg/MagneticField": {"header": "std_msgs/msg/Header",
                                      "magnetic_field": "geometry_msgs/msg/Vector3",
                                      "magnetic_field_covariance": "float64[9]"},
    "sensor_msgs/msg/FluidPressure": {"header": "std_msgs/msg/Header",
                                      "fluid_pressure": "float64", "variance": "float64"},
    "sensor_msgs/msg/Temperature": {"header": "std_msgs/msg/Header",
                                    "temperature": "float64", "variance": "float64"},
    "std_msgs/msg/Float64MultiArray": {"layout": "std_msgs/msg/MultiArrayLayout",
                                       "data": "float64[]"},
    "std_msgs/msg/MultiArrayLayout": {"dim": "std_msgs/msg/MultiArrayDimension[]",
                                      "data_offset": "uint32"},
    "std_msgs/msg/MultiArrayDimension": {"label": "string", "size": "uint32",
                                         "stride": "uint32"},
    "std_msgs/msg/Float64": {"data": "float64"},
    "std_msgs/msg/Float32": {"data": "float32"},
    "std_msgs/msg/Float32MultiArray": {"layout": "std_msgs/msg/MultiArrayLayout",
                                       "data": "float32[]"},
    "geometry_msgs/msg/Pose": {"position": "geometry_msgs/msg/Point",
                               "orientation": "geometry_msgs/msg/Quaternion"},
    "geometry_msgs/msg/PoseStamped": {"header": "std_msgs/msg/Header",
                                      "pose": "geometry_msgs/msg/Pose"},
    "sensor_msgs/msg/BatteryState": {
        "header": "std_msgs/msg/Header", "voltage": "float32", "temperature": "float32",
        "current": "float32", "charge": "float32", "capacity": "float32",
        "design_capacity": "float32", "percentage": "float32", "power_supply_status": "uint8",
        "power_supply_health": "uint8", "power_supply_technology": "uint8", "present": "bool",
        "cell_voltage": "float32[]", "cell_temperature": "float32[]", "location": "string",
        "serial_number": "string"},
    "sensor_msgs/msg/RelativeHumidity": {"header": "std_msgs/msg/Header",
                                         "relative_humidity": "float64", "variance": "float64"},
    "sensor_msgs/msg/Illuminance": {"header": "std_msgs/msg/Header",
                                    "illuminance": "float64", "variance": "float64"},
    "sensor_msgs/msg/Range": {"header": "std_msgs/msg/Header", "radiation_type": "uint8",
                              "field_of_view": "float32", "min_range": "float32",
                              "max_range": "float32", "range": "float32",
                              "variance": "float32"},
}

SUPPORTED: tuple[str, ...] = (
    "sensor_msgs/msg/Imu", "geometry_msgs/msg/Vector3Stamped",
    "geometry_msgs/msg/PointStamped", "geometry_msgs/msg/QuaternionStamped",
    "geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/AccelStamped",
    "geometry_msgs/msg/WrenchStamped", "sensor_msgs/msg/JointState",
    "sensor_msgs/msg/MagneticField", "sensor_msgs/msg/FluidPressure",
    "sensor_msgs/msg/Temperature", "std_msgs/msg/Float64MultiArray", "std_msgs/msg/Float64",
    "std_msgs/msg/Float32", "std_msgs/msg/Float32MultiArray", "geometry_msgs/msg/Vector3",
    "geometry_msgs/msg/Point", "geometry_msgs/msg/Quaternion", "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/Accel", "geometry_msgs/msg/Wrench", "geometry_msgs/msg/Pose",
    "geometry_msgs/msg/PoseStamped", "sensor_msgs/msg/BatteryState",
    "sensor_msgs/msg/RelativeHumidity", "sensor_msgs/msg/Illuminance", "sensor_msgs/msg/Range",
)
"""Message types with a built-in layout (checked without ROS; the standard ones sensor
drivers publish). Any other type whose ``.msg`` definition is installed is allowed too."""

LAYOUTS: Mapping[str, Mapping[str, str]] = MappingProxyType(
    {k: MappingProxyType(v) for k, v in _TYPES.items()})
"""Message type -> field -> kind (module docstring)."""

NUMERIC = frozenset({"float64", "float32", "int8", "uint8", "int16", "uint16", "int32",
                     "uint32", "int64", "uint64", "bool"})
"""Leaf kinds a model signal can be read from (a ``bool`` reads 0 or 1)."""


def layout_of(msgtype: str) -> Mapping[str, str] | None:
    """``field -> kind`` of a message type: the built-in layout, else the installed
    definition's (:mod:`~spacecraft_fdi.interface.msgdef`), else ``None`` (no definition or a
    malformed one: :func:`unsupported_reason` says which)."""
    known = LAYOUTS.get(msgtype)
    if known is not None:
        return known
    return _installed_layout(msgtype)


@cache
def _installed_layout(msgtype: str) -> Mapping[str, str] | None:
    try:
        defs = msgdef.installed_definitions(msgtype)
    except MessageError:
        return None
    return MappingProxyType(msgdef.layout(defs, msgdef.normalize_type(msgtype)))


def unsupported_reason(msgtype: object) -> str | None:
    """Why an interface cannot name ``msgtype``, or ``None`` when it can (a built-in layout,
    or an installed definition that parses).

    Example:
        >>> unsupported_reason("sensor_msgs/msg/BatteryState") is None
        True
        >>> unsupported_reason("sensor_msgs/BatteryState")
        "not 'pkg/msg/Name'"
    """
    if not isinstance(msgtype, str) or len(msgtype.split("/")) != 3 or \
            msgtype.split("/")[1] != "msg":
        return "not 'pkg/msg/Name'"
    if msgtype in LAYOUTS:
        return None
    try:
        msgdef.normalize_type(msgtype)
        msgdef.installed_definitions(msgtype)
    except MessageError as exc:
        return f"no built-in layout, and {exc}"
    return None


def has_header(msgtype: str) -> bool:
    """Whether ``msgtype`` has a ``std_msgs/Header`` (else its stamp is the receipt time)."""
    return (layout_of(msgtype) or {}).get("header") == "std_msgs/msg/Header"


def split_kind(kind: str) -> tuple[str, str | None]:
    """``("float64", "9")`` for ``float64[9]``, ``("float64", "")`` for ``float64[]``,
    ``("float64", None)`` for a scalar."""
    if kind.endswith("]"):
        base, _, size = kind[:-1].partition("[")
        return base, size
    return kind, None


def field_kind(msgtype: str, attrs: Sequence[str]) -> str:
    """The kind of the field reached through ``attrs`` (attribute names) from ``msgtype``.

    Raises:
        UnknownNameError: a name that is not a field (the message names the type and its fields).
    """
    kind = msgtype
    for i, name in enumerate(attrs):
        base, size = split_kind(kind)
        layout = layout_of(base) if "/" in base else None
        if layout is None or size is not None:
            where = ".".join(attrs[:i]) or msgtype
            raise UnknownNameError(f"'{where}' is a {kind}, it has no field '{name}'")
        if name not in layout:
            where = ".".join(attrs[:i])
            owner = f"{base} field '{where}'" if where else base
            raise UnknownNameError(f"{owner} has no field '{name}' (fields: {', '.join(layout)})")
        kind = layout[name]
    return kind
