# SPDX-License-Identifier: Apache-2.0
"""Build what ``FdiCore`` runs: ARR set -> residuals -> compiled bank, thresholds, detector.

Example:
    >>> from spacecraft_fdi.contract import FdiConfig
    >>> pipe = build_pipeline(FdiConfig.default(arrs=resolve_arrs("paper"), thresholds=None))
    >>> pipe.residual_ids
    ('ARR1', 'ARR2', 'ARR3', 'ARR4', 'ARR5', 'ARR6', 'ARR7', 'ARR8')
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.contract import Interface
from spacecraft_fdi.detection.detector import Detector
from spacecraft_fdi.detection.isolation import Isolator
from spacecraft_fdi.detection.limits import DEFAULT_ABS_LIMIT, Limits, load_limits
from spacecraft_fdi.detection.monitors import ChannelSettings, MonitorBank, settings_from_dict
from spacecraft_fdi.detection.sequential import (
    SequentialParams,
    SequentialSettings,
    has_long_horizon_form,
    params_from_entry,
)
from spacecraft_fdi.detection.thresholds import Thresholds, load_thresholds
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.fdi.estimation import Estimator, fault_coefficients
from spacecraft_fdi.interface import interface_path_for, load_interface
from spacecraft_fdi.model.loader import load_model
from spacecraft_fdi.model.model import Model
from spacecraft_fdi.residuals.cache import derive_residuals, load_model_cached
from spacecraft_fdi.residuals.compile import FilterSpec, ResidualBank
from spacecraft_fdi.residuals.generate import Residual, derivative_order

if TYPE_CHECKING:
    import sympy as sp  # imported where residuals are derived: not on a residual-cache hit

    from spacecraft_fdi.contract import FdiConfig

ARR_MODES: tuple[str, ...] = ("paper", "complete", "structural")
"""Named ARR sets of ``replay --arrs``: every ARR of that analysis mode, unselected."""

SKIPPED_MSOS: list[str] = []
"""Ids of the structural MSOs the last ``resolve_arrs("structural")`` left out."""
SKIPPED_WHY: dict[str, str] = {}
"""Why each of :data:`SKIPPED_MSOS` was left out (no residual, time budget, derivative order)."""

DEFAULT_CUTOFF_HZ: float = FilterSpec.cutoff_hz
"""SVF cutoff without a thresholds file or ``FdiConfig.filter_cutoff_hz`` (Hz): FilterSpec's."""
DEFAULT_LEAK_S: float = FilterSpec.leak_time_s
"""Leaky-integrator time constant without either (s): FilterSpec's."""

MONITOR_PRECEDENCE: tuple[str, ...] = ("defaults", "thresholds file", "interface", "limits file")
"""Where a monitored channel's settings come from, lowest precedence first
(:func:`resolve_monitor_settings`)."""


def resolve_monitor_settings(calibrated: Sequence[ChannelSettings], *, interface: Interface,
                             limits: Limits | None = None) -> tuple[ChannelSettings, ...]:
    """The monitor settings of each calibrated channel, one source over the other
    (:data:`MONITOR_PRECEDENCE`), field by field:

    1. **defaults**: :class:`~spacecraft_fdi.detection.monitors.ChannelSettings`' own;
    2. **thresholds file**: its calibrated ``monitors.channels.<signal>`` entry (``calibrated``,
       from :func:`~spacecraft_fdi.detection.monitors.settings_from_dict`: the defaults filled
       in); only these channels are monitored;
    3. **interface**: the channel's ``monitor:`` overrides, then its ``range``;
    4. **limits file**: ``monitors.<signal>``, then ``plausibility.<signal>`` as the range.

    Raises:
        ConfigError: a merged value the settings refuse, naming the highest source that set
            a field of that channel (``limits.yaml: monitors.g1: ...``).

    Example:
        >>> from spacecraft_fdi.detection.limits import Limits
        >>> from spacecraft_fdi.detection.monitors import ChannelSettings
        >>> from spacecraft_fdi.interface import load_interface
        >>> cal = [ChannelSettings("g1", lsb=1e-6)]
        >>> site = Limits(plausibility={"g1": (-1.0, 1.0)}, monitors={"g1": {"lsb": 2e-6}})
        >>> (s,) = resolve_monitor_settings(cal, interface=load_interface(), limits=site)
        >>> s.lsb, s.range
        (2e-06, (-1.0, 1.0))
    """
    from dataclasses import fields as dc_fields

    names = tuple(f.name for f in dc_fields(ChannelSettings) if f.init and f.name != "signal")
    out = []
    for base in calibrated:
        sig = base.signal
        layers: list[tuple[str, dict[str, Any]]] = []
        own = dict(interface.monitor_overrides.get(sig, {}))
        if sig in interface.plausibility:
            own["range"] = interface.plausibility[sig]
        layers.append((interface.source, own))
        if limits is not None:
            site = dict(limits.monitors.get(sig, {}))
            if sig in limits.plausibility:
                site["range"] = limits.plausibility[sig]
            layers.append((str(limits.path or "limits file"), site))
        kw = {name: getattr(base, name) for name in names}
        where = "thresholds file"
        for source, values in layers:
            kw.update(values)
            if values:
                where = source
        try:
            out.append(ChannelSettings(sig, **kw))
        except (ConfigError, TypeError) as exc:
            raise ConfigError(f"{where}: monitors.{sig}: {exc}") from None
    return tuple(out)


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
        # are left out (listed in SKIPPED_MSOS). Integrated states (a lag tau*der(x) = u - x
        # computing x: generate.py, how = "state") are generated and count as covered.
        from spacecraft_fdi import budget
        from spacecraft_fdi.errors import ResidualError
        from spacecraft_fdi.residuals.generate import generate_residual, max_derivative_order

        keep = []
        SKIPPED_MSOS.clear()
        SKIPPED_WHY.clear()
        limit = FilterSpec().order - 1
        with budget.task("deriving residuals", len(arrs)) as step:
            for k, a in enumerate(arrs):
                step(k, a.id)
                try:
                    r = generate_residual(m, a)
                except ResidualError as exc:
                    SKIPPED_MSOS.append(a.id)
                    SKIPPED_WHY[a.id] = str(exc)
                    continue
                order = max(max_derivative_order(e)
                            for e in (r.expr, *(g for _n, g in r.states)))
                if order > limit:  # beyond the state-variable filter
                    SKIPPED_MSOS.append(a.id)
                    SKIPPED_WHY[a.id] = (f"needs a derivative of order {order}, beyond the "
                                         f"state-variable filter (order <= {limit})")
                    continue
                keep.append(a)
        return tuple(keep)
    from spacecraft_fdi.selection.file import load_selection

    return load_selection(spec).arrs


@dataclass
class Pipeline:
    """Everything ``FdiCore`` needs, built once from an :class:`FdiConfig`."""

    model: Model
    arrs: tuple[Arr, ...]
    residuals: Sequence[Residual]
    """Generated residuals (lazy on a residual-cache hit: derived, with sympy, on first use)."""
    bank: ResidualBank
    thresholds: np.ndarray
    signature: dict[str, tuple[str, ...]]
    sensitivity: dict[tuple[str, str], str]
    faults: tuple[str, ...]
    config: FdiConfig
    interface: Interface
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
        names = self.interface.streams_table[stream]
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
        for fault, sig in self.interface.component_table.values():
            if not sig:     # a process fault: no channel of its own to alarm on
                continue
            pseudo = fault + SENSOR_SUFFIX
            if pseudo in self.faults:
                out[sig] = pseudo
            elif fault in self.model.faults:
                out[sig] = fault
        return out

    @property
    def failure_rates(self) -> dict[str, float]:
        """Fault -> prior failure rate (1/h) from the interface's components (``failure_rate``);
        a unit's sensor hypothesis (``f_w1.sensor``) has its unit's rate. Faults whose
        component gives none are absent: the diagnosis uses the documented default."""
        out = {}
        for comp in self.interface.components:
            if comp.failure_rate_per_h is None:
                continue
            for f in (comp.fault, comp.fault + SENSOR_SUFFIX):
                if f in self.faults or f in self.model.faults:
                    out[f] = comp.failure_rate_per_h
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
                        late_confirm_s=c.late_confirm_s,
                        failure_rates=self.failure_rates)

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
        from spacecraft_fdi.model.expr import der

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
                      signature: Mapping[str, Sequence[str]],
                      units: Sequence[tuple[str, str]]
                      ) -> dict[str, tuple[str, str, list[_Shifted | None]]]:
    """Sensor-fault hypotheses the model's own faults do not cover.

    A unit (``units``: the interface's components as (fault, measured signal)) can fail in its
    measurement even where the model's fault of that unit is something else: the paper's
    ``f_w1`` is wheel 1's friction torque, entering only the wheel relation, while a
    tachometer bias or freeze corrupts every residual that reads ``varpi1`` (ARR1 *and* the
    Euler relation ARR4). Where the residuals reading the signal differ from the fault's
    signature column, a hypothesis
    ``<fault>.sensor`` is added: the measurement is ``true + delta``, so each residual reading
    it is rewritten with the signal replaced by ``signal - delta`` (derivatives alike) and its
    sensitivity to ``delta`` classified like any fault's. For sensor faults the model already
    has (gyros, UV axes: ``g1 = wx + f1``) the columns coincide and nothing is added.

    Returns:
        pseudo-fault -> (unit fault, signal, per residual the rewritten residual or ``None``).
    """
    import sympy as sp

    out: dict[str, tuple[str, str, list[_Shifted | None]]] = {}
    # a signal whose own sensor fault some unit already has (its column is exactly the
    # residuals reading the signal) gets no invented duplicate from another unit naming it
    covered = {signal for fault, signal in units if signal in model.measured
               and [signal in r.known for r in residuals]
               == [fault in signature.get(a.id, ()) for a in arrs]}
    for fault, signal in units:
        if signal not in model.measured or signal in covered:
            continue
        reading = [signal in r.known for r in residuals]
        column = [fault in signature.get(a.id, ()) for a in arrs]
        if not any(reading) or reading == column:
            continue
        pseudo = fault + SENSOR_SUFFIX
        delta = sp.Symbol(pseudo)
        shifted: list[_Shifted | None] = []
        for r, reads in zip(residuals, reading, strict=True):
            shifted.append(_Shifted(_shift_through(r, signal, delta)) if reads else None)
        out[pseudo] = (fault, signal, shifted)
    return out


def _shift_through(r: Residual, signal: str, delta: sp.Symbol) -> sp.Expr:
    """:func:`_shift` of the residual, and where ``signal`` is read by an integrated state's
    rate or an algebraic loop (not in ``expr`` itself) that state or loop unknown ``S`` stands
    as ``S*(1 + delta)``: sensitive, ``modulated``, never exonerating (a conservative
    account; ``docs/residuals.md``, algebraic loops)."""
    import sympy as sp

    e = _shift(r.expr, signal, delta)
    reps: dict[sp.Expr, sp.Expr] = {}
    defs = [(n, g) for n, g in getattr(r, "states", ())] + [
        (n, f) for names, fs in getattr(r, "loops", ()) for n in names for f in fs]
    for name, body in defs:
        if signal in {str(v) for v in body.free_symbols}:
            reps[sp.Symbol(name)] = sp.Symbol(name) * (1 + delta)
    return e.xreplace(reps) if reps else e


def _shift(expr: sp.Expr, signal: str, delta: sp.Symbol) -> sp.Expr:
    """``expr`` with the measured ``signal`` replaced by ``signal - delta`` (its derivatives
    ``der^k(signal)`` by ``der^k(signal) - der^k(delta)``)."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der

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
    model = load_model_cached(config.model)  # residuals/cache.py: no sympy on a cache hit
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
    iface = load_pipeline_interface(config, model)
    # -- everything derived with sympy (residuals, bank, sensitivities, sensor hypotheses,
    # estimator responses), from the on-disk cache when it holds it: residuals/cache.py --
    d = derive_residuals(model, arrs, rate_hz=config.eval_rate_hz,
                         spec=FilterSpec(cutoff_hz=cutoff, leak_time_s=leak),
                         carried=[s for names in iface.streams_table.values() for s in names],
                         units=tuple(iface.component_table.values()),
                         streams_source=str(iface.source))
    residuals, bank, signature, sensitivity = d.residuals, d.bank, d.signature, d.sensitivity
    faults, sensor_residuals = d.faults, d.sensor_residuals
    # -- end of the residual derivation -------------------------------------------------------
    if thr_file is not None:
        thresholds = np.array([thr_file.lookup(a.equations, a.id) for a in arrs])
    else:
        thresholds = np.full(len(arrs), np.inf)
    limits = load_limits(config.limits) if config.limits is not None else None
    # the interface's channel ranges, a limits file overriding them
    plaus = {**iface.plausibility, **(limits.plausibility if limits is not None else {})}
    mon_settings: tuple[ChannelSettings, ...] = ()
    if thr_file is not None and thr_file.monitors:
        mon_settings = resolve_monitor_settings(
            settings_from_dict(thr_file.monitors, source=str(thr_file.path)),
            interface=iface, limits=limits)
    seq: tuple[SequentialParams | None, ...] = (None,) * len(arrs)
    settings = SequentialSettings(**thr_file.sequential) \
        if thr_file is not None and thr_file.sequential else None
    if settings is not None and settings.enabled and thr_file is not None:
        seq = tuple(params_from_entry(
            (e.sequential if (e := thr_file.entry(a.equations)) is not None else None),
            settings=settings, eval_rate_hz=config.eval_rate_hz) for a in arrs)
    return Pipeline(model=model, arrs=arrs, residuals=residuals, bank=bank,
                    thresholds=thresholds, signature=signature, sensitivity=sensitivity,
                    faults=faults, config=config, interface=iface, threshold_file=thr_file,
                    uses=bank.uses,
                    sequential=seq, monitor_settings=tuple(mon_settings), plausibility=plaus,
                    limits_file=limits, sensor_residuals=sensor_residuals,
                    _response=d.response)


def interface_file(config: FdiConfig) -> Path:
    """The interface file of ``config``: ``config.interface``, else the one beside the model.

    Raises:
        ConfigError: none given and none beside the model.
    """
    if config.interface is not None:
        return Path(config.interface)
    path = interface_path_for(config.model)
    if not path.is_file():
        raise ConfigError(f"{config.model}: no interface file beside the model ({path}); "
                          f"give one (FdiConfig.interface, --interface, parameter "
                          f"'interface'; format docs/interface-format.md)")
    return path


def load_pipeline_interface(config: FdiConfig, model: Model | None = None) -> Interface:
    """The interface of ``config`` (:func:`interface_file`), checked against ``model`` when
    given.

    Raises:
        ConfigError: no interface file beside a model and none given.
        InterfaceError: a bad interface file, or one that does not fit the model.
    """
    return load_interface(interface_file(config), model=model)
