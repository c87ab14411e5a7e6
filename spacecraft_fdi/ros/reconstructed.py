# SPDX-License-Identifier: Apache-2.0
"""``fdi/reconstructed/<stream>``: accommodated sensor streams, in the stream's own type.

For an isolated sensor fault the core gives a reconstructed value of the faulty signal each
tick (``FdiOutput.reconstructed``, ``fdi/accommodation.py``). This adapter publishes it as the
sensor's own message (the interface's :class:`~spacecraft_fdi.bag.convert.StreamCodec`, by its
field paths): the stream's sample at the tick with the faulty channel replaced, stamped with
the tick. A consumer (the flight software's attitude estimator) remaps its input to the
relative topic ``fdi/reconstructed/<stream>`` (``<stream>`` made a valid token:
:func:`~spacecraft_fdi.interface.rosnames.topic_token`) and receives healthy messages while a
sensor of that stream is isolated, none otherwise (it then falls back to its own input, or
holds). A tick where the unit is FAULT but no value can be given publishes nothing; the
reason is in ``/fdi/isolation`` and the count in ``/diagnostics`` (``core.unreconstructed``).

Example:
    >>> reconstructed_topic("gyro"), reconstructed_topic("star tracker")
    ('fdi/reconstructed/gyro', 'fdi/reconstructed/star_tracker')
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any

from spacecraft_fdi.interface.rosnames import topic_token

if TYPE_CHECKING:
    from spacecraft_fdi.bag.convert import StreamCodec
    from spacecraft_fdi.contract import FdiOutput

RECONSTRUCTED_NAMESPACE = "fdi/reconstructed"
"""Relative namespace of the reconstructed streams (under the node's namespace)."""


def reconstructed_topic(stream: str) -> str:
    """The relative topic of a stream's reconstruction."""
    return f"{RECONSTRUCTED_NAMESPACE}/{topic_token(stream)}"


def reconstructed_messages(out: FdiOutput, codecs: Mapping[str, StreamCodec]
                           ) -> Iterator[tuple[str, Any]]:
    """``(stream, message)`` for each reconstruction of ``out`` that has a value."""
    for rec in out.reconstructed.values():
        if rec.value is None or not rec.sample:
            continue
        codec = codecs.get(rec.stream)
        if codec is None:
            continue
        yield rec.stream, codec.encode(round(out.stamp_s * 1e9), rec.sample)


class ReconstructedPublishers:
    """The node's lifecycle publishers of ``fdi/reconstructed/<stream>`` (one per stream that
    can carry a reconstructed sensor), reliable, depth 10.

    Args:
        node: The lifecycle node.
        codecs: The interface's codecs; ``streams``: the streams to offer.
        qos_overriding_options: As the node's other publishers (``qos_overrides``).
    """

    def __init__(self, node: Any, codecs: Mapping[str, StreamCodec],
                 streams: tuple[str, ...], *, qos_overriding_options: Any = None) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self._node = node
        self.codecs = {s: codecs[s] for s in streams if s in codecs}
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = {s: node.create_lifecycle_publisher(
            c.cls, reconstructed_topic(s), qos, qos_overriding_options=qos_overriding_options)
            for s, c in self.codecs.items()}
        self.warned: set[tuple[str, str]] = set()

    def publish(self, out: FdiOutput) -> None:
        """Publish this tick's reconstructions; warn once per (signal, reason) without one."""
        for stream, msg in reconstructed_messages(out, self.codecs):
            pub = self.pubs.get(stream)
            if pub is not None:
                pub.publish(msg)
        for rec in out.reconstructed.values():
            if rec.value is None and (rec.signal, rec.reason) not in self.warned:
                self.warned.add((rec.signal, rec.reason))
                self._node.get_logger().warning(
                    f"{rec.component} isolated, {rec.signal} not reconstructed: {rec.reason}")

    def destroy(self) -> None:
        for pub in self.pubs.values():
            self._node.destroy_lifecycle_publisher(pub)
        self.pubs = {}
