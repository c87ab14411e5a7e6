# SPDX-License-Identifier: Apache-2.0
"""Can an MSO set be turned into a residual under derivative, integral or mixed causality?

Definitions (Frisk, Bregon, Aslund, Krysander, Pulido, Biswas, "Diagnosability analysis
considering causal interpretations for differential constraints", IEEE SMC-A 42(5), 2012; the
Fault Diagnosis Toolbox's ``MSOCausalitySweep``): a residual generator for an MSO set M picks a
residual equation e and computes every unknown from the just-determined rest M \\ {e} along a
perfect matching, Hall component by Hall component (a Hall component is an algebraic loop, solved
jointly). A differential constraint ``D_x: der(x) = d/dt x`` is used

* in *derivative* causality only to differentiate: matched to ``der(x)`` with ``x`` computed in an
  earlier Hall component (a loop that holds both ``x`` and ``der(x)`` is a differential equation to
  integrate, so it is not allowed);
* in *integral* causality only to integrate: matched to ``x`` (a state computed from its
  derivative), never to ``der(x)``;
* in *mixed* causality either way, so every MSO set is usable.

M is usable under a causality when some residual equation e leaves a rest that can be computed
that way. With the toolbox's conventions a differential constraint used as the residual
equation is evaluated in the chosen causality too, so the test is the same for every e.

Computation: integral causality needs a perfect matching of M \\ {e} in which every ``D_x`` takes
``x``: it exists for some e iff the graph with the ``D_x -- der(x)`` edges removed still matches
all unknowns of M. Derivative causality needs, for some e, a perfect matching with every ``D_x``
on ``der(x)`` and no Hall component holding a ``D_x`` together with its ``x``.

Example:
    >>> inc = [0b01, 0b11, 0b10]      # C: y = x ; D: (x, dx) ; E: dx = u  (x=bit0, dx=bit1)
    >>> mso_causality(inc, {1: (0, 1)}, 0b111)
    {'der': True, 'int': True, 'mixed': True}
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from spacecraft_fdi import native
from spacecraft_fdi.analysis.structure.dm import (
    alternating_reach,
    dm_decomposition,
    max_matching,
    underdetermined_reach,
)
from spacecraft_fdi.analysis.structure.graph import bits

CAUSALITIES: tuple[str, ...] = ("der", "int", "mixed")
"""Causality names: derivative, integral, mixed."""


def _unknowns(incidence: Sequence[int], mask: int) -> int:
    out = 0
    for e in bits(mask):
        out |= incidence[e]
    return out


def integral_ok(incidence: Sequence[int], differential: Mapping[int, tuple[int, int]],
                mso: int) -> bool:
    """True if MSO ``mso`` has a residual generator in integral causality."""
    diffs = [d for d in bits(mso) if d in differential]
    if not diffs:
        return True
    inc = list(incidence)
    for d in diffs:
        inc[d] = 1 << differential[d][0]
    n_x = bin(_unknowns(incidence, mso)).count("1")
    return len(max_matching(inc, mso)) == n_x


def derivative_ok(incidence: Sequence[int], differential: Mapping[int, tuple[int, int]],
                  mso: int) -> bool:
    """True if MSO ``mso`` has a residual generator in derivative causality."""
    diffs = [d for d in bits(mso) if d in differential]
    if not diffs:
        return True
    restricted = list(incidence)
    for d in diffs:
        restricted[d] = 1 << differential[d][1]
    n_x = bin(_unknowns(incidence, mso)).count("1")
    base = max_matching(restricted, mso)
    if len(base) != n_x:
        return False
    # Candidate residual equations: those whose removal leaves a perfect matching (restricted).
    free = 0
    for e in bits(mso):
        if e not in base:
            free |= 1 << e
    base_x = {x: e for e, x in base.items()}
    candidates = alternating_reach(restricted, free, base_x)
    for e in bits(candidates):
        rest = mso & ~(1 << e)
        mate = max_matching(restricted, rest, warm=base)
        if len(mate) != n_x:  # pragma: no cover - candidates always rematch
            continue
        mate_x = {x: q for q, x in mate.items()}
        # A loop holds D_x and x iff the equation computing x depends (transitively) on D_x.
        for d in diffs:
            if d != e and alternating_reach(incidence, 1 << mate_x[differential[d][0]],
                                            mate_x) >> d & 1:
                break
        else:
            return True
    return False


def mso_causality(incidence: Sequence[int], differential: Mapping[int, tuple[int, int]],
                  mso: int) -> dict[str, bool]:
    """Return ``{"der": .., "int": .., "mixed": True}`` for the MSO set ``mso`` (bitmask)."""
    return {
        "der": derivative_ok(incidence, differential, mso),
        "int": integral_ok(incidence, differential, mso),
        "mixed": True,
    }


DER = 1
"""Bit of :func:`causality_flags`: usable in derivative causality."""
INT = 2
"""Bit of :func:`causality_flags`: usable in integral causality."""


def causality_flags(incidence: Sequence[int], differential: Mapping[int, tuple[int, int]],
                    masks: Sequence[int], *, engine: str | None = None) -> bytes:
    """:func:`mso_causality` of many MSO sets at once: one byte per mask, ``DER | INT`` bits.

    ``engine="auto"`` runs the C twin (``_msoc.causality``) when it is built and the structure
    has at most 64 equations and unknowns, the Python tests above otherwise; ``"python"``
    forces them; ``None`` is the process default (``spacecraft_fdi/native``). Both give the
    same bytes (test/analysis/test_analysis_structural_bulk.py).

    Example:
        >>> list(causality_flags([0b01, 0b11, 0b10], {1: (0, 1)}, [0b111]))
        [3]

    Raises:
        UnknownEngine: an unknown ``engine`` (``native`` is taken as ``auto``: the Python tests
            run where C cannot).
    """
    engine = native.resolve(engine, what="causality")
    km = native.kernel("mso", "auto" if engine == "native" else engine, what="causality")
    width = max((m.bit_length() for m in incidence), default=0)
    if km is not None and 0 < len(incidence) <= 64 and width <= 64:
        diffs = [(d, lo, hi) for d, (lo, hi) in differential.items()]
        return bytes(km.causality(list(incidence), diffs, list(masks)))
    dmask = 0
    for d in differential:
        dmask |= 1 << d
    out = bytearray(len(masks))
    for i, m in enumerate(masks):
        if not m & dmask:
            out[i] = DER | INT
            continue
        out[i] = (DER if derivative_ok(incidence, differential, m) else 0) | (
            INT if integral_ok(incidence, differential, m) else 0)
    return bytes(out)


def _plus_of(incidence: Sequence[int], mask: int) -> int:
    mate = max_matching(incidence, mask)
    mate_x = {x: e for e, x in mate.items()}
    free = 0
    for e in bits(mask):
        if e not in mate:
            free |= 1 << e
    return alternating_reach(incidence, free, mate_x)


def _minus_rows(incidence: Sequence[int], mask: int, columns: int) -> tuple[int, int]:
    """Underdetermined part (rows, columns) of ``mask`` over the unknowns ``columns``.

    Columns no equation of ``mask`` holds count as unmatched unknowns (as in a matrix DM).
    """
    mate = max_matching(incidence, mask, allowed=columns)
    matched_x = 0
    for x in mate.values():
        matched_x |= 1 << x
    return underdetermined_reach(incidence, mask, columns & ~matched_x, mate)


def causal_plus(incidence: Sequence[int], differential: Mapping[int, tuple[int, int]],
                mask: int, causality: str) -> int:
    """The overdetermined part of ``mask`` usable under ``causality`` (Frisk et al. 2012).

    The algorithms of the Fault Diagnosis Toolbox's ``Mplus(X, causality)``: mixed is M+;
    integral repeatedly removes what needs a differentiation (the underdetermined part once the
    ``D_x -- der(x)`` edges are cut); derivative grows the set of unknowns computable without
    integration and keeps the overdetermined part of the equations using only those.
    """
    if causality == "mixed":
        return _plus_of(incidence, mask)
    diffs = {d: v for d, v in differential.items() if mask >> d & 1}
    if causality == "int":
        cut = list(incidence)
        for d, (lo, _hi) in diffs.items():
            cut[d] = 1 << lo
        g = mask
        while True:
            g = _plus_of(incidence, g)
            if not g:
                return 0
            cols = _unknowns(incidence, g)
            minus_e, minus_x = _minus_rows(cut, g, cols)
            if not minus_e:
                return g
            drop = 0
            for e in bits(g):
                if incidence[e] & minus_x:
                    drop |= 1 << e
            g &= ~drop
    if causality != "der":
        raise ValueError(f"unknown causality '{causality}'")
    cols = _unknowns(incidence, mask)
    computed = 0
    while True:
        # Equations without the computed unknowns; drop differential constraints whose x is
        # not computed yet (they would integrate).
        reduced = [inc & ~computed for inc in incidence]
        gni = mask
        for d, (lo, _hi) in diffs.items():
            if not computed >> lo & 1:
                gni &= ~(1 << d)
        dm = dm_decomposition(reduced, gni)
        x1 = dm.plus_unknowns
        for _e, bx in dm.blocks:
            x1 |= bx
        x1 &= ~computed
        if not x1:
            break
        computed |= x1
    keep = mask
    for e in bits(mask):
        if incidence[e] & ~computed:
            keep &= ~(1 << e)
    return _plus_of(incidence, keep)
