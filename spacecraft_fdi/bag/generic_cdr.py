# SPDX-License-Identifier: Apache-2.0
"""A CDR decoder and encoder for any ROS 2 message type, driven by its parsed definition.

The fixed decoders of :mod:`spacecraft_fdi.bag.cdr` (Imu, Vector3Stamped, JointState, Header,
with C twins) serve the common types at high rate. Every other type a stream may have
(``sensor_msgs/msg/BatteryState``, a vendor's ``power_msgs/msg/PackStatus``) is read here from
its definition (:mod:`spacecraft_fdi.interface.msgdef`): in replay the bag's own ``ros2msg``
schema record, online the installed ``.msg`` files, so a live node and a replay run the same
code on the same bytes.

Encoding: plain CDR (XCDR1) as rmw_fastrtps writes it: the 4-byte encapsulation header
``00 01 00 00`` (little-endian), then the fields in order, each primitive aligned to its size
(1, 2, 4 or 8 bytes) counted from the end of the header; a string is a ``uint32`` length
(bytes, NUL included) then its UTF-8 bytes and a NUL; a sequence (bounded or not) a ``uint32``
count then its entries (primitive entries aligned to their size when there is at least one);
a fixed array its entries; a nested message its fields (no alignment of its own); a message
without fields one byte.

Strict, bounded decoding: a buffer that is not exactly of this form (another encapsulation,
a length or count reaching past the buffer, a bounded string or sequence over its bound, a
``bool`` byte other than 0 or 1, a string without its NUL, with an inner NUL or not UTF-8)
is refused (``None`` from the stream decoders, :class:`~spacecraft_fdi.errors.MessageError`
from :func:`decode_message`) before anything is allocated for it: a count is checked against
the bytes left (times the smallest size an entry can have) before it is used. Bytes after the
end of the message are ignored, as rclpy ignores them (rmw_fastrtps may leave some).
Refused at build time: ``wstring`` fields (their encoding has no installed type to be tested
against here).

:func:`stream_decoder` reads only what a stream's field paths name (``voltage``,
``cell_voltage[2]``, ``velocity[KEY]`` through the top-level ``name`` sequence): the other
fields are walked over, not converted (an indexed blob entry reads one entry, not the blob).
:func:`decode_message` decodes every field (the tests compare it with rclpy's deserialisation),
:func:`encode_message` is its inverse (fields not given take the definition's default, else
zero, empty string, empty sequence), padding written as zeros.

Example:
    >>> from spacecraft_fdi.interface.msgdef import parse_schema
    >>> defs = parse_schema("float32 voltage\\nfloat32[] cells\\nstring slot\\n", "p/msg/Pack")
    >>> data = encode_message(defs, "p/msg/Pack", {"voltage": 28.5, "cells": [3.5, 3.75]})
    >>> decode_message(defs, "p/msg/Pack", data)
    {'voltage': 28.5, 'cells': [3.5, 3.75], 'slot': ''}
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping, Sequence
from functools import lru_cache
from typing import Any

from spacecraft_fdi.contract import StampSource, Stream
from spacecraft_fdi.errors import MessageError
from spacecraft_fdi.interface.fieldpath import FieldPath, parse_path
from spacecraft_fdi.interface.msgdef import (
    PRIMITIVE_SIZES,
    STRINGS,
    FieldDef,
    MsgDef,
    installed_definitions,
    parse_schema,
)
from spacecraft_fdi.interface.msgtypes import has_header

ENCAPSULATION = b"\x00\x01\x00\x00"
_GIGA = 1_000_000_000
_CODES = {"bool": "B", "byte": "c", "char": "B", "int8": "b", "uint8": "B", "int16": "h",
          "uint16": "H", "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q",
          "float32": "f", "float64": "d"}
_INT_RANGE = {"int8": (-(1 << 7), (1 << 7) - 1), "uint8": (0, 255), "char": (0, 255),
              "int16": (-(1 << 15), (1 << 15) - 1), "uint16": (0, (1 << 16) - 1),
              "int32": (-(1 << 31), (1 << 31) - 1), "uint32": (0, (1 << 32) - 1),
              "int64": (-(1 << 63), (1 << 63) - 1), "uint64": (0, (1 << 64) - 1)}
_U32 = struct.Struct("<I")

Decoded = tuple[int, tuple[float, ...]]
Reader = Callable[[bytes, int], tuple[Any, int]]
"""``(buffer, offset) -> (value, next offset)``; raises :class:`_Bad` on a malformed buffer."""


class _Bad(Exception):
    """A malformed buffer (internal: the public functions turn it into ``None`` or a
    MessageError)."""


def _is_struct(t: str) -> bool:
    return t not in PRIMITIVE_SIZES and t not in STRINGS


def min_size(defs: Mapping[str, MsgDef], msgtype: str) -> int:
    """The fewest bytes one ``msgtype`` can take in CDR (alignment aside, at least 1): what a
    sequence count is checked against before it is used."""
    d = defs[msgtype]
    if not d.fields:
        return 1
    total = 0
    for f in d.fields:
        if f.array in ("sequence", "bounded"):
            total += 4
        else:
            one = PRIMITIVE_SIZES.get(f.type) or (4 if f.type in STRINGS else
                                                   min_size(defs, f.type))
            total += one * (f.length if f.array == "fixed" else 1)
    return max(total, 1)


# -- decoding --------------------------------------------------------------------------------

def _count(data: bytes, pos: int) -> tuple[int, int]:
    pos += -(pos - 4) % 4
    if pos + 4 > len(data):
        raise _Bad
    return _U32.unpack_from(data, pos)[0], pos + 4


def _prim_reader(t: str) -> Reader:
    size = PRIMITIVE_SIZES[t]
    st = struct.Struct("<" + _CODES[t])
    unpack = st.unpack_from
    if t == "bool":
        def read_bool(data: bytes, pos: int) -> tuple[Any, int]:
            pos += -(pos - 4) % size
            if pos + 1 > len(data):
                raise _Bad
            v = data[pos]
            if v > 1:
                raise _Bad
            return v == 1, pos + 1
        return read_bool

    def read(data: bytes, pos: int) -> tuple[Any, int]:
        pos += -(pos - 4) % size
        if pos + size > len(data):
            raise _Bad
        return unpack(data, pos)[0], pos + size
    return read


def _string_reader(bound: int, want: bool) -> Reader:
    def read(data: bytes, pos: int) -> tuple[Any, int]:
        n, pos = _count(data, pos)
        end = pos + n
        if end > len(data):
            raise _Bad
        if n == 0:           # Fast-CDR reads a zero length as the empty string
            return "", end
        if data[end - 1] != 0 or (bound and n - 1 > bound):
            raise _Bad
        if not want:
            return None, end
        raw = data[pos:end - 1]
        if b"\x00" in raw:
            raise _Bad
        try:
            return raw.decode("utf-8"), end
        except UnicodeDecodeError:
            raise _Bad from None
    return read


def _prim_array_reader(t: str, array: str, length: int, want: Any) -> Reader:
    """``want``: ``None`` skip, ``True`` every entry (a list), a frozenset of indices
    ``(count, {index: value})``."""
    size = PRIMITIVE_SIZES[t]
    code = _CODES[t]
    is_bool = t == "bool"
    one = struct.Struct("<" + code).unpack_from

    def read(data: bytes, pos: int) -> tuple[Any, int]:
        if array == "fixed":
            n = length
        else:
            n, pos = _count(data, pos)
            if array == "bounded" and n > length:
                raise _Bad
        if n == 0:
            return ([] if want is True else (0, {})) if want is not None else None, pos
        pos += -(pos - 4) % size
        end = pos + n * size
        if end > len(data):
            raise _Bad
        if is_bool and max(data[pos:end]) > 1:
            raise _Bad
        if want is None:
            return None, end
        if want is True:
            vals = list(struct.unpack_from(f"<{n}{code}", data, pos))
            if is_bool:
                vals = [v == 1 for v in vals]
            return vals, end
        picked = {i: (one(data, pos + i * size)[0] if not is_bool else data[pos + i] == 1)
                  for i in want if i < n}
        return (n, picked), end
    return read


def _array_reader(item: Reader, item_min: int, array: str, length: int, want: bool) -> Reader:
    def read(data: bytes, pos: int) -> tuple[Any, int]:
        if array == "fixed":
            n = length
        else:
            n, pos = _count(data, pos)
            if array == "bounded" and n > length:
                raise _Bad
        if n * item_min > len(data) - pos:
            raise _Bad
        out = []
        for _ in range(n):
            v, pos = item(data, pos)
            if want:
                out.append(v)
        return (out if want else None), pos
    return read


def _struct_reader(defs: Mapping[str, MsgDef], msgtype: str, want: Any) -> Reader:
    """``want``: ``True`` every field, ``None`` none, else a dict field -> want of it."""
    d = defs[msgtype]
    if not d.fields:
        def empty(data: bytes, pos: int) -> tuple[Any, int]:
            if pos + 1 > len(data):
                raise _Bad
            return ({} if want is not None else None), pos + 1
        return empty
    parts: list[tuple[str, Reader, bool]] = []
    for f in d.fields:
        sub = want if want is None or want is True else want.get(f.name)
        parts.append((f.name, _field_reader(defs, msgtype, f, sub), sub is not None))
    keep = want is not None

    def read(data: bytes, pos: int) -> tuple[Any, int]:
        out: dict[str, Any] = {}
        for name, rd, wanted in parts:
            v, pos = rd(data, pos)
            if wanted:
                out[name] = v
        return (out if keep else None), pos
    return read


def _field_reader(defs: Mapping[str, MsgDef], owner: str, f: FieldDef, want: Any) -> Reader:
    if f.type == "wstring":
        raise MessageError(f"{owner}.{f.name}: wstring fields are not supported by the "
                           f"generic CDR decoder")
    if f.type in PRIMITIVE_SIZES:
        if f.array:
            return _prim_array_reader(f.type, f.array, f.length, want)
        return _prim_reader(f.type)
    if f.type == "string":
        item = _string_reader(f.string_bound, want is not None)
        item_min = 4
    else:
        item = _struct_reader(defs, f.type, True if want is True else
                              (None if want is None or f.array else want))
        item_min = min_size(defs, f.type)
    if not f.array:
        return item
    return _array_reader(item, item_min, f.array, f.length, want is not None)


def _check_header(data: bytes) -> None:
    if len(data) < 4 or data[:4] != ENCAPSULATION:
        raise _Bad


def decode_message(defs: Mapping[str, MsgDef], msgtype: str, data: bytes) -> dict[str, Any]:
    """Every field of one CDR message, as nested dicts and lists (``byte`` fields as
    ``bytes`` of one, ``bool`` as bool, numbers as int or float).

    Raises:
        MessageError: a malformed buffer (module docstring), a wstring field.
    """
    reader = _struct_reader(defs, msgtype, True)
    try:
        _check_header(data)
        value, _end = reader(data, 4)
    except (_Bad, struct.error, IndexError, ValueError):
        raise MessageError(f"{msgtype}: malformed CDR buffer of {len(data)} bytes") from None
    return dict(value)


def _want_tree(paths: Sequence[FieldPath], extra: Sequence[tuple[str, ...]]) -> dict[str, Any]:
    """What to read: field -> ``True`` (all of it), a frozenset of indices (those entries of
    an array) or the want tree of a nested message."""
    tree: dict[str, Any] = {}
    wants: list[tuple[tuple[str, ...], int | None]] = [(p.steps, p.index if p.key is None
                                                        else None) for p in paths]
    wants += [(steps, None) for steps in extra]
    for steps, index in wants:
        node = tree
        for s in steps[:-1]:
            node = node.setdefault(s, {})
        last = steps[-1]
        cur = node.get(last)
        if index is None or cur is True:
            node[last] = True
        else:
            node[last] = frozenset({*(cur or ()), index})
    return tree


def _resolve(defs: Mapping[str, MsgDef], msgtype: str, steps: Sequence[str]) -> FieldDef:
    owner = msgtype
    f: FieldDef | None = None
    for i, s in enumerate(steps):
        d = defs.get(owner)
        f = d.field(s) if d is not None else None
        if f is None or (f.array and i < len(steps) - 1):
            raise MessageError(f"{msgtype}: no field '{'.'.join(steps)}' in this definition")
        owner = f.type
    assert f is not None
    return f


def stream_decoder(defs: Mapping[str, MsgDef], msgtype: str, paths: Sequence[FieldPath], *,
                   stamp: bool) -> Callable[[bytes], Decoded | None]:
    """A ``data -> (stamp_ns, values) | None`` reading the field paths of a stream from raw
    CDR: the values in ``paths`` order as floats, the stamp from ``header.stamp``
    (``stamp=True``), exactly what ``deserialize_message`` + ``StreamCodec.decode`` gives;
    ``None`` for a buffer it refuses (malformed, a sequence too short for an index, a keyed
    sequence not matching ``name`` or lacking the key: the caller's full decode then says
    which).

    Raises:
        MessageError: a path or the header not in ``defs`` in the form the path needs, a
            non-numeric leaf, a wstring field (then no generic decoder for this stream).
    """
    extra: list[tuple[str, ...]] = []
    if stamp:
        extra += [("header", "stamp", "sec"), ("header", "stamp", "nanosec")]
        for steps, t in ((("header", "stamp", "sec"), "int32"),
                         (("header", "stamp", "nanosec"), "uint32")):
            f = _resolve(defs, msgtype, steps)
            if f.type != t or f.array:
                raise MessageError(f"{msgtype}: header.stamp is not builtin_interfaces/Time")
    keyed = any(p.key is not None for p in paths)
    if keyed:
        f = _resolve(defs, msgtype, ("name",))
        if f.type != "string" or f.array not in ("sequence", "bounded"):
            raise MessageError(f"{msgtype}: a [KEY] needs a top-level 'name' string sequence")
        extra.append(("name",))
    for p in paths:
        f = _resolve(defs, msgtype, p.steps)
        if f.type not in PRIMITIVE_SIZES or f.type in ("byte", "char"):
            raise MessageError(f"{msgtype}: field '{p.text}' is a {f.type}, not a number")
        if (p.index is None and p.key is None) != (not f.array):
            raise MessageError(f"{msgtype}: field '{p.text}' does not fit its {f.kind}")
        if p.key is not None and (len(p.steps) != 1 or f.array == "fixed"):
            raise MessageError(f"{msgtype}: '{p.text}': a [KEY] selects in a top-level "
                               f"sequence")
    reader = _struct_reader(defs, msgtype, _want_tree(paths, extra))
    getters: list[Callable[[dict[str, Any], list[str] | None], float | None]] = []
    for p in paths:
        getters.append(_getter(p))

    def decode(data: bytes) -> Decoded | None:
        try:
            if data[:4] != ENCAPSULATION:
                return None
            tree, _end = reader(data, 4)
        except (_Bad, struct.error, IndexError, ValueError, TypeError):
            return None
        ns = 0
        if stamp:
            st = tree["header"]["stamp"]
            ns = st["sec"] * _GIGA + st["nanosec"]
        names = tree["name"] if keyed else None
        out = []
        for g in getters:
            v = g(tree, names)
            if v is None:
                return None
            out.append(v)
        return ns, tuple(out)
    return decode


def _getter(p: FieldPath) -> Callable[[dict[str, Any], list[str] | None], float | None]:
    steps = p.steps

    def walk(tree: dict[str, Any]) -> Any:
        for s in steps:
            tree = tree[s]
        return tree

    if p.key is not None:
        key = p.key

        def keyed(tree: dict[str, Any], names: list[str] | None) -> float | None:
            seq = walk(tree)
            if names is None or len(seq) != len(names) or key not in names:
                return None
            return float(seq[names.index(key)])
        return keyed
    if p.index is not None:
        index = p.index

        def indexed(tree: dict[str, Any], names: list[str] | None) -> float | None:
            got = walk(tree)
            if isinstance(got, list):        # the whole array was read (also keyed)
                return float(got[index]) if index < len(got) else None
            n, picked = got
            return float(picked[index]) if index < n else None
        return indexed

    def plain(tree: dict[str, Any], names: list[str] | None) -> float | None:
        return float(walk(tree))
    return plain


# -- encoding --------------------------------------------------------------------------------

def leaf_value(t: str, v: Any, *, where: str = "") -> Any:
    """``v`` (a number) as a field of primitive type ``t`` takes it: an integer type the
    nearest integer (in range), ``bool`` ``v != 0``, a float type a float.

    Raises:
        MessageError: a non-finite or out-of-range value for an integer type (names ``where``).

    Example:
        >>> leaf_value("uint8", 2.0), leaf_value("bool", 1.0), leaf_value("float32", 3)
        (2, True, 3.0)
    """
    if t in ("float32", "float64"):
        return float(v)
    if t == "bool":
        return bool(v)
    if t == "byte":
        return v if isinstance(v, bytes) else bytes([int(v)])
    if isinstance(v, float):
        if not math.isfinite(v):
            raise MessageError(f"{where or t}: cannot write {v} to a {t} field")
        v = round(v)
    lo, hi = _INT_RANGE[t]
    iv = int(v)
    if not lo <= iv <= hi:
        raise MessageError(f"{where or t}: {iv} is out of the {t} range [{lo}, {hi}]")
    return iv


def _default(f: FieldDef, owner: str) -> Any:
    """A field's default value (the definition's, else zero / empty)."""
    if f.default is None:
        if f.array == "fixed":
            return [_zero(f.type)] * f.length
        if f.array:
            return []
        return _zero(f.type)
    text = f.default
    try:
        if f.array:
            if not (text.startswith("[") and text.endswith("]")):
                raise ValueError(text)
            items = [x.strip() for x in text[1:-1].split(",") if x.strip()]
            return [_scalar_default(f.type, x) for x in items]
        return _scalar_default(f.type, text)
    except (ValueError, MessageError):
        raise MessageError(f"{owner}.{f.name}: cannot read the default value '{text}'") from None


def _scalar_default(t: str, text: str) -> Any:
    if t == "string":
        if len(text) >= 2 and text[0] == text[-1] and text[0] in "\"'":
            return text[1:-1]
        return text
    if t == "bool":
        low = text.lower()
        if low not in ("true", "false", "1", "0"):
            raise ValueError(text)
        return low in ("true", "1")
    if t in ("float32", "float64"):
        return float(text)
    if t in _INT_RANGE:
        return leaf_value(t, int(text, 0))
    raise ValueError(text)


def _zero(t: str) -> Any:
    if t == "string":
        return ""
    if t == "bool":
        return False
    if t == "byte":
        return b"\x00"
    if t in ("float32", "float64"):
        return 0.0
    if t in PRIMITIVE_SIZES:
        return 0
    return {}


class _Out:
    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def align(self, n: int) -> None:
        pad = -(len(self.buf) - 4) % n
        if pad:
            self.buf += bytes(pad)


def _put_prim(out: _Out, t: str, v: Any, where: str) -> None:
    size = PRIMITIVE_SIZES[t]
    out.align(size)
    v = leaf_value(t, v, where=where)
    if t == "float32":
        try:
            out.buf += struct.pack("<f", v)
        except OverflowError:    # beyond float32: +-inf, as the C conversion rclpy uses
            out.buf += struct.pack("<f", math.copysign(math.inf, v))
        return
    out.buf += struct.pack("<" + _CODES[t], v)


def _put_string(out: _Out, v: Any, bound: int, where: str) -> None:
    if not isinstance(v, str):
        raise MessageError(f"{where}: expected a string, got {type(v).__name__}")
    raw = v.encode("utf-8")
    if (bound and len(raw) > bound) or b"\x00" in raw:
        raise MessageError(f"{where}: string of {len(raw)} bytes (bound {bound}) or with NUL")
    out.align(4)
    out.buf += _U32.pack(len(raw) + 1) + raw + b"\x00"


def _put_struct(out: _Out, defs: Mapping[str, MsgDef], msgtype: str, value: Mapping[str, Any],
                where: str) -> None:
    d = defs[msgtype]
    if not isinstance(value, Mapping):
        raise MessageError(f"{where or msgtype}: expected a mapping of fields, got "
                           f"{type(value).__name__}")
    unknown = set(value) - {f.name for f in d.fields}
    if unknown:
        raise MessageError(f"{where or msgtype}: {msgtype} has no field(s) {sorted(unknown)}")
    if not d.fields:
        out.buf += b"\x00"
        return
    for f in d.fields:
        fw = f"{where}.{f.name}" if where else f.name
        v = value[f.name] if f.name in value else _default(f, msgtype)
        if f.type == "wstring":
            raise MessageError(f"{fw}: wstring fields are not supported")
        if not f.array:
            _put_one(out, defs, f, v, fw)
            continue
        items = list(v)
        if (f.array == "fixed" and len(items) != f.length) or \
                (f.array == "bounded" and len(items) > f.length):
            raise MessageError(f"{fw}: {len(items)} entries for a {f.type}"
                               f"[{'<=' if f.array == 'bounded' else ''}{f.length}]")
        if f.array != "fixed":
            out.align(4)
            out.buf += _U32.pack(len(items))
        for i, item in enumerate(items):
            _put_one(out, defs, f, item, f"{fw}[{i}]")


def _put_one(out: _Out, defs: Mapping[str, MsgDef], f: FieldDef, v: Any, where: str) -> None:
    if f.type in PRIMITIVE_SIZES:
        _put_prim(out, f.type, v, where)
    elif f.type == "string":
        _put_string(out, v, f.string_bound, where)
    else:
        _put_struct(out, defs, f.type, v, where)


def encode_message(defs: Mapping[str, MsgDef], msgtype: str, value: Mapping[str, Any]) -> bytes:
    """The CDR bytes (with the encapsulation header) of a message given as nested mappings
    (the form :func:`decode_message` returns; fields left out take their default).

    Raises:
        MessageError: an unknown field, a value of the wrong kind or out of range, a fixed
            array of the wrong length, a bounded one over its bound (names the field).
    """
    out = _Out()
    _put_struct(out, defs, msgtype, value, "")
    return bytes(out.buf)


def stream_encoder(defs: Mapping[str, MsgDef], msgtype: str, paths: Sequence[FieldPath], *,
                   stamp: bool, frame_id: str, constants: Mapping[FieldPath, float],
                   keys: Sequence[str]) -> Callable[[int, Sequence[float]], bytes]:
    """A ``(stamp_ns, values) -> CDR bytes`` writing one stream sample the way
    ``StreamCodec.encode`` + rclpy serialisation does: the header stamp and ``frame_id``
    (``stamp=True``), the ``constants``, ``name`` = ``keys`` and each keyed sequence with one
    entry per key (NaN where no signal), an index into a sequence growing it with zeros.

    Raises:
        MessageError: a path not in ``defs`` (at build), a value a field cannot take (at call).
    """
    for p in [*paths, *constants]:
        _resolve(defs, msgtype, p.steps)
    template: dict[str, Any] = {}
    if stamp:
        template["header"] = {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame_id}
    if keys:
        template["name"] = list(keys)

    def put(tree: dict[str, Any], p: FieldPath, v: float) -> None:
        node = tree
        owner = msgtype
        for s in p.steps[:-1]:
            f = defs[owner].field(s)
            assert f is not None
            owner = f.type
            node = node.setdefault(s, {})
        last = p.steps[-1]
        f = defs[owner].field(last)
        assert f is not None
        if p.key is not None:
            seq = node.setdefault(last, [math.nan] * len(keys))
            seq[list(keys).index(p.key)] = v
        elif p.index is not None:
            seq = node.get(last)
            if seq is None:
                seq = node[last] = list(_default(f, owner))
            if f.array != "fixed" and len(seq) <= p.index:
                seq.extend([0.0] * (p.index + 1 - len(seq)))
            seq[p.index] = v
        else:
            node[last] = v

    for cp, cv in constants.items():
        put(template, cp, float(cv))
    encode_message(defs, msgtype, template)       # the template itself must encode

    def copy(node: Any) -> Any:
        if isinstance(node, dict):
            return {k: copy(v) for k, v in node.items()}
        if isinstance(node, list):
            return list(node)
        return node

    def encode(ns: int, values: Sequence[float]) -> bytes:
        tree = copy(template)
        if stamp:
            sec, nsec = divmod(int(ns), _GIGA)
            tree["header"]["stamp"] = {"sec": sec, "nanosec": nsec}
        for p, v in zip(paths, values, strict=True):
            put(tree, p, float(v))
        return encode_message(defs, msgtype, tree)
    return encode


# -- the StreamCodec hook (bag/convert.py) ---------------------------------------------------

@lru_cache(maxsize=64)
def _schema_definitions(msgtype: str, schema: str | bytes) -> Mapping[str, MsgDef]:
    return parse_schema(schema, msgtype)


def codec_decoder(stream: Stream, msgtype: str, schema: str | bytes | None
                  ) -> Callable[[bytes], Decoded | None] | None:
    """The generic raw-CDR decoder of an interface stream for a bag channel of ``msgtype``
    with ros2msg ``schema`` (or the installed definition's schema text online), or ``None``:
    another type than the stream's, a header-less stream (stamped on receipt: the caller's
    full decode), no schema, a schema that does not parse or lacks a path of the stream."""
    if msgtype != stream.msgtype or stream.stamp is StampSource.RECEIPT or not schema:
        return None
    try:
        defs = _schema_definitions(msgtype, schema)
        return stream_decoder(defs, msgtype, [c.path for c in stream.channels], stamp=True)
    except MessageError:
        return None


def codec_encoder(stream: Stream) -> Callable[[int, Sequence[float]], bytes] | None:
    """The generic raw-CDR encoder of an interface stream from the installed definition of
    its type, or ``None`` (no definition found, one that does not parse, a wstring field)."""
    try:
        defs = installed_definitions(stream.msgtype)
        paths = [c.path for c in stream.channels]
        keys = tuple(dict.fromkeys(p.key for p in paths if p.key is not None))
        return stream_encoder(defs, stream.msgtype, paths,
                              stamp=has_header(stream.msgtype),
                              frame_id=stream.frame_id,
                              constants={parse_path(k): float(v)
                                         for k, v in stream.constants.items()},
                              keys=keys)
    except MessageError:
        return None
