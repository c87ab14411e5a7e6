# SPDX-License-Identifier: Apache-2.0
"""Model objects: frozen dataclasses for equations and the system model.

A :class:`Model` is what a model file (``docs/model-format.md``) describes: numeric parameters,
signals in three classes (unknown, measured, inputs), faults, diagnosis levels and equations.
Build one with :func:`spacecraft_fdi.model.load_model`, not by hand.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING

from spacecraft_fdi.errors import ModelError, UnknownNameError

if TYPE_CHECKING:  # sympy only where an equation is parsed (residuals/cache.py: start-up)
    import sympy as sp

FULL_LEVEL = "full"
"""The level name that always means every equation of the file."""


@dataclass(frozen=True)
class Equation:
    """One model equation ``left = right`` with a designated left-hand-side vertex.

    Attributes:
        id: Unique equation id, e.g. ``"C12"``.
        group: Subsystem group, e.g. ``"dynamics"``; levels are sets of groups.
        lhs: The signal this equation computes in the weighted digraph (edge target).
        expr: The equation's source text.
        left: Left side as sympy (names are Symbols, ``der(x)`` is ``expr.der``).
        right: Right side as sympy.
        signals: Signal names in the equation (unknown, measured and inputs).
        faults: Fault names in the equation.
        parameters: Parameter names in the equation.
        derivatives: Signal names that appear differentiated, ``der(x)``.
    """

    id: str
    group: str
    lhs: str
    expr: str
    left: sp.Expr = field(repr=False, compare=False)
    right: sp.Expr = field(repr=False, compare=False)
    signals: frozenset[str]
    faults: frozenset[str]
    parameters: frozenset[str]
    derivatives: frozenset[str]

    @property
    def residual(self) -> sp.Expr:
        """``left - right``: zero when the equation holds."""
        return self.left - self.right

    @property
    def rhs_vertices(self) -> frozenset[str]:
        """Signals and faults other than ``lhs``: the sources of this equation's digraph edges."""
        return (self.signals | self.faults) - {self.lhs}


class SignalNames:
    """The derived signal groups of a model (shared by :class:`Model` and the residual cache's
    stand-in, ``residuals/cache.CachedModel``): both hold ``unknown``, ``measured``,
    ``inputs``."""

    unknown: tuple[str, ...]
    measured: tuple[str, ...]
    inputs: tuple[str, ...]

    @property
    def known(self) -> tuple[str, ...]:
        """Known signals: measured outputs, then inputs."""
        return self.measured + self.inputs

    @property
    def signals(self) -> tuple[str, ...]:
        """All signals: unknown, measured, inputs."""
        return self.unknown + self.measured + self.inputs


@dataclass(frozen=True)
class Model(SignalNames):
    """A system model: signals, faults, levels and equations (see ``docs/model-format.md``).

    Attributes:
        name: Model name.
        path: The file it was loaded from (``None`` if built in memory).
        parameters: Numeric constants in SI units, by name.
        unknown: Unknown signals (states and internal variables).
        measured: Measured outputs (sensor readings).
        inputs: Known inputs (e.g. commanded torques, known onboard).
        faults: Fault signals.
        levels: Diagnosis levels, each a tuple of equation groups.
        default_level: Level analysed when none is named (``"full"`` when the file has no levels).
        equations: The equations, in file order.
        level: The level this model was restricted to (``"full"`` for the whole file).
    """

    name: str
    path: Path | None
    parameters: Mapping[str, float]
    unknown: tuple[str, ...]
    measured: tuple[str, ...]
    inputs: tuple[str, ...]
    faults: tuple[str, ...]
    levels: Mapping[str, tuple[str, ...]]
    default_level: str
    equations: tuple[Equation, ...]
    level: str = FULL_LEVEL

    def __post_init__(self) -> None:
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))
        object.__setattr__(self, "levels", MappingProxyType(dict(self.levels)))

    @property
    def equation_ids(self) -> tuple[str, ...]:
        """Equation ids in file order."""
        return tuple(e.id for e in self.equations)

    @property
    def source(self) -> str:
        """The file name for messages (or the model name)."""
        return str(self.path) if self.path is not None else f"<model {self.name}>"

    def equation(self, eq_id: str) -> Equation:
        """Return the equation with id ``eq_id``.

        Raises:
            KeyError: no such equation (the message lists the ids).
        """
        for eq in self.equations:
            if eq.id == eq_id:
                return eq
        ids = ", ".join(self.equation_ids)
        raise UnknownNameError(f"{self.source}: no equation '{eq_id}' (ids: {ids})")

    def signal_class(self, name: str) -> str:
        """Return ``"unknown"``, ``"measured"``, ``"input"``, ``"fault"`` or ``"parameter"``."""
        if name in self.unknown:
            return "unknown"
        if name in self.measured:
            return "measured"
        if name in self.inputs:
            return "input"
        if name in self.faults:
            return "fault"
        if name in self.parameters:
            return "parameter"
        raise UnknownNameError(f"{self.source}: '{name}' is not a signal, fault or parameter")

    def fault_equations(self, fault: str) -> tuple[str, ...]:
        """Ids of the equations in which ``fault`` appears."""
        return tuple(e.id for e in self.equations if fault in e.faults)

    def level_equations(self, level: str) -> tuple[str, ...]:
        """Ids of the equations of ``level`` (``"full"``: all of them).

        Raises:
            ModelError: unknown level name.
        """
        if level == FULL_LEVEL:
            return self.equation_ids
        if level not in self.levels:
            names = ", ".join([*self.levels, FULL_LEVEL])
            raise ModelError(f"{self.source}: unknown level '{level}' (levels: {names})")
        groups = set(self.levels[level])
        return tuple(e.id for e in self.equations if e.group in groups)

    def restrict(self, level: str | None = None) -> Model:
        """Return the model restricted to a level's equations (default: ``default_level``).

        Signals and faults that no kept equation mentions are dropped.
        """
        level = self.default_level if level is None else level
        keep = set(self.level_equations(level))
        return self.subset(keep, level=level)

    def subset(self, equation_ids: Iterable[str], *, level: str | None = None) -> Model:
        """Return the model with only the given equations (and the names they use)."""
        keep = set(equation_ids)
        unknown_ids = keep - set(self.equation_ids)
        if unknown_ids:
            raise ModelError(f"{self.source}: no equations {sorted(unknown_ids)}")
        eqs = tuple(e for e in self.equations if e.id in keep)
        used = set().union(*(e.signals | e.faults for e in eqs)) if eqs else set()
        return replace(
            self,
            unknown=tuple(n for n in self.unknown if n in used),
            measured=tuple(n for n in self.measured if n in used),
            inputs=tuple(n for n in self.inputs if n in used),
            faults=tuple(n for n in self.faults if n in used),
            equations=eqs,
            level=level if level is not None else self.level,
        )

    def without_equations(self, equation_ids: Iterable[str]) -> Model:
        """Return the model without the given equations (used by Step 5 of the paper)."""
        drop = set(equation_ids)
        return self.subset([e.id for e in self.equations if e.id not in drop])


def make_equation(
    *,
    eq_id: str,
    group: str,
    lhs: str,
    expr: str,
    left: sp.Expr,
    right: sp.Expr,
    signals: frozenset[str],
    faults: frozenset[str],
    parameters: frozenset[str],
) -> Equation:
    """Build an :class:`Equation`, classifying the names of its expression."""
    from spacecraft_fdi.model.expr import derivative_names, names_in

    body = left - right
    allnames = names_in(body)
    return Equation(
        id=eq_id,
        group=group,
        lhs=lhs,
        expr=expr,
        left=left,
        right=right,
        signals=frozenset(allnames & signals),
        faults=frozenset(allnames & faults),
        parameters=frozenset(allnames & parameters),
        derivatives=derivative_names(body),
    )
