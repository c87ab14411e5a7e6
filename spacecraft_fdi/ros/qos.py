# SPDX-License-Identifier: Apache-2.0
"""QoS profiles shared by the nodes.

Lossless input (issue 16): a *reliable* subscription whose KEEP_LAST history fills up while
the executor is busy still loses the oldest samples (the DDS reader cache overwrites them, and
acknowledged samples are never resent). A reliable KEEP_LAST *writer* is bounded the same way:
DDS promises the last ``depth`` samples only, so a writer whose history fills with samples a
briefly descheduled reader has not acknowledged yet drops the oldest (at x50 a 5-deep writer
holds 10 ms of a 10 Hz topic; a whole-suite run on 2 busy cores lost a few of 3000 that way).
Both nodes therefore give a reliable topic a history of at least :data:`RELIABLE_MIN_DEPTH`
samples (:func:`history_depth`: fdi_node's input subscriptions, sim_node's sensor and truth
publishers): 10 s of backlog at x50 real time (500 messages/s per topic), a few MB at most.
Best-effort topics keep ``qos_depth`` as given (sensor-data semantics: newest data wins).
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
"""Smallest history depth (messages per topic) of a reliable sample topic: fdi_node's input
subscriptions, sim_node's publishers."""


def history_depth(qos_depth: int, *, reliable: bool) -> int:
    """History depth of a sample topic (fdi_node's inputs, sim_node's outputs): ``qos_depth``,
    raised to :data:`RELIABLE_MIN_DEPTH` when reliable.

    >>> history_depth(5, reliable=False), history_depth(5, reliable=True)
    (5, 5000)
    """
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
