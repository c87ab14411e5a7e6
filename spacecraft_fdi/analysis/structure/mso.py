# SPDX-License-Identifier: Apache-2.0
"""MSO enumeration: Krysander, Aslund and Nyberg's algorithm, made output-sensitive.

An MSO (minimal structurally overdetermined) set is a minimal set of equations with more
equations than unknowns; equivalently a circuit of the transversal matroid the bipartite graph
defines on the equations (independent = matchable into the unknowns). The search follows
Krysander, Aslund, Nyberg, "An efficient algorithm for finding minimal overconstrained
subsystems for model-based diagnosis", IEEE SMC-A 38(1), 2008 (Algorithm 2, with the
redundancy-reducing *lumping* of equivalence classes): ``FindMSO(M, R)`` returns the MSO sets
``S`` of the PSO set ``M`` that contain every equation of ``M`` outside ``R``; it removes one
equivalence class at a time (a class is the set of equations that leave M+ together) and passes
on only the classes not yet tried, so every MSO is found once.

Three additions keep it fast (every step works on Python-int bitmasks):

* **Fundamental circuits.** With a maximum matching of M, the fundamental circuit of an
  unmatched equation ``u`` is ``u`` plus the matched equations reachable from it by alternating
  paths. Their union is M+ and their overlaps give the matroid's connected components.
* **Decomposition at every node.** A PSO set whose matroid splits into components (e.g.
  independent sub-models) has as MSO sets the union of the components' MSO sets; each
  component is searched on its own, so k independent copies cost about k times one copy.
  When the equations that must be kept (outside R) lie in two components, no MSO can hold them
  all and the branch is cut -- this prunes the dead branches the plain algorithm explores.
* **Classes without re-matching.** Class of an unmatched equation ``u``: ``u`` plus the
  matched equations that only ``u``'s fundamental circuit covers; removing it keeps the rest of
  the matching valid. Only matched equations covered by two or more circuits need a re-match.
* **Dead branches settled at once.** A child must return the MSO sets containing its required
  set ``S`` (the equations it may no longer remove). Proper subsets of a circuit are
  independent, so when ``S`` is dependent the only candidate is ``S`` itself: the child is
  replaced by "emit ``S`` if it is an MSO set" (:func:`_required_deficiency`, a few augmenting
  paths inside ``S``). Most nodes of Krysander's search on dense random models are such dead
  branches (85% on the benchmark's dense family). At redundancy 2 every child is an MSO set
  and is emitted without a node.

Engines. The same search exists twice: in C (``_msoc.c``, an optional extension built on
install; 64-bit masks, so blocks of at most 64 equations and unknowns, where M+, components and
search are one call) and here in Python (any size). ``engine="auto"`` (default) uses C wherever
it applies, ``"python"`` forces this module's search, ``"native"`` refuses where C cannot run.
Both return the same sets (test/analysis/test_analysis_structural_engines.py).

Example:
    >>> inc = [0b01, 0b01, 0b11, 0b10]          # e0:{x0} e1:{x0} e2:{x0,x1} e3:{x1}
    >>> sorted(bin(m) for m in find_mso_masks(inc))
    ['0b11', '0b1101', '0b1110']
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from spacecraft_fdi import native
from spacecraft_fdi.analysis.structure.dm import alternating_reach, max_matching
from spacecraft_fdi.analysis.structure.graph import bits
from spacecraft_fdi.errors import AnalysisError

DEFAULT_LIMIT = 1_000_000
"""Default cap on the number of MSO sets (:class:`AnalysisError` beyond)."""

ENGINES = native.ENGINES
"""Search engines (``spacecraft_fdi/native``): ``auto`` (native where it applies), ``native``
(refused where it does not), ``python`` (the pure-Python search, always available)."""

NATIVE_MAX_EQUATIONS = 64
"""Largest search block (equations of one undecomposable PSO set) the native search takes."""


def native_available() -> bool:
    """Whether the C extension ``_msoc`` was built and imports."""
    return native.built("mso") is not None


def _native_refusal(n: int, km: Any) -> str:
    if km is None:
        return ("engine='native': the C extension spacecraft_fdi.native._msoc is "
                "not built (reinstall with a C compiler and Python headers, or use "
                "engine='auto')")
    return (f"engine='native': a search block of {n} equations exceeds "
            f"{NATIVE_MAX_EQUATIONS}; use engine='auto'")


def _flip_to(inc: Sequence[int], unmatched: list[int], circuits: list[int], w: int,
             mate_e: dict[int, int], mate_x: dict[int, int]) -> tuple[dict[int, int], int]:
    """Matching of the equations without ``w``: flip an alternating path from an unmatched
    equation whose fundamental circuit holds ``w``. Returns (matching, the equation used)."""
    for cand, c in zip(unmatched, circuits, strict=True):
        if c >> w & 1:
            u = cand
            break
    else:  # pragma: no cover - w is in M+, so in some fundamental circuit
        raise AnalysisError(f"internal: equation {w} in no fundamental circuit")
    parent: dict[int, tuple[int, int]] = {}   # eq -> (previous eq, var used to reach it)
    frontier = [u]
    seen = 1 << u
    while frontier and w not in parent:
        nxt = []
        for e in frontier:
            for x in bits(inc[e]):
                q = mate_x.get(x)
                if q is None or seen >> q & 1:
                    continue
                seen |= 1 << q
                parent[q] = (e, x)
                nxt.append(q)
        frontier = nxt
    mate = dict(mate_e)
    cur = w
    while cur != u:
        prev, x = parent[cur]
        mate[prev] = x
        cur = prev
    del mate[w]
    return mate, u


def _required_deficiency(inc: Sequence[int], s: int, mate_e: dict[int, int],
                         mate_x: dict[int, int]) -> int:
    """Rank deficiency of the required set ``s`` (0, 1, or 2 meaning "2 or more"), and for 1
    whether ``s`` is itself an MSO: returns 0, 1 (``s`` is an MSO), or 2 (dead branch).

    ``mate_e``/``mate_x`` is a matching of a superset of ``s``; restricted to ``s`` it is a
    matching of ``s`` missing at most the superset's unmatched equations, which are augmented
    by alternating paths inside ``s`` (an unknown is free when its mate is outside ``s``).
    """
    lo = [u for u in bits(s) if u not in mate_e]
    if not lo:
        return 0
    me = {e: x for e, x in mate_e.items() if s >> e & 1}
    mx = {x: e for e, x in me.items()}
    failed = -1
    for u in lo:
        via: dict[int, int] = {}           # unknown -> the equation it was reached from
        frontier = [u]
        seen_e = 1 << u
        seen_x = 0
        found = -1
        while frontier and found < 0:
            nxt = []
            for e in frontier:
                xs = inc[e] & ~seen_x
                seen_x |= xs
                for x in bits(xs):
                    via[x] = e
                    q = mx.get(x)
                    if q is None:
                        found = x
                        break
                    if not seen_e >> q & 1:
                        seen_e |= 1 << q
                        nxt.append(q)
                if found >= 0:
                    break
            frontier = nxt
        if found < 0:
            if failed >= 0:
                return 2
            failed = u
            continue
        x = found
        while True:
            e = via[x]
            prev = me.get(e)
            me[e] = x
            mx[x] = e
            if e == u:
                break
            x = prev  # type: ignore[assignment]
    if failed < 0:
        return 0
    # Deficiency 1: s is an MSO iff it is all overdetermined (reach of its unmatched equation).
    return 1 if alternating_reach(inc, 1 << failed, mx) == s else 2


class _Search:
    __slots__ = ("incidence", "limit", "nodes", "out")

    def __init__(self, incidence: Sequence[int], limit: int) -> None:
        self.incidence = incidence
        self.out: list[int] = []
        self.limit = limit
        self.nodes = 0

    def _emit(self, m: int) -> None:
        self.out.append(m)
        if len(self.out) > self.limit:
            raise AnalysisError(f"more than {self.limit} MSO sets; raise the limit "
                                "(limit=...) or analyse a smaller level")

    def node(self, m: int, r: int, mate_e: dict[int, int]) -> None:
        """Append to ``out`` the MSO sets of PSO set ``m`` that contain ``m & ~r``.

        Precondition: ``m & ~r`` is independent (matchable), else the caller has settled it.
        """
        self.nodes += 1
        inc = self.incidence
        unmatched = [u for u in bits(m) if u not in mate_e]
        if len(unmatched) == 1:
            self._emit(m)
            return
        mate_x = {x: e for e, x in mate_e.items()}
        circuits = [alternating_reach(inc, 1 << u, mate_x) for u in unmatched]
        required = m & ~r
        # Matroid components: merge overlapping fundamental circuits.
        comps: list[int] = []
        for c in circuits:
            merged = c
            keep = []
            for k in comps:
                if k & merged:
                    merged |= k
                else:
                    keep.append(k)
            keep.append(merged)
            comps = keep
        if len(comps) > 1:
            for k in comps:
                if required & ~k:
                    continue
                self.node(k, r & k, {e: x for e, x in mate_e.items() if k >> e & 1})
            return
        # Equivalence classes (Krysander's lumping) of the connected PSO set m.
        once = twice = 0
        for u, c in zip(unmatched, circuits, strict=True):
            c &= ~(1 << u)
            twice |= once & c
            once |= c
        classes: list[tuple[int, tuple[dict[int, int], dict[int, int]] | None]] = []
        for u, c in zip(unmatched, circuits, strict=True):
            classes.append(((1 << u) | (c & once & ~twice), None))
        shared = twice & r   # classes holding a must-keep equation are never removed
        while shared:
            w = (shared & -shared).bit_length() - 1
            mate2, used = _flip_to(inc, unmatched, circuits, w, mate_e, mate_x)
            mate2_x = {x: e for e, x in mate2.items()}
            free = 0
            for u in unmatched:
                if u != used:
                    free |= 1 << u
            plus = alternating_reach(inc, free, mate2_x)
            cls = m & ~plus
            classes.append((cls, (mate2, mate2_x)))
            shared &= ~cls
        removable = [(cls, mt) for cls, mt in classes if not cls & ~r]
        if not removable:
            return
        rest = 0
        for cls, _ in removable:
            rest |= cls
        last = len(unmatched) == 2   # every child is an MSO (redundancy 1)
        for cls, mt in removable:
            rest &= ~cls
            child = m & ~cls
            if last:
                self._emit(child)
                continue
            # An MSO of child holds the required set s; if s is dependent, s is the only
            # candidate (proper subsets of a circuit are independent): settle it here.
            s = child & ~rest
            me, mx = (mate_e, mate_x) if mt is None else mt
            d = _required_deficiency(inc, s, me, mx)
            if d == 1:
                self._emit(s)
            elif d == 0:
                if mt is None:
                    # Class of an unmatched equation: the rest of the matching stays maximum.
                    sub = {e: x for e, x in mate_e.items() if not cls >> e & 1}
                else:
                    sub = {e: x for e, x in mt[0].items() if child >> e & 1}
                self.node(child, rest, sub)


def _search(incidence: Sequence[int], limit: int, engine: str,
            ids: list[int], km: Any) -> tuple[list[int], int]:
    """Krysander search on a PSO structure (all equations); return (MSO masks, nodes).

    Masks are over ``ids`` (local equation i = bit ``ids[i]``). The native search runs when it
    is built and the block has at most 64 equations (``auto``), the Python one otherwise; both
    visit the same nodes and find the same sets.
    """
    if km is not None and len(incidence) <= NATIVE_MAX_EQUATIONS:
        if max(ids) < 64:
            return km.search(incidence, limit, ids)  # type: ignore[no-any-return]
        local, nodes = km.search(incidence, limit)
        return _relabel(local, ids), nodes
    if engine == "native":
        raise AnalysisError(_native_refusal(len(incidence), km))
    equations = (1 << len(incidence)) - 1
    mate_e = max_matching(incidence, equations)
    search = _Search(incidence, limit)
    search.node(equations, equations, mate_e)
    return _relabel(search.out, ids), search.nodes


def _plus(elems: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Restrict (id, unknowns) elements to their overdetermined part M+."""
    inc = [vm for _, vm in elems]
    everything = (1 << len(inc)) - 1
    mate_e = max_matching(inc, everything)
    mate_x = {x: e for e, x in mate_e.items()}
    free = 0
    for e in range(len(inc)):
        if e not in mate_e:
            free |= 1 << e
    plus = alternating_reach(inc, free, mate_x)
    return [el for i, el in enumerate(elems) if plus >> i & 1]


def _groups(elems: list[tuple[int, int]], cut: int) -> list[list[tuple[int, int]]]:
    """Connected components of the equations when the unknowns in ``cut`` are removed."""
    comps: list[tuple[int, list[tuple[int, int]]]] = []
    for el in elems:
        vm = el[1] & ~cut
        members = [el]
        keep = []
        for cm, cl in comps:
            if cm & vm:
                vm |= cm
                members += cl
            else:
                keep.append((cm, cl))
        keep.append((vm, members))
        comps = keep
    return [cl for _, cl in comps]


def _compress(incidence: list[int]) -> list[int]:
    """Renumber the unknowns of ``incidence`` 0..n-1 (small ints are faster bitmasks)."""
    allv = 0
    for vm in incidence:
        allv |= vm
    pos = {v: i for i, v in enumerate(bits(allv))}
    out = []
    for vm in incidence:
        m = 0
        for v in bits(vm):
            m |= 1 << pos[v]
        out.append(m)
    return out


def _relabel(local: list[int], ids: list[int]) -> list[int]:
    """Map masks over positions 0..len(ids)-1 to masks over ``ids`` (8-bit chunk tables)."""
    if ids == list(range(ids[0], ids[0] + len(ids))):
        shift = ids[0]
        return [m << shift for m in local] if shift else local
    tables = []
    for lo in range(0, len(ids), 8):
        gbits = [1 << i for i in ids[lo:lo + 8]]
        table = [0] * (1 << len(gbits))
        for q in range(1, len(table)):
            low = q & -q
            table[q] = table[q ^ low] | gbits[low.bit_length() - 1]
        tables.append(table)
    if len(tables) == 1:
        t0 = tables[0]
        return [t0[m] for m in local]
    out = []
    for m in local:
        gm = 0
        for table in tables:
            gm |= table[m & 0xFF]
            m >>= 8
        out.append(gm)
    return out


class _Composer:
    """MSO sets by decomposition: graph components, then cut unknowns, then the search."""

    def __init__(self, n_ids: int, limit: int, engine: str, km: Any) -> None:
        self.next_id = n_ids
        self.limit = limit
        self.engine = engine
        self.km = km
        self.nodes = 0
        self.direct = True

    def circuits(self, elems: list[tuple[int, int]]) -> list[int]:
        elems = _plus(elems)
        if not elems:
            return []
        groups = _groups(elems, 0)
        if len(groups) > 1:
            out: list[int] = []
            for g in groups:
                out += self.circuits(g)
            return out
        in_c = self.km is not None and len(elems) <= NATIVE_MAX_EQUATIONS
        best = None if in_c and self.direct else self._cut(elems)
        if best is None:
            inc = _compress([vm for _, vm in elems])
            found, nodes = _search(inc, self.limit, self.engine, [i for i, _ in elems], self.km)
            self.nodes += nodes
            return found
        v, parts = best
        return self._compose(v, parts)

    def _cut(self, elems: list[tuple[int, int]]) -> tuple[int, list] | None:
        """The unknown whose removal splits the equations best (None: no useful cut)."""
        allv = 0
        for _, vm in elems:
            allv |= vm
        n = len(elems)
        best = None
        best_score = 0
        for v in bits(allv):
            parts = _groups(elems, 1 << v)
            if len(parts) < 2:
                continue
            sizes = sorted(len(p) for p in parts)
            # Every part plus the virtual equation must be smaller than the whole.
            if any(n - s < 2 for s in sizes):
                continue
            score = n - sizes[-1]
            if score > best_score:
                best, best_score = (v, parts), score
        return best

    def _compose(self, v: int, parts: list[list[tuple[int, int]]]) -> list[int]:
        """Circuits across a cut unknown v: within each part, and pairwise through v."""
        out: list[int] = []
        through: list[list[int]] = []
        for part in parts:
            pid = self.next_id
            self.next_id += 1
            pbit = 1 << pid
            res = self.circuits([*part, (pid, 1 << v)])
            with_p = []
            for c in res:
                if c & pbit:
                    with_p.append(c & ~pbit)
                else:
                    out.append(c)
            through.append(with_p)
        for i in range(len(through)):
            for j in range(i + 1, len(through)):
                for a in through[i]:
                    for b in through[j]:
                        out.append(a | b)
                if len(out) > self.limit:
                    raise AnalysisError(f"more than {self.limit} MSO sets; raise the limit "
                                        "(limit=...) or analyse a smaller level")
        return out


def find_mso_masks(incidence: Sequence[int], equations: int | None = None, *,
                   limit: int = DEFAULT_LIMIT, engine: str | None = None) -> list[int]:
    """Return every MSO set (bitmask of equations) among ``equations`` (default: all).

    The order is the search order; sort the result for a canonical one. ``engine`` picks the
    inner search (:data:`ENGINES`); every engine returns the same sets.

    Raises:
        AnalysisError: more than ``limit`` MSO sets; an unknown ``engine``; ``engine="native"``
            where the C extension is not built or a search block exceeds 64 equations.
    """
    return _find(incidence, equations, limit=limit, engine=engine)[0]


def _find(incidence: Sequence[int], equations: int | None, *, limit: int,
          engine: str | None = None) -> tuple[list[int], int]:
    engine = native.resolve(engine, what="MSO search")
    km = native.kernel("mso", engine, what="MSO search")
    if equations is None:
        equations = (1 << len(incidence)) - 1
    elems = [(i, incidence[i]) for i in bits(equations)]
    if km is not None and 0 < len(elems) <= NATIVE_MAX_EQUATIONS:
        # Small enough for one native call: M+, components and search all in C.
        inc = _compress([vm for _, vm in elems])
        ids = [i for i, _ in elems]
        if max(inc).bit_length() <= 64:
            out, nodes = _search(inc, limit, engine, ids, km)
            if len(out) > limit:
                raise AnalysisError(f"more than {limit} MSO sets; raise the limit "
                                    "(limit=...) or analyse a smaller level")
            return out, nodes
    composer = _Composer(len(incidence), limit, engine, km)
    out = composer.circuits(elems)
    if len(out) > limit:
        raise AnalysisError(f"more than {limit} MSO sets; raise the limit "
                            "(limit=...) or analyse a smaller level")
    return out, composer.nodes


def count_search_nodes(incidence: Sequence[int], *, engine: str | None = None
                       ) -> tuple[int, int]:
    """Return (MSO count, Krysander search nodes visited): a cost measure for benchmarks."""
    out, nodes = _find(incidence, None, limit=DEFAULT_LIMIT, engine=engine)
    return len(out), nodes
