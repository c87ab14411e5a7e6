# SPDX-License-Identifier: Apache-2.0
"""Report section "Fault cases" for a model other than the packaged probe.

The probe's section (``cases_section.py``) runs its dedicated closed-loop simulator and three
ARR sets; a user's model has neither, so this section runs what ``spacecraft-fdi simulate
--model M --scenario S`` and ``spacecraft-fdi replay BAG --model M`` run, in process and
without the bag: the model-driven simulator (:mod:`spacecraft_fdi.modelsim`) on each scenario
of ``X/scenarios/NAME/`` beside ``X/models/NAME.yaml``, its samples grouped by the model's
interface exactly as the bag writer lays them out (per sample instant, streams in interface
order; a header-less stream's log time is its sample stamp), then
:func:`~spacecraft_fdi.fdi.replay.replay_samples` with ``FdiConfig.for_model(M)`` (the
selection and thresholds beside the model). Same samples, same summary as the two commands.

Each fault case gives its onset, first alarm, detection delay, fired residuals, final
candidates and best diagnosis, and a verdict against the injected fault; the nominal scenario
runs once per seed (``seeds``: its own and the next ones) and must raise nothing.

Example (skipped in the doctest run: it simulates and replays the example's cases):
    >>> from spacecraft_fdi.report import build_report
    >>> build_report("config/models/skewed_gyros.yaml", out_dir="/tmp/r")  # doctest: +SKIP
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from spacecraft_fdi.errors import ScenarioError
from spacecraft_fdi.model import Model
from spacecraft_fdi.report.document import Document

NOMINAL = "nominal"
"""Stem of the nominal scenario in a model's scenario folder."""

NOMINAL_SEEDS = 3
"""Nominal runs: the scenario's seed and the next ``NOMINAL_SEEDS - 1``."""


def scenario_dir(model_path: str | Path) -> Path:
    """``X/scenarios/NAME/`` beside ``X/models/NAME.yaml``."""
    model_path = Path(model_path)
    root = model_path.parent.parent if model_path.parent.name == "models" else model_path.parent
    return root / "scenarios" / model_path.stem


def resolve_model_cases(model_path: str | Path, cases: Sequence[str] | None) -> tuple[str, ...]:
    """The fault cases of a model: ``None`` = every scenario file of :func:`scenario_dir`
    except the nominal one (sorted); else each name or file given, checked up front.

    Raises:
        ScenarioError: a case that is neither a file nor a scenario beside the model, or not a
            valid model scenario file.
    """
    from spacecraft_fdi.modelsim.scenario import load_model_scenario, scenario_path_for

    if cases is None:
        d = scenario_dir(model_path)
        return tuple(sorted(p.stem for p in d.glob("*.yaml") if p.stem != NOMINAL))
    for c in cases:
        load_model_scenario(scenario_path_for(model_path, c))
    return tuple(cases)


def run_model_case(model: Model, scenario: str | Path, *, seed: int | None = None,
                   duration: float | None = None) -> dict[str, Any]:
    """Simulate one scenario of ``model`` and replay it (module docstring); the replay summary
    plus ``scenario`` (its name), ``seed`` and ``injected`` (``[{fault, type, start,
    magnitude}]``)."""
    from spacecraft_fdi.contract import FdiConfig
    from spacecraft_fdi.fdi.pipeline import load_pipeline_interface
    from spacecraft_fdi.fdi.replay import BagSamples, replay_samples
    from spacecraft_fdi.modelsim import compile_model, simulate, stream_samples
    from spacecraft_fdi.modelsim.scenario import load_model_scenario, scenario_path_for

    sc = load_model_scenario(scenario_path_for(model.path, scenario))
    config = FdiConfig.for_model(Path(model.path))
    iface = load_pipeline_interface(config, model)
    result = simulate(compile_model(model.restrict(sc.level)), sc, seed=seed, duration=duration)
    streams = stream_samples(result, iface)
    samples: list[tuple[str, float, tuple[float, ...]]] = []
    counts = {name: 0 for name in streams}
    order = {name: i for i, name in enumerate(streams)}
    for name, (st, values) in streams.items():     # each stream at its own rate
        for k in range(len(st)):
            samples.append((name, int(st[k]) * 1e-9, tuple(float(v) for v in values[k])))
            counts[name] += 1
    samples.sort(key=lambda s: (s[1], order[s[0]]))   # by time, streams in interface order
    onset = min((f.start for f in sc.faults), default=None)
    data = BagSamples(samples=samples, fault_onset_s=onset, counts=counts,
                      table=iface.streams_table)
    summary = dict(replay_samples(data, config=config, keep_outputs=False).summary)
    summary.update(scenario=sc.name, seed=result.seed, injected=[
        {"fault": f.target, "type": f.type, "start": f.start, "magnitude": f.magnitude}
        for f in sc.faults])
    return summary


def _selection_table(doc: Document, config: Any) -> dict[str, Any]:
    """The online selection (the file beside the model) with each residual's threshold."""
    from spacecraft_fdi.detection.thresholds import load_thresholds
    from spacecraft_fdi.selection import load_selection

    sel = load_selection(config.selection)
    thr = {frozenset(e.equations): e for e in load_thresholds(config.thresholds).entries}
    doc.paragraph(
        f"Online selection `{config.selection}` ({sel.mode} mode"
        f"{'' if sel.causality is None else f', {sel.causality} causality'}, "
        f"criterion {sel.criterion}, {len(sel.arrs)} residuals; what `fdi_node -p model:=` "
        f"and `replay --model` evaluate) and the thresholds calibrated for it:")
    rows = []
    for a in sel.arrs:
        e = thr.get(frozenset(a.equations))
        rows.append([a.id, " ".join(a.equations), " ".join(a.faults),
                     "—" if e is None else f"{e.threshold:.3g}",
                     "—" if e is None else f"{e.nominal_sigma:.3g}"])
    doc.table(["residual", "equations", "faults", "threshold", "nominal σ"], rows)
    return {"file": str(config.selection), "arrs": [a.id for a in sel.arrs],
            "thresholds": str(config.thresholds)}


def _verdict(summary: dict[str, Any]) -> str:
    expected = sorted({f["fault"] for f in summary["injected"]})
    if not expected:
        return "no alarm" if summary["first_alarm_time"] is None else "FALSE ALARM"
    if summary["first_alarm_time"] is None:
        return "missed"
    cands = [list(g) for g in summary["candidates"]]
    if cands == [expected] or cands == [[f] for f in expected]:
        return "isolated"
    if any(set(expected) <= set(g) for g in cands):
        return "in a group"
    best = summary["diagnoses"][0]["faults"] if summary["diagnoses"] else []
    return "best diagnosis" if sorted(best) == expected else "wrong or unexplained"


def _fmt(x: float | None) -> str:
    return "—" if x is None else f"{x:.1f}"


def section_model_cases(doc: Document, model: Model, cases: Sequence[str], *,
                        duration: float | None, seed: int | None) -> dict[str, Any]:
    """Write the fault-case section of a model other than the probe; return its JSON part."""
    from spacecraft_fdi.contract import FdiConfig

    doc.heading("Fault cases")
    config = FdiConfig.for_model(Path(model.path))
    if config.thresholds is None:
        raise ScenarioError(f"{model.path}: no thresholds file beside the model "
                            f"(thresholds/{Path(model.path).name}): calibrate first "
                            f"(spacecraft-fdi calibrate --model {model.path} --simulate "
                            f"{NOMINAL} --out FILE)")
    t0 = time.perf_counter()
    selection = _selection_table(doc, config)
    doc.paragraph(
        f"Model-driven simulator on the scenarios of `{scenario_dir(model.path)}`, each "
        f"replayed through the same core as `fdi_node` with the selection "
        f"`{config.selection}` and the thresholds `{config.thresholds}` (what `spacecraft-fdi "
        f"simulate --model {model.path} --scenario S` then `spacecraft-fdi replay BAG --model "
        f"{model.path}` print). *isolated*: the final candidates are exactly the injected "
        "fault.")
    rows = []
    runs: dict[str, Any] = {}
    from spacecraft_fdi import progress

    with progress.task("fault cases", len(cases)) as step:   # the command's, if any
        for i, case in enumerate(cases):
            step(i, str(case))
            s = run_model_case(model, case, seed=seed, duration=duration)
            runs[s["scenario"]] = s
            inj = "; ".join(f"{f['fault']} {f['type']} {f['magnitude']:g} @ {f['start']:g} s"
                            for f in s["injected"])
            best = s["diagnoses"][0]["faults"] if s["diagnoses"] else []
            rows.append([s["scenario"], inj, _fmt(s["first_alarm_time"]),
                         _fmt(s.get("detection_delay")), " ".join(s["fired"]) or "—",
                         " | ".join(",".join(g) for g in s["candidates"]) or "—",
                         ",".join(best) or "—", _verdict(s)])
    if rows:
        doc.table(["case", "injected", "first alarm (s)", "delay (s)", "fired", "candidates",
                   "best diagnosis", "verdict"], rows)
    nominal: list[dict[str, Any]] = []
    nominal_file = scenario_dir(model.path) / f"{NOMINAL}.yaml"
    if nominal_file.is_file():
        from spacecraft_fdi.modelsim.scenario import load_model_scenario

        base = load_model_scenario(nominal_file).seed if seed is None else seed
        for k in range(NOMINAL_SEEDS):
            s = run_model_case(model, nominal_file, seed=base + k, duration=duration)
            nominal.append({"seed": s["seed"], "duration": s["duration"],
                            "first_alarm_time": s["first_alarm_time"], "fired": s["fired"],
                            "monitor_alarms": s["monitor_alarms"]})
        alarms = [n for n in nominal if n["first_alarm_time"] is not None]
        doc.paragraph(
            f"Nominal (`{nominal_file.name}`), seeds "
            f"{', '.join(str(n['seed']) for n in nominal)}, "
            f"{sum(n['duration'] for n in nominal):.0f} s in all: "
            + ("no residual or monitor alarm." if not alarms else
               f"**{len(alarms)} run(s) with an alarm** ("
               + "; ".join(f"seed {n['seed']}: {' '.join(n['fired'])} at "
                           f"{n['first_alarm_time']:.1f} s" for n in alarms) + ")."))
    wall = time.perf_counter() - t0
    doc.paragraph(f"{len(runs) + len(nominal)} runs simulated and replayed in {wall:.1f} s.")
    return {"cases": runs, "nominal": nominal, "selection": selection,
            "thresholds": str(config.thresholds),
            "verdicts": {k: _verdict(v) for k, v in runs.items()}, "time_s": round(wall, 3)}


__all__ = ["NOMINAL", "NOMINAL_SEEDS", "resolve_model_cases", "run_model_case",
           "scenario_dir", "section_model_cases"]
