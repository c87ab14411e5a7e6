# SPDX-License-Identifier: Apache-2.0
"""Campaign statistics: detection curves, delays, isolation, false-alarm rate, with 95 % bounds.

Design notes:

* **Proportions** (detection, correct isolation) carry the exact Clopper-Pearson two-sided
  95 % interval (``beta`` quantiles): with 5 seeds per cell a point estimate alone says little;
  0/n and n/n get the one-sided-looking ``[0, 1-0.025^(1/n)]`` / ``[0.025^(1/n), 1]`` bounds.
* **False-alarm rate** per hour of nominal message time is a Poisson rate; its 95 % upper
  bound is the one-sided ``chi2.ppf(0.95, 2k + 2) / (2 T)``, i.e. ``-ln(0.05) / T = 2.996 / T``
  for zero events (the "rule of three"): 100 h without a false alarm bound the rate at 0.030/h.
  One-sided because the question is "how bad could it be", and the goal is a ceiling.
* **Goals** (issue 12) are evaluated in ``goals``: 0 false alarms with upper bound <= 0.03/h,
  detection >= 99 % and correct isolation >= 95 % over the medium and large sizes, per
  configuration. Runs whose record holds an ``error`` are counted apart, never as misses;
  ``infrastructure_failures`` counts the runs lost to the cluster (``complete`` is then false:
  ``--resume`` runs them again).
* Delays are summarised by median, 90th percentile and maximum (s after onset) over the
  detected runs.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from spacecraft_fdi.campaign.run import diagnosed_label

CONFIDENCE = 0.95
FALSE_ALARM_GOAL_PER_H = 0.03
DETECTION_GOAL = 0.99
ISOLATION_GOAL = 0.95
GOAL_SIZES = ("medium", "large")


def clopper_pearson(k: int, n: int, *, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Exact two-sided interval of a binomial proportion ``k / n`` (``(0, 1)`` for n = 0)."""
    from scipy.stats import beta

    if n <= 0:
        return 0.0, 1.0
    a = (1.0 - confidence) / 2.0
    lo = 0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1.0 - a, k + 1, n - k))
    return lo, hi


def poisson_upper(k: int, exposure: float, *, confidence: float = CONFIDENCE) -> float:
    """One-sided upper bound of a Poisson rate: ``k`` events over ``exposure`` (e.g. hours)."""
    from scipy.stats import chi2

    if exposure <= 0:
        return math.inf
    return float(chi2.ppf(confidence, 2 * k + 2)) / (2.0 * exposure)


def _rate(k: int, n: int) -> dict[str, Any]:
    lo, hi = clopper_pearson(k, n)
    return {"n": n, "k": k, "p": None if n == 0 else round(k / n, 6), "lo95": round(lo, 6),
            "hi95": round(hi, 6)}


def _quantiles(xs: Sequence[float]) -> dict[str, float | None]:
    if not xs:
        return {"median": None, "p90": None, "max": None}
    s = sorted(xs)

    def q(p: float) -> float:
        pos = p * (len(s) - 1)
        lo = math.floor(pos)
        hi = min(lo + 1, len(s) - 1)
        return s[lo] + (s[hi] - s[lo]) * (pos - lo)

    return {"median": round(q(0.5), 3), "p90": round(q(0.9), 3), "max": round(s[-1], 3)}


def _cell(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    ok = [r for r in rows if not r.get("error")]
    det = [r for r in ok if r.get("detected")]
    out = {
        "runs": len(rows), "errors": len(rows) - len(ok),
        "detection": _rate(len(det), len(ok)),
        "correct_isolation": _rate(sum(1 for r in ok if r.get("correct_isolation")), len(ok)),
        "exact_isolation": _rate(sum(1 for r in ok if r.get("exact_isolation")), len(ok)),
        "delay_s": _quantiles([r["detection_delay_s"] for r in det
                               if r.get("detection_delay_s") is not None]),
        "false_alarms_before_onset": sum(r.get("false_alarms") or 0 for r in ok),
    }
    errs = _estimate_errors(det)
    if errs:
        out["estimate_within_20pct"] = _rate(sum(1 for e in errs if e <= 0.2), len(errs))
        out["estimate_rel_error"] = _quantiles(errs)
    mags = sorted({m for r in rows for m in (r.get("magnitudes") or []) if m is not None})
    if mags:
        out["magnitudes"] = mags
    return out


ESTIMATED_TYPES = ("bias", "drift", "friction")
"""Fault types whose injected size the fault-size estimate (issue 11) is compared with."""


def _estimate_errors(rows: Sequence[Mapping[str, Any]]) -> list[float]:
    """|estimate - injected| / |injected| of the true fault, single faults of
    :data:`ESTIMATED_TYPES` whose record has an estimate for it."""
    errs = []
    for r in rows:
        if r.get("kind") != "fault" or r["types"][0] not in ESTIMATED_TYPES:
            continue
        est = (r.get("estimates") or {}).get(r["faults"][0])
        mag = r["magnitudes"][0]
        if not isinstance(est, Mapping) or not mag:
            continue
        value = est.get("value")
        if isinstance(value, (int, float)) and math.isfinite(value):
            errs.append(abs(value - mag) / abs(mag))
    return errs


def noise_levels(sim_config: Any = None) -> dict[str, Any]:
    """The sensor noise that sets the detection limit (per-sample sigma, units of the signal)."""
    from spacecraft_fdi.sim import load_sim_config

    cfg = sim_config if sim_config is not None else load_sim_config()
    from spacecraft_fdi.sim.names import SENSOR_UNITS

    units = SENSOR_UNITS
    return {name: {"sigma_per_sample": getattr(cfg, name).sigma,
                   "bias": list(getattr(cfg, name).bias),
                   "rate_hz": float(cfg.rates[name]), "unit": unit}
            for name, unit in units.items()}


def summarize_records(records: Iterable[Mapping[str, Any]], *, campaign: Any = None
                      ) -> dict[str, Any]:
    """``summary.json``: per configuration, every table the figures and the report read."""
    rows = list(records)
    configs = list(dict.fromkeys(r["configuration"] for r in rows))
    if campaign is not None:  # file order first
        order = [c.name for c in campaign.configurations]
        configs = [c for c in order if c in configs] + [c for c in configs if c not in order]
    lost = {r["run_id"] for r in rows if r.get("failure") == "infrastructure"}
    out: dict[str, Any] = {
        "campaign": getattr(campaign, "name", None),
        "complete": not lost and (campaign is None
                                  or len({r["run_id"] for r in rows}) == len(campaign.runs)),
        "runs": len({r["run_id"] for r in rows}),
        "records": len(rows),
        "errors": sum(1 for r in rows if r.get("error")),
        "infrastructure_failures": len(lost),
        "configurations": {},
    }
    iface = campaign_interface(campaign)
    model = getattr(campaign, "model", None)
    if model is not None:
        out["model"] = str(model)
        out["interface"] = str(getattr(campaign, "interface", None))
        out["scenario"] = str(getattr(campaign, "sim_config", None))
    out["components"] = [c.name for c in iface.components]
    try:
        if model is not None:
            out["noise"] = model_noise_levels(str(campaign.sim_config), iface)
        else:
            from spacecraft_fdi.campaign.run import sim_config_for

            out["noise"] = noise_levels(sim_config_for(getattr(campaign, "sim_config", None)))
    except Exception:  # noqa: BLE001 - informative only
        out["noise"] = {}
    for c in configs:
        mine = [r for r in rows if r["configuration"] == c]
        out["configurations"][c] = _config_summary(mine, iface)
    return out


def campaign_interface(campaign: Any = None) -> Any:
    """The interface a campaign's components belong to (the packaged probe's by default)."""
    from spacecraft_fdi.campaign.run import interface_for

    configs = getattr(campaign, "configurations", None) or ()
    return interface_for(configs[0] if configs else None)


def model_noise_levels(scenario: str, interface: Any) -> dict[str, Any]:
    """A model campaign's sensor noise (its base scenario's ``noise``, per-sample sigma),
    with each signal's unit from the interface."""
    from spacecraft_fdi.model.loader import read_yaml, strip_lines

    raw = strip_lines(read_yaml(scenario))
    units = {c.signal: c.unit for st in interface.streams for c in st.channels}
    rate = raw.get("rate_hz")
    return {str(name): {"sigma_per_sample": float(sigma), "rate_hz": rate,
                        "unit": units.get(str(name))}
            for name, sigma in (raw.get("noise") or {}).items()}


def _config_summary(rows: Sequence[Mapping[str, Any]], interface: Any = None
                    ) -> dict[str, Any]:
    nominal = [r for r in rows if r["kind"] == "nominal" and not r.get("error")]
    hours = sum(r.get("message_time_s") or 0.0 for r in nominal) / 3600.0
    k = sum(r.get("false_alarms") or 0 for r in nominal)
    fa = {
        "runs": len(nominal), "seeds": len({r["seed"] for r in nominal}),
        "hours": round(hours, 6), "false_alarms": k,
        "runs_with_false_alarm": sum(1 for r in nominal if r.get("false_alarms")),
        "rate_per_h": None if hours == 0 else round(k / hours, 6),
        "upper95_per_h": None if hours == 0 else round(poisson_upper(k, hours), 6),
        "errors": sum(1 for r in rows if r["kind"] == "nominal" and r.get("error")),
    }
    singles = [r for r in rows if r["kind"] == "fault"]
    cells: dict[str, dict[str, dict[str, Any]]] = {}
    groups: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {}
    for r in singles:
        groups.setdefault((r["components"][0], r["types"][0], r["size"]), []).append(r)
    for (comp, ftype, size), g in sorted(groups.items()):
        cells.setdefault(f"{comp}/{ftype}", {})[size] = _cell(g)
    by_type: dict[str, dict[str, Any]] = {}
    for ftype in sorted({r["types"][0] for r in singles}):
        per_size: dict[str, list[Mapping[str, Any]]] = {}
        for r in singles:
            if r["types"][0] == ftype:
                per_size.setdefault(r["size"], []).append(r)
        by_type[ftype] = {s: _cell(g) for s, g in sorted(per_size.items())}
    goal_rows = [r for r in singles if r["size"] in GOAL_SIZES]
    goal = _cell(goal_rows)
    confusion: dict[str, dict[str, int]] = {}
    for r in singles:
        if r.get("error"):
            continue
        row = confusion.setdefault(r["components"][0], {})
        col = diagnosed_label(r.get("best_diagnosis") or [], interface) \
            if r.get("detected") else "none"
        row[col] = row.get(col, 0) + 1
    pairs = [r for r in rows if r["kind"] == "pair"]
    pair = _cell(pairs)
    pair["true_pair_in_diagnoses"] = _rate(
        sum(1 for r in pairs if r.get("pair_in_diagnoses") and not r.get("error")),
        sum(1 for r in pairs if not r.get("error")))
    all_ok = [r for r in rows if not r.get("error")]
    goals = {
        "false_alarms_zero": k == 0 and hours > 0,
        "false_alarm_upper95_le_0.03_per_h": (fa["upper95_per_h"] is not None
                                              and fa["upper95_per_h"] <= FALSE_ALARM_GOAL_PER_H),
        "nominal_hours_ge_100": hours >= 100.0,
        "detection_ge_0.99_medium_large": (goal["detection"]["p"] is not None
                                           and goal["detection"]["p"] >= DETECTION_GOAL),
        "isolation_ge_0.95_medium_large": (goal["correct_isolation"]["p"] is not None
                                           and goal["correct_isolation"]["p"] >= ISOLATION_GOAL),
    }
    return {
        "records": len(rows),
        "errors": len(rows) - len(all_ok),
        "wall_time_s": round(sum(r.get("wall_time_s") or 0.0 for r in rows), 3),
        "nominal": fa,
        "single_faults": _cell(singles),
        "medium_and_large": goal,
        "by_type": by_type,
        "cells": cells,
        "pairs": pair,
        "confusion": confusion,
        "goals": goals,
        "error_messages": sorted({str(r["error"]) for r in rows if r.get("error")})[:20],
    }
