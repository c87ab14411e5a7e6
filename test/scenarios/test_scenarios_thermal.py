# SPDX-License-Identifier: Apache-2.0
"""The third packaged example (issue 22 item 9): a payload thermal control loop
(config/models/thermal_loop.yaml, docs/examples.md "Third packaged example").

Its chain on the structural route: model and interface (two stream rates, BatteryState, a
process fault), the simulator class (an integrated state, a Newton-solved algebraic loop, a
table, a saturation), the structural analysis figures, residual coverage (18 of 18: the loop
MSO through the conductance table's inverse), the packaged selection and thresholds, replay
of every fault case, the report's fault cases, and ``fdi_node`` over DDS (HIL: the test
process plays the hardware, publishing each stream at its own rate).
"""

from __future__ import annotations

import dataclasses
import json
import math
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from spacecraft_fdi.cli import main
from spacecraft_fdi.contract import FdiConfig
from spacecraft_fdi.interface import load_interface
from spacecraft_fdi.model import load_model
from spacecraft_fdi.modelsim import compile_model, run_model_scenario, stream_samples
from spacecraft_fdi.modelsim.scenario import load_model_scenario, scenario_path_for
from spacecraft_fdi.resources import config_path

MODEL = config_path("models", "thermal_loop.yaml")
INTERFACE = config_path("interfaces", "thermal_loop.yaml")
SCENARIOS = config_path("scenarios", "thermal_loop")
# docs/examples.md, "Third packaged example": case -> the fault the replay must name
CASES = {"thermistor_a_bias": "f_Ta", "thermistor_b_stuck": "f_Tb", "current_drift": "f_I",
         "heater_delamination": "f_h"}
FIRST_13 = {"sensor_msgs/msg/Imu", "geometry_msgs/msg/Vector3Stamped",
            "geometry_msgs/msg/PointStamped", "geometry_msgs/msg/QuaternionStamped",
            "geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/AccelStamped",
            "geometry_msgs/msg/WrenchStamped", "sensor_msgs/msg/JointState",
            "sensor_msgs/msg/MagneticField", "sensor_msgs/msg/FluidPressure",
            "sensor_msgs/msg/Temperature", "std_msgs/msg/Float64MultiArray",
            "std_msgs/msg/Float64"}


@pytest.fixture(scope="module")
def model():
    return load_model(MODEL)


@pytest.fixture(scope="module")
def iface(model):
    return load_interface(INTERFACE, model=model)


# ---- model, interface, simulator ------------------------------------------------------------

def test_model_and_interface_fit_and_need_what_the_example_is_for(model, iface):
    assert len(model.equations) == 11 and model.faults == ("f_Ta", "f_Tb", "f_Tr", "f_I", "f_h")
    exprs = " ".join(e.expr for e in model.equations)
    assert "clip(" in exprs and "table(" in exprs and "der(T_p)" in exprs
    rates = {s.name: s.rate_hz for s in iface.streams}
    assert rates == {"plate_a": 1.0, "plate_b": 1.0, "radiator": 1.0, "heater_line": 10.0,
                     "heater_cmd": 10.0}
    types = {s.msgtype for s in iface.streams}
    assert "sensor_msgs/msg/BatteryState" in types - FIRST_13
    assert not iface.component("heater").signal          # a process fault


def test_the_simulator_integrates_the_plate_and_solves_the_radiator_loop(model):
    system = compile_model(model.restrict())
    assert system.states == ("T_p",) and set(system.loop_variables) == {"T_r", "Q_r"}
    r = run_model_scenario(MODEL, "config/scenarios/thermal_loop/nominal.yaml", duration=400.0)
    p = model.parameters
    np.testing.assert_allclose(r.truth["Q_r"], p["k_rad"] * r.truth["T_r"] ** 4, rtol=1e-11)
    assert r.truth["D"].min() == 0.0 and r.truth["D"].max() == 1.0    # saturates both ways
    # the plate stays near 20 degC: the nominal scenario starts at its duty's steady state
    assert 17.0 < float(np.min(r.signals["y_Ta"])) < float(np.max(r.signals["y_Ta"])) < 24.0


def test_streams_come_at_their_own_rates(iface):
    r = run_model_scenario(MODEL, SCENARIOS / "nominal.yaml", duration=20.0)
    out = stream_samples(r, iface)
    assert {k: len(v[0]) for k, v in out.items()} == {
        "plate_a": 20, "plate_b": 20, "radiator": 20, "heater_line": 200, "heater_cmd": 200}


def test_the_scenarios_share_the_nominal_settings():
    nominal = load_model_scenario(SCENARIOS / "nominal.yaml")
    assert nominal.faults == () and nominal.duration == 1200.0
    for case, fault in CASES.items():
        sc = load_model_scenario(scenario_path_for(MODEL, case))
        assert [f.fault for f in sc.faults] == [fault] and sc.faults[0].start == 600.0
        assert (sc.duration, sc.rate_hz, dict(sc.noise), dict(sc.inputs)) == \
            (nominal.duration, nominal.rate_hz, dict(nominal.noise), dict(nominal.inputs))


# ---- structural route -----------------------------------------------------------------------

def test_structural_analysis_figures(model):
    from spacecraft_fdi.analysis import analyze

    r = analyze(model, mode="structural", causality="mixed")
    assert len(r.arrs) == 18
    assert r.detectable == model.faults and r.undetectable == () and r.non_isolable == ()
    assert all(v == () for v in r.isolability.values())


def _mso(model: Any, name: str) -> Any:
    from spacecraft_fdi.analysis import analyze

    return next(a for a in analyze(model, mode="structural").arrs if a.id == name)


def test_the_static_and_dynamic_residuals_of_the_selection_are_generated(model):
    from spacecraft_fdi.residuals import generate_residual
    from spacecraft_fdi.selection import load_selection

    sel = load_selection(config_path("selections", "thermal_loop.yaml"))
    assert [a.id for a in sel.arrs] == ["MSO1", "MSO2", "MSO4", "MSO5", "MSO7", "MSO12"]
    r1 = generate_residual(model, _mso(model, "MSO1"))
    assert str(r1.expr) == "y_Ta - y_Tb"
    r4 = generate_residual(model, _mso(model, "MSO4"))     # current vs table(y_Ta) and clip()
    assert r4.expr.has(__import__("spacecraft_fdi.model.functions",
                                  fromlist=["Table"]).Table)


@pytest.mark.slow
def test_the_loop_mso_gets_a_residual(model):
    """MSO18 {H1 H2 H3 H4 N1 N2 N3 S4}, 18 of 18: the plate temperature comes from H2 through
    the inverse of the conductance table (decreasing: its lists reversed), the generator's
    last fallback (the table pass, residuals/generate.py 9.). On noise-free runs (the
    derivatives by central differences, not the bank's filter) it is ~0 in W nominally,
    undefined exactly while the heater is off (duty 0: G_h = I_h/(V_bus*D) is 0/0), and a
    3 W heater delamination (f_h) moves it by ~3.5 W. (The compiled bank builds it too, its
    long sums regrouped, test_residuals_cache.py; ~35 s of CPU, so not here.)"""
    import sympy as sp

    from spacecraft_fdi.model.expr import der
    from spacecraft_fdi.model.functions import Table, table_points
    from spacecraft_fdi.residuals import generate_residual, program
    from spacecraft_fdi.residuals.generate import substitute_parameters

    r = generate_residual(model, _mso(model, "MSO18"))
    (step,) = [s for s in r.steps if s.equation == "H2"]
    assert (step.variable, step.how) == ("T_p", "inverse") and isinstance(step.value, Table)
    xs, ys = table_points(step.value)
    assert list(xs) == sorted(xs) and list(ys) == sorted(ys, reverse=True)
    e = substitute_parameters(r.expr, model.parameters)
    ders = sorted(e.atoms(der), key=str)
    dsyms = [sp.Symbol(f"d__{d.args[0]}") for d in ders]
    names = list(r.known)
    f = program.build(program.from_sympy(
        "MSO18", "numpy", [*map(sp.Symbol, names), *dsyms],
        e.xreplace(dict(zip(ders, dsyms, strict=True))), cse=True))

    def run(case: str) -> tuple[Any, Any, Any]:
        sc = dataclasses.replace(load_model_scenario(scenario_path_for(MODEL, case)),
                                 noise={})
        sim = run_model_scenario(MODEL, sc, duration=900.0)
        t = np.arange(len(sim.signals["u_d"])) / sc.rate_hz
        vals = [np.asarray(sim.signals[n], float) for n in names]
        rates = [np.gradient(np.asarray(sim.signals[str(d.args[0])], float), t)
                 for d in ders]
        with np.errstate(all="ignore"):
            res = np.asarray(f(*vals, *rates), float)
        return t, np.clip(np.asarray(sim.signals["u_d"], float), 0.0, 1.0), res

    t, duty, res = run("nominal")
    assert np.array_equal(np.isfinite(res), duty > 0.0)     # undefined only with the heater off
    on = duty > 0.05
    assert np.median(np.abs(res[on])) < 0.05                 # W
    t, duty, res = run("heater_delamination")                # f_h = 3 W from 600 s
    on = duty > 0.05
    assert np.median(np.abs(res[on & (t < 600.0)])) < 0.05
    assert 2.5 < np.median(np.abs(res[on & (t > 610.0)])) < 5.0


def test_packaged_thresholds_cover_the_selection():
    from spacecraft_fdi.detection.thresholds import load_thresholds
    from spacecraft_fdi.selection import load_selection

    thr = load_thresholds(config_path("thresholds", "thermal_loop.yaml"))
    sel = load_selection(config_path("selections", "thermal_loop.yaml"))
    assert {frozenset(e.equations) for e in thr.entries} == \
        {frozenset(a.equations) for a in sel.arrs}
    assert all(math.isfinite(e.threshold) and e.threshold > 0 for e in thr.entries)


# ---- replay and report ----------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("case", [*CASES, "nominal"])
def test_replay_of_each_case(case, model):
    from spacecraft_fdi.report.model_cases_section import run_model_case

    s = run_model_case(model, case)
    if case == "nominal":
        assert s["first_alarm_time"] is None and s["fired"] == [] and s["monitor_alarms"] == []
        return
    fault = CASES[case]
    assert 600.0 < s["first_alarm_time"] <= 700.0
    if case == "heater_delamination":
        # f_h and f_Tr fire the same selected residuals (MSO7, MSO12); MSO2 stays quiet, but
        # f_Tr enters it through the radiation term (coefficient -G_s - 4 k_rad T_r^3: it
        # depends on a signal, "modulated"), which never exonerates (docs/detection.md):
        # an honest tie, both named (docs/examples.md, "Limitations")
        assert s["candidates"] == [["f_Tr"], ["f_h"]], s["candidates"]
        assert [d["faults"] for d in s["diagnoses"][:2]] == [["f_Tr"], ["f_h"]]
        assert all(d["tied"] for d in s["diagnoses"][:2])
        return
    assert s["candidates"] == [[fault]], s["candidates"]
    assert s["diagnoses"][0]["faults"] == [fault], s["diagnoses"][:3]


@pytest.mark.slow
def test_simulate_then_replay_cli_through_a_bag(tmp_path):
    """The bag path: BatteryState by the generic encoder, three 1 Hz Temperature streams."""
    pytest.importorskip("rclpy")
    bag = tmp_path / "a.mcap"
    summary = tmp_path / "a.json"
    assert main(["simulate", "--model", str(MODEL), "--scenario", "thermistor_a_bias",
                 "--duration", "800", "--out", str(bag)]) == 0
    assert main(["replay", str(bag), "--model", str(MODEL), "--json", str(summary)]) == 0
    s = json.loads(summary.read_text())
    assert s["diagnoses"][0]["faults"] == ["f_Ta"] and s["candidates"] == [["f_Ta"]]
    est = s["estimates"]["f_Ta"]
    assert est["shape"] == "bias" and abs(est["value"] - 0.3) < 0.03


@pytest.mark.slow
def test_report_of_the_example_has_its_fault_cases(tmp_path):
    assert main(["report", str(MODEL), "--out", str(tmp_path / "r"), "--cases",
                 "thermistor_a_bias", "--duration", "800", "--no-full-graph"]) == 0
    data = json.loads((tmp_path / "r" / "report.json").read_text())
    assert "Fault cases" not in data["unavailable"]
    assert data["cases"]["verdicts"] == {"thermistor_a_bias": "isolated"}


# ---- HIL over DDS ---------------------------------------------------------------------------

HIL_ONSET = 90.0
HIL_DURATION = 190.0
"""The HIL runs' fault onset and length (s): the onset ~5x the filters' warm-up (191 ticks,
19.1 s) and 100 s of run after it. Replayed offline, thermistor_a_bias fires the same
residuals (MSO1, MSO2, MSO12), names f_Ta and alarms 1.1 s after the onset at 90 s as at
150 s, and nominal stays silent: 190 s runs instead of 250 s at x20."""
RTF = 20.0          # simulated s per wall s: every stream is stamped (no receipt stamps)
CATCH_UP_S = 0.5
HIL_CASES = {"nominal": None, "thermistor_a_bias": ("thermistor_a", "f_Ta")}


def _hil_streams(iface: Any, case: str) -> dict[str, tuple[Any, Any]]:
    sc = load_model_scenario(scenario_path_for(MODEL, case))
    sc = dataclasses.replace(sc, faults=tuple(dataclasses.replace(f, start=HIL_ONSET)
                                              for f in sc.faults))
    return stream_samples(run_model_scenario(MODEL, sc, duration=HIL_DURATION), iface)


@pytest.mark.slow
@pytest.mark.ros
@pytest.mark.parametrize("case", list(HIL_CASES))
def test_hil_fdi_node_isolates_over_dds_with_two_stream_rates(case, tmp_path, ros_env, iface):
    from conftest import ROOT  # noqa: F401  (the suite's root: sets the import path)
    from diagnostic_msgs.msg import DiagnosticStatus
    from hil_tools import Listener, NodeProcess, fdi_node_args, kill_quietly, wait_matched
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from spacecraft_fdi.bag.convert import StreamCodec, time_from_ns
    from spacecraft_fdi.bag.schema import message_class

    streams = _hil_streams(iface, case)
    listener = Listener("hil_thermal_listener")
    qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
    node = listener.node
    clock = node.create_publisher(Clock, "/clock", qos)
    codecs = {s.name: StreamCodec(s) for s in iface.streams}
    pubs = {s.name: node.create_publisher(message_class(s.msgtype), s.topic, qos)
            for s in iface.streams}
    log = tmp_path / "fdi_log.mcap"
    fdi = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(log_path=log, params={
        "model": MODEL, "use_sim_time": True, "qos_depth": 200, "qos_reliability": "reliable",
        "input_timeout_s": 3.0}), env=ros_env, log=tmp_path / "fdi.log")
    try:
        wait_matched(listener, [clock, *pubs.values(), *listener.subs], 90.0,
                     what="fdi_node to match the inputs and the listener")
        instants = sorted({int(ns) for st, _v in streams.values() for ns in st})
        cursor = dict.fromkeys(streams, 0)
        due = time.monotonic()
        for k, ns in enumerate(instants):
            clock.publish(Clock(clock=time_from_ns(ns)))
            for name, (st, values) in streams.items():
                j = cursor[name]
                if j < len(st) and int(st[j]) == ns:
                    pubs[name].publish(codecs[name].encode(ns, values[j].tolist()))
                    cursor[name] = j + 1
            if k + 1 < len(instants):
                due += (instants[k + 1] - ns) * 1e-9 / RTF
            give_up = time.monotonic() + CATCH_UP_S
            t_s = ns * 1e-9 - 1.6     # the node holds a tick until the 1 Hz streams decide it
            listener.pace(due, give_up, lambda t_s=t_s: bool(listener.isolation)
                          and listener.isolation[-1]["stamp"] >= t_s)
            due = max(due, time.monotonic())
        listener.spin_until(
            lambda: bool(listener.isolation)
            and all(v == "STALE" for v in listener.isolation[-1]["streams"].values()),
            30, "fdi_node to report STALE after the last sample")
        assert fdi.stop(signal.SIGINT) == 0, fdi.text()[-3000:]
    finally:
        kill_quietly(fdi)
        listener.close()

    last_s = instants[-1] * 1e-9
    live = [r for r in listener.isolation if r["stamp"] <= last_s + 1e-9]
    assert live, f"no isolation result from fdi_node:\n{fdi.text()[-3000:]}"
    fired = sorted({rid for r in live for rid in r["fired"]})
    final = next((r for r in reversed(live) if r["candidates"]), None)
    comps = [(s.name.split("components/", 1)[1], s.level) for arr in listener.diagnostics
             for s in arr.status if "components/" in s.name]
    errors = {c for c, level in comps if level == DiagnosticStatus.ERROR}
    # the 1 Hz thermistors are held between their samples: never STALE while they publish
    stale = {s for r in live if HIL_ONSET - 50 < r["stamp"] < last_s - 5
             for s, v in r["streams"].items() if v == "STALE"}
    assert stale == set(), f"{case}: streams STALE mid-run: {sorted(stale)}"
    expected = HIL_CASES[case]
    if expected is None:
        assert fired == [] and final is None, f"nominal: fired {fired}"
        assert errors == set(), f"nominal: components in ERROR: {sorted(errors)}"
        return
    component, fault = expected
    assert final is not None, f"{case}: nothing isolated (fired {fired})"
    assert final["candidates"] == [[fault]], final["candidates"]
    first = min(r["stamp"] for r in live if r["fired"])
    assert HIL_ONSET <= first <= HIL_ONSET + 20.0, f"{case}: first alarm at {first} s"
    assert errors == {component}, f"{case}: components in ERROR: {sorted(errors)}"
    # the node's own log replays to its isolation records
    from hil_tools import log_isolation

    from spacecraft_fdi.bag.samples import replay_bag
    from spacecraft_fdi.ros.results import ResultsWriter

    results = tmp_path / "replayed.mcap"
    config = FdiConfig.for_model(Path(MODEL))
    with ResultsWriter.for_config(results, config) as writer:
        replay_bag(log, config=config, callback=writer.write)
    logged = [r for r in log_isolation(log) if r["stamp"] <= last_s + 1e-9]
    assert log_isolation(results)[:len(logged)] == logged
