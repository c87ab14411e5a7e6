# SPDX-License-Identifier: Apache-2.0
"""Scenario files of the model-driven simulator (any model; ``docs/simulator.md``).

A scenario says how long and how fast to sample, where the states start, what the inputs do
(profiles), how noisy each sensor is, and which faults act on the model's fault symbols::

    description: free text                  # optional
    duration: 60.0                          # s, > 0
    rate_hz: 10.0                           # samples per s, > 0 (stamps k * round(1e9/rate) ns)
    seed: 3                                 # integer >= 0 (default 0)
    level: plant                            # optional: model level (default: the model's)
    substeps: 1                             # optional: RK4 steps per sample interval (>= 1)
    initial: {h: 1.5}                       # state -> value at t = 0 (default 0)
    inputs:                                 # one profile per model input (required)
      u: {profile: step, t: 5.0, before: 0.2, after: 0.4}   # a bare number: constant
    noise: {y_h: 0.01}                      # measured signal -> sigma (white, per sample)
    faults:
      - {fault: f_h, type: bias, start: 10.0, end: 20.0, magnitude: 0.05}

Profiles (value ``v(t)``, ``t`` in s from the first sample; ``hold`` is optional):

========= ========================================== ================================ =====
profile   fields                                     v(t)                             hold
========= ========================================== ================================ =====
constant  value (or a bare number)                   value                            --
step      t, before, after                           before if t < t else after       true
ramp      slope, start (0), offset (0)               offset + slope*max(0, t - start) false
sine      amplitude, period_s, phase (0), offset (0) offset + amplitude*sin(2*pi*t /  false
                                                     period_s + phase)
piecewise points [[t, v], ...], t increasing         linear interpolation; constant   false
                                                     outside the points
========= ========================================== ================================ =====

``hold: true`` is a zero-order hold on the sample grid: the integrator uses ``v(t_k)`` over the
whole interval ``[t_k, t_k+1)``, as a digital command is (the ``step`` default); ``hold: false``
evaluates ``v`` at every RK4 stage time (the continuous profile).

Fault targets: ``fault: F`` (a model fault symbol) or ``signal: S`` (any measured or input
signal, the sensor's output as published). Fault types (active for ``start <= t < end``; no
``end``: until the run ends; several faults on one target add up, in file order;
``magnitude`` in the target's unit):

============ ================================================================
type         value of the fault symbol while active
============ ================================================================
bias         magnitude
step         magnitude (the same shape as ``bias``; the name reads better for an
             abrupt process change such as a friction torque)
drift        magnitude * (t - start)  (magnitude per s)
intermittent magnitude during the first ``duty * period_s`` of every ``period_s``
             after ``start``, else 0 (``period_s`` > 0, 0 < ``duty`` <= 1)
scale        magnitude * h(x, u) / c, where the fault is additive in one measured
             signal's equation ``y = h(x, u) + c*f``: the reading becomes
             ``(1 + magnitude) * h`` (refused for a fault that is not); on a
             ``signal:`` target the noise-free reading times ``(1 + magnitude)``
stuck        the reading held at its last value before ``start`` (noise included),
             or at ``magnitude`` when given
saturation   the reading pinned at ``magnitude`` (the rail)
noise        extra white noise N(0, magnitude^2) on the reading (magnitude >= 0)
dropout      no sample (no magnitude): a stream whose every signal drops out
             publishes nothing, one with some left carries NaN for the others
============ ================================================================

The last four are *sensor effects*, applied to the reading after the sensor noise, as the
probe's simulator applies them (``docs/simulator.md``): on a ``signal:`` target directly, on a
``fault:`` target to the measured signal whose equation holds the symbol additively (``y = h
+ c*f``, the ``scale`` rule; refused for any other symbol), the symbol's truth then being the
change over ``c``. Every type applies to a ``signal:`` target (``bias``/``step``/``drift``/
``intermittent`` add their value to the reading).

This module checks the file alone (:func:`load_model_scenario`); :func:`check_scenario` checks
it against a compiled model (names of states, inputs, signals and faults). Every problem is one
:class:`~spacecraft_fdi.errors.ScenarioError` naming the file and the field.

Example:
    >>> sc = model_scenario_from_dict({"duration": 2.0, "rate_hz": 10.0,
    ...                                "inputs": {"u": {"profile": "sine", "amplitude": 1.0,
    ...                                                 "period_s": 4.0}}})
    >>> sc.inputs["u"].value(1.0), sc.samples
    (1.0, 20)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from spacecraft_fdi.contract import MAX_SEED
from spacecraft_fdi.errors import ScenarioError
from spacecraft_fdi.model.loader import read_yaml, strip_lines
from spacecraft_fdi.modelsim.compile import CompiledModel

PROFILES: tuple[str, ...] = ("constant", "step", "ramp", "sine", "piecewise")
"""Input profile kinds."""

FAULT_TYPES: tuple[str, ...] = ("bias", "drift", "step", "intermittent", "scale", "stuck",
                                "saturation", "noise", "dropout")
"""Fault shapes of the model-driven simulator."""

SENSOR_EFFECTS: frozenset[str] = frozenset({"stuck", "saturation", "noise", "dropout"})
"""Types that act on a reading (after the sensor noise), not on a fault symbol's value."""

MAX_SUBSTEPS = 1000
"""Most RK4 steps per sample interval (``substeps``; more is a typo that never finishes: the
integrator's cost is samples x substeps)."""

_TOP = {"description", "duration", "rate_hz", "seed", "level", "substeps", "initial", "inputs",
        "noise", "faults"}
_PROFILE_FIELDS: dict[str, tuple[set[str], set[str]]] = {
    # kind: (required, optional) besides 'profile' and 'hold'
    "constant": ({"value"}, set()),
    "step": ({"t", "before", "after"}, set()),
    "ramp": ({"slope"}, {"start", "offset"}),
    "sine": ({"amplitude", "period_s"}, {"phase", "offset"}),
    "piecewise": ({"points"}, set()),
}
_FAULT_KEYS = {"fault", "signal", "type", "start", "end", "magnitude", "period_s", "duty",
               "note"}


@dataclass(frozen=True)
class Profile:
    """One input profile (module table).

    Attributes:
        kind: One of :data:`PROFILES`.
        params: Its numeric fields (``t``, ``before``, ``amplitude``...).
        points: ``piecewise`` only: ``(t, v)`` pairs, t strictly increasing.
        hold: Zero-order hold on the sample grid (else evaluated at every RK4 stage).
    """

    kind: str
    params: Mapping[str, float]
    points: tuple[tuple[float, float], ...] = ()
    hold: bool = False

    def value(self, t: float) -> float:
        """``v(t)`` (t in s from the first sample)."""
        p = self.params
        if self.kind == "constant":
            return p["value"]
        if self.kind == "step":
            return p["before"] if t < p["t"] else p["after"]
        if self.kind == "ramp":
            return p.get("offset", 0.0) + p["slope"] * max(0.0, t - p.get("start", 0.0))
        if self.kind == "sine":
            return p.get("offset", 0.0) + p["amplitude"] * math.sin(
                2.0 * math.pi * t / p["period_s"] + p.get("phase", 0.0))
        ts = [q[0] for q in self.points]
        vs = [q[1] for q in self.points]
        return float(np.interp(t, ts, vs))


@dataclass(frozen=True)
class FaultSpec:
    """One injected fault (module table).

    Attributes:
        fault: Model fault symbol (``None`` for a ``signal:`` target).
        type: One of :data:`FAULT_TYPES`.
        start: Onset, s from the first sample.
        end: End, s (``None``: until the run ends); active for ``start <= t < end``.
        magnitude: Size (unit of the target; per s for drift; a factor for scale; the level
            for stuck, ``None`` = the last reading; sigma for noise; unused for dropout).
        period_s: ``intermittent``: period, s.
        duty: ``intermittent``: active fraction of each period (0 < duty <= 1).
        signal: Measured or input signal (a ``signal:`` target), else ``None``.
    """

    fault: str | None
    type: str
    start: float
    end: float | None
    magnitude: float | None
    period_s: float | None = None
    duty: float | None = None
    signal: str | None = None

    @property
    def target(self) -> str:
        """The fault symbol or the signal it acts on."""
        return self.fault if self.fault is not None else str(self.signal)

    @property
    def sensor_effect(self) -> bool:
        """Whether it acts on a reading (:data:`SENSOR_EFFECTS`, or any ``signal:`` target)."""
        return self.signal is not None or self.type in SENSOR_EFFECTS

    def active(self, t: float) -> bool:
        """Whether the fault acts at ``t`` (its window and, if intermittent, its on-phase)."""
        if t < self.start or (self.end is not None and t >= self.end):
            return False
        if self.type == "intermittent":
            assert self.period_s is not None and self.duty is not None
            phase = math.fmod(t - self.start, self.period_s)
            return phase < self.duty * self.period_s
        return True

    def shape(self, t: float) -> float:
        """The value the fault adds at ``t`` (for ``scale``: the factor, multiplied by h)."""
        if not self.active(t):
            return 0.0
        m = 0.0 if self.magnitude is None else self.magnitude
        if self.type == "drift":
            return m * (t - self.start)
        return m


@dataclass(frozen=True)
class ModelScenario:
    """A scenario of the model-driven simulator (module docstring).

    Attributes:
        name: File stem (or ``<memory>``).
        path: The file (``None`` if built in memory).
        duration: Simulated time, s.
        rate_hz: Sample rate, Hz.
        seed: Noise seed.
        level: Model level (``None``: the model's default).
        substeps: RK4 steps per sample interval.
        initial: State -> initial value.
        inputs: Input -> profile.
        noise: Measured signal -> white noise sigma (its unit).
        faults: Injected faults, in file order.
        description: Free text.
    """

    name: str
    path: Path | None
    duration: float
    rate_hz: float
    seed: int = 0
    level: str | None = None
    substeps: int = 1
    initial: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    inputs: Mapping[str, Profile] = field(default_factory=lambda: MappingProxyType({}))
    noise: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    faults: tuple[FaultSpec, ...] = ()
    description: str = ""

    @property
    def source(self) -> str:
        """The file name for messages."""
        return str(self.path) if self.path is not None else f"<scenario {self.name}>"

    @property
    def period_ns(self) -> int:
        """Sample period, integer ns (``round(1e9 / rate_hz)``)."""
        return round(1e9 / self.rate_hz)

    @property
    def samples(self) -> int:
        """Number of samples: ``round(duration * rate_hz)`` (stamps ``k * period_ns``)."""
        return max(1, round(self.duration * self.rate_hz))


def load_model_scenario(path: str | Path) -> ModelScenario:
    """Read and check (on its own) a scenario file of the model-driven simulator.

    Raises:
        ScenarioError: unreadable file, unknown key, bad number, unknown profile or fault type
            (the message names the file and the field).
    """
    file = Path(path)
    raw = strip_lines(read_yaml(file, error=ScenarioError))
    return model_scenario_from_dict(raw, source=file)


def scenario_path_for(model_path: str | Path, scenario: str | Path) -> Path:
    """A model scenario file: ``scenario`` itself when it names an existing file, else the
    file ``X/scenarios/NAME/<scenario>.yaml`` beside the model ``X/models/NAME.yaml`` (a bare
    name such as ``nominal``).

    Raises:
        ScenarioError: neither exists (the message names both places).
    """
    given = Path(scenario)
    if given.is_file():
        return given
    model_path = Path(model_path)
    root = model_path.parent.parent if model_path.parent.name == "models" else model_path.parent
    beside = root / "scenarios" / model_path.stem / (
        given.name if given.suffix in (".yaml", ".yml") else f"{given.name}.yaml")
    if given.parent == Path(".") and beside.is_file():
        return beside
    raise ScenarioError(f"scenario {str(scenario)!r}: no such file, nor {beside} beside the "
                        f"model {model_path}")


def _number(value: Any, src: str, where: str, *, positive: bool = False,
            nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(float(value)):
        raise ScenarioError(f"{src}: field '{where}' must be a finite number, got {value!r}")
    v = float(value)
    if positive and not v > 0:
        raise ScenarioError(f"{src}: field '{where}' must be > 0, got {value!r}")
    if nonneg and v < 0:
        raise ScenarioError(f"{src}: field '{where}' must be >= 0, got {value!r}")
    return v


def _integer(value: Any, src: str, where: str, *, minimum: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= maximum:
        raise ScenarioError(f"{src}: field '{where}' must be an integer >= {minimum} and <= "
                            f"{maximum}, got {value!r}")
    return int(value)


def _mapping(value: Any, src: str, where: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise ScenarioError(f"{src}: field '{where}' must be a mapping of names, got "
                            f"{type(value).__name__}")
    return value


def _keys(d: Mapping[str, Any], allowed: set[str], src: str, where: str) -> None:
    extra = sorted(set(d) - allowed)
    if extra:
        raise ScenarioError(f"{src}: {where}: unknown key(s) {extra} (allowed: "
                            f"{', '.join(sorted(allowed))})")


def model_scenario_from_dict(raw: Any, *, source: str | Path = "<memory>") -> ModelScenario:
    """Build a :class:`ModelScenario` from parsed YAML (see :func:`load_model_scenario`)."""
    path = Path(source) if isinstance(source, Path) else None
    src = str(source)
    if not isinstance(raw, dict):
        raise ScenarioError(f"{src}: a scenario must be a mapping, got {type(raw).__name__}")
    _keys(raw, _TOP, src, "top level")
    for key in ("duration", "rate_hz"):
        if key not in raw:
            raise ScenarioError(f"{src}: missing field '{key}'")
    duration = _number(raw["duration"], src, "duration", positive=True)
    rate = _number(raw["rate_hz"], src, "rate_hz", positive=True)
    if duration * rate < 1.0:
        raise ScenarioError(f"{src}: field 'duration' ({duration:g} s) is shorter than one "
                            f"sample period at rate_hz {rate:g}")
    if rate > 1e9:
        raise ScenarioError(f"{src}: field 'rate_hz' must be at most 1e9 (one sample per ns), "
                            f"got {rate:g}")
    seed = _integer(raw.get("seed", 0), src, "seed", minimum=0, maximum=MAX_SEED)
    substeps = _integer(raw.get("substeps", 1), src, "substeps", minimum=1,
                        maximum=MAX_SUBSTEPS)
    level = raw.get("level")
    if level is not None and (not isinstance(level, str) or not level):
        raise ScenarioError(f"{src}: field 'level' must be a level name, got {level!r}")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(f"{src}: field 'description' must be text, got {description!r}")
    initial = {k: _number(v, src, f"initial.{k}")
               for k, v in _mapping(raw.get("initial"), src, "initial").items()}
    inputs = {k: _profile(v, src, f"inputs.{k}")
              for k, v in _mapping(raw.get("inputs"), src, "inputs").items()}
    noise = {k: _number(v, src, f"noise.{k}", nonneg=True)
             for k, v in _mapping(raw.get("noise"), src, "noise").items()}
    faults_raw = raw.get("faults") or []
    if not isinstance(faults_raw, list):
        raise ScenarioError(f"{src}: field 'faults' must be a list, got "
                            f"{type(faults_raw).__name__}")
    faults = tuple(_fault(f, src, f"faults[{i}]", duration) for i, f in enumerate(faults_raw))
    name = path.stem if path is not None else "<memory>"
    return ModelScenario(name=name, path=path, duration=duration, rate_hz=rate, seed=seed,
                         level=level, substeps=substeps,
                         initial=MappingProxyType(initial), inputs=MappingProxyType(inputs),
                         noise=MappingProxyType(noise), faults=faults, description=description)


def _profile(raw: Any, src: str, where: str) -> Profile:
    if not isinstance(raw, dict):
        return Profile("constant", MappingProxyType({"value": _number(raw, src, where)}))
    kind = raw.get("profile")
    if kind not in _PROFILE_FIELDS:
        raise ScenarioError(f"{src}: field '{where}.profile' must be one of "
                            f"{', '.join(PROFILES)}, got {kind!r}")
    required, optional = _PROFILE_FIELDS[kind]
    _keys(raw, required | optional | {"profile", "hold"}, src, f"{where} ({kind})")
    missing = sorted(required - set(raw))
    if missing:
        raise ScenarioError(f"{src}: {where} ({kind}): missing field(s) {missing}")
    hold = raw.get("hold", kind == "step")
    if not isinstance(hold, bool):
        raise ScenarioError(f"{src}: field '{where}.hold' must be true or false, got {hold!r}")
    params: dict[str, float] = {}
    points: tuple[tuple[float, float], ...] = ()
    for key in sorted((required | optional) & set(raw)):
        if key == "points":
            points = _points(raw[key], src, f"{where}.points")
        else:
            params[key] = _number(raw[key], src, f"{where}.{key}",
                                  positive=key == "period_s")
    return Profile(kind, MappingProxyType(params), points, hold)


def _points(raw: Any, src: str, where: str) -> tuple[tuple[float, float], ...]:
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(f"{src}: field '{where}' must be a non-empty list of [t, v] pairs")
    out: list[tuple[float, float]] = []
    for i, pair in enumerate(raw):
        if not isinstance(pair, list) or len(pair) != 2:
            raise ScenarioError(f"{src}: field '{where}[{i}]' must be a pair [t, v], got "
                                f"{pair!r}")
        t = _number(pair[0], src, f"{where}[{i}][0]")
        v = _number(pair[1], src, f"{where}[{i}][1]")
        if out and not t > out[-1][0]:
            raise ScenarioError(f"{src}: field '{where}[{i}][0]': times must increase strictly "
                                f"({t:g} after {out[-1][0]:g})")
        out.append((t, v))
    return tuple(out)


def _fault(raw: Any, src: str, where: str, duration: float) -> FaultSpec:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{src}: {where} must be a mapping, got {type(raw).__name__}")
    _keys(raw, _FAULT_KEYS, src, where)
    if ("fault" in raw) == ("signal" in raw):
        raise ScenarioError(f"{src}: {where}: give exactly one target, 'fault' (a model fault "
                            f"symbol) or 'signal' (a measured or input signal)")
    for key in ("type", "start"):
        if key not in raw:
            raise ScenarioError(f"{src}: {where}: missing field '{key}'")
    tkey = "fault" if "fault" in raw else "signal"
    target = raw[tkey]
    if not isinstance(target, str) or not target:
        raise ScenarioError(f"{src}: field '{where}.{tkey}' must be a {tkey} name, got "
                            f"{target!r}")
    kind = raw["type"]
    if kind not in FAULT_TYPES:
        raise ScenarioError(f"{src}: field '{where}.type' must be one of "
                            f"{', '.join(FAULT_TYPES)}, got {kind!r}")
    if kind == "dropout" and raw.get("magnitude") is not None:
        raise ScenarioError(f"{src}: field '{where}.magnitude': a dropout has no magnitude")
    if kind not in ("dropout", "stuck") and "magnitude" not in raw:
        raise ScenarioError(f"{src}: {where}: missing field 'magnitude'")
    start = _number(raw["start"], src, f"{where}.start", nonneg=True)
    if start >= duration:
        raise ScenarioError(f"{src}: field '{where}.start' ({start:g} s) is at or after the "
                            f"run's end (duration {duration:g} s): the fault would never act")
    end = None
    if raw.get("end") is not None:
        end = _number(raw["end"], src, f"{where}.end")
        if not end > start:
            raise ScenarioError(f"{src}: field '{where}.end' ({end:g} s) must be after start "
                                f"({start:g} s)")
    magnitude = None if raw.get("magnitude") is None else \
        _number(raw["magnitude"], src, f"{where}.magnitude", nonneg=kind == "noise")
    period = duty = None
    if kind == "intermittent":
        for key in ("period_s", "duty"):
            if key not in raw:
                raise ScenarioError(f"{src}: {where} (intermittent): missing field '{key}'")
        period = _number(raw["period_s"], src, f"{where}.period_s", positive=True)
        duty = _number(raw["duty"], src, f"{where}.duty", positive=True)
        if duty > 1.0:
            raise ScenarioError(f"{src}: field '{where}.duty' must be in (0, 1], got {duty:g}")
    else:
        for key in ("period_s", "duty"):
            if key in raw:
                raise ScenarioError(f"{src}: field '{where}.{key}' is for intermittent faults "
                                    f"only (type is {kind})")
    return FaultSpec(fault=target if tkey == "fault" else None, type=kind, start=start,
                     end=end, magnitude=magnitude, period_s=period, duty=duty,
                     signal=target if tkey == "signal" else None)


def check_scenario(scenario: ModelScenario, system: CompiledModel) -> None:
    """Check a scenario's names against the compiled model it will drive.

    Raises:
        ScenarioError: an initial value for a non-state, a profile for a non-input, an input
            without a profile, noise on a signal that is not measured, an unknown fault symbol,
            a ``scale`` fault on a symbol that is not additive in a measured signal's equation.
    """
    src = scenario.source
    model = f"model {system.name} at level '{system.level}'"
    for name in scenario.initial:
        if name in system.loop_variables:    # a first guess for the loop's Newton solver
            continue
        if name not in system.states:
            extra = " (an algebraic variable: it follows from the states)" \
                if name in system.algebraic else ""
            raise ScenarioError(f"{src}: field 'initial.{name}': '{name}' is not a state of "
                                f"{model}{extra} (states: {', '.join(system.states) or 'none'})")
    for name in scenario.inputs:
        if name not in system.inputs:
            raise ScenarioError(f"{src}: field 'inputs.{name}': '{name}' is not an input of "
                                f"{model} (inputs: {', '.join(system.inputs) or 'none'})")
    missing = [n for n in system.inputs if n not in scenario.inputs]
    if missing:
        raise ScenarioError(f"{src}: field 'inputs': no profile for input(s) "
                            f"{', '.join(missing)} of {model}")
    for name in scenario.noise:
        if name not in system.measured:
            raise ScenarioError(f"{src}: field 'noise.{name}': '{name}' is not a measured "
                                f"signal of {model} (measured: "
                                f"{', '.join(system.measured) or 'none'})")
    readings = (*system.measured, *system.inputs)
    for i, f in enumerate(scenario.faults):
        if f.signal is not None:
            if f.signal not in readings:
                raise ScenarioError(
                    f"{src}: field 'faults[{i}].signal': '{f.signal}' is not a measured or "
                    f"input signal of {model} (signals: {', '.join(readings) or 'none'})")
            continue
        if f.fault not in system.faults:
            raise ScenarioError(f"{src}: field 'faults[{i}].fault': '{f.fault}' is not a fault "
                                f"of {model} (faults: {', '.join(system.faults) or 'none'})")
        if (f.type == "scale" or f.type in SENSOR_EFFECTS) and \
                f.fault not in system.scale_bases:
            raise ScenarioError(
                f"{src}: field 'faults[{i}].type': {f.type} needs '{f.fault}' additive in one "
                f"measured signal's equation (y = h + f), which it is not in {model} ({f.type} "
                f"applies to: {', '.join(system.scale_faults) or 'none'}); a reading can be "
                f"targeted with 'signal:'")
