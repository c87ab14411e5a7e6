# SPDX-License-Identifier: Apache-2.0
"""Calibrate thresholds: residuals over nominal recordings -> :class:`Thresholds`.

A recording is a bag path, or ``("sim", scenario, seed, duration)`` simulated in-process (same
samples as ``spacecraft-fdi simulate`` writes): with :mod:`spacecraft_fdi.sim` for the packaged
probe, with the model-driven simulator :mod:`spacecraft_fdi.modelsim` for any other model (its
scenario a model scenario file, or a name looked up in ``X/scenarios/NAME/`` beside
``X/models/NAME.yaml``; its streams those of the configuration's interface). The residuals
are evaluated with the batch engine (same numbers as the streaming core) with infinite
thresholds; INVALID (warm-up, non-finite input) and STALE ticks are dropped.

Example (skipped in the doctest run: it simulates and evaluates 300 s of flight):
    >>> thr = calibrate_recordings(cfg, [("sim", "nominal", 101, 300.0)])  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from spacecraft_fdi import progress
from spacecraft_fdi.contract import FdiConfig, ResidualState
from spacecraft_fdi.detection.monitors import calibrate_channels, settings_to_dict
from spacecraft_fdi.detection.sequential import SequentialSettings, calibrate_sequential
from spacecraft_fdi.detection.thresholds import Thresholds, calibrate_thresholds
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.fdi.batch import run_batch
from spacecraft_fdi.fdi.pipeline import Pipeline, build_pipeline


def simulate_streams(scenario: str, *, seed: int | None = None, duration: float | None = None,
                     config: FdiConfig | None = None
                     ) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], float | None]:
    """Simulate a scenario in-process; return ``(streams, fault onset s or None)``.

    ``config`` naming a model other than the packaged probe: :func:`simulate_model_streams`;
    else the probe's closed-loop simulator.
    """
    if config is not None and not is_packaged_probe(config.model):
        return simulate_model_streams(config, scenario, seed=seed, duration=duration)
    from spacecraft_fdi.sim import load_scenario, load_sim_config
    from spacecraft_fdi.sim.simulator import simulate

    sc = load_scenario(scenario)
    res = simulate(load_sim_config(), sc, seed=seed, duration=duration, truth=False)
    onset = min((f.start for f in sc.faults), default=None)
    return {s: (d.stamps_ns, d.values) for s, d in res.streams.items()}, onset


def is_packaged_probe(model: Path) -> bool:
    """Whether ``model`` is the packaged probe model file (the one the probe simulator runs)."""
    from spacecraft_fdi.resources import packaged_model_path

    return Path(model).resolve() == packaged_model_path().resolve()


def simulate_model_streams(config: FdiConfig, scenario: str | Path, *, seed: int | None = None,
                           duration: float | None = None
                           ) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], float | None]:
    """The model-driven simulator on ``config``'s model: ``(streams of its interface, fault
    onset s or None)``, what ``spacecraft-fdi simulate --model`` writes to a bag.

    Raises:
        ScenarioError: no such scenario file or name, or a scenario that does not fit the model.
        InterfaceError: an interface stream carries a signal the simulated level lacks.
    """
    from spacecraft_fdi.fdi.pipeline import load_pipeline_interface
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.modelsim import run_model_scenario, stream_samples
    from spacecraft_fdi.modelsim.scenario import load_model_scenario, scenario_path_for

    model = load_model(config.model)
    sc = load_model_scenario(scenario_path_for(config.model, scenario))
    result = run_model_scenario(config.model, sc, seed=seed, duration=duration)
    streams = stream_samples(result, load_pipeline_interface(config, model))
    onset = min((f.start for f in sc.faults), default=None)
    return dict(streams), onset


def residual_samples(config: FdiConfig, streams: Mapping[str, tuple[np.ndarray, np.ndarray]],
                     pipeline: Pipeline | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(stamps (N,), residuals (N, R))`` with NaN where INVALID/STALE."""
    pipe = pipeline or build_pipeline(config)
    outs = run_batch(pipe, streams)
    r = np.array([o.residuals for o in outs], dtype=float).reshape(len(outs), -1)
    st = np.array([o.states for o in outs]).reshape(len(outs), -1)
    r[(st == ResidualState.INVALID.value) | (st == ResidualState.STALE.value)] = np.nan
    return np.array([o.stamp_s for o in outs]), r


DEFAULT_SEQUENTIAL = SequentialSettings()
MONITOR_MIN_SAMPLES = 1000
"""Fewest samples per channel for a monitor calibration (shorter recordings: no monitors)."""


def calibrate_monitors(pipe: Pipeline, raw: Mapping[str, Sequence[tuple[np.ndarray, np.ndarray]]]
                       ) -> dict[str, Any] | None:
    """Signal-level monitor settings (``monitors:`` section) from the nominal raw samples of
    every measured signal a stream carries: the nominal noise per channel, windows from the
    stream's median sample rate, rails/quantisation steps from the limits file's ``monitors``
    entries and ranges from its plausibility ranges."""
    lim = pipe.limits_file
    over: dict[str, dict[str, Any]] = {k: dict(v)
                                       for k, v in pipe.interface.monitor_overrides.items()}
    if lim is not None:
        for sig, extra in lim.monitors.items():
            over.setdefault(sig, {}).update(extra)
    settings = []
    for stream, names in pipe.interface.streams_table.items():
        recs = raw.get(stream) or []
        measured = [n for n in names if n in pipe.model.measured]
        if not recs or not measured:
            continue
        diffs = [np.diff(st) for st, _v in recs if st.size > 1]
        if not diffs:
            continue
        dts = np.concatenate(diffs)
        if dts.size == 0:
            continue
        rate = 1e9 / float(np.median(dts))
        if sum(max(v.shape[0] - 2, 0) for _st, v in recs) < MONITOR_MIN_SAMPLES:
            continue
        samples = {n: [v[:, names.index(n)] for _st, v in recs] for n in measured}
        settings += calibrate_channels(
            samples, rate_hz=rate,
            lsb={n: float(over[n]["lsb"]) for n in measured if "lsb" in over.get(n, {})},
            rails={n: float(over[n]["rail"]) for n in measured
                   if over.get(n, {}).get("rail") is not None},
            ranges={n: pipe.plausibility[n] for n in measured if n in pipe.plausibility})
    return settings_to_dict(settings) if settings else None


def calibrate_recordings(config: FdiConfig, recordings: Sequence[Any], *, margin: float = 1.5,
                         k_sigma: float = 6.0,
                         load: Callable[[Any], Mapping[str, tuple[np.ndarray, np.ndarray]]]
                         | None = None,
                         sequential: SequentialSettings | None = DEFAULT_SEQUENTIAL
                         ) -> Thresholds:
    """Thresholds from nominal recordings (see the module docstring).

    A recording is ``("sim", scenario, seed, duration)`` (simulated here) or anything ``load``
    turns into per-stream ``(stamps_ns, values)`` arrays (the CLI passes a bag reader, so this
    module stays ROS-free).

    Raises:
        ConfigError: a recording that is not simulated and no ``load`` was given.
    """
    cfg = dataclasses.replace(config, thresholds=None)
    pipe = build_pipeline(cfg)
    chunks: list[np.ndarray] = []
    per_rec: list[tuple[int, np.ndarray]] = []
    raw: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    names: list[str] = []
    with progress.task("calibrate", len(recordings)) as step:   # the command's, if any
        for k, rec in enumerate(recordings):
            streams: Mapping[str, tuple[np.ndarray, np.ndarray]]
            if isinstance(rec, tuple) and rec and rec[0] == "sim":
                _tag, scenario, seed, duration = rec
                name = f"simulated {scenario} seed {seed}" + (f" {duration:g} s" if duration
                                                             else "")
                step(k, name)
                streams, _ = simulate_streams(scenario, seed=seed, duration=duration,
                                              config=cfg)
            else:
                if load is None:
                    raise ConfigError(f"calibrate: cannot load recording {rec!r} (no loader "
                                      "given)")
                name = str(rec)
                step(k, name)
                streams = load(rec)
            names.append(name)
            for stream_name, (st, vals) in streams.items():
                raw.setdefault(stream_name, []).append((np.asarray(st), np.asarray(vals)))
            t, r = residual_samples(cfg, streams, pipe)
            chunks.append(r)
            if t.size:
                per_rec.append((round(float(t[0]) * cfg.eval_rate_hz), r))
    allr = np.vstack(chunks)
    spec = pipe.bank.spec
    thr = calibrate_thresholds(
        pipe.residual_ids, [a.equations for a in pipe.arrs],
        [allr[:, i] for i in range(allr.shape[1])], eval_rate_hz=cfg.eval_rate_hz,
        cutoff_hz=spec.cutoff_hz, leak_time_s=spec.leak_time_s, margin=margin,
        k_sigma=k_sigma, recordings=names)
    thr = dataclasses.replace(thr, monitors=calibrate_monitors(pipe, raw))
    if sequential is None:
        return thr
    lh = pipe.long_horizon()
    entries = []
    for i, e in enumerate(thr.entries):
        seq = calibrate_sequential([(t0, r[:, i]) for t0, r in per_rec], settings=sequential,
                                   eval_rate_hz=cfg.eval_rate_hz, long_horizon=lh[e.id],
                                   residual_id=e.id, strict=False)
        entries.append(dataclasses.replace(e, sequential=seq))
    return dataclasses.replace(thr, entries=tuple(entries),
                               sequential=dataclasses.asdict(sequential))
