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

Example:
    >>> inc = [0b01, 0b01, 0b11, 0b10]          # e0:{x0} e1:{x0} e2:{x0,x1} e3:{x1}
    >>> sorted(bin(m) for m in find_mso_masks(inc))
    ['0b11', '0b1101', '0b1110']
"""

from __future__ import annotations

from collections.abc import Sequence

from spacecraft_fdi.analysis.structure.dm import alternating_reach, max_matching
from spacecraft_fdi.analysis.structure.graph import bits
from spacecraft_fdi.errors import AnalysisError

DEFAULT_LIMIT = 1_000_000
"""Default cap on the number of MSO sets (:class:`AnalysisError` beyond)."""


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


class _Search:
    __slots__ = ("incidence", "limit", "nodes", "out")

    def __init__(self, incidence: Sequence[int], limit: int) -> None:
        self.incidence = incidence
        self.out: list[int] = []
        self.limit = limit
        self.nodes = 0

    def node(self, m: int, r: int, mate_e: dict[int, int]) -> None:
        """Append to ``out`` the MSO sets of PSO set ``m`` that contain ``m & ~r``."""
        self.nodes += 1
        inc = self.incidence
        unmatched = [u for u in bits(m) if u not in mate_e]
        if len(unmatched) == 1:
            self.out.append(m)
            if len(self.out) > self.limit:
                raise AnalysisError(f"more than {self.limit} MSO sets; raise the limit "
                                    "(limit=...) or analyse a smaller level")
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
        classes: list[tuple[int, dict[int, int] | None]] = []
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
            classes.append((cls, {e: x for e, x in mate2.items() if plus >> e & 1}))
            shared &= ~cls
        removable = [(cls, mt) for cls, mt in classes if not cls & ~r]
        if not removable:
            return
        rest = 0
        for cls, _ in removable:
            rest |= cls
        for cls, mt in removable:
            rest &= ~cls
            if mt is None:
                # Class of an unmatched equation: the rest of the matching stays maximum.
                mt = {e: x for e, x in mate_e.items() if not cls >> e & 1}
            self.node(m & ~cls, rest, mt)


def _search(incidence: Sequence[int], limit: int) -> tuple[list[int], int]:
    """Krysander search on a PSO structure (all equations); return (MSO masks, nodes)."""
    equations = (1 << len(incidence)) - 1
    mate_e = max_matching(incidence, equations)
    search = _Search(incidence, limit)
    search.node(equations, equations, mate_e)
    return search.out, search.nodes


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


class _Composer:
    """MSO sets by decomposition: graph components, then cut unknowns, then the search."""

    def __init__(self, n_ids: int, limit: int) -> None:
        self.next_id = n_ids
        self.limit = limit
        self.nodes = 0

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
        best = self._cut(elems)
        if best is None:
            inc = _compress([vm for _, vm in elems])
            local, nodes = _search(inc, self.limit)
            self.nodes += nodes
            ids = [i for i, _ in elems]
            res = []
            for lm in local:
                gm = 0
                for b in bits(lm):
                    gm |= 1 << ids[b]
                res.append(gm)
            return res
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
                   limit: int = DEFAULT_LIMIT) -> list[int]:
    """Return every MSO set (bitmask of equations) among ``equations`` (default: all).

    The order is the search order; sort the result for a canonical one.

    Raises:
        AnalysisError: more than ``limit`` MSO sets.
    """
    return _find(incidence, equations, limit=limit)[0]


def _find(incidence: Sequence[int], equations: int | None, *, limit: int) -> tuple[list[int], int]:
    if equations is None:
        equations = (1 << len(incidence)) - 1
    elems = [(i, incidence[i]) for i in bits(equations)]
    composer = _Composer(len(incidence), limit)
    out = composer.circuits(elems)
    if len(out) > limit:
        raise AnalysisError(f"more than {limit} MSO sets; raise the limit "
                            "(limit=...) or analyse a smaller level")
    return out, composer.nodes


def count_search_nodes(incidence: Sequence[int]) -> tuple[int, int]:
    """Return (MSO count, Krysander search nodes visited): a cost measure for benchmarks."""
    out, nodes = _find(incidence, None, limit=DEFAULT_LIMIT)
    return len(out), nodes
