# SPDX-License-Identifier: Apache-2.0
"""Recovery tables: which diagnosis starts which recovery action (``docs/recovery.md``).

A recovery table (``X/recovery/NAME.yaml`` beside the model ``X/models/NAME.yaml``; the
packaged probe's is ``config/recovery/deep_space_probe.yaml``) is data, never code, in the
style of cFS Limit Checker actionpoints and ECSS PUS service 19 event-action definitions: each
rule maps a diagnosis (a unit or fault, a fault type, a minimum confirmation time, an episode
state) to one action (exclude a sensor, switch to a redundant unit, request safe mode, a
free-form command string), with a persistence (consecutive ticks), a once/repeat policy and a
priority. The table-wide interlock ``margin`` is how much the best diagnosis' posterior must
exceed the runner-up's before anything fires (:mod:`spacecraft_fdi.recovery.engine`).

Validation: every bad input is a :class:`~spacecraft_fdi.errors.ConfigError` naming the file,
the line and the rule (``recovery.yaml:7: rule 'x': persistence must be an integer in
1..100000, got 0``). Names (components, faults, targets) are checked against the interface.

Example:
    >>> t = table_from_dict({"rules": [{"name": "r", "when": {"fault": "f1"},
    ...                      "action": {"kind": "command", "command": "reboot gyro"}}]},
    ...                     faults=("f1",), components={})
    >>> t.rules[0].action.kind, t.rules[0].policy, t.margin
    (<ActionKind.COMMAND: 'command'>, <Policy.ONCE: 'once'>, 0.5)
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from spacecraft_fdi.errors import ConfigError

TABLE_VERSION = 1
"""The ``version`` a table file declares (optional; any other is refused)."""

DEFAULT_MARGIN = 0.5
"""Default interlock margin: best posterior minus the runner-up's (a probability)."""

DEFAULT_SETTLE_S = 1.0
"""Default quiet time (s) after the last new evidence for ``episode: settled``."""

MAX_PERSISTENCE = 100_000
"""Largest persistence (ticks)."""

MAX_PRIORITY = 1000
"""Priorities are integers in 0..MAX_PRIORITY; higher fires first."""

MAX_RULES = 1000
"""Largest number of rules in one table."""

MAX_TIME_S = 1.0e7
"""Largest confirmation time, repeat period and settle time (s)."""

MONITOR_TYPES: tuple[str, ...] = ("FROZEN", "NOISE_HIGH", "NOISE_LOW", "RAIL", "OUT_OF_RANGE",
                                  "NO_DATA")
"""Fault types a signal monitor names (``monitor:<signal>:<VERDICT>`` evidence)."""

ESTIMATE_TYPES: tuple[str, ...] = ("bias", "drift")
"""Fault types of the size estimate (``FdiOutput.estimates[fault]['shape']``)."""

FAULT_TYPES: tuple[str, ...] = ("any", "residual", *MONITOR_TYPES, *ESTIMATE_TYPES)
"""``when.type`` values: ``any``; ``residual`` (supported by a fired residual); a monitor
verdict; an estimate shape."""


class ActionKind(enum.Enum):
    """What a rule asks the flight software to do."""

    EXCLUDE_SENSOR = "exclude_sensor"
    """Stop using the target unit's measurement."""
    SWITCH_UNIT = "switch_unit"
    """Switch the target unit off and (``to``) a redundant one on."""
    SAFE_MODE = "safe_mode"
    """Request the spacecraft's safe mode."""
    COMMAND = "command"
    """A free-form command string for the flight software (never executed here)."""


class Policy(enum.Enum):
    """How often a rule may fire."""

    ONCE = "once"
    """At most once (until the engine is reset)."""
    REPEAT = "repeat"
    """Again each time its condition comes back after a break and persists, and, with
    ``repeat_period_s``, every period while it holds."""


class EpisodeState(enum.Enum):
    """Which alarm episodes a rule acts in."""

    OPEN = "open"
    """Any open episode."""
    SETTLED = "settled"
    """An open episode to which no evidence has joined for the table's ``settle_s``."""


@dataclass(frozen=True)
class Match:
    """The diagnosis a rule acts on: one of its member faults must be the rule's."""

    faults: tuple[str, ...]
    """Faults that match (a component stands for its fault and its sensor hypothesis)."""
    component: dict[str, str]
    """Fault -> the component it belongs to (the default action target)."""
    fault_type: str = "any"
    confirmed_s: float = 0.0
    """Minimum time (s) the diagnosis has been the best without a break."""
    episode: EpisodeState = EpisodeState.OPEN


@dataclass(frozen=True)
class Action:
    """One action: ``target`` ``""`` means the matched component."""

    kind: ActionKind
    target: str = ""
    to: str = ""
    command: str = ""


@dataclass(frozen=True)
class Rule:
    """One row of the table."""

    name: str
    when: Match
    action: Action
    persistence: int = 1
    """Consecutive ticks the condition must hold before the rule fires."""
    policy: Policy = Policy.ONCE
    repeat_period_s: float | None = None
    priority: int = 0
    line: int | None = None


@dataclass(frozen=True)
class RecoveryTable:
    """A validated recovery table."""

    rules: tuple[Rule, ...]
    margin: float = DEFAULT_MARGIN
    settle_s: float = DEFAULT_SETTLE_S
    path: Path | None = None


def recovery_table_path_for(model: str | Path) -> Path:
    """``X/models/NAME.yaml`` -> ``X/recovery/NAME.yaml`` (``X/NAME.yaml`` ->
    ``X/recovery/NAME.yaml``); it need not exist.

    Example:
        >>> recovery_table_path_for("config/models/probe.yaml").as_posix()
        'config/recovery/probe.yaml'
    """
    model = Path(model)
    root = model.parent.parent if model.parent.name == "models" else model.parent
    return root / "recovery" / model.name


def load_recovery_table(path: str | Path, *, faults: Sequence[str],
                        components: Mapping[str, tuple[str, str]]) -> RecoveryTable:
    """Read and validate a table (:func:`~spacecraft_fdi.model.loader.read_yaml`).

    Args:
        path: The table file.
        faults: Every fault the diagnoses can name (the model's, and the sensor hypotheses
            ``<fault>.sensor``).
        components: Component -> ``(fault, measured signal or "")`` (the interface's).

    Raises:
        ConfigError: one line naming the file, line and rule at fault.
    """
    from spacecraft_fdi.model.loader import read_yaml

    p = Path(path)
    doc = read_yaml(p, error=ConfigError)
    return table_from_dict(doc, faults=faults, components=components, path=p)


def table_for_interface(path: str | Path, interface: Any, faults: Sequence[str]
                        ) -> RecoveryTable:
    """:func:`load_recovery_table` with the components of an interface
    (:class:`~spacecraft_fdi.contract.Interface`)."""
    comps = {c.name: (c.fault, c.signal) for c in interface.components}
    return load_recovery_table(path, faults=faults, components=comps)


_TOP = frozenset({"version", "interlock", "rules", "__line__"})
_INTERLOCK = frozenset({"margin", "settle_s", "__line__"})
_RULE = frozenset({"name", "when", "action", "persistence", "policy", "repeat_period_s",
                   "priority", "__line__"})
_WHEN = frozenset({"component", "fault", "type", "confirmed_s", "episode", "__line__"})
_ACTION = frozenset({"kind", "target", "to", "command", "__line__"})
_NEEDS = {ActionKind.EXCLUDE_SENSOR: (), ActionKind.SWITCH_UNIT: ("to",),
          ActionKind.SAFE_MODE: (), ActionKind.COMMAND: ("command",)}
_ALLOWED = {ActionKind.EXCLUDE_SENSOR: {"target"}, ActionKind.SWITCH_UNIT: {"target", "to"},
            ActionKind.SAFE_MODE: set(), ActionKind.COMMAND: {"target", "command"}}


def table_from_dict(doc: Any, *, faults: Sequence[str],
                    components: Mapping[str, tuple[str, str]],
                    path: Path | None = None) -> RecoveryTable:
    """Validate a parsed table (see :func:`load_recovery_table`)."""
    where = str(path) if path is not None else "recovery table"

    def fail(line: Any, msg: str) -> ConfigError:
        at = f"{where}:{line}" if isinstance(line, int) else where
        return ConfigError(f"{at}: {msg}")

    if not isinstance(doc, dict):
        raise fail(None, f"must be a mapping with 'rules', got {type(doc).__name__}")
    top_line = doc.get("__line__")
    _unknown(doc, _TOP, fail, top_line, "table")
    if "version" in doc and (doc["version"] != TABLE_VERSION or
                             isinstance(doc["version"], bool)):
        raise fail(top_line, f"version must be {TABLE_VERSION}, got {doc['version']!r}")
    margin, settle = DEFAULT_MARGIN, DEFAULT_SETTLE_S
    il = doc.get("interlock")
    if il is not None:
        if not isinstance(il, dict):
            raise fail(top_line, f"interlock must be a mapping, got {type(il).__name__}")
        ll = il.get("__line__", top_line)
        _unknown(il, _INTERLOCK, fail, ll, "interlock")
        if "margin" in il:
            margin = _number(il["margin"], 0.0, 1.0, fail, ll, "interlock: margin")
        if "settle_s" in il:
            settle = _number(il["settle_s"], 0.0, MAX_TIME_S, fail, ll, "interlock: settle_s")
    rules_doc = doc.get("rules")
    if not isinstance(rules_doc, list) or not rules_doc:
        raise fail(top_line, "'rules' must be a non-empty list of rules")
    if len(rules_doc) > MAX_RULES:
        raise fail(top_line, f"{len(rules_doc)} rules, at most {MAX_RULES}")
    known_faults = set(faults)
    comp_of_fault: dict[str, str] = {}
    for cname, (fault, _sig) in components.items():
        comp_of_fault.setdefault(fault, cname)
    rules: list[Rule] = []
    names: set[str] = set()
    for i, rd in enumerate(rules_doc):
        if not isinstance(rd, dict):
            raise fail(top_line, f"rules[{i}] must be a mapping, got {type(rd).__name__}")
        line = rd.get("__line__", top_line)
        name = rd.get("name")
        if not isinstance(name, str) or not name.strip():
            raise fail(line, f"rules[{i}]: 'name' must be a non-empty string")
        what = f"rule '{name}'"
        if name in names:
            raise fail(line, f"{what}: duplicate rule name")
        names.add(name)
        _unknown(rd, _RULE, fail, line, what)
        when = _when(rd.get("when"), fail, line, what, known_faults, components, comp_of_fault)
        action = _action(rd.get("action"), fail, line, what, components)
        if action.kind is ActionKind.EXCLUDE_SENSOR and not action.target:
            blind = sorted(c for c in set(when.component.values())
                           if not c or not components.get(c, ("", ""))[1])
            if blind:
                raise fail(line, f"{what}: action: exclude_sensor of the matched unit, but "
                           f"{blind} has no measured signal: give a target")
        persistence = _integer(rd.get("persistence", 1), 1, MAX_PERSISTENCE, fail, line,
                               f"{what}: persistence")
        priority = _integer(rd.get("priority", 0), 0, MAX_PRIORITY, fail, line,
                            f"{what}: priority")
        pol = rd.get("policy", "once")
        try:
            policy = Policy(pol)
        except ValueError:
            raise fail(line, f"{what}: policy must be one of once, repeat, got {pol!r}"
                       ) from None
        period = None
        if "repeat_period_s" in rd:
            if policy is not Policy.REPEAT:
                raise fail(line, f"{what}: repeat_period_s needs policy: repeat")
            period = _number(rd["repeat_period_s"], 0.0, MAX_TIME_S, fail, line,
                             f"{what}: repeat_period_s", low_open=True)
        rules.append(Rule(name=name, when=when, action=action, persistence=persistence,
                          policy=policy, repeat_period_s=period, priority=priority,
                          line=line if isinstance(line, int) else None))
    return RecoveryTable(rules=tuple(rules), margin=margin, settle_s=settle, path=path)


def _unknown(d: Mapping[str, Any], allowed: frozenset[str], fail: Any, line: Any,
             what: str) -> None:
    bad = sorted(str(k) for k in d if k not in allowed)
    if bad:
        keys = ", ".join(sorted(k for k in allowed if k != "__line__"))
        raise fail(line, f"{what}: unknown key(s) {bad} (known: {keys})")


def _number(v: Any, lo: float, hi: float, fail: Any, line: Any, what: str, *,
            low_open: bool = False) -> float:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if not ok or v > hi or v < lo or (low_open and v <= lo):
        rng = f"({lo:g}, {hi:g}]" if low_open else f"[{lo:g}, {hi:g}]"
        raise fail(line, f"{what} must be a number in {rng}, got {v!r}")
    return float(v)


def _integer(v: Any, lo: int, hi: int, fail: Any, line: Any, what: str) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
        raise fail(line, f"{what} must be an integer in {lo}..{hi}, got {v!r}")
    return v


def _names(v: Any) -> list[Any]:
    return list(v) if isinstance(v, list) else [v]


def _when(wd: Any, fail: Any, line: Any, what: str, known_faults: set[str],
          components: Mapping[str, tuple[str, str]], comp_of_fault: Mapping[str, str]
          ) -> Match:
    if not isinstance(wd, dict):
        raise fail(line, f"{what}: 'when' must be a mapping (component or fault, type, "
                   f"confirmed_s, episode)")
    wl = wd.get("__line__", line)
    _unknown(wd, _WHEN, fail, wl, f"{what}: when")
    if ("component" in wd) == ("fault" in wd):
        raise fail(wl, f"{what}: when: give exactly one of 'component' and 'fault'")
    faults: list[str] = []
    owner: dict[str, str] = {}
    if "component" in wd:
        for c in _names(wd["component"]):
            if not isinstance(c, str) or c not in components:
                raise fail(wl, f"{what}: when: unknown component {c!r} (components: "
                           f"{', '.join(components)})")
            base = components[c][0]
            for f in (base, f"{base}.sensor"):
                if f in known_faults and f not in owner:
                    faults.append(f)
                    owner[f] = c
            if base not in owner:
                raise fail(wl, f"{what}: when: component {c!r} has fault {base!r}, which no "
                           f"diagnosis can name")
    else:
        for f in _names(wd["fault"]):
            if not isinstance(f, str) or f not in known_faults:
                raise fail(wl, f"{what}: when: unknown fault {f!r} (faults: "
                           f"{', '.join(sorted(known_faults))})")
            if f not in owner:
                faults.append(f)
                owner[f] = comp_of_fault.get(f.split(".", 1)[0], "")
    ftype = wd.get("type", "any")
    if ftype not in FAULT_TYPES:
        raise fail(wl, f"{what}: when: type must be one of {', '.join(FAULT_TYPES)}, "
                   f"got {ftype!r}")
    confirmed = _number(wd.get("confirmed_s", 0.0), 0.0, MAX_TIME_S, fail, wl,
                        f"{what}: when: confirmed_s")
    ep = wd.get("episode", "open")
    try:
        episode = EpisodeState(ep)
    except ValueError:
        raise fail(wl, f"{what}: when: episode must be one of open, settled, got {ep!r}"
                   ) from None
    return Match(faults=tuple(faults), component=owner, fault_type=str(ftype),
                 confirmed_s=confirmed, episode=episode)


def _action(ad: Any, fail: Any, line: Any, what: str,
            components: Mapping[str, tuple[str, str]]) -> Action:
    kinds = ", ".join(k.value for k in ActionKind)
    if not isinstance(ad, dict):
        raise fail(line, f"{what}: 'action' must be a mapping with 'kind' ({kinds})")
    al = ad.get("__line__", line)
    _unknown(ad, _ACTION, fail, al, f"{what}: action")
    try:
        kind = ActionKind(ad.get("kind"))
    except ValueError:
        raise fail(al, f"{what}: action: kind must be one of {kinds}, got "
                   f"{ad.get('kind')!r}") from None
    extra = sorted(k for k in ad if k not in _ALLOWED[kind] | {"kind", "__line__"})
    if extra:
        raise fail(al, f"{what}: action: {kind.value} takes no {', '.join(extra)}")
    for key in _NEEDS[kind]:
        if key not in ad:
            raise fail(al, f"{what}: action: {kind.value} needs '{key}'")
    vals: dict[str, str] = {}
    for key in ("target", "to", "command"):
        if key in ad:
            v = ad[key]
            if not isinstance(v, str) or not v.strip() or len(v) > 256 or \
                    any(ord(ch) < 32 for ch in v):
                raise fail(al, f"{what}: action: {key} must be a non-empty one-line string "
                           f"of at most 256 characters, got {v!r}")
            vals[key] = v
    target = vals.get("target", "")
    if target and target not in components:
        raise fail(al, f"{what}: action: unknown target {target!r} (components: "
                   f"{', '.join(components)})")
    if kind is ActionKind.EXCLUDE_SENSOR and target and not components[target][1]:
        raise fail(al, f"{what}: action: exclude_sensor target {target!r} has no measured "
                   f"signal")
    return Action(kind=kind, target=target, to=vals.get("to", ""),
                  command=vals.get("command", ""))


__all__ = ["Action", "ActionKind", "EpisodeState", "Match", "Policy", "RecoveryTable", "Rule",
           "load_recovery_table", "recovery_table_path_for", "table_for_interface",
           "table_from_dict"]
