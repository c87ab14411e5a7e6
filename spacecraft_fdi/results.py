# SPDX-License-Identifier: Apache-2.0
"""Typed, versioned results for machines: the JSON outputs, their schemas and typed decoders.

What a consumer of ``spacecraft_fdi`` reads as JSON — ``/fdi/isolation`` (a ``std_msgs/String``
per tick) and the replay summary (``spacecraft-fdi replay --json``) — has a JSON Schema
(draft 2020-12) shipped with the package, ``config/schemas/NAME.schema.json`` (installed under
``share/spacecraft_fdi/config/schemas/``), and carries its version in a ``schema`` key
(``spacecraft_fdi/isolation/1``). The rule: a version's keys never change meaning; a new key or
a changed one is a new version, and a consumer refuses a version it does not know (the decoders
here do). Why not a message package: a ROS message package must be a package of its own
(``rosidl`` + CMake), and colcon never discovers a package nested inside another one, so it
would need a second repository; the JSON keeps the nested, variable-length results (diagnoses,
estimates, support) readable by ``ros2 topic echo``, Foxglove and any language with a JSON
parser, and the schema gives a C++ consumer the same contract (docs/ros.md, "Machine-readable
results").

The schema is the single source: :func:`validate` checks a document against it with a small
validator of exactly the JSON Schema subset the schemas use (``type``, ``enum``, ``const``,
``properties``, ``required``, ``additionalProperties``, ``items``, ``$ref`` into ``$defs``,
``minimum``/``maximum``, ``pattern``) — no dependency at run time; the tests check it agrees
with the ``jsonschema`` package on valid and damaged documents — and the typed decoders
(:class:`IsolationResult`) validate first, then build frozen dataclasses whose fields are the
schema's properties (units in the field names: ``stamp`` is ``stamp_s``).

Example:
    >>> doc = {"schema": ISOLATION_SCHEMA, "stamp": 12.5, "residual_ids": ["ARR1"],
    ...        "fired": ["ARR1"], "states": {"ARR1": "FAULT"}, "candidates": [["f_w1"]],
    ...        "support": [{"faults": ["f_w1"], "residuals": ["ARR1"]}],
    ...        "components": {"wheel1": "FAULT"}, "streams": {"wheels": "OK"},
    ...        "diagnoses": [], "evidence": {"ARR1": ["threshold"]}, "monitors": {},
    ...        "estimates": {}, "episode_start": 12.0, "first_diagnosis": ["f_w1"]}
    >>> r = IsolationResult.from_dict(doc)
    >>> r.stamp_s, r.states["ARR1"], r.candidates
    (12.5, <ResidualState.FAULT: 'FAULT'>, (('f_w1',),))
    >>> r.to_dict() == doc
    True
    >>> IsolationResult.from_dict({**doc, "schema": "spacecraft_fdi/isolation/2"})
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spacecraft_fdi.errors.MessageError: isolation result: schema: ... (this decoder reads version 1)
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType
from typing import Any

from spacecraft_fdi.contract import ComponentState, ResidualState, StreamState
from spacecraft_fdi.errors import ConfigError, MessageError

ISOLATION_SCHEMA = "spacecraft_fdi/isolation/1"
"""``schema`` value of ``/fdi/isolation`` messages (``config/schemas/isolation.schema.json``)."""

COMMAND_SCHEMA = "spacecraft_fdi/command/1"
"""``schema`` value of the operator commands fdi_node executed and published on
``fdi/commands`` (``config/schemas/command.schema.json``)."""

REPLAY_SUMMARY_SCHEMA = "spacecraft_fdi/replay_summary/1"
"""``schema`` value of ``replay --json`` summaries
(``config/schemas/replay_summary.schema.json``)."""

ACTION_SCHEMA = "spacecraft_fdi/action/1"
"""``schema`` value of the recovery actions fdi_node fired and published on ``fdi/actions``
(``config/schemas/action.schema.json``, ``recovery/engine.py``)."""

SCHEMA_FILES: Mapping[str, str] = MappingProxyType({
    ISOLATION_SCHEMA: "isolation.schema.json",
    REPLAY_SUMMARY_SCHEMA: "replay_summary.schema.json",
    COMMAND_SCHEMA: "command.schema.json",
    ACTION_SCHEMA: "action.schema.json",
})
"""Schema id -> its file under ``config/schemas/``."""

MAX_DOCUMENT_CHARS = 16 * 1024 * 1024
"""Longest JSON text a decoder parses (characters)."""


@cache
def load_schema(schema_id: str) -> Mapping[str, Any]:
    """The JSON Schema of ``schema_id`` (a key of :data:`SCHEMA_FILES`), from the share dir."""
    from spacecraft_fdi.resources import config_path

    name = SCHEMA_FILES.get(schema_id)
    if name is None:
        raise ConfigError(f"unknown result schema {schema_id!r} (known: "
                          f"{', '.join(SCHEMA_FILES)})")
    path = config_path("schemas", name)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot read the result schema: {exc}") from None
    if doc.get("$id") != schema_id:
        raise ConfigError(f"{path}: $id is {doc.get('$id')!r}, expected {schema_id!r}")
    return MappingProxyType(doc)


_TYPES: Mapping[str, Any] = MappingProxyType({
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
})


def validate(doc: Any, schema_id: str, *, what: str = "") -> None:
    """Check ``doc`` against the schema ``schema_id``; :class:`MessageError` naming the first
    key path at fault (``diagnoses[0].rank: -1 is below the minimum 0``)."""
    schema = load_schema(schema_id)
    _check(doc, schema, schema, "", what or schema_id)


def _fail(what: str, path: str, message: str) -> MessageError:
    return MessageError(f"{what}: {path or '(document)'}: {message}")


def _check(v: Any, node: Mapping[str, Any], root: Mapping[str, Any], path: str,
           what: str) -> None:
    ref = node.get("$ref")
    if ref is not None:
        if not ref.startswith("#/$defs/"):
            raise ConfigError(f"result schema: unsupported $ref {ref!r}")
        node = root["$defs"][ref[len("#/$defs/"):]]
    if "const" in node and v != node["const"]:
        raise _fail(what, path, f"{v!r} is not {node['const']!r}")
    if "enum" in node and v not in node["enum"]:
        raise _fail(what, path, f"{v!r} is not one of {', '.join(map(str, node['enum']))}")
    types = node.get("type")
    if types is not None:
        names = [types] if isinstance(types, str) else list(types)
        if not any(_TYPES[t](v) for t in names):
            raise _fail(what, path, f"{type(v).__name__} {_short(v)} is not "
                        f"{' or '.join(names)}")
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        if isinstance(v, float) and not math.isfinite(v):
            raise _fail(what, path, f"{v} is not a finite number (JSON has no {v})")
        if "minimum" in node and v < node["minimum"]:
            raise _fail(what, path, f"{v} is below the minimum {node['minimum']}")
        if "maximum" in node and v > node["maximum"]:
            raise _fail(what, path, f"{v} is above the maximum {node['maximum']}")
    if isinstance(v, str) and "pattern" in node and not re.search(node["pattern"], v):
        raise _fail(what, path, f"{v!r} does not match {node['pattern']}")
    if isinstance(v, list) and "items" in node:
        for i, item in enumerate(v):
            _check(item, node["items"], root, f"{path}[{i}]", what)
    if isinstance(v, dict):
        props = node.get("properties", {})
        for key in node.get("required", ()):
            if key not in v:
                raise _fail(what, path, f"missing key '{key}'")
        extra = node.get("additionalProperties", True)
        for key, item in v.items():
            sub = f"{path}.{key}" if path else str(key)
            if key in props:
                _check(item, props[key], root, sub, what)
            elif extra is False:
                raise _fail(what, path, f"unknown key '{key}' (not in the schema)")
            elif isinstance(extra, dict):
                _check(item, extra, root, sub, what)


def _short(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def parse_json(text: str | bytes, *, what: str) -> Any:
    """``json.loads`` with a size bound and NaN/Infinity refused (one-line MessageError)."""
    if len(text) > MAX_DOCUMENT_CHARS:
        raise MessageError(f"{what}: {len(text)} characters, more than {MAX_DOCUMENT_CHARS}")

    def constant(name: str) -> Any:
        raise MessageError(f"{what}: {name} is not JSON (a finite number was expected)")

    try:
        return json.loads(text, parse_constant=constant)
    except (ValueError, RecursionError) as exc:
        if isinstance(exc, MessageError):
            raise
        raise MessageError(f"{what}: not JSON: {exc}") from None


@dataclass(frozen=True)
class SupportGroup:
    """A candidate group and the residuals supporting it."""

    faults: tuple[str, ...]
    residuals: tuple[str, ...]


@dataclass(frozen=True)
class DiagnosisRecord:
    """One ranked diagnosis (``detection/diagnosis.py``'s ``Diagnosis.to_json``)."""

    faults: tuple[str, ...]
    support: Mapping[str, tuple[str, ...]]
    cardinality: int
    monitor_hits: int
    explained: int
    posterior: float
    tied: bool
    rank: int


@dataclass(frozen=True)
class Estimate:
    """A fault-size estimate: ``value`` in the fault's unit (bias) or unit/s (drift)."""

    shape: str
    value: float | None
    sigma: float | None
    residual: str
    response: str
    samples: int
    offset: float | None = None


# JSON key -> dataclass field, where they differ (units in the field names)
_ISOLATION_FIELDS: Mapping[str, str] = MappingProxyType({
    "stamp": "stamp_s", "episode_start": "episode_start_s"})


@dataclass(frozen=True)
class IsolationResult:
    """One ``/fdi/isolation`` message, typed (schema :data:`ISOLATION_SCHEMA`)."""

    schema: str
    stamp_s: float
    residual_ids: tuple[str, ...]
    fired: tuple[str, ...]
    states: Mapping[str, ResidualState]
    candidates: tuple[tuple[str, ...], ...]
    support: tuple[SupportGroup, ...]
    components: Mapping[str, ComponentState]
    streams: Mapping[str, StreamState]
    diagnoses: tuple[DiagnosisRecord, ...]
    evidence: Mapping[str, tuple[str, ...]]
    monitors: Mapping[str, str]
    estimates: Mapping[str, Estimate]
    episode_start_s: float | None
    first_diagnosis: tuple[str, ...]

    @classmethod
    def from_dict(cls, doc: Any) -> IsolationResult:
        """Validate ``doc`` against the schema, then type it (:class:`MessageError`)."""
        what = "isolation result"
        if isinstance(doc, dict) and doc.get("schema") != ISOLATION_SCHEMA:
            raise _fail(what, "schema", f"{doc.get('schema')!r} is not {ISOLATION_SCHEMA!r} "
                        f"(this decoder reads version 1)")
        validate(doc, ISOLATION_SCHEMA, what=what)
        t = tuple
        return cls(
            schema=doc["schema"], stamp_s=float(doc["stamp"]),
            residual_ids=t(doc["residual_ids"]), fired=t(doc["fired"]),
            states=MappingProxyType({k: ResidualState(v) for k, v in doc["states"].items()}),
            candidates=t(t(g) for g in doc["candidates"]),
            support=t(SupportGroup(t(s["faults"]), t(s["residuals"])) for s in doc["support"]),
            components=MappingProxyType({k: ComponentState(v)
                                         for k, v in doc["components"].items()}),
            streams=MappingProxyType({k: StreamState(v) for k, v in doc["streams"].items()}),
            diagnoses=t(DiagnosisRecord(
                faults=t(d["faults"]),
                support=MappingProxyType({k: t(v) for k, v in d["support"].items()}),
                cardinality=d["cardinality"], monitor_hits=d["monitor_hits"],
                explained=d["explained"], posterior=float(d["posterior"]), tied=d["tied"],
                rank=d["rank"]) for d in doc["diagnoses"]),
            evidence=MappingProxyType({k: t(v) for k, v in doc["evidence"].items()}),
            monitors=MappingProxyType(dict(doc["monitors"])),
            estimates=MappingProxyType({f: Estimate(**e) for f, e in doc["estimates"].items()}),
            episode_start_s=doc["episode_start"],
            first_diagnosis=t(doc["first_diagnosis"]))

    @classmethod
    def from_json(cls, text: str | bytes) -> IsolationResult:
        """Parse and decode the JSON text of one message."""
        return cls.from_dict(parse_json(text, what="isolation result"))

    @classmethod
    def from_msg(cls, msg: Any) -> IsolationResult:
        """Decode a ``std_msgs/msg/String`` from ``fdi/isolation`` (anything with ``.data``)."""
        data = getattr(msg, "data", None)
        if not isinstance(data, (str, bytes)):
            raise MessageError(f"isolation result: expected a std_msgs/msg/String, got "
                               f"{type(msg).__name__}")
        return cls.from_json(data)

    def to_dict(self) -> dict[str, Any]:
        """The JSON document again (the keys of the schema)."""
        return {
            "schema": self.schema, "stamp": self.stamp_s,
            "residual_ids": list(self.residual_ids), "fired": list(self.fired),
            "states": {k: str(v) for k, v in self.states.items()},
            "candidates": [list(g) for g in self.candidates],
            "support": [{"faults": list(s.faults), "residuals": list(s.residuals)}
                        for s in self.support],
            "components": {k: str(v) for k, v in self.components.items()},
            "streams": {k: str(v) for k, v in self.streams.items()},
            "diagnoses": [{"faults": list(d.faults),
                           "support": {k: list(v) for k, v in d.support.items()},
                           "cardinality": d.cardinality, "monitor_hits": d.monitor_hits,
                           "explained": d.explained, "posterior": d.posterior,
                           "tied": d.tied, "rank": d.rank} for d in self.diagnoses],
            "evidence": {k: list(v) for k, v in self.evidence.items()},
            "monitors": dict(self.monitors),
            "estimates": {f: {k: v for k, v in vars(e).items()
                              if not (k == "offset" and v is None)}
                          for f, e in self.estimates.items()},
            "episode_start": self.episode_start_s,
            "first_diagnosis": list(self.first_diagnosis),
        }

    @property
    def best(self) -> tuple[str, ...]:
        """Faults of the best diagnosis (``()``: none)."""
        return self.diagnoses[0].faults if self.diagnoses else ()
