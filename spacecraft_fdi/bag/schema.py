# SPDX-License-Identifier: Apache-2.0
"""Complete ros2msg schemas (rosbag2 style) and message classes for ROS 2 message types.

A schema is the type's ``.msg`` text, then for every dependency (depth first, each once) a
line of 80 ``=``, ``MSG: pkg/Type`` and that type's text — what rosbag2 writes. The ``.msg``
files are found through the ament index (``share/<pkg>/msg/<Type>.msg``).
"""

from __future__ import annotations

import importlib
import re
import struct
import sys
from functools import cache
from pathlib import Path
from typing import Any

from spacecraft_fdi.errors import BagError

_BUILTIN = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
            "int32", "uint32", "int64", "uint64", "string", "wstring"}
_SEP = "=" * 80


def _split(msgtype: str) -> tuple[str, str]:
    parts = msgtype.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise BagError(f"message type '{msgtype}' is not 'pkg/msg/Type'")


def _share_dirs(pkg: str) -> list[Path]:
    dirs: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory

        dirs.append(Path(get_package_share_directory(pkg)))
    except Exception:  # noqa: BLE001, S110 - PackageNotFoundError, AMENT_PREFIX_PATH unset
        pass
    # a venv with the ROS wheels but no AMENT_PREFIX_PATH: the prefix is the venv itself
    dirs.append(Path(sys.prefix) / "share" / pkg)
    return dirs


@cache
def _msg_text(pkg: str, name: str) -> str:
    tried = []
    for share in _share_dirs(pkg):
        path = share / "msg" / f"{name}.msg"
        tried.append(str(path))
        if path.is_file():
            return path.read_text(encoding="utf-8")
    raise BagError(f"message type '{pkg}/msg/{name}': no definition file (tried {tried}; "
                   f"is '{pkg}' installed and AMENT_PREFIX_PATH set?)")


def _deps(pkg: str, text: str) -> list[tuple[str, str]]:
    out = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        ftype = line.split()[0]
        if "=" in line.split(None, 1)[-1] and ftype in _BUILTIN | {"string"}:
            continue  # a constant
        base = re.sub(r"\[.*\]$", "", ftype)
        base = re.sub(r"<=\d+$", "", base)
        if base in _BUILTIN:
            continue
        if base == "Header":
            out.append(("std_msgs", "Header"))
        elif "/" in base:
            out.append(_split(base))
        else:
            out.append((pkg, base))
    return out


@cache
def ros2msg_schema(msgtype: str) -> str:
    """Return the complete ros2msg schema text of ``msgtype`` (e.g. ``sensor_msgs/msg/Imu``).

    Raises:
        BagError: the package or a ``.msg`` file cannot be found.
    """
    pkg, name = _split(msgtype)
    root = _msg_text(pkg, name)
    seen: set[tuple[str, str]] = set()
    parts: list[str] = []

    def visit(p: str, n: str, text: str) -> None:
        for dp, dn in _deps(p, text):
            if (dp, dn) in seen:
                continue
            seen.add((dp, dn))
            dtext = _msg_text(dp, dn)
            parts.append(f"{_SEP}\nMSG: {dp}/{dn}\n{dtext.rstrip()}\n")
            visit(dp, dn, dtext)

    visit(pkg, name, root)
    return root.rstrip() + "\n" + "".join(parts)


@cache
def message_class(msgtype: str) -> Any:
    """Return the Python class of a ROS 2 message type name (``pkg/msg/Type``).

    Raises:
        BagError: the package is not importable or has no such message.
    """
    pkg, name = _split(msgtype)
    try:
        module = importlib.import_module(f"{pkg}.msg")
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise BagError(f"message type '{msgtype}': no Python message class {pkg}.msg.{name} "
                       f"(is the package installed?)") from None


_TYPE_NAMES: dict[type, str] = {}


def msgtype_of(msg: Any) -> str:
    """Return ``pkg/msg/Type`` of a ROS 2 message instance or class."""
    cls = msg if isinstance(msg, type) else type(msg)
    name = _TYPE_NAMES.get(cls)
    if name is None:
        name = _TYPE_NAMES[cls] = f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"
    return name


# -- exact CDR length ------------------------------------------------------------------------
# rclpy.serialization.serialize_message (rmw_fastrtps) may return a buffer longer than the
# encoded message (unused tail bytes after unbounded sequences). Strict readers (rosbags) then
# refuse the message, so the writer trims each message to the length the encoding really uses.

_PRIM_SIZE = {"bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2,
              "int32": 4, "uint32": 4, "int64": 8, "uint64": 8, "float32": 4, "float64": 8}


@cache
def _fields(pkg: str, name: str) -> tuple[tuple[str, str, str, int], ...]:
    """(base type pkg/Type or primitive, kind 'one'|'fixed'|'seq', _, fixed length) per field."""
    out = []
    for raw in _msg_text(pkg, name).splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2 or "=" in tokens[1] or (len(tokens) > 2 and tokens[2].startswith("=")):
            continue  # constant
        ftype = tokens[0]
        kind, n = "one", 0
        m = re.match(r"^(.*)\[(<=)?(\d*)\]$", ftype)
        if m:
            ftype = m.group(1)
            if m.group(3) and not m.group(2):
                kind, n = "fixed", int(m.group(3))
            else:
                kind = "seq"
        ftype = re.sub(r"<=\d+$", "", ftype)
        if ftype in _PRIM_SIZE or ftype in ("string", "wstring"):
            base = ftype
        elif ftype == "Header":
            base = "std_msgs/Header"
        elif "/" in ftype:
            base = "/".join(_split(ftype))
        else:
            base = f"{pkg}/{ftype}"
        out.append((base, kind, "", n))
    return tuple(out)


_ONE, _STR, _WSTR, _SEQP, _SEQS, _FIXS, _STRUCT = range(7)
_Op = tuple[Any, ...]
"""One operation: its code, then a size, a sub-plan, a count (by code)."""


@cache
def _plan(base: str) -> tuple[_Op, ...]:
    """Flatten a type into length-walking operations (nested structs inlined)."""
    size = _PRIM_SIZE.get(base)
    if size is not None:
        return ((_ONE, size),)
    if base == "string":
        return ((_STR,),)
    if base == "wstring":
        return ((_WSTR,),)
    pkg, name = base.split("/")
    fields = _fields(pkg, name)
    if not fields:
        return ((_ONE, 1),)  # empty struct: one dummy uint8
    ops: list[_Op] = []
    for fbase, kind, _unused, n in fields:
        psize = _PRIM_SIZE.get(fbase)
        if kind == "one":
            ops.extend(_plan(fbase))
        elif kind == "seq":
            ops.append((_SEQP, psize) if psize is not None else (_SEQS, _plan(fbase)))
        elif psize is not None:
            if n:
                ops.append((_ONE, psize) if n == 1 else (_FIXS, _plan(fbase), n))
        else:
            ops.append((_FIXS, _plan(fbase), n))
    return tuple(ops)


def _run(plan: tuple[_Op, ...], data: bytes, pos: int) -> int:
    unpack = _U32.unpack_from
    for op in plan:
        code = op[0]
        if code == _ONE:
            size = op[1]
            pos += (-(pos - 4) % size) + size
        elif code == _STR:
            pos += -(pos - 4) % 4
            pos += 4 + unpack(data, pos)[0]
        elif code == _SEQP:
            pos += -(pos - 4) % 4
            n = unpack(data, pos)[0]
            pos += 4
            if n:
                size = op[1]
                pos += (-(pos - 4) % size) + n * size
        elif code == _SEQS:
            pos += -(pos - 4) % 4
            n = unpack(data, pos)[0]
            pos += 4
            for _ in range(n):
                pos = _run(op[1], data, pos)
        elif code == _FIXS:
            for _ in range(op[2]):
                pos = _run(op[1], data, pos)
        else:  # _WSTR
            pos += -(pos - 4) % 4
            pos += 4 + 4 * unpack(data, pos)[0]
    return pos


_U32 = struct.Struct("<I")


def cdr_length(msgtype: str, data: bytes) -> int:
    """Bytes of ``data`` (a little-endian CDR message with its 4-byte header) that the
    encoding of one ``msgtype`` uses (trailing bytes beyond it are not part of the message)."""
    pkg, name = _split(msgtype)
    if data[1:2] != b"\x01":
        return len(data)  # big-endian or XCDR2: leave as is
    try:
        return min(len(data), _run(_plan(f"{pkg}/{name}"), data, 4))
    except Exception:  # noqa: BLE001 - malformed input: keep what we got
        return len(data)


@cache
def has_sequence(msgtype: str) -> bool:
    """Whether ``msgtype`` has an unbounded/bounded sequence anywhere (the types whose
    rclpy-serialised buffers can carry unused tail bytes)."""
    def visit(base: str) -> bool:
        if base in _PRIM_SIZE or base in ("string", "wstring"):
            return False
        pkg, name = base.split("/")
        return any(kind == "seq" or visit(fbase) for fbase, kind, _u, _n in _fields(pkg, name))

    pkg, name = _split(msgtype)
    return visit(f"{pkg}/{name}")
