# SPDX-License-Identifier: Apache-2.0
"""Selection that keeps detection: per fault, a residual within a factor 2 of the best F/N.

Structural criteria (and the strong one) say *whether* a residual reacts to a fault, not how
fast: a selection can keep every robust pair and still drop the only residual that sees a fault
well above its noise, so that fault is found late, by weak terms, or ambiguously (issue 22: a
strong selection turned a 0.3 s detection into 40 s). This module rates each (residual, fault)
pair by its **fault-to-noise ratio** and turns "keep a fast residual for every fault" into
set-cover rows of the same program, so the optimum stays exact.

* **Response to a unit step of the fault** (the size of an additive/step fault as the filtered
  residual shows it): ``direct`` (``r = c f``) gives ``|c|``; ``derivative`` (``r = c der(f)``)
  gives ``|c| x p``, ``p`` the peak of the state-variable filter's first derivative of a unit
  step (:func:`derivative_step_peak`, 1/s; 0.170 /s at the packaged 0.1 Hz, order 3). ``c`` is the
  constant coefficient with the model's parameter values
  (:func:`spacecraft_fdi.residuals.sensitivity.fault_coefficients`). Weak classes (``modulated``,
  ``integral``: the isolator never lets them exonerate, and their size depends on the operating
  point or grows with time) and coefficients that are not constant are **not rated**.
* **Noise**: the residual's nominal sigma from the thresholds file, matched by equation set
  (``nominal_sigma``, the calibrated spread of the filtered residual on nominal recordings). A
  residual with no entry is **not rated** (listed in ``unrated``: calibrate it, e.g.
  ``calibrate --arrs`` on a file with the full set, for a complete check). No noise is
  propagated from the measurements: a made-up sigma would make the check say more than it knows.
* ``F/N[a, f] = response / sigma``. For each fault f, ``best_f`` is the largest F/N over the
  full (usable) set; the **detection row** of f holds the residuals with
  ``F/N >= best_f / DETECTION_FACTOR``, and the selection must hit it (label ``(f, "fast")``).
  The full set always satisfies every row, so these rows never make the program infeasible.
* A fault with no rated residual in the full set is **given up**, with the reason (no strong
  response with a constant coefficient; or its strong residuals have no nominal sigma).

Example (the packaged probe's paper ARRs: gyro 3 is seen fast only by ARR6):
    >>> from spacecraft_fdi.model import load_model
    >>> from spacecraft_fdi.analysis import analyze
    >>> from spacecraft_fdi.selection.sensitivity import strong_sensitivity
    >>> from spacecraft_fdi.detection.thresholds import load_thresholds
    >>> m = load_model(); res = analyze(m, mode="paper")
    >>> fn = fault_to_noise(strong_sensitivity(m, res.arrs, res.faults), res.arrs,
    ...                     load_thresholds())
    >>> rows, labels, given_up = detection_rows(fn)
    >>> [fn.ids[i] for i in rows[labels.index(("f3", "fast"))].nonzero()[0]], given_up
    (['ARR6'], {})
    >>> round(derivative_step_peak(FilterSpec()), 4)
    0.1701
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.residuals.compile import FilterSpec
from spacecraft_fdi.selection.cover import natural_key

if TYPE_CHECKING:
    from spacecraft_fdi.detection.thresholds import Thresholds
    from spacecraft_fdi.selection.sensitivity import StrongSensitivity

DETECTION_FACTOR = 2.0
"""A selection keeps, for every fault, a residual with F/N >= best of the full set / this."""


def derivative_step_peak(spec: FilterSpec) -> float:
    """Peak of the binomial SVF's first-derivative output for a unit step input (1/s).

    The filter is ``wc^n / (s + wc)^n``; its derivative output for a unit step is the filter's
    impulse response ``wc^n t^(n-1) e^(-wc t) / (n-1)!``, largest at ``t = (n-1)/wc``.
    """
    wc = 2.0 * math.pi * spec.cutoff_hz
    n = spec.order
    return wc * (n - 1) ** (n - 1) * math.exp(-(n - 1)) / math.factorial(n - 1)


@dataclass(frozen=True)
class FaultToNoise:
    """Fault-to-noise ratios of the usable ARRs (rows) for the faults (columns).

    Attributes:
        ids: Usable ARR ids (the rows of ``fn``, as in the strong sensitivity).
        faults: The faults (columns).
        fn: F/N, float (ARRs x faults); ``nan`` where not rated, 0 where the fault does not
            enter strongly.
        sigma: ARR id -> nominal sigma used (``None``: no thresholds entry).
        unrated: ``(ARR id, fault)`` -> why a strong pair has no F/N.
        thresholds_file: The thresholds file the sigmas came from (``None``: none given).
        step_peak_per_s: :func:`derivative_step_peak` of the filter used.
    """

    ids: tuple[str, ...]
    faults: tuple[str, ...]
    fn: np.ndarray
    sigma: Mapping[str, float | None]
    unrated: Mapping[tuple[str, str], str] = field(default_factory=dict)
    thresholds_file: str | None = None
    step_peak_per_s: float = 0.0

    def best(self, fault: str, keep: np.ndarray | None = None) -> tuple[str, float] | None:
        """``(ARR id, F/N)`` of the best rated residual for ``fault`` (among ``keep``)."""
        j = self.faults.index(fault)
        col = self.fn[:, j].copy()
        if keep is not None:
            col[~keep] = np.nan
        if not np.any(np.isfinite(col) & (col > 0)):
            return None
        i = int(np.nanargmax(col))
        return self.ids[i], float(col[i])


def fault_to_noise(sens: StrongSensitivity, arrs: Sequence[Arr],
                   thresholds: Thresholds | None) -> FaultToNoise:
    """Rate every strong (usable ARR, fault) pair of ``sens`` (module docstring).

    Args:
        sens: The strong sensitivity of the ARRs, with its ``coefficients``.
        arrs: The ARRs (for their equation sets; the usable ones are looked up by id).
        thresholds: The thresholds file whose ``nominal_sigma`` is the noise (``None``: every
            pair unrated).
    """
    by_id = {a.id: a for a in arrs}
    spec = FilterSpec() if thresholds is None else FilterSpec(cutoff_hz=thresholds.cutoff_hz)
    peak = derivative_step_peak(spec)
    fn = np.zeros((len(sens.ids), len(sens.faults)))
    sigma: dict[str, float | None] = {}
    unrated: dict[tuple[str, str], str] = {}
    for i, aid in enumerate(sens.ids):
        entry = None if thresholds is None else thresholds.entry(by_id[aid].equations)
        sg = entry.nominal_sigma if entry is not None else float("nan")
        sigma[aid] = sg if math.isfinite(sg) and sg > 0 else None
        for j, f in enumerate(sens.faults):
            if not sens.s[i, j]:
                continue
            c = sens.coefficients.get((aid, f))
            cls = sens.classes.get((aid, f), "direct")
            if c is None:
                fn[i, j] = np.nan
                unrated[(aid, f)] = f"{cls} response without a constant coefficient"
            elif sigma[aid] is None:
                fn[i, j] = np.nan
                unrated[(aid, f)] = ("no thresholds file for the model" if thresholds is None
                                     else "no nominal sigma in the thresholds file")
            else:
                gain = abs(c) * (peak if cls == "derivative" else 1.0)
                fn[i, j] = gain / float(sigma[aid])  # type: ignore[arg-type]
    where = None if thresholds is None or thresholds.path is None else str(thresholds.path)
    return FaultToNoise(ids=tuple(sens.ids), faults=tuple(sens.faults), fn=fn, sigma=sigma,
                        unrated=unrated, thresholds_file=where, step_peak_per_s=peak)


def detection_rows(fn: FaultToNoise, factor: float = DETECTION_FACTOR
                   ) -> tuple[np.ndarray, list[tuple[str, str]], dict[str, str]]:
    """``(rows, labels, given_up)``: one cover row per rated fault, and the faults given up.

    Row ``(f, "fast")`` holds the ARRs with ``F/N >= best_f / factor``. ``given_up``: fault ->
    reason, for the faults with a structural signature but no rated residual. Faults no usable
    ARR responds to strongly are given up too (``"no residual responds strongly"``).
    """
    rows: list[np.ndarray] = []
    labels: list[tuple[str, str]] = []
    given_up: dict[str, str] = {}
    for j, f in enumerate(fn.faults):
        col = fn.fn[:, j]
        rated = np.isfinite(col) & (col > 0)
        if not rated.any():
            given_up[f] = _why_unrated(fn, f)
            continue
        best = float(col[rated].max())
        rows.append((rated & (col >= best / factor)).astype(np.uint8))
        labels.append((f, "fast"))
    m = np.array(rows, dtype=np.uint8).reshape(len(rows), len(fn.ids))
    return m, labels, given_up


def _why_unrated(fn: FaultToNoise, fault: str) -> str:
    why = {a: r for (a, f), r in fn.unrated.items() if f == fault}
    if not why:
        return ("no usable residual responds to it strongly (direct or derivative): only "
                "weak (modulated/integral) responses, whose size is not rated")
    parts = sorted(set(why.values()))
    hint = ("; calibrate them for a complete check"
            if any("no nominal sigma" in p or "no thresholds" in p for p in parts) else "")
    return (f"its strong residual(s) {' '.join(sorted(why, key=natural_key))} are not rated "
            f"({'; '.join(parts)}{hint})")


def detection_report(fn: FaultToNoise, keep: np.ndarray, given_up: Mapping[str, str],
                     factor: float = DETECTION_FACTOR) -> dict[str, Any]:
    """Per fault: best residual and F/N in the full set and in the selection (JSON-able).

    ``faults[f]`` is ``{"full": {"arr", "fn"}, "selected": {"arr", "fn"}, "ratio",
    "kept", "unrated"}`` (``ratio`` = selected / full best; ``kept``: ``ratio >= 1/factor``), or
    ``{"given_up": reason}``.
    """
    out: dict[str, Any] = {}
    for f in fn.faults:
        unrated = sorted((a for (a, g) in fn.unrated if g == f), key=natural_key)
        if f in given_up:
            out[f] = {"given_up": given_up[f], "unrated": unrated}
            continue
        full = fn.best(f)
        sub = fn.best(f, keep)
        assert full is not None  # not given up: some rated residual
        ratio = 0.0 if sub is None else sub[1] / full[1]
        out[f] = {"full": {"arr": full[0], "fn": _sig(full[1])},
                  "selected": None if sub is None else {"arr": sub[0], "fn": _sig(sub[1])},
                  "ratio": _sig(ratio), "kept": bool(ratio >= 1.0 / factor - 1e-12),
                  "unrated": unrated}
    return {"factor": factor, "thresholds_file": fn.thresholds_file,
            "derivative_step_peak_per_s": _sig(fn.step_peak_per_s),
            "given_up": dict(given_up), "faults": out}


def _sig(x: float) -> float:
    return float(f"{x:.4g}")
