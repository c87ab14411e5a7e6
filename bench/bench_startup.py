# SPDX-License-Identifier: Apache-2.0
"""Start-up, replay, memory and latency of the online side, with and without the residual
cache (issue 15; spacecraft_fdi/residuals/cache.py), all measured in one run.

* fdi_node start-up: from ``Popen`` of ``python -m spacecraft_fdi.ros.fdi_node`` (packaged
  configuration) to *ready*: this process's publishers on the four input topics and its
  subscriptions to ``/fdi/flags``, ``/fdi/isolation`` matched (the node subscribes once its
  core, residuals included, is built). Three cache states: ``off``
  (``SPACECRAFT_FDI_CACHE=off``: sympy derives everything, the pre-cache behaviour), ``cold``
  (an empty cache directory, filled by this start) and ``warm`` (the same directory again).
  Goal: warm <= 1.5 s. Two readings of each start: *ready* as the node itself reports it
  (the time stamp of its ``active:`` log line, written once its subscriptions exist: process
  start to "subscribed, residuals built") and *matched* (this process sees the node's
  endpoints: adds Fast DDS discovery). The baseline, started interleaved with the warm
  starts, is a bare rclpy process with the same endpoints and nothing else
  (``--bare-peer``): discovery costs it what it costs the node, so the node's share of
  *matched* is the difference of the medians.
* fdi_node resident memory: ``VmRSS`` (and ``VmHWM``) from ``/proc/<pid>/status`` after ready,
  and again after the latency run. Goal: <= 100 MB.
* replay: ``spacecraft-fdi simulate --scenario case3 --out X.mcap`` (2000 s), then
  ``spacecraft-fdi replay X.mcap`` end to end (process start to exit), per cache state.
  Goal: warm <= 2 s.
* latency (warm node): bench/bench_node.py's method, the node against a bare rclpy ping-pong
  in interleaved blocks of the same run. Goal: the node adds <= 0.25 ms median and <= 1 ms p99.

Usage: ``python bench/bench_startup.py [--repeat N] [--samples N] [--no-write]``
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_node import Bench, _env
from results import write_section

HEADING = "## bench/bench_startup.py: start-up, replay, memory and latency (residual cache)"
ENV_VAR = "SPACECRAFT_FDI_CACHE"


def _status(pid: int) -> dict[str, float]:
    """VmRSS and VmHWM of ``pid`` (MB)."""
    out = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, rest = line.partition(":")
        if key in ("VmRSS", "VmHWM"):
            out[key] = int(rest.split()[0]) / 1024.0
    return out


def why_replay(rep: dict[str, list[float]], split: dict[str, tuple[float, float]]) -> list[str]:
    """The paragraph on the replay figure, from this run's numbers (empty when it is met)."""
    warm = statistics.median(rep["warm"])
    if warm <= 2.0 or "warm" not in split:
        return []
    read, run = split["warm"]
    rest = max(warm - read - run, 0.0)
    per_tick = run / 20000 * 1e6
    budget = (2.0 - rest - read) / 20000 * 1e6
    return [
        f"Why the replay misses 2 s: warm, {rest:.2f} s go to process start and imports, "
        f"{read:.2f} s to reading the bag (80 000 sensor messages of 142 000) and {run:.2f} s "
        "to the core. The default stream engine is the node's code path: one `FdiCore.ingest` "
        f"per sample (80 000) and one Python tick per 0.1 s (20 000 ticks, {per_tick:.0f} us "
        "each here: alignment, 8 channel monitors, residual filters, detector, sequential "
        f"tests, isolation, output); 2 s needs the tick at <= {budget:.0f} us. Check that "
        "the native kernels are built (docs/ARCHITECTURE.md, Native kernels: without them the "
        "Python twins run: 2.7 s against 1.7 s on 2026-12-22).",
    ]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _matched(bench: Bench) -> bool:
    return all(p.get_subscription_count() for p in bench.pubs.values()) \
        and all(s.get_publisher_count() for s in bench.subs[:2])


def _unmatched(bench: Bench) -> bool:
    return not any(p.get_subscription_count() for p in bench.pubs.values()) \
        and not any(s.get_publisher_count() for s in bench.subs[:2])


NODE = [sys.executable, "-m", "spacecraft_fdi.ros.fdi_node", "--ros-args",
        "-p", "qos_depth:=1000", "-p", "input_timeout_s:=5.0"]
BARE = [sys.executable, __file__, "--bare-peer"]
_ACTIVE = re.compile(r"\[(\d+\.\d+)\] \[[^\]]*\]: active:")


def start_node(bench: Bench, env: dict[str, str], log: Path,
               cmd: list[str] = NODE) -> tuple[subprocess.Popen, float, float]:
    """Start fdi_node (or ``cmd``); return (process, s from Popen to matched, s from Popen to
    the ``active:`` line of its log: NaN when it writes none)."""
    if not bench.spin_until(lambda: _unmatched(bench), 30):
        sys.exit("bench_startup: a previous fdi_node is still matched after 30 s")
    t0_wall = time.time()
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=open(log, "wb"), stderr=subprocess.STDOUT)
    if not bench.spin_until(lambda: _matched(bench) or proc.poll() is not None, 120):
        _stop(proc)
        sys.exit(f"bench_startup: {cmd[1:3]} not ready in 120 s (log {log})")
    if proc.poll() is not None:
        sys.exit(f"bench_startup: {cmd[1:3]} exited with {proc.returncode} (log {log})")
    matched = time.perf_counter() - t0
    active = float("nan")
    for _ in range(100):     # the log line is written before the endpoints can match
        m = _ACTIVE.search(log.read_text(errors="replace"))
        if m or cmd is not NODE:
            break
        time.sleep(0.01)
    if m:
        active = float(m.group(1)) - t0_wall
    return proc, matched, active


def bare_peer() -> None:
    """The baseline of the start-up figure: a bare rclpy process with fdi_node's endpoints
    that the benchmark waits for (the four input subscriptions, sensor-data QoS; the
    ``/fdi/flags`` and ``/fdi/isolation`` publishers), spinning until SIGINT."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray  # noqa: F401 - as the node imports it
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Int32MultiArray, String

    rclpy.init()
    node = rclpy.create_node("bare_peer")
    for topic, cls in (("/gyro", Imu), ("/uv_sensor", Vector3Stamped), ("/wheels", JointState),
                       ("/torque_cmd", Vector3Stamped)):
        node.create_subscription(cls, topic, lambda _m: None, qos_profile_sensor_data)
    node.create_publisher(Int32MultiArray, "/fdi/flags", 10)
    node.create_publisher(String, "/fdi/isolation", 10)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


SPLIT: dict[str, tuple[float, float]] = {}
"""Cache state -> the replay's own (read s, run s) of its last run."""


def timed(cmd: list[str], env: dict[str, str], state: str) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, check=True, stdout=subprocess.PIPE, text=True)
    dt = time.perf_counter() - t0
    m = re.search(r"read ([0-9.]+) s, run ([0-9.]+) s", r.stdout)
    if m:
        SPLIT[state] = (float(m.group(1)), float(m.group(2)))
    return dt


def latency(bench: Bench, samples: int, tmp: Path, env: dict[str, str]) -> dict[str, tuple]:
    echo = subprocess.Popen([sys.executable, str(Path(__file__).with_name("bench_node.py")),
                             "--echo"], env=env, stdout=open(tmp / "echo.log", "wb"),
                            stderr=subprocess.STDOUT)
    try:
        if not bench.spin_until(lambda: bench.ping.get_subscription_count() > 0
                                and bench.subs[2].get_publisher_count() > 0, 60):
            sys.exit("bench_startup: ping-pong peer not matched in 60 s")
        bench.latency_fdi(0, 30)
        bench.latency_pingpong(0, 30)
        fdi_lat, pp_lat = [], []
        k = 30
        for _block in range(3):
            fdi_lat += bench.latency_fdi(k, samples)
            k += samples
            pp_lat += bench.latency_pingpong(k, samples)
            k += samples
    finally:
        _stop(echo)

    def q(v: list[float], p: float) -> float:
        return v[min(len(v) - 1, int(p * len(v)))]

    out = {}
    for name, vals in (("flags", [x[0] for x in fdi_lat]), ("isolation", [x[1] for x in fdi_lat]),
                       ("pingpong", pp_lat)):
        v = sorted(x * 1e3 for x in vals)
        out[name] = (statistics.median(v), q(v, 0.99), len(v))
    return out


def core_tick_us(env: dict[str, str]) -> tuple[float, float]:
    """Median and p99 (us) of the in-process FdiCore ingest that completes a tick (no ROS):
    the core's share of the node's latency."""
    code = (
        "import statistics, time\n"
        "from spacecraft_fdi.fdi import FdiConfig, FdiCore\n"
        "from spacecraft_fdi.fdi.batch import interleave\n"
        "from spacecraft_fdi.fdi.calibration import simulate_streams\n"
        "streams, _ = simulate_streams('case3', duration=300.0)\n"
        "core = FdiCore(FdiConfig.default())\n"
        "tick = []\n"
        "for s, t, v in interleave(streams):\n"
        "    t0 = time.perf_counter()\n"
        "    out = core.ingest(s, t, v)\n"
        "    if out:\n"
        "        tick.append(time.perf_counter() - t0)\n"
        "tick.sort()\n"
        "print(statistics.median(tick) * 1e6, tick[int(0.99 * len(tick))] * 1e6)\n")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       check=True)
    med, p99 = (float(v) for v in r.stdout.split())
    return med, p99


def import_times(env: dict[str, str]) -> list[tuple[str, float]]:
    """Cumulative import time (ms) of fdi_node's direct imports, from ``-X importtime``."""
    r = subprocess.run([sys.executable, "-X", "importtime", "-c",
                        "import spacecraft_fdi.ros.fdi_node"], env=env, capture_output=True,
                       text=True, check=True)
    tops: dict[str, float] = {}
    for line in r.stderr.splitlines():
        m = re.match(r"import time:\s+\d+ \|\s+(\d+) \|( *)(\S+)", line)
        if m and len(m.group(2)) <= 3:
            tops[m.group(3)] = int(m.group(1)) / 1000.0
    return sorted(tops.items(), key=lambda kv: -kv[1])[:10]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="warm starts/replays measured")
    parser.add_argument("--samples", type=int, default=200, help="latency samples per block")
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    parser.add_argument("--bare-peer", action="store_true",
                        help="be the bare rclpy baseline of the start-up figure (internal)")
    args = parser.parse_args()
    if args.bare_peer:
        bare_peer()
        return
    load0 = os.getloadavg()[0]
    env = _env()
    tmp = Path(tempfile.mkdtemp(prefix="bench_startup_"))
    cache = tmp / "cache"
    envs = {"off": {**env, ENV_VAR: "off"}, "cold": {**env, ENV_VAR: str(cache)},
            "warm": {**env, ENV_VAR: str(cache)}}
    bag = tmp / "case3.mcap"
    subprocess.run([sys.executable, "-m", "spacecraft_fdi", "simulate", "--scenario", "case3",
                    "--out", str(bag)], env=envs["off"], check=True, stdout=subprocess.DEVNULL)
    replay = [sys.executable, "-m", "spacecraft_fdi", "replay", str(bag)]
    rep: dict[str, list[float]] = {}
    for state in ("off", "cold", "warm"):
        if state == "cold":
            subprocess.run(["rm", "-rf", str(cache)], check=True)
        n = args.repeat if state == "warm" else 1
        rep[state] = [timed(replay, envs[state], state) for _ in range(n)]
        print(f"replay {state}: " + ", ".join(f"{t:.2f}" for t in rep[state]) + " s")
    # the vectorised engine (same states and candidates; residuals within 1e-9 relative, not
    # bit for bit: hence not the default), warm cache
    rep["batch"] = [timed([*replay, "--engine", "batch"], envs["warm"], "warm, --engine batch")
                    for _ in range(args.repeat)]
    print("replay warm --engine batch: " + ", ".join(f"{t:.2f}" for t in rep["batch"]) + " s")
    subprocess.run(["rm", "-rf", str(cache)], check=True)

    bench = Bench()
    start: dict[str, list[float]] = {}
    active: dict[str, list[float]] = {}
    mem: dict[str, dict[str, float]] = {}
    lat = {}
    start["bare"] = []
    try:
        for state in ("off", "cold", "warm"):
            n = args.repeat if state == "warm" else 1
            start[state] = []
            active[state] = []
            for i in range(n):
                if state == "warm":     # the baseline, interleaved with the warm starts
                    peer, t, _ = start_node(bench, envs[state], tmp / f"bare{i}.log", BARE)
                    start["bare"].append(t)
                    _stop(peer)
                proc, t, t_active = start_node(bench, envs[state], tmp / f"fdi_{state}{i}.log")
                start[state].append(t)
                active[state].append(t_active)
                time.sleep(0.5)   # let the node settle (first timers) before reading memory
                mem[state] = _status(proc.pid)
                last = state == "warm" and i == n - 1
                if last:
                    lat = latency(bench, args.samples, tmp, env)
                    mem["warm_after_latency"] = _status(proc.pid)
                _stop(proc)
            print(f"start {state}: matched " + ", ".join(f"{t:.2f}" for t in start[state])
                  + " s; ready " + ", ".join(f"{t:.2f}" for t in active[state])
                  + f" s; RSS {mem[state]['VmRSS']:.0f} MB")
        print("start bare rclpy: matched " + ", ".join(f"{t:.2f}" for t in start["bare"])
              + " s")
        for name, (med, p99, nn) in lat.items():
            print(f"latency {name:10s}: median {med:.3f} ms, p99 {p99:.3f} ms ({nn} samples)")
    finally:
        bench.node.destroy_node()
    imports = import_times(envs["warm"])
    tick = core_tick_us(envs["warm"])
    print(f"core tick: median {tick[0]:.0f} us, p99 {tick[1]:.0f} us")
    for name, ms in imports:
        print(f"import {name}: {ms:.0f} ms")
    args.load = (load0, os.getloadavg()[0])
    section = _section(args, rep, start, active, mem, lat, imports, tick)
    print(section)
    if not args.no_write:
        print(f"wrote {write_section(HEADING, section)}")


def _section(args, rep, start, active, mem, lat, imports, tick) -> str:
    med = statistics.median
    pp = lat["pingpong"]
    fl, iso = lat["flags"], lat["isolation"]
    ok = lambda c: "met" if c else "**not met**"  # noqa: E731
    lines = [
        HEADING, "",
        f"One run of `python bench/bench_startup.py --repeat {args.repeat} --samples "
        f"{args.samples}`; CPython {platform.python_version()}, Fast DDS on localhost. "
        f"2 cores, 1-min load average {args.load[0]:.2f} before and {args.load[1]:.2f} "
        "after (other work may share the cores: wall times are upper bounds). Cache "
        "states: `off` = `SPACECRAFT_FDI_CACHE=off` (everything "
        "derived with sympy in the process, the behaviour before the cache), `cold` = an empty "
        "cache directory (derived, then stored), `warm` = the stored entries (median of "
        f"{args.repeat}).", "",
        "| figure | off (no cache) | cold | warm | goal | |", "|---|---:|---:|---:|---:|---|",
        f"| fdi_node process start -> ready: subscribed, residuals built (s) | "
        f"{active['off'][0]:.2f} | {active['cold'][0]:.2f} | {med(active['warm']):.2f} | "
        f"<= 1.5 | {ok(med(active['warm']) <= 1.5)} |",
        f"| the same to matched by this process (s; bare rclpy baseline "
        f"{med(start['bare']):.2f}) | {start['off'][0]:.2f} | {start['cold'][0]:.2f} | "
        f"{med(start['warm']):.2f} | | |",
        f"| `replay` of case3 (2000 s) end to end (s) | {rep['off'][0]:.2f} | "
        f"{rep['cold'][0]:.2f} | {med(rep['warm']):.2f} | <= 2 | {ok(med(rep['warm']) <= 2)} |",
        f"| the same, `--engine batch` (s) | | | {med(rep['batch']):.2f} | | |",
        f"| fdi_node VmRSS after ready (MB) | {mem['off']['VmRSS']:.0f} | "
        f"{mem['cold']['VmRSS']:.0f} | {mem['warm']['VmRSS']:.0f} | <= 100 | "
        f"{ok(mem['warm']['VmRSS'] <= 100)} |",
        f"| fdi_node VmHWM (peak RSS, MB) | {mem['off']['VmHWM']:.0f} | "
        f"{mem['cold']['VmHWM']:.0f} | {mem['warm']['VmHWM']:.0f} | | |",
        "",
        "Start-up, all warm runs (s): ready " + ", ".join(f"{t:.2f}" for t in active["warm"])
        + "; matched " + ", ".join(f"{t:.2f}" for t in start["warm"]) + "; bare rclpy "
        "matched " + ", ".join(f"{t:.2f}" for t in start["bare"]) + ". *Ready* is the node's "
        "own `active:` log line (its subscriptions exist); *matched* adds Fast DDS discovery "
        "between two processes, which varies from run to run by whole announcement periods "
        "and costs the bare rclpy process with the same endpoints as much: the node's share "
        f"of it is {med(start['warm']) - med(start['bare']):+.2f} s (difference of medians).",
        "",
        "The replay's own split (last run, its `read ... s, run ... s`): " + ", ".join(
            f"{k} {r:.2f} s reading the bag + {u:.2f} s building and running the core" for k, (r, u)
            in SPLIT.items()) + "; the rest is process start and imports.",
        "",
        *([*why, ""] if (why := why_replay(rep, SPLIT)) else []),
        f"After the latency run the warm node holds {mem['warm_after_latency']['VmRSS']:.0f} MB.",
        "",
        f"Latency (warm node, same run, {pp[2]} samples each in 3 interleaved blocks; "
        "bench/bench_node.py's method):", "",
        "| path | median ms | p99 ms | adds to ping-pong: median / p99 ms | goal |",
        "|---|---:|---:|---:|---|",
        f"| rclpy ping-pong (baseline) | {pp[0]:.3f} | {pp[1]:.3f} | | |",
        f"| sensor -> /fdi/flags | {fl[0]:.3f} | {fl[1]:.3f} | {fl[0] - pp[0]:.3f} / "
        f"{fl[1] - pp[1]:.3f} | <= 0.25 / <= 1: "
        f"{ok(fl[0] - pp[0] <= 0.25 and fl[1] - pp[1] <= 1.0)} |",
        f"| sensor -> /fdi/isolation | {iso[0]:.3f} | {iso[1]:.3f} | {iso[0] - pp[0]:.3f} / "
        f"{iso[1] - pp[1]:.3f} | |",
        "",
        f"The core's share: an in-process `FdiCore.ingest` that completes a tick (case3, "
        f"packaged configuration, no ROS) takes {tick[0]:.0f} us median, {tick[1]:.0f} us p99; "
        "the rest of the node's addition is rclpy (four input callbacks per tick through the "
        "executor, serialising and publishing the output messages). The node spins rclpy's "
        "EventsExecutor (`SPACECRAFT_FDI_EXECUTOR=single`: the SingleThreadedExecutor), "
        "decodes inputs "
        "from their raw CDR (the replay's fast path, no message objects) and, without a log, "
        "builds `/fdi/isolation`, `/fdi/states`, `/fdi/residuals` only for subscribed topics "
        "(this benchmark subscribes to flags, isolation and diagnostics; docs/ros.md).",
        "",
        "Cumulative import time of `spacecraft_fdi.ros.fdi_node`'s largest imports, warm "
        "(`python -X importtime`, ms): " + ", ".join(f"{n} {ms:.0f}" for n, ms in imports) + ".",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
