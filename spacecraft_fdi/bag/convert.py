# SPDX-License-Identifier: Apache-2.0
"""Stream samples <-> ROS 2 messages, driven by the interface file (both directions).

A :class:`StreamCodec` is built once per :class:`~spacecraft_fdi.contract.Stream` of an
interface (``config/interfaces/NAME.yaml``, ``docs/interface-format.md``): it reads the
stream's channels out of a message by their field paths (``angular_velocity.x``,
``velocity[wheel1]``, ``data[2]``) and builds a message from a sample (the simulators, the
tests). ``fdi_node`` (live) and :mod:`spacecraft_fdi.bag.samples` (replay) use the same codec,
so a message converts the same way in both.

Strict on the way in: a message of another type, a JointState whose ``name`` lacks a key,
repeats a name or whose keyed sequence does not match ``name`` in length, a sequence too
short for an index:
:class:`~spacecraft_fdi.errors.MessageError` naming the topic and the field. Non-finite values
pass through (the FDI core marks them INVALID).

Stamps are ``builtin_interfaces/Time`` from integer nanoseconds (exact); a header-less stream
(``stamp: receipt``) is stamped with the receipt time the caller gives (node clock, bag log
time).

Fast paths: :meth:`StreamCodec.cdr_decoder` returns the decoder of the fast codec registered
for the stream's message type (``bag/codecs.py``, the extension point; built in,
``bag/fastcodecs.py`` on :mod:`spacecraft_fdi.bag.cdr`: Imu angular velocity, Vector3Stamped,
JointState, for bags whose schema is the installed definition) that gives exactly what
deserialising + :meth:`StreamCodec.decode` gives, or ``None`` for any buffer it does not fully
recognise (then the generic path runs).
Any other type and field path is decoded from raw CDR by :mod:`spacecraft_fdi.bag.generic_cdr`,
driven by the bag's own schema (or the installed definition online), and written by its
generic encoder (the one hook: :meth:`StreamCodec.cdr_decoder` / :meth:`StreamCodec.cdr_encoder`).

Example:
    >>> from spacecraft_fdi.interface import load_interface
    >>> codec = StreamCodec(load_interface().stream("wheels"))
    >>> msg = codec.encode(2_000_000_000, (1.0, 2.0, 3.0))
    >>> list(msg.name), codec.decode(msg)
    (['wheel1', 'wheel2', 'wheel3'], (2000000000, (1.0, 2.0, 3.0)))
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from functools import lru_cache
from typing import Any

from spacecraft_fdi.bag import fastcodecs as _fastcodecs  # noqa: F401  (registers the built-ins)
from spacecraft_fdi.bag.codecs import message_codec
from spacecraft_fdi.bag.schema import message_class
from spacecraft_fdi.contract import Interface, StampSource, Stream
from spacecraft_fdi.errors import MessageError
from spacecraft_fdi.interface.fieldpath import FieldPath, parse_path
from spacecraft_fdi.interface.msgtypes import field_kind, has_header, split_kind

_GIGA = 1_000_000_000
Getter = Callable[[Any], float]
Decoded = tuple[int, tuple[float, ...]]


def time_from_ns(ns: int) -> Any:
    """``builtin_interfaces/Time`` from integer nanoseconds (>= 0)."""
    from builtin_interfaces.msg import Time

    sec, nsec = divmod(int(ns), _GIGA)
    return Time(sec=sec, nanosec=nsec)


def time_to_ns(t: Any) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return int(t.sec) * _GIGA + int(t.nanosec)


def _walk(msg: Any, steps: Sequence[str]) -> Any:
    for s in steps:
        msg = getattr(msg, s)
    return msg


class StreamCodec:
    """Samples of one stream <-> its messages (module docstring).

    Args:
        stream: The interface's stream.
    """

    def __init__(self, stream: Stream) -> None:
        self.stream = stream
        self.msgtype = stream.msgtype
        self.cls = message_class(stream.msgtype)
        self.width = len(stream.channels)
        self.header = has_header(stream.msgtype)
        self.receipt = stream.stamp is StampSource.RECEIPT
        paths = [c.path for c in stream.channels]
        self.keys: tuple[str, ...] = tuple(dict.fromkeys(p.key for p in paths
                                                         if p.key is not None))
        self._keyed = any(p.key is not None for p in paths)
        self._plain = all(p.key is None and p.index is None for p in paths)
        self._paths = paths
        self._const = [(parse_path(k), float(v)) for k, v in stream.constants.items()]

    # -- messages -> samples ----------------------------------------------------------------
    def decode(self, msg: Any, *, topic: str | None = None,
               receipt_ns: int | None = None) -> Decoded:
        """``(stamp_ns, values)`` of a message, values in the stream's channel order.

        Raises:
            MessageError: wrong type, a missing joint name, mismatched or short sequences, a
                header-less stream without ``receipt_ns`` (names the topic and the field).
        """
        where = topic or self.stream.topic
        if not isinstance(msg, self.cls):
            raise MessageError(f"topic '{where}': expected a {self.msgtype}, got "
                               f"{type(msg).__module__}.{type(msg).__name__}")
        if self.receipt:
            if receipt_ns is None:
                raise MessageError(f"topic '{where}': {self.msgtype} has no header; the "
                                   f"sample needs a receipt time")
            ns = int(receipt_ns)
        else:
            ns = time_to_ns(msg.header.stamp)
        if self._plain:
            return ns, tuple(float(_walk(msg, p.steps)) for p in self._paths)
        names = list(msg.name) if self._keyed else []
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise MessageError(f"topic '{where}': field 'name' repeats joint(s) {dup} (got "
                               f"{names}): which entry is meant is unknown")
        out = []
        for p in self._paths:
            seq = _walk(msg, p.steps)
            if p.key is not None:
                seq = list(seq)
                if len(seq) != len(names):
                    raise MessageError(f"topic '{where}': field '{p.steps[0]}' has {len(seq)} "
                                       f"entries for {len(names)} names in field 'name'")
                if p.key not in names:
                    raise MessageError(f"topic '{where}': field 'name' lacks joint '{p.key}' "
                                       f"(got {names}; expected {list(self.keys)})")
                out.append(float(seq[names.index(p.key)]))
            elif p.index is not None:
                if p.index >= len(seq):
                    raise MessageError(f"topic '{where}': field '{'.'.join(p.steps)}' has "
                                       f"{len(seq)} entries, '{p.text}' needs "
                                       f"{p.index + 1}")
                out.append(float(seq[p.index]))
            else:
                out.append(float(seq))
        return ns, tuple(out)

    # -- samples -> messages ----------------------------------------------------------------
    def encode(self, stamp_ns: int, values: Sequence[float], *, frame_id: str | None = None,
               extra: Mapping[str, float] | None = None, out: Any = None) -> Any:
        """Build (or refill ``out``, a message this codec built) the message of one sample.

        ``extra``: field path -> value written after the stream's ``constants`` (an Imu's
        angular_velocity_covariance diagonal from the simulated noise).

        Raises:
            MessageError: a sample of the wrong width.
        """
        if len(values) != self.width:
            raise MessageError(f"stream '{self.stream.name}': {len(values)} values, expected "
                               f"{self.width} ({', '.join(self.stream.signals)})")
        msg = out if out is not None else self.cls()
        if self.header:
            st = msg.header.stamp
            st.sec, st.nanosec = divmod(int(stamp_ns), _GIGA)
            if out is None:
                msg.header.frame_id = self.stream.frame_id if frame_id is None else frame_id
        if out is None:
            for path, v in self._const:
                self._set(msg, path, v)
            if self.keys:
                msg.name = list(self.keys)
            if extra:
                for k, v in extra.items():
                    self._set(msg, parse_path(k), float(v))
        keyed: dict[str, list[float]] = {}
        for p, v in zip(self._paths, values, strict=True):
            if p.key is not None:
                seq = keyed.setdefault(p.steps[0], [math.nan] * len(self.keys))
                seq[self.keys.index(p.key)] = float(v)
            else:
                self._set(msg, p, float(v))
        for name, seq in keyed.items():
            setattr(msg, name, seq)
        return msg

    def _set(self, msg: Any, p: FieldPath, v: float) -> None:
        owner = _walk(msg, p.steps[:-1])
        last = p.steps[-1]
        base = split_kind(field_kind(self.msgtype, p.steps))[0]
        if base != "float64":    # an integer field takes an int, a bool a bool (generic_cdr)
            from spacecraft_fdi.bag.generic_cdr import leaf_value

            v = leaf_value(base, v, where=f"stream '{self.stream.name}': {p.text}")
        if p.index is None:
            setattr(owner, last, v)
            return
        kind = field_kind(self.msgtype, p.steps)
        if split_kind(kind)[1] == "":     # a sequence: grow it to the index
            seq = list(getattr(owner, last))
            seq.extend([type(v)(0)] * (p.index + 1 - len(seq)))
            seq[p.index] = v
            setattr(owner, last, seq)
        else:
            getattr(owner, last)[p.index] = v

    # -- raw CDR: the fixed fast paths below, else the generic schema-driven codec ----------
    # (spacecraft_fdi/bag/generic_cdr.py; this hook is the only place that chooses)
    def cdr_decoder(self, msgtype: str, schema: str | bytes | None
                    ) -> Callable[[bytes], Decoded | None] | None:
        """A ``data -> (stamp_ns, values) | None`` for raw CDR giving what deserialising +
        :meth:`decode` gives (``None`` for a buffer it does not take): the fixed fast decoder
        where one applies, else the generic decoder driven by ``schema`` (the bag's ros2msg
        schema record, or the installed definition online); ``None`` when neither applies
        (another type, a header-less stream, a schema that does not parse or lacks a path)."""
        fixed = self._fixed_cdr_decoder(msgtype, schema)
        if fixed is not None:
            return fixed
        from spacecraft_fdi.bag import generic_cdr

        return generic_cdr.codec_decoder(self.stream, msgtype, schema)

    def cdr_encoder(self) -> Callable[[int, Sequence[float]], bytes] | None:
        """A ``(stamp_ns, values) -> CDR bytes`` giving ``serialize(encode(...))`` up to
        alignment padding (zeros here): the fixed fast encoder where one applies, else the
        generic one driven by the installed definition; ``None`` when neither applies."""
        fixed = self._fixed_cdr_encoder()
        if fixed is not None:
            return fixed
        from spacecraft_fdi.bag import generic_cdr

        return generic_cdr.codec_encoder(self.stream)

    # -- fast raw-CDR path: the codec registered for the type (bag/codecs.py) -------------
    def _fixed_cdr_decoder(self, msgtype: str, schema: str | bytes | None
                           ) -> Callable[[bytes], Decoded | None] | None:
        """The fast ``data -> (stamp_ns, values) | None`` of the codec registered for this
        stream's type (``bag/codecs.py``), or ``None`` when none is registered or it
        declines this stream, type or schema."""
        if msgtype != self.msgtype or self.receipt:
            return None
        fast = message_codec(msgtype)
        return fast.decoder(self.stream, schema) if fast is not None else None

    def _fixed_cdr_encoder(self) -> Callable[[int, Sequence[float]], bytes] | None:
        """The fast ``(stamp_ns, values) -> CDR bytes`` of the codec registered for this
        stream's type, or ``None`` (none registered, or it declines the stream)."""
        fast = message_codec(self.msgtype)
        return fast.encoder(self.stream) if fast is not None else None


@lru_cache(maxsize=16)
def codecs(interface: Interface) -> Mapping[str, StreamCodec]:
    """Stream name -> :class:`StreamCodec` of an interface (built once per interface)."""
    return {s.name: StreamCodec(s) for s in interface.streams}


def default_interface() -> Interface:
    """The packaged probe's interface (what the probe's simulator and nodes use by default)."""
    from spacecraft_fdi.interface import packaged_interface

    return packaged_interface()


def _codec(stream: str | Stream, interface: Interface | None) -> StreamCodec:
    if isinstance(stream, Stream):
        return StreamCodec(stream) if interface is None else codecs(interface)[stream.name]
    table = codecs(interface if interface is not None else default_interface())
    try:
        return table[stream]
    except KeyError:
        raise MessageError(f"unknown stream '{stream}' (streams: {', '.join(table)})") from None


def sample_to_msg(stream: str | Stream, stamp_s: float, values: Sequence[float], *,
                  interface: Interface | None = None, stamp_ns: int | None = None,
                  frame_id: str | None = None, extra: Mapping[str, float] | None = None,
                  out: Any = None) -> Any:
    """The message of one stream sample (``interface``: default the packaged probe's).

    Example:
        >>> sample_to_msg("uv_sensor", 1.5, (0.01, -0.02)).vector.y
        -0.02
    """
    ns = round(stamp_s * 1e9) if stamp_ns is None else int(stamp_ns)
    return _codec(stream, interface).encode(ns, values, frame_id=frame_id, extra=extra,
                                            out=out)


def msg_to_sample_ns(stream: str | Stream, msg: Any, *, interface: Interface | None = None,
                     topic: str | None = None, receipt_ns: int | None = None) -> Decoded:
    """``(stamp_ns, values)`` of a stream message (strict; :meth:`StreamCodec.decode`)."""
    return _codec(stream, interface).decode(msg, topic=topic, receipt_ns=receipt_ns)


def msg_to_sample(stream: str | Stream, msg: Any, *, interface: Interface | None = None,
                  topic: str | None = None, receipt_ns: int | None = None
                  ) -> tuple[float, tuple[float, ...]]:
    """Like :func:`msg_to_sample_ns` with the stamp in seconds.

    Example:
        >>> m = sample_to_msg("wheels", 2.0, (1.0, 2.0, 3.0))
        >>> msg_to_sample("wheels", m)
        (2.0, (1.0, 2.0, 3.0))
    """
    ns, values = msg_to_sample_ns(stream, msg, interface=interface, topic=topic,
                                  receipt_ns=receipt_ns)
    return ns * 1e-9, values


def truth_faults_active_cdr(msgtype: str, data: bytes) -> tuple[float, bool] | None:
    """:func:`truth_faults_active` straight from raw CDR (the same result, without rclpy), or
    ``None`` when the buffer is not an exact DiagnosticArray or a value is not a number (the
    caller then deserialises and gets the same error as before)."""
    if msgtype != "diagnostic_msgs/msg/DiagnosticArray":
        return None
    from spacecraft_fdi.bag import cdr

    r = cdr.decode_diagnostic_array(data)
    if r is None:
        return None
    active = False
    for pairs in r[2]:
        for key, value in pairs:
            if key == "active":
                try:
                    if float(value) != 0.0:
                        active = True
                except ValueError:
                    return None
    return (r[0] * _GIGA + r[1]) * 1e-9, active


def truth_faults_active(msg: Any) -> tuple[float, bool]:
    """``(stamp_s, any fault active)`` of a ``/truth/faults`` DiagnosticArray (one status per
    component with a value ``active`` of 1 or 0; written by both simulators)."""
    active = False
    for st in msg.status:
        for kv in st.values:
            if kv.key == "active" and float(kv.value) != 0.0:
                active = True
    return time_to_ns(msg.header.stamp) * 1e-9, active
