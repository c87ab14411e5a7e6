# SPDX-License-Identifier: Apache-2.0
"""Simulation scenarios: ``{duration, seed, faults: [{target, type, start, end?, magnitude?}]}``.

Packaged scenarios live in ``config/scenarios/NAME.yaml`` and are loaded by name.

Fault types (``magnitude`` units follow the target's signal: rad/s for gyros, rad for the UV
axes, rad/s for wheel tachometers, N·m for friction):

========== ============================================ ===================
type       effect from ``start`` until ``end``          magnitude
========== ============================================ ===================
bias       output + magnitude                           required
drift      output + magnitude * (t - start)             required (per s)
stuck      output held at the last value before start   optional: held value
saturation output pinned at magnitude (the rail)        required
scale      output * magnitude                           required (factor)
friction   wheel torque + magnitude (wheel targets)     required (N·m)
noise      output + N(0, magnitude)                     required (sigma >= 0)
dropout    no samples are emitted                       none
========== ============================================ ===================

Example:
    >>> sc = load_scenario("case5")
    >>> sc.faults[0].target, sc.faults[0].type
    ('wheel1', 'friction')
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from spacecraft_fdi.contract import MAX_SEED
from spacecraft_fdi.errors import ScenarioError
from spacecraft_fdi.model.loader import read_yaml, strip_lines
from spacecraft_fdi.resources import config_path
from spacecraft_fdi.sim.names import COMPONENTS

FAULT_TYPES: tuple[str, ...] = ("bias", "drift", "stuck", "saturation", "scale", "friction",
                                "noise", "dropout")
"""Supported fault types."""

_NEEDS_MAGNITUDE = {"bias", "drift", "saturation", "scale", "friction", "noise"}
_TOP = {"duration", "seed", "faults", "description"}
_FAULT_KEYS = {"target", "type", "start", "end", "magnitude", "note"}


@dataclass(frozen=True)
class Fault:
    """One injected fault.

    Attributes:
        target: Component (``sim.names.COMPONENTS``): gyro1..3, uv_x, uv_y, wheel1..3.
        type: One of :data:`FAULT_TYPES`.
        start: Onset, s from the first sample.
        end: End, s (``None``: until the end of the run); active for ``start <= t < end``.
        magnitude: Size (see the module table); ``None`` for dropout and stuck-at-last-value.
    """

    target: str
    type: str
    start: float
    end: float | None = None
    magnitude: float | None = None

    def active(self, t: float) -> bool:
        """Whether the fault acts at time ``t`` (s from the first sample)."""
        return t >= self.start and (self.end is None or t < self.end)


@dataclass(frozen=True)
class Scenario:
    """A simulation run: duration, seed and faults.

    Attributes:
        name: Scenario name (file stem).
        path: File it was loaded from (``None`` if built in memory).
        duration: Simulated time, s (samples at ``t < duration``).
        seed: Seed of the noise generators.
        faults: Injected faults, applied in order.
        description: Free text.
    """

    name: str
    path: Path | None
    duration: float
    seed: int
    faults: tuple[Fault, ...] = ()
    description: str = ""


def scenario_path(name_or_path: str | Path) -> Path:
    """Resolve a packaged scenario name (``case1``) or a file path."""
    text = str(name_or_path)
    if "/" not in text and not text.endswith((".yaml", ".yml")):
        return config_path("scenarios", f"{text}.yaml")
    return Path(text)


def packaged_scenarios() -> tuple[str, ...]:
    """Names of the packaged scenarios."""
    return tuple(sorted(p.stem for p in config_path("scenarios").glob("*.yaml")))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario by packaged name (``nominal``, ``case1`` ... ``case5``) or file path.

    Raises:
        ScenarioError: unknown name, unreadable file, or a bad entry; the message names the
            file, the entry (``faults[i]``) and the field.
    """
    file = scenario_path(name_or_path)
    if not file.is_file():
        if file.parent == config_path("scenarios"):
            raise ScenarioError(f"unknown scenario '{name_or_path}' (packaged: "
                                f"{', '.join(packaged_scenarios())}; or give a file path)")
        raise ScenarioError(f"{file}: no such scenario file")
    data = strip_lines(read_yaml(file, error=ScenarioError))
    return scenario_from_dict(data, source=file)


def scenario_from_dict(data: Any, *, source: str | Path = "<memory>",
                       name: str | None = None) -> Scenario:
    """Validate parsed YAML into a :class:`Scenario` (``source`` names it in errors)."""
    src = str(source)
    if not isinstance(data, dict):
        raise ScenarioError(f"{src}: a scenario must be a mapping with keys duration, seed, faults")
    bad = set(data) - _TOP
    if bad:
        raise ScenarioError(f"{src}: unknown key(s) {sorted(bad)} "
                            f"(allowed: {', '.join(sorted(_TOP))})")
    if "duration" not in data:
        raise ScenarioError(f"{src}: missing field 'duration'")
    duration = _number(data["duration"], "field 'duration'", src)
    if duration <= 0:
        raise ScenarioError(f"{src}: field 'duration' must be > 0, got {data['duration']!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ScenarioError(f"{src}: field 'seed' must be an integer >= 0 and <= {MAX_SEED} "
                            f"(2**63 - 1), got {seed!r}")
    raw_faults = data.get("faults") or []
    if not isinstance(raw_faults, list):
        raise ScenarioError(f"{src}: field 'faults' must be a list")
    faults = tuple(_fault(raw, i, src) for i, raw in enumerate(raw_faults))
    for i, f in enumerate(faults):
        if f.start >= duration:
            raise ScenarioError(f"{src}: faults[{i}]: field 'start' ({f.start:g} s) is at or "
                                f"after the end of the run (duration {duration:g} s)")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise ScenarioError(f"{src}: field 'description' must be a string")
    stem = name or (Path(src).stem if isinstance(source, Path) else "scenario")
    return Scenario(name=stem, path=source if isinstance(source, Path) else None,
                    duration=duration, seed=seed, faults=faults, description=desc.strip())


def _number(value: Any, what: str, src: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{src}: {what} must be a finite number, got {value!r}")
    return float(value)


def _fault(raw: Any, index: int, src: str) -> Fault:
    entry = f"faults[{index}]"
    if not isinstance(raw, dict):
        raise ScenarioError(f"{src}: {entry} must be a mapping with target, type, start")
    bad = set(raw) - _FAULT_KEYS
    if bad:
        raise ScenarioError(f"{src}: {entry}: unknown field(s) {sorted(bad)} "
                            f"(allowed: {', '.join(sorted(_FAULT_KEYS))})")
    for key in ("target", "type", "start"):
        if key not in raw:
            raise ScenarioError(f"{src}: {entry}: missing field '{key}'")
    target, ftype = raw["target"], raw["type"]
    for key, value in (("target", target), ("type", ftype)):
        if not isinstance(value, str):
            raise ScenarioError(f"{src}: {entry}: field '{key}' must be a name (a string), got "
                                f"{type(value).__name__} {value!r}")
    if target not in COMPONENTS:
        raise ScenarioError(f"{src}: {entry}: field 'target': unknown component {target!r} "
                            f"(components: {', '.join(COMPONENTS)})")
    if ftype not in FAULT_TYPES:
        raise ScenarioError(f"{src}: {entry}: field 'type': unknown fault type {ftype!r} "
                            f"(types: {', '.join(FAULT_TYPES)})")
    if ftype == "friction" and not str(target).startswith("wheel"):
        raise ScenarioError(f"{src}: {entry}: field 'type': friction applies to wheel1..wheel3, "
                            f"not {target!r}")
    start = _number(raw["start"], f"{entry}: field 'start'", src)
    if start < 0:
        raise ScenarioError(f"{src}: {entry}: field 'start' must be >= 0, got {raw['start']!r}")
    end = None
    if raw.get("end") is not None:
        end = _number(raw["end"], f"{entry}: field 'end'", src)
        if end <= start:
            raise ScenarioError(f"{src}: {entry}: field 'end' ({end}) must be after "
                                f"start ({start})")
    magnitude = None
    if raw.get("magnitude") is not None:
        if ftype == "dropout":
            raise ScenarioError(f"{src}: {entry}: field 'magnitude': dropout takes none")
        magnitude = _number(raw["magnitude"], f"{entry}: field 'magnitude'", src)
    elif ftype in _NEEDS_MAGNITUDE:
        raise ScenarioError(f"{src}: {entry}: missing field 'magnitude' (required for {ftype})")
    if ftype == "noise" and magnitude is not None and magnitude < 0:
        raise ScenarioError(f"{src}: {entry}: field 'magnitude': noise sigma must be >= 0")
    return Fault(target=target, type=ftype, start=start, end=end, magnitude=magnitude)


def shortened(doc: dict[str, Any], *, onset_s: float = 120.0, tail_s: float = 80.0
              ) -> dict[str, Any]:
    """Return a copy of a scenario document with its first fault moved to ``onset_s``.

    Every fault keeps its timing relative to the first one; the run ends ``tail_s`` after the
    onset, and faults that would then start at or after the end are left out (they would never
    act, and a scenario refuses them). Used for quick looks (``demo --short``) and the HIL tests
    (200 s instead of 2000 s).

    Example:
        >>> shortened({"duration": 2000.0, "seed": 1,
        ...            "faults": [{"target": "gyro1", "type": "bias", "start": 1000.0}]})
        ... # doctest: +NORMALIZE_WHITESPACE
        {'duration': 200.0, 'seed': 1,
         'faults': [{'target': 'gyro1', 'type': 'bias', 'start': 120.0}]}
    """
    out = copy.deepcopy(doc)
    faults = out.get("faults") or []
    first = min((f["start"] for f in faults), default=onset_s)
    shift = onset_s - first
    for f in faults:
        f["start"] = f["start"] + shift
        if f.get("end") is not None:
            f["end"] = f["end"] + shift
    out["duration"] = onset_s + tail_s
    out["faults"] = [f for f in faults if f["start"] < out["duration"]]
    return out
