# SPDX-License-Identifier: Apache-2.0
"""Hardware-in-the-loop style tests: sim_node and fdi_node as separate processes over real DDS.

The simulator runs faster than real time (x20) on shortened scenarios written in ``tmp_path``:
each packaged case with its fault onset moved to ``ONSET`` s and the run ending ``TAIL`` s later
(same targets, types, magnitudes and seed). What fdi_node publishes must equal
``spacecraft-fdi replay`` of ``spacecraft-fdi simulate`` on the same scenario and seed, and the
replay of the node's own MCAP log must reproduce the node's outputs tick by tick.

``ONSET`` = 60 s (it was 120 s) is three times the filters' warm-up (191 ticks, 19.1 s, of the
packaged pipeline), so the fault still starts on settled residuals: replayed offline, every
case fires the same residuals, names the same candidates and alarms the same 0.2-0.7 s after
the onset at 60 s as at 120 s, and nominal stays silent. ``TAIL`` is unchanged: the node and
the replay are compared over the same 80 s after the onset. A run is 140 s instead of 200 s
of two nodes at x20.
"""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import ROOT
from hil_tools import (
    Listener,
    NodeProcess,
    fdi_node_args,
    first_difference,
    kill_quietly,
    log_isolation,
)

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # processes over DDS

ONSET = 60.0        # s, fault onset in the shortened scenarios (3x the warm-up: docstring)
TAIL = 80.0         # s of run after the onset
RTF = 20.0          # simulated seconds per wall second
CASES = ["nominal", "case1", "case2", "case3", "case4", "case5"]
INPUT_TOPICS = ("/gyro", "/uv_sensor", "/wheels", "/torque_cmd")


def short_scenario(name: str, tmp_path: Path, *, onset: float = ONSET,
                   tail: float = TAIL) -> tuple[Path, int, float]:
    """Write the packaged scenario ``name`` with its onset moved to ``onset``."""
    from spacecraft_fdi.sim.scenario import shortened

    doc = shortened(yaml.safe_load((ROOT / "config" / "scenarios" / f"{name}.yaml").read_text()),
                    onset_s=onset, tail_s=tail)
    path = tmp_path / f"{name}_short.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path, int(doc["seed"]), float(doc["duration"])


def run_cli(*args: str, env: dict[str, str], timeout: float = 600.0) -> str:
    proc = subprocess.run([sys.executable, "-m", "spacecraft_fdi", *args], env=env,
                          capture_output=True, text=True, timeout=timeout, check=False)
    assert proc.returncode == 0, f"spacecraft-fdi {' '.join(args)}:\n{proc.stderr[-3000:]}"
    return proc.stdout


def replay_summary(bag: Path, tmp_path: Path, env: dict[str, str], *,
                   out: Path | None = None) -> dict[str, Any]:
    summary = tmp_path / f"{bag.stem}_summary.json"
    extra = ["--out", str(out)] if out is not None else []
    run_cli("replay", str(bag), "--json", str(summary), *extra, env=env)
    return json.loads(summary.read_text())


def simulate_bag(scenario: Path, seed: int, bag: Path) -> None:
    """What ``spacecraft-fdi simulate --scenario FILE --seed N --no-truth --out BAG`` does."""
    from spacecraft_fdi.ros.simbag import write_sim_bag
    from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config

    write_sim_bag(bag, Simulator(load_sim_config(), load_scenario(scenario), seed=seed,
                                 truth=False))


def replay(bag: Path, *, out: Path | None = None) -> dict[str, Any]:
    """What ``spacecraft-fdi replay BAG [--out RESULTS]`` does with its default options."""
    from spacecraft_fdi.bag.samples import replay_bag
    from spacecraft_fdi.fdi.core import FdiConfig
    from spacecraft_fdi.ros.results import ResultsWriter

    config = FdiConfig.default()
    if out is None:
        return replay_bag(bag, config=config).summary
    with ResultsWriter.for_config(out, config) as writer:
        return replay_bag(bag, config=config, callback=writer.write).summary


def node_result(log: Path) -> tuple[list[dict[str, Any]], list[str], list[list[str]],
                                    list[int]]:
    """The node's evaluated isolation records up to its last input, fired set, final
    candidates, and each record's index among the log's outputs.

    Left out are the *status* outputs of the node's input-silence timer
    (``FdiCore.stale_check``): when the inputs pause for ``input_timeout_s`` of wall time (a
    loaded machine can stall the simulator that long), the node says which streams are silent
    for a tick ahead of the last one it evaluated, and evaluates that tick when the data comes.
    A replay makes none (by design: a wall-clock timer no recording reproduces), so the
    comparison is over the evaluated ticks: a record is a status output when a later record's
    stamp does not exceed its own (the evaluated ticks' stamps only increase)."""
    from spacecraft_fdi.bag import read_bag

    last_input = max(m.message.header.stamp.sec + m.message.header.stamp.nanosec * 1e-9
                     for m in read_bag(log, topics=INPUT_TOPICS))
    from spacecraft_fdi.analysis.result import equation_sort_key

    outputs = log_isolation(log)
    keep: list[int] = []
    low = math.inf
    for k in range(len(outputs) - 1, -1, -1):
        if outputs[k]["stamp"] < low:
            low = outputs[k]["stamp"]
            if low <= last_input + 1e-9:
                keep.append(k)
    keep.reverse()
    records = [outputs[k] for k in keep]
    fired = sorted({rid for r in records for rid in r["fired"]}, key=equation_sort_key)
    # as replay's summary: the candidates of the last alarm episode
    final = next((r["candidates"] for r in reversed(records) if r["candidates"]), [])
    return records, fired, final, keep


def residual_arrays(path: Path) -> list[list[float]]:
    from spacecraft_fdi.bag import read_bag

    return [list(m.message.data) for m in read_bag(path, topics=["/fdi/residuals"])]


def same_floats(a: list[float], b: list[float]) -> bool:
    return len(a) == len(b) and all((math.isnan(x) and math.isnan(y)) or x == y
                                    for x, y in zip(a, b))


def start_pair(tmp_path: Path, env: dict[str, str], listener: Listener, scenario: Path,
               seed: int, duration: float, *, use_sim_time: bool = False, reliable: bool = False,
               tag: str = "") -> tuple[NodeProcess, NodeProcess, Path]:
    """fdi_node (logging) and sim_node; ``reliable``: reliable QoS on the sensor topics at both
    ends (a reliable subscription does not match a best-effort publisher), so no sample is
    lost under load and the live result is exactly the replay's."""
    log = tmp_path / f"fdi_log{tag}.mcap"
    fdi = NodeProcess("spacecraft_fdi.ros.fdi_node", fdi_node_args(log_path=log, params={
        "qos_depth": 200, "input_timeout_s": 2.0, "use_sim_time": use_sim_time,
        "qos_reliability": "reliable" if reliable else "best_effort"}),
        env=env, log=tmp_path / f"fdi{tag}.log")
    sim = start_sim(tmp_path, env, scenario, seed, duration, reliable=reliable, tag=tag)
    return fdi, sim, log


def start_sim(tmp_path: Path, env: dict[str, str], scenario: Path, seed: int, duration: float,
              *, reliable: bool = False, tag: str = "") -> NodeProcess:
    return NodeProcess("spacecraft_fdi.ros.sim_node", [
        "-p", f"scenario:={scenario}", "-p", f"seed:={seed}", "-p", f"duration:={duration}",
        "-p", f"real_time_factor:={RTF}", "-p", "wait_for_subscribers:=1",
        "-p", "wait_timeout:=90.0", "-p", "publish_truth:=false", "-p", "qos_depth:=200",
        "-p", f"qos_reliability:={'reliable' if reliable else 'best_effort'}"],
        env=env, log=tmp_path / f"sim{tag}.log")


@pytest.fixture
def listener():
    node = Listener("hil_listener")
    yield node
    node.close()


def all_stale(record: dict[str, Any]) -> bool:
    return all(v == "STALE" for v in record["streams"].values())


@pytest.mark.parametrize("case", CASES)
def test_node_equals_replay(case, tmp_path, ros_env, listener):
    scenario, seed, duration = short_scenario(case, tmp_path)
    fdi, sim, log = start_pair(tmp_path, ros_env, listener, scenario, seed, duration,
                               use_sim_time=case == "case3", reliable=True)
    try:
        assert sim.wait(timeout=duration / RTF + 120) == 0, sim.text()[-3000:]
        # the node has seen the end of the inputs when it reports every stream STALE
        listener.spin_until(lambda: bool(listener.isolation) and all_stale(listener.isolation[-1]),
                            30, "fdi_node to report STALE after the simulator ended")
        assert fdi.stop(signal.SIGINT) == 0, fdi.text()[-3000:]
    finally:
        kill_quietly(fdi, sim)

    records, fired, candidates, kept = node_result(log)
    assert records, "fdi_node published no isolation result"

    # the same scenario and seed simulated offline and replayed (in this process: the code
    # `spacecraft-fdi simulate` and `spacecraft-fdi replay` run; test_replay_cli_out runs them)
    bag = tmp_path / f"{case}.mcap"
    simulate_bag(scenario, seed, bag)
    reference = replay(bag)
    assert fired == reference["fired"], f"{case}: node fired {fired}, replay {reference}"
    assert candidates == reference["candidates"], f"{case}: node {candidates}, replay {reference}"
    if case == "nominal":
        assert fired == [] and candidates == []
    else:
        assert fired, f"{case}: nothing fired within {TAIL} s of the onset"

    # replaying the node's own log reproduces what it published, tick by tick
    results = tmp_path / f"{case}_results.mcap"
    replay(log, out=results)
    replayed = log_isolation(results)
    assert replayed[:len(records)] == records, first_difference(records, replayed)
    node_all = residual_arrays(log)
    node_res = [node_all[k] for k in kept]
    rep_res = residual_arrays(results)[:len(records)]
    assert all(same_floats(a, b) for a, b in zip(node_res, rep_res))


def test_sim_restart_stale_then_recovery(tmp_path, ros_env, listener):
    scenario, seed, duration = short_scenario("nominal", tmp_path, tail=400.0)
    fdi, sim, _log = start_pair(tmp_path, ros_env, listener, scenario, seed, duration)
    sim2 = None
    try:
        listener.spin_until(lambda: any(r["stamp"] >= 10.0 and not all_stale(r)
                                        for r in listener.isolation), 90,
                            "fdi_node outputs from the first simulator run")
        gyro_diag = "fdi_node: streams/gyro"
        from diagnostic_msgs.msg import DiagnosticStatus

        # diagnostic_updater's FrequencyStatus / TimeStampStatus keys (fdi/streamhealth.py),
        # on the node's clock: wall time here (no use_sim_time), and sim_node runs at x RTF, so
        # the gyro's 10 Hz arrive at up to 10 * RTF Hz of wall time: "too high" for its
        # declared 10 Hz. (Waiting for "Desired frequency met" passed only on a window of the
        # start-up ramp that happened to hold ~10 Hz: flaky.)
        def too_high(st) -> bool:
            kv = {v.key: v.value for v in st.values}
            return kv.get("frequency_status") == "Frequency too high." and \
                float(kv["Actual frequency (Hz)"]) > 11.0
        listener.spin_until(lambda: any(too_high(st) for st in listener.statuses(gyro_diag)),
                            60, f"the gyro stream's frequency status at x{RTF:g} its 10 Hz")
        kv = {v.key: v.value for v in listener.statuses(gyro_diag)[-1].values}
        assert kv["Target frequency (Hz)"] == "10.000000", kv
        assert {"Events in window", "Actual frequency (Hz)", "timestamp_status",
                "Latest timestamp delay:", "Late diagnostic update count:"} <= set(kv), kv
        sim.send(signal.SIGKILL)
        sim.wait(20)

        listener.spin_until(lambda: any(s.level == DiagnosticStatus.STALE
                                        for s in listener.statuses(gyro_diag)), 30,
                            "STALE on /diagnostics after the simulator was killed")
        comp = listener.statuses("fdi_node: components/gyro1")
        assert comp and comp[-1].level == DiagnosticStatus.STALE
        n_before = len(listener.isolation)
        sim2 = start_sim(tmp_path, ros_env, scenario, seed, duration, tag="_2")
        listener.spin_until(lambda: any(r["stamp"] >= 10.0 and not all_stale(r)
                                        and all(v == "OK" for v in r["streams"].values())
                                        for r in listener.isolation[n_before:]), 90,
                            "fdi_node to recover on the restarted simulator")
        assert fdi.alive()
        listener.spin_until(lambda: int(listener.node_counters().get("resets", "0")) >= 1, 30,
                            "the node to report the time reset")
        ok = listener.statuses(gyro_diag)
        assert ok[-1].level == DiagnosticStatus.OK
        sim2.send(signal.SIGINT)
        assert sim2.wait(30) == 0
        assert fdi.stop(signal.SIGTERM) == 0, fdi.text()[-3000:]
    finally:
        kill_quietly(fdi, sim, *([sim2] if sim2 else []))
    assert "FDI state reset" in fdi.text()


def test_replay_cli_out_holds_the_node_topics(tmp_path, ros_env):
    """``spacecraft-fdi simulate`` + ``replay --json --out``: RESULTS.mcap has the node's topics
    and the summary equals the in-process replay used above."""
    from spacecraft_fdi.bag import bag_topics

    scenario, seed, _duration = short_scenario("case1", tmp_path, onset=30.0, tail=30.0)
    bag = tmp_path / "case1.mcap"
    run_cli("simulate", "--scenario", str(scenario), "--seed", str(seed), "--out", str(bag),
            env=ros_env)
    results = tmp_path / "results.mcap"
    summary = replay_summary(bag, tmp_path, ros_env, out=results)
    topics = bag_topics(results)
    assert {t: n for t, (_ty, n) in topics.items()}["/fdi/isolation"] == summary["ticks"]
    assert topics["/diagnostics"][0] == "diagnostic_msgs/msg/DiagnosticArray"
    assert topics["/fdi/residuals"][0] == "std_msgs/msg/Float64MultiArray"
    assert {"/fdi/states", "/fdi/flags", "/fdi/thresholds"} <= set(topics)
    mine = replay(bag)
    assert (mine["fired"], mine["candidates"]) == (summary["fired"], summary["candidates"])


def test_reset_service_clears_the_episode_and_the_log_replays_it(tmp_path, ros_env, listener):
    """Issue 25: ``fdi/reset`` (std_srvs/srv/Trigger) clears latched states and the episode of
    a fault that has ended; the command is published and logged on /fdi/commands, and the
    replay of the MCAP log clears at the same place, ending with the node's result."""
    import time

    from std_srvs.srv import Trigger

    from spacecraft_fdi.bag import read_bag
    from spacecraft_fdi.fdi.replay import COMMANDS_TOPIC

    scenario = tmp_path / "uv_blip.yaml"     # a UV x bias for 10 s, then nominal again
    scenario.write_text("duration: 600.0\nseed: 21\nfaults:\n  - {target: uv_x, type: bias, "
                        "start: 60.0, end: 70.0, magnitude: 5.0e-3}\n", encoding="utf-8")
    fdi, sim, log = start_pair(tmp_path, ros_env, listener, scenario, 21, 600.0,
                               use_sim_time=True, reliable=True)
    client = listener.node.create_client(Trigger, "/fdi/reset")
    try:
        listener.spin_until(lambda: any(r["stamp"] >= 90.0 and r["candidates"]
                                        for r in listener.isolation), 120,
                            "the episode of the UV bias, still open after it ended")
        listener.spin_until(client.service_is_ready, 60, "the fdi/reset service")
        reply = None
        # a request right after discovery can be lost (DDS race): asked again, so the node
        # may execute more than one reset (each is logged; the replay repeats each)
        for _attempt in range(4):
            future = client.call_async(Trigger.Request())
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline and not future.done():
                listener.spin(0.05)
            if future.done():
                reply = future.result()
                break
            client.remove_pending_request(future)
        assert reply is not None and reply.success, reply
        cleared = re.search(r"after the sample stamped ([0-9.]+) s", reply.message)
        assert cleared, reply.message
        after_s = float(cleared.group(1)) + 10.0
        # outputs stamped 10 s after the reset: by stamp, not by count (on a loaded machine the
        # listener still holds a backlog of outputs from before the reset when the reply comes)
        listener.spin_until(lambda: bool(listener.isolation)
                            and listener.isolation[-1]["stamp"] >= after_s, 60,
                            "outputs 10 s after the reset")
        assert not listener.isolation[-1]["candidates"]
        assert listener.isolation[-1]["episode_start"] is None
        # the reset and 10 s of its aftermath are what is checked (here and in the log's
        # replay below): the simulator is stopped there rather than run to its end (600 s,
        # a margin for a late service discovery on a loaded machine, not needed once the
        # reset is done; some 25 s of wall time and two nodes' CPU at x20)
        sim.send(signal.SIGINT)
        assert sim.wait(30) == 0, sim.text()[-3000:]
        listener.spin(1.0)
        assert fdi.stop(signal.SIGINT) == 0
    finally:
        kill_quietly(fdi, sim)
    commands = list(read_bag(log, topics=[COMMANDS_TOPIC]))
    assert commands and all('"command":"reset"' in c.message.data for c in commands)
    summary = replay_summary(log, tmp_path, ros_env)
    assert summary["stats"]["detection_resets"] == len(commands)
    assert summary["episodes"][0]["first_candidates"]       # the episode before the reset
    # the replay clears where the node did: its outputs' candidates equal the node's (its
    # logged isolation), tick by tick, before and after the reset
    from spacecraft_fdi.bag.samples import replay_bag
    from spacecraft_fdi.contract import FdiConfig

    node = {round(r["stamp"], 3): r["candidates"] for r in log_isolation(log)}
    result = replay_bag(log, config=FdiConfig.default())
    pairs = [(node[round(o.stamp_s, 3)], [sorted(g) for g in o.candidates])
             for o in result.outputs if round(o.stamp_s, 3) in node]
    assert len(pairs) > 0.9 * len(node)
    assert all(a == b for a, b in pairs), next((a, b) for a, b in pairs if a != b)
    assert any(a for a, _b in pairs) and not pairs[-1][0]  # an episode, then cleared
