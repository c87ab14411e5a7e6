# SPDX-License-Identifier: Apache-2.0
"""The generic schema-driven CDR decoder and encoder (bag/generic_cdr.py) against rclpy.

For every message type installed in the venv (std_msgs, geometry_msgs, sensor_msgs,
diagnostic_msgs, nav_msgs, shape_msgs, trajectory_msgs, visualization_msgs, rcl_interfaces with
its bounded sequences and strings, ...): messages with random field values are built as rclpy
objects and serialised with ``rclpy.serialization.serialize_message``; the generic decoder,
driven by the installed ``.msg`` definitions and by the ros2msg schema a bag stores, must give
every leaf field exactly as ``deserialize_message`` does (float32 to the bit, NaN, -0.0,
strings, nested sequences of messages, uint8 blobs); the generic encoder's bytes must
deserialise to the same message; the stream decoder (field paths) must give what
``StreamCodec.decode`` gives; damaged buffers are refused without a large allocation.
"""

from __future__ import annotations

import array
import importlib
import math
import random
import struct
from pathlib import Path
from typing import Any

import pytest

rclpy_serialization = pytest.importorskip("rclpy.serialization")
np = pytest.importorskip("numpy")

from spacecraft_fdi.bag.generic_cdr import (  # noqa: E402
    decode_message,
    encode_message,
    leaf_value,
    min_size,
    stream_decoder,
)
from spacecraft_fdi.bag.schema import message_class, ros2msg_schema  # noqa: E402
from spacecraft_fdi.errors import MessageError  # noqa: E402
from spacecraft_fdi.interface.fieldpath import parse_path  # noqa: E402
from spacecraft_fdi.interface.msgdef import (  # noqa: E402
    PRIMITIVE_SIZES,
    MsgDef,
    installed_definitions,
    parse_msg,
    parse_schema,
    share_dirs,
)
from spacecraft_fdi.interface.msgtypes import LAYOUTS, SUPPORTED, unsupported_reason  # noqa: E402

serialize_message = rclpy_serialization.serialize_message
deserialize_message = rclpy_serialization.deserialize_message

PACKAGES = ("std_msgs", "geometry_msgs", "sensor_msgs", "diagnostic_msgs", "nav_msgs",
            "shape_msgs", "trajectory_msgs", "visualization_msgs", "builtin_interfaces",
            "rcl_interfaces", "type_description_interfaces", "stereo_msgs", "action_msgs",
            "unique_identifier_msgs", "lifecycle_msgs", "rosgraph_msgs", "actionlib_msgs")


def _installed_types() -> list[str]:
    out: set[str] = set()
    for share in share_dirs():
        for pkg in PACKAGES:
            for f in (share / pkg / "msg").glob("*.msg"):
                out.add(f"{pkg}/msg/{f.stem}")
    usable = []
    for t in sorted(out):
        try:
            message_class(t)
        except Exception:  # noqa: BLE001 - a .msg without a Python class: not comparable
            continue
        usable.append(t)
    return usable


TYPES = _installed_types()
SPECIAL_FLOATS = [math.nan, math.inf, -math.inf, -0.0, 0.0, 5e-324, 1e-310, 1.5e300, -2.0 ** 60,
                  3.4028234663852886e38, 1e-45, 0.1]


def _rand_float(rng: random.Random) -> float:
    r = rng.random()
    if r < 0.3:
        return rng.choice(SPECIAL_FLOATS)
    if r < 0.6:
        return rng.uniform(-1e3, 1e3)
    return struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0]


def _rand_prim(t: str, rng: random.Random) -> Any:
    if t == "bool":
        return rng.random() < 0.5
    if t == "byte":
        return bytes([rng.randrange(256)])
    if t in ("float32", "float64"):
        v = _rand_float(rng)
        if t == "float32" and math.isfinite(v) and abs(v) > 3.4e38:
            v = rng.uniform(-1e30, 1e30)
        return v
    if t == "char":
        return rng.randrange(256)
    bits = PRIMITIVE_SIZES[t] * 8
    if t.startswith("u"):
        return rng.choice([0, (1 << bits) - 1, rng.getrandbits(bits)])
    return rng.choice([-(1 << (bits - 1)), (1 << (bits - 1)) - 1,
                       rng.getrandbits(bits) - (1 << (bits - 1))])


def _rand_string(rng: random.Random, bound: int) -> str:
    alphabet = "abcXYZ_09 /é°Ω€𝄞"
    n = rng.randrange(0, 12)
    s = "".join(rng.choice(alphabet) for _ in range(n))
    while bound and len(s.encode()) > bound:
        s = s[:-1]
    return s


def _fill(msg: Any, d: MsgDef, defs: dict[str, MsgDef], rng: random.Random, depth: int = 0
          ) -> None:
    """Random values in every field of an rclpy message ``msg`` of definition ``d``."""
    for f in d.fields:
        def one(msg_field: Any = None, f: Any = f) -> Any:
            if f.type in PRIMITIVE_SIZES:
                return _rand_prim(f.type, rng)
            if f.type == "string":
                return _rand_string(rng, f.string_bound)
            sub = msg_field if msg_field is not None else message_class(f.type)()
            _fill(sub, defs[f.type], defs, rng, depth + 1)
            return sub

        if not f.array:
            if f.type in PRIMITIVE_SIZES or f.type == "string":
                setattr(msg, f.name, one())
            else:
                one(getattr(msg, f.name))
            continue
        if f.array == "fixed":
            n = f.length
        else:
            top = 3 if depth else 5
            if f.type in ("uint8", "byte") and rng.random() < 0.3:
                top = 300                         # a blob
            n = rng.randrange(0, top + 1)
            if f.array == "bounded":
                n = min(n, f.length)
        setattr(msg, f.name, [one() for _ in range(n)])


def _plain(v: Any) -> Any:
    """An rclpy value as plain Python (messages as dicts in field order, arrays as lists)."""
    if hasattr(v, "get_fields_and_field_types"):
        return {k: _plain(getattr(v, k)) for k in v.get_fields_and_field_types()}
    if isinstance(v, np.ndarray):
        return [_plain(x) for x in v.tolist()]
    if isinstance(v, (array.array, list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _same(a: Any, b: Any, where: str = "") -> None:
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, float):
        assert isinstance(b, float), (where, a, b)
        assert struct.pack("<d", a) == struct.pack("<d", b) or (math.isnan(a) and
                                                                math.isnan(b)), (where, a, b)
    else:
        assert type(a) is type(b) and a == b, (where, a, b)


def test_many_installed_types_are_found():
    assert len(TYPES) > 100
    for t in ("sensor_msgs/msg/BatteryState", "diagnostic_msgs/msg/DiagnosticArray",
              "rcl_interfaces/msg/ParameterDescriptor", "std_msgs/msg/UInt8MultiArray",
              "type_description_interfaces/msg/FieldType", "visualization_msgs/msg/MarkerArray"):
        assert t in TYPES


@pytest.mark.parametrize("msgtype", TYPES)
def test_generic_decoder_gives_every_field_as_rclpy_deserialises_it(msgtype):
    defs = dict(installed_definitions(msgtype))
    from_schema = parse_schema(ros2msg_schema(msgtype), msgtype)
    cls = message_class(msgtype)
    rng = random.Random(msgtype)
    for _ in range(12):
        msg = cls()
        _fill(msg, defs[msgtype], defs, rng)
        data = serialize_message(msg)
        want = _plain(deserialize_message(data, cls))
        got = decode_message(defs, msgtype, data)
        _same(want, got, msgtype)
        _same(want, decode_message(from_schema, msgtype, data), msgtype)
        # the encoder: its bytes deserialise to the same message, and are as long as rclpy's
        # (up to its unused tail bytes)
        enc = encode_message(defs, msgtype, got)
        _same(want, _plain(deserialize_message(enc, cls)), msgtype)
        assert len(enc) <= len(data)
        _same(got, decode_message(defs, msgtype, enc), msgtype)


def _numeric_paths(defs: dict[str, MsgDef], msgtype: str, prefix: str = "",
                   depth: int = 0) -> list[str]:
    out = []
    for f in defs[msgtype].fields:
        name = f"{prefix}{f.name}"
        if f.type in PRIMITIVE_SIZES and f.type not in ("byte", "char"):
            out += [f"{name}[0]", f"{name}[2]"] if f.array else [name]
        elif f.type not in PRIMITIVE_SIZES and f.type != "string" and not f.array \
                and depth < 6:
            out += _numeric_paths(defs, f.type, f"{name}.", depth + 1)
    return out


def _walk(msg: Any, path: Any) -> Any:
    for s in path.steps:
        msg = getattr(msg, s)
    if path.index is not None:
        return float(msg[path.index]) if path.index < len(msg) else None
    return float(msg)


@pytest.mark.parametrize("msgtype", [t for t in TYPES if t.split("/")[0] in
                                     ("sensor_msgs", "geometry_msgs", "std_msgs",
                                      "nav_msgs", "rcl_interfaces", "shape_msgs")])
def test_stream_decoder_reads_each_numeric_field_path_as_rclpy_does(msgtype):
    defs = dict(installed_definitions(msgtype))
    paths = [parse_path(p) for p in _numeric_paths(defs, msgtype)]
    if not paths:
        pytest.skip("no numeric field")
    header = defs[msgtype].field("header") is not None
    cls = message_class(msgtype)
    rng = random.Random(msgtype + "paths")
    decoders = [stream_decoder(defs, msgtype, [p], stamp=header) for p in paths]
    together = stream_decoder(defs, msgtype, paths, stamp=header)
    for _ in range(8):
        msg = cls()
        _fill(msg, defs[msgtype], defs, rng)
        data = serialize_message(msg)
        ref = deserialize_message(data, cls)
        ns = ref.header.stamp.sec * 1_000_000_000 + ref.header.stamp.nanosec if header else 0
        want = [_walk(ref, p) for p in paths]
        for p, dec, w in zip(paths, decoders, want, strict=True):
            got = dec(data)
            if w is None:
                assert got is None, p.text
            else:
                assert got is not None, p.text
                _same([ns, w], [got[0], got[1][0]], f"{msgtype} {p.text}")
        all_got = together(data)
        if None in want:
            assert all_got is None
        else:
            assert all_got is not None
            _same([ns, *want], [all_got[0], *all_got[1]], msgtype)


def test_keyed_lookup_through_the_name_sequence():
    from sensor_msgs.msg import JointState

    defs = installed_definitions("sensor_msgs/msg/JointState")
    t = "sensor_msgs/msg/JointState"
    dec = stream_decoder(defs, t, [parse_path("velocity[b]"), parse_path("position[a]"),
                                   parse_path("effort[1]")], stamp=True)
    msg = JointState(name=["a", "b", "c"], position=[1.0, 2.0, 3.0], velocity=[4.0, 5.0, 6.0],
                     effort=[7.0, 8.0])
    msg.header.stamp.sec = 3
    data = serialize_message(msg)
    assert dec(data) == (3_000_000_000, (5.0, 1.0, 8.0))
    msg.name = ["c", "a"]            # lacks 'b'
    msg.velocity, msg.position = [1.0, 2.0], [1.0, 2.0]
    assert dec(serialize_message(msg)) is None
    msg.name = ["b", "a"]
    msg.velocity = [1.0]             # does not match name in length
    assert dec(serialize_message(msg)) is None


def _bs() -> tuple[dict[str, MsgDef], bytes]:
    from sensor_msgs.msg import BatteryState

    m = BatteryState(voltage=28.2, current=-1.5, charge=10.0, percentage=0.8, present=True,
                     cell_voltage=[3.5, 3.6, 3.7], location="bay 1", serial_number="SN")
    m.header.frame_id = "battery"
    return dict(installed_definitions("sensor_msgs/msg/BatteryState")), serialize_message(m)


def test_every_truncated_buffer_is_refused():
    defs, data = _bs()
    t = "sensor_msgs/msg/BatteryState"
    dec = stream_decoder(defs, t, [parse_path("voltage"), parse_path("cell_voltage[2]")],
                         stamp=True)
    assert dec(data) is not None
    n = len(encode_message(defs, t, decode_message(defs, t, data)))
    for cut in range(n):
        assert dec(data[:cut]) is None
        with pytest.raises(MessageError, match=r"sensor_msgs/msg/BatteryState: malformed CDR"):
            decode_message(defs, t, data[:cut])


def test_huge_counts_bad_bools_and_bad_strings_are_refused_without_allocating():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    defs, data = _bs()
    t = "sensor_msgs/msg/BatteryState"
    plain = decode_message(defs, t, data)
    dec = stream_decoder(defs, t, [parse_path("voltage")], stamp=True)
    # the cell_voltage count: after the header (4 + 8 + 4 + len('battery\0') = 24 bytes),
    # 7 float32 (28), 3 uint8 and a bool (4): offset 56 from the buffer start
    assert struct.unpack_from("<I", data, 56)[0] == 3
    for count in (4, 1 << 20, 0xFFFFFFFF):
        bad = bytearray(data)
        struct.pack_into("<I", bad, 56, count)
        assert dec(bytes(bad)) is None
    bad = bytearray(data)
    bad[55] = 2                                           # present: a bool byte of 2
    assert dec(bytes(bad)) is None
    bad = bytearray(data)
    bad[4 + 8 + 4 + 7] = 1                                # frame_id without its NUL
    assert dec(bytes(bad)) is None
    assert dec(b"\x00\x00\x00\x00" + data[4:]) is None    # big-endian encapsulation
    assert dec(data + b"\x00" * 8) is not None            # a tail, as rclpy's buffers have
    assert plain["cell_voltage"] == [struct.unpack("<f", struct.pack("<f", v))[0]
                                     for v in (3.5, 3.6, 3.7)]
    # a sequence of messages whose count claims more than the buffer holds
    arr = DiagnosticArray(status=[DiagnosticStatus(name="x")])
    ddefs = dict(installed_definitions("diagnostic_msgs/msg/DiagnosticArray"))
    raw = bytearray(serialize_message(arr))
    assert struct.unpack_from("<I", raw, 20)[0] == 1
    struct.pack_into("<I", raw, 20, 0x7FFFFFFF)
    with pytest.raises(MessageError, match="malformed"):
        decode_message(ddefs, "diagnostic_msgs/msg/DiagnosticArray", bytes(raw))
    assert min_size(ddefs, "diagnostic_msgs/msg/DiagnosticStatus") >= 17


def test_bounded_sequences_and_strings_over_their_bound_are_refused():
    defs = {"t/msg/B": parse_msg("float64[<=2] v\nstring<=3 s\n", "t/msg/B")}
    ok = encode_message(defs, "t/msg/B", {"v": [1.0, 2.0], "s": "abc"})
    assert decode_message(defs, "t/msg/B", ok) == {"v": [1.0, 2.0], "s": "abc"}
    with pytest.raises(MessageError, match=r"v: 3 entries for a float64\[<=2\]"):
        encode_message(defs, "t/msg/B", {"v": [1.0, 2.0, 3.0]})
    with pytest.raises(MessageError, match=r"s: string of 4 bytes \(bound 3\)"):
        encode_message(defs, "t/msg/B", {"s": "abcd"})
    loose = {"t/msg/B": parse_msg("float64[] v\nstring s\n", "t/msg/B")}
    over = encode_message(loose, "t/msg/B", {"v": [1.0, 2.0, 3.0], "s": "abc"})
    with pytest.raises(MessageError, match="malformed"):
        decode_message(defs, "t/msg/B", over)
    over = encode_message(loose, "t/msg/B", {"v": [1.0], "s": "abcd"})
    with pytest.raises(MessageError, match="malformed"):
        decode_message(defs, "t/msg/B", over)


BAD_DEFS = [
    ("float64 x\nfloat64 x\n", r"field 'x' defined twice"),
    ("time stamp\n", r"'time' is a ROS 1 type"),
    ("float64 x y z\nfloat64[9 q\n", r"line 2 'float64\[9 q': '.*' is not a field type"),
    ("float64<=3 x\n", r"'<=3' bounds strings only"),
    ("float64[99999999] x\n", r"fixed array of 99999999 entries"),
    ("justonetoken\n", r"not 'TYPE NAME'"),
]


@pytest.mark.parametrize(("text", "match"), BAD_DEFS)
def test_bad_definitions_are_one_line_errors(text, match):
    with pytest.raises(MessageError, match=match):
        parse_msg(text, "pkg/msg/T")


def test_bad_schemas_are_refused():
    with pytest.raises(MessageError, match=r"no definition of pkg/msg/Inner"):
        parse_schema("Inner a\n", "pkg/msg/T")
    with pytest.raises(MessageError, match=r"contains itself"):
        parse_schema("Inner a\n===\nMSG: pkg/Inner\nT[] back\n", "pkg/msg/T")
    with pytest.raises(MessageError, match=r"must be followed by 'MSG: pkg/Name'"):
        parse_schema("float64 x\n" + "=" * 80 + "\nfloat64 y\n", "pkg/msg/T")
    with pytest.raises(MessageError, match=r"schema of \d+ bytes"):
        parse_schema(b"#" * (5 << 20), "pkg/msg/T")


def test_defaults_constants_and_comments():
    d = parse_msg('uint8 A=1\nstring NAME="x#y" # c\nfloat64 w 1\nbool b true\n'
                  'string s "hi # there"\nint32[] v [1, 2]\n', "p/msg/D")
    assert d.constants == ("A", "NAME")
    defs = {"p/msg/D": d}
    assert decode_message(defs, "p/msg/D", encode_message(defs, "p/msg/D", {})) == \
        {"w": 1.0, "b": True, "s": "hi # there", "v": [1, 2]}
    # the Quaternion default w = 1, as rclpy writes it
    from geometry_msgs.msg import Pose

    qdefs = dict(installed_definitions("geometry_msgs/msg/Pose"))
    assert encode_message(qdefs, "geometry_msgs/msg/Pose", {}) == serialize_message(Pose())


def test_leaf_values_for_integer_fields_are_checked():
    assert leaf_value("int8", -3.4) == -3
    with pytest.raises(MessageError, match=r"300 is out of the uint8 range"):
        leaf_value("uint8", 300.0)
    with pytest.raises(MessageError, match=r"cannot write nan to a uint16 field"):
        leaf_value("uint16", math.nan)


def test_wstring_is_refused_by_name():
    defs = {"p/msg/W": parse_msg("wstring w\nfloat64 x\n", "p/msg/W")}
    with pytest.raises(MessageError, match=r"p/msg/W.w: wstring fields are not supported"):
        decode_message(defs, "p/msg/W", b"\x00\x01\x00\x00" + bytes(16))
    with pytest.raises(MessageError, match=r"wstring"):
        stream_decoder(defs, "p/msg/W", [parse_path("x")], stamp=False)


def test_the_builtin_layouts_are_the_installed_definitions():
    for msgtype in SUPPORTED:
        defs = installed_definitions(msgtype)
        for name, layout in LAYOUTS.items():
            if name in defs:
                assert {f.name: f.kind for f in defs[name].fields} == dict(layout), name
    assert unsupported_reason("nav_msgs/msg/Odometry") is None
    assert "no definition" in (unsupported_reason("power_msgs/msg/Nothing") or "")


def test_a_package_outside_the_venv_is_found_through_ament_prefix_path(tmp_path, monkeypatch):
    msg = tmp_path / "share" / "power_msgs" / "msg"
    msg.mkdir(parents=True)
    (msg / "PackStatus.msg").write_text("std_msgs/Header header\nfloat32 bus_voltage\n"
                                        "Cell[] cells\n")
    (msg / "Cell.msg").write_text("float32 voltage\nuint8 flags\n")
    import os

    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{tmp_path}{os.pathsep}"
                       f"{os.environ.get('AMENT_PREFIX_PATH', '')}")
    installed_definitions.cache_clear()
    try:
        defs = installed_definitions("power_msgs/msg/PackStatus")
        assert set(defs) == {"power_msgs/msg/PackStatus", "power_msgs/msg/Cell",
                             "std_msgs/msg/Header", "builtin_interfaces/msg/Time"}
        t = "power_msgs/msg/PackStatus"
        data = encode_message(defs, t, {"header": {"stamp": {"sec": 2, "nanosec": 5}},
                                        "bus_voltage": 27.5,
                                        "cells": [{"voltage": 3.5, "flags": 1}]})
        dec = stream_decoder(defs, t, [parse_path("bus_voltage")], stamp=True)
        assert dec(data) == (2_000_000_005, (27.5,))
    finally:
        installed_definitions.cache_clear()


def test_interface_module_stays_ros_free():
    src = Path(__file__).resolve().parents[2] / "spacecraft_fdi" / "interface" / "msgdef.py"
    text = src.read_text()
    assert "rclpy" not in text.replace("no ROS import", "")
    assert importlib.import_module("spacecraft_fdi.interface.msgdef")
