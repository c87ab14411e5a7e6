# SPDX-License-Identifier: Apache-2.0
"""The recovery rule engine: a recovery table run over the FDI outputs, one tick at a time.

:class:`RecoveryEngine` is fed every :class:`~spacecraft_fdi.contract.FdiOutput` in tick order
(``fdi_node`` live, ``replay`` offline: the same code and the same outputs give the same
actions) and returns the actions that fire at that tick. ROS-free; one small class per concern:

* :class:`StateGate` — nothing fires from a tick where a stream or a residual is INVALID or
  STALE: the tick is *blocked* and every rule's persistence count starts again;
* :class:`Interlock` — nothing fires unless the best diagnosis is the best by the table's
  ``margin`` (its posterior minus the runner-up's, ``detection/diagnosis.py``) and is not
  tied;
* :class:`Confirmation` — how long (s) the best diagnosis has been the best without a break
  (a rule's ``confirmed_s``);
* :class:`RuleState` — one rule's persistence count (consecutive ticks its condition held)
  and its once/repeat bookkeeping.

Per tick, the rules whose condition holds for ``persistence`` ticks fire in priority order
(higher first, then table order); a lower-priority rule whose action names the same target in
the same tick is *pre-empted* (not published; its once/repeat bookkeeping advances as if it had
fired, counted in ``stats['preempted']``).

Example:
    >>> from spacecraft_fdi.recovery.table import table_from_dict
    >>> t = table_from_dict({"rules": [{"name": "r", "when": {"fault": "f1"},
    ...                      "action": {"kind": "safe_mode"}}]}, faults=("f1",),
    ...                     components={})
    >>> RecoveryEngine(t).stats["fired"]
    0
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from spacecraft_fdi.contract import FdiOutput, ResidualState, StreamState
from spacecraft_fdi.recovery.table import (
    ESTIMATE_TYPES,
    ActionKind,
    EpisodeState,
    Policy,
    RecoveryTable,
    Rule,
)
from spacecraft_fdi.results import ACTION_SCHEMA

_BAD_RESIDUAL = (ResidualState.STALE, ResidualState.INVALID)
_EPS_S = 1e-9


@dataclass(frozen=True)
class FiredAction:
    """One action fired by a rule at a tick (published on ``fdi/actions``).

    Attributes:
        seq: 1, 2, ... in firing order.
        stamp_s: The tick (s, the samples' clock).
        rule: The rule's name.
        kind: What to do.
        target: The unit it acts on (``""`` for safe mode).
        to: The redundant unit to switch to (``switch_unit``).
        command: The free-form command (``command``).
        priority: The rule's priority.
        fault: The diagnosis member the rule matched.
        diagnosis: The best diagnosis' faults.
        posterior: Its posterior.
        margin: Its posterior minus the runner-up's (``None``: no runner-up).
        episode_start_s: When the alarm episode opened (s).
        confirmed_s: How long the diagnosis had been the best (s).
    """

    seq: int
    stamp_s: float
    rule: str
    kind: ActionKind
    target: str
    to: str
    command: str
    priority: int
    fault: str
    diagnosis: tuple[str, ...]
    posterior: float
    margin: float | None
    episode_start_s: float | None
    confirmed_s: float

    def to_json(self) -> dict[str, Any]:
        """The ``spacecraft_fdi/action/1`` document (``config/schemas/action.schema.json``)."""
        return {"schema": ACTION_SCHEMA, "seq": self.seq, "stamp": self.stamp_s,
                "rule": self.rule, "action": self.kind.value, "target": self.target,
                "to": self.to, "command": self.command, "priority": self.priority,
                "fault": self.fault, "diagnosis": list(self.diagnosis),
                "posterior": _finite(self.posterior), "margin": _finite(self.margin),
                "episode_start": self.episode_start_s, "confirmed_s": self.confirmed_s}

    def to_text(self) -> str:
        """The JSON text (what ``fdi/actions`` carries in ``std_msgs/String.data``)."""
        return json.dumps(self.to_json(), separators=(",", ":"), allow_nan=False)

    @classmethod
    def from_json(cls, doc: Any) -> FiredAction:
        """Decode a document, validated against the schema first.

        Raises:
            MessageError: the document does not match ``spacecraft_fdi/action/1``.
        """
        from spacecraft_fdi.results import validate

        validate(doc, ACTION_SCHEMA, what="recovery action")
        return cls(seq=doc["seq"], stamp_s=float(doc["stamp"]), rule=doc["rule"],
                   kind=ActionKind(doc["action"]), target=doc["target"], to=doc["to"],
                   command=doc["command"], priority=doc["priority"], fault=doc["fault"],
                   diagnosis=tuple(doc["diagnosis"]), posterior=float(doc["posterior"]),
                   margin=None if doc["margin"] is None else float(doc["margin"]),
                   episode_start_s=None if doc["episode_start"] is None
                   else float(doc["episode_start"]),
                   confirmed_s=float(doc["confirmed_s"]))


def _finite(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


class StateGate:
    """Whether a tick may fire anything: every stream OK, no residual STALE or INVALID.

    Example:
        >>> StateGate().blocked({"gyro": StreamState.STALE}, ())
        'stream gyro is STALE'
    """

    def blocked(self, streams: Mapping[str, StreamState],
                states: Sequence[ResidualState]) -> str | None:
        """Why the tick is blocked, or ``None``."""
        for name, st in streams.items():
            if st is not StreamState.OK:
                return f"stream {name} is {st.value}"
        for rs in states:
            if rs in _BAD_RESIDUAL:
                return f"a residual is {rs.value}"
        return None


class Interlock:
    """The best diagnosis must lead the runner-up's posterior by ``margin`` and not be tied.

    Example:
        >>> from spacecraft_fdi.detection.diagnosis import Diagnosis
        >>> Interlock(0.5).lead((Diagnosis(("a",), posterior=0.75),
        ...                      Diagnosis(("b",), posterior=0.25)))
        (True, 0.5)
    """

    def __init__(self, margin: float) -> None:
        self.margin = float(margin)

    def lead(self, diagnoses: Sequence[Any]) -> tuple[bool, float | None]:
        """``(passes, best posterior minus the runner-up's or None)``."""
        if not diagnoses:
            return False, None
        best = diagnoses[0]
        if len(diagnoses) == 1:
            return not best.tied, None
        lead = float(best.posterior) - float(diagnoses[1].posterior)
        return (not best.tied) and lead >= self.margin - _EPS_S, lead


class Confirmation:
    """How long (s) the current best diagnosis has been the best without a break."""

    def __init__(self) -> None:
        self.best: tuple[str, ...] = ()
        self.since: float | None = None

    def update(self, stamp_s: float, best: tuple[str, ...]) -> float:
        """The age (s) of ``best`` as the best diagnosis at ``stamp_s`` (0 when new)."""
        if best != self.best or self.since is None:
            self.best = best
            self.since = stamp_s
        return stamp_s - self.since if best else 0.0


@dataclass
class RuleState:
    """One rule's persistence and once/repeat bookkeeping."""

    rule: Rule
    count: int = 0
    armed: bool = True
    fired: int = 0
    last_fire_s: float | None = None

    def observe(self, holds: bool) -> None:
        """Count a tick where the condition held, or break the run (re-arming repeat)."""
        if holds:
            self.count += 1
        else:
            self.count = 0
            self.armed = True

    def due(self, stamp_s: float) -> bool:
        """Whether the rule fires now (its condition has persisted and its policy allows)."""
        r = self.rule
        if self.count < r.persistence:
            return False
        if r.policy is Policy.ONCE:
            return self.fired == 0
        if self.armed:
            return True
        period = r.repeat_period_s
        return period is not None and self.last_fire_s is not None and \
            stamp_s - self.last_fire_s >= period - _EPS_S

    def mark(self, stamp_s: float) -> None:
        self.fired += 1
        self.armed = False
        self.last_fire_s = stamp_s


class RecoveryEngine:
    """Run a :class:`~spacecraft_fdi.recovery.table.RecoveryTable` over FDI outputs.

    Args:
        table: The validated table.

    ``stats``: ``ticks``, ``blocked_state`` (ticks with a diagnosis blocked by a STALE or
    INVALID stream or residual), ``blocked_margin`` (ticks with a diagnosis the interlock
    refused), ``fired``, ``preempted``.
    """

    def __init__(self, table: RecoveryTable) -> None:
        self.table = table
        self.gate = StateGate()
        self.interlock = Interlock(table.margin)
        self.confirmation = Confirmation()
        self.rules = [RuleState(r) for r in table.rules]
        self._order = sorted(range(len(self.rules)),
                             key=lambda i: (-self.rules[i].rule.priority, i))
        self.fired: list[FiredAction] = []
        self.stats: dict[str, int] = {"ticks": 0, "blocked_state": 0, "blocked_margin": 0,
                                      "fired": 0, "preempted": 0}
        self.last_block: str | None = None

    def reset(self) -> None:
        """Forget every rule's state (the operator's reset of detection: a fresh start)."""
        self.rules = [RuleState(r) for r in self.table.rules]
        self.confirmation = Confirmation()

    def step(self, o: FdiOutput) -> tuple[FiredAction, ...]:
        """The actions that fire at this tick (possibly none), in priority order."""
        self.stats["ticks"] += 1
        diags = o.diagnoses
        best = diags[0] if diags else None
        age = self.confirmation.update(o.stamp_s, tuple(best.faults) if best else ())
        if best is None or o.episode_start is None:
            for rs in self.rules:
                rs.observe(False)
            return ()
        why = self.gate.blocked(o.stream_status, o.states)
        passes, lead = self.interlock.lead(diags)
        if why is not None:
            self.stats["blocked_state"] += 1
            self.last_block = why
        elif not passes:
            self.stats["blocked_margin"] += 1
            self.last_block = "interlock: best diagnosis not ahead by the margin"
        ok = why is None and passes
        last_change = o.history[-1].time_s if o.history else o.episode_start
        settled = o.stamp_s - last_change >= self.table.settle_s - _EPS_S
        matched: dict[int, str] = {}
        for i, rs in enumerate(self.rules):
            f = self._match(rs.rule, best, o, age, settled) if ok else None
            rs.observe(f is not None)
            if f is not None:
                matched[i] = f
        out: list[FiredAction] = []
        used: set[str] = set()
        for i in self._order:
            rs = self.rules[i]
            if i not in matched or not rs.due(o.stamp_s):
                continue
            rule = rs.rule
            fault = matched[i]
            target = rule.action.target or (rule.when.component.get(fault, "")
                                            if rule.action.kind is not ActionKind.SAFE_MODE
                                            else "")
            key = target or rule.action.kind.value
            rs.mark(o.stamp_s)
            if key in used:
                self.stats["preempted"] += 1
                continue
            used.add(key)
            act = FiredAction(seq=len(self.fired) + 1, stamp_s=o.stamp_s, rule=rule.name,
                              kind=rule.action.kind, target=target, to=rule.action.to,
                              command=rule.action.command, priority=rule.priority,
                              fault=fault, diagnosis=tuple(best.faults),
                              posterior=float(best.posterior), margin=lead,
                              episode_start_s=o.episode_start, confirmed_s=round(age, 9))
            self.fired.append(act)
            out.append(act)
        self.stats["fired"] += len(out)
        return tuple(out)

    def _match(self, rule: Rule, best: Any, o: FdiOutput, age: float, settled: bool
               ) -> str | None:
        """The member of ``best`` the rule matches (its condition holds), or ``None``."""
        w = rule.when
        if age < w.confirmed_s - _EPS_S:
            return None
        if w.episode is EpisodeState.SETTLED and not settled:
            return None
        for f in best.faults:
            if f in w.component and _has_type(f, w.fault_type, best, o):
                return str(f)
        return None


def _has_type(fault: str, ftype: str, best: Any, o: FdiOutput) -> bool:
    """Whether the evidence of ``fault`` in ``best`` shows the fault type ``ftype``."""
    if ftype == "any":
        return True
    support = best.support.get(fault, ())
    if ftype == "residual":
        return any(not s.startswith("monitor:") for s in support)
    if ftype in ESTIMATE_TYPES:
        est = o.estimates.get(fault)
        return est is not None and est.get("shape") == ftype
    return any(s.startswith("monitor:") and s.rsplit(":", 1)[-1] == ftype for s in support)


def run_table(table: RecoveryTable, outputs: Sequence[FdiOutput]) -> list[FiredAction]:
    """Every action a table fires over a sequence of outputs (a fresh engine)."""
    eng = RecoveryEngine(table)
    for o in outputs:
        eng.step(o)
    return list(eng.fired)


__all__ = ["ACTION_SCHEMA", "Confirmation", "FiredAction", "Interlock", "RecoveryEngine",
           "RuleState", "StateGate", "run_table"]
