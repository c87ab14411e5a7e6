"""Calibrate thresholds: residuals over nominal recordings -> :class:`Thresholds`.

A recording is a bag path, or ``("sim", scenario, seed, duration)`` simulated in-process with
:mod:`spacecraft_fdi.sim` (same samples as ``spacecraft-fdi simulate`` writes). The residuals
are evaluated with the batch engine (same numbers as the streaming core) with infinite
thresholds; INVALID (warm-up, non-finite input) and STALE ticks are dropped.

Example:
    >>> thr = calibrate_recordings(cfg, [("sim", "nominal", 101, 300.0)])  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from spacecraft_fdi.detection.thresholds import Thresholds, calibrate_thresholds
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.fdi.batch import run_batch
from spacecraft_fdi.fdi.core import FdiConfig
from spacecraft_fdi.fdi.setup import build_pipeline


def simulate_streams(scenario: str, *, seed: int | None = None, duration: float | None = None
                     ) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], float | None]:
    """Simulate a scenario in-process; return ``(streams, fault onset s or None)``."""
    from spacecraft_fdi.sim import load_scenario, load_sim_config
    from spacecraft_fdi.sim.simulator import simulate

    sc = load_scenario(scenario)
    res = simulate(load_sim_config(), sc, seed=seed, duration=duration, truth=False)
    onset = min((f.start for f in sc.faults), default=None)
    return {s: (d.stamps_ns, d.values) for s, d in res.streams.items()}, onset


def residual_samples(config: FdiConfig, streams: Mapping[str, tuple[np.ndarray, np.ndarray]],
                     pipeline: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """``(stamps (N,), residuals (N, R))`` with NaN where INVALID/STALE."""
    pipe = pipeline or build_pipeline(config)
    outs = run_batch(pipe, streams)
    r = np.array([o.residuals for o in outs], dtype=float).reshape(len(outs), -1)
    st = np.array([o.states for o in outs]).reshape(len(outs), -1)
    r[(st == "INVALID") | (st == "STALE")] = np.nan
    return np.array([o.stamp_s for o in outs]), r


def calibrate_recordings(config: FdiConfig, recordings: Sequence[Any], *, margin: float = 1.5,
                         k_sigma: float = 6.0,
                         load: Callable[[Any], Mapping[str, tuple[np.ndarray, np.ndarray]]]
                         | None = None) -> Thresholds:
    """Thresholds from nominal recordings (see the module docstring).

    A recording is ``("sim", scenario, seed, duration)`` (simulated here) or anything ``load``
    turns into per-stream ``(stamps_ns, values)`` arrays (the CLI passes a bag reader, so this
    module stays ROS-free).

    Raises:
        ConfigError: a recording that is not simulated and no ``load`` was given.
    """
    cfg = FdiConfig(**{**config.__dict__, "thresholds": None})
    pipe = build_pipeline(cfg)
    chunks: list[np.ndarray] = []
    names: list[str] = []
    for rec in recordings:
        if isinstance(rec, tuple) and rec and rec[0] == "sim":
            _tag, scenario, seed, duration = rec
            streams, _ = simulate_streams(scenario, seed=seed, duration=duration)
            names.append(f"simulated {scenario} seed {seed}"
                         + (f" {duration:g} s" if duration else ""))
        else:
            if load is None:
                raise ConfigError(f"calibrate: cannot load recording {rec!r} (no loader given)")
            streams = load(rec)
            names.append(str(rec))
        _t, r = residual_samples(cfg, streams, pipe)
        chunks.append(r)
    allr = np.vstack(chunks)
    spec = pipe.bank.spec
    return calibrate_thresholds(
        pipe.residual_ids, [a.equations for a in pipe.arrs],
        [allr[:, i] for i in range(allr.shape[1])], eval_rate_hz=cfg.eval_rate_hz,
        cutoff_hz=spec.cutoff_hz, leak_time_s=spec.leak_time_s, margin=margin,
        k_sigma=k_sigma, recordings=names)
