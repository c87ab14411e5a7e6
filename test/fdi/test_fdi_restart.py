# SPDX-License-Identifier: Apache-2.0
"""FdiCore.reset() and the restart rule inside the core (fdi/core.py, "Restart"), the same for
the live node (its silence timer) and the replay (the log times' silences)."""

from __future__ import annotations

import pytest

from spacecraft_fdi.fdi import FdiConfig, FdiCore
from spacecraft_fdi.fdi.batch import interleave, run_streaming
from spacecraft_fdi.fdi.pipeline import resolve_arrs
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate


@pytest.fixture(scope="module")
def config():
    return FdiConfig.default(arrs=resolve_arrs("paper"))


def _run(seed: int, duration: float, faults: list | None = None):
    sc = scenario_from_dict({"duration": duration, "seed": seed, "faults": faults or []})
    res = simulate(load_sim_config(), sc, truth=False)
    return interleave({s: (d.stamps_ns, d.values) for s, d in res.streams.items()})


@pytest.fixture(scope="module")
def faulty():
    return _run(3, 120.0, [{"target": "wheel1", "type": "friction", "start": 40.0,
                            "magnitude": 0.005}])


@pytest.fixture(scope="module")
def nominal():
    return _run(4, 80.0)


def _key(outs):
    return [(o.stamp_s, o.states, o.fired, o.candidates, repr(o.residuals)) for o in outs]


def test_reset_is_a_fresh_core_with_cumulative_counters(config, faulty, nominal):
    core = FdiCore(config)
    first = run_streaming(core, faulty)
    assert any(o.fired for o in first)
    core.reset()
    assert core.resets == 1 and core.newest_stamp_s is None
    again = run_streaming(core, nominal)
    assert _key(again) == _key(run_streaming(config, nominal))   # nothing of the fault left
    stats = core.stats
    assert stats["resets"] == 1 and stats["samples"] == len(faulty) + len(nominal)


def test_a_restarted_source_after_a_silence_resets_the_core_in_replay_too(config, faulty,
                                                                          nominal):
    """The second run's stamps start again from 0 after every input was silent: with the log
    (arrival) times the core sees the silence and resets; its outputs are a fresh core's."""
    samples = list(faulty) + list(nominal)
    arrivals = [s[1] for s in faulty] + [faulty[-1][1] + 5.0 + s[1] for s in nominal]
    core = FdiCore(config)
    outs = run_streaming(core, samples, arrivals=arrivals)
    assert core.resets == 1
    fresh = _key(run_streaming(config, nominal))
    assert _key(outs[-len(fresh):]) == fresh
    assert len(outs) == len(run_streaming(config, faulty)) + len(fresh)   # no status output


def test_without_the_silence_a_backward_stamp_is_ignored_not_a_restart(config, faulty, nominal):
    samples = list(faulty) + list(nominal)
    core = FdiCore(config)
    run_streaming(core, samples)                      # no arrivals: no silence seen
    assert core.resets == 0
    assert core.stats["out_of_order"] + core.stats["duplicate"] + core.stats["time_jump"] > 0
    core2 = FdiCore(config)
    arrivals = [float(i) * 0.01 for i in range(len(samples))]   # steady arrivals: no silence
    run_streaming(core2, samples, arrivals=arrivals)
    assert core2.resets == 0


def test_a_short_silence_with_stamps_going_on_is_no_restart(config, faulty):
    samples = list(faulty)
    half = len(samples) // 2
    arrivals = [s[1] + (3.0 if i >= half else 0.0) for i, s in enumerate(samples)]
    core = FdiCore(config)
    outs = run_streaming(core, samples, arrivals=arrivals)
    assert core.resets == 0 and outs
