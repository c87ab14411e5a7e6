# SPDX-License-Identifier: Apache-2.0
"""Field paths: which part of a ROS message carries a model signal (ROS-free).

Grammar (one path per model signal in an interface file)::

    path    := step ("." step)*
    step    := NAME | NAME "[" INDEX "]" | NAME "[" KEY "]"
    INDEX   := digits                      data[2], angular_velocity_covariance[0]
    KEY     := any text but "]" that is not all digits
                                            velocity[wheel1]: the entry of the 'velocity'
                                            sequence at the position of 'wheel1' in the
                                            message's 'name' sequence (sensor_msgs/JointState)

A keyed step is allowed on a top-level sequence of a type that has a top-level ``name: string[]``
(JointState); the key is looked up by name in every message, so publishers may order or extend
their joints freely. An index step reads a fixed array or a sequence; a sequence too short in a
message is a clear error naming the topic and the field.

Example:
    >>> p = parse_path("velocity[wheel1]")
    >>> p.steps, p.key
    (('velocity',), 'wheel1')
    >>> parse_path("data[2]").index
    2
    >>> parse_path("angular_velocity.x").steps
    ('angular_velocity', 'x')
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from spacecraft_fdi.interface.msgtypes import NUMERIC, field_kind, split_kind

_STEP = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)(?:\[([^\]]+)\])?$")


@dataclass(frozen=True)
class FieldPath:
    """A parsed field path: attribute ``steps``, then optionally an ``index`` or a ``key``
    into the last one (never both)."""

    text: str
    steps: tuple[str, ...]
    index: int | None = None
    key: str | None = None


def parse_path(text: str) -> FieldPath:
    """Parse a field path (module docstring).

    Raises:
        ValueError: not a path of the grammar (the message quotes it and says why).
    """
    if not isinstance(text, str) or not text:
        raise ValueError(f"field path must be a non-empty string, got {text!r}")
    parts = text.split(".")
    steps: list[str] = []
    index: int | None = None
    key: str | None = None
    for i, part in enumerate(parts):
        m = _STEP.match(part)
        if m is None:
            raise ValueError(f"field path '{text}': '{part}' is not NAME, NAME[INDEX] or "
                             f"NAME[KEY]")
        steps.append(m.group(1))
        sel = m.group(2)
        if sel is None:
            continue
        if i != len(parts) - 1:
            raise ValueError(f"field path '{text}': an index or key is allowed on the last "
                             f"step only")
        if sel.isdigit():
            index = int(sel)
        else:
            key = sel.strip()
            if not key:
                raise ValueError(f"field path '{text}': empty key")
    return FieldPath(text, tuple(steps), index, key)


def check_path(msgtype: str, path: FieldPath) -> None:
    """Check that ``path`` reaches one numeric value of ``msgtype``.

    Raises:
        ValueError: no such field, not numeric, an index out of a fixed array, a key where
            the type has no ``name`` sequence (the message names the type and the field).
    """
    try:
        kind = field_kind(msgtype, path.steps)
    except KeyError as exc:
        raise ValueError(f"{msgtype} has no field '{path.text}': {exc.args[0]}") from None
    base, size = split_kind(kind)
    if path.index is None and path.key is None:
        if size is not None:
            raise ValueError(f"{msgtype}: field '{path.text}' is an array ({kind}); name an "
                             f"entry ('{path.text}[0]')")
    elif size is None:
        raise ValueError(f"{msgtype}: field '{'.'.join(path.steps)}' is a {kind}, not an array: "
                         f"'{path.text}' cannot select an entry")
    elif path.index is not None and size and path.index >= int(size):
        raise ValueError(f"{msgtype}: '{path.text}': index {path.index} out of the "
                         f"{kind} array")
    elif path.key is not None:
        if len(path.steps) != 1 or size != "" or _name_kind(msgtype) != "string[]":
            raise ValueError(f"{msgtype}: '{path.text}': a [KEY] selects by the message's "
                             f"'name' sequence, which {msgtype} has not (use an index)")
        if path.steps[0] == "name":
            raise ValueError(f"{msgtype}: '{path.text}': the 'name' field is not numeric")
    if base not in NUMERIC:
        raise ValueError(f"{msgtype}: field '{path.text}' is a {base}, not a number")


def _name_kind(msgtype: str) -> str | None:
    try:
        return field_kind(msgtype, ("name",))
    except KeyError:
        return None
