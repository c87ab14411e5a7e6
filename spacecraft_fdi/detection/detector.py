# SPDX-License-Identifier: Apache-2.0
"""The runtime detector: what every evaluation tick runs after the residuals are computed.

:class:`Detector` joins the per-residual tests (threshold + persistence,
``persistence.py``; block CUSUM and long-horizon window, ``sequential.py``), the episode
bookkeeping (an alarm episode and its history), the single-fault isolation
(``isolation.py``), the multiple-fault diagnoses (``diagnosis.py``) and, for the best
diagnosis, the fault size estimate. It is built by the pipeline
(:meth:`spacecraft_fdi.fdi.pipeline.Pipeline.make_detector`) and run by both engines
(``FdiCore`` tick by tick, ``run_batch`` over a recording): one policy, one place.
Design notes: ``docs/detection.md``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from spacecraft_fdi.analysis.result import equation_sort_key
from spacecraft_fdi.contract import ResidualState
from spacecraft_fdi.detection.diagnosis import (
    Diagnosis,
    EpisodeChange,
    consequence_conflict,
    exonerated_by,
    rank_diagnoses,
)
from spacecraft_fdi.detection.extensions import ResidualTest
from spacecraft_fdi.detection.isolation import Isolator
from spacecraft_fdi.detection.persistence import Persistence
from spacecraft_fdi.detection.sequential import SequentialParams, SequentialTest

if TYPE_CHECKING:
    from spacecraft_fdi.fdi.estimation import Estimator

_QUIET = (ResidualState.OK, ResidualState.STALE, ResidualState.INVALID)


@dataclass
class DetectorOutput:
    """One tick of detection: states, fired ids, isolation, diagnoses."""

    states: tuple[ResidualState, ...]
    fired: tuple[str, ...]
    candidates: tuple[tuple[str, ...], ...]
    support: Mapping[str, tuple[str, ...]]
    exonerated: Mapping[str, tuple[str, ...]]
    evidence: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Residual in FAULT -> the tests that put it there (``threshold``, ``cusum``, ``window``,
    or a registered test's labels: ``detection/extensions.py``)."""
    diagnoses: tuple[Diagnosis, ...] = ()
    """Ranked minimal diagnoses of the episode (``detection/diagnosis.py``), best first."""
    monitors: Mapping[str, str] = field(default_factory=dict)
    """Signal -> monitor alarm verdict, for the channels in alarm now."""
    episode_start: float | None = None
    history: tuple[EpisodeChange, ...] = ()
    estimates: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Fault of the best diagnosis -> size/shape estimate (``fdi/estimation.py``)."""


_NO_EVIDENCE: Mapping[str, tuple[str, ...]] = MappingProxyType({})
_NO_MON: Mapping[str, str] = MappingProxyType({})
_NO_IDS: Mapping[str, str] = MappingProxyType({})
ADAPTIVE_FACTOR = 2.0
"""Thresholds widen by this many times the nonlinear-term bound (``docs/residuals.md``)."""
HISTORY_LIMIT = 32
"""Episode changes kept (the first ones: the story of how a fault was first seen)."""


def widened(thresholds: Sequence[float], bounds: Sequence[float]) -> list[float]:
    """One tick's adaptive thresholds: ``t + ADAPTIVE_FACTOR * b``, and ``t`` where the
    residual's nonlinear-term bound ``b`` is NaN (``docs/residuals.md``)."""
    return [t + ADAPTIVE_FACTOR * b if b == b else t
            for t, b in zip(thresholds, bounds, strict=True)]


def widened_rows(thresholds: Sequence[float], bounds: np.ndarray) -> list[list[float]]:
    """:func:`widened` of every row of ``bounds`` (ticks, residuals) at once, the same floats
    (one multiply and one add per element, in float64 as in Python): what the batch engine
    passes to :meth:`Detector.step` as each tick's ``thresholds`` (``run_batch`` over 2000 s
    of case 1: about 10 % less CPU than a list per tick; bench/RESULTS.md, "Test suite").

    >>> widened_rows([1.0, 2.0], np.array([[0.5, np.nan], [np.inf, 1e308]]))
    [[2.0, 2.0], [inf, inf]]
    >>> widened_rows([1.0, 2.0], np.array([[0.5, np.nan]])) == [widened([1.0, 2.0], [0.5, np.nan])]
    True

    Raises:
        ValueError: ``bounds`` is not a float64 (ticks, len(thresholds)) array (numpy would
            broadcast one column silently, where :func:`widened` refuses the length).
    """
    t = np.asarray(thresholds, dtype=float)
    if bounds.ndim != 2 or bounds.shape[1] != t.size or bounds.dtype != np.float64:
        raise ValueError(f"widened_rows: bounds must be float64 (ticks, {t.size}), got "
                         f"{bounds.dtype} {bounds.shape}")
    with np.errstate(over="ignore", invalid="ignore"):
        rows: list[list[float]] = np.where(np.isnan(bounds), t,
                                           t + ADAPTIVE_FACTOR * bounds).tolist()
    return rows


def _label_table(test: ResidualTest) -> tuple[tuple[str, ...], ...]:
    """Result value -> the labels of its set bits, for every value of ``test``'s bits (a
    power-of-two long table, read at ``value & (len - 1)``; a value with no known bit gets
    the first label)."""
    labels = tuple(test.labels)[:8] or ("?",)
    return tuple(tuple(lab for k, lab in enumerate(labels) if b >> k & 1) or (labels[0],)
                 for b in range(1 << len(labels)))


class Detector:
    """Persistence + sequential tests + episode bookkeeping + isolation + diagnoses
    (``docs/detection.md``).

    An *episode* opens when a residual reaches FAULT or a signal monitor alarms, and closes
    once everything has been quiet for ``episode_reset_s``. Its evidence (every residual that
    fired, every monitor alarm) only grows; single-fault candidates come from the residuals
    (:class:`~spacecraft_fdi.detection.isolation.Isolator`, unchanged), the ranked
    multiple-fault diagnoses from residuals and monitors together
    (:func:`~spacecraft_fdi.detection.diagnosis.rank_diagnoses`).

    The residual tests after the threshold test are ``tests`` (resolved by the pipeline from
    the registered names, ``detection/extensions.py``; run in order every tick, a flat list),
    preceded by a :class:`SequentialTest` over ``sequential`` when that is given.

    The settings (``on``, ``off``, ``latch``, ``settle_s``, ``eval_rate_hz``,
    ``episode_reset_s``, ``max_cardinality``, ``late_confirm_s``) have no defaults here: they
    are :class:`~spacecraft_fdi.contract.FdiConfig`'s, declared once there and passed by
    :meth:`~spacecraft_fdi.fdi.pipeline.Pipeline.make_detector`.
    """

    def __init__(self, ids: Sequence[str], thresholds: Iterable[float], isolator: Isolator, *,
                 on: int, off: int, latch: bool, settle_s: float,
                 eval_rate_hz: float, episode_reset_s: float, max_cardinality: int,
                 late_confirm_s: float,
                 sequential: Sequence[SequentialParams | None] | None = None,
                 tests: Sequence[ResidualTest] = (),
                 faults: Sequence[str] | None = None,
                 signal_fault: Mapping[str, str] | None = None,
                 estimator: Estimator | None = None,
                 failure_rates: Mapping[str, float] | None = None,
                 engine: str | None = None,
                 consequences: Mapping[str, frozenset[str]] | None = None) -> None:
        self.ids = tuple(ids)
        self.consequences = dict(consequences or {})
        """Fault -> the hypotheses its effect reaches through the closed loop
        (``Pipeline.consequences``): a monitor alarm they explain joins the isolated fault."""
        self.thresholds = [float(t) for t in thresholds]
        self.current_thresholds: list[float] = self.thresholds
        self.persistence = Persistence(len(ids), on=on, off=off, latch=latch, engine=engine)
        seq = list(sequential) if sequential is not None else []
        self.sequential = SequentialTest(seq, engine=engine) \
            if any(p is not None for p in seq) else None
        # the residual tests after the threshold test, resolved by the pipeline
        # (detection/extensions.py): a flat list, each with its bits -> labels table
        self.tests: tuple[ResidualTest, ...] = (
            *((self.sequential,) if self.sequential is not None else ()), *tests)
        if self.sequential is None:
            self.sequential = next((t for t in self.tests if isinstance(t, SequentialTest)),
                                   None)
        self._labels = tuple(_label_table(t) for t in self.tests)
        self.rate = float(eval_rate_hz)
        self.isolator = isolator
        self.all_faults = tuple(faults) if faults is not None else isolator.faults
        self.signal_fault = dict(signal_fault or {})
        self.max_cardinality = int(max_cardinality)
        self.failure_rates = dict(failure_rates or {})
        self.settle_s = float(settle_s)
        self.episode: set[str] = set()
        self.ep_monitors: dict[str, frozenset[str]] = {}
        self.in_episode = False
        self.last_change = 0.0
        self.reset_s = float(episode_reset_s)
        self.quiet_since: float | None = None
        self.episode_start: float | None = None
        self.history: list[EpisodeChange] = []
        self.last_candidates: tuple[tuple[str, ...], ...] = ()
        self._dcache: dict[Any, tuple[Diagnosis, ...]] = {}
        self.estimator = estimator
        self.late_confirm_s = float(late_confirm_s)
        self._late: dict[str, float] = {}
        self._best: tuple[str, ...] = ()
        self._all_valid: list[bool] = [True] * len(self.ids)   # read-only, shared per tick

    def step(self, stamp_s: float, r: Sequence[float], *, stale: Sequence[bool],
             invalid: Sequence[bool], monitors: Mapping[str, str] = _NO_MON,
             bounds: Sequence[float] | None = None,
             filtered: Sequence[float] | None = None,
             thresholds: list[float] | None = None) -> DetectorOutput:
        """One tick. ``bounds``: the residuals' nonlinear-term bounds (adaptive thresholds:
        :func:`widened`); or ``thresholds``: this tick's thresholds widened already
        (:func:`widened_rows`, the batch engine), read and never changed."""
        if thresholds is not None:
            thr = thresholds
        elif bounds is not None:
            thr = widened(self.thresholds, bounds)
        else:
            thr = self.thresholds
        self.current_thresholds = thr
        flagged = any(stale) or any(invalid)
        states = self.persistence.step(r, thr, stale=stale if flagged else None,
                                       invalid=invalid if flagged else None)
        pact = self.persistence.active
        evidence = _NO_EVIDENCE
        tests = self.tests
        if not tests and self.estimator is None:
            valid: Sequence[bool] = ()
        elif flagged:
            valid = [not (a or b) for a, b in zip(stale, invalid, strict=True)]
        else:
            if len(self._all_valid) != len(r):
                self._all_valid = [True] * len(r)
            valid = self._all_valid
        if tests:
            tick = round(stamp_s * self.rate)
            results = [t.step(tick, r, valid) for t in tests]
            alarm = any(pact)
            if not alarm:
                for bits in results:
                    if any(bits):
                        alarm = True
                        break
            if alarm:
                ev: dict[str, tuple[str, ...]] = {}
                active = []
                for i in range(len(pact)):
                    names: tuple[str, ...] = ("threshold",) if pact[i] else ()
                    hit = False
                    for bits, table in zip(results, self._labels, strict=True):
                        b = bits[i]
                        if b:
                            names += table[b & (len(table) - 1)]
                            hit = True
                    if names:
                        ev[self.ids[i]] = names
                        active.append(i)
                        if hit and states[i] in (ResidualState.OK, ResidualState.PENDING):
                            states[i] = ResidualState.FAULT
                evidence = ev
            else:
                active = []
        else:
            active = [i for i, a in enumerate(pact) if a]
            if active:
                evidence = {self.ids[i]: ("threshold",) for i in active}
        fired = tuple(self.ids[i] for i in active)
        mon_ids = {f"monitor:{sig}:{v}": sig for sig, v in monitors.items()
                   if sig in self.signal_fault} if monitors else _NO_IDS
        if fired or mon_ids:
            self.quiet_since = None
            if not self.in_episode:
                self.in_episode = True
                self.episode = set()
                self.ep_monitors = {}
                self.history = []
                self.last_change = stamp_s
                self.episode_start = stamp_s
                self._best = ()
                self._late = {}
            new = set(fired) - self.episode
            if new and self.episode and self.late_confirm_s > 0:
                new = self._confirm_late(new, pact, stamp_s)
            new_mon = [m for m in mon_ids if m not in self.ep_monitors]
            if new or new_mon:
                self.episode |= new
                for m in new_mon:
                    own = self.signal_fault[mon_ids[m]]
                    self.ep_monitors[m] = frozenset({own}) if not (
                        self.consequences and self._best) else consequence_conflict(
                        own, m.rsplit(":", 1)[1], self._best, monitors, self.signal_fault,
                        self.consequences)
                self.last_change = stamp_s
                self._pending_change: tuple[str, ...] | None = tuple(
                    sorted(new, key=equation_sort_key)) + tuple(sorted(new_mon))
            else:
                self._pending_change = None
        else:
            self._pending_change = None
            if self.in_episode and all(s in _QUIET for s in states):
                # the episode stays open through a quiet spell shorter than episode_reset_s:
                # a step fault seen through a derivative fires its residual only at onset,
                # and what it builds up later (an integral, a window test) belongs to the
                # same episode
                if self.quiet_since is None:
                    self.quiet_since = stamp_s
                if stamp_s - self.quiet_since >= self.reset_s:
                    self.in_episode = False
                    self.episode = set()
                    self.ep_monitors = {}
                    self.quiet_since = None
        if self.estimator is not None:
            self.estimator.step(stamp_s, r, valid,
                                episode_start=self.episode_start if self.in_episode else None,
                                filtered=filtered)
        if not self.in_episode:
            return DetectorOutput(tuple(states), fired, (), {}, {}, evidence,
                                  monitors=MappingProxyType(dict(monitors)) if monitors
                                  else _NO_MON)
        quiet = [self.ids[i] for i, s in enumerate(states)
                 if s is ResidualState.OK and self.ids[i] not in self.episode]
        settled = stamp_s - self.last_change >= self.settle_s
        cands, support, exon = self.isolator.candidates(fired=self.episode, quiet=quiet,
                                                        settled=settled)
        diags = self._diagnoses(quiet, settled)
        self._best = diags[0].faults if diags else ()
        if self._pending_change is not None and len(self.history) < HISTORY_LIMIT:
            self.history.append(EpisodeChange(stamp_s, self._pending_change, cands,
                                              diags[0].faults if diags else ()))
        self.last_candidates = cands
        est: Mapping[str, Mapping[str, Any]] = {}
        if self.estimator is not None and diags:
            est = self.estimator.estimate(diags[0].support)
        return DetectorOutput(tuple(states), fired, cands, support, exon, evidence,
                              diagnoses=diags, estimates=est,
                              monitors=MappingProxyType(dict(monitors)) if monitors
                              else _NO_MON,
                              episode_start=self.episode_start, history=tuple(self.history))

    def _confirm_late(self, new: set[str], pact: Sequence[bool], stamp_s: float) -> set[str]:
        """Residuals joining an open episode through a sequential test alone, that no fault of
        the current best diagnosis explains, join only once their alarm has lasted
        ``late_confirm_s``: a CUSUM also accumulates the slow modelling errors of a closed
        loop the fault drives far from its operating point (leaky integrals, small-angle
        terms), and such late evidence must not overturn a diagnosis without persisting."""
        best = set(self._best)
        keep = set()
        index = {r: i for i, r in enumerate(self.ids)}
        for rid in new:
            i = index[rid]
            explained = bool(best & set(self.isolator.signature.get(rid, ())))
            if pact[i] or explained or not best:
                keep.add(rid)
                self._late.pop(rid, None)
                continue
            first = self._late.setdefault(rid, stamp_s)
            if stamp_s - first >= self.late_confirm_s:
                keep.add(rid)
                del self._late[rid]
        for rid in list(self._late):
            if rid not in new:
                del self._late[rid]
        return keep

    def _diagnoses(self, quiet: Sequence[str], settled: bool) -> tuple[Diagnosis, ...]:
        key = (frozenset(self.episode), frozenset(quiet) if settled else None,
               frozenset(self.ep_monitors))
        hit = self._dcache.get(key)
        if hit is not None:
            return hit
        sig = self.isolator.signature
        exon = exonerated_by(quiet, sig, self.isolator.sensitivity) if settled else {}
        # a monitor alarm names the hypothesis whose column is every residual reading the
        # channel (the unit's fault, or its sensor hypothesis where the two differ:
        # Pipeline.signal_fault, sensor_hypotheses), so the signature rows need no patching
        fired = {rid: sig.get(rid, frozenset()) for rid in self.episode}
        diags = rank_diagnoses(fired=fired,
                               faults=self.all_faults, monitors=self.ep_monitors,
                               exonerated=exon, max_cardinality=self.max_cardinality,
                               failure_rates=self.failure_rates)
        if len(self._dcache) < 4096:
            self._dcache[key] = diags
        return diags
