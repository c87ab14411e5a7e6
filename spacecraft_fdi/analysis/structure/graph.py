# SPDX-License-Identifier: Apache-2.0
"""The bipartite structure of a model: equations x unknowns, faults and known signals per equation.

Each derivative of an unknown signal ``x`` that a model equation uses is a new unknown
``der(x)`` plus a *differential constraint* ``D_x: der(x) = d/dt x`` (Frisk et al.; the Fault
Diagnosis Toolbox's ``DiffConstraint``). A second derivative ``der(der(x))`` adds ``der(der(x))``
and ``D2_x``. The derivative of a known signal is itself known, so ``der(g1)`` only marks ``g1``
as a known signal of the equation.

Equations are numbered: first the model's own equations (model order), then the differential
constraints (in order of the unknowns, then derivative order). Unknowns likewise: the model's
unknowns, then the derivative variables. Sets of equations and of unknowns are Python ints used
as bitmasks (bit ``i`` = equation/unknown ``i``), which keeps the enumeration fast.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> s = structure_of(load_model().restrict("system"))
    >>> s.n_model, len(s.equations), len(s.unknowns)
    (17, 26, 18)
    >>> s.equations[17], s.differential[17] == (s.unknowns.index("wx"),
    ...                                         s.unknowns.index("der(wx)"))
    ('D_wx', True)
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import sympy as sp

from spacecraft_fdi.errors import ModelError
from spacecraft_fdi.model.expr import der
from spacecraft_fdi.model.model import Equation, Model


def bits(mask: int) -> Iterator[int]:
    """Yield the indices of the set bits of ``mask``, lowest first."""
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


def mask_of(indices: Iterable[int]) -> int:
    """Return the bitmask with the given bits set."""
    out = 0
    for i in indices:
        out |= 1 << i
    return out


@dataclass(frozen=True)
class Structure:
    """Bipartite structure of a model (equations x unknowns), with faults and known signals.

    Attributes:
        name: Model name.
        equations: Equation ids: the model's, then the differential constraints ``D_x``.
        unknowns: Unknowns: the model's unknown signals, then ``der(x)`` variables.
        n_model: How many of ``equations`` are model equations (the rest are ``D_*``).
        incidence: Per equation, the bitmask of the unknowns it contains.
        differential: Differential constraint index -> (index of x, index of der(x)).
        faults: Fault names, model order.
        fault_mask: Per equation, bitmask over ``faults``.
        known: Known signal names (measured, then inputs), model order.
        known_mask: Per equation, bitmask over ``known``.
    """

    name: str
    equations: tuple[str, ...]
    unknowns: tuple[str, ...]
    n_model: int
    incidence: tuple[int, ...]
    differential: Mapping[int, tuple[int, int]]
    faults: tuple[str, ...]
    fault_mask: tuple[int, ...]
    known: tuple[str, ...]
    known_mask: tuple[int, ...] = field(default=())

    def __post_init__(self) -> None:
        object.__setattr__(self, "differential", MappingProxyType(dict(self.differential)))

    @property
    def all_equations(self) -> int:
        """Bitmask of every equation."""
        return (1 << len(self.equations)) - 1

    @property
    def model_mask(self) -> int:
        """Bitmask of the model's own equations (no differential constraints)."""
        return (1 << self.n_model) - 1

    def names(self, mask: int) -> tuple[str, ...]:
        """Equation ids of ``mask``, in equation order."""
        return tuple(self.equations[i] for i in bits(mask))

    def model_names(self, mask: int) -> tuple[str, ...]:
        """Model equation ids of ``mask`` (differential constraints left out)."""
        return self.names(mask & self.model_mask)

    def faults_of(self, mask: int) -> tuple[str, ...]:
        """Faults of the equations in ``mask``, model order."""
        fm = 0
        for i in bits(mask):
            fm |= self.fault_mask[i]
        return tuple(self.faults[j] for j in bits(fm))

    def known_of(self, mask: int) -> tuple[str, ...]:
        """Known signals of the equations in ``mask``, model order."""
        km = 0
        for i in bits(mask):
            km |= self.known_mask[i]
        return tuple(self.known[j] for j in bits(km))

    def mask(self, equation_ids: Iterable[str]) -> int:
        """Bitmask of the named equations.

        Raises:
            ModelError: an id is not an equation of this structure.
        """
        index = {e: i for i, e in enumerate(self.equations)}
        out = 0
        for e in equation_ids:
            if e not in index:
                raise ModelError(f"<model {self.name}>: no equation '{e}' in the structure "
                                 f"(equations: {', '.join(self.equations)})")
            out |= 1 << index[e]
        return out

    def unknowns_of(self, mask: int) -> int:
        """Bitmask of the unknowns in the equations of ``mask``."""
        out = 0
        for i in bits(mask):
            out |= self.incidence[i]
        return out

    def with_sensors(self, unknowns: Iterable[str]) -> Structure:
        """Return the structure with one fault-free sensor equation ``S_x: y_x = x`` per unknown.

        Raises:
            ModelError: a name is not a (non-derivative) unknown of the structure.
        """
        index = {x: i for i, x in enumerate(self.unknowns)}
        new_eqs, new_inc = [], []
        for x in unknowns:
            if x not in index:
                raise ModelError(f"<model {self.name}>: cannot measure '{x}': not an unknown "
                                 f"(unknowns: {', '.join(self.unknowns)})")
            new_eqs.append(f"S_{x}")
            new_inc.append(1 << index[x])
        n = len(self.equations)
        shift = {i: i for i in range(n)}
        # Sensor equations become model equations: insert them after the model equations.
        eqs = self.equations[: self.n_model] + tuple(new_eqs) + self.equations[self.n_model:]
        inc = self.incidence[: self.n_model] + tuple(new_inc) + self.incidence[self.n_model:]
        k = len(new_eqs)
        for i in range(self.n_model, n):
            shift[i] = i + k
        return Structure(
            name=self.name,
            equations=eqs,
            unknowns=self.unknowns,
            n_model=self.n_model + k,
            incidence=inc,
            differential={shift[i]: v for i, v in self.differential.items()},
            faults=self.faults,
            fault_mask=self.fault_mask[: self.n_model] + (0,) * k + self.fault_mask[self.n_model:],
            known=self.known,
            known_mask=self.known_mask[: self.n_model] + (0,) * k + self.known_mask[self.n_model:],
        )


def occurrences(expr: sp.Expr) -> set[tuple[str, int]]:
    """Return ``(name, order)`` for every signal in ``expr``: order 0 plain, k for k-th ``der``.

    Example:
        >>> from spacecraft_fdi.model import parse_equality
        >>> left, right = parse_equality("der(der(x)) = y + der(z)")
        >>> sorted(occurrences(left - right))
        [('x', 2), ('y', 0), ('z', 1)]
    """
    out: set[tuple[str, int]] = set()
    stack: list[sp.Basic] = [expr]
    while stack:
        node = stack.pop()
        if isinstance(node, der):
            order, inner = 0, node
            while isinstance(inner, der):
                order, inner = order + 1, inner.args[0]
            out.add((str(inner), order))
        elif isinstance(node, sp.Symbol):
            out.add((node.name, 0))
        else:
            stack.extend(node.args)
    return out


def derivative_name(x: str, order: int) -> str:
    """Name of the derivative unknown: ``der(x)``, ``der(der(x))``..."""
    name = x
    for _ in range(order):
        name = f"der({name})"
    return name


def structure_of(model: Model) -> Structure:
    """Build the bipartite structure of ``model`` (already restricted to a level).

    Raises:
        ModelError: a model equation id clashes with a generated differential constraint id.
    """
    unknown_set = set(model.unknown)
    known = model.known
    kidx = {k: i for i, k in enumerate(known)}
    fidx = {f: i for i, f in enumerate(model.faults)}
    orders: dict[str, int] = {}
    per_eq: list[set[tuple[str, int]]] = []
    for eq in model.equations:
        occ = {(n, o) for n, o in occurrences(eq.residual) if n in unknown_set or n in kidx}
        per_eq.append(occ)
        for n, o in occ:
            if n in unknown_set and o > 0:
                orders[n] = max(orders.get(n, 0), o)
    unknowns = list(model.unknown)
    for x in model.unknown:
        for o in range(1, orders.get(x, 0) + 1):
            unknowns.append(derivative_name(x, o))
    uidx = {x: i for i, x in enumerate(unknowns)}
    equations = [e.id for e in model.equations]
    incidence, fault_mask, known_mask = [], [], []
    for eq, occ in zip(model.equations, per_eq, strict=True):
        incidence.append(mask_of(uidx[derivative_name(n, o)] for n, o in occ if n in unknown_set))
        known_mask.append(mask_of(kidx[n] for n, _ in occ if n in kidx))
        fault_mask.append(mask_of(fidx[f] for f in _faults(eq) if f in fidx))
    differential: dict[int, tuple[int, int]] = {}
    taken = set(equations)
    for x in model.unknown:
        for o in range(1, orders.get(x, 0) + 1):
            eq_id = f"D_{x}" if o == 1 else f"D{o}_{x}"
            if eq_id in taken:
                raise ModelError(f"{model.source}: equation id '{eq_id}' clashes with the "
                                 f"differential constraint generated for der({x}); rename it")
            taken.add(eq_id)
            lo, hi = uidx[derivative_name(x, o - 1)], uidx[derivative_name(x, o)]
            differential[len(equations)] = (lo, hi)
            equations.append(eq_id)
            incidence.append((1 << lo) | (1 << hi))
            fault_mask.append(0)
            known_mask.append(0)
    return Structure(
        name=model.name,
        equations=tuple(equations),
        unknowns=tuple(unknowns),
        n_model=len(model.equations),
        incidence=tuple(incidence),
        differential=differential,
        faults=model.faults,
        fault_mask=tuple(fault_mask),
        known=known,
        known_mask=tuple(known_mask),
    )


def _faults(eq: Equation) -> frozenset[str]:
    return eq.faults
