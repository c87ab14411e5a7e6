# SPDX-License-Identifier: Apache-2.0
"""Strong-sensitivity matrix S of an ARR set: which faults a quiet residual can rule out.

For the ``strong`` selection criterion (:func:`spacecraft_fdi.selection.select_arrs`). Each ARR's
residual is generated from the model (:func:`spacecraft_fdi.residuals.generate_residual`) and
each fault's way into it is classified by the isolator's own rule
(:func:`spacecraft_fdi.residuals.sensitivity.fault_sensitivity`): ``direct`` and ``derivative``
are *strong* (a quiet residual exonerates the fault, ``EXONERATING``); ``modulated`` and
``integral`` are weak (never exonerate); ``none`` means the generated residual does not contain
the fault at all (possible for non-minimal equation sets, whose cheapest residual may use a
subset of the equations).

* ``S[a, f] = 1`` when fault f enters ARR a's residual strongly;
* ``G[a, f] = 1`` when it enters at all (the signature the isolator uses, ``G <= H``).

ARRs whose residual cannot be generated, or needs a derivative beyond the state-variable filter
(order ``FilterSpec().order - 1``), cannot run online; they are reported as ``unusable``.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> from spacecraft_fdi.analysis.result import Arr
    >>> m = load_model()
    >>> sens = strong_sensitivity(m, [Arr("ARR7", ("C1", "C3", "C4", "C15", "C17"),
    ...                                   ("f1", "f3", "f_phi"), ())], ("f1", "f3", "f_phi"))
    >>> sens.strong["ARR7"], sens.classes[("ARR7", "f3")]
    (('f1', 'f_phi'), 'integral')
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spacecraft_fdi import budget
from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.errors import ResidualError
from spacecraft_fdi.model.model import Model
from spacecraft_fdi.residuals.compile import FilterSpec
from spacecraft_fdi.residuals.cover import cover
from spacecraft_fdi.residuals.generate import (
    beyond_filter_why,
    generate_residual,
    max_derivative_order,
)
from spacecraft_fdi.residuals.sensitivity import EXONERATING, classify_fault


@dataclass(frozen=True)
class StrongSensitivity:
    """How each fault enters each usable ARR's generated residual.

    Attributes:
        ids: Ids of the usable ARRs (rows of ``s`` and ``g``), in input order.
        faults: The faults (columns), in the given order.
        s: Strong-sensitivity matrix, uint8 (usable ARRs x faults).
        g: Generated-residual signature, uint8 (1 where the class is not ``none``).
        classes: ``(arr id, fault) -> class`` for every fault of the ARR's structural signature.
        unusable: ARR id -> why its residual cannot run online (not generated / derivative order /
            not derived within the time budget).
        numeric: ``(arr id, fault)`` pairs whose class was decided numerically (the symbolic
            step ran out of its time budget; ``spacecraft_fdi/budget.py``).
        coefficients: ``(arr id, fault) -> c`` for the strong pairs whose constant coefficient
            is known (``r = c f`` direct, ``r = c der(f)`` derivative, with the parameters'
            values; :func:`spacecraft_fdi.residuals.sensitivity.fault_coefficients`): the size
            of the response, for the fault-to-noise check
            (:mod:`spacecraft_fdi.selection.detection`).
        observers: Ids of the usable ARRs whose residual is an observer residual
            (``Residual.observer``: faults ``transient`` or ``modulated`` only, never strong);
            the selection prefers the others (:func:`prefer_non_observers`).
    """

    ids: tuple[str, ...]
    faults: tuple[str, ...]
    s: np.ndarray
    g: np.ndarray
    classes: Mapping[tuple[str, str], str]
    unusable: Mapping[str, str]
    numeric: tuple[tuple[str, str], ...] = ()
    coefficients: Mapping[tuple[str, str], float] = field(default_factory=dict)
    observers: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able form (:meth:`from_dict` reads it back): a signature computed once and
        stored, e.g. a test's, instead of generating every residual again."""
        return {"ids": list(self.ids), "faults": list(self.faults),
                "s": self.s.astype(int).tolist(), "g": self.g.astype(int).tolist(),
                "classes": [[a, f, c] for (a, f), c in self.classes.items()],
                "unusable": dict(self.unusable),
                "numeric": [list(p) for p in self.numeric],
                "coefficients": [[a, f, c] for (a, f), c in self.coefficients.items()],
                "observers": list(self.observers)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> StrongSensitivity:
        """Inverse of :meth:`to_dict`."""
        shape = (len(d["ids"]), len(d["faults"]))
        return cls(ids=tuple(d["ids"]), faults=tuple(d["faults"]),
                   s=np.array(d["s"], dtype=np.uint8).reshape(shape),
                   g=np.array(d["g"], dtype=np.uint8).reshape(shape),
                   classes={(a, f): c for a, f, c in d["classes"]},
                   unusable=dict(d["unusable"]),
                   numeric=tuple((a, f) for a, f in d.get("numeric", ())),
                   coefficients={(a, f): float(c) for a, f, c in d.get("coefficients", ())},
                   observers=tuple(d.get("observers", ())))

    @property
    def strong(self) -> dict[str, tuple[str, ...]]:
        """ARR id -> faults entering its residual strongly (rows of ``s``)."""
        return {a: tuple(f for j, f in enumerate(self.faults) if self.s[i, j])
                for i, a in enumerate(self.ids)}


def strong_sensitivity(model: Model, arrs: Sequence[Arr], faults: Sequence[str]
                       ) -> StrongSensitivity:
    """Generate each ARR's residual from ``model`` and classify each of its faults.

    Args:
        model: The model the ARRs were derived from.
        arrs: The ARR set.
        faults: The faults (columns of ``s``/``g``); faults outside an ARR's structural
            signature are 0 in its rows.

    Returns:
        The :class:`StrongSensitivity` of the usable ARRs.
    """
    faults = tuple(faults)
    limit = FilterSpec().order - 1
    ids: list[str] = []
    s_rows: list[list[int]] = []
    g_rows: list[list[int]] = []
    classes: dict[tuple[str, str], str] = {}
    unusable: dict[str, str] = {}
    numeric: list[tuple[str, str]] = []
    coefficients: dict[tuple[str, str], float] = {}
    observers: list[str] = []
    cover(model, arrs)      # a command's budget: every ARR first, then the best forms
    with budget.task("strong sensitivity", len(arrs)) as step:
        for k, a in enumerate(arrs):
            step(k, a.id)
            _row(model, a, faults, limit, ids, s_rows, g_rows, classes, unusable, numeric,
                 coefficients, observers)
    shape = (len(ids), len(faults))
    return StrongSensitivity(
        ids=tuple(ids), faults=faults,
        s=np.array(s_rows, dtype=np.uint8).reshape(shape),
        g=np.array(g_rows, dtype=np.uint8).reshape(shape),
        classes=classes, unusable=unusable, numeric=tuple(numeric), coefficients=coefficients,
        observers=tuple(observers))


def prefer_non_observers(sens: StrongSensitivity) -> StrongSensitivity:
    """``sens`` without its observer rows when every fault they detect is detected by another
    usable ARR too (they are then listed in ``unusable`` with that reason); else unchanged.

    Observer residuals (``Residual.observer``) see their faults only as ``transient`` or
    ``modulated``: they never exonerate (no strong pair, no robust pair of their own) and a
    constant fault may be visible only for the observer's time constant. So the strong
    selection is made among the other residuals whenever they keep detectability: the
    observer residuals available since issue 22 item 2 change no selection that could be
    made before (the skewed gyros' nine); they are kept only for a fault nothing else sees.
    """
    if not sens.observers:
        return sens
    observers = set(sens.observers)
    obs = np.array([a in observers for a in sens.ids], dtype=bool)
    seen_all = sens.g.any(axis=0)
    seen_rest = sens.g[~obs].any(axis=0) if (~obs).any() else np.zeros_like(seen_all)
    if not np.array_equal(seen_all, seen_rest):
        return sens
    keep = ~obs
    why = ("observer residual (transient or modulated responses only): left out, every fault "
           "it detects is detected by another residual (docs/residuals.md, observer residuals)")
    return StrongSensitivity(
        ids=tuple(a for a, k in zip(sens.ids, keep, strict=True) if k), faults=sens.faults,
        s=sens.s[keep], g=sens.g[keep],
        classes={k: v for k, v in sens.classes.items() if k[0] not in observers},
        unusable={**sens.unusable, **dict.fromkeys(sens.observers, why)},
        numeric=tuple(p for p in sens.numeric if p[0] not in observers),
        coefficients={k: v for k, v in sens.coefficients.items()
                      if k[0] not in observers})


def _row(model: Model, a: Arr, faults: tuple[str, ...], limit: int, ids: list[str],
         s_rows: list[list[int]], g_rows: list[list[int]],
         classes: dict[tuple[str, str], str], unusable: dict[str, str],
         numeric: list[tuple[str, str]], coefficients: dict[tuple[str, str], float],
         observers: list[str] | None = None) -> None:
    """One ARR's row of ``s`` and ``g`` (or its reason in ``unusable``); an observer
    residual's id also goes to ``observers``."""
    try:
        r = generate_residual(model, a)
    except ResidualError as exc:
        unusable[a.id] = f"no residual: {exc}"
        return
    order = max_derivative_order(r.expr)
    if order > limit:
        unusable[a.id] = beyond_filter_why(r, order, limit)
        return
    own = set(a.faults)
    s_row, g_row = [], []
    for f in faults:
        cls, how = (classify_fault(r, f, faults=model.faults, parameters=model.parameters)
                    if f in own else ("none", "symbolic"))
        if f in own:
            classes[(a.id, f)] = cls
            if how == "numeric":
                numeric.append((a.id, f))
            if cls in EXONERATING:
                c = _coefficient(r, f, model, cls)
                if c is not None:
                    coefficients[(a.id, f)] = c
        s_row.append(int(cls in EXONERATING))
        g_row.append(int(cls != "none"))
    ids.append(a.id)
    s_rows.append(s_row)
    g_rows.append(g_row)
    if observers is not None and getattr(r, "observer", False):
        observers.append(a.id)


def _coefficient(r: Any, fault: str, model: Model, cls: str) -> float | None:
    """The response coefficient of a strong pair, or ``None`` (not constant, or not derived
    within the session's ``sensitivity_s``: noted, the pair is then not rated)."""
    from spacecraft_fdi.residuals.sensitivity import fault_coefficients

    ses = budget.current()
    if ses.remaining() <= 0:
        ses.note(f"{r.id}: coefficient of {fault}: time budget spent; not rated")
        return None
    try:
        ok, out = budget.attempt(ses.limit(ses.budget.sensitivity_s),
                                 f"{r.id}: coefficient of {fault}", fault_coefficients, r,
                                 fault, faults=model.faults, parameters=model.parameters,
                                 cls=cls)
    except (ResidualError, ValueError, TypeError, ZeroDivisionError):
        return None
    if not ok:
        ses.note(f"{r.id}: coefficient of {fault} not derived within the time budget; "
                 "not rated")
        return None
    return out if isinstance(out, float) else None


def robust_pairs(s: np.ndarray, g: np.ndarray, faults: Sequence[str]
                 ) -> tuple[tuple[str, str], ...]:
    """Ordered pairs ``(fi, fj)`` robustly isolable: some ARR has ``S[fj] = 1``, ``G[fi] = 0``.

    Such an ARR stays quiet under fi and its quietness rules fj out (the isolator's
    exoneration), so fi is never reported as the ambiguity "fi or fj" once settled.
    """
    # cover[i, j] = number of ARRs quiet under fi and strongly sensitive to fj
    cover = (1.0 - g.astype(np.float32)).T @ s.astype(np.float32)
    n = len(faults)
    return tuple((faults[i], faults[j]) for i in range(n) for j in range(n)
                 if i != j and cover[i, j] > 0)
