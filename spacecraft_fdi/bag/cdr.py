# SPDX-License-Identifier: Apache-2.0
"""Fast CDR (little-endian, XCDR1 as rmw_fastrtps writes it) for the fixed sensor types.

The generic path is ``rclpy.serialization`` (:func:`spacecraft_fdi.bag.serialize`,
``deserialize_message``). This module encodes and decodes the few message types the simulator
writes and the FDI reads at high rate, with precompiled :mod:`struct` layouts:

* encoders (``encode_*``) give byte-for-byte what :func:`spacecraft_fdi.bag.serialize` gives
  (rclpy serialisation trimmed to the encoded length);
* decoders (``decode_*``) are strict: they return ``None`` for anything they do not fully
  recognise (other encapsulation, truncated or longer buffers, strings that are not clean
  UTF-8, a joint name repeated, other joint names...), and the caller then takes the
  generic rclpy path (which refuses what is not a whole message: :func:`length_problem`).

Both assume the installed ``.msg`` definitions are the ones hard-coded here;
:func:`layout_matches` checks that (callers fall back to rclpy when it is false).

The generic path is made as strict by :func:`length_problem` (issue 23): rclpy's
``deserialize_message`` reads the fields it needs and ignores what follows, so the bytes of
an Imu decode "fine" as a Vector3Stamped (272 bytes left over) and a JointState with bytes
appended passes. Before the generic path decodes a buffer, its length is walked from the
installed definition of the declared type (every string and sequence length read from the
buffer): a buffer that ends inside the message, or that has more bytes after it than a
writer leaves there, is refused with the reason. What a writer leaves after the last field
(checked against ``rclpy.serialization.serialize_message`` of every supported type and
more, test_bag_crafted.py): padding of the whole buffer to a multiple of 4 bytes (rclpy
pads a ``std_msgs/Bool`` of 5 bytes to 8), and, after a message with sequences, the tail of
rmw_fastrtps's size estimate, which aligns each empty sequence of 8-byte elements as if it
had one element (a JointState with empty ``position`` and ``effort``: up to 12 bytes,
uninitialised). Nothing past those ends is accepted; what lies there is never decoded.

The four decoders of the replay's hot path, :func:`decode_header`,
:func:`decode_vector3_stamped`, :func:`decode_imu_angular_velocity` and
:func:`decode_joint_state`, have C twins (``_cdrc.c``, an optional extension): when it is
built and imports (:func:`native_available`) the public names are the C functions, else the
Python ones; the Python code stays as ``decode_*_python`` either way. The twins give the same
values, of the same types, and ``None`` in the same cases (test_bag_cdr_native.py compares them on
encoder output and on thousands of damaged buffers); the C ones take any C-contiguous buffer
(a ``memoryview`` too, which the Python ones cannot decode).

Example:
    >>> data = encode_vector3_stamped(1, 500, "body", 0.1, 0.2, 0.0)
    >>> decode_vector3_stamped(data)
    (1, 500, 0.1, 0.2, 0.0)
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from functools import cache
from typing import Any

from spacecraft_fdi import native
from spacecraft_fdi.bag.schema import (
    _FIXS,
    _ONE,
    _SEQP,
    _SEQS,
    _STR,
    _WSTR,
    _fields,
    _plan,
    _split,
    ros2msg_schema,
)
from spacecraft_fdi.errors import BagError, UnknownNameError

ENCAPSULATION = b"\x00\x01\x00\x00"
"""CDR little-endian encapsulation header (what rclpy writes)."""

_EXPECTED: dict[str, tuple[tuple[str, str, str, int], ...]] = {
    "builtin_interfaces/Time": (("int32", "one", "", 0), ("uint32", "one", "", 0)),
    "std_msgs/Header": (("builtin_interfaces/Time", "one", "", 0), ("string", "one", "", 0)),
    "geometry_msgs/Vector3": (("float64", "one", "", 0),) * 3,
    "geometry_msgs/Quaternion": (("float64", "one", "", 0),) * 4,
    "geometry_msgs/Vector3Stamped": (("std_msgs/Header", "one", "", 0),
                                     ("geometry_msgs/Vector3", "one", "", 0)),
    "sensor_msgs/Imu": (("std_msgs/Header", "one", "", 0),
                        ("geometry_msgs/Quaternion", "one", "", 0), ("float64", "fixed", "", 9),
                        ("geometry_msgs/Vector3", "one", "", 0), ("float64", "fixed", "", 9),
                        ("geometry_msgs/Vector3", "one", "", 0), ("float64", "fixed", "", 9)),
    "sensor_msgs/JointState": (("std_msgs/Header", "one", "", 0), ("string", "seq", "", 0),
                               ("float64", "seq", "", 0), ("float64", "seq", "", 0),
                               ("float64", "seq", "", 0)),
}
_DEPS = {
    "geometry_msgs/Vector3Stamped": ("std_msgs/Header", "builtin_interfaces/Time",
                                     "geometry_msgs/Vector3"),
    "sensor_msgs/Imu": ("std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Vector3",
                        "geometry_msgs/Quaternion"),
    "sensor_msgs/JointState": ("std_msgs/Header", "builtin_interfaces/Time"),
}
FAST_MSGTYPES = ("geometry_msgs/msg/Vector3Stamped", "sensor_msgs/msg/Imu",
                 "sensor_msgs/msg/JointState")
"""Message types with a fast encoder and decoder here."""


@cache
def layout_matches(msgtype: str) -> bool:
    """Whether the installed definition of ``msgtype`` (and its dependencies) is the layout
    this module hard-codes (``False`` for types it does not handle or cannot find)."""
    try:
        pkg, name = _split(msgtype)
    except BagError:
        return False
    root = f"{pkg}/{name}"
    if root not in _DEPS:
        return False
    try:
        return all(_fields(*t.split("/")) == _EXPECTED[t] for t in (root, *_DEPS[root]))
    except BagError:
        return False


_BUILTIN = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
            "int32", "uint32", "int64", "uint64", "string", "wstring"}


def _qualify(ftype: str, pkg: str) -> str:
    base, bracket, rest = ftype.partition("[")
    core = base.split("<=", 1)[0]
    if core in _BUILTIN or "/" in core:
        return ftype
    owner = "std_msgs" if core == "Header" else pkg
    return f"{owner}/{base}{bracket}{rest}"


def _normalize(schema: str, msgtype: str) -> tuple[str, ...]:
    """Schema lines without comments and blank lines, whitespace collapsed, relative type
    names qualified with their package (``Vector3`` in geometry_msgs -> ``geometry_msgs/
    Vector3``), field default values dropped, so that rosbag2's and rosbags' spellings of one
    definition compare equal."""
    pkg = msgtype.split("/", 1)[0]
    out = []
    for raw in schema.splitlines():
        line = " ".join(raw.split("#", 1)[0].split())
        if not line:
            continue
        if line.startswith("MSG: "):
            pkg = line[5:].split("/", 1)[0]
        elif not line.startswith("==="):
            ftype, _sp, rest = line.partition(" ")
            if rest and "=" not in rest:   # a field (default values do not change layout)
                line = f"{_qualify(ftype, pkg)} {rest.split()[0]}"
        out.append(line)
    return tuple(out)


@cache
def _local_normalized(msgtype: str) -> tuple[str, ...]:
    return _normalize(ros2msg_schema(msgtype), msgtype)


def schema_matches(msgtype: str, schema: str | bytes | None) -> bool:
    """Whether a bag's ros2msg ``schema`` text for ``msgtype`` is the installed definition
    (comments and blank lines ignored) and that definition is the hard-coded layout."""
    if schema is None or not layout_matches(msgtype):
        return False
    text = schema.decode("utf-8", "replace") if isinstance(schema, bytes) else schema
    try:
        return _normalize(text, msgtype) == _local_normalized(msgtype)
    except BagError:
        return False


# -- strict length ---------------------------------------------------------------------------

_U32BE = struct.Struct(">I")


def _walk(plan: tuple[tuple[object, ...], ...], data: bytes, pos: int, est: int,
          u32: struct.Struct) -> tuple[int, int]:
    """(end of the message, end of rmw_fastrtps's size estimate) of ``plan`` from ``pos``
    (``est``: the estimate's offset; both counted from the buffer start, the body at 4).
    Raises ``struct.error`` when a length field lies past the end of ``data``, and
    ``ValueError`` when the message would end past it."""
    unpack = u32.unpack_from
    size = len(data)
    for op in plan:
        code = op[0]
        if code == _ONE:
            s = op[1]
            assert isinstance(s, int)
            pos += (-(pos - 4) % s) + s
            est += (-(est - 4) % s) + s
        elif code == _STR or code == _WSTR:
            pos += -(pos - 4) % 4
            est += -(est - 4) % 4
            n = unpack(data, pos)[0]
            k = 4 + (n if code == _STR else 4 * n)
            pos += k
            est += k
        elif code == _SEQP:
            pos += -(pos - 4) % 4
            est += -(est - 4) % 4
            n = unpack(data, pos)[0]
            pos += 4
            est += 4
            s = op[1]
            assert isinstance(s, int)
            if n:
                pos += (-(pos - 4) % s) + n * s
            est += (-(est - 4) % s) + n * s   # the estimate aligns an empty one too
        elif code == _SEQS:
            pos += -(pos - 4) % 4
            est += -(est - 4) % 4
            n = unpack(data, pos)[0]
            pos += 4
            est += 4
            if n > size - pos:   # every element takes at least one byte
                raise ValueError("a sequence count runs past the end")
            sub = op[1]
            assert isinstance(sub, tuple)
            for _ in range(n):
                pos, est = _walk(sub, data, pos, est, u32)
        elif code == _FIXS:
            sub = op[1]
            assert isinstance(sub, tuple) and isinstance(op[2], int)
            for _ in range(op[2]):
                pos, est = _walk(sub, data, pos, est, u32)
        if pos > size:
            raise ValueError("past the end")
    return pos, est


def require_definition(msgtype: str) -> None:
    """Raise :class:`BagError` (naming the type and where it looked) unless the installed
    definition of ``msgtype`` that :func:`message_extent` walks is found."""
    pkg, name = _split(msgtype)
    _plan(f"{pkg}/{name}")


def message_extent(msgtype: str, data: bytes) -> tuple[int, int]:
    """``(end, allowed)`` of a CDR buffer of ``msgtype`` (installed definition): the byte
    offset where its last field ends, and the last offset a writer may still fill (module
    docstring: padding to 4, rmw_fastrtps's estimate).

    Raises:
        ValueError: the buffer ends inside the message (with what), or has an encapsulation
            other than plain CDR (XCDR1) little- or big-endian.
        BagError: no installed definition of ``msgtype``.

    Example:
        >>> message_extent("geometry_msgs/msg/Vector3Stamped",
        ...                encode_vector3_stamped(1, 2, "body", 0.0, 0.0, 0.0))
        (52, 52)
    """
    if len(data) < 4 or data[0] != 0 or data[1] > 1:
        head = bytes(data[:2]).hex() or "none"
        raise ValueError(f"encapsulation 0x{head} is not plain CDR (XCDR1)")
    pkg, name = _split(msgtype)
    plan = _plan(f"{pkg}/{name}")
    try:
        end, est = _walk(plan, data, 4, 4, _U32 if data[1] else _U32BE)
    except (struct.error, ValueError):
        raise ValueError(f"{len(data)} bytes end inside a {msgtype}") from None
    return end, max(est, end + (-end % 4))


def length_problem(msgtype: str, data: bytes) -> str | None:
    """Why a CDR buffer is not one whole ``msgtype`` (:func:`message_extent`), or ``None``.

    Example:
        >>> data = encode_vector3_stamped(1, 2, "body", 0.0, 0.0, 0.0)
        >>> length_problem("geometry_msgs/msg/Vector3Stamped", data) is None
        True
        >>> print(length_problem("geometry_msgs/msg/Vector3Stamped", data + bytes(8)))
        ... # doctest: +NORMALIZE_WHITESPACE
        8 bytes after the end of the geometry_msgs/msg/Vector3Stamped (60 bytes, the
        message ends at byte 52): not that type, or damaged
    """
    try:
        end, allowed = message_extent(msgtype, data)
    except ValueError as exc:
        return str(exc)
    if len(data) > allowed:
        return (f"{len(data) - end} bytes after the end of the {msgtype} ({len(data)} bytes, "
                f"the message ends at byte {end}): not that type, or damaged")
    return None


# -- encoders --------------------------------------------------------------------------------

def _pad(pos: int, align: int) -> tuple[str, int]:
    """Padding (struct format) to align body offset ``pos`` (counted from the start of the
    buffer, body starts at 4) and the new offset."""
    p = -(pos - 4) % align
    return (f"{p}x" if p else ""), pos + p


def _string(pos: int, text: str) -> tuple[str, bytes, int]:
    raw = text.encode("utf-8") + b"\x00"
    pad, pos = _pad(pos, 4)
    return f"{pad}I{len(raw)}s", raw, pos + 4 + len(raw)


@cache
def _header_layout(frame_id: str) -> tuple[str, bytes, int]:
    fmt, raw, pos = _string(12, frame_id)
    return "<4siI" + fmt, raw, pos


@cache
def _vector3_stamped_struct(frame_id: str) -> tuple[struct.Struct, bytes]:
    fmt, raw, pos = _header_layout(frame_id)
    pad, pos = _pad(pos, 8)
    return struct.Struct(fmt + pad + "3d"), raw


@cache
def _imu_struct(frame_id: str) -> tuple[struct.Struct, bytes]:
    fmt, raw, pos = _header_layout(frame_id)
    pad, pos = _pad(pos, 8)
    return struct.Struct(fmt + pad + "37d"), raw


def encode_vector3_stamped(sec: int, nanosec: int, frame_id: str, x: float, y: float,
                           z: float) -> bytes:
    """CDR of a ``geometry_msgs/msg/Vector3Stamped`` (stamp sec/nanosec, frame, vector m or
    whatever the topic's unit)."""
    st, raw = _vector3_stamped_struct(frame_id)
    return st.pack(ENCAPSULATION, sec, nanosec, len(raw), raw, x, y, z)


def encode_imu(sec: int, nanosec: int, frame_id: str, orientation: Sequence[float],
               orientation_covariance: Sequence[float], angular_velocity: Sequence[float],
               angular_velocity_covariance: Sequence[float],
               linear_acceleration: Sequence[float],
               linear_acceleration_covariance: Sequence[float]) -> bytes:
    """CDR of a ``sensor_msgs/msg/Imu`` (orientation x,y,z,w; covariances 9 values each,
    row-major; angular velocity rad/s; linear acceleration m/s²)."""
    st, raw = _imu_struct(frame_id)
    return st.pack(ENCAPSULATION, sec, nanosec, len(raw), raw, *orientation,
                   *orientation_covariance, *angular_velocity, *angular_velocity_covariance,
                   *linear_acceleration, *linear_acceleration_covariance)


@cache
def _joint_state_struct(frame_id: str, names: tuple[str, ...], n_pos: int, n_vel: int,
                        n_eff: int) -> tuple[struct.Struct, tuple[int | bytes, ...]]:
    fmt, raw, pos = _header_layout(frame_id)
    fixed: list[int | bytes] = [len(raw), raw]
    pad, pos = _pad(pos, 4)
    fmt += pad + "I"
    pos += 4
    fixed.append(len(names))
    for name in names:
        f, r, pos = _string(pos, name)
        fmt += f
        fixed.extend((len(r), r))
    for n in (n_pos, n_vel, n_eff):
        pad, pos = _pad(pos, 4)
        fmt += pad + "I{}"          # count, then the doubles (filled at pack time)
        pos += 4
        if n:
            pad, pos = _pad(pos, 8)
            fmt = fmt.format(pad + f"{n}d")
            pos += 8 * n
        else:
            fmt = fmt.format("")
    return struct.Struct(fmt), tuple(fixed)


def encode_joint_state(sec: int, nanosec: int, frame_id: str, names: Sequence[str],
                       position: Sequence[float], velocity: Sequence[float],
                       effort: Sequence[float]) -> bytes:
    """CDR of a ``sensor_msgs/msg/JointState`` (rad or m, rad/s or m/s, N·m or N)."""
    st, fixed = _joint_state_struct(frame_id, tuple(names), len(position), len(velocity),
                                    len(effort))
    return st.pack(ENCAPSULATION, sec, nanosec, *fixed, len(position), *position,
                   len(velocity), *velocity, len(effort), *effort)


# -- decoders --------------------------------------------------------------------------------

_JointState = tuple[int, int, tuple[str, ...], tuple[float, ...], tuple[float, ...],
                    tuple[float, ...]]
_HDR = struct.Struct("<iII")
_U32 = struct.Struct("<I")
_D3 = struct.Struct("<3d")


def _string_at(data: bytes, pos: int) -> tuple[str, int] | None:
    """A CDR string at ``pos`` (aligned already) -> (text, end), strict."""
    if pos + 4 > len(data):
        return None
    n = _U32.unpack_from(data, pos)[0]
    end = pos + 4 + n
    if n == 0 or end > len(data) or data[end - 1] != 0:
        return None
    raw = data[pos + 4:end - 1]
    if b"\x00" in raw:
        return None
    try:
        return raw.decode("utf-8"), end
    except UnicodeDecodeError:
        return None


def read_string_message(data: bytes) -> str | None:
    """The text of a CDR ``std_msgs/msg/String``, strict (whole buffer, UTF-8, one NUL), or
    ``None``.

    Example:
        >>> read_string_message(ENCAPSULATION + _U32.pack(3) + b"hi\\x00" + bytes(3))
        'hi'
    """
    if len(data) < 9 or data[:4] != ENCAPSULATION:
        return None
    got = _string_at(data, 4)
    if got is None or len(data) - got[1] > 3:    # at most the padding to 4
        return None
    return got[0]


def decode_header_python(data: bytes) -> tuple[int, int, str, int] | None:
    """``(sec, nanosec, frame_id, end offset)`` of the leading std_msgs/Header, or ``None``
    (the Python twin of :func:`decode_header`)."""
    if len(data) < 17 or data[:4] != ENCAPSULATION:
        return None
    sec, nsec, n = _HDR.unpack_from(data, 4)
    end = 16 + n
    if n == 0 or end > len(data) or data[end - 1] != 0:
        return None
    raw = data[16:end - 1]
    if b"\x00" in raw:
        return None
    try:
        return sec, nsec, raw.decode("utf-8"), end
    except UnicodeDecodeError:
        return None


def decode_vector3_stamped_python(data: bytes
                                   ) -> tuple[int, int, float, float, float] | None:
    """``(sec, nanosec, x, y, z)`` of an exact Vector3Stamped buffer, or ``None`` (the Python
    twin of :func:`decode_vector3_stamped`)."""
    h = decode_header_python(data)
    if h is None:
        return None
    pos = h[3]
    pos += -(pos - 4) % 8
    if pos + 24 != len(data):
        return None
    x, y, z = _D3.unpack_from(data, pos)
    return h[0], h[1], x, y, z


def decode_imu_angular_velocity_python(data: bytes
                                        ) -> tuple[int, int, float, float, float] | None:
    """``(sec, nanosec, wx, wy, wz)`` (rad/s) of an exact Imu buffer, or ``None`` (the Python
    twin of :func:`decode_imu_angular_velocity`)."""
    h = decode_header_python(data)
    if h is None:
        return None
    pos = h[3]
    pos += -(pos - 4) % 8
    if pos + 296 != len(data):
        return None
    x, y, z = _D3.unpack_from(data, pos + 104)
    return h[0], h[1], x, y, z


def decode_diagnostic_array(data: bytes
                            ) -> tuple[int, int, tuple[tuple[tuple[str, str], ...], ...]] | None:
    """``(sec, nanosec, statuses)`` of an exact diagnostic_msgs/DiagnosticArray buffer, each
    status as its ``(key, value)`` pairs (level, name, message and hardware_id are checked and
    skipped), or ``None`` (then the caller takes ``deserialize_message``). ``/truth/faults``."""
    h = decode_header(data)
    if h is None:
        return None
    pos = h[3]
    size = len(data)
    pos += -(pos - 4) % 4
    if pos + 4 > size:
        return None
    count = _U32.unpack_from(data, pos)[0]
    pos += 4
    statuses = []
    for _ in range(count):
        pos += 1                     # level: one byte
        for _ in range(3):           # name, message, hardware_id
            pos += -(pos - 4) % 4
            s = _string_at(data, pos)
            if s is None:
                return None
            pos = s[1]
        pos += -(pos - 4) % 4
        if pos + 4 > size:
            return None
        nkv = _U32.unpack_from(data, pos)[0]
        pos += 4
        pairs = []
        for _ in range(nkv):
            pos += -(pos - 4) % 4
            k = _string_at(data, pos)
            if k is None:
                return None
            pos = k[1] + (-(k[1] - 4) % 4)
            v = _string_at(data, pos)
            if v is None:
                return None
            pos = v[1]
            pairs.append((k[0], v[0]))
        statuses.append(tuple(pairs))
    if pos != size:
        return None
    return h[0], h[1], tuple(statuses)


def decode_joint_state_python(data: bytes) -> _JointState | None:
    """``(sec, nanosec, names, position, velocity, effort)`` of an exact JointState buffer,
    or ``None`` (the Python twin of :func:`decode_joint_state`)."""
    h = decode_header_python(data)
    if h is None:
        return None
    pos = h[3]
    size = len(data)
    pos += -(pos - 4) % 4
    if pos + 4 > size:
        return None
    # The names section (count and strings) repeats message after message: bytes equal to
    # the last one decoded give the same names (offsets are relative: pos - 4 is 4-aligned).
    memo = _JOINT_NAMES
    if memo is not None and data[pos:pos + len(memo[0])] == memo[0]:
        names_t = memo[1]
        pos += len(memo[0])
    else:
        start = pos
        count = _U32.unpack_from(data, pos)[0]
        pos += 4
        names = []
        for _ in range(count):
            pos += -(pos - 4) % 4
            s = _string_at(data, pos)
            if s is None:
                return None
            names.append(s[0])
            pos = s[1]
        names_t = tuple(names)
        if len(set(names_t)) != count:
            return None              # a name repeated: which entry is meant is unknown
        _remember_joint_names(bytes(data[start:pos]), names_t)
    seqs = []
    for _ in range(3):
        pos += -(pos - 4) % 4
        if pos + 4 > size:
            return None
        n = _U32.unpack_from(data, pos)[0]
        pos += 4
        if n:
            pos += -(pos - 4) % 8
            if pos + 8 * n > size:
                return None
            seqs.append(struct.unpack_from(f"<{n}d", data, pos))
            pos += 8 * n
        else:
            seqs.append(())
    if pos != size:
        return None
    return h[0], h[1], names_t, seqs[0], seqs[1], seqs[2]


_JOINT_NAMES: tuple[bytes, tuple[str, ...]] | None = None
"""The last JointState names section decoded: (its bytes, the names)."""


def _remember_joint_names(raw: bytes, names: tuple[str, ...]) -> None:
    global _JOINT_NAMES
    _JOINT_NAMES = (raw, names)


# -- native twins ----------------------------------------------------------------------------

def native_available() -> bool:
    """Whether the C extension ``_cdrc`` was built and imports (then :func:`decode_header`,
    :func:`decode_vector3_stamped`, :func:`decode_imu_angular_velocity` and
    :func:`decode_joint_state` are its functions, twins of the ``*_python`` ones, unless the
    process default engine says ``python``)."""
    return native.built("cdr") is not None


DECODERS = ("decode_header", "decode_vector3_stamped", "decode_imu_angular_velocity",
            "decode_joint_state")
"""The decoders with a native twin."""


def decoder(name: str, engine: str | None = None) -> Callable[[bytes], Any]:
    """Decoder ``name`` (one of :data:`DECODERS`) of ``engine`` (``spacecraft_fdi/native``;
    ``None``: the process default): the C function, or its ``*_python`` twin."""
    if name not in DECODERS:
        raise UnknownNameError(f"CDR decoder {name!r} has no native twin (decoders: "
                               f"{', '.join(DECODERS)})")
    km = native.kernel("cdr", engine, what="CDR decoders")
    return getattr(km, name) if km is not None else globals()[name + "_python"]  # type: ignore[no-any-return]


# the module-level names follow the process default at import ($SPACECRAFT_FDI_NATIVE); code
# that builds a decoder for a configuration asks decoder(name, engine)
decode_header: Callable[[bytes], tuple[int, int, str, int] | None] = decoder("decode_header")
decode_vector3_stamped: Callable[[bytes], tuple[int, int, float, float, float] | None] = \
    decoder("decode_vector3_stamped")
decode_imu_angular_velocity: Callable[[bytes], tuple[int, int, float, float, float] | None] = \
    decoder("decode_imu_angular_velocity")
decode_joint_state: Callable[[bytes], _JointState | None] = decoder("decode_joint_state")
