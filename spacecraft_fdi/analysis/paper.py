# SPDX-License-Identifier: Apache-2.0
"""The paper's diagnosability method on the weighted digraph: labels, AR nodes, ARRs, Step 5.

Definitions and steps of Liu et al. (2019), as read in METHOD.md §2-§3 and docs/paper-method.md:

* Step 1: strongly derivable vertices (Def. 4, forward through an in-degree-1 vertex and inverse
  through an in-degree-1 successor, to its fixed point) and fault-dependent derivable vertices
  (Def. 5: inverse through a strongly derivable vertex of in-degree 2 whose other predecessor is a
  fault).
* Step 2: further labels, forward (every predecessor labelled) and inverse through an output.
* Step 3: AR nodes (Def. 6); each qualifying pair of labels of one AR node is one ARR.
* Step 4: detectability (Theorem 1) and isolability (Theorem 2).
* Step 5: refinement of the non-isolable sets.

Two modes:

``paper``
    One pass, as the paper does. In Step 2 each predecessor contributes one label: a known signal
    its value ``{∅, v, ∅}``, a fault ``{f, ∅, ∅}``, an unknown its Step-1 label if it has one,
    else the first label Step 2 gave it. A label is never built through an equation that one of
    its contributing labels already uses. This reproduces the paper's published lists exactly.
    Step 5 removes a fault's equations from the labelled graph (dropping the ARRs through them)
    and re-checks detectability; no new labels are derived.
``complete``
    The same rules to a fixed point over every derivation path. Each label records which
    equation computes which vertex; a combination is rejected if it would compute one vertex by
    two equations or use one equation for two vertices. A derivation that computes, inside, the
    vertex it is computing is kept as a *closed* label of that vertex (an ARR candidate, never
    reused); so is a Step-1 label against these rules (varpi1's {∅, varpi1, C21} back through
    hx). Known signals always contribute their value. Def. 6 (2) is read at the fixed point too:
    a known signal's value paired with any label of it that carries a fault. Every ARR must be
    structurally overdetermined; one ARR is kept per redundant core. Step 5 reruns the whole
    analysis on the reduced model. A bound on the number of labels raises AnalysisError.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> d = derive(load_model().restrict("system"), mode="paper")
    >>> [a.node for a in d.arrs]
    ['varpi1', 'varpi2', 'varpi3', 'wx', 'wy', 'wz', 'phi', 'theta']
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from itertools import product
from typing import Any

from spacecraft_fdi.analysis.digraph import build_digraph, vertex_order
from spacecraft_fdi.analysis.result import AnalysisResult, Arr, Label, equation_sort_key
from spacecraft_fdi.analysis.signature import (
    ambiguity_groups,
    detectable_faults,
    not_isolable_from,
    pairwise_non_isolable,
)
from spacecraft_fdi.errors import AnalysisError, UnknownAnalysisOption
from spacecraft_fdi.model.model import Model

MODES: tuple[str, ...] = ("paper", "complete")
"""Modes implemented here (``structural`` lives in ``analysis.structural``)."""

DEFAULT_MAX_LABELS = 20000
"""Complete mode: bound on the number of labels of one analysis (AnalysisError beyond)."""

_EMPTY: frozenset[str] = frozenset()


@dataclass(frozen=True)
class Derivation:
    """One label of a vertex with how it was obtained.

    Attributes:
        vertex: The vertex it computes.
        label: S = {F, Y, C}.
        rule: ``known``, ``fault``, ``def4-forward``, ``def4-inverse``, ``def5``, ``forward``,
            ``inverse``.
        assign: Complete mode: (vertex, equation) pairs, which equation computes which vertex.
        closed: Complete mode: the derivation computes ``vertex`` inside too (an ARR candidate
            that is never used to derive further labels).
    """

    vertex: str
    label: Label
    rule: str
    assign: frozenset[tuple[str, str]] = _EMPTY  # type: ignore[assignment]
    closed: bool = False


@dataclass(frozen=True)
class LabelAnalysis:
    """Steps 1-3 of one model (restricted to one level) in one mode.

    Attributes:
        model: The (restricted) model analysed.
        mode: ``"paper"`` or ``"complete"``.
        strongly_derivable: Vertex -> labels that make it strongly derivable (Def. 4).
        fault_derivable: Vertex -> fault-dependent labels (Def. 5).
        labels: Vertex -> every label (Steps 1 and 2), in the order found.
        ar_nodes: AR nodes (Def. 6), in vertex order (measured, unknown, inputs).
        arrs: The ARRs, numbered (see :func:`derive`).
    """

    model: Model
    mode: str
    strongly_derivable: dict[str, tuple[Label, ...]]
    fault_derivable: dict[str, tuple[Label, ...]]
    labels: dict[str, tuple[Derivation, ...]]
    ar_nodes: tuple[str, ...]
    arrs: tuple[Arr, ...]
    stats: dict[str, int] = field(default_factory=dict)


def known_label(name: str) -> Label:
    """``{∅, name, ∅}``: a known signal's own value."""
    return Label(_EMPTY, frozenset((name,)), _EMPTY)


def fault_label(name: str) -> Label:
    """``{name, ∅, ∅}``: what a fault contributes as a predecessor."""
    return Label(frozenset((name,)), _EMPTY, _EMPTY)


def _with_eq(label: Label, eq_id: str) -> Label:
    return Label(label.faults, label.known, label.equations | {eq_id})


def _union(labels: Iterable[Label]) -> Label:
    f: set[str] = set()
    y: set[str] = set()
    c: set[str] = set()
    for lab in labels:
        f |= lab.faults
        y |= lab.known
        c |= lab.equations
    return Label(frozenset(f), frozenset(y), frozenset(c))


class _Store:
    """Labels per vertex with de-duplication and the complete mode's bound."""

    def __init__(self, max_labels: int | None) -> None:
        self.by_vertex: dict[str, list[Derivation]] = {}
        self._keys: set[tuple[Any, ...]] = set()
        self.count = 0
        self.max_labels = max_labels

    def add(self, d: Derivation, *, by_label: bool) -> bool:
        key = (d.vertex, d.label) if by_label else (d.vertex, d.label, d.assign, d.closed)
        if key in self._keys:
            return False
        self._keys.add(key)
        self.by_vertex.setdefault(d.vertex, []).append(d)
        self.count += 1
        if self.max_labels is not None and self.count > self.max_labels:
            raise AnalysisError(
                f"complete mode: more than {self.max_labels} labels (bound max_labels); "
                f"last at vertex '{d.vertex}'. Analyse a smaller level or raise the bound")
        return True

    def get(self, v: str) -> list[Derivation]:
        return self.by_vertex.get(v, [])


def _combine(v: str, eq_id: str, subs: Sequence[Derivation], rule: str) -> Derivation | None:
    """Complete mode: combine sub-derivations through ``eq_id`` into a label of ``v``.

    Returns ``None`` if the combination is circular (``eq_id`` already used, or one vertex
    computed by two equations, or one equation computing two vertices).
    """
    by_vertex: dict[str, str] = {}
    by_eq: dict[str, str] = {}
    for s in subs:
        if eq_id in s.label.equations:
            return None
        for x, q in s.assign:
            if by_vertex.setdefault(x, q) != q or by_eq.setdefault(q, x) != x:
                return None
    closed = v in by_vertex
    assign = set(by_vertex.items())
    if not closed:
        assign.add((v, eq_id))
    return Derivation(v, _with_eq(_union(s.label for s in subs), eq_id), rule,
                      frozenset(assign), closed)


def _in_degree(model: Model) -> dict[str, int]:
    graph = build_digraph(model)
    return {v: graph.in_degree(v) for v in graph.nodes}


def _step1(model: Model, mode: str, store: _Store) -> tuple[
        dict[str, list[Derivation]], dict[str, list[Derivation]]]:
    """Defs 4 and 5: strongly derivable and fault-dependent derivable labels."""
    complete = mode == "complete"
    indeg = _in_degree(model)
    faults = set(model.faults)
    sd: dict[str, list[Derivation]] = {}
    for k in model.inputs:
        store.add(Derivation(k, known_label(k), "known"), by_label=not complete)
    for y in model.measured:
        d = Derivation(y, known_label(y), "known")
        sd[y] = [d]
        store.add(d, by_label=not complete)

    def add_sd(d: Derivation | None) -> bool:
        if d is None:
            return False
        if not store.add(d, by_label=not complete):
            return False
        sd.setdefault(d.vertex, []).append(d)
        return True

    changed = True
    while changed:
        changed = False
        for eq in model.equations:
            rhs = [v for v in eq.rhs_vertices]
            # forward: lhs has exactly one in-edge, from a strongly derivable vertex
            if indeg.get(eq.lhs) == 1 and len(rhs) == 1 and rhs[0] in sd:
                for s in _pick(sd[rhs[0]], complete):
                    changed |= add_sd(_derive(eq.lhs, eq.id, [s], "def4-forward", complete,
                                              check=False))
            # inverse: lhs strongly derivable with in-degree 1: its predecessor recomputed
            if (indeg.get(eq.lhs) == 1 and len(rhs) == 1 and eq.lhs in sd
                    and rhs[0] not in faults):
                for s in _pick(sd[eq.lhs], complete):
                    changed |= add_sd(_derive(rhs[0], eq.id, [s], "def4-inverse", complete,
                                              check=False))
    fd: dict[str, list[Derivation]] = {}
    for eq in model.equations:
        w = eq.lhs
        rhs = sorted(eq.rhs_vertices)
        if w not in sd or indeg.get(w) != 2 or len(rhs) != 2:
            continue
        fs = [r for r in rhs if r in faults]
        others = [r for r in rhs if r not in faults]
        if len(fs) != 1 or len(others) != 1:
            continue
        f, v = fs[0], others[0]
        fsub = Derivation(f, fault_label(f), "fault")
        for s in _pick(sd[w], complete):
            d = _derive(v, eq.id, [s, fsub], "def5", complete)
            if d is not None and store.add(d, by_label=not complete):
                fd.setdefault(v, []).append(d)
    return sd, fd


def _pick(ds: list[Derivation], complete: bool) -> list[Derivation]:
    """Paper mode uses a vertex's first label S(v); complete mode every (non-closed) one."""
    if complete:
        return [d for d in ds if not d.closed]
    return ds[:1]


def _derive(v: str, eq_id: str, subs: Sequence[Derivation], rule: str,
            complete: bool, *, check: bool = True) -> Derivation | None:
    """Paper mode: union plus ``eq_id``; in Step 2 (``check``) never through a used equation.

    Def. 4 (``check=False``) is taken literally: varpi1 gets {∅, varpi1, C21} back through hx.
    """
    if complete:
        d = _combine(v, eq_id, subs, rule)
        if d is None and not check:  # literal Def. 4/5 label against the rules: AR partner only
            d = Derivation(v, _with_eq(_union(s.label for s in subs), eq_id), rule, _EMPTY, True)
        return d
    if check and any(eq_id in s.label.equations for s in subs):
        return None
    return Derivation(v, _with_eq(_union(s.label for s in subs), eq_id), rule)


def _step2_paper(model: Model, store: _Store, sd: dict[str, list[Derivation]],
                 fd: dict[str, list[Derivation]]) -> None:
    """Step 2 in one pass (each rule fires at most once per vertex and equation)."""
    known = set(model.known)
    faults = set(model.faults)
    measured = set(model.measured)
    step2_first: dict[str, Derivation] = {}
    done: set[tuple[str, str, str]] = set()

    def contrib(r: str) -> Derivation | None:
        if r in faults:
            return Derivation(r, fault_label(r), "fault")
        if r in known:
            return Derivation(r, known_label(r), "known")
        if r in sd:
            return sd[r][0]
        if r in fd:
            return fd[r][0]
        return step2_first.get(r)

    def add(d: Derivation | None) -> bool:
        if d is None or not store.add(d, by_label=True):
            return False
        step2_first.setdefault(d.vertex, d)
        return True

    changed = True
    while changed:
        changed = False
        for eq in model.equations:
            v = eq.lhs
            rhs = sorted(eq.rhs_vertices)
            if (v, eq.id, "fwd") not in done:
                subs = [contrib(r) for r in rhs]
                if all(s is not None for s in subs):
                    done.add((v, eq.id, "fwd"))
                    changed = True
                    add(_derive(v, eq.id, subs, "forward", False))  # type: ignore[arg-type]
            if v in measured:
                missing = [r for r in rhs if contrib(r) is None]
                if len(missing) == 1 and (missing[0], eq.id, "inv") not in done:
                    target = missing[0]
                    subs = [contrib(r) for r in rhs if r != target]
                    done.add((target, eq.id, "inv"))
                    changed = True
                    d = _derive(target, eq.id, [contrib(v), *subs], "inverse", False)  # type: ignore[list-item]
                    add(d)


def _step2_complete(model: Model, store: _Store, sd: dict[str, list[Derivation]]) -> int:
    """Step 2 to its fixed point (semi-naive: each round only combines new labels)."""
    known = set(model.known)
    faults = set(model.faults)
    fault_d = {f: Derivation(f, fault_label(f), "fault") for f in faults}
    known_d = {k: Derivation(k, known_label(k), "known") for k in known}
    order = {v: i for i, v in enumerate(vertex_order(model) + model.faults)}
    plans = []
    for eq in model.equations:
        rhs = sorted(eq.rhs_vertices, key=lambda x: order.get(x, 0))
        plans.append((eq, rhs))

    def options(r: str) -> list[Derivation]:
        if r in faults:
            return [fault_d[r]]
        if r in known:
            return [known_d[r]]
        return [d for d in store.get(r) if not d.closed]

    def through(w: str) -> list[Derivation]:
        if w in known:
            return [known_d[w]]
        return [d for d in sd.get(w, []) if not d.closed]

    def fresh_products(lists: list[list[Derivation]], old: list[int]) -> Iterable[
            tuple[Derivation, ...]]:
        """Combinations using at least one element at or beyond ``old[i]`` (semi-naive)."""
        for i, lst in enumerate(lists):
            new_i = lst[old[i]:]
            if not new_i:
                continue
            parts = [lists[j][:old[j]] for j in range(i)] + [new_i] + lists[i + 1:]
            yield from product(*parts)

    prev: dict[str, int] = {}
    rounds = 0
    while True:
        rounds += 1
        snapshot = {v: len(options(v)) for v in order}
        before = store.count
        for eq, rhs in plans:
            v = eq.lhs
            opts = [options(r) for r in rhs]
            if all(opts):
                old = [min(prev.get(r, 0), len(o)) for r, o in zip(rhs, opts)]
                for combo in fresh_products(opts, old):
                    d = _combine(v, eq.id, combo, "forward")
                    if d is not None:
                        store.add(d, by_label=False)
            if v not in known and v not in sd:
                continue
            thr = through(v)
            for i, target in enumerate(rhs):
                if target in faults or target in known:
                    continue
                others = opts[:i] + opts[i + 1:]
                if not all(others):
                    continue
                lists = [thr, *others]
                names = [v, *rhs[:i], *rhs[i + 1:]]
                old = [len(thr) if rounds > 1 else 0] + [
                    min(prev.get(r, 0), len(o)) for r, o in zip(names[1:], others)]
                for combo in fresh_products(lists, old):
                    d = _combine(target, eq.id, combo, "inverse")
                    if d is not None:
                        store.add(d, by_label=False)
        if store.count == before:
            return rounds
        prev = snapshot


def _matching(model: Model, ids: Sequence[str]) -> tuple[dict[str, list[str]], dict[str, str]]:
    """Maximum matching of unknowns to equations (augmenting paths); returns (adj, x -> eq)."""
    unknown = set(model.unknown)
    adj = {e: sorted(model.equation(e).signals & unknown) for e in ids}
    match: dict[str, str] = {}

    def augment(e: str, seen: set[str]) -> bool:
        for x in adj[e]:
            if x in seen:
                continue
            seen.add(x)
            if x not in match or augment(match[x], seen):
                match[x] = e
                return True
        return False

    for e in ids:
        augment(e, set())
    return adj, match


def overdetermined(model: Model, eq_ids: Iterable[str]) -> bool:
    """True if the equations outnumber their unknowns and every unknown can be matched.

    ``der(x)`` of an unknown ``x`` counts as involving ``x`` (no differential constraints).

    Example:
        >>> from spacecraft_fdi.model import load_model
        >>> m = load_model()
        >>> overdetermined(m, ["C18", "C21"]), overdetermined(m, ["C1", "C12"])
        (True, False)
    """
    ids = list(dict.fromkeys(eq_ids))
    adj, match = _matching(model, ids)
    xs = set().union(*adj.values()) if adj else set()
    return len(ids) > len(xs) and len(match) == len(xs)


def overdetermined_part(model: Model, eq_ids: Iterable[str]) -> frozenset[str]:
    """M+ of the Dulmage-Mendelsohn decomposition: the equations that carry redundancy.

    The equations reachable from an unmatched equation by alternating paths.

    Example:
        >>> from spacecraft_fdi.model import load_model
        >>> sorted(overdetermined_part(load_model(), ["C18", "C21"]))
        ['C18']
    """
    ids = list(dict.fromkeys(eq_ids))
    adj, match = _matching(model, ids)
    matched = set(match.values())
    stack = [e for e in ids if e not in matched]
    seen = set(stack)
    while stack:
        e = stack.pop()
        for x in adj[e]:
            nxt = match.get(x)
            if nxt is not None and nxt not in seen:
                seen.add(nxt)
                stack.append(nxt)
    return frozenset(seen)


def _ar_pairs(model: Model, labels: dict[str, list[Derivation]],
              sd: dict[str, list[Derivation]], fd: dict[str, list[Derivation]],
              complete: bool) -> list[tuple[str, Derivation, Derivation]]:
    """Def. 6: qualifying label pairs of each vertex, in vertex order then label order."""
    known = set(model.known)
    out = []
    for v in vertex_order(model):
        ds = labels.get(v, [])
        pairs: list[tuple[Derivation, Derivation]] = []
        for i, a in enumerate(ds):
            for b in ds[i + 1:]:
                u = a.label.union(b.label)
                if u.faults and u.known and len(u.equations) >= 2:
                    pairs.append((a, b))
        if v in sd and v in fd:  # Def. 6 (2): strongly and fault-dependent derivable
            for a in sd[v]:
                for b in fd[v]:
                    if (a, b) not in pairs and (b, a) not in pairs and a.label != b.label:
                        pairs.append((a, b))
        if complete and v in known and ds:
            # Def. 6 (2) at the fixed point: a known signal's value against any label of it
            # that carries a fault (e.g. varpi1 against {f_w1, ux, C18}: the ARR {C18})
            for b in ds[1:]:
                if b.label.faults and (ds[0], b) not in pairs:
                    pairs.append((ds[0], b))
        for a, b in pairs:
            if complete and not overdetermined(model, a.label.equations | b.label.equations):
                continue
            out.append((v, a, b))
    return out


def _make_arrs(model: Model, pairs: list[tuple[str, Derivation, Derivation]],
               mode: str) -> tuple[Arr, ...]:
    """De-duplicate and number the ARRs.

    Paper mode keeps the order found (vertex order, then label order; on the packaged model the
    paper's ARR1..ARR8) and drops a repeated equation set. Complete mode sorts by (number of
    equations, AR node's position in vertex order, equation positions in the model) and keeps
    one ARR per redundant core (:func:`overdetermined_part`): the first, i.e. smallest.
    """
    eq_index = {e: i for i, e in enumerate(model.equation_ids)}
    v_index = {v: i for i, v in enumerate(vertex_order(model))}
    known_all = set(model.known)
    rows: list[tuple[str, Derivation, Derivation, frozenset[str]]] = [
        (v, a, b, a.label.equations | b.label.equations) for v, a, b in pairs]
    if mode == "complete":
        rows.sort(key=lambda r: (len(r[3]), v_index[r[0]], sorted(eq_index[e] for e in r[3])))
    seen: set[frozenset[str]] = set()
    kept = []
    for row in rows:
        key = overdetermined_part(model, row[3]) if mode == "complete" else row[3]
        if key not in seen:
            seen.add(key)
            kept.append(row)
    rows = kept
    arrs = []
    for n, (v, a, b, eqs) in enumerate(rows, start=1):
        u = a.label.union(b.label)
        eq_known: set[str] = set()
        for e in eqs:
            eq_known |= model.equation(e).signals & known_all
        arrs.append(Arr(
            id=f"ARR{n}",
            equations=tuple(sorted(eqs, key=equation_sort_key)),
            faults=tuple(sorted(u.faults)),
            known=tuple(sorted(u.known | eq_known)),
            node=v,
            labels=(a.label, b.label),
        ))
    return tuple(arrs)


def derive(model: Model, *, mode: str = "paper",
           max_labels: int = DEFAULT_MAX_LABELS) -> LabelAnalysis:
    """Steps 1-3 on ``model`` as given (restrict it to a level first).

    Args:
        model: The model (already restricted).
        mode: ``"paper"`` (one pass) or ``"complete"`` (fixed point).
        max_labels: Complete mode's bound on the number of labels.

    Raises:
        AnalysisError: unknown mode, or the complete mode's bound was hit.
    """
    if mode not in MODES:
        raise UnknownAnalysisOption(f"unknown mode '{mode}' for the label analysis "
                            f"(modes: {', '.join(MODES)})")
    complete = mode == "complete"
    store = _Store(max_labels if complete else None)
    sd, fd = _step1(model, mode, store)
    stats: dict[str, int] = {}
    if complete:
        stats["rounds"] = _step2_complete(model, store, sd)
    else:
        _step2_paper(model, store, sd, fd)
    labels = {v: list(store.get(v)) for v in vertex_order(model) if store.get(v)}
    pairs = _ar_pairs(model, labels, sd, fd, complete)
    arrs = _make_arrs(model, pairs, mode)
    stats["labels"] = store.count
    stats["ar_pairs"] = len(pairs)
    ar_nodes = tuple(dict.fromkeys(v for v, _, _ in pairs))
    measured = set(model.measured)
    shown_sd = {v: tuple(d.label for d in (ds[:1] if v in measured else ds))
                for v, ds in sd.items()}
    return LabelAnalysis(
        model=model,
        mode=mode,
        strongly_derivable=shown_sd,
        fault_derivable={v: tuple(d.label for d in ds) for v, ds in fd.items()},
        labels={v: tuple(ds) for v, ds in labels.items()},
        ar_nodes=ar_nodes,
        arrs=arrs,
        stats=stats,
    )


def step5(model: Model, result: LabelAnalysis, groups: Sequence[Sequence[str]], *,
          rerun: bool | None = None, max_labels: int = DEFAULT_MAX_LABELS) -> tuple[
              tuple[tuple[str, ...], ...], list[dict[str, Any]]]:
    """Step 5: refine the non-isolable sets; return (ambiguity groups, trace).

    For each fault ``f`` of a non-isolable set, the equations holding ``f`` are removed and
    detectability of the set's other faults is checked again: paper mode on the ARRs already
    found that avoid those equations (one pass), complete mode by rerunning Steps 1-4 on the
    reduced model (``rerun`` overrides the choice). Faults left undetectable form a
    non-isolable set with ``f``.
    """
    if rerun is None:
        rerun = result.mode != "paper"
    pairs: list[tuple[str, str]] = []
    trace: list[dict[str, Any]] = []
    for group in groups:
        for f in group:
            removed = set(model.fault_equations(f))
            if not rerun:
                arrs: Sequence[Arr] = [a for a in result.arrs if not removed & set(a.equations)]
            else:
                reduced = model.without_equations(removed)
                arrs = derive(reduced, mode=result.mode, max_labels=max_labels).arrs
            det = set(detectable_faults(arrs, model.faults))
            lost = [g for g in group if g != f and g not in det]
            trace.append({"fault": f, "removed_equations": sorted(removed, key=equation_sort_key),
                          "still_detectable": [g for g in group if g != f and g in det],
                          "undetectable": lost})
            pairs.extend((f, g) for g in lost)
    return ambiguity_groups(pairs, model.faults), trace


def analyze_labels(model: Model, *, mode: str = "paper",
                   max_labels: int = DEFAULT_MAX_LABELS) -> AnalysisResult:
    """Steps 1-5 on ``model`` (already restricted to its level) -> :class:`AnalysisResult`.

    ``extra`` holds ``labels`` (vertex -> every label, with its rule), ``theorem2_pairs``,
    ``step5`` (the trace) and, in paper mode, ``step5_rerun`` (Step 5 by a literal rerun).
    """
    res = derive(model, mode=mode, max_labels=max_labels)
    faults = model.faults
    detectable = detectable_faults(res.arrs, faults)
    pairs = pairwise_non_isolable(res.arrs, faults)
    theorem2_groups = ambiguity_groups(pairs, faults)
    groups, trace = step5(model, res, theorem2_groups, max_labels=max_labels)
    extra: dict[str, Any] = {
        "labels": {v: [d.label.to_json() | {"rule": d.rule, "closed": d.closed}
                       for d in ds] for v, ds in sorted(res.labels.items())},
        "theorem2_pairs": [list(p) for p in pairs],
        "step5": trace,
    }
    if mode == "paper":  # what a literal rerun of Steps 1-4 would say (docs/paper-method.md)
        rerun_groups, rerun_trace = step5(model, res, theorem2_groups, rerun=True)
        extra["step5_rerun"] = {"non_isolable": [list(g) for g in rerun_groups],
                                "trace": rerun_trace}
    return AnalysisResult(
        model=model.name,
        level=model.level,
        mode=mode,
        faults=faults,
        arrs=res.arrs,
        detectable=detectable,
        undetectable=tuple(f for f in faults if f not in detectable),
        non_isolable=groups,
        isolability=not_isolable_from(res.arrs, faults),
        ar_nodes=tuple(sorted(res.ar_nodes)),
        strongly_derivable=res.strongly_derivable,
        fault_derivable=res.fault_derivable,
        extra=extra,
    )
