# SPDX-License-Identifier: Apache-2.0
"""A fault estimated through a signal-dependent coefficient, end to end (issue 22 item 7): the
packaged thermal loop (config/models/thermal_loop.yaml) with its selection less the two
residuals where the heater-current sensor fault ``f_I`` enters with a constant coefficient
(MSO4, MSO5): ``f_I`` then reaches the detector only through the plate's heat balance MSO7,
where the heater power is ``V_bus * (y_I - f_I)``: the coefficient is the bus voltage times
the table conductance's terms, read per tick from the filtered signals. A simulated bias is
replayed through the streaming core and the batch engine."""

from __future__ import annotations

import dataclasses

import pytest

from spacecraft_fdi.contract import FdiConfig
from spacecraft_fdi.fdi.pipeline import build_pipeline, load_pipeline_interface
from spacecraft_fdi.fdi.replay import BagSamples, replay_samples
from spacecraft_fdi.model import load_model
from spacecraft_fdi.modelsim import compile_model, simulate, stream_samples
from spacecraft_fdi.modelsim.scenario import load_model_scenario, scenario_path_for
from spacecraft_fdi.resources import config_path
from spacecraft_fdi.selection import load_selection

MODEL = config_path("models", "thermal_loop.yaml")


@pytest.fixture(scope="module")
def config():
    sel = load_selection(config_path("selections", "thermal_loop.yaml"))
    return dataclasses.replace(FdiConfig.for_model(MODEL), arrs=tuple(
        a for a in sel.arrs if a.id not in ("MSO4", "MSO5")))


def _samples(config, magnitude: float) -> BagSamples:
    model = load_model(MODEL)
    sc0 = load_model_scenario(scenario_path_for(model.path, "current_drift"))
    sc = dataclasses.replace(sc0, faults=(dataclasses.replace(
        sc0.faults[0], type="bias", magnitude=magnitude),))
    iface = load_pipeline_interface(config, model)
    streams = stream_samples(simulate(compile_model(model.restrict(sc.level)), sc), iface)
    order = {n: i for i, n in enumerate(streams)}
    samples = [(name, int(st[k]) * 1e-9, tuple(float(v) for v in values[k]))
               for name, (st, values) in streams.items() for k in range(len(st))]
    samples.sort(key=lambda s: (s[1], order[s[0]]))
    return BagSamples(samples=samples, fault_onset_s=sc.faults[0].start,
                      counts={n: len(v[0]) for n, v in streams.items()},
                      table=iface.streams_table)


@pytest.mark.slow
def test_the_heater_current_fault_has_only_a_signal_dependent_coefficient(config):
    pipe = build_pipeline(config)
    assert not any("f_I" in fs for fs in pipe._response.values())
    assert "f_I" in pipe.coefficients["MSO7"]
    assert pipe.sensitivity[("MSO7", "f_I")] == "modulated"


@pytest.mark.slow
@pytest.mark.parametrize("magnitude", [0.1, -0.08])
def test_a_heater_current_bias_is_estimated_stream_and_batch_alike(config, magnitude):
    data = _samples(config, magnitude)
    out = {eng: replay_samples(data, config=config, engine=eng, keep_outputs=False).summary
           for eng in ("stream", "batch")}
    assert out["stream"]["estimates"] == out["batch"]["estimates"]
    s = out["stream"]
    assert s["diagnoses"][0]["faults"] == ["f_I"], s["diagnoses"][:2]
    est = s["estimates"]["f_I"]
    assert (est["response"], est["residual"], est["shape"]) == ("modulated", "MSO7", "bias")
    err = abs(est["value"] - magnitude)
    assert err < 3 * est["sigma"] and err < 0.1 * abs(magnitude), est


@pytest.mark.slow
def test_the_coefficients_come_from_the_cache_without_sympy(tmp_path):
    """Two fresh processes on the thermal loop: the second builds its core from the cache,
    the stored coefficient programs included, and imports no sympy."""
    import os
    import subprocess
    import sys

    from spacecraft_fdi.residuals import cache

    code = ("import sys, dataclasses\n"
            "from spacecraft_fdi.fdi import FdiConfig, FdiCore\n"
            "from spacecraft_fdi.residuals import cache\n"
            "from spacecraft_fdi.resources import config_path\n"
            "cfg = FdiConfig.for_model(config_path('models', 'thermal_loop.yaml'))\n"
            "core = FdiCore(cfg)\n"
            "est = core.pipeline.make_estimator()\n"
            "print(cache.STATS.last, sorted(core.pipeline.coefficients['MSO7']),\n"
            "      est.response['MSO7']['f_I'][0], 'sympy' in sys.modules)\n")
    env = {**os.environ, cache.ENV_VAR: str(tmp_path / "cache")}
    outs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=300, check=True) for _ in range(2)]
    assert outs[0].stdout.split()[0] == "miss", outs[0].stderr
    assert outs[1].stdout.strip() == "hit ['f_I'] modulated False", outs[1].stderr
