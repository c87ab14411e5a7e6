# SPDX-License-Identifier: Apache-2.0
"""The contract between the ROS-free core and every adapter (nodes, bags, CLI, report).

One module, read by all of them, so that no adapter guesses the core's types:

* the states as ``enum.Enum`` -- :class:`ResidualState`, :class:`StreamState`,
  :class:`ComponentState`. They are ``str``-valued (``ResidualState.FAULT == "FAULT"``), so
  they travel in JSON, ``DiagnosticStatus`` values and MCAP logs as the plain words they
  always were, and old logs compare equal;
* the online interface of a model (:class:`Interface`: its :class:`Stream` table and its
  :class:`Component` list), loaded from ``config/interfaces/NAME.yaml`` by
  :func:`spacecraft_fdi.interface.load_interface` (format: ``docs/interface-format.md``);
* :class:`FdiConfig` (what the core evaluates and how) and :class:`FdiOutput` (what comes out
  of each evaluation tick).

Example:
    >>> ResidualState("FAULT") is ResidualState.FAULT
    True
    >>> f"{ComponentState.SUSPECT}"
    'SUSPECT'
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from enum import Enum
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, cast

from spacecraft_fdi.errors import ConfigError, UnknownNameError

if TYPE_CHECKING:
    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.detection.diagnosis import Diagnosis, EpisodeChange
    from spacecraft_fdi.fdi.accommodation import Reconstruction
    from spacecraft_fdi.interface.fieldpath import FieldPath



class _Word(str, Enum):
    """A str-valued enum that formats as its value on every Python version."""

    def __str__(self) -> str:
        return str(self.value)

    def __format__(self, spec: str) -> str:
        return format(str(self.value), spec)


class ResidualState(_Word):
    """State of one residual at a tick.

    OK: in bounds; PENDING: exceeding, fewer than ``persistence_on`` ticks in a row; FAULT:
    ``persistence_on`` exceedances in a row, cleared by ``persistence_off`` in-bounds ticks
    (never when latched); STALE: an input stream is stale; INVALID: a non-finite input, a
    dropped sample that cannot be bridged, or filter warm-up (at start and after an outage).
    """

    OK = "OK"
    PENDING = "PENDING"
    FAULT = "FAULT"
    STALE = "STALE"
    INVALID = "INVALID"


class StreamState(_Word):
    """State of one input stream at a tick: OK, STALE (no recent sample) or INVALID."""

    OK = "OK"
    STALE = "STALE"
    INVALID = "INVALID"


class ComponentState(_Word):
    """State of one component: FAULT when its fault is the only isolated candidate, SUSPECT
    when it is in a candidate group with others, STALE/INVALID when its stream is, else OK."""

    OK = "OK"
    SUSPECT = "SUSPECT"
    FAULT = "FAULT"
    STALE = "STALE"
    INVALID = "INVALID"


class StampSource(_Word):
    """Where a stream sample's time comes from: the message ``header.stamp`` or, for
    header-less types (``std_msgs/Float64MultiArray``), the receipt time (the node clock
    live, the bag's log time in replay)."""

    HEADER = "header"
    RECEIPT = "receipt"


@dataclass(frozen=True)
class Channel:
    """One model signal carried by a stream.

    Attributes:
        signal: Model signal name (measured or input).
        path: Field of the message that carries it (``interface/fieldpath.py``).
        unit: Unit text (``rad/s``, ``N*m``), for people and the report.
        range: Plausibility range ``(lo, hi)`` in the unit (``None``: ``|v| <= 1e9``).
        monitor: Signal-level monitor overrides (``rail``, ``lsb``...; docs/detection.md).
        checks: Extra channel checks by registered name, with their options (the
            interface's ``monitor: {checks: [...]}``; ``detection/extensions.py``).
    """

    signal: str
    path: FieldPath
    unit: str = ""
    range: tuple[float, float] | None = None
    monitor: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}), hash=False)
    checks: tuple[tuple[str, Mapping[str, Any]], ...] = field(default=(), hash=False)


@dataclass(frozen=True)
class Stream:
    """One input topic: its message type and the model signals it carries, in order.

    Attributes:
        name: Stream name (parameter and diagnostics names: ``topics.NAME``).
        topic: Default topic (remappable).
        msgtype: ROS message type (``sensor_msgs/msg/Imu``).
        channels: The signals it carries, in the order of the core's sample values.
        rate_hz: Nominal rate (``None``: not declared).
        frame_id: ``header.frame_id`` written by simulators ('' for header-less types).
        stamp: Where sample stamps come from (:class:`StampSource`).
        constants: Field path -> value written in every message built from samples (an Imu
            says it has no orientation with ``orientation_covariance[0]: -1``).
    """

    name: str
    topic: str
    msgtype: str
    channels: tuple[Channel, ...]
    rate_hz: float | None = None
    frame_id: str = ""
    stamp: StampSource = StampSource.HEADER
    constants: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}),
                                           hash=False)

    @cached_property
    def signals(self) -> tuple[str, ...]:
        """Model signals carried, in sample order."""
        return tuple(c.signal for c in self.channels)


DEFAULT_FAILURE_RATE_PER_H = 1.0e-5
"""Failure rate of a component whose interface entry gives none (1/h; about 8 % per year of
flight, the order of a spacecraft gyro, wheel or sun sensor)."""

MAX_FAILURE_RATE_PER_H = 0.01
"""Largest accepted failure rate (1/h: one failure per 100 h, beyond any flight unit; keeps the
prior odds of an 8-fault diagnosis finite)."""


@dataclass(frozen=True)
class Component:
    """A unit that can fail.

    Attributes:
        name: Component name (diagnostics ``components/NAME``, scenario target).
        fault: The model fault of the unit.
        signal: The measured signal it produces (or the input it acts on); ``""`` for a
            process fault no measurement of its own reports (the interface gives none).
        hardware_id: ``DiagnosticStatus.hardware_id``.
        fault_types: Fault shapes that apply (``bias``, ``drift``, ``frozen``...).
        failure_rate_per_h: Prior failure rate (1/h) that ranks diagnoses of equal evidence
            (``detection/diagnosis.py``); ``None``: the documented default.
    """

    name: str
    fault: str
    signal: str
    hardware_id: str = ""
    fault_types: tuple[str, ...] = ()
    failure_rate_per_h: float | None = None


@dataclass(frozen=True)
class Interface:
    """The online interface of a model: streams and components (docs/interface-format.md).

    Example:
        >>> from spacecraft_fdi.interface import load_interface
        >>> iface = load_interface()
        >>> iface.stream_of("g2"), iface.streams_table["wheels"]
        ('gyro', ('varpi1', 'varpi2', 'varpi3'))
    """

    name: str
    model: str
    streams: tuple[Stream, ...]
    components: tuple[Component, ...]
    path: Path | None = None
    description: str = ""

    @property
    def source(self) -> str:
        """The file name for messages."""
        return str(self.path) if self.path is not None else f"<interface {self.name}>"

    @cached_property
    def stream_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.streams)

    @cached_property
    def streams_table(self) -> Mapping[str, tuple[str, ...]]:
        """Stream name -> model signals carried, in sample order."""
        return MappingProxyType({s.name: s.signals for s in self.streams})

    @cached_property
    def topics(self) -> Mapping[str, str]:
        """Stream name -> default topic."""
        return MappingProxyType({s.name: s.topic for s in self.streams})

    @cached_property
    def component_table(self) -> Mapping[str, tuple[str, str]]:
        """Component -> (model fault, measured signal)."""
        return MappingProxyType({c.name: (c.fault, c.signal) for c in self.components})

    @cached_property
    def fault_component(self) -> Mapping[str, str]:
        """Model fault -> component."""
        return MappingProxyType({c.fault: c.name for c in self.components})

    @cached_property
    def plausibility(self) -> Mapping[str, tuple[float, float]]:
        """Signal -> plausibility range, for the channels that declare one."""
        return MappingProxyType({c.signal: c.range for s in self.streams for c in s.channels
                                 if c.range is not None})

    @cached_property
    def monitor_overrides(self) -> Mapping[str, Mapping[str, Any]]:
        """Signal -> monitor setting overrides, for the channels that declare some."""
        return MappingProxyType({c.signal: c.monitor for s in self.streams for c in s.channels
                                 if c.monitor})

    @cached_property
    def channel_checks(self) -> Mapping[str, tuple[tuple[str, Mapping[str, Any]], ...]]:
        """Signal -> its extra channel checks ``(name, options)``, for the channels that
        name some (``detection/extensions.py``)."""
        return MappingProxyType({c.signal: c.checks for s in self.streams for c in s.channels
                                 if c.checks})

    def stream(self, name: str) -> Stream:
        """The stream called ``name``.

        Raises:
            KeyError: no such stream (the message lists them).
        """
        for s in self.streams:
            if s.name == name:
                return s
        raise UnknownNameError(f"{self.source}: no stream '{name}' (streams: "
                       f"{', '.join(self.stream_names)})")

    def stream_of(self, signal: str) -> str:
        """The stream that carries ``signal``.

        Raises:
            KeyError: no stream carries it.
        """
        try:
            return self._signal_stream[signal]
        except KeyError:
            raise UnknownNameError(f"{self.source}: no stream carries signal "
                                   f"'{signal}'") from None

    @cached_property
    def _signal_stream(self) -> Mapping[str, str]:
        return MappingProxyType({sig: s.name for s in self.streams for sig in s.signals})

    def locate(self, signal: str) -> tuple[str, int]:
        """``(stream, index in its samples)`` of ``signal`` (KeyError as :meth:`stream_of`)."""
        name = self.stream_of(signal)
        return name, self.stream(name).signals.index(signal)

    def component(self, name: str) -> Component:
        """The component called ``name`` (KeyError naming the known ones)."""
        for c in self.components:
            if c.name == name:
                return c
        raise UnknownNameError(f"{self.source}: no component '{name}' (components: "
                       f"{', '.join(c.name for c in self.components)})")


# -- Settings: one declaration each -----------------------------------------------------------
# A core setting (a scalar FdiConfig field) is declared once, here, with ``setting(default,
# doc=..., unit=..., range=...)``: its default, range, unit and one-line doc live in the field's
# metadata (:class:`Setting`). Everything else reads them: FdiConfig's own check
# (``__post_init__``), fdi_node's parameter table (``ros/params.py``), the command-line options
# (``cli/_options.py``), config/fdi.yaml and the docs/ros.md table (checked by
# test/project/test_settings.py). A new setting is one more ``setting(...)`` field; nothing
# else repeats its numbers (docs/ARCHITECTURE.md, "Settings").

def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


@dataclass(frozen=True)
class GlitchSettings:
    """Settings of the robust front end (``FdiConfig.glitch``; module docstring).

    Attributes:
        enabled: Run the gate (``False``: every sample passes, nothing is counted).
        k: Tolerance in robust noise sigmas (dimensionless; default 10: a rejection of a
            nominal sample is a >10 sigma event of the median test).
        half_window: h, samples on each side of the median test (default 2: glitches of one
            or two samples are rejected, a deviation lasting h + 1 = 3 samples is accepted;
            also the withholding of a suspicious sample, samples).
        scale_window: Samples whose second differences give the scale (default 300 = 30 s at
            10 Hz).
        scale_first: Samples before the first scale (default 20 = 2 s at 10 Hz).
        scale_every: Samples between scale updates after the first (default 50).
        alarm_count: Rejections within ``alarm_window`` that give ``NOISE_HIGH`` (default 3).
        alarm_window: Samples of a channel over which rejections are counted for the alarm
            (default 300 = 30 s at 10 Hz).
    """

    enabled: bool = True
    k: float = 10.0
    half_window: int = 2
    scale_window: int = 300
    scale_first: int = 20
    scale_every: int = 50
    alarm_count: int = 3
    alarm_window: int = 300

    def __post_init__(self) -> None:
        def bad(name: str, what: str) -> ConfigError:
            return ConfigError(f"glitch gate: {name} must be {what}, got "
                               f"{getattr(self, name)!r}")

        if not isinstance(self.enabled, bool):
            raise bad("enabled", "true or false")
        if isinstance(self.k, bool) or not isinstance(self.k, (int, float)) or \
                not (math.isfinite(self.k) and self.k >= 1.0):
            raise bad("k", "a finite number >= 1 (noise sigmas)")
        for name, low, high in (("half_window", 1, 16), ("scale_window", 10, 100_000),
                                ("scale_first", 5, 100_000), ("scale_every", 1, 100_000),
                                ("alarm_count", 1, 100_000), ("alarm_window", 1, 1_000_000)):
            v = getattr(self, name)
            if not (_is_int(v) and low <= v <= high):
                raise bad(name, f"an integer in {low}..{high} (samples)")
        if self.alarm_count > self.alarm_window:
            raise bad("alarm_count", f"at most alarm_window ({self.alarm_window})")

    @classmethod
    def off(cls) -> GlitchSettings:
        """The gate switched off."""
        return cls(enabled=False)


SETTING_KEY = "spacecraft_fdi.setting"
"""Key of a field's :class:`Setting` in ``dataclasses.Field.metadata``."""


@dataclass(frozen=True)
class Setting:
    """The declaration of one core setting (read from the field metadata).

    Attributes:
        default: Default value; its type (bool, int, float) is the setting's type. ``None``:
            the value comes from elsewhere, said in ``doc`` (the filter settings: the
            thresholds file's, else ``FilterSpec``'s).
        doc: One line: what it does (descriptors, ``--help``, docs tables).
        unit: Unit of the value (``Hz``, ``s``, ``ticks``; '' for flags and counts).
        range: Inclusive ``(low, high)`` of accepted values (``None``: any value of its type).
        low_open: ``low`` itself is refused (``(low, high]``): a positive quantity.
        node: Also an fdi_node parameter (its :class:`~spacecraft_fdi.ros.params.ParamSpec` is
            derived from this declaration).
        kind: The value type (``float`` for a ``None`` default of a number setting).
        choices: The accepted words of a ``str`` setting (``None`` for numbers and flags).
        name: The field name (filled in by :meth:`FdiConfig.settings`).
    """

    default: Any
    doc: str
    unit: str = ""
    range: tuple[float, float] | None = None
    low_open: bool = False
    node: bool = True
    kind: type = float
    choices: tuple[str, ...] | None = None
    name: str = ""

    @property
    def description(self) -> str:
        """The one-line description with its unit (``evaluation clock rate ..., Hz``)."""
        return f"{self.doc}, {self.unit}" if self.unit else self.doc

    def check(self, value: Any, *, owner: str = "FdiConfig") -> None:
        """Raise ConfigError unless ``value`` is of the setting's type and in its range
        (``None`` accepted where the default is ``None``).

        Example:
            >>> FdiConfig.settings()["persistence_on"].what()
            'an integer in [1, 100000] (ticks)'
            >>> FdiConfig.settings()["persistence_on"].check(0)  # doctest: +ELLIPSIS
            Traceback (most recent call last):
            ...
            spacecraft_fdi.errors.ConfigError: FdiConfig: persistence_on must be an integer ...
        """
        if value is None and self.default is None:
            return
        what = self.what()
        number = isinstance(value, numbers.Real) and not isinstance(value, bool)
        if self.kind is str:
            ok = isinstance(value, str) and (self.choices is None or value in self.choices)
        elif self.kind is bool:
            ok = isinstance(value, bool)
        elif self.kind is int:
            ok = number and isinstance(value, numbers.Integral)
        else:
            ok = number and math.isfinite(value)
        if ok and self.range is not None:
            low, high = self.range
            ok = (value > low if self.low_open else value >= low) and value <= high
        if not ok:
            raise ConfigError(f"{owner}: {self.name} must be {what}, got {value!r}")

    def what(self) -> str:
        """The accepted values in words (``a number in [0.1, 1000] (Hz)``)."""
        unit = f" ({self.unit})" if self.unit else ""
        if self.kind is str:
            return "one of " + ", ".join(self.choices or ()) if self.choices else "a string"
        if self.kind is bool:
            return "true or false"
        noun = "an integer" if self.kind is int else "a finite number"
        if self.range is None:
            return noun + unit
        low, high = (f"{x:g}" if isinstance(x, float) else str(x) for x in self.range)
        return f"{noun} in {'(' if self.low_open else '['}{low}, {high}]{unit}"


def setting(default: Any, *, doc: str, unit: str = "", range: tuple[float, float] | None = None,
            low_open: bool = False, node: bool = True, kind: type | None = None,
            choices: tuple[str, ...] | None = None) -> Any:
    """A dataclass field declaring a core setting (:class:`Setting` in its metadata).

    Example:
        >>> FdiConfig.settings()["eval_rate_hz"].range
        (0.1, 1000.0)
    """
    spec = Setting(default=default, doc=doc, unit=unit, range=range, low_open=low_open,
                   node=node, kind=kind or type(default), choices=choices)
    return field(default=default, metadata={SETTING_KEY: spec})


@dataclass(frozen=True)
class FdiConfig:
    """What ``FdiCore`` evaluates and how.

    Attributes:
        model: Model file.
        interface: Interface file (``config/interfaces/NAME.yaml``: streams, topics, message
            fields, components); ``None``: the one beside the model
            (``.../interfaces/<model file name>``, :func:`spacecraft_fdi.interface.
            interface_path_for`).
        selection: Selection file (``config/selection.yaml``); its ARRs are evaluated unless
            ``arrs`` is given.
        thresholds: Thresholds file (``None``: every residual gets an infinite threshold, so
            nothing fires; used by ``calibrate``).
        arrs: Optional ARR set overriding the selection file (``replay --arrs paper``).
        level: Model level for the ARRs (``None``: the selection's level, else the default).
        limits: Limits file overriding the interface's per-signal plausibility ranges and
            monitor settings (``detection/limits.py``; ``None``: the interface's alone;
            signals neither declares get ``|value| <= 1e9``).
        glitch: The robust front end rejecting single-sample glitches before the filters and
            the monitors (:class:`GlitchSettings`: ``k``,
            ``half_window``...; ``None``: the defaults; ``GlitchSettings.off()`` switches it
            off). A structured setting: its own numbers are declared in GlitchSettings.

    The settings (each declared once with :func:`setting`: default, range, unit, doc; the
    list below is generated from the declarations, :meth:`settings`):
    """

    model: Path
    selection: Path
    thresholds: Path | None
    eval_rate_hz: float = setting(10.0, unit="Hz", range=(0.1, 1000.0),
                                  doc="evaluation clock rate of the residuals")
    max_staleness_s: float = setting(0.5, unit="s", range=(0.001, 3600.0),
                                     doc="a stream older than this (message time) is STALE")
    persistence_on: int = setting(3, unit="ticks", range=(1, 100000),
                                  doc="consecutive exceedances that set FAULT")
    persistence_off: int = setting(10, unit="ticks", range=(1, 100000),
                                   doc="consecutive in-bound ticks that clear FAULT")
    latch: bool = setting(False, doc="keep FAULT once set (until restart)")
    arrs: tuple[Arr, ...] | None = field(default=None, compare=False)
    level: str | None = None
    filter_cutoff_hz: float | None = setting(
        None, kind=float, unit="Hz", range=(0.0, 1000.0), low_open=True, node=False,
        doc="state-variable filter cutoff; none = the thresholds file's, else the filter's "
            "default (FilterSpec; docs/residuals.md)")
    leak_time_s: float | None = setting(
        None, kind=float, unit="s", range=(0.0, 1.0e9), low_open=True, node=False,
        doc="leaky-integrator forgetting time constant; none = the thresholds file's, else "
            "the filter's default (FilterSpec)")
    isolation_settle_s: float = setting(10.0, unit="s", range=(0.0, 1.0e6),
                                        doc="time a fired pattern must stay unchanged before "
                                            "quiet residuals exonerate faults")
    sequential_tests: bool = setting(True, doc="run the calibrated block CUSUM and "
                                               "long-horizon window tests")
    episode_reset_s: float = setting(3600.0, unit="s", range=(0.0, 1.0e7),
                                     doc="an alarm episode ends after this long with nothing "
                                         "firing (message time)")
    max_time_jump_s: float = setting(10.0, unit="s", range=(0.01, 86400.0),
                                     doc="a sample this far ahead of/behind the other streams' "
                                         "clock is quarantined; a jump most streams share "
                                         "starts a new segment (must exceed max_staleness_s)")
    limits: Path | None = None
    monitors: bool = setting(True, doc="run the calibrated signal-level channel monitors")
    max_diagnosis_cardinality: int = setting(2, unit="faults", range=(1, 8),
                                             doc="largest multiple-fault diagnosis")
    estimates: bool = setting(True, doc="estimate the size and shape of the diagnosed faults")
    adaptive_thresholds: bool = setting(True, doc="widen nonlinear residuals' thresholds by "
                                                  "their filtering bound")
    native: str = setting("auto", choices=("auto", "native", "python"),
                          doc="native kernels (spacecraft_fdi/native): auto (C where built), "
                          "native (C or refuse), python (the Python twins)")
    late_confirm_s: float = setting(120.0, unit="s", range=(0.0, 1.0e6),
                                    doc="sequential-only evidence the best diagnosis does not "
                                        "explain joins an open episode after persisting this "
                                        "long")
    interface: Path | None = None
    glitch: GlitchSettings | None = None

    @classmethod
    def settings(cls) -> Mapping[str, Setting]:
        """Field name -> :class:`Setting`, for every declared setting, in field order."""
        return _settings(cls)

    @classmethod
    def setting_default(cls, name: str) -> Any:
        """The declared default of setting ``name`` (KeyError if it is none)."""
        return _settings(cls)[name].default

    def __post_init__(self) -> None:
        for spec in _settings(type(self)).values():
            spec.check(getattr(self, spec.name))
        if not self.max_time_jump_s > self.max_staleness_s:
            raise ConfigError(f"FdiConfig: max_time_jump_s must be larger than max_staleness_s "
                              f"({self.max_staleness_s!r} s), got {self.max_time_jump_s!r}")
        if self.glitch is None:
            object.__setattr__(self, "glitch", GlitchSettings())
        elif not isinstance(self.glitch, GlitchSettings):
            raise ConfigError(f"FdiConfig: glitch must be GlitchSettings, got {self.glitch!r}")

    @classmethod
    def default(cls, **overrides: Any) -> FdiConfig:
        """The packaged model, ``config/selection.yaml`` and ``config/thresholds.yaml``."""
        from spacecraft_fdi.resources import config_path, packaged_model_path

        thresholds = config_path("thresholds.yaml")
        base: dict[str, Any] = {
            "model": packaged_model_path(),
            "selection": config_path("selection.yaml"),
            "thresholds": thresholds if thresholds.is_file() else None,
        }
        base.update(overrides)
        return cls(**base)

    @classmethod
    def for_model(cls, model: Path, **overrides: Any) -> FdiConfig:
        """A model's configuration from the files beside it: ``X/models/NAME.yaml`` ->
        ``X/selections/NAME.yaml`` and ``X/thresholds/NAME.yaml`` (when they exist; the
        interface is found the same way, :func:`spacecraft_fdi.interface.interface_path_for`).
        The packaged probe keeps its historical names: :meth:`default`.
        """
        from spacecraft_fdi.resources import packaged_model_path

        model = Path(model)
        if model.resolve() == packaged_model_path().resolve():
            return cls.default(**{"model": model, **overrides})
        root = model.parent.parent if model.parent.name == "models" else model.parent
        thresholds = root / "thresholds" / model.name
        base: dict[str, Any] = {
            "model": model,
            "selection": root / "selections" / model.name,
            "thresholds": thresholds if thresholds.is_file() else None,
        }
        base.update(overrides)
        return cls(**base)


def _settings(cls: type) -> Mapping[str, Setting]:
    cached = cls.__dict__.get("_settings_table")
    if cached is None:
        cached = MappingProxyType({
            f.name: replace(f.metadata[SETTING_KEY], name=f.name) for f in fields(cls)
            if SETTING_KEY in f.metadata})
        type.__setattr__(cls, "_settings_table", cached)
    return cast("Mapping[str, Setting]", cached)


def settings_doc(cls: type, indent: str = "    ") -> str:
    """A docstring block listing the declared settings of a dataclass (name, default, range,
    unit, doc), appended to its ``__doc__`` so that ``help()`` shows the declarations."""
    lines = []
    for s in _settings(cls).values():
        rng = f", {s.what()}" if s.kind is not bool else ""
        lines.append(f"{indent}    {s.name}: {s.doc} (default {s.default!r}{rng}).")
    return "\n" + "\n".join(lines) + "\n"


FdiConfig.__doc__ = (FdiConfig.__doc__ or "") + settings_doc(FdiConfig)


@dataclass(frozen=True)
class FdiOutput:
    """The result of one evaluation tick.

    Attributes:
        stamp_s: Tick time (s, same clock as the message stamps).
        residuals: Residual values in ``FdiCore.residual_ids`` order (NaN when INVALID/STALE).
        thresholds: Thresholds, same order.
        states: Per-residual :class:`ResidualState`.
        fired: Ids of the residuals in FAULT now.
        candidates: Isolation: groups of candidate faults (each sorted; empty when nothing fired).
        support: Candidate fault -> fired residuals it explains.
        stream_status: Stream (of the interface) -> :class:`StreamState`.
        component_status: Component (of the interface) -> :class:`ComponentState`.
    """

    stamp_s: float
    residuals: tuple[float, ...]
    thresholds: tuple[float, ...]
    states: tuple[ResidualState, ...]
    fired: tuple[str, ...]
    candidates: tuple[tuple[str, ...], ...]
    support: Mapping[str, tuple[str, ...]]
    stream_status: Mapping[str, StreamState]
    component_status: Mapping[str, ComponentState]
    exonerated: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Fault ruled out -> the quiet residuals that exonerated it (``docs/detection.md``)."""
    evidence: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Residual in FAULT -> the tests that put it there: ``threshold``, ``cusum``, ``window``."""
    diagnoses: tuple[Diagnosis, ...] = ()
    """Ranked minimal diagnoses (single and multiple faults, residual and monitor evidence),
    best first; empty outside an alarm episode (``docs/detection.md``)."""
    monitors: Mapping[str, str] = field(default_factory=dict)
    """Signal -> signal-level monitor alarm (``FROZEN``, ``NOISE_HIGH`` ...) now."""
    episode_start: float | None = None
    """Stamp (s) at which the current alarm episode opened (``None``: no episode)."""
    history: tuple[EpisodeChange, ...] = ()
    """The episode's story: each change of its evidence and the diagnosis after it."""
    estimates: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Fault of the best diagnosis -> its size and shape estimate (``fdi/estimation.py``)."""
    reconstructed: Mapping[str, Reconstruction] = field(default_factory=dict)
    """Accommodation: faulty sensor signal -> its reconstructed true value and 1-sigma, or
    ``value None`` and the reason (``fdi/accommodation.py``, ``docs/accommodation.md``)."""


_OUTPUT_FIELDS = frozenset(f.name for f in fields(FdiOutput))


def make_output(**values: Any) -> FdiOutput:
    """An :class:`FdiOutput` with every field given (by name), the same object
    ``FdiOutput(**values)`` makes, built in one step: the frozen dataclass's ``__init__``
    sets its 17 fields one ``object.__setattr__`` at a time, about 2 µs of every evaluation
    tick (the core's hot path). The result is as frozen as any other.

    Raises:
        TypeError: a field missing or unknown.

    Example:
        >>> o = make_output(**{f: () for f in _OUTPUT_FIELDS})
        >>> o == FdiOutput(**{f: () for f in _OUTPUT_FIELDS})
        True
    """
    if values.keys() != _OUTPUT_FIELDS:
        missing = sorted(_OUTPUT_FIELDS - values.keys())
        unknown = sorted(values.keys() - _OUTPUT_FIELDS)
        raise TypeError(f"make_output: missing fields {missing}, unknown fields {unknown}")
    out = object.__new__(FdiOutput)
    object.__setattr__(out, "__dict__", values)
    return out


__all__ = ["Channel", "Component", "ComponentState", "FdiConfig", "FdiOutput", "Interface",
           "ResidualState", "Setting", "StampSource", "Stream", "StreamState", "setting"]


MAX_SEED = 2**63 - 1
"""Largest noise or solver seed (scenario files, ``--seed``): an int64, what a results table's
integer column holds; numpy's ``SeedSequence`` takes any integer >= 0, so larger values would
run and then fail where the seed is stored."""
