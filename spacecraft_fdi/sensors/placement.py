# SPDX-License-Identifier: Apache-2.0
"""Minimal sets of additional measurements that make a model fully diagnosable.

What is computed: the candidates are the model's unknown signals (not their derivatives). A new
measurement of ``x`` adds a fault-free sensor equation ``S_x: y_x = x`` with a new known signal.
The *target* is the diagnosability reached when every candidate is measured: its detectable
faults and its ordered pairs (fi, fj) with fi isolable from fj, under the chosen causality (in
the sense of :mod:`spacecraft_fdi.analysis.structural`: some usable MSO set reacts to fi and
not to fj). When every fault is in its own equation the target is full: every fault detectable,
every ordered pair isolable. A set S of candidates *achieves* the target when the model plus
the sensors of S reaches it. Adding a sensor never loses an MSO set, so achieving is monotone
and the answer is the family of inclusion-minimal achieving sets, listed smallest first (then
in model order of the unknowns). ``()`` in the family means no extra sensor is needed.

The test needs no MSO enumeration: fault f is detectable iff one of its equations is in the
overdetermined part usable under the causality (M+ for mixed; the causal M+ of Frisk et al. 2012
for derivative and integral, :func:`~spacecraft_fdi.analysis.structure.causality.causal_plus`),
and fi is isolable from fj iff one of fi's equations is in that part of the model without fj's
equations. This equals the MSO-based answer of ``analyze --mode structural`` (the tests check it
on the packaged model and 300 random models).

The search is by increasing size over the subsets of candidates, skipping supersets of sets
already found (``max_size`` bounds it; the Fault Diagnosis Toolbox's
``SensorPlacementIsolability`` is the cross-check for mixed causality).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations
from typing import Any

from spacecraft_fdi.analysis.structure.causality import CAUSALITIES, causal_plus
from spacecraft_fdi.analysis.structure.graph import Structure, structure_of
from spacecraft_fdi.errors import AnalysisError, ModelError, UnknownAnalysisOption
from spacecraft_fdi.model.model import Model

MAX_SUBSETS = 200_000
"""Cap on candidate subsets examined (:class:`AnalysisError` beyond; lower ``max_size``)."""


@dataclass(frozen=True)
class Diagnosability:
    """What a structure achieves: detectable faults and isolable ordered pairs.

    Attributes:
        detectable: Detectable faults, model order.
        isolable: Ordered pairs (fi, fj), fi isolable from fj.
    """

    detectable: frozenset[str]
    isolable: frozenset[tuple[str, str]]

    def covers(self, other: Diagnosability) -> bool:
        """True if this achieves at least what ``other`` does."""
        return other.detectable <= self.detectable and other.isolable <= self.isolable


@dataclass(frozen=True)
class SensorPlacement:
    """Result of :func:`place_sensors`.

    Attributes:
        model: Model name.
        level: Level analysed.
        causality: ``der``, ``int`` or ``mixed``.
        require: ``"isolability"`` (detectability and isolability) or ``"detectability"``.
        candidates: Unknowns that may be measured, model order.
        sets: Inclusion-minimal sets of extra measurements, smallest first.
        complete: False when ``max_size`` stopped the search before every size was tried.
        before: Diagnosability of the model as it is.
        target: Diagnosability with every candidate measured.
    """

    model: str
    level: str
    causality: str
    require: str
    candidates: tuple[str, ...]
    sets: tuple[tuple[str, ...], ...]
    complete: bool
    before: Diagnosability
    target: Diagnosability

    def to_json(self) -> dict[str, Any]:
        """The ``sensors --json`` document."""
        def pairs(d: Diagnosability) -> list[list[str]]:
            return [list(p) for p in sorted(d.isolable)]

        faults_target = sorted(self.target.detectable)
        missing = sorted(set(faults_target) - self.before.detectable)
        return {
            "model": self.model,
            "level": self.level,
            "causality": self.causality,
            "require": self.require,
            "candidates": list(self.candidates),
            "sets": [list(s) for s in self.sets],
            "smallest": len(self.sets[0]) if self.sets else None,
            "complete": self.complete,
            "undetectable_now": missing,
            "non_isolable_now": [list(p) for p in sorted(self.target.isolable
                                                         - self.before.isolable)],
            "target": {"detectable": faults_target, "isolable": pairs(self.target)},
        }


def _fault_eqs(s: Structure) -> list[int]:
    out = []
    for j in range(len(s.faults)):
        m = 0
        for i, fm in enumerate(s.fault_mask):
            if fm >> j & 1:
                m |= 1 << i
        out.append(m)
    return out


def diagnosability(s: Structure, *, causality: str = "mixed") -> Diagnosability:
    """Detectable faults and isolable ordered pairs of structure ``s`` under ``causality``.

    Raises:
        AnalysisError: unknown causality.
    """
    if causality not in CAUSALITIES:
        raise UnknownAnalysisOption(f"unknown causality '{causality}' "
                            f"(causalities: {', '.join(CAUSALITIES)})")
    faults = s.faults
    feqs = _fault_eqs(s)
    everything = s.all_equations
    plus = causal_plus(s.incidence, s.differential, everything, causality)
    det = frozenset(f for f, m in zip(faults, feqs, strict=True) if m & plus)
    iso = set()
    for j, fj in enumerate(faults):
        sub = causal_plus(s.incidence, s.differential, everything & ~feqs[j], causality)
        for i, fi in enumerate(faults):
            if i != j and feqs[i] & sub:
                iso.add((fi, fj))
    return Diagnosability(det, frozenset(iso))


def _achieves(s: Structure, target: Diagnosability, causality: str) -> bool:
    """Whether ``s`` reaches ``target`` (``diagnosability(s).covers(target)``), stopping at the
    first target fault or pair it misses: most subsets of the search miss, and each isolability
    check is one causal M+ (the answer is the same, in a third of the time over the packaged
    levels and causalities)."""
    feqs = dict(zip(s.faults, _fault_eqs(s), strict=True))
    everything = s.all_equations
    plus = causal_plus(s.incidence, s.differential, everything, causality)
    if any(not feqs[f] & plus for f in target.detectable):
        return False
    by_from: dict[str, list[str]] = {}
    for fi, fj in target.isolable:
        by_from.setdefault(fj, []).append(fi)
    for fj in s.faults:                       # model order: deterministic
        if fj in by_from:
            sub = causal_plus(s.incidence, s.differential, everything & ~feqs[fj], causality)
            if any(not feqs[fi] & sub for fi in by_from[fj]):
                return False
    return True


def place_sensors(model: Model, *, causality: str = "mixed", require: str = "isolability",
                  candidates: Sequence[str] | None = None,
                  max_size: int | None = None) -> SensorPlacement:
    """Return the inclusion-minimal sets of extra measurements that reach the target.

    Args:
        model: The model, restricted to a level.
        causality: ``"der"``, ``"int"`` or ``"mixed"``.
        require: ``"isolability"`` (target detectability and isolability) or
            ``"detectability"`` (target detectability only).
        candidates: Unknowns that may be measured (default: every unknown of the model).
        max_size: Largest set size tried (default: all sizes).

    Raises:
        AnalysisError: unknown causality or requirement; too many subsets to examine.
        ModelError: a candidate is not an unknown of the model.
    """
    if require not in ("isolability", "detectability"):
        raise UnknownAnalysisOption(f"unknown requirement '{require}' (isolability, detectability)")
    if causality not in CAUSALITIES:
        raise UnknownAnalysisOption(f"unknown causality '{causality}' "
                            f"(causalities: {', '.join(CAUSALITIES)})")
    s = structure_of(model)
    cands = tuple(model.unknown) if candidates is None else tuple(candidates)
    for x in cands:
        if x not in model.unknown:
            raise ModelError(f"{model.source}: sensor candidate '{x}' is not an unknown "
                             f"signal of the model (unknowns: {', '.join(model.unknown)})")
    if max_size is not None and max_size < 0:
        raise AnalysisError(f"{model.source}: max_size (--max-size) must be >= 0, got {max_size}")
    limit = len(cands) if max_size is None else min(max_size, len(cands))
    total = sum(_binom(len(cands), k) for k in range(limit + 1))
    if total > MAX_SUBSETS:
        raise AnalysisError(f"{total} candidate subsets for {len(cands)} candidates: more than "
                            f"{MAX_SUBSETS}; pass max_size (--max-size) or fewer candidates")

    def reach(extra: Sequence[str]) -> Diagnosability:
        d = diagnosability(s.with_sensors(extra), causality=causality)
        if require == "detectability":
            return Diagnosability(d.detectable, frozenset())
        return d

    before = reach(())
    target = reach(cands)
    found: list[tuple[str, ...]] = []
    found_masks: list[int] = []
    for k in range(limit + 1):
        for combo in combinations(range(len(cands)), k):
            cm = 0
            for i in combo:
                cm |= 1 << i
            if any(fm & cm == fm for fm in found_masks):
                continue
            if _achieves(s.with_sensors([cands[i] for i in combo]), target, causality):
                found.append(tuple(cands[i] for i in combo))
                found_masks.append(cm)
        if found_masks and 0 in found_masks:
            break
    return SensorPlacement(
        model=model.name,
        level=model.level,
        causality=causality,
        require=require,
        candidates=cands,
        sets=tuple(found),
        complete=limit == len(cands),
        before=before,
        target=target,
    )


def _binom(n: int, k: int) -> int:
    from math import comb

    return comb(n, k)
