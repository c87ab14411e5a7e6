# SPDX-License-Identifier: Apache-2.0
"""HIL over DDS for the second packaged example (four skewed gyros + star tracker,
docs/examples.md): ``fdi_node`` as its own process, run for the example's model only
(``-p model:=config/models/skewed_gyros.yaml``: interface, selection and thresholds found beside
it), fed by this test process publishing a simulated fault case on the interface's topics.

The publisher plays the hardware: ``spacecraft_fdi.modelsim`` simulates the packaged scenario,
each stream's samples are encoded by the interface's own :class:`StreamCodec` and published,
reliable, on ``/gyro_bus`` (``std_msgs/Float64MultiArray``, no header), ``/star_tracker``
(``QuaternionStamped``) and ``/torque_cmd`` (``WrenchStamped``), ``RTF`` times faster than real
time. The gyro bus has no stamp: the node stamps it with its clock at arrival (``stamp:
receipt``). The node therefore runs on ``use_sim_time`` and this test publishes ``/clock``
before each sample instant's messages, so the receipt stamps land on the simulated time line
of the headed streams (at worst one sample period late, when the node takes a gyro message
before the clock message that preceded it: the FDI result must not depend on it). The
publisher also waits, up to ``CATCH_UP_S`` per instant, for the node's output of the instant
it just published before it advances the clock: on a loaded machine a node running behind
would otherwise take gyro messages after later clock messages, stamp them several periods
late, and the misaligned bus residuals would name the star tracker too (seen under a parallel
benchmark). Real hardware should publish a stamped type (docs/examples.md).

Asserted: the node detects the injected unit's fault and isolates it (``/fdi/isolation`` and
``/diagnostics`` ``fdi_node: components/<name>``), nominal raises nothing, and the replay of
the node's own MCAP log (the gyro bus at its log time = its receipt stamp) gives exactly the
node's live outputs, tick by tick (the probe's check, test/hil/test_hil_fdi.py).
"""

from __future__ import annotations

import math
import signal
import time
from pathlib import Path
from typing import Any

import pytest
from conftest import ROOT
from hil_tools import (
    Listener,
    NodeProcess,
    fdi_node_args,
    kill_quietly,
    log_isolation,
    wait_matched,
)

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # processes over DDS

MODEL = ROOT / "config" / "models" / "skewed_gyros.yaml"
SCENARIOS = ROOT / "config" / "scenarios" / "skewed_gyros"
RTF = 10.0          # simulated seconds per wall second (receipt stamps: see docs/examples.md)
CATCH_UP_S = 0.5    # s of wall time the publisher waits per instant for the node's output
ONSET = 75.0        # s: the packaged cases' onset (150 s) moved here, as test_hil_fdi.py does
DURATION = 125.0    # s simulated: 50 s after the onset, as before; detection within 5 s
"""The fault onset: ~4x the filters' warm-up (191 ticks, 19.1 s), so the fault still starts
on settled residuals. Replayed offline, each case fires the same residuals, names the same
candidate and alarms as soon after the onset at 75 s as at the packaged 150 s (gyro_a_bias
1.1-1.2 s, act_y_bias 2.3-2.6 s), nominal stays silent; a run is 125 s instead of 200 s of
publishing at x10 (12 s less wall time and CPU per case)."""
# case -> (component the node must name, its fault)
CASES = {"nominal": None, "gyro_a_bias": ("gyro_a", "f_g1"), "act_y_bias": ("act_y", "f_ay")}


def _simulated(case: str) -> tuple[Any, dict[str, tuple[Any, Any]]]:
    """The packaged case with its fault onset moved to :data:`ONSET`, :data:`DURATION` s."""
    import dataclasses

    from spacecraft_fdi.interface import load_interface
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.modelsim import run_model_scenario, stream_samples
    from spacecraft_fdi.modelsim.scenario import load_model_scenario

    iface = load_interface(ROOT / "config" / "interfaces" / "skewed_gyros.yaml",
                           model=load_model(MODEL))
    sc = load_model_scenario(SCENARIOS / f"{case}.yaml")
    sc = dataclasses.replace(sc, faults=tuple(dataclasses.replace(f, start=ONSET)
                                              for f in sc.faults))
    result = run_model_scenario(MODEL, sc, duration=DURATION)
    return iface, stream_samples(result, iface)


class Hardware:
    """Publishers of the interface's streams and ``/clock`` on the listener's node."""

    def __init__(self, listener: Listener, iface: Any) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        from spacecraft_fdi.bag.convert import StreamCodec
        from spacecraft_fdi.bag.schema import message_class

        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        node = listener.node
        self.clock = node.create_publisher(Clock, "/clock", qos)
        self.codecs = {s.name: StreamCodec(s) for s in iface.streams}
        self.pubs = {s.name: node.create_publisher(message_class(s.msgtype), s.topic, qos)
                     for s in iface.streams}
        self._clock_cls = Clock

    def publishers(self) -> list[Any]:
        return [self.clock, *self.pubs.values()]

    def play(self, listener: Listener, streams: dict[str, tuple[Any, Any]]) -> None:
        """Publish every sample instant (``/clock`` first, then each stream) at ``RTF`` at
        most, the next one only once the node has output this one's tick (or ``CATCH_UP_S``
        has passed)."""
        from spacecraft_fdi.bag.convert import time_from_ns

        names = list(streams)
        stamps = streams[names[0]][0]
        due = time.monotonic()
        for k, ns in enumerate(stamps):
            self.clock.publish(self._clock_cls(clock=time_from_ns(int(ns))))
            for name in names:
                st, values = streams[name]
                assert int(st[k]) == int(ns)
                self.pubs[name].publish(self.codecs[name].encode(int(ns), values[k].tolist()))
            if k + 1 < len(stamps):
                due += (int(stamps[k + 1]) - int(ns)) * 1e-9 / RTF
            give_up = time.monotonic() + CATCH_UP_S
            t_s = int(ns) * 1e-9 - 1e-9
            # pace at RTF while collecting the node's outputs
            listener.pace(due, give_up, lambda t_s=t_s: bool(listener.isolation)
                          and listener.isolation[-1]["stamp"] >= t_s)
            due = max(due, time.monotonic())   # a wait for the node delays what follows


@pytest.fixture
def listener():
    node = Listener("hil_skewed_listener")
    yield node
    node.close()


def _replay_log(log: Path, results: Path) -> dict[str, Any]:
    """``spacecraft-fdi replay LOG --model M --out RESULTS`` (in process)."""
    from spacecraft_fdi.bag.samples import replay_bag
    from spacecraft_fdi.contract import FdiConfig
    from spacecraft_fdi.ros.results import ResultsWriter

    config = FdiConfig.for_model(MODEL)
    with ResultsWriter.for_config(results, config) as writer:
        return replay_bag(log, config=config, callback=writer.write).summary


def _residuals(path: Path) -> list[list[float]]:
    from spacecraft_fdi.bag import read_bag

    return [list(m.message.data) for m in read_bag(path, topics=["/fdi/residuals"])]


def _same(a: list[float], b: list[float]) -> bool:
    return len(a) == len(b) and all((math.isnan(x) and math.isnan(y)) or x == y
                                    for x, y in zip(a, b))


@pytest.mark.parametrize("case", list(CASES))
def test_node_isolates_the_injected_unit_and_its_log_replays_to_its_outputs(
        case, tmp_path, ros_env, listener):
    iface, streams = _simulated(case)
    hw = Hardware(listener, iface)
    log = tmp_path / "fdi_log.mcap"
    fdi = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(log_path=log, params={
        "model": MODEL, "use_sim_time": True, "qos_depth": 200, "qos_reliability": "reliable",
        "input_timeout_s": 2.0}), env=ros_env, log=tmp_path / "fdi.log")
    last_s = float(streams["gyro_bus"][0][-1]) * 1e-9
    try:
        # every input publisher matched by the node's subscriptions (/clock included), and the
        # node's outputs by the listener's, before the first sample
        wait_matched(listener, [*hw.publishers(), *listener.subs], 90.0,
                     what="fdi_node to match the inputs and the listener")
        hw.play(listener, streams)
        listener.spin_until(
            lambda: bool(listener.isolation)
            and all(v == "STALE" for v in listener.isolation[-1]["streams"].values()),
            30, "fdi_node to report STALE after the last sample")
        assert fdi.stop(signal.SIGINT) == 0, fdi.text()[-3000:]
    finally:
        kill_quietly(fdi)

    live = [r for r in listener.isolation if r["stamp"] <= last_s + 1e-9]
    assert live, f"no isolation result from fdi_node:\n{fdi.text()[-3000:]}"
    fired = sorted({rid for r in live for rid in r["fired"]})
    final = next((r for r in reversed(live) if r["candidates"]), None)
    from diagnostic_msgs.msg import DiagnosticStatus

    # (component, level) of every /diagnostics component status received
    comps = [(s.name.split("components/", 1)[1], s.level) for arr in listener.diagnostics
             for s in arr.status if "components/" in s.name]
    assert {c for c, _ in comps} == {c.name for c in iface.components}
    # ERROR: a component suspected (STALE/WARN also occur: warm-up, the end of the inputs)
    errors = {c for c, level in comps if level == DiagnosticStatus.ERROR}
    expected = CASES[case]
    if expected is None:
        assert fired == [] and final is None, f"nominal: fired {fired}"
        assert errors == set(), f"nominal: components in ERROR: {sorted(errors)}"
    else:
        component, fault = expected
        assert final is not None, f"{case}: nothing isolated (fired {fired})"
        assert final["candidates"] == [[fault]], f"{case}: {final['candidates']}"
        assert final["diagnoses"][0]["faults"] == [fault]
        first = min(r["stamp"] for r in live if r["fired"])
        assert ONSET <= first <= ONSET + 10.0, f"{case}: first alarm at {first} s"
        # /diagnostics names the unit: its component status goes to ERROR, no other's does
        assert errors == {component}, f"{case}: components in ERROR: {sorted(errors)}"

    # the node's log replayed offline: exactly its live outputs, tick by tick
    from spacecraft_fdi.bag import read_bag

    gyro_log_times = [m.log_time_ns for m in read_bag(log, topics=["/gyro_bus"])]
    assert len(gyro_log_times) == len(streams["gyro_bus"][0])   # reliable: no sample lost
    lag = [lt - int(ns) for lt, ns in zip(gyro_log_times, streams["gyro_bus"][0])]
    # receipt stamp - sample time: the node clock is the newest /clock it has taken, so a gyro
    # message waiting in the queue while later /clock messages are taken gets a later stamp
    # (never an earlier one than the previous sample instant's)
    assert min(lag) >= -100_000_000, f"{case}: receipt stamp before the sample: {min(lag)} ns"
    print(f"\n{case}: gyro bus receipt stamp - sample time: {lag.count(0)} of {len(lag)} "
          f"exact, {sum(d < 0 for d in lag)} one sample early, {sum(d > 0 for d in lag)} "
          f"late (max {max(lag) * 1e-9:.1f} s)")
    results = tmp_path / "replayed.mcap"
    _replay_log(log, results)
    logged = [r for r in log_isolation(log) if r["stamp"] <= last_s + 1e-9]
    replayed = log_isolation(results)
    # what the listener received is what the node logged (a KEEP_LAST output queue may drop
    # a record under load: the log is the node's complete output)
    by_stamp = {r["stamp"]: r for r in logged}
    assert all(by_stamp.get(r["stamp"]) == r for r in live), f"{case}: live != logged"
    print(f"{case}: {len(live)} of {len(logged)} logged isolation records received live")
    assert replayed[:len(logged)] == logged
    node_res = _residuals(log)[:len(logged)]
    rep_res = _residuals(results)[:len(logged)]
    assert len(node_res) == len(logged)
    assert all(_same(a, b) for a, b in zip(node_res, rep_res))
