# SPDX-License-Identifier: Apache-2.0
"""On-disk cache of everything ``build_pipeline`` derives with sympy: its keys and the model.

This module holds the cache's residual-specific half: the key (:func:`versions`), the parsed
model's stand-in (:class:`CachedModel`, :func:`load_model_cached`) and small numeric entries
(:func:`cached_values`). The derivation whose result it stores lives above, in the fdi layer
(``fdi/derivation.py``: :func:`~spacecraft_fdi.fdi.derivation.derive_residuals`), and the
model-agnostic mechanics below (``spacecraft_fdi/diskcache.py``).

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
from collections.abc import Callable, Mapping, Sequence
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
from spacecraft_fdi.errors import ResidualError
from spacecraft_fdi.model.model import SignalNames

if TYPE_CHECKING:
    from spacecraft_fdi.model.model import Model

GENERATOR_VERSION = 9
"""Bump with any change to how residuals are generated, compiled or classified (2: the
evaluators are stored as programs of expression trees, ``residuals/program.py``; 3:
integrated states, ``ode`` blocks; 4: integral responses of the fault-size estimator;
5: algebraic loops, ``newton`` blocks, coupled and torn states; 6: observer residuals,
``state_observer`` and the class ``transient``; 7: signal-dependent coefficients of the
fault-size estimator, ``coefficients``; 8: a monotone table inverted, ``table(y, [ys], [xs])``;
9: an equation explicit in its unknown read as written, not simplified by ``sympy.solve``:
the same residuals in another form, ``residuals/generate.py`` ``_explicit_root``)."""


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
             "residuals/sensitivity.py", "detection/monitors.py", "fdi/estimation.py",
             "fdi/pipeline.py", "fdi/derivation.py", "model/expr.py", "model/loader.py",
             "model/model.py")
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


def versions() -> dict[str, Any]:
    """What every cache key carries besides its own inputs (:func:`_version_key`)."""
    return dict(_version_key())


def cached_values(kind: str, key: Mapping[str, Any], compute: Callable[[], Sequence[float]]
                  ) -> tuple[float, ...]:
    """Numbers ``compute()`` returns for ``key``, from the cache when it holds them: for
    constants that are costly only for the modules they import (the channel monitors' noise
    bounds need ``scipy.stats``, about 1 s to import)."""
    full = {**key, **versions()}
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
    key = {"model_sha256": sha, **versions()}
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


__all__ = [
    "ENV_VAR",
    "GENERATOR_VERSION",
    "STATS",
    "CacheStats",
    "CacheWarning",
    "CachedModel",
    "cache_dir",
    "cache_info",
    "cached_values",
    "clear_cache",
    "installed_identity",
    "load_model_cached",
    "model_sha256",
    "versions",
]
