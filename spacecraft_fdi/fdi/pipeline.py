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
from spacecraft_fdi.detection.extensions import (
    CHANNEL_CHECKS,
    DEFAULT_TESTS,
    RESIDUAL_TESTS,
    ChannelCheck,
    ResidualTest,
    ResidualTestContext,
    make_channel_check,
    make_residual_test,
)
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
from spacecraft_fdi.fdi.derivation import SENSOR_SUFFIX, derive_residuals
from spacecraft_fdi.fdi.estimation import Estimator
from spacecraft_fdi.interface import interface_path_for, load_interface
from spacecraft_fdi.model.loader import load_model
from spacecraft_fdi.model.model import Model
from spacecraft_fdi.residuals.cache import load_model_cached
from spacecraft_fdi.residuals.compile import FilterSpec, ResidualBank
from spacecraft_fdi.residuals.filters import filter_kind, integrator_kind
from spacecraft_fdi.residuals.generate import Residual, derivative_order
from spacecraft_fdi.residuals.sensitivity import fault_coefficients

if TYPE_CHECKING:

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
        from spacecraft_fdi.residuals.cover import cover
        from spacecraft_fdi.residuals.generate import beyond_filter_why, generate_residual, order_of

        cover(m, arrs)      # a command's budget: every ARR first, then the best forms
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
                order = order_of(r)
                if order > limit:  # beyond the state-variable filter
                    SKIPPED_MSOS.append(a.id)
                    SKIPPED_WHY[a.id] = beyond_filter_why(r, order, limit)
                    continue
                keep.append(a)
        return tuple(keep)
    from spacecraft_fdi.selection.file import load_selection

    return load_selection(spec).arrs


SLOW_STREAM_PERIODS = 1.5
"""A stream is STALE after this many of its nominal periods at the least (:attr:`Pipeline.
stale_ns`)."""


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
    coefficients: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Signal-dependent estimator coefficients (``Derived.coefficients``: residual id -> fault
    -> program block state over the bank's filter states)."""
    sensor_residuals: Mapping[str, Sequence[Any]] = field(default_factory=dict)
    """Sensor hypothesis -> per residual its rewritten form (:func:`sensor_hypotheses`)."""
    reach: Mapping[str, tuple[str, ...]] | None = None
    """Fault -> the signals its effect reaches (``Derived.reach``, from the residual cache;
    ``None``: computed from the model's equations when asked)."""
    tests: tuple[tuple[str, Mapping[str, Any]], ...] = tuple((n, {}) for n in DEFAULT_TESTS)
    """The residual tests to run, by registered name, with their options (the thresholds
    file's ``tests:``; names checked against the registry when the pipeline is built)."""
    channel_checks: Mapping[str, tuple[tuple[str, Mapping[str, Any]], ...]] = field(
        default_factory=dict)
    """Monitored signal -> its extra channel checks by registered name, with their options
    (the interface's ``monitor: {checks: ...}``; names checked when built)."""

    def limits_of(self, stream: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(lo, hi)`` per value of a stream (plausibility ranges, in message order)."""
        names = self.interface.streams_table[stream]
        lo = tuple(self.plausibility.get(n, (-DEFAULT_ABS_LIMIT, DEFAULT_ABS_LIMIT))[0]
                   for n in names)
        hi = tuple(self.plausibility.get(n, (-DEFAULT_ABS_LIMIT, DEFAULT_ABS_LIMIT))[1]
                   for n in names)
        return lo, hi

    @property
    def stale_ns(self) -> int:
        """The staleness bound the alignment uses (ns): ``max_staleness_s``, raised to
        :data:`SLOW_STREAM_PERIODS` periods of the slowest stream the residuals read whose
        interface declares a ``rate_hz`` (a 1 Hz thermistor beside 10 Hz streams is held
        between its samples, not STALE; issue 22). Equal to ``max_staleness_s`` when every
        such stream is faster than 1 / (max_staleness_s / 1.5)."""
        stale = self.config.max_staleness_s
        used = {self.interface.stream_of(n) for n in self.signals}
        rates = [s.rate_hz for s in self.interface.streams
                 if s.name in used and s.rate_hz is not None and s.rate_hz > 0]
        if rates:
            stale = max(stale, SLOW_STREAM_PERIODS / min(rates))
        return round(stale * 1e9)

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

    def make_channel_checks(self, signal: str) -> tuple[ChannelCheck, ...]:
        """Fresh instances of a monitored channel's extra checks (:attr:`channel_checks`)."""
        names = self.channel_checks.get(signal, ())
        if not names:
            return ()
        settings = next(m for m in self.monitor_settings if m.signal == signal)
        built = (make_channel_check(n, settings, o,
                                    where=f"{self.interface.source}: {signal}: checks")
                 for n, o in names)
        return tuple(c for c in built if c is not None)

    def make_monitors(self) -> MonitorBank | None:
        """A fresh bank of the signal-level monitors (``None``: none configured/enabled),
        with each channel's extra checks."""
        if not self.monitor_settings or not self.config.monitors:
            return None
        checks = {sig: cs for sig in self.channel_checks
                  if (cs := self.make_channel_checks(sig))}
        return MonitorBank(self.monitor_settings, checks=checks, engine=self.config.native)

    def make_tests(self) -> tuple[ResidualTest, ...]:
        """Fresh instances of the residual tests after the threshold test (:attr:`tests`)."""
        c = self.config
        selected = frozenset(n for n, _o in self.tests)
        tf = self.threshold_file
        ctx = ResidualTestContext(
            ids=self.residual_ids, equations=tuple(a.equations for a in self.arrs),
            thresholds=tuple(float(t) for t in self.thresholds),
            entries=tuple(tf.entry(a.equations) if tf is not None else None
                          for a in self.arrs),
            eval_rate_hz=c.eval_rate_hz,
            sequential=self.sequential if c.sequential_tests
            else (None,) * len(self.residual_ids),
            selected=selected, source=str(tf.path if tf is not None else "thresholds"),
            engine=c.native)
        built = (make_residual_test(n, ctx, o, where=f"{ctx.source}: tests")
                 for n, o in self.tests)
        return tuple(t for t in built if t is not None)

    def make_detector(self) -> Detector:
        c = self.config
        thr = self.thresholds if any(n == "threshold" for n, _o in self.tests) \
            else np.full(len(self.residual_ids), np.inf)
        return Detector(self.residual_ids, thr, self.make_isolator(),
                        on=c.persistence_on, off=c.persistence_off, latch=c.latch,
                        settle_s=c.isolation_settle_s, tests=self.make_tests(),
                        eval_rate_hz=c.eval_rate_hz, episode_reset_s=c.episode_reset_s,
                        faults=(*self.model.faults,
                                *(f for f in self.faults if f not in self.model.faults)),
                        signal_fault=self.signal_fault,
                        max_cardinality=c.max_diagnosis_cardinality,
                        estimator=self.make_estimator(),
                        late_confirm_s=c.late_confirm_s,
                        failure_rates=self.failure_rates, engine=c.native,
                        consequences=self.consequences)

    @property
    def consequences(self) -> dict[str, frozenset[str]]:
        """Fault -> the monitor hypotheses (:attr:`signal_fault` values) of the measured
        signals its effect reaches through the closed loop of the model's full structure
        (``detection/diagnosis.closed_loop_reach``): what a consequence-aware diagnosis may
        attribute to it. A sensor hypothesis (``f_w1.sensor``) has none: the model does not
        say that its reading feeds anything (the flight software may not use it)."""
        from spacecraft_fdi.detection.diagnosis import closed_loop_reach

        sf = self.signal_fault
        reach = self.reach if self.reach is not None else closed_loop_reach(self.model.equations)
        out: dict[str, frozenset[str]] = {}
        for f, sigs in reach.items():
            out[f] = frozenset(sf[s] for s in sigs if s in sf)
        return out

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
                    if cls not in ("direct", "derivative", "integral"):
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
                         rate_hz=self.config.eval_rate_hz,
                         leak_time_s=self.bank.spec.leak_time_s,
                         coefficients=self.coefficients)

    def long_horizon(self) -> dict[str, bool]:
        """Residual id -> gets the long-horizon window test (``detection/sequential.py``)."""
        from spacecraft_fdi.model.expr import der

        out = {}
        for a, r in zip(self.arrs, self.residuals, strict=True):
            sens = {f: c for (rid, f), c in self.sensitivity.items() if rid == a.id}
            ders = any(derivative_order(app)[0] in r.known for app in r.expr.atoms(der))
            out[a.id] = has_long_horizon_form(sens, ders)
        return out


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
    # the extension points named in the files, resolved now (docs/ARCHITECTURE.md,
    # "Extension points"): an unknown name is refused here, naming the file
    src = str(thr_file.path if thr_file is not None else "")
    kind = thr_file.filter_kind if thr_file is not None else FilterSpec.kind
    integ = thr_file.integrator if thr_file is not None else FilterSpec.integrator
    filter_kind(kind, where=f"{src}: filter.kind")
    integrator_kind(integ, where=f"{src}: filter.integrator")
    tests = thr_file.tests if thr_file is not None and thr_file.tests is not None \
        else tuple((n, {}) for n in DEFAULT_TESTS)
    for i, (name, _opts) in enumerate(tests):
        RESIDUAL_TESTS.lookup(name, where=f"{src}: tests[{i}]")
    for sig, checks in iface.channel_checks.items():
        for i, (name, _opts) in enumerate(checks):
            CHANNEL_CHECKS.lookup(name, where=f"{iface.source}: {sig}: monitor.checks[{i}]")
    # -- everything derived with sympy (residuals, bank, sensitivities, sensor hypotheses,
    # estimator responses), from the on-disk cache when it holds it: residuals/cache.py --
    d = derive_residuals(model, arrs, rate_hz=config.eval_rate_hz,
                         spec=FilterSpec(cutoff_hz=cutoff, leak_time_s=leak, kind=kind,
                                         integrator=integ),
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
    unmonitored = sorted(set(iface.channel_checks) - {m.signal for m in mon_settings})
    if unmonitored and mon_settings:
        # a check that would never run is refused, not dropped (it runs beside a channel's
        # calibrated monitor)
        raise ConfigError(f"{iface.source}: channel checks on {', '.join(unmonitored)}, which "
                          f"{thr_file.path if thr_file else 'the thresholds file'} does not "
                          f"monitor (monitored: {', '.join(m.signal for m in mon_settings)})")
    seq: tuple[SequentialParams | None, ...] = (None,) * len(arrs)
    settings = SequentialSettings(**thr_file.sequential) \
        if thr_file is not None and thr_file.sequential else None
    if settings is not None and settings.enabled and thr_file is not None:
        seq = tuple(params_from_entry(
            (e.sequential if (e := thr_file.entry(a.equations)) is not None else None),
            settings=settings, eval_rate_hz=config.eval_rate_hz) for a in arrs)
    return Pipeline(model=model, arrs=arrs, residuals=residuals, bank=bank, reach=d.reach,
                    thresholds=thresholds, signature=signature, sensitivity=sensitivity,
                    faults=faults, config=config, interface=iface, threshold_file=thr_file,
                    uses=bank.uses,
                    sequential=seq, monitor_settings=tuple(mon_settings), plausibility=plaus,
                    limits_file=limits, sensor_residuals=sensor_residuals,
                    _response=d.response, coefficients=d.coefficients, tests=tests,
                    channel_checks={sig: c for sig, c in iface.channel_checks.items()
                                    if any(m.signal == sig for m in mon_settings)})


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
