# SPDX-License-Identifier: Apache-2.0
"""The native kernels and the one switch that chooses between them and their Python twins.

Nine small C extensions (this directory's ``*.c``, built by setup.py with ``optional=True``)
each stand in for Python code that stays in the package and gives the same results (the
floating-point ones bit for bit: built with ``-ffp-contract=off``, the same operations in the
same order). This module is the only place that imports them. Every module that has a twin
asks :func:`kernel` for its extension when it builds the object that runs it (a monitor, a
residual stream, a persistence vector, a bag scan), never at import, so one switch reaches
every kernel and a test can turn any of them off:

* ``engine="auto"`` (default): the kernel when it is built (and the input fits its limits,
  which the caller checks), else the Python twin;
* ``engine="native"``: the kernel, or :class:`~spacecraft_fdi.errors.UnknownEngine` when it
  is not built (or, at the caller, when the input exceeds its limits);
* ``engine="python"``: the Python twin always (the reference).

The process default is ``auto``, or the value of ``$SPACECRAFT_FDI_NATIVE``; ``FdiConfig.native``
(the node parameter ``native`` and ``replay --native``) passes a value to everything the core
builds, and :func:`use` changes the default for a block (tests, the parity suite). Any other
value is refused with one error type and one message, naming what asked.

The kernels (:data:`KERNELS`): ``mso`` (the MSO search and causality), ``cover`` (the exact
selection search), ``monitor`` (the channel monitor), ``detect`` (persistence and
sequential-test accumulation), ``svf`` (the residuals' filter tick), ``lfilter`` (the batch
engine's residual filters: ``scipy.signal.lfilter``'s recursion, so a replay or a campaign
worker does not import ``scipy.signal``), ``cdr`` (the hot message
decoders), ``mcap`` (the chunk record scan), ``sim`` (the probe simulator's closed loop of a
run without faults, the campaigns' nominal hours). :func:`available` says which are built;
``test/native/test_native_parity.py`` runs each against its twin, and ``bench/fuzz_native.py`` is
the fuzz harness behind the robustness claims.

Example:
    >>> check_engine("python")
    'python'
    >>> sorted(KERNELS)[:3]
    ['cdr', 'cover', 'detect']
    >>> with use("python"):
    ...     kernel("svf") is None
    True
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from types import MappingProxyType, ModuleType

from spacecraft_fdi.errors import UnknownEngine, UnknownNameError

ENGINES: tuple[str, ...] = ("auto", "native", "python")
"""The values of every engine switch."""

ENV_VAR = "SPACECRAFT_FDI_NATIVE"
"""Environment variable giving the process default (one of :data:`ENGINES`)."""


@dataclass(frozen=True)
class Kernel:
    """One native kernel: its extension module and its Python twin.

    Attributes:
        name: Switch name (``svf``).
        module: Extension module name in this package (``_svfc``).
        twin: The Python code it stands in for.
    """

    name: str
    module: str
    twin: str


KERNELS: Mapping[str, Kernel] = MappingProxyType({k.name: k for k in (
    Kernel("mso", "_msoc", "analysis/structure/mso.py search, causality.py, records.py bulk"),
    Kernel("cover", "_coverc", "selection/exact.py decide / lightest"),
    Kernel("monitor", "_monitorc", "detection/monitors.py ChannelMonitor.update_python"),
    Kernel("detect", "_detectc", "detection/persistence.py step_python, sequential.py "
                                 "accumulation"),
    Kernel("svf", "_svfc", "residuals/compile.py PySvf"),
    Kernel("lfilter", "_lfilterc", "scipy.signal.lfilter (residuals/compile.py lfilter: the "
                                   "batch filters)"),
    Kernel("cdr", "_cdrc", "bag/cdr.py decode_*_python"),
    Kernel("mcap", "_mcapc", "bag/reader.py _chunk_messages_python"),
    Kernel("sim", "_simc", "sim/simulator.py Simulator.events (a run without faults)"),
)})
"""Every kernel, by switch name."""

_MISSING = object()
_loaded: dict[str, object] = {}
_default: list[str] = []


def check_engine(engine: object, *, what: str = "engine") -> str:
    """``engine`` if it is one of :data:`ENGINES`, else :class:`UnknownEngine` naming ``what``.

    >>> try:
    ...     check_engine("fast", what="residual stream")
    ... except UnknownEngine as exc:
    ...     print(exc)
    residual stream: unknown engine 'fast' (choose auto, native, python)
    """
    if not isinstance(engine, str) or engine not in ENGINES:
        raise UnknownEngine(f"{what}: unknown engine {engine!r} (choose {', '.join(ENGINES)})")
    return engine


def default_engine() -> str:
    """The process default: the innermost :func:`use`, else ``$SPACECRAFT_FDI_NATIVE``, else
    ``auto``."""
    if _default:
        return _default[-1]
    env = os.environ.get(ENV_VAR)
    if env is None or env == "":
        return "auto"
    return check_engine(env, what=f"${ENV_VAR}")


@contextmanager
def use(engine: str) -> Iterator[str]:
    """Make ``engine`` the process default inside the block (objects built there keep it)."""
    _default.append(check_engine(engine, what="native.use"))
    try:
        yield engine
    finally:
        _default.pop()


def _kernel_spec(name: str) -> Kernel:
    try:
        return KERNELS[name]
    except KeyError:
        raise UnknownNameError(f"native kernel {name!r} does not exist (kernels: "
                               f"{', '.join(sorted(KERNELS))})") from None


def built(name: str) -> ModuleType | None:
    """The extension of kernel ``name`` if it was built and imports, else ``None`` (whatever
    the switch says: for tests of the kernel itself)."""
    spec = _kernel_spec(name)
    mod = _loaded.get(name, _MISSING)
    if mod is _MISSING:
        try:
            mod = importlib.import_module(f"{__name__}.{spec.module}")
        except ImportError:
            mod = None
        _loaded[name] = mod
    return mod if isinstance(mod, ModuleType) else None


def kernel(name: str, engine: str | None = None, *, what: str = "") -> ModuleType | None:
    """The extension module to run for kernel ``name`` under ``engine`` (``None``: the process
    default), or ``None`` for the Python twin.

    Raises:
        UnknownEngine: an engine outside :data:`ENGINES`, or ``native`` where the kernel is
            not built.
        UnknownNameError: no such kernel.
    """
    label = what or f"native kernel {name!r}"
    eng = default_engine() if engine is None else check_engine(engine, what=label)
    if eng == "python":
        _kernel_spec(name)
        return None
    mod = built(name)
    if mod is None and eng == "native":
        raise UnknownEngine(f"{label}: engine 'native' asked for, but the C extension "
                            f"{__name__}.{KERNELS[name].module} is not built (reinstall with a "
                            "C compiler, or use engine 'auto' or 'python')")
    return mod


def resolve(engine: str | None = None, *, what: str = "engine") -> str:
    """``engine`` checked, with ``None`` read as the process default."""
    return default_engine() if engine is None else check_engine(engine, what=what)


def available() -> dict[str, bool]:
    """Kernel name -> whether its extension is built and imports."""
    return {name: built(name) is not None for name in KERNELS}


__all__ = ["ENGINES", "ENV_VAR", "KERNELS", "Kernel", "available", "built", "check_engine",
           "default_engine", "kernel", "resolve", "use"]
