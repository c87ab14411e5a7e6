# SPDX-License-Identifier: Apache-2.0
"""Extension point: the residual filters (which state-variable filter, which integrator).

A compiled bank (``residuals/compile.py``) reads every known signal through a *state-variable
filter* whose ``n`` states are the filtered signal and its first ``n - 1`` derivatives, and
turns every ``integral(e)`` into a first-order *integrator*. Both are chosen **by name** in
:class:`~spacecraft_fdi.residuals.compile.FilterSpec` (``kind``, ``integrator``), which the
thresholds file's ``filter:`` section sets (``filter: {kind: svf, integrator: leaky}``: the
thresholds were calibrated with those filters). The names are looked up once, when the bank is
compiled; the tick runs the numbers they gave (the C or Python SVF tick takes any ``Ad, Bd``).

A filter kind is a :class:`FilterKind`: ``matrices(order, cutoff_hz, dt_s) -> (Ad, Bd)``, the
discretised companion form ``x[k+1] = Ad x[k] + Bd u[k]`` whose state is ``[y, y', ...,
y^(n-1)]`` (unit DC gain: ``y`` follows a constant input). An integrator kind is an
:class:`IntegratorKind`: ``coefficients(tau_s, dt_s) -> (a, b)`` of ``I[k] = a I[k-1] + b
e[k]``. Built in (registered by ``residuals/compile.py``, their implementation): filter
``svf`` (the binomial low-pass ``wc^n / (s + wc)^n``, zero-order hold) and integrator
``leaky`` (``dI/dt = e - I/tau``, zero-order hold).

Adding one (docs/ARCHITECTURE.md, "Extension points")::

    register_filter_kind("my_svf", MySvf())      # an object with .matrices(order, fc, dt)

A bank's numbers (and so the residual cache's key, ``fdi/derivation.py``) depend on the kind:
the key holds the kind names and, for a kind that is not built in, its matrices.

Example:
    >>> from spacecraft_fdi.residuals.compile import FilterSpec
    >>> ad, bd = filter_kind(FilterSpec().kind).matrices(3, 0.1, 0.1)
    >>> ad.shape, integrator_kind("leaky").coefficients(1000.0, 0.1)[0] < 1.0
    ((3, 3), True)
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from spacecraft_fdi.registry import Registry

BUILTIN_FILTERS: tuple[str, ...] = ("svf",)
"""Filter kinds registered by the package (``residuals/compile.py``)."""
BUILTIN_INTEGRATORS: tuple[str, ...] = ("leaky",)
"""Integrator kinds registered by the package (``residuals/compile.py``)."""


@runtime_checkable
class FilterKind(Protocol):
    """A state-variable filter: its discretised companion form (module docstring)."""

    def matrices(self, order: int, cutoff_hz: float, dt: float
                 ) -> tuple[np.ndarray, np.ndarray]:
        """``(Ad (n, n), Bd (n,))`` for ``n = order`` states at period ``dt`` (s)."""
        ...


@runtime_checkable
class IntegratorKind(Protocol):
    """A first-order integrator ``I[k] = a I[k-1] + b e[k]`` (module docstring)."""

    def coefficients(self, tau_s: float, dt: float) -> tuple[float, float]:
        """``(a, b)`` for time constant ``tau_s`` (s) at period ``dt`` (s)."""
        ...


FILTERS: Registry[FilterKind] = Registry("filter kind")
"""Filter kinds by name (``FilterSpec.kind``)."""
INTEGRATORS: Registry[IntegratorKind] = Registry("integrator kind")
"""Integrator kinds by name (``FilterSpec.integrator``)."""


def register_filter_kind(name: str, kind: FilterKind, *, replace: bool = False) -> None:
    """Register a filter kind (an object with ``matrices``) under ``name``.

    Raises:
        OptionError: no ``matrices`` method, a bad name, or a name taken (without
            ``replace``).
    """
    if not isinstance(kind, FilterKind):
        from spacecraft_fdi.errors import OptionError

        raise OptionError(f"filter kind {name!r}: needs a matrices(order, cutoff_hz, dt) "
                          f"method, got {type(kind).__name__}")
    FILTERS.register(name, kind, replace=replace)


def register_integrator_kind(name: str, kind: IntegratorKind, *, replace: bool = False) -> None:
    """Register an integrator kind (an object with ``coefficients``) under ``name``.

    Raises:
        OptionError: no ``coefficients`` method, a bad name, or a name taken.
    """
    if not isinstance(kind, IntegratorKind):
        from spacecraft_fdi.errors import OptionError

        raise OptionError(f"integrator kind {name!r}: needs a coefficients(tau_s, dt) "
                          f"method, got {type(kind).__name__}")
    INTEGRATORS.register(name, kind, replace=replace)


def filter_kind(name: str, *, where: str = "") -> FilterKind:
    """The registered filter kind ``name``.

    Raises:
        UnknownNameError: not registered (the message lists the registered kinds).
    """
    return FILTERS.lookup(name, where=where)


def integrator_kind(name: str, *, where: str = "") -> IntegratorKind:
    """The registered integrator kind ``name``.

    Raises:
        UnknownNameError: not registered (the message lists the registered kinds).
    """
    return INTEGRATORS.lookup(name, where=where)
