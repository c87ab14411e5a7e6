# SPDX-License-Identifier: Apache-2.0
"""Exact minimum-count search for code-condition covers (branch and bound on fault codes).

The covering rows of the directional and pairwise criteria are *code conditions*: selecting the
ARRs S gives fault f the code ``{j in S : ARR j sensitive to f}``, and a row asks that some
selected ARR be sensitive to fi and not to fj (directional), to exactly one of fi, fj
(pairwise) or to f (detectability). :func:`min_cover` finds the fewest columns covering every
row by iterative deepening on the count k (``k = lo, lo + 1, ...``): "is there a cover of at
most k columns?", a depth-first search that

* branches on the uncovered row with the fewest candidate columns (one of them must be chosen;
  tried by rows covered, most first; later siblings exclude the columns tried before: each
  subset is visited once);
* keeps the faults partitioned by their current code (partition refinement by each chosen
  column). Inside a class every pair is still unresolved, so a set Q of its faults whose pairs
  are all *enforced* (some row of the program lies inside the pair's columns: a valid
  requirement of every cover; found greedily per class) needs, in the r columns still to be
  chosen, ``antichain_bound(|Q|)`` columns (directional: the codes of Q must become an
  antichain, Sperner) or ``ceil(log2 |Q|)`` (pairwise: distinct codes; the class of code 0,
  whose faults must also become detectable, ``bit_length(|Q|)``). Past r: the node is pruned;
* filters the candidates: a column c chosen next splits Q into ``Q & c`` and ``Q - c``, which
  the remaining ``r - 1`` columns must then resolve on their own; a column for which one part
  needs more than ``r - 1`` cannot be in any cover below this node and is dropped (as are
  columns that cover no uncovered row). A row left without candidates prunes the node. With
  one column left, the node just looks for a column lying in every uncovered row.

Every step is exact: a "no" at k proves the count is above k. :func:`lightest_cover` is the
tie-break at the proven count: the same nodes as a branch and bound on the weight (the rank
sum), equal weights going to the lexicographically first cover. The search runs in C
(``_coverc.c``, an optional extension: at most 64 faults per program, uint64 fault masks) or in
Python (any size, the same nodes in the same order); node and time limits make it return
"unknown" with the bound proven so far.

Example:
    >>> import numpy as np
    >>> h = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]], dtype=bool)  # ARRs x faults
    >>> rows = np.array([[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 0]], dtype=np.uint8)
    >>> res = min_cover(rows, h, directional=True)
    >>> res.status, res.count, res.x.nonzero()[0].tolist()
    ('optimal', 2, [2, 3])
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from spacecraft_fdi import native
from spacecraft_fdi.errors import SelectionError
from spacecraft_fdi.selection.bounds import antichain_bound, distinct_bound

NATIVE_MAX_FAULTS = 64
"""Most faults (after dropping faults no column holds) the native search takes."""

ENGINES = native.ENGINES

_NODE_CAP = 2**62
"""Node limits above this are this (the C search counts nodes in an int64)."""


def native_available() -> bool:
    """Whether the C extension ``_coverc`` was built and imports."""
    return native.built("cover") is not None


@dataclass(frozen=True)
class Prepared:
    """A covering program in the search's bitmask form.

    Attributes:
        rows: Per row, the bitmask of its columns (Python ints).
        colf: Per column, the bitmask of its faults (compressed: faults held by some column).
        adj: Per fault, the faults it forms an enforced pair with (both directions for
            directional).
        detf: Faults whose detectability is enforced (pairwise's code-0 class bound).
        n_faults: Faults after compression.
        directional: Criterion.
    """

    rows: list[int]
    colf: list[int]
    adj: list[int]
    detf: int
    n_faults: int
    directional: bool


@dataclass(frozen=True)
class Result:
    """What :func:`min_cover` returns.

    Attributes:
        status: ``"optimal"`` (count proven, ``x`` a cover of that size), ``"unknown"`` (a limit
            was hit: ``lower_bound`` proven, ``x`` ``None``) or ``"incumbent"`` (no cover below
            ``k_hi``: the caller's cover of ``k_hi`` columns is optimal; ``x`` ``None``).
        count: The proven count (``None`` when unknown).
        lower_bound: Proven lower bound on the count.
        x: Cover found (bool over columns) or ``None``.
        nodes: Search nodes visited.
        engine: ``"native"`` or ``"python"``.
    """

    status: str
    count: int | None
    lower_bound: int
    x: np.ndarray | None
    nodes: int
    engine: str

    def stats(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"exact_status": self.status, "exact_bound": self.lower_bound,
                "exact_nodes": self.nodes, "exact_engine": self.engine}


def _bits(mask_rows: np.ndarray) -> list[int]:
    """Each row of a 0/1 matrix as a Python int (bit j = column j)."""
    m = np.asarray(mask_rows, dtype=bool)
    if m.ndim != 2 or m.shape[1] == 0:
        return [0] * (m.shape[0] if m.ndim == 2 else 0)
    packed = np.packbits(m, axis=1, bitorder="little")
    return [int.from_bytes(row.tobytes(), "little") for row in packed]


def prepare(a: np.ndarray, h: np.ndarray, *, directional: bool) -> Prepared:
    """Bitmask form of a covering program whose columns have fault signatures ``h``.

    Args:
        a: Covering rows (rows x columns, 0/1), any code-condition rows (a reduced block).
        h: Columns x faults, 0/1 (``h[j, f]``: column j sensitive to fault f).
        directional: Criterion (directional or pairwise) of the enforced-pair bound.

    Enforced pairs are derived from the rows themselves (a row inside the pair's columns), so
    the bound is valid for any such rows, reduced or not; the rows define feasibility.

    Raises:
        SelectionError: shapes that do not match.
    """
    a = np.asarray(a)
    h = np.asarray(h, dtype=bool)
    if a.ndim != 2 or h.ndim != 2 or h.shape[0] != a.shape[1]:
        raise SelectionError(f"exact search: rows {a.shape} and column signatures {h.shape} "
                             "do not match (need rows x m and m x faults)")
    used = np.flatnonzero(h.any(axis=0))
    hc = h[:, used]
    n = len(used)
    rows = _bits(a)
    colf = _bits(hc)
    ab = a.astype(bool)
    hf = hc.astype(np.int32)
    # per row: faults every column holds (inter) and faults some column holds (union)
    if len(ab):
        cnt = ab.astype(np.int32) @ hf
        size = ab.sum(axis=1)[:, None]
        inter = cnt == size
        union = cnt > 0
    else:
        inter = union = np.zeros((0, n), dtype=bool)
    detf_arr = inter.any(axis=0)
    adjm = np.zeros((n, n), dtype=bool)
    if len(ab):
        # row inside {i and not j}: i in inter, j outside union
        adjm = (inter.astype(np.int32).T @ (~union).astype(np.int32)) > 0
        if directional:
            adjm = adjm & adjm.T
        else:
            adjm = adjm | adjm.T
            if len(ab) * n * n * max(1, a.shape[1]) <= 2e8:
                # mixed rows inside {exactly one of i, j}: complementary patterns over the row
                for row in ab:
                    p = hf[row]
                    both = p.T @ p
                    neither = (1 - p).T @ (1 - p)
                    adjm |= (both == 0) & (neither == 0)
    np.fill_diagonal(adjm, False)
    adj = _bits(adjm)
    detf = 0
    for i in np.flatnonzero(detf_arr):
        detf |= 1 << int(i)
    return Prepared(rows=rows, colf=colf, adj=adj, detf=detf, n_faults=n,
                    directional=directional)


@cache
def _need(t: int, directional: bool, zero: bool) -> int:
    """Columns a clique of t unresolved faults needs (see the module docstring)."""
    if t <= 1:
        return 0
    if directional:
        return antichain_bound(t)
    return distinct_bound(t) if zero else (t - 1).bit_length()


class _Limit(Exception):
    pass


class _Search:
    """The pure-Python search (same nodes, same order as ``_coverc.c``)."""

    def __init__(self, p: Prepared, node_limit: int, deadline: float,
                 weights: list[int] | None = None, x0: int = 0) -> None:
        self.p = p
        self.node_limit = node_limit
        self.deadline = deadline
        self.nodes = 0
        self.found: int | None = None
        # lightest(): branch and bound on the weight (see lightest_cover)
        self.w = weights
        self.byw = (sorted(range(len(p.colf)), key=lambda j: (weights[j], j))
                    if weights is not None else [])
        self.best_w = sum(weights[j] for j in _members(x0)) if weights is not None else 0
        self.best = x0      # the best cover so far (lightest_cover), x0 at first
        self.universe = 0
        for c in p.colf:
            self.universe |= c
        self.colrows = [0] * len(p.colf)
        for i, row in enumerate(p.rows):
            for j in _members(row):
                self.colrows[j] |= 1 << i

    def lex_first(self, a: int, b: int) -> bool:
        """Of two covers of equal size and weight, whether ``a`` comes first: it holds the
        lightest column (in the weight order) of the two's symmetric difference."""
        d = a ^ b
        for j in self.byw:
            if (d >> j) & 1:
                return bool((a >> j) & 1)
        return False

    def offer(self, cover: int, weight: int) -> None:
        """A cover found by the tie-break: kept when lighter, or as light and first."""
        if weight < self.best_w or (weight == self.best_w and self.lex_first(cover, self.best)):
            self.best, self.best_w = cover, weight
            self.found = cover

    def run(self, k: int) -> bool:
        """True when a cover of at most k columns exists (``self.found``)."""
        p = self.p
        allc = (1 << len(p.colf)) - 1
        classes = [self.universe] if self.universe & (self.universe - 1) else []
        return self._node(k, 0, allc, (1 << len(p.rows)) - 1, classes, self.universe, 0)

    def _node(self, r: int, chosen: int, cand: int, unc: int, classes: list[int],
              zero: int, cw: int) -> bool:
        p = self.p
        w = self.w
        self.nodes += 1
        if self.nodes > self.node_limit:
            raise _Limit
        if (self.nodes & 1023) == 0 and time.perf_counter() > self.deadline:
            raise _Limit
        if not unc:
            if w is not None:  # pruned above best_w before the node
                self.offer(chosen, cw)
                return False
            self.found = chosen
            return True
        if r == 0:
            return False
        # class bounds: a greedy clique of enforced pairs per class
        tight: list[tuple[int, bool]] = []
        for q in classes:
            isz = (q & ~zero) == 0
            rest = q & p.detf if (isz and not p.directional) else q
            clique = 0
            while rest:
                low = rest & -rest
                clique |= low
                rest &= p.adj[low.bit_length() - 1]
            need = _need(clique.bit_count(), p.directional, isz)
            if need > r:
                return False
            if need == r:
                tight.append((clique, isz))
        unc_rows = _members(unc)
        if r == 1:
            # one column left: it must lie in every uncovered row (lowest index first)
            inter = cand
            for i in unc_rows:
                inter &= p.rows[i]
            if w is not None:  # the lightest such column (first in the weight order)
                if inter:
                    bj = next(j for j in self.byw if (inter >> j) & 1)
                    if cw + w[bj] <= self.best_w:
                        self.offer(chosen | (1 << bj), cw + w[bj])
                return False
            if inter:
                self.found = chosen | (inter & -inter)
                return True
            return False
        useful = 0
        for i in unc_rows:
            useful |= p.rows[i]
        cand &= useful
        if tight:
            keep = 0
            for j in _members(cand):
                f = p.colf[j]
                ok = True
                for q, isz in tight:
                    inside = (q & f).bit_count()
                    if (_need(inside, p.directional, False) > r - 1
                            or _need(q.bit_count() - inside, p.directional, isz) > r - 1):
                        ok = False
                        break
                if ok:
                    keep |= 1 << j
            cand = keep
        if w is not None:
            # weight bound: k being the minimum count, every completion takes exactly r more
            # columns: the r lightest candidates at least
            lb, got = cw, 0
            for j in self.byw:
                if got >= r:
                    break
                if (cand >> j) & 1:
                    lb += w[j]
                    got += 1
            if got < r or lb > self.best_w:  # equal: ties go to lex_first's order
                return False
        best = -1
        best_n = -1
        for i in unc_rows:
            nc = (p.rows[i] & cand).bit_count()
            if nc == 0:
                return False
            if best < 0 or nc < best_n:
                best, best_n = i, nc
        branch = p.rows[best] & cand
        if w is not None:  # lightest first
            order = [j for j in self.byw if (branch >> j) & 1]
        else:  # candidates by rows covered (most first), then by index
            order = sorted(_members(branch),
                           key=lambda j: (-(self.colrows[j] & unc).bit_count(), j))
        for j in order:
            if w is not None and cw + w[j] > self.best_w:
                break  # lightest first: the rest are heavier still
            low = 1 << j
            cand &= ~low
            f = p.colf[j]
            child_classes = []
            for q in classes:
                for part in (q & f, q & ~f):
                    if part & (part - 1):
                        child_classes.append(part)
            if self._node(r - 1, chosen | low, cand, unc & ~self.colrows[j], child_classes,
                          zero & ~f, cw + w[j] if w is not None else 0):
                return True
        return False


def _members(mask: int) -> list[int]:
    """Set bits of ``mask``, ascending."""
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


def _use_native(p: Prepared, engine: str | None, what: str) -> Any:
    """The C search module to run on ``p`` under ``engine`` (``spacecraft_fdi/native``), or
    ``None`` for the Python one; refuses an unknown engine, or ``native`` where C cannot run."""
    engine = native.resolve(engine, what=what)
    km = native.kernel("cover", engine, what=what)
    if km is not None and p.n_faults <= NATIVE_MAX_FAULTS:
        return km
    if engine == "native":
        raise SelectionError(f"{what} engine='native' cannot run: the program has {p.n_faults} "
                             f"faults, more than {NATIVE_MAX_FAULTS}")
    return None


def _native_args(p: Prepared, k: int, node_limit: int, time_limit_s: float) -> tuple[Any, ...]:
    """The leading arguments of ``_coverc.decide`` / ``lightest`` (the buffers of
    ``_coverc.c``'s header: rows in W words per row, one uint64 per column and per fault)."""
    w = max(1, (len(p.colf) + 63) // 64)
    return (b"".join(row.to_bytes(8 * w, "little") for row in p.rows), len(p.rows), w,
            b"".join(c.to_bytes(8, "little") for c in p.colf),
            b"".join(c.to_bytes(8, "little") for c in [*p.adj, 0]), p.n_faults, p.detf,
            int(p.directional), int(k), min(int(node_limit), _NODE_CAP), float(time_limit_s))


def _array_of(mask: int, m: int) -> np.ndarray:
    """Bool array over m columns of a column bitmask."""
    return np.array([(mask >> j) & 1 for j in range(m)], dtype=bool)


def decide(p: Prepared, k: int, *, engine: str | None = None, node_limit: int = 10**12,
           time_limit_s: float = 1e9) -> tuple[str, int | None, int, str]:
    """Is there a cover of at most ``k`` columns? ``(status, cover mask, nodes, engine)``.

    ``status``: ``"yes"`` (the mask is a cover), ``"no"`` (proven: none), ``"unknown"``
    (``node_limit`` nodes or ``time_limit_s`` seconds reached).

    Raises:
        SelectionError: ``engine="native"`` where the extension is missing or the program has
            more than :data:`NATIVE_MAX_FAULTS` faults; an unknown engine.
    """
    km = _use_native(p, engine, "exact search")
    if km is not None:
        st, sel, nodes = km.decide(*_native_args(p, k, node_limit, time_limit_s))
        mask = None
        if st == 1:
            mask = 0
            for j in sel:
                mask |= 1 << int(j)
        return ({1: "yes", 0: "no"}.get(st, "unknown"), mask, int(nodes), "native")
    s = _Search(p, node_limit, time.perf_counter() + time_limit_s)
    try:
        ok = s.run(int(k))
    except _Limit:
        return "unknown", None, s.nodes, "python"
    return ("yes" if ok else "no"), s.found if ok else None, s.nodes, "python"


def min_cover(a: np.ndarray, h: np.ndarray, *, directional: bool, lo: int = 0,
              k_hi: int | None = None, engine: str | None = None, node_limit: int = 10**12,
              time_limit_s: float = 1e9) -> Result:
    """Fewest columns of ``a`` covering every row, proven by iterative deepening.

    Args:
        a: Covering rows (rows x m, 0/1) whose rows are code conditions of ``h``.
        h: Column signatures (m x faults).
        directional: Criterion of the rows (True: directional, False: pairwise).
        lo: A known lower bound (the deepening starts there).
        k_hi: Size of a cover the caller has: only counts below it are tried (``"incumbent"``
            when none exists).
        engine: ``"auto"`` (C when built and at most 64 faults), ``"native"`` or ``"python"``.
        node_limit: Nodes in all (over every k).
        time_limit_s: Seconds in all.

    Raises:
        SelectionError: bad shapes, a row no column covers, or an engine that cannot run.
    """
    t0 = time.perf_counter()
    a = np.asarray(a)
    p = prepare(a, h, directional=directional)
    m = a.shape[1]
    if any(r == 0 for r in p.rows):
        raise SelectionError("exact search: a row has no column (infeasible program)")
    hi = m if k_hi is None else min(int(k_hi), m + 1)
    k = max(0, int(lo))
    nodes = 0
    used = "python"
    while k < hi + (1 if k_hi is None else 0):
        left = time_limit_s - (time.perf_counter() - t0)
        if left <= 0 or nodes >= node_limit:
            return Result("unknown", None, k, None, nodes, used)
        st, mask, nn, used = decide(p, k, engine=engine, node_limit=node_limit - nodes,
                                    time_limit_s=left)
        nodes += nn
        if st == "unknown":
            return Result("unknown", None, k, None, nodes, used)
        if st == "yes":
            assert mask is not None
            x = _array_of(mask, m)
            return Result("optimal", int(x.sum()), int(x.sum()), x, nodes, used)
        k += 1
    return Result("incumbent", hi, hi, None, nodes, used)


@dataclass(frozen=True)
class Lightest:
    """What :func:`lightest_cover` returns.

    Attributes:
        status: ``"optimal"`` (the search finished: ``x`` is a cover of at most k columns of
            least weight) or ``"unknown"`` (a limit was hit: ``x`` is the lightest found).
        x: The cover (bool over columns): the caller's ``x0`` when nothing lighter was found.
        weight: Its weight.
        nodes: Search nodes visited.
        engine: ``"native"`` or ``"python"``.
    """

    status: str
    x: np.ndarray
    weight: int
    nodes: int
    engine: str


def lightest_cover(a: np.ndarray, h: np.ndarray, *, directional: bool, k: int,
                   weights: np.ndarray, x0: np.ndarray, engine: str | None = None,
                   node_limit: int = 10**12, time_limit_s: float = 1e9) -> Lightest:
    """The tie-break: the cover of ``k`` columns of least total weight, ``k`` the minimum count.

    Branch and bound over the nodes of :func:`decide` (same bounds and candidate filter), with
    two more prunes. No cover has fewer than k columns, so a node with r columns to go takes
    exactly r more: it is pruned when its weight plus its r lightest candidates exceeds the
    best weight so far, and, children being tried lightest first, so is every child from the
    first that exceeds it. Of covers of equal weight, the first in lexicographic order of
    their columns sorted lightest first wins (the one holding the lightest column of the two's
    symmetric difference), so the answer does not depend on the search order. ``x0`` (a cover
    of k columns, e.g. the count stage's) is the first incumbent: the result is never heavier,
    and on a limit it is the best found. With weights = ranks shifted to start at 1, the
    result is the lowest-rank minimum cover. ``k`` must be the minimum count (proven by
    :func:`min_cover`): above it the bound and the candidate filter are not valid and the
    result, still a cover no heavier than ``x0``, need not be the lightest.

    Example:
        >>> import numpy as np
        >>> h = np.array([[1, 0], [0, 1], [1, 1], [1, 0]], dtype=bool)  # ARRs x faults
        >>> rows = np.array([[1, 0, 0, 1], [0, 1, 1, 0]], dtype=np.uint8)
        >>> w = np.array([5, 3, 1, 2])
        >>> res = lightest_cover(rows, h, directional=True, k=2, weights=w,
        ...                      x0=np.array([1, 1, 0, 0], dtype=bool))
        >>> res.status, res.x.nonzero()[0].tolist(), res.weight
        ('optimal', [2, 3], 3)

    Raises:
        SelectionError: bad shapes, weights below 1, ``x0`` not a cover of k columns, or an
            engine that cannot run.
    """
    a = np.asarray(a)
    p = prepare(a, h, directional=directional)
    m = a.shape[1]
    wv = np.asarray(weights)
    x0 = np.asarray(x0, dtype=bool)
    if wv.shape != (m,) or x0.shape != (m,):
        raise SelectionError(f"tie-break: weights {wv.shape} and x0 {x0.shape} must both have "
                             f"shape ({m},), one entry per column")
    if not np.issubdtype(wv.dtype, np.integer) or (m and int(wv.min()) < 1):
        raise SelectionError("tie-break: weights must be integers >= 1")
    if int(x0.sum()) != k or not bool(np.all(a[:, x0].any(axis=1) if m else len(a) == 0)):
        raise SelectionError(f"tie-break: x0 is not a cover of {k} columns (k: the proven "
                             "minimum count)")
    km = _use_native(p, engine, "tie-break")
    w = [int(v) for v in wv]
    x0mask = _bits(x0[None, :])[0]
    if km is not None:
        words = max(1, (m + 63) // 64)
        st, sel, nodes, best = km.lightest(
            *_native_args(p, k, node_limit, time_limit_s),
            np.asarray(w, dtype=np.int64).tobytes(), x0mask.to_bytes(8 * words, "little"))
        x = x0.copy()
        if sel is not None:    # None: nothing beat x0
            x = np.zeros(m, dtype=bool)
            x[list(sel)] = True
        return Lightest("optimal" if st == 1 else "unknown", x, int(best), int(nodes),
                        "native")
    s = _Search(p, node_limit, time.perf_counter() + time_limit_s, w, x0mask)
    status = "optimal"
    try:
        s.run(int(k))
    except _Limit:
        status = "unknown"
    return Lightest(status, _array_of(s.best, m), int(s.best_w), s.nodes, "python")
