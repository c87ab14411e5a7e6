# SPDX-License-Identifier: Apache-2.0
"""Structural analysis: DM decomposition, MSO sets, causality, detectability, isolability.

The established structural method (Krysander, Aslund, Nyberg; Frisk et al.; the Fault Diagnosis
Toolbox, FDT), implemented natively on bitmasks (``analysis/structure/``):

1. :func:`structure_of`: the bipartite structure equations x unknowns of the (restricted)
   model; each ``der(x)`` of an unknown is a new unknown with a differential constraint ``D_x``.
2. :func:`dm_decomposition`: maximum matching and the Dulmage-Mendelsohn decomposition; its
   overdetermined part M+ holds every equation that can be tested.
3. :func:`find_msos`: every MSO set, with its model equations, faults, known signals and whether
   a residual can be computed in derivative, integral and mixed causality.
4. :func:`analyze_structural`: the MSO sets usable under one causality become the ARRs;
   detectability and the directional isolability follow from their fault signatures.

MSO ids are ``MSO1``, ``MSO2``... in a fixed order: by number of model equations, then by number
of equations including the differential constraints, then by the equation indices (model
order). Ids do not depend on the causality, so ``arrs`` under ``der`` is a subset, with the same
ids, of ``arrs`` under ``mixed``.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> r = analyze_structural(load_model().restrict("system"))
    >>> len(r.msos), r.arrs[0].equations, r.non_isolable
    (55, ('C18',), ())
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from spacecraft_fdi.analysis.result import AnalysisResult, Arr
from spacecraft_fdi.analysis.signature import (
    ambiguity_groups,
    detectable_faults,
    not_isolable_from,
    pairwise_non_isolable,
)
from spacecraft_fdi.analysis.structure.causality import CAUSALITIES, mso_causality
from spacecraft_fdi.analysis.structure.dm import DMDecomposition
from spacecraft_fdi.analysis.structure.dm import dm_decomposition as _dm
from spacecraft_fdi.analysis.structure.graph import Structure, bits, structure_of
from spacecraft_fdi.analysis.structure.mso import DEFAULT_LIMIT, find_mso_masks
from spacecraft_fdi.analysis.structure.records import MsoTable, RecordView
from spacecraft_fdi.errors import UnknownAnalysisOption
from spacecraft_fdi.model.model import Model

__all__ = [
    "CAUSALITIES",
    "Mso",
    "MsoTable",
    "Structure",
    "analyze_structural",
    "analyze_structural_reference",
    "dm_decomposition",
    "dm_json",
    "find_msos",
    "find_msos_reference",
    "isolability_matrix",
    "isolability_table",
    "mso_arrs",
    "mso_table",
    "structure_of",
]


@dataclass(frozen=True)
class Mso:
    """One MSO set.

    Attributes:
        id: ``MSO1``... (see the module docstring for the order).
        mask: Bitmask over ``Structure.equations`` (differential constraints included).
        equations: Model equation ids, model order (no differential constraints).
        constraints: The differential constraints ``D_x`` it uses.
        faults: Faults it is sensitive to, model order.
        known: Known signals it uses, model order.
        causality: ``{"der": bool, "int": bool, "mixed": bool}``: residual computable?
    """

    id: str
    mask: int
    equations: tuple[str, ...]
    constraints: tuple[str, ...]
    faults: tuple[str, ...]
    known: tuple[str, ...]
    causality: Mapping[str, bool]

    def to_json(self) -> dict[str, Any]:
        """``{id, equations, faults, causality}`` plus ``constraints`` and ``known``."""
        return {"id": self.id, "equations": list(self.equations), "faults": list(self.faults),
                "causality": dict(self.causality), "constraints": list(self.constraints),
                "known": list(self.known)}

    def to_arr(self) -> Arr:
        """The MSO as an :class:`Arr` (``node`` None, ``causality`` set)."""
        return Arr(id=self.id, equations=self.equations, faults=self.faults, known=self.known,
                   causality=dict(self.causality))


def _structure(model_or_structure: Model | Structure) -> Structure:
    if isinstance(model_or_structure, Structure):
        return model_or_structure
    return structure_of(model_or_structure)


def dm_decomposition(model_or_structure: Model | Structure,
                     equations: Sequence[str] | None = None) -> DMDecomposition:
    """Dulmage-Mendelsohn decomposition of the model (or of the named equations of it).

    The result holds bitmasks over the structure's equations/unknowns; :func:`dm_json` names them.

    Raises:
        ModelError: an equation id is not in the structure.
    """
    s = _structure(model_or_structure)
    mask = s.all_equations if equations is None else s.mask(equations)
    return _dm(s.incidence, mask)


def dm_json(s: Structure, dm: DMDecomposition) -> dict[str, Any]:
    """Name the parts of a DM decomposition: equations (with ``D_*``) and unknowns."""
    def xs(mask: int) -> list[str]:
        return [s.unknowns[i] for i in bits(mask)]

    return {
        "underdetermined": {"equations": list(s.names(dm.minus_equations)),
                            "unknowns": xs(dm.minus_unknowns)},
        "just_determined": [{"equations": list(s.names(e)), "unknowns": xs(x)}
                            for e, x in dm.blocks],
        "overdetermined": {"equations": list(s.names(dm.plus_equations)),
                           "unknowns": xs(dm.plus_unknowns)},
        "redundancy": dm.redundancy,
    }


def _order_key(s: Structure, mask: int) -> tuple[int, int, tuple[int, ...]]:
    return (bin(mask & s.model_mask).count("1"), bin(mask).count("1"), tuple(bits(mask)))


def _mso_of(t: MsoTable, i: int) -> Mso:
    return Mso(id=f"MSO{i + 1}", mask=t.masks[i], equations=t.equations(i),
               constraints=t.constraints(i), faults=t.faults(i), known=t.known(i),
               causality=t.causality(i))


def _arr_of(t: MsoTable, i: int) -> Arr:
    return Arr(id=f"MSO{i + 1}", equations=t.equations(i), faults=t.faults(i), known=t.known(i),
               causality=t.causality(i))


def _mso_json_of(t: MsoTable, i: int) -> dict[str, Any]:
    return _mso_of(t, i).to_json()


def mso_table(model_or_structure: Model | Structure, *, limit: int = DEFAULT_LIMIT,
              with_causality: bool = True) -> MsoTable:
    """Every MSO set of the model as a bulk :class:`MsoTable` (id order; records on demand).

    Raises:
        AnalysisError: more than ``limit`` MSO sets.
    """
    s = _structure(model_or_structure)
    return MsoTable.build(s, find_mso_masks(s.incidence, limit=limit),
                          with_causality=with_causality)


def find_msos(model_or_structure: Model | Structure, *, limit: int = DEFAULT_LIMIT,
              with_causality: bool = True) -> tuple[Mso, ...]:
    """Every MSO set of the model, in id order (``MSO1`` first).

    ``with_causality=False`` skips the causality test (every flag then ``True``) when only the
    sets are wanted. Built in bulk (:func:`mso_table`); equal to :func:`find_msos_reference`.

    Raises:
        AnalysisError: more than ``limit`` MSO sets.
    """
    t = mso_table(model_or_structure, limit=limit, with_causality=with_causality)
    return tuple(_mso_of(t, i) for i in range(len(t)))


def find_msos_reference(model_or_structure: Model | Structure, *, limit: int = DEFAULT_LIMIT,
                        with_causality: bool = True) -> tuple[Mso, ...]:
    """:func:`find_msos` record by record (one set, one bit at a time): the definition the
    bulk path is tested against (test/analysis/test_analysis_structural_bulk.py)."""
    s = _structure(model_or_structure)
    masks = sorted(find_mso_masks(s.incidence, limit=limit), key=lambda m: _order_key(s, m))
    out = []
    for i, m in enumerate(masks, start=1):
        caus = (mso_causality(s.incidence, s.differential, m) if with_causality
                else dict.fromkeys(CAUSALITIES, True))
        out.append(Mso(
            id=f"MSO{i}",
            mask=m,
            equations=s.model_names(m),
            constraints=s.names(m & ~s.model_mask),
            faults=s.faults_of(m),
            known=s.known_of(m),
            causality=caus,
        ))
    return tuple(out)


def mso_arrs(msos: Sequence[Mso], causality: str = "mixed") -> tuple[Arr, ...]:
    """The MSO sets usable under ``causality``, as ARRs (ids kept).

    Raises:
        AnalysisError: unknown causality.
    """
    _check_causality(causality)
    return tuple(m.to_arr() for m in msos if m.causality[causality])


def isolability_matrix(arrs: Sequence[Arr], faults: Sequence[str]) -> np.ndarray:
    """Directional isolability of any ARR set: ``I[i, j]`` True iff fault i is isolable from j.

    "fi isolable from fj": some ARR reacts to fi and not to fj. The diagonal is False. Unlike
    Theorem 2's pairwise test (some ARR holds exactly one of the two), this shows one-way
    failures: ``I[i, j]`` and ``I[j, i]`` can differ.

    Example:
        >>> a = [Arr("A", ("C1",), ("f1", "f2"), ()), Arr("B", ("C2",), ("f2",), ())]
        >>> isolability_matrix(a, ("f1", "f2")).astype(int).tolist()
        [[0, 0], [1, 0]]
    """
    index = {f: i for i, f in enumerate(faults)}
    out = np.zeros((len(faults), len(faults)), dtype=bool)
    for fi, nots in not_isolable_from(arrs, faults).items():
        i = index[fi]
        out[i, :] = True
        out[i, i] = False
        for fj in nots:
            out[i, index[fj]] = False
    # An undetectable fault is isolable from nothing.
    for f in faults:
        if not any(f in a.faults for a in arrs):
            out[index[f], :] = False
    return out


def isolability_table(arrs: Sequence[Arr], faults: Sequence[str]) -> str:
    """Plain-text matrix: row fi, column fj, ``x`` = fi isolable from fj, ``.`` = not."""
    im = isolability_matrix(arrs, faults)
    width = max(len(f) for f in faults) if faults else 1
    head = " " * (width + 1) + " ".join(f"{f:>{width}}" for f in faults)
    rows = [head]
    for i, fi in enumerate(faults):
        cells = " ".join(f"{('-' if i == j else 'x' if im[i, j] else '.'):>{width}}"
                         for j in range(len(faults)))
        rows.append(f"{fi:>{width}} {cells}")
    return "\n".join(rows)


def _check_causality(causality: str) -> None:
    if causality not in CAUSALITIES:
        raise UnknownAnalysisOption(f"unknown causality '{causality}' "
                            f"(causalities: {', '.join(CAUSALITIES)})")


def _structural_extra(s: Structure, counts: Mapping[str, int]) -> dict[str, Any]:
    dm = _dm(s.incidence, s.all_equations)
    return {
        "structural": {
            "redundancy": dm.redundancy,
            "overdetermined": list(s.model_names(dm.plus_equations)),
            "differential_constraints": [s.equations[d] for d in sorted(s.differential)],
            "mso_count": {c: counts[c] for c in CAUSALITIES},
        }
    }


def analyze_structural(model: Model, *, causality: str = "mixed",
                       limit: int = DEFAULT_LIMIT) -> AnalysisResult:
    """Structural analysis of ``model`` (already restricted to a level) under ``causality``.

    ``arrs`` are the MSO sets usable under ``causality``; ``msos`` lists all of them with their
    causality flags; ``isolability`` maps each fault to the faults it is NOT isolable from;
    ``non_isolable`` holds the groups of mutually non-isolable detectable faults. Extra JSON key
    ``structural``: redundancy, the DM parts and the MSO count usable under each causality.

    The MSO sets are an :class:`MsoTable` (bulk arrays): ``arrs`` and ``msos`` are lazy
    read-only sequences whose records are built when looked at, and the fault criteria work
    on the distinct fault signatures (bitmasks). The result equals
    :func:`analyze_structural_reference` (every record, and ``analyze --json`` byte for byte).

    Raises:
        AnalysisError: unknown causality; more than ``limit`` MSO sets.
    """
    _check_causality(causality)
    s = structure_of(model)
    table = mso_table(s, limit=limit)
    usable = table.usable(causality)
    arrs: RecordView[Arr] = RecordView(table, usable, "arr", _arr_of)
    msos: RecordView[dict[str, Any]] = RecordView(table, range(len(table)), "mso",
                                                  _mso_json_of)
    faults = model.faults
    sigs = table.fault_signatures(usable)
    seen = 0
    for sig in sigs:
        seen |= sig
    everything = (1 << len(faults)) - 1
    # fi is not isolable from fj iff every usable set reacting to fi also reacts to fj.
    common = []
    for j in range(len(faults)):
        c = everything
        for sig in sigs:
            if sig >> j & 1:
                c &= sig
        common.append(c & ~(1 << j))
    isolability = {fi: tuple(faults[k] for k in bits(common[j])) for j, fi in enumerate(faults)}
    det = [j for j in range(len(faults)) if seen >> j & 1]
    detectable = tuple(faults[j] for j in det)
    undetectable = tuple(f for j, f in enumerate(faults) if not seen >> j & 1)
    # Theorem 2: no usable set holds exactly one of fi, fj (both detectable).
    pairs = [(faults[i], faults[j]) for a, i in enumerate(det) for j in det[a + 1:]
             if common[i] >> j & 1 and common[j] >> i & 1]
    groups = ambiguity_groups(pairs, faults)
    counts = {c: table.count(c) for c in CAUSALITIES}
    return AnalysisResult(
        model=model.name,
        level=model.level,
        mode="structural",
        faults=faults,
        arrs=arrs,
        detectable=detectable,
        undetectable=undetectable,
        non_isolable=groups,
        isolability=isolability,
        causality=causality,
        msos=msos,
        extra=_structural_extra(s, counts),
    )


def analyze_structural_reference(model: Model, *, causality: str = "mixed",
                                 limit: int = DEFAULT_LIMIT) -> AnalysisResult:
    """:func:`analyze_structural` record by record (:func:`find_msos_reference`, tuples of
    records, the signature functions on them): the reference of the bulk path."""
    _check_causality(causality)
    s = structure_of(model)
    msos = find_msos_reference(s, limit=limit)
    arrs = mso_arrs(msos, causality)
    faults = model.faults
    detectable = detectable_faults(arrs, faults)
    undetectable = tuple(f for f in faults if f not in detectable)
    groups = ambiguity_groups(pairwise_non_isolable(arrs, faults), faults)
    counts = {c: sum(1 for m in msos if m.causality[c]) for c in CAUSALITIES}
    return AnalysisResult(
        model=model.name,
        level=model.level,
        mode="structural",
        faults=faults,
        arrs=arrs,
        detectable=detectable,
        undetectable=undetectable,
        non_isolable=groups,
        isolability=not_isolable_from(arrs, faults),
        causality=causality,
        msos=tuple(m.to_json() for m in msos),
        extra=_structural_extra(s, counts),
    )
