# SPDX-License-Identifier: Apache-2.0
"""The selection file: which ARRs the online side evaluates (``config/selection.yaml``).

``spacecraft-fdi select`` writes it; ``fdi_node``, ``replay`` and ``calibrate`` read it. It is
self-contained: each selected ARR is stored with its equations, faults and known signals, so the
residuals are regenerated from the model file and these equation sets without rerunning the
analysis. Format (YAML)::

    model: models/deep_space_probe.yaml   # relative to the file's directory, or absolute
    level: system
    mode: paper                           # paper | complete | structural
    causality: null                       # structural mode: der | int | mixed
    solver: ilp
    criterion: strong                     # optional: directional | pairwise | strong
    optimal: true
    detection:                            # optional (strong): fast-detection check, per fault
      factor: 2.0                         # the best F/N of the full set and of the selection
      faults: {f_w1: {full: [ARR1, 2.58e5], selected: [ARR1, 2.58e5]}}
    arrs:
      - {id: ARR1, node: varpi1, equations: [C18, C21], faults: [f_w1], known: [ux, varpi1]}
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.model.loader import read_yaml
from spacecraft_fdi.resources import config_path

_KEYS = {"model", "level", "mode", "causality", "solver", "criterion", "optimal", "arrs", "note",
         "detection"}


def default_selection_path() -> Path:
    """``config/selection.yaml`` of the package."""
    return config_path("selection.yaml")


@dataclass(frozen=True)
class Selection:
    """A selected ARR set and where it came from.

    Attributes:
        model: The model file the ARRs refer to.
        level: Diagnosis level analysed.
        mode: Analysis mode that produced the ARRs.
        causality: Structural mode's causality, else ``None``.
        solver: Solver that selected them (``"all"`` for an unselected set).
        optimal: True only when the solver proved the selection minimal.
        arrs: The selected ARRs.
        criterion: Isolability criterion of the selection (``None``: not recorded, e.g. a
            hand-written set).
        detection: The fast-detection check's summary (``strong``; docs/selection.md): per
            fault ``{"full": [ARR, F/N], "selected": [ARR, F/N]}`` (plus ``unrated``: how many
            strong residuals had no F/N, when any) or ``{"given_up": why}``;
            ``None``: not recorded. Metadata only: the online side does not read it.
    """

    model: Path
    level: str
    mode: str
    causality: str | None
    solver: str
    optimal: bool
    arrs: tuple[Arr, ...]
    criterion: str | None = None
    detection: Mapping[str, Any] | None = field(default=None, compare=False)

    @property
    def selected(self) -> tuple[str, ...]:
        """Ids of the selected ARRs."""
        return tuple(a.id for a in self.arrs)


def write_selection(path: str | Path, selection: Selection) -> Path:
    """Write ``selection`` to ``path`` (model path stored relative to it when possible).

    Raises:
        ConfigError: the file cannot be written (full disk, no such directory...; names it).
    """
    out = Path(path)
    try:
        model = os.path.relpath(selection.model.resolve(), out.parent.resolve())
    except ValueError:
        model = str(selection.model.resolve())
    doc: dict[str, Any] = {
        "note": "written by spacecraft-fdi select; read by fdi_node, replay and calibrate",
        "model": model,
        "level": selection.level,
        "mode": selection.mode,
        "causality": selection.causality,
        "solver": selection.solver,
        **({"criterion": selection.criterion} if selection.criterion else {}),
        "optimal": bool(selection.optimal),
        **({"detection": dict(selection.detection)} if selection.detection else {}),
        "arrs": [
            {"id": a.id, "node": a.node, "equations": list(a.equations),
             "faults": list(a.faults), "known": list(a.known)}
            for a in selection.arrs
        ],
    }
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{out}: cannot write the selection file: {exc.strerror or exc}") \
            from None
    return out


def load_selection(path: str | Path | None = None) -> Selection:
    """Read a selection file (default ``config/selection.yaml``).

    Raises:
        ConfigError: unreadable file, missing or malformed field (named in the message).
    """
    file = default_selection_path() if path is None else Path(path)
    data = read_yaml(file, error=ConfigError)
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: a selection file must be a mapping")
    extra = set(data) - _KEYS - {"__line__"}
    if extra:
        raise ConfigError(f"{file}: unknown key(s) {sorted(extra)}")
    for key in ("model", "level", "mode", "arrs"):
        if key not in data:
            raise ConfigError(f"{file}: missing key '{key}'")
    model = Path(str(data["model"]))
    if not model.is_absolute():
        model = (file.parent / model).resolve()
    raw = data["arrs"]
    if not isinstance(raw, list) or not raw:
        raise ConfigError(f"{file}: 'arrs' must be a non-empty list")
    arrs = []
    for i, entry in enumerate(raw):
        if not isinstance(entry, dict) or not isinstance(entry.get("id"), str):
            raise ConfigError(f"{file}: arrs[{i}] must be a mapping with an 'id'")
        for key in ("equations", "faults"):
            value = entry.get(key)
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise ConfigError(f"{file}: arrs[{i}] ({entry['id']}): '{key}' must be a list "
                                  "of names")
        if not entry["equations"]:
            raise ConfigError(f"{file}: arrs[{i}] ({entry['id']}): 'equations' is empty")
        arrs.append(Arr(
            id=entry["id"],
            equations=tuple(entry["equations"]),
            faults=tuple(entry["faults"]),
            known=tuple(entry.get("known") or ()),
            node=entry.get("node"),
        ))
    ids = [a.id for a in arrs]
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        raise ConfigError(f"{file}: duplicate ARR id(s) {sorted(dup)}")
    return Selection(
        model=model,
        level=str(data["level"]),
        mode=str(data["mode"]),
        causality=data.get("causality"),
        solver=str(data.get("solver", "all")),
        optimal=bool(data.get("optimal", False)),
        arrs=tuple(arrs),
        criterion=None if data.get("criterion") is None else str(data["criterion"]),
        detection=data["detection"] if isinstance(data.get("detection"), dict) else None,
    )
