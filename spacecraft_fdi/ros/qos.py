# SPDX-License-Identifier: Apache-2.0
"""QoS profiles shared by the nodes.

Lossless input (issue 16): a *reliable* subscription whose KEEP_LAST history fills up while
the executor is busy still loses the oldest samples (the DDS reader cache overwrites them, and
acknowledged samples are never resent). fdi_node therefore subscribes reliable inputs with a
history of at least :data:`RELIABLE_MIN_DEPTH` samples per topic (:func:`input_depth`): 10 s of
backlog at x50 real time (500 messages/s per topic), a few MB at most. Best-effort inputs keep
``qos_depth`` as given (sensor-data semantics: newest data wins).
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

RELIABLE_MIN_DEPTH = 5000
"""Smallest history depth (messages per topic) of fdi_node's reliable input subscriptions."""


def input_depth(qos_depth: int, *, reliable: bool) -> int:
    """History depth fdi_node uses for its inputs: ``qos_depth``, raised to
    :data:`RELIABLE_MIN_DEPTH` for reliable subscriptions."""
    return max(int(qos_depth), RELIABLE_MIN_DEPTH) if reliable else int(qos_depth)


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
