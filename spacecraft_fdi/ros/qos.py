"""QoS profiles shared by the nodes."""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)


def sensor_qos(*, reliable: bool = False, depth: int = 5) -> QoSProfile:
    """Sensor-data QoS (best effort, keep last ``depth``, volatile); ``reliable`` switches to
    reliable delivery (matches both reliable and best-effort subscribers)."""
    if not reliable and depth == 5:
        return qos_profile_sensor_data
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )
