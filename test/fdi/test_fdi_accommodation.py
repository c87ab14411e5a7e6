# SPDX-License-Identifier: Apache-2.0
"""Accommodation (issue 27 item 1, ``fdi/accommodation.py``): reconstructed sensors against the
simulator's truth, the routes read from the generated residuals, the never-silent rules, the
replay summary and ``replay --out``."""

from __future__ import annotations

import math

import pytest

from spacecraft_fdi.contract import ComponentState
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.accommodation import Reconstruction, Reconstructor, linear_routes
from spacecraft_fdi.fdi.batch import interleave, run_streaming
from spacecraft_fdi.fdi.core import FdiCore
from spacecraft_fdi.fdi.pipeline import build_pipeline
from spacecraft_fdi.sim import load_sim_config
from spacecraft_fdi.sim.names import TRUTH_OF
from spacecraft_fdi.sim.scenario import scenario_from_dict
from spacecraft_fdi.sim.simulator import simulate

ONSET_S = 120.0


@pytest.fixture(scope="module")
def pipe():
    return build_pipeline(FdiConfig.default())


@pytest.fixture(scope="module")
def recon(pipe):
    return Reconstructor(pipe)


def _run(fault: dict, *, duration: float = 200.0, seed: int = 21):
    sc = scenario_from_dict({"duration": duration, "seed": seed,
                             "faults": [{"start": ONSET_S, **fault}]})
    res = simulate(load_sim_config(), sc, truth=True)
    core = FdiCore(FdiConfig.default())
    outs = run_streaming(core, interleave({s: (d.stamps_ns, d.values)
                                           for s, d in res.streams.items()}))
    return core, outs, res


def test_every_measured_signal_of_the_probe_has_a_route(recon, pipe):
    assert set(recon.routes) == set(pipe.model.measured)
    assert recon.why == {}
    for sig, routes in recon.routes.items():
        for r in routes:
            assert sig in pipe.residual_signals[r.residual]
            assert r.order in (0, 1)
            # the measured delay compensation is the SVF's: about n / wc
            assert 4.0 < r.lag_s < 5.5, (sig, r)
    # the direct route of g2 is ARR8 (g2 + w0 - der(theta_u)): read from the program, no names
    assert any(r.residual == "ARR8" and r.order == 0 for r in recon.routes["g2"])
    # the Euler relations are modulated in the other rates: no route of g1 through ARR5
    assert all(r.residual != "ARR5" for r in recon.routes["g1"])


def test_the_measurement_faults_and_the_process_faults_of_the_units(recon):
    assert recon.sensor["f2"] == ("gyro2", "g2")
    assert recon.sensor["f_w1.sensor"] == ("wheel1", "varpi1")
    assert "f_w1" in recon.process and "f_w1" not in recon.sensor


@pytest.mark.parametrize("target,ftype,magnitude", [
    ("gyro1", "bias", 5e-5),
    ("gyro2", "saturation", 1e-3),
    ("gyro3", "bias", 5e-5),
    ("uv_x", "bias", 5e-3),
    ("uv_y", "stuck", None),
    ("wheel1", "scale", 1.5),
    ("wheel2", "bias", 5.0),
    ("wheel3", "drift", 0.05),
])
def test_the_reconstruction_stays_within_3_sigma_of_the_truth(target, ftype, magnitude):
    fault = {"target": target, "type": ftype}
    if magnitude is not None:
        fault["magnitude"] = magnitude
    core, outs, res = _run(fault)
    sig = core.interface.component(target).signal
    stream, idx = TRUTH_OF[sig]
    tr = res.truth[stream]
    truth = dict(zip(tr.stamps_ns.tolist(), tr.values[:, idx].tolist(), strict=True))
    got = [(o, o.reconstructed[sig]) for o in outs if sig in o.reconstructed
           and o.component_status[target] is ComponentState.FAULT]
    assert got, f"{target} {ftype}: never isolated alone"
    with_value = [(o, r) for o, r in got if r.value is not None]
    assert len(with_value) >= 0.9 * len(got)
    for o, r in with_value:
        assert r.stream == core.interface.stream_of(sig) and r.component == target
        assert r.sigma is not None and 0 < r.sigma < math.inf
        err = abs(r.value - truth[round(o.stamp_s * 1e9)])
        assert err <= 3 * r.sigma, (o.stamp_s, r)
        # the published sample: the stream's channels, the faulty one replaced
        assert len(r.sample) == len(core.interface.stream(r.stream).channels)
        assert r.sample[core.interface.locate(sig)[1]] == r.value
    # the measurement itself is far from the truth (the fault is real)
    o, r = with_value[-1]
    assert abs(r.measured - truth[round(o.stamp_s * 1e9)]) > 3 * r.sigma


def test_a_process_fault_reconstructs_nothing():
    """Wheel friction (f_w1) leaves the tachometer healthy: no value, ever. While the
    candidates still hold both hypotheses of the unit ([f_w1] or [f_w1.sensor], the first
    10 s) the tick says why and is counted; once [f_w1] alone, nothing at all."""
    core, outs, _res = _run({"target": "wheel1", "type": "friction", "magnitude": 0.01},
                            duration=170.0)
    assert any(o.component_status["wheel1"] is ComponentState.FAULT for o in outs)
    recs = [r for o in outs for r in o.reconstructed.values()]
    assert recs and all(r.value is None and "mix a measurement and a process fault" in r.reason
                        for r in recs)
    assert core.stats["unreconstructed"] == len(recs)
    assert outs[-1].candidates == (("f_w1",),) and not outs[-1].reconstructed


def _tick(recon, pipe, *, candidates, episode_start=0.0, sig_bad=None):
    n = len(pipe.residual_ids)
    ns = len(pipe.signals)
    return recon.step(0.0, [0.0] * n, [True] * n, sig_bad, [0.0] * ns,
                      [0.0] * (ns * pipe.bank.order), candidates, episode_start)


def test_no_value_is_never_silent(pipe):
    recon = Reconstructor(pipe)
    before = recon.unreconstructed
    # a unit's measurement and process hypotheses together: which one is unknown
    got = _tick(recon, pipe, candidates=(("f_w1", "f_w1.sensor"),))
    rec = got["varpi1"]
    assert rec.value is None and rec.sigma is None and rec.sample == ()
    assert "mix a measurement and a process fault of wheel1" in rec.reason
    # every route of g2 interrupted: the other signals they read are bad this tick
    bad = [s in ("theta_u", "g1", "g3", "varpi2") for s in pipe.signals]
    got = _tick(recon, pipe, candidates=(("f2",),), sig_bad=bad)
    assert got["g2"].value is None
    assert "every route for g2 is invalid or interrupted" in got["g2"].reason
    assert recon.unreconstructed == before + 2
    # nothing isolated, or two units: no entry at all
    assert _tick(recon, pipe, candidates=()) == {}
    assert _tick(recon, pipe, candidates=(("f1", "f3"),)) == {}
    # outside an episode: nothing
    assert _tick(recon, pipe, candidates=(("f2",),), episode_start=None) == {}


def test_no_thresholds_file_no_routes_said_why():
    pipe = build_pipeline(FdiConfig.default(thresholds=None))
    routes, why = linear_routes(pipe)
    assert routes == {}
    assert "has no calibrated noise (thresholds file)" in why["g1"]
    assert FdiCore(FdiConfig.default(thresholds=None)).reconstructed_streams == ()


def test_bad_step_inputs_are_refused_with_one_line(recon, pipe):
    n = len(pipe.residual_ids)
    ns = len(pipe.signals)
    with pytest.raises(ValueError, match=r"accommodation: 3 residual values, expected 8"):
        recon.step(0.0, [0.0] * 3, [True] * n, None, [0.0] * ns, [0.0] * (3 * ns), (), None)
    with pytest.raises(ValueError, match=r"accommodation: 2 filter states, expected 33"):
        recon.step(0.0, [0.0] * n, [True] * n, None, [0.0] * ns, [0.0] * 2, (), None)


def test_to_json_has_no_nan():
    r = Reconstruction("g2", "gyro", "gyro2", "f2", None, None, math.nan, reason="why")
    j = r.to_json()
    assert j["value"] is None and j["measured"] is None and j["reason"] == "why"


def test_replay_summary_and_results_file_carry_the_reconstruction(tmp_path):
    from spacecraft_fdi.bag import bag_topics
    from spacecraft_fdi.fdi.replay import summarize
    from spacecraft_fdi.results import REPLAY_SUMMARY_SCHEMA, validate
    from spacecraft_fdi.ros.results import ResultsWriter

    config = FdiConfig.default()
    core, outs, _res = _run({"target": "gyro2", "type": "saturation", "magnitude": 1e-3},
                            duration=160.0)
    summary = summarize(outs, residual_ids=core.residual_ids, start_s=0.0, end_s=160.0,
                        fault_onset_s=ONSET_S)
    entry = summary["reconstructed"]["g2"]
    assert entry["component"] == "gyro2" and entry["fault"] == "f2"
    assert entry["ticks"] > 300 and entry["residuals"]
    assert ONSET_S < entry["first_time"] < ONSET_S + 5
    validate({**summary, "stats": {}, "glitches": {}, "start_stamp": 0.0},
             REPLAY_SUMMARY_SCHEMA)
    path = tmp_path / "results.mcap"
    with ResultsWriter.for_config(path, config) as writer:
        for o in outs:
            writer.write(o)
    msgtype, count = bag_topics(path)["/fdi/reconstructed/gyro"]
    assert msgtype == "sensor_msgs/msg/Imu" and count == entry["ticks"]


@pytest.mark.ros
def test_fdi_node_publishes_the_reconstructed_stream_over_dds():
    """fdi_node (in process, its inputs fed to its callback) offers fdi/reconstructed/<stream>
    in the stream's own type; a subscriber in another node gets the accommodated gyro over
    DDS once gyro 2 is isolated, the faulty channel replaced and the others as measured."""
    import rclpy
    from conftest import wait_for, wait_for_matched
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.lifecycle import TransitionCallbackReturn
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    from spacecraft_fdi.ros.fdi_node import FdiNode

    sc = scenario_from_dict({"duration": 80.0, "seed": 4, "faults": [
        {"target": "gyro2", "type": "saturation", "start": 50.0, "magnitude": 1e-3}]})
    res = simulate(load_sim_config(), sc, truth=False)
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = FdiNode(context=ctx)
        listener = rclpy.create_node("accommodation_listener", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(listener)
        got: list[Imu] = []
        try:
            assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
            assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
            topics = {n for n, _t in node.get_publisher_names_and_types_by_node(
                "fdi_node", "/")}
            assert {"/fdi/reconstructed/gyro", "/fdi/reconstructed/uv_sensor",
                    "/fdi/reconstructed/wheels"} <= topics
            assert "/fdi/reconstructed/torque_cmd" not in topics    # carries no sensor
            sub = listener.create_subscription(Imu, "/fdi/reconstructed/gyro", got.append, 10)
            wait_for_matched(sub, spin=lambda: ex.spin_once(timeout_sec=0.01),
                             timeout=30.0)
            samples = interleave({k: (d.stamps_ns, d.values) for k, d in res.streams.items()})
            for k, (stream, stamp_s, values) in enumerate(samples):
                codec = node.codecs[stream]
                node._on_input(stream, codec.cls, serialize_message(
                    codec.encode(round(stamp_s * 1e9), values)))
                if k % 4 == 3:      # a tick's worth: let the listener take it (depth 10)
                    ex.spin_once(timeout_sec=0.0)
            reconstructed = node.core.stats["ticks"]
            wait_for(lambda: (ex.spin_once(timeout_sec=0.05), len(got) > 100)[1],
                     timeout=30.0, what=f"reconstructed gyro messages (got {len(got)}, "
                                        f"{reconstructed} ticks)")
        finally:
            ex.shutdown()
            node.close()
            listener.destroy_node()
            node.destroy_node()
    finally:
        ctx.try_shutdown()
    first = got[0].header.stamp.sec + got[0].header.stamp.nanosec * 1e-9
    assert 50.0 < first < 55.0
    last = got[-1]
    assert last.header.frame_id == "body"
    # the saturated gyro 2 (1e-3 rad/s) is replaced by a rate near the true one (the body
    # keeps about -w0 in pitch for the first seconds); gyros 1 and 3 pass as measured
    assert abs(got[5].angular_velocity.y - 1e-3) > 1e-3
    g = res.streams["gyro"]
    idx = {round(ns): k for k, ns in enumerate(g.stamps_ns.tolist())}
    ns = last.header.stamp.sec * 1_000_000_000 + last.header.stamp.nanosec
    assert last.angular_velocity.x == pytest.approx(g.values[idx[ns], 0], abs=1e-12)


@pytest.mark.parametrize("scenario,signal,noise", [("gyro_a_bias", "g1", 4.6e-6),
                                                   ("st_x_drift", "q_x", 6.0e-6)])
def test_another_model_is_reconstructed_by_the_same_code(tmp_path, scenario, signal, noise):
    """The second packaged example (skewed gyros, star tracker; open loop, so the faulty and
    the fault-free runs of one seed share the body's motion and the noise): the reconstruction
    of the isolated sensor follows its fault-free measurement (reference noise included)."""
    from pathlib import Path

    import yaml

    from spacecraft_fdi.fdi.calibration import simulate_model_streams
    from spacecraft_fdi.resources import config_path

    cfg = FdiConfig.for_model(config_path("models/skewed_gyros.yaml"))
    src = Path(config_path(f"scenarios/skewed_gyros/{scenario}.yaml"))
    doc = yaml.safe_load(src.read_text())
    doc["faults"] = []
    clean_file = tmp_path / "clean.yaml"
    clean_file.write_text(yaml.safe_dump(doc))
    streams, _onset = simulate_model_streams(cfg, src)
    clean, _ = simulate_model_streams(cfg, clean_file)
    core = FdiCore(cfg)
    assert set(Reconstructor(core._pipe).routes) == set(core._pipe.model.measured)
    outs = run_streaming(core, interleave(streams))
    stream, pos = core.interface.locate(signal)
    ref = dict(zip(clean[stream][0].tolist(), clean[stream][1][:, pos].tolist(), strict=True))
    z = [abs(r.value - ref[round(o.stamp_s * 1e9)]) / math.hypot(r.sigma, noise)
         for o in outs if (r := o.reconstructed.get(signal)) is not None and r.value is not None]
    assert len(z) > 1000 and core.stats["unreconstructed"] == 0
    assert max(z) < 4.0 and sorted(z)[len(z) // 2] < 1.0
