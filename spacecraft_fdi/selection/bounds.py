# SPDX-License-Identifier: Apache-2.0
"""Lower bounds on a selection's size, shared by the exact search and the ILP.

A selection gives each fault the code "the selected ARRs sensitive to it". Isolating a set T
of faults pairwise needs distinct codes, directionally an antichain of codes; the fewest ARRs
that can give them are :func:`distinct_bound` and :func:`antichain_bound` (Sperner).
:func:`code_bound_cuts` turns a greedy clique of pairwise-isolable faults into one valid
inequality for the ILP (``solvers.py``); the exact code search (``exact.py``) prunes with the
same bounds. This module sits below both, so neither imports the other for them.

Example:
    >>> antichain_bound(20), distinct_bound(7)
    (6, 3)
"""

from __future__ import annotations

import numpy as np

Cut = tuple[np.ndarray, int]
"""A valid inequality ``sum(x[mask]) >= rhs`` over the columns (``mask`` bool, length m)."""


def antichain_bound(t: int) -> int:
    """Fewest ground elements k with an antichain of ``t`` subsets: ``C(k, k//2) >= t``.

    Sperner's theorem: the largest antichain of subsets of a k-set has ``C(k, floor(k/2))``
    members. ``antichain_bound(20) == 6`` (C(6, 3) = 20).
    """
    from math import comb

    k = 0
    while comb(k, k // 2) < t:
        k += 1
    return k


def distinct_bound(t: int) -> int:
    """Fewest bits k giving ``t`` distinct non-zero codes: ``2**k - 1 >= t``."""
    return max(0, int(t).bit_length()) if t > 0 else 0


def code_bound_cuts(h: np.ndarray, *, directional: bool) -> list[Cut]:
    """Sperner-type cuts from a signature matrix ``h`` (ARRs x faults, 0/1).

    A selection gives fault f the code ``{selected ARRs sensitive to f}``. Take a set T of
    faults that the full set isolates pairwise (a greedy clique, highest degree first):

    * directional (every ordered pair of T isolable: fi's code not inside fj's): the codes of T
      form an antichain; ARRs holding all of T or none of it add the same bit to every code, so
      the ARRs that *split* T alone must number ``antichain_bound(|T|)``;
    * pairwise (distinct codes) with detectability (non-zero codes): the ARRs meeting T number
      at least ``distinct_bound(|T|)``.

    Returns at most one cut (none when T has fewer than 3 faults: nothing beyond the rows).
    """
    h = np.asarray(h, dtype=bool)
    if h.ndim != 2 or h.shape[0] == 0:
        return []
    hf = h.astype(np.float32)
    only = hf.T @ (1.0 - hf)            # only[i, j]: ARRs with fault i and not fault j
    if directional:
        adj = (only > 0) & (only.T > 0)
    else:
        adj = (only + only.T) > 0
    det = h.any(axis=0)
    adj &= det[:, None] & det[None, :]
    np.fill_diagonal(adj, False)
    order = sorted(np.flatnonzero(det), key=lambda i: (-int(adj[i].sum()), int(i)))
    clique: list[int] = []
    for i in order:
        if all(adj[i, j] for j in clique):
            clique.append(int(i))
    if len(clique) < 3:
        return []
    inside = h[:, clique].sum(axis=1)
    if directional:
        mask = (inside > 0) & (inside < len(clique))
        rhs = antichain_bound(len(clique))
    else:
        mask = inside > 0
        rhs = distinct_bound(len(clique))
    return [(mask, int(rhs))]
