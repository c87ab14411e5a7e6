# SPDX-License-Identifier: Apache-2.0
"""Report section on the fault cases: residual plots (paper Figs. 2-6) and detection tables.

For each case the simulator runs the scenario and the nominal scenario with the same seed and
duration (one nominal run per distinct (seed, duration), shared by the cases), in process and in
batch mode: :func:`spacecraft_fdi.sim.simulate` then
:func:`spacecraft_fdi.fdi.batch.run_batch`, the same evaluation ``spacecraft-fdi replay`` runs
on a recorded bag of the same scenario (``replay --json`` summary keys are reproduced exactly:
``duration``, ``first_alarm_time``, ``fired``, ``alarms``, ``candidates``).

ARR sets replayed: ``paper`` (all eight paper ARRs: the residual plots), ``selection`` (the
selection file the node uses, ``config/selection.yaml``) and, to separate gyro 1 from gyro 3,
the ILP selections of the complete and structural (mixed) ARR sets.

The *fault-to-noise ratio* of a residual in a case is ``max |r_fault - r_nominal|`` after the
onset divided by the nominal run's robust standard deviation of ``r`` (1.4826 x median
absolute deviation, so the filters' warm-up transient does not count as noise). The seed is the
same, so the noise is the same until the fault acts: above ~5 a fault is plainly visible,
below ~1 it is buried.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from spacecraft_fdi.contract import ResidualState
from spacecraft_fdi.errors import ReportError
from spacecraft_fdi.interface import packaged_interface
from spacecraft_fdi.model import Model
from spacecraft_fdi.report.analysis_section import fmt_groups, fmt_set
from spacecraft_fdi.report.document import Document

_GROUP_UNITS = {"dynamics": "N·m", "controller": "N·m", "kinematics": "rad/s", "gyro": "rad/s",
                "uv": "rad", "estimator": "rad/s"}


def residual_unit(model: Model, residual: Any) -> str:
    """Unit of a residual: that of its residual equation (by group), ``"scaled"`` otherwise.

    The packaged model's groups: dynamics N·m (torque balance), wheels N·m with a derivative
    (J·dϖ/dt = -u) else N·m·s (momentum), kinematics/gyro/estimator rad/s, uv rad. A
    signal-dependent denominator is kept by the generator (issue 22), so the residual keeps its
    equation's unit.
    """
    try:
        eq = model.equation(residual.residual_equation)
    except KeyError:
        return "model units"
    if eq.group == "wheels":
        return "N·m" if eq.derivatives else "N·m·s"
    return _GROUP_UNITS.get(eq.group, "model units")


STATE_CODES: tuple[ResidualState, ...] = tuple(ResidualState)
"""Residual states in code order (:class:`~spacecraft_fdi.contract.ResidualState`)."""


@dataclass
class SetRun:
    """One ARR set replayed over one run: residual traces and the ``replay --json`` summary.

    ``states`` holds per tick and residual the index of the state in :data:`STATE_CODES`.
    """

    key: str
    ids: tuple[str, ...]
    units: tuple[str, ...]
    t: np.ndarray
    r: np.ndarray
    thresholds: np.ndarray
    states: np.ndarray
    summary: dict[str, Any]
    t_nom: np.ndarray = field(default_factory=lambda: np.zeros(0))
    r_nom: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    nominal_summary: dict[str, Any] = field(default_factory=dict)


_PIPES: dict[tuple[str, str, tuple[str, ...]], Any] = {}


def _pipeline(model_path: str, key: str, arrs: tuple[Any, ...]) -> Any:
    """Build (once per process) the core's pipeline for one ARR set."""
    from spacecraft_fdi.fdi.core import FdiConfig
    from spacecraft_fdi.fdi.pipeline import build_pipeline

    k = (model_path, key, tuple(a.id for a in arrs))
    if k not in _PIPES:
        _PIPES[k] = build_pipeline(FdiConfig.default(model=Path(model_path), arrs=arrs))
    return _PIPES[k]


def _truth_onset(sim: Any) -> float | None:
    """First ground-truth stamp with a fault active (what ``replay`` reads from the bag)."""
    tf = sim.truth.get("truth_faults") if sim.truth else None
    if tf is None or not len(tf):
        return None
    n = tf.values.shape[1] // 2
    active = np.nonzero((tf.values[:, :n] != 0.0).any(axis=1))[0]
    return float(tf.stamps_ns[active[0]]) * 1e-9 if active.size else None


def _run_sets(model: Model, sim: Any, sets: Mapping[str, tuple[Any, ...]],
              onset_s: float | None) -> dict[str, SetRun]:
    from spacecraft_fdi.fdi.batch import run_batch
    from spacecraft_fdi.fdi.replay import summarize as replay_summarize

    streams = {s: (d.stamps_ns, d.values) for s, d in sim.streams.items()}
    first = min(int(d.stamps_ns[0]) for d in sim.streams.values() if len(d)) * 1e-9
    last = max(int(d.stamps_ns[-1]) for d in sim.streams.values() if len(d)) * 1e-9
    out = {}
    for key, arrs in sets.items():
        pipe = _pipeline(str(model.path), key, arrs)
        outs = run_batch(pipe, streams)
        code = {c: i for i, c in enumerate(STATE_CODES)}
        out[key] = SetRun(
            key=key, ids=tuple(pipe.residual_ids),
            units=tuple(residual_unit(model, res) for res in pipe.residuals),
            t=np.array([o.stamp_s for o in outs]),
            r=np.array([o.residuals for o in outs], dtype=float).reshape(len(outs), -1),
            thresholds=np.asarray(pipe.thresholds, dtype=float),
            states=np.array([[code[x] for x in o.states] for o in outs],
                            dtype=np.uint8).reshape(len(outs), -1),
            summary=replay_summarize(outs, residual_ids=pipe.residual_ids, start_s=first,
                                     end_s=last, fault_onset_s=onset_s))
    return out


def union_set(sets: Mapping[str, tuple[Any, ...]]) -> tuple[tuple[Any, ...],
                                                           dict[tuple[str, str], str]]:
    """One ARR per distinct equation set over all ``sets``, and (set, ARR id) -> union id.

    Residuals depend only on the model and the equation set, thresholds are looked up by
    equation set and persistence is per residual, so one pipeline over the union gives every
    residual's nominal trace and states exactly as the per-set pipelines would.
    """
    from dataclasses import replace

    by_eqs: dict[tuple[str, ...], Any] = {}
    mapping: dict[tuple[str, str], str] = {}
    for key, arrs in sets.items():
        for a in arrs:
            eqs = tuple(a.equations)
            if eqs not in by_eqs:
                by_eqs[eqs] = replace(a, id=f"U{len(by_eqs) + 1}")
            mapping[(key, a.id)] = by_eqs[eqs].id
    return tuple(by_eqs.values()), mapping


def _nominal_task(model_path: str, seed: int, duration: float,
                  sets: Mapping[str, tuple[Any, ...]]) -> dict[str, SetRun]:
    """Simulate the nominal scenario at (seed, duration); residuals of every set's ARRs.

    Evaluated once over :func:`union_set`; each set's ``summary`` holds the ``fired`` and
    ``alarms`` of its own residuals (a false alarm in the nominal run).
    """
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.sim import load_scenario, load_sim_config, simulate

    model = load_model(model_path)
    sim = simulate(load_sim_config(), load_scenario("nominal"), seed=seed, duration=duration,
                   truth=False)
    union, mapping = union_set(sets)
    run = _run_sets(model, sim, {"union": union}, None)["union"]
    col = {rid: i for i, rid in enumerate(run.ids)}
    out = {}
    for key, arrs in sets.items():
        idx = [col[mapping[(key, a.id)]] for a in arrs]
        back = {mapping[(key, a.id)]: a.id for a in arrs}
        alarms = [{"residual": back[x["residual"]], "time": x["time"]}
                  for x in run.summary["alarms"] if x["residual"] in back]
        fired = [back[x] for x in run.summary["fired"] if x in back]
        out[key] = SetRun(key=key, ids=tuple(a.id for a in arrs),
                          units=tuple(run.units[i] for i in idx), t=run.t, r=run.r[:, idx],
                          thresholds=run.thresholds[idx], states=run.states[-1:, idx],
                          summary={"fired": fired, "alarms": alarms,
                                   "first_alarm_time": alarms[0]["time"] if alarms else None,
                                   "duration": run.summary["duration"]})
    return out


def _case_task(model_path: str, name: str, seed: int, duration: float,
               sets: Mapping[str, tuple[Any, ...]], nominal: Mapping[str, SetRun],
               figure: str, title: str) -> tuple[dict[str, SetRun], float | None, list[str]]:
    """Simulate one case, replay every set, draw its figures; return runs, onset, figures.

    The paper set is always drawn (``figure``); when the paper set ends in an ambiguity group
    (gyro 1 vs gyro 3) the separating sets (every set but ``paper`` and ``selection``) are
    drawn too, as ``<figure stem>`` with ``paper`` replaced by the set key.
    """
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.report.residual_plots import plot_case
    from spacecraft_fdi.sim import load_scenario, load_sim_config, simulate

    model = load_model(model_path)
    sim = simulate(load_sim_config(), load_scenario(name), seed=seed, duration=duration,
                   truth=True)
    onset = _truth_onset(sim)
    runs = _run_sets(model, sim, sets, onset)
    for key, run in runs.items():
        nom = nominal[key]
        run.t_nom, run.r_nom, run.nominal_summary = nom.t, nom.r, nom.summary
    plot_case(runs["paper"], figure, onset=onset, title=title)
    drawn = [Path(figure).name]
    if any(len(g) > 1 for g in runs["paper"].summary["candidates"]):
        for key, run in runs.items():
            if key in ("paper", "selection"):
                continue
            path = Path(figure).with_name(Path(figure).name.replace("_paper.png",
                                                                     f"_{key}.png"))
            cands = fmt_groups(run.summary["candidates"])
            plot_case(run, path, onset=onset, title=f"{title} — {key} ARR set "
                      f"(candidates {cands})")
            drawn.append(path.name)
    for run in runs.values():  # the figures are drawn; keep the parent's memory small
        run.states = run.states[-1:]
    return runs, onset, drawn


def peak_to_threshold(run: SetRun, onset: float | None) -> dict[str, float | None]:
    """Per residual: max |r| after onset / its threshold (>= 1 is needed to fire)."""
    out: dict[str, float | None] = {}
    for i, rid in enumerate(run.ids):
        thr = float(run.thresholds[i])
        r = run.r[:, i]
        sel = np.isfinite(r) & (run.t >= onset if onset is not None else True)
        out[rid] = (round(float(np.abs(r[sel]).max() / thr), 3)
                    if sel.any() and math.isfinite(thr) and thr > 0 else None)
    return out


def fault_to_noise(run: SetRun, onset: float | None) -> dict[str, float | None]:
    """Per residual: max |r - r_nominal| after onset / std of the nominal r (see module doc)."""
    out: dict[str, float | None] = {}
    n = min(len(run.t), len(run.t_nom))
    if onset is None or n == 0:
        return {rid: None for rid in run.ids}
    after = run.t[:n] >= onset
    for i, rid in enumerate(run.ids):
        nom = run.r_nom[:n, i]
        good = np.isfinite(nom)
        sigma = float("nan")
        if good.sum() > 10:  # robust spread: the filters' warm-up transient is no noise
            x = nom[good]
            sigma = 1.4826 * float(np.median(np.abs(x - np.median(x))))
        r = run.r[:n, i]
        dev = np.abs(r - nom)[after & good & np.isfinite(r)]
        if dev.size == 0 or not math.isfinite(sigma) or sigma == 0:
            out[rid] = None
        else:
            out[rid] = round(float(dev.max() / sigma), 3)
    return out


SMALL_MSO = 7
"""Structural ARR set replayed: ILP selection among the MSOs of at most this many equations
(larger ones need second derivatives and a symbolic generation of minutes)."""


def arr_sets(model: Model) -> tuple[dict[str, tuple[Any, ...]], dict[str, str]]:
    """The ARR sets the cases are replayed with, and notes on the ones left out."""
    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.fdi.core import FdiConfig
    from spacecraft_fdi.fdi.pipeline import resolve_arrs
    from spacecraft_fdi.selection.select import select_arrs

    sets: dict[str, tuple[Any, ...]] = {"paper": tuple(resolve_arrs("paper", model=model))}
    notes: dict[str, str] = {}
    sel = FdiConfig.default(model=model.path).selection
    if sel.is_file():
        sets["selection"] = tuple(resolve_arrs(sel))
    else:
        notes["selection"] = f"{sel} not found (run spacecraft-fdi select)"
    for mode, key in (("complete", "complete-ilp"), ("structural", "structural-ilp")):
        try:
            res = analyze(model, mode=mode)
            arrs = list(res.arrs)
            if mode == "structural":
                arrs = [a for a in arrs if len(a.equations) <= SMALL_MSO]
            sets[key] = tuple(select_arrs(arrs, res.faults, solver="ilp").arrs)
        except Exception as exc:  # noqa: BLE001 - reported in the table notes
            notes[key] = f"{type(exc).__name__}: {exc}"
    return sets, notes


def _pool(n_tasks: int, workers: int | None) -> tuple[Any, int]:
    """``(process pool (fork), size)`` for the case tasks, or ``(None, 1)``: in this process.

    ``workers=None``: 2 processes (the machine's cores, at most 2) unless this process runs
    other threads (e.g. an rclpy executor in the demo), where forking is not safe; then serial.
    """
    import multiprocessing as mp
    import os
    import threading
    from concurrent.futures import ProcessPoolExecutor

    if workers is None:
        workers = 1 if threading.active_count() > 1 else min(2, os.cpu_count() or 1)
    workers = min(workers, n_tasks)
    if workers < 2 or "fork" not in mp.get_all_start_methods():
        return None, 1
    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork")), workers


def _has_threshold(thr: Any, arr: Any) -> bool:
    from spacecraft_fdi.errors import ConfigError

    try:
        thr.lookup(arr.equations, arr.id)
    except ConfigError:
        return False
    return True


def section_cases(doc: Document, model: Model, cases: Sequence[str], *,
                  duration: float | None, seed: int | None, figures: Path,
                  rel: str, workers: int | None = None) -> tuple[list[str], dict[str, Any]]:
    """Write the fault-case section; return (figure names, JSON part).

    ``workers``: processes for the case runs (``None``: see :func:`_pool`; 1 = in process).
    """
    import spacecraft_fdi.fdi.replay  # noqa: F401 - the summary definition `replay` uses
    from spacecraft_fdi.fdi.core import FdiConfig
    from spacecraft_fdi.sim import load_scenario

    doc.heading("Fault cases")
    if not cases:
        doc.note("no fault case requested (--cases none)")
        return [], {}
    t_all = time.perf_counter()
    from spacecraft_fdi import progress

    # progress (the command's, if any): the pipelines, the nominal runs, then each case as
    # it is waited for
    with progress.task("fault cases", len(cases) + 2) as step:
        step(0, "residual pipelines of the ARR sets")
        sets, notes = arr_sets(model)
        thr_path = FdiConfig.default(model=model.path).thresholds
        if thr_path is not None:  # a set without calibrated thresholds cannot fire: say so early
            from spacecraft_fdi.detection.thresholds import load_thresholds

            thr = load_thresholds(thr_path)
            for key in [k for k in sets if k != "paper"]:
                missing = [a.id for a in sets[key] if not _has_threshold(thr, a)]
                if missing:
                    notes[key] = (f"{thr_path} has no calibrated threshold for "
                                  f"{' '.join(missing)} (spacecraft-fdi calibrate --arrs ...)")
                    del sets[key]
        for key in list(sets):  # build once here: a set whose residuals fail is noted, not fatal
            try:
                _pipeline(str(model.path), key, sets[key])
            except Exception as exc:  # noqa: BLE001 - reported in the table notes
                notes[key] = f"{type(exc).__name__}: {exc}"
                del sets[key]
        if "paper" not in sets:
            raise ReportError(f"cannot build the paper ARR set's residuals: {notes.get('paper')}")
        _pipeline(str(model.path), "union", union_set(sets)[0])  # built before the workers fork
        thr_file = _PIPES[(str(model.path), "paper", tuple(a.id for a in sets["paper"]))] \
            .threshold_file
        if thr_file is None:
            doc.note("no thresholds file (config/thresholds.yaml): every threshold is infinite "
                     "and nothing can fire; run spacecraft-fdi calibrate", kind="unavailable")
        t_setup = time.perf_counter() - t_all
        scns = {name: load_scenario(name) for name in cases}
        eff = {name: (int(seed if seed is not None else s.seed),
                      float(duration if duration is not None else s.duration))
               for name, s in scns.items()}
        keys = sorted(set(eff.values()))
        path = str(model.path)
        t0 = time.perf_counter()
        pool, n_workers = _pool(max(len(keys), len(cases)), workers)
        try:
            nominal: dict[Any, Any] = {}
            if pool is None:
                for k in keys:
                    step(1, f"nominal run, seed {k[0]}, {k[1]:g} s")
                    nominal[k] = _nominal_task(path, k[0], k[1], sets)
            else:
                futs = {k: pool.submit(_nominal_task, path, k[0], k[1], sets) for k in keys}
                for k, f in futs.items():
                    step(1, f"nominal run, seed {k[0]}, {k[1]:g} s")
                    nominal[k] = f.result()
            t_nominal = time.perf_counter() - t0
            t0 = time.perf_counter()
            jobs: dict[str, Any] = {}
            results: dict[str, Any] = {}
            for i, name in enumerate(cases):
                desc = (getattr(scns[name], "description", "") or "").strip()
                title = f"{name}: " + (" ".join(desc.split(". ")[0].split()) if desc
                                       else "fault case")
                args = (path, name, eff[name][0], eff[name][1], sets, nominal[eff[name]],
                        str(figures / f"case_{Path(name).stem}_paper.png"), title)
                if pool is not None:
                    jobs[name] = pool.submit(_case_task, *args)
                else:
                    step(2 + i, name)
                    results[name] = _case_task(*args)
            for i, (name, job) in enumerate(jobs.items()):
                step(2 + i, name)
                results[name] = job.result()
        finally:
            if pool is not None:
                pool.shutdown()
    t_cases = time.perf_counter() - t0
    js: dict[str, Any] = {"sets": {k: [a.id for a in v] for k, v in sets.items()},
                          "notes": notes, "small_mso": SMALL_MSO, "cases": {}}
    figs = []
    for name, (runs, onset, _drawn) in results.items():
        scn = scns[name]
        expected = _expected_faults(scn)
        case_js: dict[str, Any] = {
            "scenario": name, "description": (getattr(scn, "description", "") or "").strip(),
            "seed": eff[name][0], "duration": eff[name][1], "fault_onset": onset,
            "faults": [{"target": f.target, "type": f.type, "start": f.start, "end": f.end,
                        "magnitude": f.magnitude} for f in scn.faults],
            "expected": expected, "sets": {}}
        for skey, run in runs.items():
            case_js["sets"][skey] = {
                **run.summary, "nominal": run.nominal_summary,
                "fault_to_noise": fault_to_noise(run, onset),
                "peak_to_threshold": peak_to_threshold(run, onset),
                "thresholds": [float(x) if math.isfinite(x) else None for x in run.thresholds],
                "units": dict(zip(run.ids, run.units)),
                "isolation": _isolation_verdict(run.summary["candidates"], expected)}
        drawn = results[name][2]
        figs.extend(drawn)
        case_js["figure"] = f"{rel}/{drawn[0]}"
        prefix = len(f"case_{Path(name).stem}_")
        case_js["extra_figures"] = {f[prefix:-4]: f"{rel}/{f}" for f in drawn[1:]}
        js["cases"][name] = case_js
    js["timings_s"] = {"setup_s": round(t_setup, 3), "nominal_runs_s": round(t_nominal, 3),
                       "cases_s": round(t_cases, 3),
                       "total_s": round(time.perf_counter() - t_all, 3)}
    js["nominal_runs"] = len(keys)
    js["workers"] = n_workers
    _write_case_tables(doc, js, sets, {n: r[0] for n, r in results.items()}, rel)
    return figs, js


def _expected_faults(scenario: Any) -> list[str]:
    """The model faults of the scenario's fault targets (the probe interface's components:
    the cases are the probe simulator's scenarios)."""
    comps = packaged_interface().component_table
    return sorted({comps[f.target][0] for f in scenario.faults if f.target in comps})


def _isolation_verdict(candidates: Sequence[Sequence[str]], expected: Sequence[str]) -> str:
    """Compare the final candidates with the injected fault(s)."""
    exp = set(expected)
    groups = [set(g) for g in candidates]
    if not groups:
        return "nothing isolated"
    if groups == [exp]:
        return "isolated"
    if len(groups) == 1 and exp <= groups[0]:
        return "ambiguity group " + fmt_set(sorted(groups[0]))
    if any(exp <= g for g in groups):
        return f"one of {len(groups)} candidate groups"
    return "wrong candidate"


def _explain_misses(js: Mapping[str, Any], sets: Mapping[str, Any]) -> list[str]:
    """For each case and set not isolating the injected fault: the quiet residuals that are
    sensitive to it (they exonerated it), with their fault-to-noise ratio and threshold."""
    out = []
    for name, c in js["cases"].items():
        exp = set(c["expected"])
        for skey, arrs in sets.items():
            s = c["sets"].get(skey)
            if s is None or s["isolation"] == "isolated" or not exp:
                continue
            fired = set(s["fired"])
            quiet = [a for a in arrs if exp & set(a.faults) and a.id not in fired]
            if not quiet:
                continue
            parts = []
            for a in quiet:
                fnr = s["fault_to_noise"].get(a.id)
                ptt = s["peak_to_threshold"].get(a.id)
                parts.append(f"{a.id} (faults {fmt_set(list(a.faults))}; FNR "
                             f"{'—' if fnr is None else f'{fnr:.1f}'}, peak "
                             f"{'—' if ptt is None else f'{ptt:.2f}'} × threshold)")
            out.append(f"{name}, {skey}: candidates {fmt_groups(s['candidates'])}; residuals "
                       f"sensitive to {fmt_set(sorted(exp))} that did not fire: "
                       + ", ".join(parts) + ". A quiet residual exonerates the faults it is "
                       "sensitive to, so a fault that moves it by less than its threshold "
                       "(small FNR, or a threshold set wide by the nominal spread) is ruled "
                       "out.")
    return out


def _fmt_time(x: float | None) -> str:
    return "—" if x is None else f"{x:.1f}"


def _write_case_tables(doc: Document, js: Mapping[str, Any], sets: Mapping[str, Any],
                       runs: Mapping[str, Mapping[str, SetRun]], rel: str) -> None:
    doc.paragraph(
        "Each case is simulated in process (closed loop with the onboard estimator and PID, "
        "sensor noise, the scenario's fault) together with the nominal scenario of the same "
        "seed and duration, then evaluated in batch mode by the same core `replay` uses. "
        "Detection delay = first alarm − fault onset. *FNR* (fault-to-noise ratio) = peak "
        "|r − r_nominal| after onset / robust nominal σ of r (1.4826·MAD).")
    rows = []
    for name, c in js["cases"].items():
        for skey in sets:
            s = c["sets"].get(skey)
            if s is None:
                continue
            rows.append([f"**{name}**" if skey == "paper" else "", skey,
                         fmt_set(c["expected"]), _fmt_time(c["fault_onset"]),
                         fmt_set(s["fired"]), _fmt_time(s.get("detection_delay")),
                         fmt_groups(s["candidates"]), s["isolation"],
                         "none" if not s["nominal"]["fired"] else
                         "false alarms: " + fmt_set(s["nominal"]["fired"])])
    doc.table(["case", "ARR set", "injected fault", "onset (s)", "fired", "delay (s)",
               "final candidates", "isolation", "nominal run (same seed)"], rows,
              caption="Detection and isolation per case and ARR set.",
              align=["l", "l", "l", "r", "l", "r", "l", "l", "l"])
    drows = []
    for name, c in js["cases"].items():
        s = c["sets"].get("paper")
        if s is None:
            continue
        diags = s.get("diagnoses") or []
        best = ",".join(diags[0]["faults"]) if diags else "-"
        mons = ", ".join(f"{a['signal']} {a['verdict']} at {a['time']:.1f} s"
                         for a in (s.get("monitor_alarms") or [])[:3]) or "-"
        tests = ", ".join(f"{r}: {'+'.join(v)}" for r, v in (s.get("evidence") or {}).items())
        est = "; ".join(f"{f}: {e['shape']} {e['value']:.3g} ± {e['sigma']:.2g}"
                        for f, e in (s.get("estimates") or {}).items()) or "-"
        inj = "; ".join(f"{f['target']} {f['type']} {f['magnitude']}"
                        for f in c["faults"] if f.get("magnitude") is not None) or "-"
        drows.append([name, best, tests or "-", mons, est, inj])
    if drows:
        doc.table(["case", "best diagnosis", "tests that fired", "channel monitors",
                   "fault estimate", "injected"], drows,
                  caption="Flight-grade diagnosis on the paper's ARRs: the ranked best diagnosis "
                  "(residuals and channel monitors), which tests fired each residual "
                  "(threshold, CUSUM, long-horizon window), the monitor alarms, and the fault "
                  "size/shape estimate from the residuals' fault response (docs/detection.md).")
    bad = [f"{skey}: {why if len(why) < 240 else why[:237] + '…'}"
           for skey, why in js["notes"].items()]
    if bad:
        doc.note("ARR sets not replayed: " + "; ".join(bad), kind="unavailable")
    doc.paragraph("ARR sets: " + "; ".join(
        f"**{k}** = {fmt_set(v)}" for k, v in js["sets"].items()) + ".")
    # Fault-to-noise ratios, paper set.
    ids = next(iter(runs.values()))["paper"].ids if runs else ()
    frows = []
    for name, c in js["cases"].items():
        fnr = c["sets"]["paper"]["fault_to_noise"]
        frows.append([name] + [("—" if fnr.get(i) is None else f"{fnr[i]:.1f}") for i in ids])
    if frows:
        doc.table(["case", *ids], frows,
                  caption="Fault-to-noise ratio of each paper residual per case.",
                  align=["l"] + ["r"] * len(ids))
    sep = [k for k in ("complete-ilp", "structural-ilp") if k in sets]
    for skey in sep:
        sids = next(iter(runs.values()))[skey].ids if runs else ()
        srows = []
        for name, c in js["cases"].items():
            s = c["sets"][skey]
            fnr = s["fault_to_noise"]
            srows.append([name, fmt_groups(s["candidates"]), s["isolation"]] +
                         [("—" if fnr.get(i) is None else f"{fnr[i]:.1f}") for i in sids])
        doc.table(["case", "candidates", "isolation", *sids], srows,
                  caption=f"Gyro 1 vs gyro 3 and the rest with the **{skey}** set: candidates "
                          "and fault-to-noise ratio per residual.",
                  align=["l", "l", "l"] + ["r"] * len(sids))
    why = _explain_misses(js, sets)
    if why:
        doc.paragraph("**Why an isolation misses** (computed from the signature and the "
                      "fault-to-noise ratios):")
        doc.bullets(why)
    for name, c in js["cases"].items():
        doc.heading(f"{name}", 3)
        if c["description"]:
            doc.paragraph(c["description"])
        s = c["sets"]["paper"]
        doc.figure(c["figure"], f"{name}, paper ARRs: faulty run solid, nominal run (same seed) "
                   "dashed, ±threshold band shaded, fault onset dotted; fired residuals in red "
                   f"(fired: {fmt_set(s['fired'])}; candidates {fmt_groups(s['candidates'])}).")
        for key, fig in c.get("extra_figures", {}).items():
            sk = c["sets"][key]
            doc.figure(fig, f"{name}, **{key}** ARR set (separates gyro 1 from gyro 3 "
                       f"structurally): fired {fmt_set(sk['fired'])}; candidates "
                       f"{fmt_groups(sk['candidates'])} ({sk['isolation']}).")
