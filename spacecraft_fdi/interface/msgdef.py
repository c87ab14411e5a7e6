# SPDX-License-Identifier: Apache-2.0
"""ROS 2 message definitions (``.msg`` text, rosbag2 ``ros2msg`` schemas), parsed ROS-free.

An interface file may name any message type whose definition is known (docs/interface-format.md):
the built-in layouts of :mod:`spacecraft_fdi.interface.msgtypes` cover the common types; for any
other type the definition is read here, as text, from

* the installed message package (:func:`installed_definitions`): ``share/<pkg>/msg/<Name>.msg``
  under every prefix of ``AMENT_PREFIX_PATH`` (a ROS install, a colcon workspace), then under
  ``sys.prefix`` (a venv with the ROS wheels), with the definitions of the nested types it names;
* a bag's own schema record (:func:`parse_schema`): rosbag2's ``ros2msg`` encoding, the root
  type's text, then for every nested type a line of ``=`` signs, ``MSG: pkg/Name`` and its text.

Nothing is imported, compiled or executed: the text is parsed line by line. A definition line
is ``TYPE NAME``, ``TYPE NAME DEFAULT`` or a constant ``TYPE NAME=VALUE`` (kept apart; a
constant is no field). ``TYPE`` is a primitive (``bool byte char int8 uint8 int16 uint16 int32
uint32 int64 uint64 float32 float64``), ``string``, ``wstring``, ``string<=N`` (bounded), a
nested type (``Name`` in the same package, ``pkg/Name``, ``pkg/msg/Name``; ``Header`` is
``std_msgs/msg/Header``), each optionally an array: ``[N]`` fixed, ``[<=N]`` bounded, ``[]``
unbounded. Type names are normalised to ``pkg/msg/Name``.

Refused, with one line naming the type and the line (:class:`~spacecraft_fdi.errors.MessageError`,
a ValueError): a line that is not of that grammar, ROS 1 ``time``/``duration``, a nested type
without a definition, a type that contains itself, nesting deeper than :data:`MAX_DEPTH`, a
fixed array longer than :data:`MAX_FIXED`, a schema larger than :data:`MAX_SCHEMA_BYTES`.

Example:
    >>> defs = parse_schema("float32 voltage\\nfloat32[] cell_voltage\\nstring<=8 slot\\n",
    ...                     "power_msgs/msg/Pack")
    >>> [(f.name, f.kind) for f in defs["power_msgs/msg/Pack"].fields]
    [('voltage', 'float32'), ('cell_voltage', 'float32[]'), ('slot', 'string')]
    >>> defs["power_msgs/msg/Pack"].fields[2].string_bound
    8
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import MappingProxyType

from spacecraft_fdi.errors import MessageError

PRIMITIVE_SIZES: Mapping[str, int] = MappingProxyType({
    "bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2,
    "int32": 4, "uint32": 4, "int64": 8, "uint64": 8, "float32": 4, "float64": 8})
"""Primitive type -> its CDR size and alignment, bytes."""
STRINGS = frozenset({"string", "wstring"})
MAX_DEPTH = 32
"""Deepest nesting of message types accepted."""
MAX_FIXED = 1 << 20
"""Longest fixed array accepted (entries)."""
MAX_SCHEMA_BYTES = 4 << 20
"""Largest definition text accepted (bytes)."""

_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_TYPE = re.compile(rf"^(?P<base>{_NAME}(?:/(?:msg/)?{_NAME})?)(?:<=(?P<sbound>\d+))?"
                   rf"(?:\[(?P<arr>(?:<=)?\d*)\])?$")
_FIELD = re.compile(rf"^(?P<type>\S+)\s+(?P<name>{_NAME})(?:\s+(?P<default>.+))?$")
_CONST = re.compile(rf"^(?P<type>\S+)\s+(?P<name>{_NAME})\s*=\s*(?P<value>.*)$")
_SEP = re.compile(r"^={3,}\s*$")


@dataclass(frozen=True)
class FieldDef:
    """One field of a message definition.

    ``type``: a primitive, ``string``, ``wstring`` or a nested ``pkg/msg/Name``; ``array``:
    ``""`` (one value), ``"fixed"``, ``"bounded"`` or ``"sequence"``; ``length``: the fixed
    length or the bound (0 otherwise); ``string_bound``: ``N`` of ``string<=N`` (0: none);
    ``default``: the default value's text as written (``None``: none).
    """

    name: str
    type: str
    array: str = ""
    length: int = 0
    string_bound: int = 0
    default: str | None = None

    @property
    def kind(self) -> str:
        """The field's kind as :mod:`~spacecraft_fdi.interface.msgtypes` spells it:
        ``float32``, ``float64[9]`` (fixed), ``float32[]`` (bounded or unbounded), a type name."""
        if self.array == "fixed":
            return f"{self.type}[{self.length}]"
        if self.array:
            return f"{self.type}[]"
        return self.type


@dataclass(frozen=True)
class MsgDef:
    """A message type's fields, in order (constants apart)."""

    msgtype: str
    fields: tuple[FieldDef, ...]
    constants: tuple[str, ...] = ()

    def field(self, name: str) -> FieldDef | None:
        """The field called ``name``, or ``None``."""
        for f in self.fields:
            if f.name == name:
                return f
        return None


def normalize_type(name: str, *, package: str | None = None) -> str:
    """``pkg/msg/Name`` of a type written ``pkg/Name``, ``pkg/msg/Name``, or ``Name`` in
    ``package`` (``Header`` is std_msgs's).

    Raises:
        MessageError: not a message type name.

    Example:
        >>> normalize_type("Vector3", package="geometry_msgs"), normalize_type("std_msgs/Header")
        ('geometry_msgs/msg/Vector3', 'std_msgs/msg/Header')
    """
    parts = name.split("/")
    ok = all(re.fullmatch(_NAME, p) for p in parts)
    if ok and len(parts) == 3 and parts[1] == "msg":
        return name
    if ok and len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if ok and len(parts) == 1:
        if name == "Header":
            return "std_msgs/msg/Header"
        if package:
            return f"{package}/msg/{name}"
    raise MessageError(f"'{name}' is not a message type name (pkg/msg/Name)")


def _strip_comment(line: str) -> str:
    """The line without its ``#`` comment (a ``#`` inside quotes is text)."""
    quote = ""
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return line[:i].strip()
    return line.strip()


def parse_msg(text: str, msgtype: str) -> MsgDef:
    """Parse one type's ``.msg`` text (module docstring).

    Raises:
        MessageError: a line outside the grammar (names the type, the line number and text).
    """
    msgtype = normalize_type(msgtype)
    package = msgtype.split("/", 1)[0]
    fields: list[FieldDef] = []
    constants: list[str] = []
    seen: set[str] = set()
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = _strip_comment(raw)
        if not line:
            continue
        where = f"{msgtype} line {lineno} '{line}'"
        const = _CONST.match(line)
        if const is not None and not const.group("type").endswith("]"):
            constants.append(const.group("name"))
            continue
        m = _FIELD.match(line)
        if m is None:
            raise MessageError(f"{where}: not 'TYPE NAME' (a field) or 'TYPE NAME=VALUE' "
                               f"(a constant)")
        f = _field(m.group("type"), m.group("name"), m.group("default"), package, where)
        if f.name in seen:
            raise MessageError(f"{where}: field '{f.name}' defined twice")
        seen.add(f.name)
        fields.append(f)
    return MsgDef(msgtype, tuple(fields), tuple(constants))


def _field(ftype: str, name: str, default: str | None, package: str, where: str) -> FieldDef:
    t = _TYPE.match(ftype)
    if t is None:
        raise MessageError(f"{where}: '{ftype}' is not a field type")
    base, sbound, arr = t.group("base"), t.group("sbound"), t.group("arr")
    if base in ("time", "duration"):
        raise MessageError(f"{where}: '{base}' is a ROS 1 type (use builtin_interfaces/Time "
                           f"or Duration)")
    if sbound is not None and base not in STRINGS:
        raise MessageError(f"{where}: '<={sbound}' bounds strings only")
    if base not in PRIMITIVE_SIZES and base not in STRINGS:
        base = normalize_type(base, package=package)
    array, length = "", 0
    if arr is not None:
        if arr == "":
            array = "sequence"
        elif arr.startswith("<="):
            array, length = "bounded", int(arr[2:])
        else:
            array, length = "fixed", int(arr)
            if length > MAX_FIXED:
                raise MessageError(f"{where}: fixed array of {length} entries (at most "
                                   f"{MAX_FIXED})")
    return FieldDef(name, base, array, length, int(sbound or 0),
                    default.strip() if default is not None else None)


def parse_schema(text: str | bytes, msgtype: str) -> dict[str, MsgDef]:
    """The definitions in a rosbag2 ``ros2msg`` schema (module docstring): type -> definition,
    the root ``msgtype`` first.

    Raises:
        MessageError: a schema too large, a section without its ``MSG:`` line, a bad line, a
            nested type the schema does not define, a type containing itself, nesting too deep.
    """
    if isinstance(text, bytes):
        if len(text) > MAX_SCHEMA_BYTES:
            raise MessageError(f"{msgtype}: schema of {len(text)} bytes (at most "
                               f"{MAX_SCHEMA_BYTES})")
        text = text.decode("utf-8", "replace")
    if len(text) > MAX_SCHEMA_BYTES:
        raise MessageError(f"{msgtype}: schema of {len(text)} characters (at most "
                           f"{MAX_SCHEMA_BYTES})")
    root = normalize_type(msgtype)
    sections: list[tuple[str, list[str]]] = [(root, [])]
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if _SEP.match(line.strip()):
            j = i + 1
            while j < len(lines) and not lines[j].strip():
                j += 1
            head = lines[j].strip() if j < len(lines) else ""
            if not head.startswith("MSG:"):
                raise MessageError(f"{root}: schema line {j + 1}: a '====' separator must be "
                                   f"followed by 'MSG: pkg/Name', got '{head}'")
            sections.append((normalize_type(head[4:].strip()), []))
            i = j + 1
            continue
        sections[-1][1].append(line)
        i += 1
    defs: dict[str, MsgDef] = {}
    for name, body in sections:
        if name not in defs:     # a repeated section: the first one counts (rosbag2 writes one)
            defs[name] = parse_msg("\n".join(body), name)
    check_closure(defs, root)
    return defs


def check_closure(defs: Mapping[str, MsgDef], root: str) -> None:
    """Check that every nested type reachable from ``root`` is defined, none contains itself
    and nesting stays within :data:`MAX_DEPTH`.

    Raises:
        MessageError: the first problem, naming the types.
    """
    done: set[str] = set()

    def visit(name: str, stack: tuple[str, ...]) -> None:
        if name in stack:
            raise MessageError(f"{root}: type {name} contains itself "
                               f"({' -> '.join((*stack[stack.index(name):], name))})")
        if len(stack) >= MAX_DEPTH:
            raise MessageError(f"{root}: types nested deeper than {MAX_DEPTH}")
        if name in done:
            return
        d = defs.get(name)
        if d is None:
            owner = f" (field of {stack[-1]})" if stack else ""
            raise MessageError(f"{root}: no definition of {name}{owner}")
        for f in d.fields:
            if f.type not in PRIMITIVE_SIZES and f.type not in STRINGS:
                visit(f.type, (*stack, name))
        done.add(name)

    visit(root, ())


# -- the installed message packages ----------------------------------------------------------

def share_dirs() -> tuple[Path, ...]:
    """Where ``share/<pkg>`` directories are looked for: each prefix of ``AMENT_PREFIX_PATH``,
    then ``sys.prefix`` (a venv holding the ROS wheels)."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return tuple(dict.fromkeys(Path(p) / "share" for p in prefixes))


def msg_file(msgtype: str) -> Path:
    """The installed ``.msg`` file of ``msgtype`` (first found in :func:`share_dirs`).

    Raises:
        MessageError: none found (the message says where it looked).
    """
    pkg, _, name = normalize_type(msgtype).split("/")
    tried = []
    for share in share_dirs():
        path = share / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path
        tried.append(str(path.parent))
    raise MessageError(f"message type '{pkg}/msg/{name}': no definition {name}.msg in "
                       f"{', '.join(tried)} (is '{pkg}' installed and AMENT_PREFIX_PATH set?)")


@cache
def installed_definitions(msgtype: str) -> Mapping[str, MsgDef]:
    """``msgtype``'s definition and those of every type nested in it, from the installed
    ``.msg`` files (cached per process).

    Raises:
        MessageError: a definition missing or malformed (names the type and the file).
    """
    root = normalize_type(msgtype)
    defs: dict[str, MsgDef] = {}
    todo = [root]
    while todo:
        name = todo.pop()
        if name in defs:
            continue
        path = msg_file(name)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise MessageError(f"{path}: cannot read the definition of {name}: {exc}") from None
        try:
            d = defs[name] = parse_msg(text, name)
        except MessageError as exc:
            raise MessageError(f"{path}: {exc}") from None
        todo.extend(f.type for f in d.fields
                    if f.type not in PRIMITIVE_SIZES and f.type not in STRINGS)
        if len(defs) > 4096:
            raise MessageError(f"{root}: more than 4096 nested types")
    check_closure(defs, root)
    return MappingProxyType(defs)


def layout(defs: Mapping[str, MsgDef], msgtype: str) -> dict[str, str]:
    """``field -> kind`` of one type (the form of :data:`~spacecraft_fdi.interface.msgtypes.
    LAYOUTS`)."""
    return {f.name: f.kind for f in defs[msgtype].fields}
