# SPDX-License-Identifier: Apache-2.0
"""Names shared by the simulator, the FDI core and the ROS adapters (no ROS imports).

A *stream* is one sensor or command topic; its values map, in order, to model signal names.
A *component* is a unit that can fail; it has one fault of the model and is the target name
used by simulation scenarios.
"""

from __future__ import annotations

from types import MappingProxyType

STREAMS: MappingProxyType[str, tuple[str, ...]] = MappingProxyType({
    "gyro": ("g1", "g2", "g3"),            # rad/s, sensor_msgs/Imu angular_velocity x, y, z
    "uv_sensor": ("phi_u", "theta_u"),     # rad, geometry_msgs/Vector3Stamped x, y
    "wheels": ("varpi1", "varpi2", "varpi3"),  # rad/s, sensor_msgs/JointState velocity
    "torque_cmd": ("ux", "uy", "uz"),      # N*m, geometry_msgs/Vector3Stamped x, y, z
})
"""Stream name -> model signal names carried, in message order."""

DEFAULT_TOPICS: MappingProxyType[str, str] = MappingProxyType({
    "gyro": "/gyro",
    "uv_sensor": "/uv_sensor",
    "wheels": "/wheels",
    "torque_cmd": "/torque_cmd",
})
"""Stream name -> default ROS topic."""

WHEEL_JOINTS: tuple[str, ...] = ("wheel1", "wheel2", "wheel3")
"""JointState names of the wheels, in the order of STREAMS['wheels']."""

COMPONENTS: MappingProxyType[str, tuple[str, str]] = MappingProxyType({
    "gyro1": ("f1", "g1"),
    "gyro2": ("f2", "g2"),
    "gyro3": ("f3", "g3"),
    "uv_x": ("f_phi", "phi_u"),
    "uv_y": ("f_theta", "theta_u"),
    "wheel1": ("f_w1", "varpi1"),
    "wheel2": ("f_w2", "varpi2"),
    "wheel3": ("f_w3", "varpi3"),
})
"""Component (scenario target, diagnostics name) -> (model fault, measured signal)."""

FAULT_COMPONENT: MappingProxyType[str, str] = MappingProxyType(
    {fault: comp for comp, (fault, _sig) in COMPONENTS.items()}
)
"""Model fault -> component."""


def stream_of(signal: str) -> str:
    """Return the stream that carries a model signal.

    Raises:
        KeyError: no stream carries it.
    """
    for stream, names in STREAMS.items():
        if signal in names:
            return stream
    raise KeyError(f"no stream carries signal '{signal}' (streams: {dict(STREAMS)})")
