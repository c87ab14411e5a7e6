# SPDX-License-Identifier: Apache-2.0
"""Fault-signature matrix, detectability and (directional) isolability of an ARR set.

These are the criteria every mode shares once it has its ARRs:

* detectable (Theorem 1): some ARR is sensitive to the fault;
* ``fi`` isolable from ``fj`` (directional): some ARR is sensitive to ``fi`` and not to ``fj``;
* Theorem 2 (pairwise): ``fi`` and ``fj`` isolable if some ARR holds exactly one of them, i.e.
  isolable one way or the other. The paper's test; it hides one-way failures.

Example:
    >>> from spacecraft_fdi.analysis.result import Arr
    >>> arrs = [Arr("A", ("C1",), ("f1", "f2"), ()), Arr("B", ("C2",), ("f2",), ())]
    >>> not_isolable_from(arrs, ("f1", "f2"))
    {'f1': ('f2',), 'f2': ()}
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from spacecraft_fdi.analysis.result import Arr


def signature_matrix(arrs: Sequence[Arr], faults: Sequence[str]) -> np.ndarray:
    """Return H (len(arrs) x len(faults), uint8): 1 where an ARR is sensitive to a fault."""
    col = {f: j for j, f in enumerate(faults)}
    h = np.zeros((len(arrs), len(faults)), dtype=np.uint8)
    for i, arr in enumerate(arrs):
        for f in arr.faults:
            if f in col:
                h[i, col[f]] = 1
    return h


def detectable_faults(arrs: Iterable[Arr], faults: Sequence[str]) -> tuple[str, ...]:
    """Faults (in the given order) that at least one ARR is sensitive to."""
    seen = set().union(*(set(a.faults) for a in arrs)) if arrs else set()
    return tuple(f for f in faults if f in seen)


def not_isolable_from(arrs: Sequence[Arr], faults: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """Directional isolability: fault -> faults it is NOT isolable from (model order).

    ``fi`` is isolable from ``fj`` when some ARR reacts to ``fi`` and not to ``fj``. An
    undetectable fault is isolable from nothing.
    """
    supports = [set(a.faults) for a in arrs]
    out: dict[str, tuple[str, ...]] = {}
    for fi in faults:
        mine = [s for s in supports if fi in s]
        out[fi] = tuple(fj for fj in faults if fj != fi and all(fj in s for s in mine))
    return out


def pairwise_non_isolable(arrs: Sequence[Arr], faults: Sequence[str]) -> list[tuple[str, str]]:
    """Theorem 2: pairs of detectable faults that no ARR separates (no ARR holds exactly one)."""
    det = detectable_faults(arrs, faults)
    supports = [set(a.faults) for a in arrs]
    pairs = []
    for i, fi in enumerate(det):
        for fj in det[i + 1:]:
            if not any((fi in s) != (fj in s) for s in supports):
                pairs.append((fi, fj))
    return pairs


def ambiguity_groups(pairs: Iterable[tuple[str, str]], faults: Sequence[str]) -> tuple[
        tuple[str, ...], ...]:
    """Join non-isolable pairs into groups (connected components), each sorted, sorted overall."""
    parent = {f: f for f in faults}

    def find(x: str) -> str:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in pairs:
        parent[find(a)] = find(b)
    groups: dict[str, set[str]] = {}
    for a, b in pairs:
        groups.setdefault(find(a), set()).update((a, b))
    return tuple(sorted(tuple(sorted(g)) for g in groups.values()))
