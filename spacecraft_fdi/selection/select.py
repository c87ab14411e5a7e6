"""Select the fewest ARRs that keep detectability and isolability (paper §2.3).

Example:
    >>> from spacecraft_fdi.analysis.result import Arr
    >>> arrs = [Arr("A", ("C1",), ("f1",), ()), Arr("B", ("C2",), ("f2",), ()),
    ...         Arr("C", ("C3",), ("f1", "f2"), ())]
    >>> res = select_arrs(arrs, ("f1", "f2"))
    >>> res.selected, res.count, res.optimal
    (('A', 'B'), 2, True)
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.analysis.signature import ambiguity_groups, signature_matrix
from spacecraft_fdi.errors import SelectionError
from spacecraft_fdi.selection.cover import (
    CRITERIA,
    cover_matrices,
    directional_matrices,
    natural_key,
    reduce_rows,
)
from spacecraft_fdi.selection.solvers import (
    BpsoParams,
    Outcome,
    is_feasible,
    solve_bpso,
    solve_greedy,
    solve_ilp,
)

SOLVERS: tuple[str, ...] = ("ilp", "bpso", "greedy")
"""Solver names: exact ILP (HiGHS), the paper's binary PSO, set-cover greedy."""


@dataclass(frozen=True)
class SelectionResult:
    """A selected ARR subset and its diagnosability (identical to the full set's, checked).

    Attributes:
        selected: Ids of the selected ARRs, in the input order.
        arrs: The selected ARRs.
        count: ``len(selected)``.
        total: Number of ARRs in the full set.
        solver: ``"ilp"``, ``"bpso"`` or ``"greedy"``.
        optimal: True only when the solver proved the count minimal (ILP with HiGHS status
            optimal; any solver on an empty program).
        criterion: Isolability kept: ``"directional"`` (default) or ``"pairwise"`` (paper).
        faults: The faults considered, in the given order.
        detectable: Detectable faults (same as the full set), in fault order.
        undetectable: The other faults.
        non_isolable: Ambiguity groups by Theorem 2 (same as the full set), as ``analyze``.
        isolability: Fault -> faults it is NOT isolable from (directional), of the selection.
        time_s: Wall time of the whole selection (matrices, solve, check), s.
        seed: BPSO seed (``None`` for the deterministic solvers).
        lower_bound: Proven lower bound on the count (ILP), else ``None``.
        rows: Rows of the covering program after reduction (duplicates and supersets dropped).
        stats: Solver details.
    """

    selected: tuple[str, ...]
    arrs: tuple[Arr, ...]
    count: int
    total: int
    solver: str
    optimal: bool
    criterion: str
    faults: tuple[str, ...]
    detectable: tuple[str, ...]
    undetectable: tuple[str, ...]
    non_isolable: tuple[tuple[str, ...], ...]
    isolability: Mapping[str, tuple[str, ...]]
    time_s: float
    seed: int | None = None
    lower_bound: int | None = None
    rows: int = 0
    stats: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """Return the ``select --json`` keys that describe the selection itself."""
        return {
            "selected": list(self.selected),
            "count": self.count,
            "total": self.total,
            "solver": self.solver,
            "optimal": self.optimal,
            "criterion": self.criterion,
            "seed": self.seed,
            "lower_bound": self.lower_bound,
            "faults": list(self.faults),
            "detectable": list(self.detectable),
            "undetectable": list(self.undetectable),
            "non_isolable": [list(g) for g in self.non_isolable],
            "isolability": {f: list(v) for f, v in self.isolability.items()},
            "time_s": self.time_s,
            "rows": self.rows,
            "stats": dict(self.stats),
            "arrs": [a.to_json() for a in self.arrs],
        }


def _validate(arrs: Sequence[Arr], faults: Sequence[str], solver: str, criterion: str) -> None:
    if solver not in SOLVERS:
        raise SelectionError(f"unknown solver '{solver}' (choose {', '.join(SOLVERS)})")
    if criterion not in CRITERIA:
        raise SelectionError(f"unknown criterion '{criterion}' (choose {', '.join(CRITERIA)})")
    if not arrs:
        raise SelectionError("empty ARR set: nothing to select from (did the analysis find any "
                             "ARR?)")
    ids = [a.id for a in arrs]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise SelectionError(f"duplicate ARR id(s) {dup}")
    dupf = sorted({f for f in faults if list(faults).count(f) > 1})
    if dupf:
        raise SelectionError(f"duplicate fault name(s) {dupf}")
    known = set(faults)
    for a in arrs:
        extra = [f for f in a.faults if f not in known]
        if extra:
            raise SelectionError(f"ARR {a.id}: fault(s) {extra} not in the fault list "
                                 f"{list(faults)}")


def diagnosability(arrs: Sequence[Arr], faults: Sequence[str]) -> dict[str, Any]:
    """Detectable faults, Theorem-2 pairs and groups, directional isolability of an ARR set.

    The same quantities as :mod:`spacecraft_fdi.analysis.signature` (``detectable_faults``,
    ``pairwise_non_isolable``, ``ambiguity_groups``, ``not_isolable_from``), computed with
    matrix products so that checking 200 ARRs x 200 faults takes milliseconds.
    """
    faults = tuple(faults)
    h = signature_matrix(arrs, faults).astype(np.float32)  # ARRs x faults
    det_mask = h.any(axis=0)
    # only_i_not_j[i, j] = number of ARRs sensitive to fault i and not to fault j
    only = h.T @ (1.0 - h)
    n = len(faults)
    isolability = {faults[i]: tuple(faults[j] for j in range(n) if j != i and only[i, j] == 0)
                   for i in range(n)}
    differ = (only + only.T) > 0
    det = [i for i in range(n) if det_mask[i]]
    pairs = tuple((faults[i], faults[j]) for a, i in enumerate(det) for j in det[a + 1:]
                  if not differ[i, j])
    return {
        "detectable": tuple(faults[i] for i in det),
        "pairs": pairs,
        "groups": ambiguity_groups(pairs, faults),
        "isolability": isolability,
    }


def check_same(full: Mapping[str, Any], sub: Mapping[str, Any], *, criterion: str,
               solver: str) -> None:
    """Raise :class:`SelectionError` unless ``sub`` keeps ``full``'s diagnosability.

    Detectable set and Theorem-2 non-isolable pairs always; the directional matrix too when
    ``criterion == "directional"``.
    """
    problems = []
    if full["detectable"] != sub["detectable"]:
        lost = sorted(set(full["detectable"]) - set(sub["detectable"]))
        problems.append(f"detectability lost for {lost}")
    if full["pairs"] != sub["pairs"]:
        new = sorted(set(sub["pairs"]) - set(full["pairs"]))
        problems.append(f"pairs no longer isolable: {new}")
    if criterion == "directional" and full["isolability"] != sub["isolability"]:
        diff = {f: sorted(set(sub["isolability"][f]) - set(full["isolability"][f]))
                for f in full["isolability"]
                if full["isolability"][f] != sub["isolability"][f]}
        problems.append(f"directional isolability lost (fault -> now not isolable from): {diff}")
    if problems:
        raise SelectionError(f"solver '{solver}' returned a selection that changes "
                             f"diagnosability: {'; '.join(problems)}")


def select_arrs(arrs: Sequence[Arr], faults: Sequence[str], *, solver: str = "ilp",
                criterion: str = "directional", seed: int = 0, time_limit_s: float = 10.0,
                bpso: BpsoParams | None = None) -> SelectionResult:
    """Select the fewest ARRs with the same detectability and isolability as ``arrs``.

    Args:
        arrs: The full ARR set (any mode: paper, complete, structural).
        faults: The faults to keep diagnosable (e.g. ``AnalysisResult.faults``); faults no
            ARR is sensitive to are fine and stay undetectable.
        solver: ``"ilp"`` (exact), ``"bpso"`` (paper) or ``"greedy"``.
        criterion: ``"directional"`` keeps the directional isolability matrix (rows
            ``M1[i] & ~M1[j]``; implies the paper's XOR rows); ``"pairwise"`` is the paper's
            program exactly (M3 = [M1; M2 XOR rows]) and keeps Theorem 2's pairs only.
        seed: BPSO random seed.
        time_limit_s: Solver time limit, s (ILP: HiGHS; BPSO: stops iterating).
        bpso: BPSO parameters (default :class:`BpsoParams`).

    Ties (equal counts) go to the lowest ARR ids in natural order (``ARR2 < ARR10``): the ILP
    minimises the rank sum among minimum-count selections; greedy and the repairs prefer
    lower ranks.

    Raises:
        SelectionError: invalid input (empty set, unknown solver or criterion, duplicate ids,
            ARR fault not in ``faults``), solver failure, or a selection that changes
            detectability or isolability.
    """
    _validate(arrs, faults, solver, criterion)
    if not time_limit_s > 0:
        raise SelectionError(f"time_limit_s must be > 0, got {time_limit_s}")
    faults = tuple(faults)
    if solver == "ilp":
        import scipy.optimize  # noqa: F401 - import outside the timed work
    t0 = time.perf_counter()
    build = directional_matrices if criterion == "directional" else cover_matrices
    _, _, m3, _ = build(arrs, faults)
    order = sorted(range(len(arrs)), key=lambda i: (natural_key(arrs[i].id), i))
    rank = np.empty(len(arrs), dtype=np.int64)
    rank[order] = np.arange(len(arrs))
    a = reduce_rows(m3)
    outcome: Outcome
    if solver == "ilp":
        outcome = solve_ilp(a, rank, time_limit_s=time_limit_s)
    elif solver == "greedy":
        outcome = solve_greedy(a, rank)
    else:
        outcome = solve_bpso(a, rank, seed=seed, params=bpso, time_limit_s=time_limit_s)
    if not is_feasible(a, outcome.x):
        raise SelectionError(f"solver '{solver}' returned an infeasible selection")
    chosen = tuple(arrs[i] for i in range(len(arrs)) if outcome.x[i])
    full = diagnosability(arrs, faults)
    sub = diagnosability(chosen, faults)
    check_same(full, sub, criterion=criterion, solver=solver)
    elapsed = time.perf_counter() - t0
    return SelectionResult(
        selected=tuple(a_.id for a_ in chosen),
        arrs=chosen,
        count=len(chosen),
        total=len(arrs),
        solver=solver,
        optimal=bool(outcome.optimal),
        criterion=criterion,
        faults=faults,
        detectable=sub["detectable"],
        undetectable=tuple(f for f in faults if f not in sub["detectable"]),
        non_isolable=sub["groups"],
        isolability=sub["isolability"],
        time_s=elapsed,
        seed=seed if solver == "bpso" else None,
        lower_bound=outcome.lower_bound,
        rows=int(a.shape[0]),
        stats=outcome.stats,
    )
