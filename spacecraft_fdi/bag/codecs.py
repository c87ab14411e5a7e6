# SPDX-License-Identifier: Apache-2.0
"""Extension point: fast raw-CDR message codecs, registered by message type name.

:class:`~spacecraft_fdi.bag.convert.StreamCodec` turns raw CDR into a stream's samples (and
back) in one of two ways: a **fast codec** registered here for the stream's message type
(hand-written for a fixed layout: a few field reads, no schema walk), or else the **generic
schema-driven codec** (``bag/generic_cdr.py``, any type and field path: the fallback, always
there). The type name is the interface's ``type:`` (``sensor_msgs/msg/Imu``): the file
selects the codec by naming the type. The registry is read once per stream and type, when the
decoder/encoder is built (``StreamCodec.cdr_decoder`` / ``cdr_encoder``), never per message.

A codec is a :class:`MessageCodec`: ``decoder(stream, schema)`` returns a ``data ->
(stamp_ns, values) | None`` giving exactly what deserialising the message and
``StreamCodec.decode`` give (``None`` for a buffer it does not fully recognise: then the
generic path decodes that one), or ``None`` when it cannot serve this stream (another field
path, a schema other than the layout it was written for); ``encoder(stream)`` returns a
``(stamp_ns, values) -> bytes`` giving ``serialize(StreamCodec.encode(...))`` up to alignment
padding, or ``None``. Either may decline: the generic codec then runs. Built in
(``bag/fastcodecs.py``): ``sensor_msgs/msg/Imu`` (angular velocity), ``geometry_msgs/msg/
Vector3Stamped``, ``sensor_msgs/msg/JointState`` (velocities by name).

Example:
    >>> from spacecraft_fdi.bag import fastcodecs  # registers the built-in codecs
    >>> sorted(CODECS.names())[:2]
    ['geometry_msgs/msg/Vector3Stamped', 'sensor_msgs/msg/Imu']
    >>> message_codec("std_msgs/msg/Float64") is None      # the generic codec serves it
    True
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from spacecraft_fdi.registry import Registry

if TYPE_CHECKING:
    from spacecraft_fdi.contract import Stream

Decoded = tuple[int, tuple[float, ...]]
"""``(stamp_ns, values)``: a sample, values in the stream's channel order."""
Decoder = Callable[[bytes], "Decoded | None"]
Encoder = Callable[[int, Sequence[float]], bytes]


@runtime_checkable
class MessageCodec(Protocol):
    """A fast raw-CDR codec of one message type (module docstring)."""

    def decoder(self, stream: Stream, schema: str | bytes | None) -> Decoder | None: ...

    def encoder(self, stream: Stream) -> Encoder | None: ...


CODECS: Registry[MessageCodec] = Registry("message codec")
"""Fast codecs by message type name (``pkg/msg/Type``)."""


def register_codec(msgtype: str, codec: MessageCodec, *, replace: bool = False) -> None:
    """Register a fast codec for the message type ``msgtype``.

    Raises:
        OptionError: no ``decoder``/``encoder`` methods, a malformed type name, or a type
            taken (without ``replace``).
    """
    if not isinstance(codec, MessageCodec):
        from spacecraft_fdi.errors import OptionError

        raise OptionError(f"message codec for {msgtype!r}: needs decoder(stream, schema) and "
                          f"encoder(stream) methods, got {type(codec).__name__}")
    if msgtype.count("/") != 2:
        from spacecraft_fdi.errors import OptionError

        raise OptionError(f"message codec: a type name is pkg/msg/Type, got {msgtype!r}")
    CODECS.register(msgtype, codec, replace=replace)


def message_codec(msgtype: str) -> MessageCodec | None:
    """The fast codec registered for ``msgtype`` (``None``: the generic codec serves it)."""
    return CODECS.get(msgtype)
