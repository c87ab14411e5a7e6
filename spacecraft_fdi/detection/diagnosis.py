# SPDX-License-Identifier: Apache-2.0
"""Multiple-fault diagnosis: minimal hitting sets of conflicts, ranked, with their evidence.

Consistency-based diagnosis (Reiter, "A theory of diagnosis from first principles", AI 32,
1987; de Kleer & Williams, "Diagnosing multiple faults" — GDE —, AI 32, 1987). A *conflict* is
a set of faults at least one of which must be present: the faults a fired residual is
sensitive to (its signature row), or the single fault of the unit a signal monitor names
(``monitor:g1:FROZEN`` -> ``{f1}``). A *diagnosis* is a set of faults that intersects every
conflict (a hitting set); the *minimal* diagnoses (no proper subset is one) characterise all
of them. Today's single-fault isolator is the cardinality-1 layer of this: a singleton hits
every conflict exactly when the fault is consistent with every fired residual.

Exoneration (the same rule as :mod:`spacecraft_fdi.detection.isolation`). A quiet residual
rules a fault out only if the fault enters it strongly (the ``EXONERATING`` classes ``direct``
and ``derivative``), and only once the fired pattern has settled — the caller decides when
(:func:`exonerated_by` lists the faults each quiet residual rules out). Exonerated faults are
removed from every diagnosis; a conflict left empty means no diagnosis. Like GDE this assumes
no masking: two faults cancelling in a strongly sensitive residual are not considered.
**Monitor evidence wins over exoneration**: a quiet residual bounds a fault's *effect* on the
relation, while a frozen or noisy channel has a real fault whose effect can be below the
thresholds (a gyro frozen while the body rate is steady moves no residual), so the faults a
monitor names are never exonerated (:func:`rank_diagnoses`).

Algorithm. Berge's transversal algorithm, one conflict at a time, keeping only sets within the
cardinality bound (safe: a set over the bound only grows, and it can never be needed to prune
a smaller one) and only minimal ones; sets are bitmasks over the allowed faults, so a call
costs microseconds for the model's 8 faults and a handful of fired residuals.

Order. :func:`minimal_diagnoses`: by cardinality, then by the members' model fault order.
:func:`rank_diagnoses`: cardinality first (parsimony), then the evidence — monitor alarms
naming a member directly (the strongest: they name the unit), then *explained*: the number of
(member, conflict) pairs where the member alone explains the conflict (members that each
account for more of the fired residuals rank higher), then the **posterior** from the faults'
prior probabilities. Members of a diagnosis are listed sorted by name (the ``diagnoses`` key of
the JSON outputs).

Priors and posterior (GDE's probabilities). Each fault ``f`` has a failure rate ``lambda_f``
(1/h: the interface file's per-component ``failure_rate``, default
:data:`DEFAULT_FAILURE_RATE_PER_H`), turned into the probability of having failed within the
reference exposure :data:`PRIOR_EXPOSURE_H`, ``p_f = 1 - exp(-lambda_f * T)``. Under GDE's
independence assumption the probability of a consistent candidate given the evidence is
proportional to ``prod_{f in D} p_f/(1 - p_f)`` (the factors of the faults outside ``D`` are
common to all candidates); ``posterior`` is that product normalised over the ranked
diagnoses, so it sums to 1 over them. Diagnoses equal in cardinality, evidence and posterior
(relative difference below :data:`TIE_RTOL`) are **tied**: ``Diagnosis.tied`` says so, and they
are listed by their members' names, never by where a fault happens to stand in the model file.
With the default (equal) priors a tie stays a tie: which of gyro 1 and gyro 3 failed is then
not decided by the file.

Example:
    >>> minimal_diagnoses([frozenset({"a", "b"}), frozenset({"b", "c"})],
    ...                   faults=("a", "b", "c"))
    (('b',), ('a', 'c'))
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from spacecraft_fdi.contract import DEFAULT_FAILURE_RATE_PER_H, MAX_FAILURE_RATE_PER_H, FdiConfig
from spacecraft_fdi.detection.isolation import EXONERATING
from spacecraft_fdi.errors import ConfigError

_CARDINALITY: int = FdiConfig.setting_default("max_diagnosis_cardinality")
"""Default largest diagnosis: FdiConfig's declaration."""

_CARDINALITY_RANGE = FdiConfig.settings()["max_diagnosis_cardinality"].range or (1, 8)
MAX_CARDINALITY_LIMIT = int(_CARDINALITY_RANGE[1])
"""Largest accepted cardinality bound (the search is exponential in it): the top of
FdiConfig's declared range."""

PRIOR_EXPOSURE_H = 8766.0
"""Exposure the priors refer to (h: one year). Only ratios matter for the ranking; ``T`` sets
how rare a fault must be for a double fault to outweigh it."""

TIE_RTOL = 1e-9
"""Posteriors closer than this (relative) are equal: the diagnoses are tied."""


def fault_prior(failure_rate_per_h: float) -> float:
    """Prior probability of a fault of rate ``failure_rate_per_h`` (1/h) within
    :data:`PRIOR_EXPOSURE_H`.

    Example:
        >>> round(fault_prior(1.0e-5), 4)
        0.0839
    """
    return -math.expm1(-float(failure_rate_per_h) * PRIOR_EXPOSURE_H)


def _check_bound(max_cardinality: Any) -> int:
    ok = isinstance(max_cardinality, int) and not isinstance(max_cardinality, bool)
    if not ok or not 1 <= max_cardinality <= MAX_CARDINALITY_LIMIT:
        raise ConfigError(f"diagnosis: max_cardinality must be an integer in 1.."
                          f"{MAX_CARDINALITY_LIMIT}, got {max_cardinality!r}")
    return max_cardinality


def exonerated_by(quiet: Iterable[str], signature: Mapping[str, Iterable[str]],
                  sensitivity: Mapping[tuple[str, str], str]) -> dict[str, tuple[str, ...]]:
    """Fault -> the quiet residuals that rule it out (sorted), for every fault some quiet
    residual responds to strongly (``sensitivity`` class in ``EXONERATING``; a missing pair
    counts as ``modulated``, as in :class:`~spacecraft_fdi.detection.isolation.Isolator`).

    Call it only once the fired pattern has settled; before that pass ``exonerated=()``.

    Raises:
        ConfigError: a quiet residual is not in ``signature``.

    Example:
        >>> exonerated_by(["R1"], {"R1": ("a", "b")}, {("R1", "a"): "direct",
        ...                                            ("R1", "b"): "integral"})
        {'a': ('R1',)}
    """
    out: dict[str, list[str]] = {}
    for r in sorted(set(quiet)):
        if r not in signature:
            raise ConfigError(f"diagnosis: quiet residual '{r}' is not in the signature "
                              f"({', '.join(sorted(signature))})")
        for f in signature[r]:
            if sensitivity.get((r, f), "modulated") in EXONERATING:
                out.setdefault(f, []).append(r)
    return {f: tuple(rs) for f, rs in sorted(out.items())}


def minimal_diagnoses(conflicts: Sequence[frozenset[str]], *, faults: Sequence[str],
                      exonerated: Iterable[str] = (), max_cardinality: int = _CARDINALITY
                      ) -> tuple[tuple[str, ...], ...]:
    """All minimal hitting sets of ``conflicts`` over the faults not exonerated, up to
    ``max_cardinality`` members.

    Args:
        conflicts: Each a set of faults one of which must be present.
        faults: Every fault name, in model order (the tie-break of the order).
        exonerated: Faults ruled out (a mapping's keys, e.g. :func:`exonerated_by`).
        max_cardinality: Largest diagnosis (1 = single faults only).

    Returns:
        Diagnoses (members sorted by name), by cardinality then model fault order. ``((),)``
        when there is no conflict (nothing to explain); ``()`` when no diagnosis within the
        bound explains the conflicts.

    Raises:
        ConfigError: a bad bound, or a conflict/exonerated fault not in ``faults``.
    """
    k_max = _check_bound(max_cardinality)
    order = {f: i for i, f in enumerate(faults)}
    if len(order) != len(faults):
        raise ConfigError(f"diagnosis: faults are not distinct: {list(faults)}")
    out_set = set(exonerated)
    unknown = sorted(out_set - set(order))
    if unknown:
        raise ConfigError(f"diagnosis: exonerated fault(s) {unknown} not among the faults "
                          f"({', '.join(faults)})")
    allowed = 0
    for f, i in order.items():
        if f not in out_set:
            allowed |= 1 << i
    masks = set()
    for c in conflicts:
        bad = sorted(set(c) - set(order))
        if bad:
            raise ConfigError(f"diagnosis: conflict {sorted(c)} names unknown fault(s) {bad} "
                              f"(faults: {', '.join(faults)})")
        m = 0
        for f in c:
            m |= 1 << order[f]
        masks.add(m & allowed)
    if not masks:
        return ((),)
    if 0 in masks:
        return ()
    # a conflict containing another adds nothing: keep the minimal ones, smallest first
    family = sorted(masks, key=lambda m: (m.bit_count(), m))
    family = [m for i, m in enumerate(family) if not any(p & m == p for p in family[:i])]
    hs = [0]
    for c in family:
        keep = [h for h in hs if h & c]
        grow = set()
        for h in hs:
            if h & c:
                continue
            if h.bit_count() >= k_max:
                continue
            bits = c
            while bits:
                b = bits & -bits
                bits ^= b
                grow.add(h | b)
        # minimality: drop a grown set containing a kept one, or another grown one
        cand = keep + sorted(grow, key=lambda m: (m.bit_count(), m))
        new: list[int] = []
        for m in sorted(cand, key=lambda m: (m.bit_count(), m)):
            if not any(p & m == p for p in new):
                new.append(m)
        hs = new
        if not hs:
            return ()
    inv = {i: f for f, i in order.items()}

    def key(m: int) -> tuple[int, tuple[int, ...]]:
        return m.bit_count(), tuple(i for i in range(m.bit_length()) if m >> i & 1)

    return tuple(tuple(sorted(inv[i] for i in key(m)[1])) for m in sorted(hs, key=key))


@dataclass(frozen=True)
class Diagnosis:
    """One ranked diagnosis.

    Attributes:
        faults: Its faults, sorted by name.
        support: Fault -> ids of the evidence it explains: fired residual ids, then monitor
            ids (``monitor:<signal>:<VERDICT>``), each group sorted.
        rank: Position in the ranking (0 = best).
        monitor_hits: Monitor alarms naming a member directly.
        explained: (member, conflict) pairs where the member explains the conflict alone.
        posterior: Probability among the ranked diagnoses from the priors (module docstring).
        tied: Equal to a neighbour in cardinality, evidence and posterior: the evidence and the
            priors cannot tell them apart.
    """

    faults: tuple[str, ...]
    support: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    rank: int = 0
    monitor_hits: int = 0
    explained: int = 0
    posterior: float = 1.0
    tied: bool = False

    @property
    def cardinality(self) -> int:
        return len(self.faults)

    @property
    def score(self) -> tuple[int, int, int]:
        """The ranking key's evidence part: ``(cardinality, -monitor_hits, -explained)``
        (smaller is better; ties then go to the model fault order)."""
        return self.cardinality, -self.monitor_hits, -self.explained

    def to_json(self) -> dict[str, Any]:
        """``{faults, support, cardinality, monitor_hits, explained, posterior, tied, rank}``."""
        return {"faults": list(self.faults),
                "support": {f: list(v) for f, v in self.support.items()},
                "cardinality": self.cardinality, "monitor_hits": self.monitor_hits,
                "explained": self.explained, "posterior": self.posterior, "tied": self.tied,
                "rank": self.rank}


def rank_diagnoses(*, fired: Mapping[str, Iterable[str]], faults: Sequence[str],
                   monitors: Mapping[str, Iterable[str]] | None = None,
                   exonerated: Iterable[str] = (), max_cardinality: int = _CARDINALITY,
                   failure_rates: Mapping[str, float] | None = None
                   ) -> tuple[Diagnosis, ...]:
    """Minimal diagnoses of the fired residuals and monitor alarms, ranked, best first.

    Args:
        fired: Fired residual id -> the faults it is sensitive to (its signature row).
        faults: Every fault, model order: pass the model's faults (``model.faults``), not only
            those some residual sees — a monitor can name a unit no residual covers.
        monitors: Monitor evidence id (``monitor:g1:FROZEN``) -> the faults it names (one:
            the channel's unit; see :func:`monitor_evidence`). Its faults are never exonerated.
        exonerated: Faults ruled out by settled quiet residuals (:func:`exonerated_by`).
        max_cardinality: Largest diagnosis.
        failure_rates: Fault -> failure rate (1/h, > 0); a fault not listed has
            :data:`DEFAULT_FAILURE_RATE_PER_H`.

    Returns:
        Ranked :class:`Diagnosis` objects (see the module docstring); ``()`` when nothing
        within the bound explains the evidence, or when there is no evidence.

    Raises:
        ConfigError: a bad bound, an unknown fault or a failure rate that is not a positive
            finite number.

    Example:
        >>> ds = rank_diagnoses(fired={"R1": ("a", "b")}, faults=("a", "b"),
        ...                     monitors={"monitor:x:FROZEN": ("b",)})
        >>> ds[0].faults, ds[0].support["b"]
        (('b',), ('R1', 'monitor:x:FROZEN'))
        >>> [(d.faults, d.tied) for d in rank_diagnoses(fired={"R1": ("b", "a")},
        ...                                            faults=("b", "a"))]
        [(('a',), True), (('b',), True)]
        >>> ds = rank_diagnoses(fired={"R1": ("b", "a")}, faults=("b", "a"),
        ...                     failure_rates={"b": 1e-4})
        >>> [(d.faults, round(d.posterior, 2), d.tied) for d in ds]
        [(('b',), 0.94, False), (('a',), 0.06, False)]
    """
    odds = _prior_odds(faults, failure_rates)
    mons = {k: frozenset(v) for k, v in (monitors or {}).items()}
    res = {k: frozenset(v) for k, v in fired.items()}
    evidence = {**res, **mons}
    if not evidence:
        return ()
    named = frozenset().union(*mons.values()) if mons else frozenset()
    exon = [f for f in exonerated if f not in named]
    diags = minimal_diagnoses(list(evidence.values()), faults=faults, exonerated=exon,
                              max_cardinality=max_cardinality)
    order = {f: i for i, f in enumerate(faults)}
    ranked = []
    for d in diags:
        support: dict[str, tuple[str, ...]] = {}
        hits = explained = 0
        for f in d:
            rs = sorted(r for r, fs in res.items() if f in fs)
            ms = sorted(m for m, fs in mons.items() if f in fs)
            support[f] = tuple(rs + ms)
            hits += len(ms)
            explained += len(rs) + len(ms)
        weight = math.prod(odds[f] for f in d)
        ranked.append((d, support, hits, explained, weight))
    del order
    total = math.fsum(t[4] for t in ranked) or 1.0
    ranked.sort(key=lambda t: (len(t[0]), -t[2], -t[3], -t[4], t[0]))

    def same(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
        return (len(a[0]), a[2], a[3]) == (len(b[0]), b[2], b[3]) and \
            abs(a[4] - b[4]) <= TIE_RTOL * max(a[4], b[4])

    n = len(ranked)
    tied = [(i > 0 and same(ranked[i - 1], ranked[i])) or
            (i + 1 < n and same(ranked[i], ranked[i + 1])) for i in range(n)]
    return tuple(Diagnosis(faults=d, support=MappingProxyType(s), rank=i, monitor_hits=h,
                           explained=e, posterior=w / total, tied=tied[i])
                 for i, (d, s, h, e, w) in enumerate(ranked))


def _prior_odds(faults: Sequence[str], failure_rates: Mapping[str, float] | None
                ) -> dict[str, float]:
    """Fault -> ``p/(1 - p)`` of its prior (:func:`fault_prior`)."""
    rates = dict(failure_rates or {})
    unknown = sorted(set(rates) - set(faults))
    if unknown:
        raise ConfigError(f"diagnosis: failure rate for unknown fault(s) {unknown} (faults: "
                          f"{', '.join(faults)})")
    out = {}
    for f in faults:
        lam = rates.get(f, DEFAULT_FAILURE_RATE_PER_H)
        if isinstance(lam, bool) or not isinstance(lam, (int, float)) or \
                not 0 < lam <= MAX_FAILURE_RATE_PER_H:
            raise ConfigError(f"diagnosis: failure rate of fault '{f}' must be a number in "
                              f"(0, {MAX_FAILURE_RATE_PER_H}] (1/h), got {lam!r}")
        out[f] = math.expm1(float(lam) * PRIOR_EXPOSURE_H)   # p/(1-p), p = fault_prior
    return out


def monitor_evidence(alarms: Mapping[str, str], signal_fault: Mapping[str, str]
                     ) -> dict[str, frozenset[str]]:
    """Monitor alarms (signal -> verdict) as evidence ids -> the named unit's fault.

    Args:
        alarms: Signal -> alarm verdict (e.g. ``MonitorBank.alarms``).
        signal_fault: Measured signal -> its unit's fault (from the interface's components:
            ``{"g1": "f1", ...}``).

    Raises:
        ConfigError: an alarm on a signal with no unit fault.

    Example:
        >>> monitor_evidence({"g1": "FROZEN"}, {"g1": "f1"})
        {'monitor:g1:FROZEN': frozenset({'f1'})}
    """
    out = {}
    for sig, verdict in alarms.items():
        f = signal_fault.get(sig)
        if f is None:
            raise ConfigError(f"diagnosis: monitor alarm on signal '{sig}', which is no unit's "
                              f"measured signal ({', '.join(sorted(signal_fault))})")
        out[f"monitor:{sig}:{verdict}"] = frozenset({f})
    return out


@dataclass(frozen=True)
class EpisodeChange:
    """One step of an alarm episode's story: what was added and the diagnosis after it."""

    time_s: float
    added: tuple[str, ...]
    """Residual ids and monitor evidence ids that joined the episode's evidence."""
    candidates: tuple[tuple[str, ...], ...]
    best: tuple[str, ...]
    """Faults of the best diagnosis after the change (``()``: none within the bound)."""


CONSEQUENCE_VERDICTS: frozenset[str] = frozenset({"NOISE_HIGH", "OUT_OF_RANGE", "RAIL"})
"""Monitor verdicts a closed-loop consequence can produce: the *true* signal moving hard or
far (a frozen channel, a silent one or a too quiet one is the channel's own fault)."""

HARD_VERDICTS: frozenset[str] = frozenset({"RAIL", "FROZEN", "NO_DATA"})
"""Monitor verdicts of a hard sensor failure: a channel the flight software keeps using while
it reads nothing like the truth, so that the closed loop carries its error everywhere."""


def closed_loop_reach(equations: Iterable[Any]) -> dict[str, frozenset[str]]:
    """Fault -> the signals its effect reaches through the model's causal structure.

    Each equation computes its ``lhs`` from its other signals and faults (the weighted
    digraph's edges, ``docs/model-format.md``); with the estimator and the controller in the
    model (the full level) the feedback loop is part of this graph, so a sensor fault reaches
    the commands, the actuators, the dynamics and the other sensors.

    Example:
        >>> from types import SimpleNamespace as E
        >>> eqs = [E(lhs="g", signals=("g", "w"), faults=("f",)),
        ...        E(lhs="u", signals=("u", "g"), faults=()),
        ...        E(lhs="w", signals=("w", "u"), faults=()),
        ...        E(lhs="y", signals=("y", "w"), faults=("fy",))]
        >>> sorted(closed_loop_reach(eqs)["f"])
        ['g', 'u', 'w', 'y']
        >>> sorted(closed_loop_reach(eqs)["fy"])
        ['y']
    """
    eqs = list(equations)
    feeds: dict[str, set[str]] = {}     # signal or fault -> the lhs it enters
    for e in eqs:
        for v in (*e.signals, *e.faults):
            if v != e.lhs:
                feeds.setdefault(v, set()).add(e.lhs)
    out: dict[str, frozenset[str]] = {}
    for f in sorted({f for e in eqs for f in e.faults}):
        seen: set[str] = set()
        todo = list(feeds.get(f, ()))
        while todo:
            v = todo.pop()
            if v in seen:
                continue
            seen.add(v)
            todo.extend(feeds.get(v, ()))
        out[f] = frozenset(seen)
    return out


def consequence_conflict(own: str, verdict: str, best: Iterable[str],
                         alarms: Mapping[str, str], signal_fault: Mapping[str, str],
                         consequences: Mapping[str, Iterable[str]]) -> frozenset[str]:
    """The conflict of a monitor alarm naming ``own`` that joins an episode whose best
    diagnosis is ``best``: ``{own}``, plus each member of ``best`` that explains it through
    the closed loop — a hard failure of its own channel now (``alarms``: a verdict of
    :data:`HARD_VERDICTS` on a signal it names) whose consequences (``consequences``: fault
    -> the hypotheses its effect reaches) include ``own``, with a verdict a consequence can
    produce (:data:`CONSEQUENCE_VERDICTS`). Such an alarm is attributed to the isolated fault
    instead of opening a new candidate (issue 27 item 4; ``docs/detection.md``).

    Example:
        >>> sorted(consequence_conflict("f_w2.sensor", "NOISE_HIGH", ("f2",), {"g2": "RAIL"},
        ...                             {"g2": "f2", "varpi2": "f_w2.sensor"},
        ...                             {"f2": {"f_w2.sensor"}}))
        ['f2', 'f_w2.sensor']
        >>> sorted(consequence_conflict("f_w2.sensor", "FROZEN", ("f2",), {"g2": "RAIL"},
        ...                             {"g2": "f2"}, {"f2": {"f_w2.sensor"}}))
        ['f_w2.sensor']
    """
    if verdict not in CONSEQUENCE_VERDICTS:
        return frozenset({own})
    hard = {signal_fault[sig] for sig, v in alarms.items()
            if v in HARD_VERDICTS and sig in signal_fault}
    cause = {f for f in best if f != own and f in hard and own in consequences.get(f, ())}
    return frozenset({own, *cause})

