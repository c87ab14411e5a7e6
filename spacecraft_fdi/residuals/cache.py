# SPDX-License-Identifier: Apache-2.0
"""On-disk cache of everything ``build_pipeline`` derives with sympy.

Deriving the residuals of the packaged configuration (``generate``: solve, substitute; the
fault sensitivities and sensor hypotheses; ``compile``: lambdify, the Hessian bounds of the
adaptive thresholds; the estimator's fault responses) takes about 2 s and needs sympy (about
0.2 s to import, 60 MB resident). None of it depends on anything but its inputs, so
:func:`derive_residuals` stores the result once and later processes (each ``fdi_node``,
``replay``, campaign worker) load it in milliseconds without importing sympy or scipy.

What is stored (JSON, plain data only; never a pickle, a lambdified function or source code:
nothing read from the cache is ever compiled or executed):

* the model's summary (name, parameters, signal classes, faults, levels), so that a
  :class:`CachedModel` stands in for the parsed model until something needs its equations;
* per residual its id and known signals (the stream check runs on every start);
* the compiled bank as ``ResidualBank.to_state()`` (``residuals/compile.py``): filter
  matrices, transfer functions, index tables and every evaluator as a block of expression
  trees in the closed grammar of ``residuals/program.py``. At load each block is validated
  against the grammar and the evaluator built from it by the same code a fresh compile runs
  on the tree it has just made: the outputs are bit-for-bit identical with and without the
  cache (floats are written by ``repr``, which reads back exactly). A block outside the
  grammar makes the entry corrupt: counted, deleted, rebuilt;
* the signature, the sensitivity classes, the fault list with the sensor hypotheses and the
  estimator's fault responses.

Key: the SHA-256 of the model file's bytes, the ARRs (id, equations, faults), the evaluation
rate, the :class:`FilterSpec`, the interface's units (fault, measured signal: they decide the
sensor hypotheses), the package version, :data:`GENERATOR_VERSION`, the installs of sympy,
scipy and numpy (:func:`installed_identity`: their ``__init__`` file's path, size and time,
not imported; another version is another file), the Python version and a SHA-256 of the
source files of the deriving modules (:data:`_DERIVING`). Any change gives a new entry.
Bump :data:`GENERATOR_VERSION` with any change to residual generation, compilation,
sensitivity or estimation code. The model file is read once (:func:`load_model_cached`):
its key and the model the residuals are derived from come from the same bytes, so a file
edited during a cold start cannot store the old text's residuals under the new text's key;
:func:`model_sha256` knows only models parsed that way (any other is not cached).

Where, trust, integrity (``spacecraft_fdi/diskcache.py``, the model-agnostic layer):
``$SPACECRAFT_FDI_CACHE``, else ``$XDG_CACHE_HOME/spacecraft_fdi``, else
``~/.cache/spacecraft_fdi``; ``off`` disables it. A directory (or entry) not owned by the
user, or group/world-writable, is not used at all (one :class:`CacheWarning`; the process
derives everything itself). Entries are written atomically and start with the SHA-256 of
their payload: a truncated, corrupt or edited entry is counted, deleted and rebuilt. A
directory that cannot be created or written disables writing with a counted
:class:`CacheWarning`; it never fails the caller.

``spacecraft-fdi residuals --cache-info`` / ``--clear-cache`` show and clear it.
"""

from __future__ import annotations

import hashlib
import os
import sys
import weakref
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, cast

from spacecraft_fdi import diskcache
from spacecraft_fdi.diskcache import (
    ENV_VAR,
    STATS,
    CacheStats,
    CacheWarning,
    cache_dir,
    clear_cache,
)
from spacecraft_fdi.errors import ConfigError, ResidualError
from spacecraft_fdi.model.model import SignalNames
from spacecraft_fdi.residuals.compile import FilterSpec, ResidualBank

if TYPE_CHECKING:
    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.model.model import Model
    from spacecraft_fdi.residuals.generate import Residual

GENERATOR_VERSION = 4
"""Bump with any change to how residuals are generated, compiled or classified (2: the
evaluators are stored as programs of expression trees, ``residuals/program.py``; 3:
integrated states, ``ode`` blocks)."""


def cache_info() -> dict[str, Any]:
    """Directory, entries (kind -> count), total bytes and this process's counters
    (:func:`spacecraft_fdi.diskcache.cache_info`, with :data:`GENERATOR_VERSION`)."""
    return diskcache.cache_info(generator_version=GENERATOR_VERSION)


def _read(kind: str, key: Mapping[str, Any]) -> dict[str, Any] | None:
    return diskcache.read_entry(kind, key)


def _write(kind: str, key: Mapping[str, Any], payload: dict[str, Any]) -> bool:
    return diskcache.write_entry(kind, key, payload)


def _refuse(kind: str, key: Mapping[str, Any]) -> None:
    diskcache.refuse_entry(kind, key)


def installed_identity(module: str) -> list[Any]:
    """What tells one install of a top-level package from another, without importing it: the
    path, size and modification time (ns) of its ``__init__`` file, found by
    ``importlib.util.find_spec``. Installing any other version (pip, apt, conda) rewrites
    that file, so the identity changes with the version; ``["?"]`` when it is not installed.
    (``importlib.metadata.version`` tells the version itself, but its import and lookups
    take about 45 ms of every process start: the node's and the replay's.)"""
    import importlib.util

    try:
        spec = importlib.util.find_spec(module)
        origin = spec.origin if spec is not None else None
        if origin is None:
            return ["?"]
        st = os.stat(origin)
    except (ImportError, ValueError, OSError):  # pragma: no cover - a broken install
        return ["?"]
    return [origin, st.st_size, st.st_mtime_ns]


@lru_cache(maxsize=1)
def _version_key() -> tuple[tuple[str, Any], ...]:
    from spacecraft_fdi.resources import package_version

    out: list[tuple[str, Any]] = [("generator", GENERATOR_VERSION), ("package", package_version())]
    for dist in ("sympy", "scipy", "numpy"):
        out.append((dist, installed_identity(dist)))
    out.append(("python", list(sys.version_info[:2])))
    out.append(("sources", _source_digest()))
    return tuple(out)


_DERIVING = ("residuals/generate.py", "residuals/compile.py", "residuals/program.py",
             "residuals/cache.py", "model/functions.py", "model/tables.py",
             "detection/isolation.py", "detection/monitors.py", "fdi/estimation.py",
             "fdi/pipeline.py", "model/expr.py", "model/loader.py", "model/model.py")
"""The modules whose code decides what is derived (read, not imported, for the key)."""


def _source_digest() -> str:
    """SHA-256 over the deriving modules' source files: an edited generator invalidates the
    cache even when nobody bumped :data:`GENERATOR_VERSION` (a working tree under
    development); an installed package changes them only with its version."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for rel in _DERIVING:
        try:
            h.update(rel.encode() + b"\0" + (root / rel).read_bytes() + b"\0")
        except OSError:
            h.update(rel.encode() + b"\0?\0")
    return h.hexdigest()


def _versions() -> dict[str, Any]:
    return dict(_version_key())


def cached_values(kind: str, key: Mapping[str, Any], compute: Callable[[], Sequence[float]]
                  ) -> tuple[float, ...]:
    """Numbers ``compute()`` returns for ``key``, from the cache when it holds them: for
    constants that are costly only for the modules they import (the channel monitors' noise
    bounds need ``scipy.stats``, about 1 s to import)."""
    full = {**key, **_versions()}
    hit = _read(kind, full)
    if hit is not None:
        try:
            vals = tuple(float(v) for v in hit["values"])
            STATS.hits += 1
            return vals
        except (KeyError, TypeError, ValueError):
            _refuse(kind, full)
    vals = tuple(float(v) for v in compute())
    _write(kind, full, {"values": list(vals)})
    return vals


# -- the model --------------------------------------------------------------------------------
_SUMMARY = ("name", "parameters", "unknown", "measured", "inputs", "faults", "levels",
            "default_level")


class CachedModel(SignalNames):
    """Stands in for a :class:`~spacecraft_fdi.model.model.Model` loaded from a file whose
    content the cache has seen: it has the model's name, path, parameters, signal classes,
    faults and levels (and ``known``, ``signals``, ``source``); anything else (equations,
    ``restrict``, ...) parses the file on first use (:meth:`full`, sympy) and delegates."""

    level = "full"

    def __init__(self, summary: Mapping[str, Any], path: Path, sha256: str) -> None:
        self.name: str = str(summary["name"])
        self.path: Path = path
        self.sha256 = sha256
        self.parameters: Mapping[str, float] = MappingProxyType(
            {str(k): float(v) for k, v in summary["parameters"].items()})
        self.unknown: tuple[str, ...] = tuple(summary["unknown"])
        self.measured: tuple[str, ...] = tuple(summary["measured"])
        self.inputs: tuple[str, ...] = tuple(summary["inputs"])
        self.faults: tuple[str, ...] = tuple(summary["faults"])
        self.levels: Mapping[str, tuple[str, ...]] = MappingProxyType(
            {str(k): tuple(v) for k, v in summary["levels"].items()})
        self.default_level: str = str(summary["default_level"])
        self._full: Model | None = None

    @property
    def source(self) -> str:
        return str(self.path)

    def full(self) -> Model:
        """The parsed model (imports sympy): parsed from bytes read once and checked against
        the SHA-256 the cache knew.

        Raises:
            ResidualError: the file no longer holds those bytes.
        """
        if self._full is None:
            from spacecraft_fdi.model.loader import load_model_bytes, read_bytes

            data = read_bytes(self.path)
            if hashlib.sha256(data).hexdigest() != self.sha256:
                raise ResidualError(f"{self.path}: the model file changed while in use; "
                                    "restart to use the new model")
            m = load_model_bytes(data, self.path)
            _remember(m, self.sha256)
            self._full = m
        return self._full

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.full(), name)

    def __repr__(self) -> str:
        return f"CachedModel({self.name!r}, {str(self.path)!r})"


_PARSED: dict[int, tuple[weakref.ref[Model], str]] = {}
"""id(model) -> (the model, SHA-256 of the bytes it was parsed from), for models parsed by
:func:`load_model_cached` (a frozen dataclass: the digest is kept beside it, not on it)."""


def _remember(model: Model, sha: str) -> None:
    key = id(model)
    _PARSED[key] = (weakref.ref(model, lambda _r: _PARSED.pop(key, None)), sha)


def _summary(model: Model) -> dict[str, Any]:
    return {"name": model.name, "parameters": dict(model.parameters),
            "unknown": list(model.unknown), "measured": list(model.measured),
            "inputs": list(model.inputs), "faults": list(model.faults),
            "levels": {k: list(v) for k, v in model.levels.items()},
            "default_level": model.default_level}


def load_model_cached(path: str | Path | None = None) -> Model:
    """:func:`~spacecraft_fdi.model.loader.load_model`, or a :class:`CachedModel` when the
    cache holds a summary of a file with these exact bytes (the file was parsed and validated
    before).

    Raises:
        ModelError: as ``load_model`` (a file that cannot be read is parsed, which says why).
    """
    from spacecraft_fdi.model.loader import read_bytes
    from spacecraft_fdi.resources import packaged_model_path

    file = packaged_model_path() if path is None else Path(path)
    data = read_bytes(file)         # read once: the key and the model come from these bytes
    sha = hashlib.sha256(data).hexdigest()
    key = {"model_sha256": sha, **_versions()}
    hit = _read("model", key)
    if hit is not None:
        try:
            return cast("Model", CachedModel(hit["summary"], file, sha))
        except (KeyError, TypeError, ValueError, AttributeError):
            _refuse("model", key)
    from spacecraft_fdi.model.loader import load_model_bytes

    model = load_model_bytes(data, file)
    _remember(model, sha)
    _write("model", key, {"summary": _summary(model)})
    return model


def model_sha256(model: Model) -> str | None:
    """SHA-256 of the bytes ``model`` was parsed from, for a model :func:`load_model_cached`
    returned (``None`` for any other: built in memory, restricted, or loaded elsewhere, whose
    bytes are not known: hashing its file now could name another text, so it is not cached)."""
    if isinstance(model, CachedModel):
        return model.sha256
    entry = _PARSED.get(id(model))
    if entry is None or entry[0]() is not model:
        return None
    return entry[1]


# -- the derivation -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Derived:
    """Everything ``build_pipeline`` derives from the model and the ARRs.

    Attributes:
        model: The model (a :class:`CachedModel` when it came from the cache).
        residuals: The generated residuals (on a cache hit a lazy sequence that derives them,
            with sympy, on first access: the report and calibration read them, the core not).
        bank: The compiled residual bank.
        signature: Residual id -> faults it responds to (sensor hypotheses included).
        sensitivity: (residual id, fault) -> sensitivity class.
        faults: The faults of the signature columns, model faults first.
        sensor_residuals: Sensor hypothesis -> per residual its rewritten form or ``None``
            (lazy on a cache hit, like ``residuals``).
        response: Estimator fault responses: residual id -> fault -> (class, coefficient).
        cache: ``hit``, ``miss`` (derived and stored) or ``off`` (derived, not stored).
    """

    model: Model
    residuals: Sequence[Residual]
    bank: ResidualBank
    signature: dict[str, tuple[str, ...]]
    sensitivity: dict[tuple[str, str], str]
    faults: tuple[str, ...]
    sensor_residuals: Mapping[str, Sequence[Any]]
    response: dict[str, dict[str, tuple[str, float]]]
    known: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    cache: str = "off"


class _LazyResiduals(Sequence["Residual"]):
    """The residuals of a cached derivation, generated (sympy) on first access."""

    def __init__(self, model: Model, arrs: Sequence[Arr]) -> None:
        self._model = model
        self._arrs = tuple(arrs)
        self._items: tuple[Residual, ...] | None = None

    def _load(self) -> tuple[Residual, ...]:
        if self._items is None:
            from spacecraft_fdi.residuals.generate import generate_residuals

            full = self._model.full() if isinstance(self._model, CachedModel) else self._model
            self._items = generate_residuals(full, self._arrs)
        return self._items

    def __len__(self) -> int:
        return len(self._arrs)

    def __getitem__(self, i: Any) -> Any:
        return self._load()[i]

    def __iter__(self) -> Iterator[Residual]:
        return iter(self._load())


class _LazySensor(Mapping[str, Sequence[Any]]):
    """Sensor hypothesis -> rewritten residuals, derived (sympy) on first item access."""

    def __init__(self, names: Sequence[str], residuals: _LazyResiduals, arrs: Sequence[Arr],
                 signature: Mapping[str, Sequence[str]], units: Sequence[tuple[str, str]]
                 ) -> None:
        self._names = tuple(names)
        self._args = (residuals, tuple(arrs), signature, tuple(units))
        self._items: dict[str, Sequence[Any]] | None = None

    def __getitem__(self, key: str) -> Sequence[Any]:
        if key not in self._names:
            raise KeyError(key)
        if self._items is None:
            residuals, arrs, signature, units = self._args
            model = residuals._model
            full = model.full() if isinstance(model, CachedModel) else model
            # the signature without the hypotheses, as when they were first derived
            base = {a: tuple(f for f in fs if f in full.faults) for a, fs in signature.items()}
            sensor = _sensor_hypotheses(full, arrs, tuple(residuals), base, units)
            self._items = {p: shifted for p, (_f, _s, shifted) in sensor.items()}
        return self._items[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


def _sensor_hypotheses(model: Model, arrs: Sequence[Arr], residuals: Sequence[Residual],
                       signature: Mapping[str, Sequence[str]],
                       units: Sequence[tuple[str, str]]) -> dict[str, Any]:
    from spacecraft_fdi.fdi import pipeline

    return pipeline.sensor_hypotheses(model, arrs, residuals, signature, units)


def _arr_key(arrs: Sequence[Arr]) -> list[Any]:
    return [[a.id, list(a.equations), list(a.faults)] for a in arrs]


def _check_streams(model: Model, known: Mapping[str, Sequence[str]], carried: set[str],
                   where: str) -> None:
    for rid, names in known.items():
        missing = [s for s in names if s not in carried]
        if missing:
            raise ConfigError(f"{model.source}: residual {rid} reads {missing}, which no stream "
                              f"of {where} carries")


def derive_residuals(model: Model, arrs: Sequence[Arr], *, rate_hz: float, spec: FilterSpec,
                     carried: Sequence[str], units: Sequence[tuple[str, str]],
                     streams_source: str = "the interface") -> Derived:
    """Everything ``build_pipeline`` derives with sympy, from the cache when it holds it.

    Args:
        model: The model (:func:`load_model_cached` or a parsed one).
        arrs: The ARRs, in order.
        rate_hz: Evaluation rate (Hz).
        spec: Filter settings.
        carried: Model signals the streams carry (every residual's known signals must be).
        units: The interface's units as (fault, measured signal), for the sensor hypotheses.
        streams_source: The interface's name, for the error message.

    Raises:
        ConfigError: a residual reads a signal no stream carries.
        ResidualError: as generation/compilation.
    """
    arrs = tuple(arrs)
    sha = model_sha256(model)
    key: dict[str, Any] | None = None
    if sha is not None:
        key = {"model_sha256": sha, "arrs": _arr_key(arrs), "rate_hz": float(rate_hz),
               "spec": [spec.cutoff_hz, spec.leak_time_s, spec.warmup_factor, spec.order],
               "units": [list(u) for u in units], **_versions()}
        hit = _read("residuals", key)
        if hit is not None:
            try:
                d = _from_payload(hit, model, arrs, units)
            except (KeyError, TypeError, ValueError, IndexError, ResidualError):
                d = None
                _refuse("residuals", key)
            if d is not None:
                STATS.hits += 1
                STATS.last = "hit"
                _check_streams(model, d.known, set(carried), streams_source)
                return d
        STATS.misses += 1
    full = model.full() if isinstance(model, CachedModel) else model
    d = _derive(full, arrs, rate_hz=rate_hz, spec=spec, carried=set(carried), units=units,
                streams_source=streams_source)
    stored = key is not None and _write("residuals", key, _to_payload(d))
    STATS.last = "miss" if stored else "off"
    return Derived(model=model, residuals=d.residuals, bank=d.bank, signature=d.signature,
                   sensitivity=d.sensitivity, faults=d.faults,
                   sensor_residuals=d.sensor_residuals, response=d.response, known=d.known,
                   cache=STATS.last)


def _derive(model: Model, arrs: tuple[Arr, ...], *, rate_hz: float, spec: FilterSpec,
            carried: set[str], units: Sequence[tuple[str, str]], streams_source: str
            ) -> Derived:
    """The derivation itself (sympy), as ``build_pipeline`` did it inline."""
    from spacecraft_fdi.detection.isolation import fault_sensitivity
    from spacecraft_fdi.residuals.compile import compile_residuals
    from spacecraft_fdi.residuals.generate import generate_residuals

    residuals = generate_residuals(model, arrs)
    known = {r.id: tuple(r.known) for r in residuals}
    _check_streams(model, known, carried, streams_source)
    bank = compile_residuals(residuals, model.parameters, rate_hz=rate_hz, spec=spec,
                             held_inputs=model.inputs)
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
    sensor = _sensor_hypotheses(model, arrs, residuals, signature, units)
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
    response = estimator_responses(model, arrs, residuals, faults, sensitivity,
                                   sensor_residuals)
    return Derived(model=model, residuals=residuals, bank=bank, signature=signature,
                   sensitivity=sensitivity, faults=faults, sensor_residuals=sensor_residuals,
                   response=response, known=known)


def estimator_responses(model: Model, arrs: Sequence[Arr], residuals: Sequence[Residual],
                        faults: Sequence[str], sensitivity: Mapping[tuple[str, str], str],
                        sensor_residuals: Mapping[str, Sequence[Any]]
                        ) -> dict[str, dict[str, tuple[str, float]]]:
    """Residual id -> fault -> (class, coefficient) for the fault-size estimator
    (``fdi/estimation.py``): the direct or derivative responses (``Pipeline.make_estimator``)."""
    from spacecraft_fdi.fdi.estimation import fault_coefficients

    params = dict(model.parameters)
    resp: dict[str, dict[str, tuple[str, float]]] = {}
    for i, (a, r) in enumerate(zip(arrs, residuals, strict=True)):
        for f in faults:
            cls = sensitivity.get((a.id, f))
            if cls not in ("direct", "derivative"):
                continue
            if f in sensor_residuals:
                c = fault_coefficients(sensor_residuals[f][i], f, faults=(f,),
                                       parameters=params, cls=cls)
            else:
                c = fault_coefficients(r, f, faults=model.faults, parameters=params, cls=cls)
            if c is not None:
                resp.setdefault(a.id, {})[f] = (cls, c)
    return resp


def _to_payload(d: Derived) -> dict[str, Any]:
    return {
        "known": {k: list(v) for k, v in d.known.items()},
        "bank": d.bank.to_state(),
        "signature": {k: list(v) for k, v in d.signature.items()},
        "sensitivity": [[r, f, c] for (r, f), c in d.sensitivity.items()],
        "faults": list(d.faults),
        "sensor": list(d.sensor_residuals),
        "response": {r: {f: [cls, float(c)] for f, (cls, c) in fs.items()}
                     for r, fs in d.response.items()},
    }


def _from_payload(p: Mapping[str, Any], model: Model, arrs: tuple[Arr, ...],
                  units: Sequence[tuple[str, str]]) -> Derived:
    bank = ResidualBank.from_state(p["bank"])
    if bank.ids != tuple(a.id for a in arrs):
        raise ValueError("residual ids differ from the ARRs")
    signature = {str(k): tuple(str(f) for f in v) for k, v in p["signature"].items()}
    sensitivity = {(str(r), str(f)): str(c) for r, f, c in p["sensitivity"]}
    response = {str(r): {str(f): (str(cls), float(c)) for f, (cls, c) in fs.items()}
                for r, fs in p["response"].items()}
    residuals = _LazyResiduals(model, arrs)
    sensor = _LazySensor([str(s) for s in p["sensor"]], residuals, arrs, signature, units)
    known = {str(k): tuple(str(s) for s in v) for k, v in p["known"].items()}
    return Derived(model=model, residuals=residuals, bank=bank, signature=signature,
                   sensitivity=sensitivity, faults=tuple(str(f) for f in p["faults"]),
                   sensor_residuals=sensor, response=response, known=known, cache="hit")


__all__ = [
    "ENV_VAR",
    "GENERATOR_VERSION",
    "STATS",
    "CacheStats",
    "CacheWarning",
    "CachedModel",
    "Derived",
    "cache_dir",
    "cache_info",
    "cached_values",
    "clear_cache",
    "derive_residuals",
    "estimator_responses",
    "installed_identity",
    "load_model_cached",
    "model_sha256",
]
