# SPDX-License-Identifier: Apache-2.0
"""One campaign run: simulate in memory, replay under every configuration, judge, make records.

A task is one :class:`~spacecraft_fdi.campaign.spec.RunSpec`: the simulator runs once
(``simulate(..., truth=False)``, arrays in memory, no bag on disk) and every FDI configuration
replays the same samples with the batch engine (``run_batch`` + ``summarize``: the same numbers
as the streaming ``FdiCore`` and ``replay``, ``test/fdi/test_fdi_core.py``). Each configuration
gives one record (a flat JSON-able dict, fields in ``docs/campaigns.md``).

Design notes:

* **Per-process caches.** The pipelines (sympy generation, lambdify, filter design; ~1 s each),
  their structural ambiguity groups and the simulator configuration are built once per worker
  process and reused by every task it runs (:func:`pipeline_for`).
* **Shared replays.** Configurations whose ARR sets (ids, equations) and thresholds are equal
  replay once per run (:func:`replay_key`); each still gets its own record.
* **Determinism.** A record depends only on the run spec and the configuration; ``wall_time_s``
  is the one field that does not (:data:`NONDETERMINISTIC`).
* **Failures.** Any exception in a run becomes a record with ``error`` set (type and message),
  ``failure: run`` and the judgement fields empty, one per configuration; nothing is dropped.
  (A run lost to the infrastructure never reaches here: the engine records it with
  ``failure: infrastructure``.)
* **Two simulators.** A configuration with a ``model`` (a model campaign, issue 22 item 7)
  simulates through the model-driven simulator: the base scenario (``sim_config`` of such a
  campaign) with the run's seed, duration and faults, the model compiled once per process and
  level, the samples grouped by the configuration's interface (:func:`simulate_run`). Records
  name components and faults through that interface (:func:`interface_for`).
* **Forward compatibility.** The summary keys that the flight-grade diagnosis adds
  (``diagnoses``, ``estimates``, ``episodes``) are read with defaults: without ``diagnoses``
  the isolation is judged on the final single-fault ``candidates``.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from spacecraft_fdi.campaign.spec import ARR_MODES, FdiSetup, RunSpec
from spacecraft_fdi.interface import packaged_interface

NONDETERMINISTIC: tuple[str, ...] = ("wall_time_s", "attempts")
"""Record fields excluded from the equality of two campaigns."""

FALSE_ALARM_GAP_S = 10.0
"""Alarms closer than this (s) count as one false-alarm event when the summary has no
``episodes`` (a disturbance firing four residuals is one event, not four)."""

_Key = tuple[str, str, "str | None", "str | None", "str | None"]
_PIPELINES: dict[_Key, Any] = {}
_GROUPS: dict[_Key, dict[str, frozenset[str]]] = {}
_SIM: dict[str | None, Any] = {}
_INTERFACES: dict[tuple[str | None, str | None], Any] = {}
_MODEL_SIM: dict[tuple[str, str], tuple[dict[str, Any], Any]] = {}


def _key(setup: FdiSetup) -> _Key:
    return (setup.name, setup.arrs, setup.thresholds, setup.model, setup.interface)


def interface_for(setup: FdiSetup | None) -> Any:
    """The :class:`~spacecraft_fdi.contract.Interface` a configuration's records name
    components by: the packaged probe's, or its model's (loaded once per process)."""
    model = None if setup is None else setup.model
    if model is None:
        return packaged_interface()
    key = (model, setup.interface if setup is not None else None)
    if key not in _INTERFACES:
        from spacecraft_fdi.interface import interface_path_for, load_interface
        from spacecraft_fdi.model import load_model

        path = key[1] if key[1] is not None else interface_path_for(model)
        _INTERFACES[key] = load_interface(path, model=load_model(model))
    return _INTERFACES[key]


def pipeline_for(setup: FdiSetup) -> Any:
    """The configuration's :class:`~spacecraft_fdi.fdi.pipeline.Pipeline` (built once per
    process)."""
    key = _key(setup)
    if key not in _PIPELINES:
        from spacecraft_fdi.analysis.signature import ambiguity_groups, pairwise_non_isolable
        from spacecraft_fdi.fdi.core import FdiConfig
        from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs

        if setup.model is None:
            over: dict[str, Any] = {"arrs": resolve_arrs(setup.arrs if setup.arrs in ARR_MODES
                                                         else Path(setup.arrs))}
            if setup.thresholds is not None:
                over["thresholds"] = Path(setup.thresholds)
            pipe = build_pipeline(FdiConfig.default(**over))
        else:
            from spacecraft_fdi.model import load_model

            model = Path(setup.model)
            arrs = resolve_arrs(setup.arrs, model=load_model(model)) \
                if setup.arrs in ARR_MODES else resolve_arrs(Path(setup.arrs))
            over = {"arrs": arrs, "thresholds": None if setup.thresholds is None
                    else Path(setup.thresholds)}
            if setup.interface is not None:
                over["interface"] = Path(setup.interface)
            pipe = build_pipeline(FdiConfig.for_model(model, **over))
        faults = pipe.model.faults
        groups = ambiguity_groups(pairwise_non_isolable(pipe.arrs, faults), faults)
        _GROUPS[key] = {f: frozenset(g) for g in groups for f in g}
        _PIPELINES[key] = pipe
    return _PIPELINES[key]


def ambiguity_of(setup: FdiSetup) -> dict[str, frozenset[str]]:
    """Fault -> its structural ambiguity group under the configuration's ARRs (absent: alone)."""
    pipeline_for(setup)
    return _GROUPS[_key(setup)]


def sim_config_for(path: str | None) -> Any:
    """The simulator configuration (packaged when ``None``), loaded once per process."""
    if path not in _SIM:
        from spacecraft_fdi.sim import load_sim_config

        _SIM[path] = load_sim_config(path)
    return _SIM[path]


def simulate_run(run: RunSpec, sim_config: str | None, setup: FdiSetup | None = None
                 ) -> tuple[dict[str, Any], float]:
    """Simulate a run in memory: ``(streams for run_batch, start stamp s)``; through the
    model-driven simulator when ``setup`` has a ``model`` (``sim_config`` is then the base
    model scenario), else the probe's."""
    if setup is not None and setup.model is not None:
        return _simulate_model_run(run, str(sim_config), setup)
    from spacecraft_fdi.sim.scenario import scenario_from_dict
    from spacecraft_fdi.sim.simulator import simulate

    scenario = scenario_from_dict(run.scenario_doc(), source=run.run_id, name=run.run_id)
    res = simulate(sim_config_for(sim_config), scenario, truth=False)
    streams = {s: (d.stamps_ns, d.values) for s, d in res.streams.items()}
    start = min((d.stamps_ns[0] for d in res.streams.values() if len(d)), default=0) / 1e9
    return streams, float(start)


def _simulate_model_run(run: RunSpec, scenario: str, setup: FdiSetup
                        ) -> tuple[dict[str, Any], float]:
    from spacecraft_fdi.campaign.spec import model_scenario_doc
    from spacecraft_fdi.modelsim import (
        check_scenario,
        compile_model,
        model_scenario_from_dict,
        simulate,
        stream_samples,
    )

    assert setup.model is not None
    iface = interface_for(setup)
    if (setup.model, scenario) not in _MODEL_SIM:
        from spacecraft_fdi.errors import ScenarioError
        from spacecraft_fdi.model import load_model
        from spacecraft_fdi.model.loader import read_yaml, strip_lines

        base = strip_lines(read_yaml(Path(scenario), error=ScenarioError))
        base = {k: v for k, v in base.items() if k not in ("faults", "description")}
        level = model_scenario_from_dict(base, source=Path(scenario)).level
        system = compile_model(load_model(setup.model).restrict(level))
        _MODEL_SIM[(setup.model, scenario)] = (base, system)
    base, system = _MODEL_SIM[(setup.model, scenario)]
    sc = model_scenario_from_dict(model_scenario_doc(base, run, iface),
                                  source=f"{scenario} ({run.run_id})")
    check_scenario(sc, system)
    result = simulate(system, sc)
    streams = dict(stream_samples(result, iface))
    start = min((int(st[0]) for st, _v in streams.values() if len(st)), default=0) / 1e9
    return streams, float(start)


def replay_key(setup: FdiSetup) -> Any:
    """What a replay depends on besides the samples: the ARRs (ids and equation sets) and the
    thresholds. Configurations with equal keys share one replay per run (the packaged
    selection is the paper's eight ARRs: replaying it again would give the same summary)."""
    pipe = pipeline_for(setup)
    return (tuple((a.id, tuple(a.equations)) for a in pipe.arrs), setup.thresholds,
            setup.model, setup.interface)


def replay_run(setup: FdiSetup, streams: Mapping[str, Any], *, start_s: float,
               onset_s: float | None) -> dict[str, Any]:
    """The replay summary (``replay --json`` keys) of one configuration over simulated streams."""
    from spacecraft_fdi.fdi.batch import run_batch
    from spacecraft_fdi.fdi.replay import summarize

    pipe = pipeline_for(setup)
    outs = run_batch(pipe, streams)
    end = outs[-1].stamp_s if outs else start_s
    return summarize(outs, residual_ids=pipe.residual_ids, start_s=start_s, end_s=end,
                     fault_onset_s=None if onset_s is None else start_s + onset_s)


def replay_shared(setups: Sequence[FdiSetup], streams: Mapping[str, Any], *, start_s: float,
                  onset_s: float | None) -> list[dict[str, Any]]:
    """The replay summaries of several configurations over the same simulated streams, in one
    pass over the samples (:func:`~spacecraft_fdi.fdi.batch.run_batch_shared`: the stamp
    guard, glitch gate, tick alignment and monitors once; then each configuration's filters
    and detector). ``[replay_run(s, ...) for s in setups]``, equal summary for summary
    (``test/campaign/test_campaign_throughput.py``)."""
    from spacecraft_fdi.fdi.batch import run_batch_shared
    from spacecraft_fdi.fdi.replay import SummaryBuilder

    pipes = [pipeline_for(s) for s in setups]
    builders = [SummaryBuilder() for _ in setups]
    run_batch_shared(pipes, streams, [b.add_at for b in builders])
    onset = None if onset_s is None else start_s + onset_s
    return [b.result(residual_ids=p.residual_ids, start_s=start_s,
                     end_s=b.last_stamp_s if b.ticks else start_s, fault_onset_s=onset)
            for b, p in zip(builders, pipes, strict=True)]


def _base(run: RunSpec, setup: FdiSetup) -> dict[str, Any]:
    f = run.faults
    iface = interface_for(setup)
    return {
        "index": run.index,
        "run_id": run.run_id,
        "configuration": setup.name,
        "kind": run.kind,
        "entry": run.entry,
        "components": [x.target for x in f],
        "faults": [iface.component(x.target).fault for x in f],
        "types": [x.type for x in f],
        "size": run.size,
        "magnitudes": [x.size for x in f],
        "onsets_s": [x.start_s for x in f],
        "seed": run.seed,
        "duration_s": run.duration_s,
    }


def _best_diagnosis(summary: Mapping[str, Any]) -> tuple[list[list[str]], list[str], str]:
    """``(diagnoses as sorted fault lists, best one, source)``; source ``diagnoses`` or
    ``candidates`` (single-fault groups merged: the faults the isolation still names)."""
    diags = []
    for d in summary.get("diagnoses", []) or []:
        faults = d.get("faults", []) if isinstance(d, Mapping) else d
        diags.append(sorted(str(x) for x in faults))
    if diags:
        return diags, diags[0], "diagnoses"
    cands = [sorted(g) for g in summary.get("candidates", []) or []]
    named = sorted({x for g in cands for x in g})
    return cands, named, "candidates"


def _alarm_events(summary: Mapping[str, Any]) -> list[tuple[float, str]]:
    """Every alarm of the run as ``(time s from start, what)``: residual transitions into
    FAULT (``ARR7``) and signal-monitor alarms (``monitor:g1:FROZEN``, issue 11), by time."""
    events = [(float(a["time"]), str(a["residual"])) for a in summary.get("alarms", []) or []]
    for m in summary.get("monitor_alarms", []) or []:
        if isinstance(m, Mapping) and isinstance(m.get("time"), (int, float)):
            events.append((float(m["time"]), f"monitor:{m.get('signal')}:{m.get('verdict')}"))
    return sorted(events)


def _false_alarm_events(summary: Mapping[str, Any], before_s: float | None) -> int:
    """Alarm events before ``before_s`` (s from start; ``None``: the whole run)."""
    limit = float("inf") if before_s is None else before_s
    episodes = summary.get("episodes")
    if isinstance(episodes, list) and episodes and all(isinstance(e, Mapping) for e in episodes):
        starts = [e.get("start", e.get("start_time")) for e in episodes]
        if all(isinstance(s, (int, float)) for s in starts):
            return sum(1 for s in starts if s < limit)
    times = sorted(t for t, _what in _alarm_events(summary) if t < limit)
    events, last = 0, None
    for t in times:
        if last is None or t - last > FALSE_ALARM_GAP_S:
            events += 1
        last = t
    return events


def judge(run: RunSpec, setup: FdiSetup, summary: Mapping[str, Any]) -> dict[str, Any]:
    """The record's judgement fields from a replay summary (definitions in docs/campaigns.md).

    * ``detected``: a residual reached FAULT, or a signal monitor alarmed, at or after the
      first onset;
    * ``detection_delay_s``: first such alarm - onset; ``first_residual``: its residual (or
      ``monitor:<signal>:<verdict>``);
    * ``false_alarms``: alarm events before the onset (whole run for nominal);
    * ``correct_isolation``: every true fault, or a fault of its structural ambiguity group,
      is in the best diagnosis; ``exact_isolation``: and the best diagnosis names nothing
      outside those groups; ``pair_in_diagnoses`` (pairs): the true pair, up to ambiguity,
      is one of the diagnoses.
    """
    onset = run.onset_s
    after = [a for a in _alarm_events(summary) if onset is not None and a[0] >= onset - 1e-9]
    diags, best, source = _best_diagnosis(summary)
    out: dict[str, Any] = {
        "detected": None, "detection_delay_s": None, "first_residual": None,
        "fired": list(summary.get("fired", [])),
        "candidates": [list(g) for g in summary.get("candidates", [])],
        "diagnoses": diags if source == "diagnoses" else [],
        "best_diagnosis": best,
        "isolation_source": source,
        "estimates": dict(summary.get("estimates", {}) or {}),
        "unexplained": bool(summary.get("unexplained", False)),
        "false_alarms": _false_alarm_events(summary, onset),
        "message_time_s": float(summary.get("duration", 0.0)),
        "correct_isolation": None, "exact_isolation": None, "pair_in_diagnoses": None,
    }
    if onset is None:
        return out
    out["detected"] = bool(after)
    if after:
        out["detection_delay_s"] = round(after[0][0] - onset, 6)
        out["first_residual"] = after[0][1]
    groups = ambiguity_of(setup)
    true = [interface_for(setup).component(f.target).fault for f in run.faults]
    # a unit's sensor hypothesis (``f_w1.sensor``, its measurement) names that unit too
    closure = [groups.get(t, frozenset((t,))) | {t + ".sensor"} for t in true]
    allowed = frozenset().union(*closure)
    hits = bool(after) and all(bool(c & set(best)) for c in closure)
    out["correct_isolation"] = hits
    out["exact_isolation"] = hits and set(best) <= allowed
    if run.kind == "pair":
        out["pair_in_diagnoses"] = bool(after) and any(
            all(bool(c & set(d)) for c in closure) and set(d) <= allowed for d in diags)
    return out


def diagnosed_label(best: Sequence[str], interface: Any = None) -> str:
    """Confusion-matrix column of a best diagnosis: a component, ``a+b``, or ``none``
    (components of ``interface``, default the packaged probe's)."""
    if not best:
        return "none"
    units = (interface if interface is not None else packaged_interface()).fault_component
    return "+".join(sorted(units.get(f.split(".", 1)[0], f) for f in best))


def execute_run(run: RunSpec, configurations: Sequence[FdiSetup], sim_config: str | None
                ) -> list[dict[str, Any]]:
    """Simulate once, replay under every configuration; one record per configuration.

    Never raises for a failing run: the error is recorded (module docstring).
    """
    t0 = time.perf_counter()
    records: list[dict[str, Any]] = []
    try:
        streams, start = simulate_run(run, sim_config, configurations[0])
    except Exception as exc:  # noqa: BLE001 - recorded, never dropped
        err = _error(exc)
        wall = time.perf_counter() - t0
        return [_failed(run, s, err, wall / len(configurations)) for s in configurations]
    t_sim = (time.perf_counter() - t0) / len(configurations)
    # one replay per distinct key (ARRs, thresholds), all in one pass over the samples; a
    # configuration whose pipeline does not build gets its error record, the others go on
    keys: dict[int, Any] = {}
    errors: dict[int, str] = {}
    lead: dict[Any, int] = {}
    for i, setup in enumerate(configurations):
        try:
            keys[i] = replay_key(setup)
        except Exception as exc:  # noqa: BLE001 - recorded, never dropped
            errors[i] = _error(exc)
            continue
        lead.setdefault(keys[i], i)
    t1 = time.perf_counter()
    summaries: dict[Any, dict[str, Any]] = {}
    try:
        got = replay_shared([configurations[i] for i in lead.values()], streams,
                            start_s=start, onset_s=run.onset_s)
        summaries = dict(zip(lead, got, strict=True))
    except Exception:  # noqa: BLE001 - one configuration's error: replay each on its own
        for key, i in lead.items():
            try:
                summaries[key] = replay_run(configurations[i], streams, start_s=start,
                                            onset_s=run.onset_s)
            except Exception as exc:  # noqa: BLE001 - recorded, never dropped
                err = _error(exc)
                errors.update({j: err for j, k in keys.items() if k == key})
    t_replay = (time.perf_counter() - t1) / max(len(lead), 1)
    for i, setup in enumerate(configurations):
        t2 = time.perf_counter()
        if i in errors:
            rec = _failed(run, setup, errors[i], 0.0)
        else:
            try:
                rec = {**_base(run, setup), **judge(run, setup, summaries[keys[i]]),
                       "error": None, "failure": None}
            except Exception as exc:  # noqa: BLE001
                rec = _failed(run, setup, _error(exc), 0.0)
        share = t_replay if lead.get(keys.get(i)) == i else 0.0
        rec["wall_time_s"] = round(t_sim + share + time.perf_counter() - t2, 4)
        records.append(jsonable(rec))
    return records


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars as Python ones and non-finite floats as ``None`` (records
    are strict JSON: a NaN estimate must not stop the campaign when its line is written)."""
    import math

    import numpy as np

    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)


def _error(exc: BaseException) -> str:
    frame = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    where = f" (at {Path(frame[0].filename).name}:{frame[0].lineno})" if frame else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _failed(run: RunSpec, setup: FdiSetup, error: str, wall: float, *, failure: str = "run"
            ) -> dict[str, Any]:
    """A record without judgement: ``failure`` ``run`` (the run raised) or ``infrastructure``."""
    blank = {k: None for k in ("detected", "detection_delay_s", "first_residual",
                               "correct_isolation", "exact_isolation", "pair_in_diagnoses")}
    rec = {**_base(run, setup), **blank, "fired": [], "candidates": [], "diagnoses": [],
           "best_diagnosis": [], "isolation_source": None, "estimates": {},
           "unexplained": False, "false_alarms": None, "message_time_s": None, "error": error,
           "failure": failure, "wall_time_s": round(wall, 4)}
    return rec


def comparable(records: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Records sorted by (index, configuration) without the nondeterministic fields."""
    rows = [{k: v for k, v in r.items() if k not in NONDETERMINISTIC} for r in records]
    return sorted(rows, key=lambda r: (r["index"], r["configuration"]))
