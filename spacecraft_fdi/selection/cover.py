# SPDX-License-Identifier: Apache-2.0
"""The covering program of ARR selection (paper §2.3): H, M1, M2, M3.

H is the fault-signature matrix (ARRs x faults, 1 where an ARR is sensitive to a fault) and
``M1 = H^T`` (faults x ARRs). Choosing ARRs is choosing columns ``x in {0,1}^m``:

* detectability (paper eq. 6): ``M1 x >= 1`` -- every detectable fault keeps an ARR;
* isolability (paper eq. 7): ``M2 x >= 1`` where each row of ``M2`` is the XOR of two rows of
  ``M1`` (ARRs holding exactly one of the two faults); all-zero rows, pairs the full set never
  isolates, are dropped;
* ``M3 = [M1; M2]`` and the program is ``min sum(x)`` subject to ``M3 x >= 1`` (eq. 8, 9).

Rows of ``M1`` for faults no ARR is sensitive to are all zero too: they are dropped as well
(an undetectable fault stays undetectable; the paper assumes there are none).

The *directional* variant replaces each XOR row by two rows, ``M1[i] AND NOT M1[j]`` ("fi
isolable from fj": an ARR reacts to fi and not to fj) and the reverse, dropping all-zero rows.
Its XOR row is the OR of the two, so covering the directional rows covers the paper's rows:
the directional program keeps everything the paper's keeps and, in addition, the directional
isolability matrix (:func:`spacecraft_fdi.analysis.signature.not_isolable_from`).

Example:
    >>> from spacecraft_fdi.analysis.result import Arr
    >>> arrs = [Arr("A", ("C1",), ("f1",), ()), Arr("B", ("C2",), ("f1", "f2"), ())]
    >>> m1, m2, m3, labels = cover_matrices(arrs, ("f1", "f2"))
    >>> m1.tolist(), m2.tolist(), labels
    ([[1, 1], [0, 1]], [[1, 0]], [('f1',), ('f2',), ('f1', 'f2')])
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.analysis.signature import signature_matrix
from spacecraft_fdi.errors import SelectionError

CRITERIA: tuple[str, ...] = ("directional", "pairwise", "strong")
"""Isolability criteria the selection can keep: directional (default), the paper's pairwise, or
``strong`` (the robust, exoneration-based pairs of :func:`strong_matrices`; needs the model)."""

RowLabel = tuple[str, ...]
"""A row of M3: ``(f,)`` detectability of f; ``(fi, fj)`` pairwise (XOR) isolability;
``(fi, "from", fj)`` directional isolability of fi from fj; ``(fi, "robust", fj)`` robust
isolability of fi from fj (strong criterion)."""


def natural_key(text: str) -> tuple[tuple[int, int | str], ...]:
    """Sort key ordering ``ARR2`` before ``ARR10`` (digit runs compare as numbers)."""
    return tuple((0, int(p)) if p.isdigit() else (1, p)
                 for p in re.findall(r"\d+|\D+", text))


def cover_matrices(arrs: Sequence[Arr], faults: Sequence[str]) -> tuple[
        np.ndarray, np.ndarray, np.ndarray, list[RowLabel]]:
    """Return the paper's ``(M1, M2, M3, row labels)`` for an ARR set.

    Args:
        arrs: The full ARR set (columns, in this order).
        faults: The faults (rows of M1, in this order).

    Returns:
        ``M1`` (detectable faults x ARRs), ``M2`` (isolable pairs x ARRs), ``M3 = [M1; M2]``
        (all uint8), and one label per row of ``M3``: ``(f,)`` then ``(fi, fj)``.
        Undetectable faults and never-isolable pairs have no row.
    """
    h = signature_matrix(arrs, faults)
    m1_full = h.T
    det = [i for i in range(len(faults)) if m1_full[i].any()]
    m1 = m1_full[det]
    labels: list[RowLabel] = [(faults[i],) for i in det]
    rows = []
    for a in range(len(faults)):
        for b in range(a + 1, len(faults)):
            row = m1_full[a] ^ m1_full[b]
            if row.any():
                rows.append(row)
                labels.append((faults[a], faults[b]))
    m2 = np.array(rows, dtype=np.uint8).reshape(len(rows), len(arrs))
    return m1, m2, np.vstack([m1, m2]).astype(np.uint8), labels


def directional_matrices(arrs: Sequence[Arr], faults: Sequence[str]) -> tuple[
        np.ndarray, np.ndarray, np.ndarray, list[RowLabel]]:
    """Like :func:`cover_matrices` with directional isolability rows.

    Row ``(fi, "from", fj)`` of ``M2`` holds the ARRs sensitive to fi and not to fj; all-zero
    rows (fi never isolable from fj) are dropped.
    """
    h = signature_matrix(arrs, faults)
    m1_full = h.T
    det = [i for i in range(len(faults)) if m1_full[i].any()]
    m1 = m1_full[det]
    labels: list[RowLabel] = [(faults[i],) for i in det]
    blocks = []
    not_m1 = 1 - m1_full
    for a in det:  # an undetectable fi has only zero rows
        rows = m1_full[a][None, :] & not_m1
        nz = np.flatnonzero(rows.any(axis=1))
        nz = nz[nz != a]
        blocks.append(rows[nz])
        labels.extend((faults[a], "from", faults[b]) for b in nz)
    m2 = (np.vstack(blocks) if blocks else np.zeros((0, len(arrs)))).astype(np.uint8)
    m2 = m2.reshape(-1, len(arrs))
    return m1, m2, np.vstack([m1, m2]).astype(np.uint8), labels


def strong_matrices(arrs: Sequence[Arr], faults: Sequence[str], s: np.ndarray,
                    g: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[RowLabel]]:
    """Like :func:`cover_matrices` with robust (strong-sensitivity) isolability rows.

    Args:
        arrs: The ARR set (columns).
        faults: The faults.
        s: Strong-sensitivity matrix (ARRs x faults, 1 where the fault enters the generated
            residual directly or through its derivative; see
            :mod:`spacecraft_fdi.selection.sensitivity`).
        g: Generated-residual signature (ARRs x faults, 1 where the fault enters at all).

    Detectability rows are ``M1`` (structural, as before). Row ``(fi, "robust", fj)`` of ``M2``
    holds the ARRs with ``S[fj] = 1`` and ``G[fi] = 0``: quiet under fi, their quietness rules
    fj out. All-zero rows (fi never robustly isolable from fj in this set) are dropped.

    Example:
        >>> import numpy as np
        >>> from spacecraft_fdi.analysis.result import Arr
        >>> arrs = [Arr("A", ("C1",), ("f1", "f2"), ()), Arr("B", ("C2",), ("f2",), ())]
        >>> s = np.array([[1, 0], [0, 1]]); g = np.array([[1, 1], [0, 1]])
        >>> _, m2, _, labels = strong_matrices(arrs, ("f1", "f2"), s, g)
        >>> m2.tolist(), labels[2:]
        ([[0, 1]], [('f1', 'robust', 'f2')])
    """
    h = signature_matrix(arrs, faults)
    m1_full = h.T
    det = [i for i in range(len(faults)) if m1_full[i].any()]
    m1 = m1_full[det]
    labels: list[RowLabel] = [(faults[i],) for i in det]
    s_t = np.asarray(s, dtype=np.uint8).T  # faults x ARRs
    quiet = 1 - np.asarray(g, dtype=np.uint8).T
    if s_t.shape != m1_full.shape or quiet.shape != m1_full.shape:
        raise SelectionError(f"S and G must be {len(arrs)} ARRs x {len(faults)} faults, got "
                         f"{np.shape(s)} and {np.shape(g)}")
    rows = []
    for i in range(len(faults)):
        for j in range(len(faults)):
            if i == j:
                continue
            row = quiet[i] & s_t[j]
            if row.any():
                rows.append(row)
                labels.append((faults[i], "robust", faults[j]))
    m2 = np.array(rows, dtype=np.uint8).reshape(len(rows), len(arrs))
    return m1, m2, np.vstack([m1, m2]).astype(np.uint8), labels


def unique_rows(m: np.ndarray) -> np.ndarray:
    """Distinct rows of a 0/1 matrix, in order of first appearance."""
    m = np.ascontiguousarray(m, dtype=np.uint8)
    if m.shape[0] == 0:
        return m
    packed = np.packbits(m, axis=1)
    seen: dict[bytes, int] = {}
    for i, row in enumerate(packed):
        seen.setdefault(row.tobytes(), i)
    return m[np.fromiter(seen.values(), dtype=np.int64, count=len(seen))]


def reduce_rows(m3: np.ndarray, *, chunk: int = 2048) -> np.ndarray:
    """Drop duplicate rows and rows that contain another row (covering the subset covers them).

    The feasible set of ``M3 x >= 1`` is unchanged; solvers run on the smaller matrix. Rows are
    kept in order of first appearance (deterministic for a given matrix).
    """
    uniq = unique_rows(m3)
    if len(uniq) <= 1:
        return uniq
    u = uniq.astype(np.float32)
    comp = (1.0 - u).T
    redundant = np.zeros(len(u), dtype=bool)
    for start in range(0, len(u), chunk):
        # outside[k, i] = ARRs in row k and not in row i; 0 means row k is a subset of row i
        outside = u[start:start + chunk] @ comp
        idx = np.arange(start, min(start + chunk, len(u)))
        outside[idx - start, idx] = 1.0
        redundant |= np.any(outside == 0.0, axis=0)
    return uniq[~redundant]
