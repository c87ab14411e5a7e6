# SPDX-License-Identifier: Apache-2.0
"""ROS 2 topic-name rules in pure Python (no rclpy), for the files that name topics.

A topic name from an interface file (``streams.<s>.topic``) or a params file
(``topics.<stream>``) reached rclpy unchecked: ``"/gy ro//"`` or ``"/gyrö"`` raised
``InvalidTopicNameException`` inside ``create_subscription`` and fdi_node stopped on an
"internal error". The interface loader and ``ros.paramsfile.check_params_files`` (run by the
nodes before ``rclpy.init``) call :func:`topic_name_error` instead and give one line naming the
file, the field or parameter and the rule broken.

The rules are rcl's (``rcl_validate_topic_name``, Jazzy) for the name as written, then rmw's
(``rmw_validate_full_topic_name``) for the name expanded the way ``rcl_expand_topic_name`` does
(``~`` is the node's namespace and name, ``{node}``, ``{ns}``, ``{namespace}`` substitutions,
a relative name goes under the namespace):

* not empty; does not end with ``/``;
* only ASCII letters, digits, ``_``, ``/``, a ``~`` as the first character only, and ``{...}``
  substitutions (unnested, closed, of letters, digits and ``_``, not starting with a digit);
* no token (the name's start, or after a ``/``) starts with a digit; a leading ``~`` is
  followed by ``/`` (rcl does not look at the last character: ``~x`` passes, ``~xy`` not);
* expanded: no repeated ``/``, a known substitution, at most :data:`MAX_TOPIC_LENGTH`
  characters.

``test/interface/test_interface_files.py`` compares the verdicts with rclpy's own
(``rclpy.validate_topic_name``, ``rclpy.expand_topic_name``,
``rclpy.validate_full_topic_name``) on a fixed list and on random names.

Example:
    >>> topic_name_error("/gyro") is None
    True
    >>> topic_name_error("/gy ro//")
    'topic name must not end with a forward slash'
    >>> topic_name_error("/gyrö")
    "topic name must not contain characters other than alphanumerics, '_', '~', '{', or '}'"
    >>> expand_topic_name("~/status", node="fdi_node", namespace="/sc1")
    '/sc1/fdi_node/status'
"""

from __future__ import annotations

MAX_TOPIC_LENGTH = 255 - 8
"""Longest expanded topic name, characters (rmw's ``RMW_TOPIC_MAX_NAME_LENGTH``)."""

_ALNUM = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789")
_DIGITS = frozenset("0123456789")

EMPTY = "topic name must not be empty string"
ENDS_WITH_SLASH = "topic name must not end with a forward slash"
CHARACTERS = ("topic name must not contain characters other than alphanumerics, '_', '~', '{', "
              "or '}'")
NUMBER_START = "topic name token must not start with a number"
UNMATCHED_BRACE = "topic name must not have unmatched (unbalanced) curly braces '{}'"
TILDE = "topic name must not have tilde '~' unless it is the first character"
TILDE_SLASH = "topic name must not have a tilde '~' that is not followed by a forward slash '/'"
SUBSTITUTION_CHARACTERS = ("substitution name must not contain characters other than "
                           "alphanumerics or '_'")
SUBSTITUTION_NUMBER = "substitution name must not start with a number"
REPEATED_SLASH = "topic name must not contain repeated '/'"
TOO_LONG = f"topic name must not be longer than {MAX_TOPIC_LENGTH} characters once expanded"


class TopicNameError(ValueError):
    """A name that breaks a rule (the message is the rule)."""


def _validate(name: str) -> str | None:
    """rcl_validate_topic_name: the rule ``name`` breaks as written, or ``None``."""
    if not name:
        return EMPTY
    if name[0] in _DIGITS:
        return NUMBER_START
    if name[-1] == "/":
        return ENDS_WITH_SLASH
    in_brace = False
    brace_at = 0
    for i, ch in enumerate(name):
        if ch in _ALNUM:
            if ch in _DIGITS and in_brace and i == brace_at + 1:
                return SUBSTITUTION_NUMBER
        elif ch == "_":
            continue
        elif ch == "/":
            if in_brace:
                return SUBSTITUTION_CHARACTERS
        elif ch == "~":
            if i != 0:
                return TILDE
        elif ch == "{":
            if in_brace:
                return SUBSTITUTION_CHARACTERS
            in_brace, brace_at = True, i
        elif ch == "}":
            if not in_brace:
                return UNMATCHED_BRACE
            in_brace = False
        else:
            return SUBSTITUTION_CHARACTERS if in_brace else CHARACTERS
    if in_brace:
        return UNMATCHED_BRACE
    for i in range(len(name) - 1):    # rcl skips the last character: "~x" passes
        if name[i] == "/":
            if name[i + 1] in _DIGITS:
                return NUMBER_START
        elif i == 1 and name[0] == "~":
            return TILDE_SLASH
    return None


def expand_topic_name(name: str, *, node: str = "fdi_node", namespace: str = "/") -> str:
    """The fully qualified form of ``name`` for a node ``node`` in ``namespace`` (as
    ``rcl_expand_topic_name``), checked.

    Raises:
        TopicNameError: the rule broken (before or after the expansion).
    """
    rule = _validate(name)
    if rule is not None:
        raise TopicNameError(rule)
    ns = namespace if namespace.startswith("/") else "/" + namespace
    base = ns.rstrip("/")
    out = name
    if out.startswith("~"):
        out = f"{base}/{node}" + out[1:]
    while "{" in out:
        start = out.index("{")
        end = out.index("}", start)
        key = out[start + 1:end]
        value = {"node": node, "ns": ns, "namespace": ns}.get(key)
        if value is None:
            raise TopicNameError(f"unknown substitution: {{{key}}}")
        out = out[:start] + value + out[end + 1:]
    if not out.startswith("/"):
        out = f"{base}/{out}"
    if out.endswith("/"):
        raise TopicNameError(ENDS_WITH_SLASH)
    if "//" in out:
        raise TopicNameError(REPEATED_SLASH)
    if len(out) > MAX_TOPIC_LENGTH:
        raise TopicNameError(TOO_LONG)
    return out


def topic_name_error(name: object) -> str | None:
    """The ROS 2 rule ``name`` breaks as a topic name, or ``None`` when it is valid."""
    if not isinstance(name, str):
        return f"a topic name must be a string, got {type(name).__name__}"
    try:
        expand_topic_name(name)
    except TopicNameError as exc:
        return str(exc)
    return None


def topic_token(name: str) -> str:
    """``name`` as one valid topic-name token: every character other than an ASCII letter,
    digit or ``_`` becomes ``_``, a leading digit (or an empty name) gets a ``_`` in front
    (``fdi/reconstructed/<stream>`` for any stream name of an interface).

    Example:
        >>> topic_token("gyro"), topic_token("star tracker-2"), topic_token("9axis")
        ('gyro', 'star_tracker_2', '_9axis')
    """
    out = "".join(c if c in _ALNUM or c == "_" else "_" for c in name)
    return "_" + out if not out or out[0] in _DIGITS else out
