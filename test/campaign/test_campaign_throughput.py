# SPDX-License-Identifier: Apache-2.0
"""Campaign throughput (issue 26): the fast paths give what the reference paths give, exactly.

* one pass over a run's samples for every configuration (``replay_shared``,
  ``run_batch_shared``) = each configuration replayed on its own (``replay_run``: ``run_batch``
  + ``summarize``), summary for summary, on every run of the smoke campaign;
* the glitch gate's no-rejection fast path (``_any_rejected``) = the gate's own loop;
* the simulator's written-out RK4 = the stage-function RK4, bit for bit;
* runs packed into tasks (``batches``, ``--batch-seconds``; the LocalCluster = serial test of
  ``test_campaign.py`` runs the smoke campaign in tasks of two runs); bad values are one-line
  errors.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from spacecraft_fdi import native as switch
from spacecraft_fdi.campaign import run as R
from spacecraft_fdi.campaign.engine import BATCH_S, batches, run_campaign
from spacecraft_fdi.campaign.spec import load_campaign
from spacecraft_fdi.cli import main
from spacecraft_fdi.detection.glitch import GlitchSettings, StreamGate, gate_arrays
from spacecraft_fdi.errors import CampaignError

MS = 1_000_000


@pytest.fixture(scope="module")
def smoke():
    return load_campaign("smoke")


@pytest.fixture(scope="module")
def smoke_alone(smoke):
    """``smoke_alone(run, replays=True)``: a smoke-campaign run simulated once for the module
    and (``replays``) each configuration's own replay (``replay_run``, the reference path),
    each computed on first use: ``(streams, start_s, [summary per configuration] or None)``.
    The arrays refuse writes (copy to edit)."""
    sims: dict[str, tuple] = {}
    alone: dict[str, list] = {}

    def get(run, replays: bool = True):
        if run.run_id not in sims:
            streams, start = R.simulate_run(run, smoke.sim_config)
            for st, v in streams.values():
                st.setflags(write=False)
                v.setflags(write=False)
            sims[run.run_id] = (streams, start)
        streams, start = sims[run.run_id]
        if replays and run.run_id not in alone:
            alone[run.run_id] = [R.replay_run(s, streams, start_s=start, onset_s=run.onset_s)
                                 for s in smoke.configurations]
        return streams, start, alone.get(run.run_id) if replays else None

    return get


def test_one_pass_equals_each_configuration_on_its_own_on_the_smoke_campaign(smoke,
                                                                             smoke_alone):
    """Every run of the smoke campaign (faults, the pair, nominal), its three configurations:
    the shared replay's summaries are the separate replays' ones, key for key."""
    for run in smoke.runs:
        streams, start, alone = smoke_alone(run)
        shared = R.replay_shared(smoke.configurations, streams, start_s=start,
                                 onset_s=run.onset_s)
        assert shared == alone, run.run_id


def test_one_pass_over_segments_and_dropouts_equals_run_batch(smoke, smoke_alone):
    """A recording with a clock jump (two segments for the stamp guard) and a dropout: the
    shared pass keeps the detector across segments as run_batch does."""
    from spacecraft_fdi.fdi.batch import run_batch, run_batch_shared
    from spacecraft_fdi.fdi.replay import SummaryBuilder, summarize

    streams, start, _alone = smoke_alone(smoke.runs[0], replays=False)
    cut = {}
    for s, (st, v) in streams.items():
        st = st.copy()
        st[len(st) // 2:] += 60_000 * MS                  # every stream jumps 60 s ahead
        keep = np.ones(len(st), dtype=bool)
        if s == "gyro":
            keep[1000:1040] = False                       # a 4 s outage of the gyros
        cut[s] = (st[keep], v[keep])
    pipes = [R.pipeline_for(s) for s in smoke.configurations]
    builders = [SummaryBuilder() for _ in pipes]
    run_batch_shared(pipes, cut, [b.add_at for b in builders])
    for pipe, b in zip(pipes, builders, strict=True):
        outs = run_batch(pipe, cut)
        ref = summarize(outs, residual_ids=pipe.residual_ids, start_s=start,
                        end_s=outs[-1].stamp_s)
        got = b.result(residual_ids=pipe.residual_ids, start_s=start, end_s=b.last_stamp_s)
        assert got == ref and b.ticks == len(outs)


def test_run_batch_shared_refuses_mismatched_sinks(smoke):
    from spacecraft_fdi.fdi.batch import run_batch_shared

    with pytest.raises(ValueError, match="2 pipelines but 1 sinks"):
        run_batch_shared([R.pipeline_for(s) for s in smoke.configurations[:2]], {},
                         [lambda t, o: None])


def test_execute_run_records_equal_the_per_configuration_replays(smoke, smoke_alone):
    """The records of a run from the shared replay = those judged on each configuration's
    own replay (the engine before issue 26)."""
    run = next(r for r in smoke.runs if r.kind == "pair")
    got = R.execute_run(run, smoke.configurations, smoke.sim_config)
    _streams, _start, alone = smoke_alone(run)
    ref = []
    for s, summary in zip(smoke.configurations, alone, strict=True):
        ref.append(R.jsonable({**R._base(run, s), **R.judge(run, s, summary), "error": None,
                               "failure": None, "wall_time_s": 0.0}))
    assert R.comparable(got) == R.comparable(ref)


def test_a_configuration_that_does_not_build_is_its_own_error_record(smoke, tmp_path):
    from dataclasses import replace

    bad_thr = tmp_path / "thr.yaml"
    bad_thr.write_text("not: a thresholds file\n", encoding="utf-8")
    bad = replace(smoke.configurations[0], name="broken", thresholds=str(bad_thr))
    configs = (*smoke.configurations, bad)
    recs = R.execute_run(smoke.runs[0], configs, smoke.sim_config)
    assert [r["configuration"] for r in recs] == [c.name for c in configs]
    assert all(r["error"] is None for r in recs[:-1])
    assert recs[-1]["failure"] == "run" and recs[-1]["error"]


# -- glitch gate -----------------------------------------------------------------------------
def _loop(settings, st, v, bound_ns):
    """The gate's own loop over a whole stream (StreamGate push + drain)."""
    gate = StreamGate(settings, v.shape[1], bound_ns)
    out, rej = [], []
    for k in range(len(st)):
        for _ns, vals, r, _x in gate.push(int(st[k]), tuple(v[k].tolist())):
            out.append(vals)
            rej.append(r or (False,) * v.shape[1])
    for _ns, vals, r, _x in gate.drain():
        out.append(vals)
        rej.append(r or (False,) * v.shape[1])
    return np.array(out), np.array(rej, dtype=bool), gate.rejected


def _stream(seed):
    rnd = random.Random(seed)
    n, width = 600, 3
    t = np.arange(n, dtype=np.int64) * 100 * MS
    v = np.array([[30.0 + 0.002 * rnd.gauss(0, 1), 1e-6 * k + 3e-7 * rnd.gauss(0, 1),
                   rnd.gauss(0, 1e-3)] for k in range(n)])
    kind = seed % 6
    k = rnd.randrange(50, n - 5)
    c = rnd.randrange(width)
    sigma = float(np.std(np.diff(v[:, c], 2))) / math.sqrt(6)
    if kind == 0:
        v[k, c] += 1e3 * sigma                     # a glitch: rejected
    elif kind == 1:
        v[k:k + 2, c] += 1e3 * sigma               # two samples: rejected
    elif kind == 2:
        v[k:, c] += 1e3 * sigma                    # a step: suspicious, accepted
    elif kind == 3:
        v[k, c] += rnd.uniform(8.0, 12.0) * sigma  # near the tolerance of k = 10 sigma
    elif kind == 4:
        v[k:k + 3, c] = np.nan                     # non-finite values
        v[k + 3, c] += 50.0 * sigma
    else:
        t[k:] += 400 * MS                          # a gap beyond the median window's bound
        v[k, c] += 1e3 * sigma
    return t, v


@pytest.mark.parametrize("seed", range(36))
def test_gate_fast_path_equals_the_gate_loop(seed):
    s = GlitchSettings()
    t, v = _stream(seed)
    out, rej, gate = gate_arrays(s, t, v, bound_ns=250 * MS)
    ref_out, ref_rej, ref_count = _loop(s, t, v, 250 * MS)
    np.testing.assert_array_equal(out, ref_out)
    np.testing.assert_array_equal(rej, ref_rej)
    assert gate.rejected == ref_count


def test_gate_fast_path_is_taken_only_when_nothing_is_rejected():
    from spacecraft_fdi.detection.glitch import _any_rejected

    s = GlitchSettings()
    for seed in range(36):
        t, v = _stream(seed)
        _out, rej, _c = _loop(s, t, v, 250 * MS)
        if _any_rejected(s, t, v, 250 * MS) is False:
            assert not rej.any(), seed
    t, v = _stream(2)                              # a step: suspicious, never rejected
    assert _any_rejected(s, t, v, 250 * MS) is False
    assert _any_rejected(GlitchSettings(half_window=3), t, v, 250 * MS) is True


# -- simulator -------------------------------------------------------------------------------
def _rk4_reference(x, tau, dt, p, step):
    """The stage-function RK4 of Simulator._propagate (uncoupled), as it was written."""
    ix, iy, iz, w0 = p["Ix"], p["Iy"], p["Iz"], p["w0"]
    dx, dy, dz = 1e-7, -2e-7, 3e-8
    t1, t2, t3 = tau

    def f(s):
        wx, wy, wz, phi, _th, psi, *_h = s
        mx = -(iz - iy) * wy * wz - t1 + dx
        my = -(ix - iz) * wz * wx - t2 + dy
        mz = -(iy - ix) * wx * wy - t3 + dz
        return (mx / ix, my / iy, mz / iz, wx + w0 * psi, wy + w0, wz - w0 * phi)

    n = max(1, math.ceil(dt / step - 1e-9))
    h = dt / n
    h2, h6 = 0.5 * h, h / 6.0
    wx, wy, wz, phi, th, psi, hx, hy, hz = x
    for _ in range(n):
        a1 = f((wx, wy, wz, phi, th, psi, hx, hy, hz))
        a2 = f((wx + h2 * a1[0], wy + h2 * a1[1], wz + h2 * a1[2], phi + h2 * a1[3],
                th + h2 * a1[4], psi + h2 * a1[5], hx + h2 * t1, hy + h2 * t2, hz + h2 * t3))
        a3 = f((wx + h2 * a2[0], wy + h2 * a2[1], wz + h2 * a2[2], phi + h2 * a2[3],
                th + h2 * a2[4], psi + h2 * a2[5], hx + h2 * t1, hy + h2 * t2, hz + h2 * t3))
        a4 = f((wx + h * a3[0], wy + h * a3[1], wz + h * a3[2], phi + h * a3[3],
                th + h * a3[4], psi + h * a3[5], hx + h * t1, hy + h * t2, hz + h * t3))
        wx += h6 * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0])
        wy += h6 * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1])
        wz += h6 * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2])
        phi += h6 * (a1[3] + 2.0 * (a2[3] + a3[3]) + a4[3])
        th += h6 * (a1[4] + 2.0 * (a2[4] + a3[4]) + a4[4])
        psi += h6 * (a1[5] + 2.0 * (a2[5] + a3[5]) + a4[5])
        hx += h * t1
        hy += h * t2
        hz += h * t3
    return [wx, wy, wz, phi, th, psi, hx, hy, hz]


def test_written_out_rk4_is_bit_identical_to_the_stage_function():
    from dataclasses import replace

    from spacecraft_fdi.sim import load_scenario, load_sim_config
    from spacecraft_fdi.sim.simulator import Simulator

    cfg = replace(load_sim_config(), disturbance_torque=(1e-7, -2e-7, 3e-8))
    sim = Simulator(cfg, load_scenario("nominal"), duration=1.0)
    sim._p = dict(cfg.params)
    rnd = random.Random(3)
    for _ in range(200):
        x = [rnd.gauss(0, 1e-3) for _ in range(6)] + [rnd.gauss(0, 5.0) for _ in range(3)]
        tau = (rnd.gauss(0, 1e-3), rnd.gauss(0, 1e-3), rnd.gauss(0, 1e-3))
        dt = rnd.choice((0.1, 0.05, 0.013, 0.3))
        assert sim._propagate(x, tau, dt) == _rk4_reference(x, tau, dt, sim._p,
                                                            cfg.integration_step)


# -- batches ---------------------------------------------------------------------------------
def test_batches_pack_consecutive_runs(smoke):
    runs = sorted(smoke.runs, key=lambda r: (-r.duration_s, r.index))
    assert [len(b) for b in batches(runs, 0.0)] == [1] * len(runs)
    assert [len(b) for b in batches(runs, 900.0)] == [3, 3, 2]
    assert [r for b in batches(runs, 1e9) for r in b] == runs
    assert BATCH_S == 3600.0


@pytest.mark.parametrize("value", [-1.0, float("nan"), float("inf"), True, "10"])
def test_bad_batch_seconds_is_a_clear_error(smoke, tmp_path, value):
    with pytest.raises(CampaignError, match="--batch-seconds must be a finite number"):
        run_campaign(smoke, tmp_path / "o", workers=0, batch_s=value)


def test_cli_batch_seconds(tmp_path, capsys):
    from spacecraft_fdi.campaign import engine
    from spacecraft_fdi.cli import campaign as cli

    assert cli.BATCH_S == engine.BATCH_S
    assert main(["campaign", "smoke", "--out", str(tmp_path / "o"), "--serial",
                 "--batch-seconds", "-5", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--batch-seconds must be a finite number" in err[0]


def _killer(always, run, configurations, sim_config):
    """Run function: kills its own worker (SIGKILL) when the run's index is in ``always``,
    else the real run (pickled by value: the workers do not import the test module)."""
    import os
    import signal

    from spacecraft_fdi.campaign.run import execute_run

    if run.index in always:
        os.kill(os.getpid(), signal.SIGKILL)
    return execute_run(run, configurations, sim_config)


def test_a_lost_task_of_several_runs_charges_none_of_them(tmp_path):
    """Four 300 s runs on one worker go in tasks of two; run 0 kills its worker every time:
    its task goes again run by run, run 1 is not charged (1 attempt), run 0 is lost after
    its own 2 attempts."""
    pytest.importorskip("distributed")
    import functools
    import sys

    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    p = tmp_path / "four.yaml"
    p.write_text("name: four\nduration: 300.0\nonset: 100.0\nseeds: [1]\n"
                 "configurations: [{name: paper, arrs: paper}]\n"
                 "faults: [{targets: [uv_y, uv_x, wheel1], type: bias, sizes: {large: 5.0e-3}}]\n"
                 "nominal: {count: 1, duration: 300.0}\n", encoding="utf-8")
    four = load_campaign(p)
    got = run_campaign(four, tmp_path / "o", workers=1, retries=1, figures=False,
                       progress=False, run_fn=functools.partial(_killer, {0}),
                       batch_s=600.0, no_worker_timeout_s=600.0)   # a busy machine restarts
    by = {r["index"]: r for r in got.records}                          # workers slowly
    assert (got.ran, got.infrastructure, got.retried) == (4, 1, 1)
    assert by[0]["failure"] == "infrastructure" and by[0]["attempts"] == 2
    assert [by[i]["attempts"] for i in (1, 2, 3)] == [1, 1, 1]
    assert all(by[i]["error"] is None for i in (1, 2, 3))


@pytest.mark.parametrize("duration", [300.0, 123.45])
def test_native_closed_loop_gives_the_generators_bits(monkeypatch, duration):
    """A run without faults: the C closed loop (``_simc``) and the Python generator give the
    same samples, bit for bit (seeds as the campaign draws them)."""
    from spacecraft_fdi.sim import load_sim_config, simulator
    from spacecraft_fdi.sim.scenario import scenario_from_dict

    if not simulator.native_available():
        pytest.skip("the _simc extension is not built")
    cfg = load_sim_config()
    flight = load_campaign("flight")
    run = next(r for r in flight.runs if r.kind == "nominal" and r.seed == 1499)
    doc = {**run.scenario_doc(), "duration": duration}
    sc = scenario_from_dict(doc, source="t", name="t")
    native = simulator.simulate(cfg, sc, truth=False)
    with switch.use("python"):
        python = simulator.simulate(cfg, sc, truth=False)
    assert native.streams.keys() == python.streams.keys()
    for k, d in python.streams.items():
        assert native.streams[k].stamps_ns.tobytes() == d.stamps_ns.tobytes()
        assert native.streams[k].values.shape == d.values.shape
        assert native.streams[k].values.tobytes() == d.values.tobytes(), k


def test_native_closed_loop_is_used_only_where_it_applies():
    from dataclasses import replace

    from spacecraft_fdi.sim import load_scenario, load_sim_config
    from spacecraft_fdi.sim.simulator import Simulator, _native_applies

    cfg = load_sim_config()
    assert _native_applies(Simulator(cfg, load_scenario("nominal"), truth=False))
    assert not _native_applies(Simulator(cfg, load_scenario("nominal"), truth=True))
    assert not _native_applies(Simulator(replace(cfg, wheel_gyroscopic_coupling=True),
                                         load_scenario("nominal"), truth=False))
    faulty = next(r for r in load_campaign("smoke").runs if r.kind == "fault")
    from spacecraft_fdi.sim.scenario import scenario_from_dict

    sc = scenario_from_dict(faulty.scenario_doc(), source="t", name="t")
    assert not _native_applies(Simulator(cfg, sc, truth=False))


def test_native_closed_loop_refuses_buffers_of_the_wrong_size():
    from spacecraft_fdi.sim import simulator

    if not simulator.native_available():
        pytest.skip("the _simc extension is not built")
    z = np.zeros((10, 3))
    with pytest.raises(ValueError, match="params or periods of the wrong size"):
        switch.built("sim").closed_loop((1.0,), (1, 1, 1, 1), 10, 0, z, z, z, z, z, z, z, z, z,
                                    z, z)
    params = (1.0,) * 51
    st = np.zeros(10, dtype=np.int64)
    with pytest.raises(ValueError, match=r"gyro: .* expected 30 items"):
        switch.built("sim").closed_loop(params, (100, 100, 100, 100), 1000, 0, np.zeros(3),
                                    np.zeros(20), z, st, z, st, np.zeros((10, 2)), st, z, st, z)


def test_flight_campaign_is_the_standard_grid_and_1000_nominal_hours():
    """config/campaigns/flight.yaml: the standard fault grid run for run (keep the two in
    step), 500 nominal runs of 7210 s, and zero alarms there bound the rate at <= 0.003/h."""
    from spacecraft_fdi.campaign.stats import poisson_upper

    std, flight = load_campaign("standard"), load_campaign("flight")
    grid = [(r.run_id, r.scenario_doc()) for r in std.runs if r.kind != "nominal"]
    assert [(r.run_id, r.scenario_doc()) for r in flight.runs if r.kind != "nominal"] == grid
    assert flight.configurations == std.configurations
    noms = [r for r in flight.runs if r.kind == "nominal"]
    assert len(noms) == 500 and {r.duration_s for r in noms} == {7210.0}
    assert {r.seed for r in noms} == set(range(1000, 1500))
    hours = sum(r.duration_s for r in noms) / 3600.0
    assert poisson_upper(0, hours) <= 0.003 < poisson_upper(0, 100.0)
