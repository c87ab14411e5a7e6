# SPDX-License-Identifier: Apache-2.0
"""Build what ``FdiCore`` runs: ARR set -> residuals -> compiled bank, thresholds, detector.

Example:
    >>> from spacecraft_fdi.fdi.core import FdiConfig
    >>> pipe = build_pipeline(FdiConfig.default(arrs=resolve_arrs("paper"), thresholds=None))
    >>> pipe.residual_ids
    ('ARR1', 'ARR2', 'ARR3', 'ARR4', 'ARR5', 'ARR6', 'ARR7', 'ARR8')
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from spacecraft_fdi.analysis.result import Arr, equation_sort_key
from spacecraft_fdi.detection.diagnosis import (
    Diagnosis,
    EpisodeChange,
    exonerated_by,
    rank_diagnoses,
)
from spacecraft_fdi.detection.isolation import Isolator, fault_sensitivity
from spacecraft_fdi.detection.limits import DEFAULT_ABS_LIMIT, Limits, load_limits
from spacecraft_fdi.detection.monitors import _FIELDS as MONITOR_FIELDS
from spacecraft_fdi.detection.monitors import ChannelSettings, MonitorBank, settings_from_dict
from spacecraft_fdi.detection.persistence import Persistence
from spacecraft_fdi.detection.sequential import (
    CUSUM,
    WINDOW,
    SequentialParams,
    SequentialSettings,
    SequentialTest,
    has_long_horizon_form,
    params_from_entry,
)
from spacecraft_fdi.detection.thresholds import Thresholds, load_thresholds
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.fdi.estimation import Estimator, fault_coefficients
from spacecraft_fdi.model.expr import der
from spacecraft_fdi.model.loader import load_model
from spacecraft_fdi.model.model import Model
from spacecraft_fdi.residuals.compile import FilterSpec, ResidualBank, compile_residuals
from spacecraft_fdi.residuals.generate import Residual, derivative_order, generate_residuals
from spacecraft_fdi.signals import COMPONENTS, STREAMS

if TYPE_CHECKING:
    from spacecraft_fdi.fdi.core import FdiConfig

ARR_MODES: tuple[str, ...] = ("paper", "complete", "structural")
"""Named ARR sets of ``replay --arrs``: every ARR of that analysis mode, unselected."""

SKIPPED_MSOS: list[str] = []
"""Ids of the structural MSOs the last ``resolve_arrs("structural")`` left out."""

DEFAULT_CUTOFF_HZ = 0.1
DEFAULT_LEAK_S = 1000.0


def resolve_arrs(spec: str | Path, *, model: Model | None = None, level: str | None = None
                 ) -> tuple[Arr, ...]:
    """ARRs named by ``spec``: ``paper``/``complete``/``structural`` (analysis of ``model``,
    default the packaged one, all ARRs unselected) or a selection file.

    Raises:
        ConfigError: unreadable selection file.
    """
    if str(spec) in ARR_MODES:
        from spacecraft_fdi.analysis import analyze

        m = model if model is not None else load_model()
        kwargs = {"causality": "mixed"} if str(spec) == "structural" else {}
        arrs = tuple(analyze(m, mode=str(spec), level=level, **kwargs).arrs)
        if str(spec) != "structural":
            return arrs
        # Structural MSOs whose residual needs a simultaneous integration of coupled states
        # (a loop through integrals, e.g. {C1 C12 C13 C14 C21 C22 C23}) cannot be generated
        # as one expression, and third derivatives are beyond the state-variable filter; they
        # are left out (listed in SKIPPED_MSOS).
        from spacecraft_fdi.errors import ResidualError
        from spacecraft_fdi.residuals.generate import generate_residual, max_derivative_order

        keep = []
        SKIPPED_MSOS.clear()
        limit = FilterSpec().order - 1
        for a in arrs:
            try:
                r = generate_residual(m, a)
            except ResidualError:
                SKIPPED_MSOS.append(a.id)
                continue
            if max_derivative_order(r.expr) > limit:  # beyond the state-variable filter
                SKIPPED_MSOS.append(a.id)
                continue
            keep.append(a)
        return tuple(keep)
    from spacecraft_fdi.selection.file import load_selection

    return load_selection(spec).arrs


@dataclass
class DetectorOutput:
    """One tick of detection: states, fired ids, isolation, diagnoses."""

    states: tuple[str, ...]
    fired: tuple[str, ...]
    candidates: tuple[tuple[str, ...], ...]
    support: Mapping[str, tuple[str, ...]]
    exonerated: Mapping[str, tuple[str, ...]]
    evidence: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Residual in FAULT -> the tests that put it there (``threshold``, ``cusum``, ``window``)."""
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
ADAPTIVE_FACTOR = 2.0
"""Thresholds widen by this many times the nonlinear-term bound (``docs/residuals.md``)."""
HISTORY_LIMIT = 32
"""Episode changes kept (the first ones: the story of how a fault was first seen)."""


class Detector:
    """Persistence + sequential tests + episode bookkeeping + isolation + diagnoses
    (``docs/detection.md``).

    An *episode* opens when a residual reaches FAULT or a signal monitor alarms, and closes
    once everything has been quiet for ``episode_reset_s``. Its evidence (every residual that
    fired, every monitor alarm) only grows; single-fault candidates come from the residuals
    (:class:`~spacecraft_fdi.detection.isolation.Isolator`, unchanged), the ranked
    multiple-fault diagnoses from residuals and monitors together
    (:func:`~spacecraft_fdi.detection.diagnosis.rank_diagnoses`).
    """

    def __init__(self, ids: Sequence[str], thresholds: Sequence[float], isolator: Isolator, *,
                 on: int, off: int, latch: bool, settle_s: float,
                 sequential: Sequence[SequentialParams | None] | None = None,
                 eval_rate_hz: float = 10.0, episode_reset_s: float = 0.0,
                 faults: Sequence[str] | None = None,
                 signal_fault: Mapping[str, str] | None = None,
                 max_cardinality: int = 2, estimator: Estimator | None = None,
                 late_confirm_s: float = 0.0) -> None:
        self.ids = tuple(ids)
        self.thresholds = [float(t) for t in thresholds]
        self.current_thresholds: list[float] = self.thresholds
        self.persistence = Persistence(len(ids), on=on, off=off, latch=latch)
        seq = list(sequential) if sequential is not None else []
        self.sequential = SequentialTest(seq) if any(p is not None for p in seq) else None
        self.rate = float(eval_rate_hz)
        self.isolator = isolator
        self.all_faults = tuple(faults) if faults is not None else isolator.faults
        self.signal_fault = dict(signal_fault or {})
        self.max_cardinality = int(max_cardinality)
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

    def step(self, stamp_s: float, r: Sequence[float], *, stale: Sequence[bool],
             invalid: Sequence[bool], monitors: Mapping[str, str] = _NO_MON,
             bounds: Sequence[float] | None = None) -> DetectorOutput:
        thr = self.thresholds
        if bounds is not None:
            thr = [t + ADAPTIVE_FACTOR * b if b == b else t
                   for t, b in zip(thr, bounds, strict=True)]
        self.current_thresholds = thr
        states = self.persistence.step(r, thr, stale=stale, invalid=invalid)
        pact = self.persistence.active
        evidence = _NO_EVIDENCE
        valid = [not (a or b) for a, b in zip(stale, invalid, strict=True)] \
            if self.sequential is not None or self.estimator is not None else []
        if self.sequential is not None:
            bits = self.sequential.step(round(stamp_s * self.rate), r, valid)
            if any(bits) or any(pact):
                ev: dict[str, tuple[str, ...]] = {}
                for i, b in enumerate(bits):
                    tests = (("threshold",) if pact[i] else ()) + \
                        (("cusum",) if b & CUSUM else ()) + (("window",) if b & WINDOW else ())
                    if tests:
                        ev[self.ids[i]] = tests
                        if b and states[i] in ("OK", "PENDING"):
                            states[i] = "FAULT"
                evidence = ev
            active = [i for i in range(len(pact)) if pact[i] or bits[i]]
        else:
            active = [i for i, a in enumerate(pact) if a]
            if active:
                evidence = {self.ids[i]: ("threshold",) for i in active}
        fired = tuple(self.ids[i] for i in active)
        mon_ids = {f"monitor:{sig}:{v}": sig for sig, v in monitors.items()
                   if sig in self.signal_fault}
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
                    self.ep_monitors[m] = frozenset({self.signal_fault[mon_ids[m]]})
                self.last_change = stamp_s
                self._pending_change: tuple[str, ...] | None = tuple(
                    sorted(new, key=equation_sort_key)) + tuple(sorted(new_mon))
            else:
                self._pending_change = None
        else:
            self._pending_change = None
            if self.in_episode and all(s in ("OK", "STALE", "INVALID") for s in states):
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
                                episode_start=self.episode_start if self.in_episode else None)
        if not self.in_episode:
            return DetectorOutput(tuple(states), fired, (), {}, {}, evidence,
                                  monitors=MappingProxyType(dict(monitors)) if monitors
                                  else _NO_MON)
        quiet = [self.ids[i] for i, s in enumerate(states)
                 if s == "OK" and self.ids[i] not in self.episode]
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
                               exonerated=exon, max_cardinality=self.max_cardinality)
        if len(self._dcache) < 4096:
            self._dcache[key] = diags
        return diags


@dataclass
class Pipeline:
    """Everything ``FdiCore`` needs, built once from an :class:`FdiConfig`."""

    model: Model
    arrs: tuple[Arr, ...]
    residuals: tuple[Residual, ...]
    bank: ResidualBank
    thresholds: np.ndarray
    signature: dict[str, tuple[str, ...]]
    sensitivity: dict[tuple[str, str], str]
    faults: tuple[str, ...]
    config: FdiConfig
    threshold_file: Thresholds | None = None
    uses: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    sequential: tuple[SequentialParams | None, ...] = ()
    """Per residual: calibrated sequential-test parameters (``None``: threshold test only)."""
    monitor_settings: tuple[ChannelSettings, ...] = ()
    """Signal-level monitors (thresholds file ``monitors:``, limits-file overrides)."""
    plausibility: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    """Model signal -> plausibility range ``(lo, hi)`` (limits file; others ``+-1e9``)."""
    limits_file: Limits | None = None
    _response: dict[str, dict[str, tuple[str, float]]] | None = None
    sensor_residuals: Mapping[str, Sequence[Any]] = field(default_factory=dict)
    """Sensor hypothesis -> per residual its rewritten form (:func:`sensor_hypotheses`)."""

    def limits_of(self, stream: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(lo, hi)`` per value of a stream (plausibility ranges, in message order)."""
        names = STREAMS[stream]
        lo = tuple(self.plausibility.get(n, (-DEFAULT_ABS_LIMIT, DEFAULT_ABS_LIMIT))[0]
                   for n in names)
        hi = tuple(self.plausibility.get(n, (-DEFAULT_ABS_LIMIT, DEFAULT_ABS_LIMIT))[1]
                   for n in names)
        return lo, hi

    @property
    def residual_ids(self) -> tuple[str, ...]:
        return self.bank.ids

    @property
    def signals(self) -> tuple[str, ...]:
        return self.bank.signals

    @property
    def residual_signals(self) -> dict[str, tuple[str, ...]]:
        return {rid: tuple(s for j, s in enumerate(self.bank.signals) if self.uses[i, j])
                for i, rid in enumerate(self.bank.ids)}

    def make_isolator(self) -> Isolator:
        return Isolator(self.signature, self.faults, self.sensitivity)

    @property
    def signal_fault(self) -> dict[str, str]:
        """Measured signal -> the hypothesis a monitor alarm on it names: the unit's sensor
        hypothesis where there is one (``f_w1.sensor``), else the unit's fault (``f1``)."""
        out = {}
        for fault, sig in COMPONENTS.values():
            pseudo = fault + SENSOR_SUFFIX
            if pseudo in self.faults:
                out[sig] = pseudo
            elif fault in self.model.faults:
                out[sig] = fault
        return out

    def make_monitors(self) -> MonitorBank | None:
        """A fresh bank of the signal-level monitors (``None``: none configured/enabled)."""
        if not self.monitor_settings or not self.config.monitors:
            return None
        return MonitorBank(self.monitor_settings)

    def make_detector(self) -> Detector:
        c = self.config
        return Detector(self.residual_ids, self.thresholds, self.make_isolator(),
                        on=c.persistence_on, off=c.persistence_off, latch=c.latch,
                        settle_s=c.isolation_settle_s,
                        sequential=self.sequential if c.sequential_tests else None,
                        eval_rate_hz=c.eval_rate_hz, episode_reset_s=c.episode_reset_s,
                        faults=(*self.model.faults,
                                *(f for f in self.faults if f not in self.model.faults)),
                        signal_fault=self.signal_fault,
                        max_cardinality=c.max_diagnosis_cardinality,
                        estimator=self.make_estimator(),
                        late_confirm_s=c.late_confirm_s)

    def make_estimator(self) -> Estimator | None:
        """The fault-size estimator over this pipeline's residuals (``None`` when disabled)."""
        if not self.config.estimates:
            return None
        if self._response is None:
            params = dict(self.model.parameters)
            resp: dict[str, dict[str, tuple[str, float]]] = {}
            for i, (a, r) in enumerate(zip(self.arrs, self.residuals, strict=True)):
                for f in self.faults:
                    cls = self.sensitivity.get((a.id, f))
                    if cls not in ("direct", "derivative"):
                        continue
                    if f in self.sensor_residuals:
                        c = fault_coefficients(self.sensor_residuals[f][i], f, faults=(f,),
                                               parameters=params, cls=cls)
                    else:
                        c = fault_coefficients(r, f, faults=self.model.faults,
                                               parameters=params, cls=cls)
                    if c is not None:
                        resp.setdefault(a.id, {})[f] = (cls, c)
            self._response = resp
        mu = [p.mu if p is not None else 0.0 for p in self.sequential] or \
            [0.0] * len(self.arrs)
        return Estimator(self._response, self.residual_ids, mu=mu,
                         rate_hz=self.config.eval_rate_hz)

    def long_horizon(self) -> dict[str, bool]:
        """Residual id -> gets the long-horizon window test (``detection/sequential.py``)."""
        out = {}
        for a, r in zip(self.arrs, self.residuals, strict=True):
            sens = {f: c for (rid, f), c in self.sensitivity.items() if rid == a.id}
            ders = any(derivative_order(app)[0] in r.known for app in r.expr.atoms(der))
            out[a.id] = has_long_horizon_form(sens, ders)
        return out


SENSOR_SUFFIX = ".sensor"
"""Name suffix of a sensor-fault hypothesis: ``f_w1.sensor`` is the measurement of unit
``wheel1`` (its tachometer), beside the model's fault ``f_w1`` of that unit."""


@dataclass(frozen=True)
class _Shifted:
    """A residual rewritten with a sensor fault on one measured signal (``fault_expr`` only,
    what :func:`fault_sensitivity` and the estimator read)."""

    fault_expr: sp.Expr


def sensor_hypotheses(model: Model, arrs: Sequence[Arr], residuals: Sequence[Residual],
                      signature: Mapping[str, Sequence[str]]
                      ) -> dict[str, tuple[str, str, list[_Shifted | None]]]:
    """Sensor-fault hypotheses the model's own faults do not cover.

    A unit (``signals.COMPONENTS``: fault, measured signal) can fail in its measurement even
    where the model's fault of that unit is something else: the paper's ``f_w1`` is wheel 1's
    friction torque, entering only the wheel relation, while a tachometer bias or freeze
    corrupts every residual that reads ``varpi1`` (ARR1 *and* the Euler relation ARR4). Where
    the residuals reading the signal differ from the fault's signature column, a hypothesis
    ``<fault>.sensor`` is added: the measurement is ``true + delta``, so each residual reading
    it is rewritten with the signal replaced by ``signal - delta`` (derivatives alike) and its
    sensitivity to ``delta`` classified like any fault's. For sensor faults the model already
    has (gyros, UV axes: ``g1 = wx + f1``) the columns coincide and nothing is added.

    Returns:
        pseudo-fault -> (unit fault, signal, per residual the rewritten residual or ``None``).
    """
    out: dict[str, tuple[str, str, list[_Shifted | None]]] = {}
    for fault, signal in COMPONENTS.values():
        if signal not in model.measured:
            continue
        reading = [signal in r.known for r in residuals]
        column = [fault in signature.get(a.id, ()) for a in arrs]
        if not any(reading) or reading == column:
            continue
        pseudo = fault + SENSOR_SUFFIX
        delta = sp.Symbol(pseudo)
        shifted: list[_Shifted | None] = []
        for r, reads in zip(residuals, reading, strict=True):
            shifted.append(_Shifted(_shift(r.expr, signal, delta)) if reads else None)
        out[pseudo] = (fault, signal, shifted)
    return out


def _shift(expr: sp.Expr, signal: str, delta: sp.Symbol) -> sp.Expr:
    """``expr`` with the measured ``signal`` replaced by ``signal - delta`` (its derivatives
    ``der^k(signal)`` by ``der^k(signal) - der^k(delta)``)."""
    reps: dict[sp.Expr, sp.Expr] = {}
    for app in expr.atoms(der):
        name, k = derivative_order(app)
        if name == signal:
            d: sp.Expr = delta
            for _ in range(k):
                d = der(d)
            reps[app] = sp.Dummy(f"d{k}"), d
    hold = {app: dummy for app, (dummy, _d) in reps.items()}
    back = {dummy: app - d for app, (dummy, d) in reps.items()}
    e = expr.xreplace(hold).xreplace({sp.Symbol(signal): sp.Symbol(signal) - delta})
    return e.xreplace(back)


def build_pipeline(config: FdiConfig) -> Pipeline:
    """Load, generate, compile (see the module docstring).

    Raises:
        ConfigError: selection/thresholds problems, a signal no stream carries, or a
            threshold file calibrated at another rate.
    """
    model = load_model(config.model)
    if config.arrs is not None:
        arrs = tuple(config.arrs)
    else:
        from spacecraft_fdi.selection.file import load_selection

        arrs = load_selection(config.selection).arrs
    if not arrs:
        raise ConfigError("FdiCore: the ARR set is empty")
    thr_file = load_thresholds(config.thresholds) if config.thresholds is not None else None
    cutoff = config.filter_cutoff_hz or (thr_file.cutoff_hz if thr_file else DEFAULT_CUTOFF_HZ)
    leak = config.leak_time_s or (thr_file.leak_time_s if thr_file else DEFAULT_LEAK_S)
    if thr_file is not None:
        rate_off = abs(thr_file.eval_rate_hz - config.eval_rate_hz) > 1e-9 * config.eval_rate_hz
        if rate_off or abs(thr_file.cutoff_hz - cutoff) > 1e-12 \
                or abs(thr_file.leak_time_s - leak) > 1e-9:
            raise ConfigError(
                f"{thr_file.path}: thresholds were calibrated at eval_rate_hz="
                f"{thr_file.eval_rate_hz}, cutoff_hz={thr_file.cutoff_hz}, leak_time_s="
                f"{thr_file.leak_time_s}; the core runs at {config.eval_rate_hz}, {cutoff}, "
                f"{leak}: recalibrate (spacecraft-fdi calibrate)")
    residuals = generate_residuals(model, arrs)
    carried = {s for names in STREAMS.values() for s in names}
    for r in residuals:
        missing = [s for s in r.known if s not in carried]
        if missing:
            raise ConfigError(f"{model.source}: residual {r.id} reads {missing}, which no stream "
                              f"carries (streams: {dict(STREAMS)})")
    bank = compile_residuals(residuals, model.parameters, rate_hz=config.eval_rate_hz,
                             spec=FilterSpec(cutoff_hz=cutoff, leak_time_s=leak),
                             held_inputs=model.inputs)
    if thr_file is not None:
        thresholds = np.array([thr_file.lookup(a.equations, a.id) for a in arrs])
    else:
        thresholds = np.full(len(arrs), np.inf)
    signature: dict[str, tuple[str, ...]] = {}
    sensitivity: dict[tuple[str, str], str] = {}
    for a, r in zip(arrs, residuals, strict=True):
        # The signature is what the generated residual really responds to: for a non-minimal
        # equation set the cheapest residual may use a subset (and miss some of a.faults).
        fs = []
        for f in model.faults:
            cls = fault_sensitivity(r, f, faults=model.faults, parameters=model.parameters)
            if cls != "none":
                fs.append(f)
                sensitivity[(a.id, f)] = cls
        signature[a.id] = tuple(fs)
    sensor = sensor_hypotheses(model, arrs, residuals, signature)
    sensor_residuals = {p: shifted for p, (_f, _s, shifted) in sensor.items()}
    for pseudo, (_fault, _signal, shifted) in sensor.items():
        for a, fr in zip(arrs, shifted, strict=True):
            if fr is None:
                continue
            cls = fault_sensitivity(fr, pseudo, faults=(pseudo,), parameters=model.parameters)
            if cls != "none":
                signature[a.id] = signature[a.id] + (pseudo,)
                sensitivity[(a.id, pseudo)] = cls
    faults = tuple(f for f in (*model.faults, *sensor)
                   if any(f in fs for fs in signature.values()))
    limits = load_limits(config.limits) if config.limits is not None else None
    plaus = dict(limits.plausibility) if limits is not None else {}
    mon_settings: list[ChannelSettings] = []
    if thr_file is not None and thr_file.monitors:
        over = limits.monitors if limits is not None else {}
        for base in settings_from_dict(thr_file.monitors, source=str(thr_file.path)):
            kw = {f: getattr(base, f) for f in MONITOR_FIELDS}
            kw.update(over.get(base.signal, {}))
            if base.signal in plaus:
                kw["range"] = plaus[base.signal]
            try:
                mon_settings.append(ChannelSettings(base.signal, **kw))
            except (ConfigError, TypeError) as exc:
                where = limits.path if limits is not None else thr_file.path
                raise ConfigError(f"{where}: monitors.{base.signal}: {exc}") from None
    seq: tuple[SequentialParams | None, ...] = (None,) * len(arrs)
    settings = SequentialSettings(**thr_file.sequential) \
        if thr_file is not None and thr_file.sequential else None
    if settings is not None and settings.enabled:
        seq = tuple(params_from_entry(
            (e.sequential if (e := thr_file.entry(a.equations)) is not None else None),
            settings=settings, eval_rate_hz=config.eval_rate_hz) for a in arrs)
    return Pipeline(model=model, arrs=arrs, residuals=residuals, bank=bank,
                    thresholds=thresholds, signature=signature, sensitivity=sensitivity,
                    faults=faults, config=config, threshold_file=thr_file, uses=bank.uses,
                    sequential=seq, monitor_settings=tuple(mon_settings), plausibility=plaus,
                    limits_file=limits, sensor_residuals=sensor_residuals)
