# SPDX-License-Identifier: Apache-2.0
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
from typing import TYPE_CHECKING, Any

import numpy as np

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.analysis.signature import ambiguity_groups, signature_matrix
from spacecraft_fdi.errors import SelectionError, UnknownSelectionOption
from spacecraft_fdi.selection.bounds import code_bound_cuts
from spacecraft_fdi.selection.cover import (
    CRITERIA,
    cover_matrices,
    directional_matrices,
    natural_key,
    reduce_rows,
    strong_matrices,
)
from spacecraft_fdi.selection.solvers import (
    BpsoParams,
    Outcome,
    is_feasible,
    solve_bpso,
    solve_greedy,
    solve_ilp,
)

if TYPE_CHECKING:
    from pathlib import Path

    from spacecraft_fdi.detection.thresholds import Thresholds
    from spacecraft_fdi.model.model import Model
    from spacecraft_fdi.selection.sensitivity import StrongSensitivity

SOLVERS: tuple[str, ...] = ("ilp", "bpso", "greedy")
"""Solver names: exact ILP (HiGHS), the paper's binary PSO, set-cover greedy."""


@dataclass(frozen=True)
class SelectionResult:
    """A selected ARR subset and its diagnosability (identical to the full set's, checked).

    Attributes:
        selected: Ids of the selected ARRs, in the input order.
        arrs: The selected ARRs.
        count: ``len(selected)``.
        total: Number of ARRs in the full set (``strong``: the usable ones, see ``unusable``).
        solver: ``"ilp"``, ``"bpso"`` or ``"greedy"``.
        optimal: True only when the solver proved the count minimal (ILP with HiGHS status
            optimal; any solver on an empty program).
        criterion: Isolability kept: ``"directional"`` (default), ``"pairwise"`` (paper) or
            ``"strong"`` (robust pairs, see :func:`select_arrs`).
        faults: The faults considered, in the given order.
        detectable: Detectable faults (same as the full set), in fault order.
        undetectable: The other faults.
        non_isolable: Ambiguity groups by Theorem 2 of the selection, as ``analyze`` (same as
            the full set's, checked, except with ``strong``: see ``structural_kept``).
        isolability: Fault -> faults it is NOT isolable from (directional), of the selection.
        time_s: Wall time of the whole selection (matrices, solve, check), s.
        seed: BPSO seed (``None`` for the deterministic solvers).
        lower_bound: Proven lower bound on the count (ILP), else ``None``.
        rows: Rows of the covering program after reduction (duplicates and supersets dropped).
        stats: Solver details.
        robust_pairs: ``strong`` only: ordered pairs ``(fi, fj)`` the full set isolates
            robustly (some ARR quiet under fi is strongly sensitive to fj, so its quietness
            rules fj out); the selection keeps all of them (checked).
        robust_kept: ``strong`` only: True (the check raises otherwise); ``None`` for the
            other criteria.
        robust_isolability: ``strong`` only: detectable fault fi -> detectable faults fj the
            selection cannot rule out robustly when fi occurs (same as the full set's).
        strong: ``strong`` only: ARR id -> faults entering its generated residual strongly
            (``direct``/``derivative``), for every usable ARR of the full set.
        unusable: ``strong`` only: ARR id -> why its residual cannot run online (left out of
            the full set the selection is compared with).
        structural_kept: ``strong`` only: whether the selection also keeps the full set's
            Theorem-2 pairs and directional isolability (reported, not required).
        numeric: ``strong`` only: ``(ARR id, fault)`` pairs whose sensitivity class was decided
            numerically because the symbolic step ran out of its time budget.
        detection: ``strong`` only: the fault-to-noise check
            (:func:`~spacecraft_fdi.selection.detection.detection_report`): per fault the best
            residual and F/N of the full set and of the selection, and the faults given up
            with the reason; empty when ``keep_detection`` is false.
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
    robust_pairs: tuple[tuple[str, str], ...] = ()
    robust_kept: bool | None = None
    robust_isolability: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    strong: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    unusable: Mapping[str, str] = field(default_factory=dict)
    structural_kept: bool | None = None
    numeric: tuple[tuple[str, str], ...] = ()
    detection: Mapping[str, Any] = field(default_factory=dict)

    @property
    def gap(self) -> int | None:
        """Proven gap in ARRs, ``count - lower_bound`` (0 when optimal; ``None``: no bound)."""
        if self.optimal:
            return 0
        return None if self.lower_bound is None else self.count - self.lower_bound

    def to_json(self) -> dict[str, Any]:
        """Return the ``select --json`` keys that describe the selection itself."""
        doc: dict[str, Any] = {
            "selected": list(self.selected),
            "count": self.count,
            "total": self.total,
            "solver": self.solver,
            "optimal": self.optimal,
            "criterion": self.criterion,
            "seed": self.seed,
            "lower_bound": self.lower_bound,
            "gap": self.gap,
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
        if self.criterion == "strong":
            doc.update({
                "robust_pairs": [list(p) for p in self.robust_pairs],
                "robust_kept": self.robust_kept,
                "robust_isolability": {f: list(v) for f, v in self.robust_isolability.items()},
                "strong_sensitivity": {a: list(v) for a, v in self.strong.items()},
                "unusable": dict(self.unusable),
                "structural_kept": self.structural_kept,
                "sensitivity_numeric": [list(p) for p in self.numeric],
                "detection": dict(self.detection),
            })
        return doc


def _validate(arrs: Sequence[Arr], faults: Sequence[str], solver: str, criterion: str) -> None:
    if solver not in SOLVERS:
        raise UnknownSelectionOption(f"unknown solver '{solver}' (choose {', '.join(SOLVERS)})")
    if criterion not in CRITERIA:
        raise UnknownSelectionOption(f"unknown criterion '{criterion}' "
                                     f"(choose {', '.join(CRITERIA)})")
    if not arrs:
        raise UnknownSelectionOption("empty ARR set: nothing to select from (did the analysis "
                                     "find any ARR?)")
    ids = [a.id for a in arrs]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise UnknownSelectionOption(f"duplicate ARR id(s) {dup}")
    dupf = sorted({f for f in faults if list(faults).count(f) > 1})
    if dupf:
        raise UnknownSelectionOption(f"duplicate fault name(s) {dupf}")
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


def robust_isolability(pairs: Sequence[tuple[str, str]], detectable: Sequence[str]
                       ) -> dict[str, tuple[str, ...]]:
    """Detectable fi -> detectable fj (fj != fi) with ``(fi, fj)`` not in ``pairs``."""
    have = set(pairs)
    return {fi: tuple(fj for fj in detectable if fj != fi and (fi, fj) not in have)
            for fi in detectable}


def check_strong(full: Mapping[str, Any], sub: Mapping[str, Any],
                 pairs_full: Sequence[tuple[str, str]], pairs_sub: Sequence[tuple[str, str]],
                 *, solver: str) -> None:
    """Raise :class:`SelectionError` unless ``sub`` keeps detectability and the robust pairs."""
    problems = []
    if full["detectable"] != sub["detectable"]:
        lost = sorted(set(full["detectable"]) - set(sub["detectable"]))
        problems.append(f"detectability lost for {lost}")
    lost_pairs = sorted(set(pairs_full) - set(pairs_sub))
    if lost_pairs:
        problems.append(f"robust isolability lost for (fault, fault it no longer rules out): "
                        f"{lost_pairs}")
    if problems:
        raise SelectionError(f"solver '{solver}' returned a selection that changes "
                             f"diagnosability (criterion strong): {'; '.join(problems)}")


def _thresholds_for(model: Model, thresholds: Thresholds | Path | None) -> Thresholds | None:
    """The thresholds to rate F/N with: given, read from a path, or the model's default."""
    from pathlib import Path

    from spacecraft_fdi.detection.thresholds import Thresholds, load_thresholds

    if isinstance(thresholds, Thresholds):
        return thresholds
    if thresholds is not None:
        return load_thresholds(thresholds)
    from spacecraft_fdi.contract import FdiConfig

    path = FdiConfig.for_model(Path(model.source)).thresholds
    return None if path is None else load_thresholds(path)


def select_arrs(arrs: Sequence[Arr], faults: Sequence[str], *, solver: str = "ilp",
                criterion: str = "directional", model: Model | None = None, seed: int = 0,
                time_limit_s: float = 10.0, bpso: BpsoParams | None = None,
                sensitivity: StrongSensitivity | None = None,
                tie_break_s: float | None = None,
                thresholds: Thresholds | Path | None = None,
                keep_detection: bool = True) -> SelectionResult:
    """Select the fewest ARRs with the same detectability and isolability as ``arrs``.

    Args:
        arrs: The full ARR set (any mode: paper, complete, structural).
        faults: The faults to keep diagnosable (e.g. ``AnalysisResult.faults``); faults no
            ARR is sensitive to are fine and stay undetectable.
        solver: ``"ilp"`` (exact), ``"bpso"`` (paper) or ``"greedy"``.
        criterion: ``"directional"`` keeps the directional isolability matrix (rows
            ``M1[i] & ~M1[j]``; implies the paper's XOR rows); ``"pairwise"`` is the paper's
            program exactly (M3 = [M1; M2 XOR rows]) and keeps Theorem 2's pairs only;
            ``"strong"`` keeps detectability and every ordered pair the full set isolates
            *robustly* -- some ARR has ``S[fj] = 1`` (fj enters its generated residual
            directly or through its derivative, the isolator's exonerating classes) and does
            not contain fi -- by rows ``S[:, fj] & ~G[:, fi]``
            (:func:`~spacecraft_fdi.selection.cover.strong_matrices`). ARRs whose residual
            cannot run online are left out (``unusable``).
        model: The model the ARRs come from; required by ``"strong"`` (the residuals are
            generated from it), ignored otherwise.
        seed: BPSO random seed.
        time_limit_s: Solver time limit, s (ILP: HiGHS; BPSO: stops iterating).
        bpso: BPSO parameters (default :class:`BpsoParams`).
        sensitivity: ``"strong"`` only: the strong-sensitivity matrix of ``arrs`` computed
            before (:func:`~spacecraft_fdi.selection.sensitivity.strong_sensitivity` of the
            same model, ARRs and faults), instead of generating every residual again.
        tie_break_s: ILP only: seconds the lowest-rank tie-break may take, within
            ``time_limit_s`` (default: what the count took, at least 0.5 s). When it stops
            on time (``stats["tie_break_proven"]`` false) the selection is the lightest found
            of the proven count, and another machine may find another: give more for a
            selection that does not depend on the machine.
        thresholds: ``"strong"`` only: the thresholds file (or its path) whose nominal sigmas
            rate each residual's fault-to-noise ratio (default ``None``: the model's own,
            ``FdiConfig.for_model``; none there: every fault is given up, said in
            ``detection``).
        keep_detection: ``"strong"`` only: add the detection rows
            (:mod:`spacecraft_fdi.selection.detection`): for every fault the selection keeps a
            residual whose F/N is within a factor 2 of the full set's best (default true).

    Ties (equal counts) go to the lowest ARR ids in natural order (``ARR2 < ARR10``): the ILP
    minimises the rank sum among minimum-count selections; greedy and the repairs prefer
    lower ranks.

    Raises:
        SelectionError: invalid input (empty set, unknown solver or criterion, duplicate ids,
            ARR fault not in ``faults``), solver failure, a selection that changes
            detectability or isolability, or ``"strong"`` without ``model`` (or with no ARR
            whose residual can be generated).

    Example (strong; the paper's ARR4..ARR6 each see one gyro strongly, so all are kept):
        >>> from spacecraft_fdi.model import load_model
        >>> from spacecraft_fdi.analysis import analyze
        >>> m = load_model()
        >>> res = analyze(m, mode="paper")
        >>> select_arrs(res.arrs, res.faults, criterion="strong", model=m).count
        8
    """
    _validate(arrs, faults, solver, criterion)
    if not time_limit_s > 0:
        raise SelectionError(f"time_limit_s must be > 0, got {time_limit_s}")
    if tie_break_s is not None and not tie_break_s > 0:
        raise SelectionError(f"tie_break_s must be > 0 (or None), got {tie_break_s}")
    faults = tuple(faults)
    if solver == "ilp":
        import scipy.optimize  # noqa: F401 - import outside the timed work
    t0 = time.perf_counter()
    sens = None
    if criterion == "strong":
        if model is None:
            raise SelectionError(
                "criterion 'strong' needs the model: pass select_arrs(..., model=MODEL) (the "
                "strong-sensitivity matrix is read from the residuals generated from it)")
        from spacecraft_fdi.selection.sensitivity import strong_sensitivity

        if sensitivity is not None and (
                sensitivity.faults != faults
                or {*sensitivity.ids, *sensitivity.unusable} != {a_.id for a_ in arrs}):
            raise SelectionError(
                "select_arrs: the given sensitivity is for other ARRs or faults (it has "
                f"{len(sensitivity.ids)} usable + {len(sensitivity.unusable)} unusable ARRs and "
                f"faults {' '.join(sensitivity.faults)}; asked: {len(arrs)} ARRs, faults "
                f"{' '.join(faults)})")
        from spacecraft_fdi.selection.sensitivity import prefer_non_observers

        sens = prefer_non_observers(strong_sensitivity(model, arrs, faults)
                                    if sensitivity is None else sensitivity)
        if not sens.ids:
            raise SelectionError(f"{model.source}: criterion 'strong': no ARR's residual can be "
                                 f"generated and run online ({dict(sens.unusable)})")
        usable = set(sens.ids)
        arrs = [a for a in arrs if a.id in usable]
        _, _, m3, _ = strong_matrices(arrs, faults, sens.s, sens.g)
        if keep_detection:
            from spacecraft_fdi.selection.detection import detection_rows, fault_to_noise

            fn = fault_to_noise(sens, arrs, _thresholds_for(model, thresholds))
            fast, _labels, given_up = detection_rows(fn)
            col = {aid: i for i, aid in enumerate(sens.ids)}
            perm = [col[a_.id] for a_ in arrs]
            fast = fast[:, perm]
            m3 = np.vstack([m3, fast]).astype(np.uint8)
    else:
        build = directional_matrices if criterion == "directional" else cover_matrices
        _, _, m3, _ = build(arrs, faults)
    order = sorted(range(len(arrs)), key=lambda i: (natural_key(arrs[i].id), i))
    rank = np.empty(len(arrs), dtype=np.int64)
    rank[order] = np.arange(len(arrs))
    a = reduce_rows(m3)
    outcome: Outcome
    if solver == "ilp":
        # Sperner-type lower bounds from the fault codes (exact: valid for every feasible
        # selection); the strong criterion's rows are not code conditions, so none there.
        cuts = ([] if criterion == "strong" else
                code_bound_cuts(signature_matrix(arrs, faults),
                                directional=criterion == "directional"))
        # the same rows are code conditions: the exact code search runs first (not strong)
        codes = (None if criterion == "strong" else (signature_matrix(arrs, faults), criterion))
        outcome = solve_ilp(a, rank, time_limit_s=time_limit_s, cuts=cuts, codes=codes,
                            tie_break_s=tie_break_s)
    elif solver == "greedy":
        outcome = solve_greedy(a, rank)
    else:
        outcome = solve_bpso(a, rank, seed=seed, params=bpso, time_limit_s=time_limit_s)
    if not is_feasible(a, outcome.x):
        raise SelectionError(f"solver '{solver}' returned an infeasible selection")
    chosen = tuple(arrs[i] for i in range(len(arrs)) if outcome.x[i])
    full = diagnosability(arrs, faults)
    sub = diagnosability(chosen, faults)
    extra: dict[str, Any] = {}
    if sens is not None:
        from spacecraft_fdi.selection.sensitivity import robust_pairs

        keep = np.array([bool(outcome.x[i]) for i in range(len(arrs))])
        pairs_full = robust_pairs(sens.s, sens.g, faults)
        pairs_sub = robust_pairs(sens.s[keep], sens.g[keep], faults)
        check_strong(full, sub, pairs_full, pairs_sub, solver=solver)
        report: dict[str, Any] = {}
        if keep_detection:
            from spacecraft_fdi.selection.detection import detection_report

            missed = [lab[0] for lab, row in zip(_labels, fast, strict=True)
                      if not np.any(row.astype(bool) & keep)]
            if missed:
                raise SelectionError(f"solver '{solver}' returned a selection that loses fast "
                                     f"detection (no residual within a factor 2 of the full "
                                     f"set's best fault-to-noise ratio) for {missed}")
            keep_fn = np.zeros(len(sens.ids), dtype=bool)
            for i in range(len(arrs)):
                keep_fn[perm[i]] = keep[i]
            report = detection_report(fn, keep_fn, given_up)
        extra = {
            "robust_pairs": pairs_full,
            "robust_kept": True,
            "robust_isolability": robust_isolability(pairs_sub, sub["detectable"]),
            "strong": sens.strong,
            "unusable": dict(sens.unusable),
            "structural_kept": bool(full["pairs"] == sub["pairs"]
                                    and full["isolability"] == sub["isolability"]),
            "numeric": tuple(sens.numeric),
            "detection": report,
        }
    else:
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
        **extra,
    )
