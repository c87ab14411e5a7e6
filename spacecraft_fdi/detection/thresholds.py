# SPDX-License-Identifier: Apache-2.0
"""Residual thresholds: the file format and the calibration method.

Method (``spacecraft-fdi calibrate``): run the compiled residuals over nominal recordings, drop
the filter warm-up and every INVALID/STALE tick, and set each residual's threshold to
``margin x max |r|`` over all recordings (default margin 1.5), but never below
``k_sigma x 1.4826 x MAD`` (robust spread; default 6), so a short calibration set cannot
give a threshold inside the noise. Thresholds belong to the filter settings they were measured
with, so the file stores those too and :class:`~spacecraft_fdi.fdi.core.FdiCore` uses them.

Residuals are matched by their *equation set* (not their id), so a threshold calibrated for
paper ARR4 {C1 C2 C3 C12 C21} serves any selection or mode that evaluates the same set.

File format (YAML)::

    note: ...
    method: "max(margin * max|r|, k_sigma * 1.4826 * MAD) over nominal recordings"
    eval_rate_hz: 10.0
    filter: {cutoff_hz: 0.1, leak_time_s: 200.0}     # optional kind: svf, integrator: leaky
    tests: [threshold, cusum, window]                 # optional: residual tests by name
    margin: 1.5
    k_sigma: 6.0
    recordings: [nominal seed 1, ...]
    residuals:
      - {id: ARR1, equations: [C18, C21], threshold: 1.2e-4, nominal_max: 8.0e-5,
         nominal_sigma: 2.0e-5, ticks: 59000}
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.model.loader import read_yaml, strip_lines
from spacecraft_fdi.resources import config_path


def default_thresholds_path() -> Path:
    """``config/thresholds.yaml`` of the package."""
    return config_path("thresholds.yaml")


@dataclass(frozen=True)
class ThresholdEntry:
    """One residual's threshold and the nominal statistics it came from."""

    id: str
    equations: tuple[str, ...]
    threshold: float
    nominal_max: float = float("nan")
    nominal_sigma: float = float("nan")
    ticks: int = 0
    sequential: Mapping[str, Any] | None = None
    """Sequential-test parameters (:func:`~spacecraft_fdi.detection.sequential.calibrate_sequential`
    keys); ``None``: not calibrated (the residual runs the threshold test only)."""


@dataclass(frozen=True)
class Thresholds:
    """A thresholds file.

    Attributes:
        entries: One per residual.
        eval_rate_hz: Evaluation rate they were calibrated at (Hz).
        cutoff_hz: SVF cutoff they were calibrated with (Hz).
        leak_time_s: Leaky-integrator time constant (s).
        margin: Multiplier on the nominal maximum.
        k_sigma: Floor in robust standard deviations.
        recordings: What was calibrated on.
        path: The file (``None`` in memory).
    """

    entries: tuple[ThresholdEntry, ...]
    eval_rate_hz: float
    cutoff_hz: float
    leak_time_s: float
    margin: float = 1.5
    k_sigma: float = 6.0
    recordings: tuple[str, ...] = ()
    path: Path | None = field(default=None, compare=False)
    sequential: Mapping[str, Any] | None = None
    """The ``sequential:`` settings the entries were calibrated with (``SequentialSettings``
    fields), ``None`` in files without sequential calibration."""
    monitors: Mapping[str, Any] | None = None
    """The ``monitors:`` section: calibrated signal-level monitor settings
    (:func:`~spacecraft_fdi.detection.monitors.settings_to_dict`), ``None`` if absent."""
    filter_kind: str = "svf"
    """``filter.kind``: the registered state-variable filter the thresholds were calibrated
    with (``residuals/filters.py``)."""
    integrator: str = "leaky"
    """``filter.integrator``: the registered integrator they were calibrated with."""
    tests: tuple[tuple[str, Mapping[str, Any]], ...] | None = None
    """The ``tests:`` section: the residual tests to run, by registered name, with their
    options (``detection/extensions.py``); ``None``: the default ones."""

    def entry(self, equations: Sequence[str]) -> ThresholdEntry | None:
        """The entry of the residual with this equation set, or ``None``."""
        want = frozenset(equations)
        for e in self.entries:
            if frozenset(e.equations) == want:
                return e
        return None

    def lookup(self, equations: Sequence[str], residual_id: str = "?") -> float:
        """Threshold of the residual with this equation set.

        Raises:
            ConfigError: no entry for it (the message lists the file and the sets it has).
        """
        want = frozenset(equations)
        for e in self.entries:
            if frozenset(e.equations) == want:
                return e.threshold
        where = self.path or "<thresholds>"
        have = "; ".join(f"{e.id} {{{' '.join(e.equations)}}}" for e in self.entries)
        raise ConfigError(f"{where}: no threshold for residual {residual_id} "
                          f"{{{' '.join(sorted(want))}}} (calibrate it: spacecraft-fdi calibrate"
                          f" ...; the file has: {have})")

    def merged(self, other: Thresholds) -> Thresholds:
        """Entries of ``other`` replace same-equation entries of ``self``."""
        sets = {frozenset(e.equations) for e in other.entries}
        keep = tuple(e for e in self.entries if frozenset(e.equations) not in sets)
        seq = other.sequential if other.sequential is not None else self.sequential
        if self.sequential is not None and other.sequential is not None and \
                dict(self.sequential) != dict(other.sequential):
            # kept entries were calibrated with other block/window settings: drop them
            keep = tuple(dataclasses.replace(e, sequential=None) for e in keep)
        return Thresholds(entries=keep + other.entries, eval_rate_hz=other.eval_rate_hz,
                          cutoff_hz=other.cutoff_hz, leak_time_s=other.leak_time_s,
                          margin=other.margin, k_sigma=other.k_sigma,
                          recordings=tuple(dict.fromkeys(self.recordings + other.recordings)),
                          sequential=seq,
                          monitors=other.monitors or self.monitors,
                          filter_kind=other.filter_kind, integrator=other.integrator,
                          tests=other.tests if other.tests is not None else self.tests)


def calibrate_thresholds(ids: Sequence[str], equations: Sequence[Sequence[str]],
                         residuals: Sequence[np.ndarray], *, eval_rate_hz: float,
                         cutoff_hz: float, leak_time_s: float, margin: float = 1.5,
                         k_sigma: float = 6.0, recordings: Sequence[str] = ()) -> Thresholds:
    """Thresholds from nominal residual samples (``residuals[i]``: valid samples of ``ids[i]``).

    Raises:
        ConfigError: bad margin/k_sigma or a residual without a single valid sample.
    """
    if not (margin >= 1.0 and math.isfinite(margin)):
        raise ConfigError(f"calibrate: margin must be >= 1, got {margin!r}")
    if not (k_sigma > 0 and math.isfinite(k_sigma)):
        raise ConfigError(f"calibrate: k_sigma must be positive, got {k_sigma!r}")
    entries = []
    for rid, eqs, vals in zip(ids, equations, residuals, strict=True):
        v = np.asarray(vals, dtype=float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            raise ConfigError(f"calibrate: residual {rid} has no valid nominal sample "
                              "(recordings too short for the filter warm-up, or inputs missing)")
        peak = float(np.max(np.abs(v)))
        sigma = float(1.4826 * np.median(np.abs(v - np.median(v))))
        thr = max(margin * peak, k_sigma * sigma)
        if thr <= 0:
            thr = float(np.finfo(float).tiny)
        entries.append(ThresholdEntry(id=rid, equations=tuple(eqs), threshold=float(f"{thr:.6g}"),
                                      nominal_max=float(f"{peak:.6g}"),
                                      nominal_sigma=float(f"{sigma:.6g}"), ticks=int(v.size)))
    return Thresholds(entries=tuple(entries), eval_rate_hz=float(eval_rate_hz),
                      cutoff_hz=float(cutoff_hz), leak_time_s=float(leak_time_s),
                      margin=float(margin), k_sigma=float(k_sigma),
                      recordings=tuple(recordings))


def write_thresholds(path: str | Path, thresholds: Thresholds) -> Path:
    """Write a thresholds file (format in the module docstring)."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    doc: dict[str, Any] = {
        "note": "written by spacecraft-fdi calibrate; read by fdi_node and replay",
        "method": "threshold = max(margin * max|r|, k_sigma * 1.4826 * MAD(r)) over the valid "
                  "ticks (after filter warm-up) of the nominal recordings",
        "eval_rate_hz": thresholds.eval_rate_hz,
        "filter": {"cutoff_hz": thresholds.cutoff_hz, "leak_time_s": thresholds.leak_time_s,
                   "order": 3,
                   **({"kind": thresholds.filter_kind} if thresholds.filter_kind != "svf"
                      else {}),
                   **({"integrator": thresholds.integrator}
                      if thresholds.integrator != "leaky" else {})},
        "margin": thresholds.margin,
        "k_sigma": thresholds.k_sigma,
        "recordings": list(thresholds.recordings),
        "residuals": [
            {"id": e.id, "equations": list(e.equations), "threshold": e.threshold,
             "nominal_max": e.nominal_max, "nominal_sigma": e.nominal_sigma, "ticks": e.ticks,
             **({"sequential": dict(e.sequential)} if e.sequential else {})}
            for e in thresholds.entries
        ],
    }
    if thresholds.tests is not None:
        doc["tests"] = [{"name": n, **dict(o)} if o else n for n, o in thresholds.tests]
    if thresholds.sequential:
        doc["sequential"] = dict(thresholds.sequential)
    if thresholds.monitors:
        doc["monitors"] = dict(thresholds.monitors)
    out.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100),
                   encoding="utf-8")
    return out


def load_thresholds(path: str | Path | None = None) -> Thresholds:
    """Read a thresholds file (default ``config/thresholds.yaml``).

    Raises:
        ConfigError: unreadable, missing key, or a non-positive / non-finite threshold (named).
    """
    file = default_thresholds_path() if path is None else Path(path)
    raw = read_yaml(file, error=ConfigError)
    if not isinstance(raw, dict):
        raise ConfigError(f"{file}: a thresholds file must be a mapping")
    data = strip_lines(raw)
    for key in ("eval_rate_hz", "filter", "residuals"):
        if key not in data:
            raise ConfigError(f"{file}: missing key '{key}'")
    filt = data["filter"]
    if not isinstance(filt, Mapping):
        raise ConfigError(f"{file}: 'filter' must be a mapping with cutoff_hz, leak_time_s")
    nums: dict[str, float] = {}
    for name, value in (("eval_rate_hz", data["eval_rate_hz"]),
                        ("filter.cutoff_hz", filt.get("cutoff_hz")),
                        ("filter.leak_time_s", filt.get("leak_time_s"))):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value) or value <= 0:
            raise ConfigError(f"{file}: '{name}' must be a positive number, got {value!r}")
        nums[name] = float(value)
    kinds = {}
    for key, default in (("kind", "svf"), ("integrator", "leaky")):
        v = filt.get(key, default)
        if not isinstance(v, str) or not v:
            raise ConfigError(f"{file}: 'filter.{key}' must be a registered name, got {v!r}")
        kinds[key] = v
    tests = None
    if data.get("tests") is not None:
        from spacecraft_fdi.detection.extensions import parse_entries

        tests = parse_entries(data["tests"], where=f"{file}: tests")
    entries = []
    items = data["residuals"]
    if not isinstance(items, list) or not items:
        raise ConfigError(f"{file}: 'residuals' must be a non-empty list")
    for i, item in enumerate(items):
        if not isinstance(item, Mapping):
            raise ConfigError(f"{file}: residuals[{i}] must be a mapping")
        rid = item.get("id", f"#{i}")
        eqs = item.get("equations")
        if not isinstance(eqs, list) or not eqs or not all(isinstance(e, str) for e in eqs):
            raise ConfigError(f"{file}: residuals[{i}] ({rid}): 'equations' must be a non-empty "
                              "list of equation ids")
        thr = item.get("threshold")
        if isinstance(thr, bool) or not isinstance(thr, (int, float)) or \
                not math.isfinite(thr) or thr <= 0:
            raise ConfigError(f"{file}: residuals[{i}] ({rid}): 'threshold' must be a positive "
                              f"finite number, got {thr!r}")
        for key in ("nominal_max", "nominal_sigma"):
            v = item.get(key, float("nan"))
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"{file}: residuals[{i}] ({rid}): '{key}' must be a number, "
                                  f"got {v!r}")
        ticks = item.get("ticks", 0)
        if isinstance(ticks, bool) or not isinstance(ticks, int) or ticks < 0:
            raise ConfigError(f"{file}: residuals[{i}] ({rid}): 'ticks' must be an integer "
                              f">= 0, got {ticks!r}")
        entries.append(ThresholdEntry(
            id=str(rid), equations=tuple(eqs), threshold=float(thr),
            nominal_max=float(item.get("nominal_max", float("nan"))),
            nominal_sigma=float(item.get("nominal_sigma", float("nan"))),
            ticks=int(item.get("ticks", 0)),
            sequential=_sequential_entry(item.get("sequential"),
                                         f"{file}: residuals[{i}] ({rid})")))
    seq = data.get("sequential")
    if seq is not None:
        from spacecraft_fdi.detection.sequential import SequentialSettings

        if not isinstance(seq, Mapping) or set(seq) - set(SequentialSettings.__dataclass_fields__):
            raise ConfigError(f"{file}: 'sequential' must be a mapping with keys "
                              f"{', '.join(SequentialSettings.__dataclass_fields__)}")
        try:
            SequentialSettings(**seq)
        except ConfigError as exc:
            raise ConfigError(f"{file}: {exc}") from None
    mon = data.get("monitors")
    if mon is not None:
        from spacecraft_fdi.detection.monitors import settings_from_dict

        settings_from_dict(mon, source=str(file))   # validate now: errors name the file
    return Thresholds(entries=tuple(entries), eval_rate_hz=nums["eval_rate_hz"],
                      cutoff_hz=nums["filter.cutoff_hz"], leak_time_s=nums["filter.leak_time_s"],
                      margin=float(data.get("margin", 1.5)), k_sigma=float(data.get("k_sigma", 6)),
                      recordings=tuple(str(r) for r in data.get("recordings") or ()), path=file,
                      sequential=dict(seq) if seq is not None else None,
                      monitors=dict(mon) if mon is not None else None,
                      filter_kind=kinds["kind"], integrator=kinds["integrator"], tests=tests)


_SEQ_KEYS = ("block_mean", "block_sigma", "cusum_sigma", "cusum_k", "cusum_h", "window_sigma",
             "window_limit", "blocks")


def _sequential_entry(raw: Any, where: str) -> Mapping[str, Any] | None:
    """Validate a residual's ``sequential`` mapping (numbers; window keys may be null)."""
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{where}: 'sequential' must be a mapping")
    unknown = sorted(set(raw) - set(_SEQ_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown} in 'sequential' "
                          f"(expected {', '.join(_SEQ_KEYS)})")
    for key in ("block_mean", "block_sigma", "cusum_sigma", "cusum_k", "cusum_h"):
        v = raw.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"{where}: sequential.{key} must be a finite number, got {v!r}")
    for key in ("cusum_sigma", "cusum_k", "cusum_h"):
        if raw[key] <= 0:
            raise ConfigError(f"{where}: sequential.{key} must be positive, got {raw[key]!r}")
    for key in ("window_sigma", "window_limit"):
        v = raw.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                              or not math.isfinite(v) or v <= 0):
            raise ConfigError(f"{where}: sequential.{key} must be a positive number or null, "
                              f"got {v!r}")
    return dict(raw)
