# SPDX-License-Identifier: Apache-2.0
"""fdi_node's input path: a raw message of a stream -> ``(stamp_s, values)`` for the core.

The subscriptions are raw (``raw=True``): :class:`InputPath` first tries the stream's raw-CDR
decoder for the installed message definition (:func:`fast_decoders`, replay's fast path),
which gives the same ``(stamp_ns, values)`` as ``deserialize_message`` +
:meth:`~spacecraft_fdi.bag.convert.StreamCodec.decode` without building the message object;
any other buffer takes the full decode, as strict as the replay (the buffer's length is
checked first: rclpy ignores bytes after a message and would decode another type's bytes as
this one's). Every accepted message also ticks its stream's health (rate, stamp lag:
``fdi/streamhealth.py``). A message that cannot be converted raises
:class:`~spacecraft_fdi.errors.MessageError` (or the conversion's ``ValueError`` /
``TypeError``...), which the node counts and warns about without stopping.

Example (a stream table without fast decoders decodes through the message class):
    >>> fast_decoders({})
    {}
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from rclpy.serialization import deserialize_message

from spacecraft_fdi.bag.cdr import length_problem
from spacecraft_fdi.bag.convert import Decoded, StreamCodec
from spacecraft_fdi.errors import BagError, MessageError


def fast_decoders(table: Mapping[str, StreamCodec]
                  ) -> dict[str, Callable[[bytes], Decoded | None]]:
    """Stream -> raw-CDR decoder for the installed message definition
    (:meth:`~spacecraft_fdi.bag.convert.StreamCodec.cdr_decoder`), for the streams that have
    one (module docstring). A JointState with other names, another layout: ``None`` from the
    decoder, then the full decode."""
    from spacecraft_fdi.bag.schema import ros2msg_schema

    out: dict[str, Callable[[bytes], Decoded | None]] = {}
    for stream, codec in table.items():
        try:
            dec = codec.cdr_decoder(codec.msgtype, ros2msg_schema(codec.msgtype))
        except BagError:     # a .msg file not found: the full decode only
            dec = None
        if dec is not None:
            out[stream] = dec
    return out


class InputPath:
    """Decoding of the node's input streams (module docstring).

    Args:
        codecs: Stream -> its codec (the interface's streams).
    """

    def __init__(self, codecs: Mapping[str, StreamCodec]) -> None:
        self.codecs = codecs
        self.fast = fast_decoders(codecs)
        self.health: dict[str, Any] = {}     # stream -> StreamHealth (set at configure)
        self.stamped: set[str] = set()       # streams whose stamp is the header's

    def decode(self, stream: str, msg_type: type, data: bytes, *, topic: str,
               arrival_ns: int) -> tuple[float, tuple[float, ...]]:
        """``(stamp_s, values)`` of one raw message of ``stream`` (arrived at ``arrival_ns``
        on ``topic``), its stream's health ticked.

        Raises:
            MessageError: a buffer of the wrong length for the type, a field the codec cannot
                read (and the conversion's ValueError, TypeError, IndexError, KeyError).
        """
        fast = self.fast.get(stream)
        got = fast(data) if fast is not None else None
        if got is None:     # no fast path, or a buffer it does not take: the full decode
            codec = self.codecs[stream]
            problem = length_problem(codec.stream.msgtype, data)
            if problem is not None:
                raise MessageError(problem)
            got = codec.decode(deserialize_message(data, msg_type), topic=topic,
                               receipt_ns=arrival_ns)
        ns, values = got
        health = self.health.get(stream)
        if health is not None:
            health.tick(arrival_ns=arrival_ns, stamp_ns=ns if stream in self.stamped else None)
        return ns * 1e-9, tuple(values)
