# SPDX-License-Identifier: Apache-2.0
"""Campaign files: a declarative grid of simulated runs, validated into a flat list of runs.

A campaign file (format in ``docs/campaigns.md``) declares the base run (duration, simulator
configuration, onset), the FDI configurations to compare, a grid of single faults (targets x
type x sizes x seeds), concurrent pairs, and nominal runs. :func:`load_campaign` expands it
into :class:`RunSpec` objects, one per simulated scenario and seed; every configuration is
replayed over the same simulated samples, so one run gives one record per configuration.

Design notes:

* **Identity.** A run is named by a stable ``run_id`` built from its entry, target(s), type,
  size label and seed (``faults[0]/gyro1/bias/medium/seed3``); the records, ``--resume`` and
  the determinism test key on it. Duplicates are refused.
* **Onset distributions** (``onset: {uniform: [lo, hi]}``) are drawn from a generator seeded
  by a hash of the ``run_id``, so an onset depends on that run alone: adding an entry or
  reordering the file never moves another run's onset.
* **Sizes** are a mapping label -> value. For ``dropout`` the value is the outage length (s),
  for ``stuck`` the held value (``null``: frozen at the last value), otherwise the scenario's
  ``magnitude`` (units of the target's signal; ``scale`` a factor, ``friction`` N·m).
* **Errors** name the file (with the YAML line where known), the entry (``faults[2]``,
  ``pairs[0].faults[1]``, ``nominal``) and the field, in one line (:class:`CampaignError`).
* **Bounds before expansion** (issue 23). Every entry is validated into a plan whose run count
  (targets x sizes x seeds) and simulated time are computed arithmetically, and the totals are
  checked against :class:`CampaignLimits` (runs, simulated hours, per-run duration) *before* a
  single :class:`RunSpec` is built: ``nominal: {count: 1000000000}`` is a one-line error in
  milliseconds, not 10 GB. Seeds (and ``first + count - 1``) must fit an int64, the type of the
  ``seed`` column of ``runs.parquet``: a record that cannot be written is refused at load, not
  after the runs.
* **Paths** are checked at load: a regular file (not a directory, FIFO or device), parsed by its
  own loader (selection, thresholds, simulator configuration); a selection must be one of the
  model the campaign's FDI runs (the packaged probe model, or the campaign's ``model:``) and
  name only its equations.
* **Two simulators** (issue 22 item 7). Without ``model:`` (or with the packaged probe model)
  the runs go through the probe's closed-loop simulator (``sim/``, ``sim_config``), targets
  and fault types are the probe's. With ``model: M`` (``interface:`` and ``scenario:``
  optional, found beside the model) they go through the model-driven simulator
  (``modelsim/``): targets are the interface's components, fault types those of
  :data:`spacecraft_fdi.modelsim.FAULT_TYPES` that the component lists, and every run is the
  base scenario (inputs, noise, rates) with the run's seed, duration and faults. Each fault of
  the grid is checked at load by the simulator's own scenario validation (one scenario per
  target, type and size, nothing simulated), so what the simulator accepts is what a
  campaign accepts; ``params:`` passes the extra fields a type needs (``period_s``, ``duty``).

Example:
    >>> c = load_campaign("smoke")
    >>> c.runs[0].run_id
    'faults[0]/uv_y/bias/small/seed1'
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import stat
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from spacecraft_fdi.errors import CampaignError
from spacecraft_fdi.interface import packaged_interface
from spacecraft_fdi.model.loader import read_yaml
from spacecraft_fdi.resources import config_path

FAULT_TYPES: tuple[str, ...] = ("bias", "drift", "stuck", "saturation", "scale", "friction",
                                "noise", "dropout")
"""Fault types a campaign may inject (those of :mod:`spacecraft_fdi.sim.scenario`)."""

ARR_MODES: tuple[str, ...] = ("paper", "complete", "structural")
"""Named ARR sets (every ARR of that analysis mode); anything else is a selection file."""

_LINE = "__line__"
_TOP = {"name", "description", "duration", "sim_config", "seeds", "onset", "configurations",
        "faults", "pairs", "nominal", "model", "interface", "scenario"}
_ENTRY = {"targets", "type", "sizes", "seeds", "onset", "duration", "end", "note", "params"}
_PAIR = {"faults", "label", "seeds", "onset", "duration", "note"}
_PAIR_FAULT = {"target", "type", "size", "delay", "params"}
_OWN_FAULT_KEYS = {"fault", "type", "start", "end", "magnitude"}
"""Scenario fault fields the campaign sets itself (``params`` may not)."""
_NOMINAL = {"count", "duration", "first_seed", "seeds"}
_CONFIG = {"name", "arrs", "thresholds"}
_NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.")

MAX_SEED = 2**63 - 1
"""Largest seed: the ``seed`` column of ``runs.parquet`` is int64 (numpy takes any size)."""

MAX_RUNS = 100_000
"""Default bound on the runs of a campaign (``--max-total-runs``; standard: 970)."""

MAX_HOURS = 10_000.0
"""Default bound on the total simulated time, h (``--max-total-hours``; standard: 253 h)."""

MAX_DURATION_S = 5.0e4
"""Default bound on one run's simulated time, s (``--max-duration``, about 14 h; standard:
7210 s). A run is simulated and replayed in the memory of one worker process: about 0.37 GB
per 10^4 s at the packaged 10 Hz rates (measured peak: 0.44 GB for 7210 s, 0.93 GB for
20000 s), so the default keeps a worker under about 2 GB."""


@dataclass(frozen=True)
class CampaignLimits:
    """Bounds checked at load, before any run is expanded (documented in docs/campaigns.md).

    Attributes:
        max_runs: Most runs (simulated scenarios; records = runs x configurations).
        max_hours: Most simulated time over every run, h.
        max_duration_s: Longest run, s.
    """

    max_runs: int = MAX_RUNS
    max_hours: float = MAX_HOURS
    max_duration_s: float = MAX_DURATION_S

    def __post_init__(self) -> None:
        for name, value in (("--max-total-runs", self.max_runs),
                            ("--max-total-hours", self.max_hours),
                            ("--max-duration", self.max_duration_s)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise CampaignError(f"campaign: {name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class FdiSetup:
    """One FDI configuration to compare.

    Attributes:
        name: Short name used in records and figures (``paper``, ``selection``...).
        arrs: ``paper`` / ``complete`` / ``structural`` (every ARR of that mode) or an absolute
            selection-file path (resolved against the campaign file, then ``config/``).
        thresholds: Thresholds file (absolute path) or ``None`` for the packaged one.
        model: Model file the FDI runs (absolute; ``None``: the packaged probe model).
        interface: Its interface file (absolute; ``None``: the one beside the model).
    """

    name: str
    arrs: str
    thresholds: str | None = None
    model: str | None = None
    interface: str | None = None


@dataclass(frozen=True)
class InjectedFault:
    """One fault of a run, as the simulator gets it.

    Attributes:
        target: Component (gyro1..3, uv_x, uv_y, wheel1..3).
        type: One of :data:`FAULT_TYPES`.
        start_s: Onset, s from the first sample.
        end_s: End, s (``None``: to the end of the run).
        magnitude: Scenario magnitude (``None`` for dropout and stuck-at-last-value).
        size: The size value as the campaign gives it (outage s for dropout).
        params: Extra scenario fault fields (model-driven simulator only), sorted by name.
    """

    target: str
    type: str
    start_s: float
    end_s: float | None
    magnitude: float | None
    size: float | None
    params: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class RunSpec:
    """One simulated run (replayed under every configuration).

    Attributes:
        index: Position in the campaign (records and ``runs.parquet`` are sorted by it).
        run_id: Stable identity (module docstring).
        kind: ``fault``, ``pair`` or ``nominal``.
        entry: Campaign entry (``faults[0]``, ``pairs[1]``, ``nominal``).
        size: Size label (``small``...; ``""`` for nominal).
        seed: Simulator seed.
        duration_s: Simulated time (s).
        faults: Injected faults (empty for nominal).
    """

    index: int
    run_id: str
    kind: str
    entry: str
    size: str
    seed: int
    duration_s: float
    faults: tuple[InjectedFault, ...] = ()

    @property
    def onset_s(self) -> float | None:
        """First fault onset (s) or ``None``."""
        return min((f.start_s for f in self.faults), default=None)

    def scenario_doc(self) -> dict[str, Any]:
        """The run as a scenario document (``sim.scenario.scenario_from_dict`` reads it)."""
        faults = []
        for f in self.faults:
            d: dict[str, Any] = {"target": f.target, "type": f.type, "start": f.start_s}
            if f.end_s is not None:
                d["end"] = f.end_s
            if f.magnitude is not None:
                d["magnitude"] = f.magnitude
            faults.append(d)
        return {"duration": self.duration_s, "seed": self.seed, "faults": faults}


@dataclass(frozen=True)
class Campaign:
    """A validated campaign: its runs and the configurations every run is replayed under.

    Attributes:
        name: Campaign name.
        path: File it was read from (``None`` if built in memory).
        description: Free text.
        sim_config: What the simulator is configured by (absolute path): the probe
            simulator's configuration file (``None``: the packaged one), or, for a model
            campaign (``model`` set), the base model scenario file every run starts from.
        configurations: FDI configurations, in file order.
        runs: Every run, in file order (faults, pairs, nominal).
        model: Model file of a model-driven campaign (absolute), ``None`` for the probe's.
        interface: Its interface file (absolute), ``None`` for the probe's.
    """

    name: str
    path: Path | None
    description: str
    sim_config: str | None
    configurations: tuple[FdiSetup, ...]
    runs: tuple[RunSpec, ...]
    model: str | None = None
    interface: str | None = None

    @property
    def digest(self) -> str:
        """SHA-256 of what determines the records (runs, configurations, sim config content;
        for a model campaign also the model and interface files' content). Fields a probe
        campaign leaves empty are left out, so its digest is the one it always had."""
        sim_text = Path(self.sim_config).read_text(encoding="utf-8") if self.sim_config else ""
        runs = []
        for r in self.runs:
            d = asdict(r)
            for f in d["faults"]:
                if not f["params"]:
                    del f["params"]
            runs.append(d)
        configs = [{k: v for k, v in asdict(c).items()
                    if v is not None or k not in ("model", "interface")}
                   for c in self.configurations]
        doc: dict[str, Any] = {"runs": runs, "configurations": configs, "sim_config": sim_text}
        for key in ("model", "interface"):
            value = getattr(self, key)
            if value is not None:
                doc[key] = Path(value).read_text(encoding="utf-8")
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()

    @property
    def nominal_hours(self) -> float:
        """Nominal message time the campaign simulates (h)."""
        return sum(r.duration_s for r in self.runs if r.kind == "nominal") / 3600.0


def campaign_path(name_or_path: str | Path) -> Path:
    """A packaged campaign name (``smoke``, ``standard``) or a file path."""
    text = str(name_or_path)
    if "/" not in text and not text.endswith((".yaml", ".yml")):
        return config_path("campaigns", f"{text}.yaml")
    return Path(text)


def load_campaign(name_or_path: str | Path, *, limits: CampaignLimits | None = None
                  ) -> Campaign:
    """Read and validate a campaign file (or packaged name) within ``limits`` (default
    :class:`CampaignLimits`).

    Raises:
        CampaignError: unreadable file, a bad entry or path, or a bound exceeded (one line:
            file, entry, field).
    """
    file = campaign_path(name_or_path)
    if not file.is_file():
        raise CampaignError(f"{file}: no such campaign file")
    data = read_yaml(file, error=CampaignError)
    return campaign_from_dict(data, source=file, limits=limits)


class _Ctx:
    """Error formatting: ``file:line: entry: field 'x': message``."""

    def __init__(self, source: str | Path) -> None:
        self.src = str(source)
        self.base = Path(source).resolve().parent if isinstance(source, Path) else Path.cwd()
        self.world: _World | None = None

    @property
    def w(self) -> _World:
        if self.world is None:
            self.world = _probe_world()
        return self.world

    def fail(self, node: Any, where: str, msg: str) -> CampaignError:
        line = node.get(_LINE) if isinstance(node, Mapping) else None
        loc = f"{self.src}:{line}" if line else self.src
        return CampaignError(f"{loc}: {where}: {msg}" if where else f"{loc}: {msg}")


def _keys(ctx: _Ctx, node: Any, where: str, allowed: set[str], what: str) -> dict[str, Any]:
    if not isinstance(node, Mapping):
        raise ctx.fail(None, where, f"must be a mapping ({what})")
    bad = sorted(str(k) for k in node if k != _LINE and k not in allowed)
    if bad:
        raise ctx.fail(node, where, f"unknown field(s) {bad} "
                       f"(allowed: {', '.join(sorted(allowed))})")
    return {k: v for k, v in node.items() if k != _LINE}


def _number(ctx: _Ctx, node: Any, where: str, field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ctx.fail(node, where, f"field '{field}' must be a finite number, got {value!r}")
    return float(value)


def _positive(ctx: _Ctx, node: Any, where: str, field: str, value: Any) -> float:
    v = _number(ctx, node, where, field, value)
    if v <= 0:
        raise ctx.fail(node, where, f"field '{field}' must be > 0, got {value!r}")
    return v


def _seeds(ctx: _Ctx, node: Any, where: str, value: Any) -> Sequence[int]:
    """``[1, 2, 3]`` or ``{first: 1, count: 5}`` (a ``range``: no memory for a large count).
    Every seed is an integer in ``0 .. MAX_SEED``."""
    if isinstance(value, Mapping):
        d = _keys(ctx, value, f"{where}: field 'seeds'", {"first", "count"}, "first, count")
        first, count = d.get("first", 1), d.get("count")
        for k, v in (("first", first), ("count", count)):
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if k == "first" else 1):
                raise ctx.fail(value, where, f"field 'seeds.{k}' must be an integer >= "
                               f"{0 if k == 'first' else 1}, got {v!r}")
        if first + count - 1 > MAX_SEED:
            raise ctx.fail(value, where, f"field 'seeds': the last seed {first} + {count} - 1 "
                           f"exceeds {MAX_SEED} (2^63 - 1, the int64 seed column)")
        return range(first, first + count)
    if not isinstance(value, list) or not value:
        raise ctx.fail(node, where, "field 'seeds' must be a non-empty list of integers or "
                       "{first, count}")
    for s in value:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ctx.fail(node, where, f"field 'seeds' holds {s!r}: seeds are integers >= 0")
        if s > MAX_SEED:
            raise ctx.fail(node, where, f"field 'seeds' holds {s}: seeds are at most {MAX_SEED} "
                           "(2^63 - 1, the int64 seed column)")
    if len(set(value)) != len(value):
        raise ctx.fail(node, where, "field 'seeds' repeats a seed")
    return tuple(value)


def _count(seeds: Sequence[int]) -> int:
    """Number of seeds, without ``len`` (a range of 2^63 seeds overflows it)."""
    return seeds.stop - seeds.start if isinstance(seeds, range) else len(seeds)


def _onset(ctx: _Ctx, node: Any, where: str, value: Any) -> tuple[float, float]:
    """A number or ``{uniform: [lo, hi]}``; returned as ``(lo, hi)`` (equal for a fixed one)."""
    if isinstance(value, Mapping):
        d = _keys(ctx, value, f"{where}: field 'onset'", {"uniform"}, "uniform: [lo, hi]")
        u = d.get("uniform")
        if not isinstance(u, list) or len(u) != 2:
            raise ctx.fail(value, where, "field 'onset.uniform' must be [lo, hi] (s)")
        lo = _number(ctx, value, where, "onset.uniform", u[0])
        hi = _number(ctx, value, where, "onset.uniform", u[1])
        if lo < 0 or hi < lo:
            raise ctx.fail(value, where, f"field 'onset.uniform' must have 0 <= lo <= hi, got {u}")
        return lo, hi
    v = _number(ctx, node, where, "onset", value)
    if v < 0:
        raise ctx.fail(node, where, f"field 'onset' must be >= 0, got {value!r}")
    return v, v


def _draw_onset(bounds: tuple[float, float], run_id: str) -> float:
    lo, hi = bounds
    if lo == hi:
        return lo
    seed = int.from_bytes(hashlib.sha256(run_id.encode()).digest()[:8], "little")
    return round(float(np.random.default_rng(seed).uniform(lo, hi)), 3)


def _target_type(ctx: _Ctx, node: Any, where: str, target: Any, ftype: Any) -> None:
    w = ctx.w
    comps = w.interface.component_table
    if not isinstance(target, str) or target not in comps:
        raise ctx.fail(node, where, f"field 'target': unknown component {target!r} "
                       f"(components{w.of}: {', '.join(comps)})")
    if ftype not in w.types:
        raise ctx.fail(node, where, f"field 'type': unknown fault type {ftype!r} "
                       f"(types{w.of}: {', '.join(w.types)})")
    if w.model is None:
        if ftype == "friction" and not str(target).startswith("wheel"):
            raise ctx.fail(node, where, f"field 'type': friction applies to wheel1..wheel3, "
                           f"not {target!r}")
        return
    listed = w.interface.component(target).fault_types
    if listed and ftype not in listed:
        raise ctx.fail(node, where, f"field 'type': {ftype} does not apply to {target} (its "
                       f"fault_types in {w.interface.source}: {', '.join(listed)})")


def _size_value(ctx: _Ctx, node: Any, where: str, field: str, ftype: str, value: Any
                ) -> float | None:
    if value is None:
        if ftype == "stuck":
            return None
        raise ctx.fail(node, where, f"field '{field}' is null: only stuck takes none "
                       "(frozen at the last value)")
    v = _number(ctx, node, where, field, value)
    if ftype in ("dropout", "noise") and v <= 0:
        what = "an outage length in s" if ftype == "dropout" else "a noise sigma"
        raise ctx.fail(node, where, f"field '{field}' must be > 0 ({what}), got {value!r}")
    return v


def _fault(target: str, ftype: str, start: float, end: float | None, size: float | None,
           params: tuple[tuple[str, Any], ...] = ()) -> InjectedFault:
    if ftype == "dropout":
        assert size is not None
        return InjectedFault(target, ftype, start, start + size, None, size, params)
    return InjectedFault(target, ftype, start, end, size, size, params)


def _params(ctx: _Ctx, node: Any, where: str, value: Any) -> tuple[tuple[str, Any], ...]:
    """``params:`` of a fault: extra scenario fault fields (model-driven simulator only)."""
    if value is None:
        return ()
    if ctx.w.model is None:
        raise ctx.fail(node, where, "field 'params' is for a model campaign (model:) only: the "
                       "probe simulator's faults take none")
    if not isinstance(value, Mapping):
        raise ctx.fail(node, where, "field 'params' must be a mapping of extra scenario fault "
                       "fields (e.g. {period_s: 4.0, duty: 0.25})")
    d = {str(k): v for k, v in value.items() if k != _LINE}
    own = sorted(set(d) & _OWN_FAULT_KEYS)
    if own:
        raise ctx.fail(node, where, f"field 'params' sets {own}: the campaign sets those "
                       "itself (target, type, onset, end, sizes)")
    return tuple(sorted(d.items()))


def scenario_fault(fault: str, f: InjectedFault) -> dict[str, Any]:
    """A run's fault as a model scenario fault (``fault`` is the component's fault symbol)."""
    d: dict[str, Any] = {"fault": fault, "type": f.type, "start": f.start_s}
    if f.end_s is not None:
        d["end"] = f.end_s
    if f.magnitude is not None:
        d["magnitude"] = f.magnitude
    d.update(dict(f.params))
    return d


def model_scenario_doc(base: Mapping[str, Any], run: RunSpec, interface: Any
                       ) -> dict[str, Any]:
    """The model scenario of a run: the base scenario's document (inputs, noise, rates...)
    with the run's duration, seed and faults (their components' fault symbols)."""
    faults = [scenario_fault(interface.component(f.target).fault, f) for f in run.faults]
    return {**base, "duration": run.duration_s, "seed": run.seed, "faults": faults}


@dataclass(frozen=True)
class _World:
    """What a campaign's targets, types and faults are checked against."""

    interface: Any
    types: tuple[str, ...]
    model: Path | None = None
    scenario: Path | None = None
    base: Mapping[str, Any] | None = None
    system: Any = None

    @property
    def of(self) -> str:
        return "" if self.model is None else f" of {self.interface.source}"

    def check(self, ctx: _Ctx, node: Any, where: str, duration: float,
              faults: Sequence[InjectedFault]) -> None:
        """Model campaigns: the faults through the simulator's own scenario validation."""
        if self.model is None:
            return
        from spacecraft_fdi.errors import FdiError
        from spacecraft_fdi.modelsim import check_scenario, model_scenario_from_dict

        assert self.base is not None
        doc = {**self.base, "duration": duration, "faults": [
            scenario_fault(self.interface.component(f.target).fault, f) for f in faults]}
        try:
            check_scenario(model_scenario_from_dict(doc, source=str(self.scenario)),
                           self.system)
        except (FdiError, ValueError) as exc:
            what = ", ".join(f"{f.target} {f.type} size {f.size}" for f in faults)
            msg = " ".join(str(exc).split())
            raise ctx.fail(node, where, f"{what}: refused by the model-driven simulator: "
                           f"{msg}") from None


def _probe_world() -> _World:
    return _World(packaged_interface(), FAULT_TYPES)


def _model_world(ctx: _Ctx, data: Any, top: Mapping[str, Any]) -> tuple[_World, Path | None]:
    """The world of a campaign with ``model:`` (and its interface file), else the probe's.

    The packaged probe model keeps the probe's closed-loop simulator (its thresholds are
    calibrated for it; the model-driven simulator runs it open loop)."""
    from spacecraft_fdi.errors import FdiError

    raw = top.get("model")
    if raw is None:
        for key in ("interface", "scenario"):
            if top.get(key) is not None:
                raise ctx.fail(data, "", f"field '{key}' needs 'model' (the model-driven "
                               "simulator); the probe simulator takes sim_config")
        return _probe_world(), None
    if not isinstance(raw, str) or not raw:
        raise ctx.fail(data, "", f"field 'model' must be a model file or a packaged model "
                       f"name, got {raw!r}")
    text = raw if ("/" in raw or raw.endswith((".yaml", ".yml"))) else f"models/{raw}.yaml"
    model_path = _file(ctx, data, "top level", "model", text)
    from spacecraft_fdi.fdi.calibration import is_packaged_probe

    if is_packaged_probe(model_path):
        for key in ("interface", "scenario"):
            if top.get(key) is not None:
                raise ctx.fail(data, "", f"field '{key}': the packaged probe model runs the "
                               "probe's closed-loop simulator (sim_config), which takes no "
                               f"{key}")
        return _probe_world(), None
    if top.get("sim_config") is not None:
        raise ctx.fail(data, "", "field 'sim_config' is the probe simulator's; a model "
                       "campaign is configured by its 'scenario'")
    from spacecraft_fdi.interface import interface_path_for, load_interface
    from spacecraft_fdi.model import load_model

    model = _parsed(ctx, data, "top level", "model", "a model file", load_model, model_path)
    if top.get("interface") is not None:
        if not isinstance(top["interface"], str):
            raise ctx.fail(data, "", "field 'interface' must be a file path")
        iface_path = _file(ctx, data, "top level", "interface", top["interface"])
    else:
        iface_path = interface_path_for(model_path)
        if not iface_path.is_file():
            raise ctx.fail(data, "", f"field 'interface': none given and no interface file "
                           f"beside the model ({iface_path})")
    iface = _parsed(ctx, data, "top level", "interface", "an interface of the model",
                    lambda p: load_interface(p, model=model), iface_path)
    from spacecraft_fdi.model.loader import strip_lines
    from spacecraft_fdi.modelsim import FAULT_TYPES as MODEL_TYPES
    from spacecraft_fdi.modelsim import check_scenario, compile_model, model_scenario_from_dict
    from spacecraft_fdi.modelsim.scenario import scenario_path_for

    sc_name = top.get("scenario", "nominal")
    if not isinstance(sc_name, str) or not sc_name:
        raise ctx.fail(data, "", f"field 'scenario' must be a model scenario file or name, "
                       f"got {sc_name!r}")
    given = Path(sc_name)
    cand = given if given.is_absolute() else ctx.base / given
    try:
        sc_path = (cand if cand.is_file() else scenario_path_for(model_path, sc_name)).resolve()
        base = strip_lines(read_yaml(sc_path, error=CampaignError))
        if not isinstance(base, dict):
            raise CampaignError(f"{sc_path}: a scenario must be a mapping")
        if base.get("faults"):
            raise CampaignError(f"{sc_path}: the base scenario has faults; a campaign's "
                                "faults come from its grid (give a fault-free scenario)")
        base = {k: v for k, v in base.items() if k not in ("faults", "description")}
        sc = model_scenario_from_dict(base, source=sc_path)
        system = compile_model(model.restrict(sc.level))
        check_scenario(sc, system)
    except (FdiError, ValueError) as exc:
        msg = " ".join(str(exc).split())
        raise ctx.fail(data, "top level", f"field 'scenario': {msg}") from None
    return _World(iface, tuple(MODEL_TYPES), model_path, sc_path, base, system), iface_path


def _config(ctx: _Ctx, raw: Any, where: str) -> FdiSetup:
    d = _keys(ctx, raw, where, _CONFIG, "name, arrs, thresholds")
    name = d.get("name")
    if not isinstance(name, str) or not name or not set(name) <= _NAME_CHARS:
        raise ctx.fail(raw, where, f"field 'name' must be a word of letters, digits, _-., "
                       f"got {name!r}")
    w = ctx.w
    arrs = d.get("arrs", "selection.yaml" if w.model is None else str(_beside(w.model)[0]))
    if not isinstance(arrs, str) or not arrs:
        raise ctx.fail(raw, where, f"field 'arrs' must be paper, complete, structural or a "
                       f"selection file, got {arrs!r}")
    if arrs not in ARR_MODES:
        path = _file(ctx, raw, where, "arrs", arrs)
        _check_selection(ctx, raw, where, path)
        arrs = str(path)
    thr = d.get("thresholds")
    if thr is not None:
        if not isinstance(thr, str):
            raise ctx.fail(raw, where, f"field 'thresholds' must be a file path, got {thr!r}")
        path = _file(ctx, raw, where, "thresholds", thr)
        from spacecraft_fdi.detection.thresholds import load_thresholds

        _parsed(ctx, raw, where, "thresholds", "a thresholds file", load_thresholds, path)
        thr = str(path)
    elif w.model is not None and _beside(w.model)[1] is not None:
        thr = str(_beside(w.model)[1])
    return _setup(ctx, name, arrs, thr)


def _setup(ctx: _Ctx, name: str, arrs: str, thresholds: str | None) -> FdiSetup:
    w = ctx.w
    if w.model is None:
        return FdiSetup(name=name, arrs=arrs, thresholds=thresholds)
    return FdiSetup(name=name, arrs=arrs, thresholds=thresholds, model=str(w.model),
                    interface=str(w.interface.path) if w.interface.path else None)


def _beside(model: Path) -> tuple[Path, Path | None]:
    """The selection and thresholds files beside a model (``FdiConfig.for_model``)."""
    from spacecraft_fdi.contract import FdiConfig

    cfg = FdiConfig.for_model(model)
    return Path(cfg.selection).resolve(), (None if cfg.thresholds is None
                                           else Path(cfg.thresholds).resolve())


def _parsed(ctx: _Ctx, node: Any, where: str, field: str, what: str, loader: Any,
            path: Path) -> Any:
    """``loader(path)``, its one-line error prefixed with the campaign file, entry and field."""
    from spacecraft_fdi.errors import FdiError

    try:
        return loader(path)
    except (FdiError, OSError, ValueError) as exc:
        msg = " ".join(str(exc).split())
        raise ctx.fail(node, where, f"field '{field}': not {what}: {msg}") from None


def _check_selection(ctx: _Ctx, node: Any, where: str, path: Path) -> None:
    """A selection file of the model the campaign's FDI runs (the packaged probe model),
    naming only equations of it."""
    from spacecraft_fdi.model.loader import load_model
    from spacecraft_fdi.resources import packaged_model_path
    from spacecraft_fdi.selection.file import load_selection

    sel = _parsed(ctx, node, where, "arrs", "a selection file", load_selection, path)
    model_file = packaged_model_path() if ctx.w.model is None else ctx.w.model
    same = False
    try:
        same = sel.model.is_file() and (os.path.samefile(sel.model, model_file)
                                        or sel.model.read_bytes() == model_file.read_bytes())
    except OSError:
        same = False
    if not same:
        raise ctx.fail(node, where, f"field 'arrs': {path}: a selection of the model "
                       f"{sel.model}, not of the campaign's model {model_file}")
    known = set(load_model(model_file).equation_ids)
    for arr in sel.arrs:
        bad = sorted(set(arr.equations) - known)
        if bad:
            raise ctx.fail(node, where, f"field 'arrs': {path}: {arr.id} names equation(s) "
                           f"{bad} that the model {model_file.name} does not have")


def _file(ctx: _Ctx, node: Any, where: str, field: str, text: str) -> Path:
    """A regular file, relative to the campaign file, else to the packaged ``config/``."""
    p = Path(text)
    for cand in ((p,) if p.is_absolute() else (ctx.base / p, config_path(text))):
        try:
            st = cand.stat()
        except (OSError, ValueError):
            continue
        if not stat.S_ISREG(st.st_mode):
            raise ctx.fail(node, where, f"field '{field}': {str(cand)!r} is not a regular file")
        return cand.resolve()
    raise ctx.fail(node, where, f"field '{field}': no such file {text!r} (relative to "
                   f"{ctx.base} or the packaged config/)")


@dataclass
class _Plan:
    """A validated entry, not yet expanded: its run count and simulated time are known."""

    where: str
    node: Any
    runs: int
    duration_s: float
    expand: Callable[[], Iterator[tuple[str, str, str, int, float, tuple[InjectedFault, ...]]]]


def _check_duration(ctx: _Ctx, node: Any, where: str, duration: float,
                    limits: CampaignLimits) -> None:
    if duration > limits.max_duration_s:
        raise ctx.fail(node, where or "top level", f"field 'duration' ({duration:g} s) exceeds "
                       f"the per-run bound {limits.max_duration_s:g} s (raise --max-duration "
                       "to run it)")


def _check_totals(ctx: _Ctx, data: Any, plans: Sequence[_Plan], limits: CampaignLimits
                  ) -> None:
    """Runs and simulated hours, from the plans' counts (nothing expanded yet)."""
    runs = sum(p.runs for p in plans)
    if runs > limits.max_runs:
        big = max(plans, key=lambda p: p.runs)
        raise ctx.fail(big.node, big.where, f"{big.runs} runs here, {runs} in the campaign: "
                       f"more than the bound of {limits.max_runs} runs (raise "
                       "--max-total-runs to run it)")
    hours = sum(p.runs * p.duration_s for p in plans) / 3600.0
    if hours > limits.max_hours:
        big = max(plans, key=lambda p: p.runs * p.duration_s)
        raise ctx.fail(big.node, big.where, f"{big.runs * big.duration_s / 3600:.4g} h "
                       f"simulated here, {hours:.4g} h in the campaign: more than the bound of "
                       f"{limits.max_hours:g} h (raise --max-total-hours to run it)")


def campaign_from_dict(data: Any, *, source: str | Path = "<memory>",
                       limits: CampaignLimits | None = None) -> Campaign:
    """Validate a parsed campaign document (``source`` names it in errors) within ``limits``
    (default :class:`CampaignLimits`): every entry is validated and counted first, the bounds
    checked, and only then are the runs expanded."""
    lim = CampaignLimits() if limits is None else limits
    ctx = _Ctx(source)
    top = _keys(ctx, data, "", _TOP, "a campaign: " + ", ".join(sorted(_TOP)))
    name = top.get("name", Path(str(source)).stem)
    if not isinstance(name, str) or not name:
        raise ctx.fail(data, "", f"field 'name' must be a string, got {name!r}")
    desc = top.get("description", "")
    if not isinstance(desc, str):
        raise ctx.fail(data, "", "field 'description' must be a string")
    if "duration" not in top:
        raise ctx.fail(data, "", "missing field 'duration' (s, of every fault run)")
    duration = _positive(ctx, data, "", "duration", top["duration"])
    _check_duration(ctx, data, "", duration, lim)
    seeds = _seeds(ctx, data, "top level", top["seeds"]) if "seeds" in top else (1,)
    onset = _onset(ctx, data, "top level", top["onset"]) if "onset" in top else (
        duration / 2, duration / 2)
    ctx.world, iface_path = _model_world(ctx, data, top)
    sim_config = None if ctx.w.scenario is None else str(ctx.w.scenario)
    if top.get("sim_config") is not None:
        if not isinstance(top["sim_config"], str):
            raise ctx.fail(data, "", "field 'sim_config' must be a file path")
        path = _file(ctx, data, "top level", "sim_config", top["sim_config"])
        from spacecraft_fdi.sim import load_sim_config

        _parsed(ctx, data, "top level", "sim_config", "a simulator configuration",
                load_sim_config, path)
        sim_config = str(path)

    raw_cfgs = top.get("configurations")
    if raw_cfgs is None:
        configs: tuple[FdiSetup, ...] = (_default_setup(ctx, data),)
    else:
        if not isinstance(raw_cfgs, list) or not raw_cfgs:
            raise ctx.fail(data, "", "field 'configurations' must be a non-empty list of "
                           "{name, arrs, thresholds}")
        configs = tuple(_config(ctx, c, f"configurations[{i}]") for i, c in enumerate(raw_cfgs))
        names = [c.name for c in configs]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ctx.fail(data, "configurations", f"field 'name' repeats {dup}")

    plans: list[_Plan] = []
    raw_faults = top.get("faults") or []
    if not isinstance(raw_faults, list):
        raise ctx.fail(data, "", "field 'faults' must be a list of grid entries")
    for i, raw in enumerate(raw_faults):
        plans.append(_fault_plan(ctx, raw, f"faults[{i}]", seeds, onset, duration, lim))

    raw_pairs = top.get("pairs") or []
    if not isinstance(raw_pairs, list):
        raise ctx.fail(data, "", "field 'pairs' must be a list of {faults: [a, b]}")
    for i, raw in enumerate(raw_pairs):
        plans.append(_pair_plan(ctx, raw, f"pairs[{i}]", seeds, onset, duration, lim))

    if top.get("nominal") is not None:
        plans.append(_nominal_plan(ctx, top["nominal"], duration, lim))
    if not plans or not sum(p.runs for p in plans):
        raise ctx.fail(data, "", "the campaign has no run (give faults, pairs or nominal)")
    _check_totals(ctx, data, plans, lim)

    runs: list[RunSpec] = []
    seen: dict[str, str] = {}
    for plan in plans:
        for rid, kind, size, seed, dur, faults in plan.expand():
            if rid in seen:
                raise ctx.fail(plan.node, plan.where, f"run {rid!r} repeats one of {seen[rid]}")
            seen[rid] = plan.where
            runs.append(RunSpec(len(runs), rid, kind, plan.where, size, seed, dur, faults))
    model = None if ctx.w.model is None else str(ctx.w.model)
    return Campaign(name=name, path=source if isinstance(source, Path) else None,
                    description=desc.strip(), sim_config=sim_config, configurations=configs,
                    runs=tuple(runs), model=model,
                    interface=None if iface_path is None else str(iface_path.resolve()))


def _default_setup(ctx: _Ctx, data: Any) -> FdiSetup:
    """The one configuration of a campaign that gives none: the model's online selection
    (the packaged one for the probe; the files beside a campaign's ``model``)."""
    w = ctx.w
    if w.model is None:
        return FdiSetup("selection", str(config_path("selection.yaml")))
    sel, thr = _beside(w.model)
    if not sel.is_file():
        raise ctx.fail(data, "", f"field 'configurations': none given and no selection "
                       f"beside the model ({sel}); give configurations")
    _check_selection(ctx, data, "configurations", sel)
    return _setup(ctx, "selection", str(sel), None if thr is None else str(thr))


def _entry_common(ctx: _Ctx, raw: Any, where: str, e: Mapping[str, Any], seeds: Sequence[int],
                  onset: tuple[float, float], duration: float, lim: CampaignLimits
                  ) -> tuple[Sequence[int], tuple[float, float], float]:
    e_seeds = _seeds(ctx, raw, where, e["seeds"]) if "seeds" in e else seeds
    e_onset = _onset(ctx, raw, where, e["onset"]) if "onset" in e else onset
    e_dur = _positive(ctx, raw, where, "duration", e["duration"]) if "duration" in e \
        else duration
    _check_duration(ctx, raw, where, e_dur, lim)
    return e_seeds, e_onset, e_dur


def _fault_plan(ctx: _Ctx, raw: Any, where: str, seeds: Sequence[int],
                onset: tuple[float, float], duration: float, lim: CampaignLimits) -> _Plan:
    e = _keys(ctx, raw, where, _ENTRY, "targets, type, sizes, seeds, onset, duration, end")
    for k in ("targets", "type"):
        if k not in e:
            raise ctx.fail(raw, where, f"missing field '{k}'")
    targets = e["targets"]
    if isinstance(targets, str):
        targets = [targets]
    if not isinstance(targets, list) or not targets:
        raise ctx.fail(raw, where, "field 'targets' must be a component or a list of them")
    ftype = e["type"]
    for t in targets:
        _target_type(ctx, raw, where, t, ftype)
    sizes = e.get("sizes")
    if sizes is None:
        if ftype != "stuck":
            raise ctx.fail(raw, where, f"missing field 'sizes' (label: value, required for "
                           f"{ftype})")
        sizes = {"last": None}
    if not isinstance(sizes, Mapping) or not [k for k in sizes if k != _LINE]:
        raise ctx.fail(raw, where, "field 'sizes' must be a mapping label: value "
                       "(e.g. {small: 1.0e-6, medium: 1.0e-5, large: 1.0e-4})")
    size_items = [(str(k), _size_value(ctx, raw, where, f"sizes.{k}", ftype, v))
                  for k, v in sizes.items() if k != _LINE]
    for label, _v in size_items:
        if not set(label) <= _NAME_CHARS:
            raise ctx.fail(raw, where, f"field 'sizes': label {label!r} must be a word")
    e_seeds, e_onset, e_dur = _entry_common(ctx, raw, where, e, seeds, onset, duration, lim)
    if e_onset[1] >= e_dur:
        raise ctx.fail(raw, where, f"field 'onset' ({e_onset[1]:g} s) must be before the "
                       f"end of the run (duration {e_dur:g} s)")
    rel_end = _positive(ctx, raw, where, "end", e["end"]) if e.get("end") is not None \
        else None
    params = _params(ctx, raw, where, e.get("params"))
    for t in targets:
        for _label, value in size_items:
            start = e_onset[0]
            ctx.w.check(ctx, raw, where, e_dur, [_fault(
                t, ftype, start, None if rel_end is None else start + rel_end, value, params)])

    def expand() -> Iterator[tuple[str, str, str, int, float, tuple[InjectedFault, ...]]]:
        for t in targets:
            for label, value in size_items:
                for seed in e_seeds:
                    rid = f"{where}/{t}/{ftype}/{label}/seed{seed}"
                    start = _draw_onset(e_onset, rid)
                    end = None if rel_end is None else start + rel_end
                    yield rid, "fault", label, seed, e_dur, (
                        _fault(t, ftype, start, end, value, params),)

    return _Plan(where, raw, len(targets) * len(size_items) * _count(e_seeds), e_dur, expand)


def _pair_plan(ctx: _Ctx, raw: Any, where: str, seeds: Sequence[int],
               onset: tuple[float, float], duration: float, lim: CampaignLimits) -> _Plan:
    e = _keys(ctx, raw, where, _PAIR, "faults, label, seeds, onset, duration")
    pf = e.get("faults")
    if not isinstance(pf, list) or len(pf) != 2:
        raise ctx.fail(raw, where, "field 'faults' must list exactly two faults")
    parts = []
    for j, f in enumerate(pf):
        fw = f"{where}.faults[{j}]"
        d = _keys(ctx, f, fw, _PAIR_FAULT, "target, type, size, delay")
        for k in ("target", "type"):
            if k not in d:
                raise ctx.fail(f, fw, f"missing field '{k}'")
        _target_type(ctx, f, fw, d["target"], d["type"])
        if "size" not in d and d["type"] != "stuck":
            raise ctx.fail(f, fw, f"missing field 'size' (required for {d['type']})")
        size = _size_value(ctx, f, fw, "size", d["type"], d.get("size"))
        delay = _number(ctx, f, fw, "delay", d.get("delay", 0.0))
        if delay < 0:
            raise ctx.fail(f, fw, f"field 'delay' must be >= 0 (s after the pair's onset), "
                           f"got {delay!r}")
        parts.append((d["target"], d["type"], size, delay, _params(ctx, f, fw, d.get("params"))))
    if parts[0][0] == parts[1][0]:
        raise ctx.fail(raw, where, f"field 'faults': both faults target {parts[0][0]}; a "
                       "pair is two faults in different components")
    label = e.get("label", "pair")
    if not isinstance(label, str) or not set(label) <= _NAME_CHARS:
        raise ctx.fail(raw, where, f"field 'label' must be a word, got {label!r}")
    e_seeds, e_onset, e_dur = _entry_common(ctx, raw, where, e, seeds, onset, duration, lim)
    if e_onset[1] + max(p[3] for p in parts) >= e_dur:
        raise ctx.fail(raw, where, "field 'onset': the second fault starts after the end of "
                       f"the run (duration {e_dur:g} s)")
    ctx.w.check(ctx, raw, where, e_dur, [_fault(t, ft, e_onset[0] + dl, None, sz, pp)
                                         for t, ft, sz, dl, pp in parts])
    pair_name = "+".join(f"{p[0]}.{p[1]}" for p in parts)

    def expand() -> Iterator[tuple[str, str, str, int, float, tuple[InjectedFault, ...]]]:
        for seed in e_seeds:
            rid = f"{where}/{pair_name}/{label}/seed{seed}"
            start = _draw_onset(e_onset, rid)
            faults = tuple(_fault(t, ft, start + dl, None, sz, pp)
                           for t, ft, sz, dl, pp in parts)
            yield rid, "pair", label, seed, e_dur, faults

    return _Plan(where, raw, _count(e_seeds), e_dur, expand)


def _nominal_plan(ctx: _Ctx, raw: Any, duration: float, lim: CampaignLimits) -> _Plan:
    where = "nominal"
    e = _keys(ctx, raw, where, _NOMINAL, "count, duration, first_seed or seeds")
    n_dur = _positive(ctx, raw, where, "duration", e["duration"]) if "duration" in e \
        else duration
    _check_duration(ctx, raw, where, n_dur, lim)
    if "seeds" in e:
        if "count" in e or "first_seed" in e:
            raise ctx.fail(raw, where, "give either 'seeds' or 'count' (+ 'first_seed')")
        n_seeds = _seeds(ctx, raw, where, e["seeds"])
    else:
        if "count" not in e:
            raise ctx.fail(raw, where, "missing field 'count' (number of nominal runs)")
        n_seeds = _seeds(ctx, raw, where, {"first": e.get("first_seed", 1000),
                                           "count": e["count"]})

    def expand() -> Iterator[tuple[str, str, str, int, float, tuple[InjectedFault, ...]]]:
        for seed in n_seeds:
            yield f"nominal/seed{seed}", "nominal", "", seed, n_dur, ()

    return _Plan(where, raw, _count(n_seeds), n_dur, expand)


def describe(c: Campaign) -> str:
    """One line: how many runs of each kind, records, nominal hours."""
    kinds: dict[str, int] = {}
    for r in c.runs:
        kinds[r.kind] = kinds.get(r.kind, 0) + 1
    parts = ", ".join(f"{n} {k}" for k, n in kinds.items())
    sim_s = sum(r.duration_s for r in c.runs)
    sim = f" (model {Path(c.model).name}, model-driven simulator)" if c.model else ""
    return (f"campaign {c.name}{sim}: {len(c.runs)} runs ({parts}) x {len(c.configurations)} "
            f"configurations ({', '.join(x.name for x in c.configurations)}) = "
            f"{len(c.runs) * len(c.configurations)} records; {sim_s / 3600:.1f} h simulated, "
            f"{c.nominal_hours:.1f} h nominal")


def seeds_of(runs: Sequence[RunSpec], kind: str) -> set[int]:
    """Distinct seeds of the runs of one kind."""
    return {r.seed for r in runs if r.kind == kind}
