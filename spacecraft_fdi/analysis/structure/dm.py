# SPDX-License-Identifier: Apache-2.0
"""Maximum matching and the Dulmage-Mendelsohn decomposition on bitmask structures.

A structure here is a sequence ``incidence`` of bitmasks (equation i -> unknowns). A matching
is a dict ``equation -> unknown``. The overdetermined part M+ of a set of equations is the set
of equations reachable from an unmatched equation by an alternating path (equation -> one of its
unknowns -> the equation matched to it ...) for any maximum matching; the underdetermined part
M- is reachable likewise from unmatched unknowns; the just-determined rest M0 splits into Hall
components (strongly connected blocks), listed in computation order.

Example:
    >>> inc = [0b01, 0b01, 0b11, 0b10]          # e0:{x0} e1:{x0} e2:{x0,x1} e3:{x1}
    >>> d = dm_decomposition(inc)
    >>> d.redundancy, sorted(bits_list(d.plus_equations))
    (2, [0, 1, 2, 3])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from spacecraft_fdi.analysis.structure.graph import bits


def bits_list(mask: int) -> list[int]:
    """Indices of the set bits of ``mask``."""
    return list(bits(mask))


def _augment(u: int, incidence: Sequence[int], mate_e: dict[int, int], mate_x: dict[int, int],
             allowed: int, seen: list[int]) -> bool:
    """Try to match equation ``u`` by an augmenting path (DFS); ``seen[0]`` masks visited vars."""
    cand = incidence[u] & allowed & ~seen[0]
    for x in bits(cand):
        if x not in mate_x:
            mate_x[x] = u
            mate_e[u] = x
            return True
    for x in bits(cand):
        if seen[0] >> x & 1:
            continue
        seen[0] |= 1 << x
        v = mate_x[x]
        if _augment(v, incidence, mate_e, mate_x, allowed, seen):
            mate_x[x] = u
            mate_e[u] = x
            return True
    return False


def max_matching(incidence: Sequence[int], equations: int, *, warm: dict[int, int] | None = None,
                 allowed: int = -1) -> dict[int, int]:
    """Return a maximum matching (equation -> unknown) of the equations in bitmask ``equations``.

    ``warm`` is a matching to start from (entries outside ``equations`` are dropped); ``allowed``
    masks the unknowns that may be used.
    """
    mate_e: dict[int, int] = {}
    mate_x: dict[int, int] = {}
    if warm:
        for e, x in warm.items():
            if equations >> e & 1 and allowed >> x & 1:
                mate_e[e] = x
                mate_x[x] = e
    for u in bits(equations):
        if u in mate_e:
            continue
        # Greedy first, then an augmenting path.
        free = incidence[u] & allowed
        for x in bits(free):
            if x not in mate_x:
                mate_e[u] = x
                mate_x[x] = u
                break
        else:
            _augment(u, incidence, mate_e, mate_x, allowed, [0])
    return mate_e


def alternating_reach(incidence: Sequence[int], start: int, mate_x: dict[int, int]) -> int:
    """Equations reachable from the equations in ``start`` by alternating paths (bitmask)."""
    reach = start
    frontier = start
    seen_x = 0
    while frontier:
        xs = 0
        for e in bits(frontier):
            xs |= incidence[e]
        xs &= ~seen_x
        seen_x |= xs
        new = 0
        for x in bits(xs):
            e = mate_x.get(x)
            if e is not None:
                new |= 1 << e
        frontier = new & ~reach
        reach |= new
    return reach


@dataclass(frozen=True)
class DMDecomposition:
    """Dulmage-Mendelsohn decomposition of a set of equations (bitmasks).

    Attributes:
        minus_equations, minus_unknowns: The structurally underdetermined part M-.
        blocks: Hall components of M0 as (equations, unknowns), in computation order.
        plus_equations, plus_unknowns: The structurally overdetermined part M+.
        redundancy: Structural redundancy |M+| - |X(M+)| (= number of unmatched equations).
        matching: The maximum matching used (equation -> unknown).
    """

    minus_equations: int
    minus_unknowns: int
    blocks: tuple[tuple[int, int], ...]
    plus_equations: int
    plus_unknowns: int
    redundancy: int
    matching: dict[int, int]

    @property
    def zero_equations(self) -> int:
        """Equations of the just-determined part M0."""
        out = 0
        for e, _ in self.blocks:
            out |= e
        return out


def underdetermined_reach(incidence: Sequence[int], equations: int, unmatched_x: int,
                          mate_e: dict[int, int]) -> tuple[int, int]:
    """M-: (equations, unknowns) reached from the unmatched unknowns by alternating paths.

    Unknown -> the equations (of ``equations``) containing it -> their matched unknowns, until
    nothing new is reached.
    """
    minus_x = unmatched_x
    minus_e = 0
    frontier = unmatched_x
    while frontier:
        new_e = 0
        for e in bits(equations & ~minus_e):
            if incidence[e] & frontier:
                new_e |= 1 << e
        minus_e |= new_e
        new_x = 0
        for e in bits(new_e):
            new_x |= 1 << mate_e[e]
        frontier = new_x & ~minus_x
        minus_x |= new_x
    return minus_e, minus_x


def dm_decomposition(incidence: Sequence[int], equations: int | None = None) -> DMDecomposition:
    """Return the DM decomposition of the equations ``equations`` (default: all)."""
    if equations is None:
        equations = (1 << len(incidence)) - 1
    mate_e = max_matching(incidence, equations)
    mate_x = {x: e for e, x in mate_e.items()}
    unmatched_e = equations & ~sum(1 << e for e in mate_e)
    plus = alternating_reach(incidence, unmatched_e, mate_x)
    xs_all = 0
    for e in bits(equations):
        xs_all |= incidence[e]
    plus_x = 0
    for e in bits(plus):
        plus_x |= incidence[e]
    unmatched_x = xs_all & ~sum(1 << x for x in mate_x)
    minus_e, minus_x = underdetermined_reach(incidence, equations & ~plus, unmatched_x, mate_e)
    zero = equations & ~plus & ~minus_e
    blocks = hall_components(incidence, zero, mate_e, mate_x)
    return DMDecomposition(minus_e, minus_x, blocks, plus, plus_x,
                           bin(unmatched_e).count("1"), mate_e)


def hall_components(incidence: Sequence[int], equations: int, mate_e: dict[int, int],
                    mate_x: dict[int, int]) -> tuple[tuple[int, int], ...]:
    """Hall components (fine blocks) of a just-determined set, in computation order.

    Every equation of ``equations`` must be matched by ``mate_e`` to an unknown it contains and
    the set must contain no unmatched unknown of its own. Block B comes before block C when C
    uses an unknown computed in B. Tarjan's SCC on equations: e -> the equations matched to the
    other unknowns of e (its inputs).
    """
    nodes = bits_list(equations)
    succ: dict[int, list[int]] = {}
    for e in nodes:
        deps = []
        for x in bits(incidence[e] & ~(1 << mate_e[e])):
            d = mate_x.get(x)
            if d is not None and equations >> d & 1:
                deps.append(d)
        succ[e] = deps
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on: set[int] = set()
    stack: list[int] = []
    out: list[tuple[int, int]] = []
    counter = 0
    for root in nodes:
        if root in index:
            continue
        work = [(root, 0)]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, i = work[-1]
            if i < len(succ[v]):
                work[-1] = (v, i + 1)
                w = succ[v][i]
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, 0))
                elif w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    p = work[-1][0]
                    low[p] = min(low[p], low[v])
                if low[v] == index[v]:
                    comp_e = comp_x = 0
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp_e |= 1 << w
                        comp_x |= 1 << mate_e[w]
                        if w == v:
                            break
                    out.append((comp_e, comp_x))
    # Tarjan emits a component after all components it depends on: computation order.
    return tuple(out)
