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
from typing import TYPE_CHECKING

import numpy as np

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.detection.isolation import Isolator, fault_sensitivity
from spacecraft_fdi.detection.persistence import Persistence
from spacecraft_fdi.detection.thresholds import Thresholds, load_thresholds
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.model.loader import load_model
from spacecraft_fdi.model.model import Model
from spacecraft_fdi.residuals.compile import FilterSpec, ResidualBank, compile_residuals
from spacecraft_fdi.residuals.generate import Residual, generate_residuals
from spacecraft_fdi.signals import STREAMS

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
    """One tick of detection: states, fired ids, isolation."""

    states: tuple[str, ...]
    fired: tuple[str, ...]
    candidates: tuple[tuple[str, ...], ...]
    support: Mapping[str, tuple[str, ...]]
    exonerated: Mapping[str, tuple[str, ...]]


class Detector:
    """Persistence + episode bookkeeping + isolation (``docs/detection.md``)."""

    def __init__(self, ids: Sequence[str], thresholds: Sequence[float], isolator: Isolator, *,
                 on: int, off: int, latch: bool, settle_s: float) -> None:
        self.ids = tuple(ids)
        self.thresholds = [float(t) for t in thresholds]
        self.persistence = Persistence(len(ids), on=on, off=off, latch=latch)
        self.isolator = isolator
        self.settle_s = float(settle_s)
        self.episode: set[str] = set()
        self.in_episode = False
        self.last_change = 0.0
        self.last_candidates: tuple[tuple[str, ...], ...] = ()

    def step(self, stamp_s: float, r: Sequence[float], *, stale: Sequence[bool],
             invalid: Sequence[bool]) -> DetectorOutput:
        states = self.persistence.step(r, self.thresholds, stale=stale, invalid=invalid)
        active = [i for i, a in enumerate(self.persistence.active) if a]
        fired = tuple(self.ids[i] for i in active)
        if fired:
            if not self.in_episode:
                self.in_episode = True
                self.episode = set()
                self.last_change = stamp_s
            new = set(fired) - self.episode
            if new:
                self.episode |= new
                self.last_change = stamp_s
        elif self.in_episode and all(s in ("OK", "STALE", "INVALID") for s in states):
            self.in_episode = False
            self.episode = set()
        if not self.in_episode:
            return DetectorOutput(tuple(states), fired, (), {}, {})
        quiet = [self.ids[i] for i, s in enumerate(states)
                 if s == "OK" and self.ids[i] not in self.episode]
        settled = stamp_s - self.last_change >= self.settle_s
        cands, support, exon = self.isolator.candidates(fired=self.episode, quiet=quiet,
                                                        settled=settled)
        self.last_candidates = cands
        return DetectorOutput(tuple(states), fired, cands, support, exon)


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

    def make_detector(self) -> Detector:
        c = self.config
        return Detector(self.residual_ids, self.thresholds, self.make_isolator(),
                        on=c.persistence_on, off=c.persistence_off, latch=c.latch,
                        settle_s=c.isolation_settle_s)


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
    faults = tuple(f for f in model.faults if any(f in fs for fs in signature.values()))
    return Pipeline(model=model, arrs=arrs, residuals=residuals, bank=bank,
                    thresholds=thresholds, signature=signature, sensitivity=sensitivity,
                    faults=faults, config=config, threshold_file=thr_file, uses=bank.uses)
