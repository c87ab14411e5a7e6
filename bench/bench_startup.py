# SPDX-License-Identifier: Apache-2.0
"""Start-up, replay, memory and latency of the online side, with and without the residual
cache (issue 15; spacecraft_fdi/residuals/cache.py), all measured in one run.

* fdi_node start-up: from ``Popen`` of ``python -m spacecraft_fdi.ros.fdi_node`` (packaged
  configuration) to *ready*: this process's publishers on the four input topics and its
  subscriptions to ``/fdi/flags``, ``/fdi/isolation`` matched (the node subscribes once its
  core, residuals included, is built). Three cache states: ``off``
  (``SPACECRAFT_FDI_CACHE=off``: sympy derives everything, the pre-cache behaviour), ``cold``
  (an empty cache directory, filled by this start) and ``warm`` (the same directory again).
  Goal: warm <= 1.5 s.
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
        "tests, isolation, output). No part dominates (a sampling profile: monitors ~1/4, "
        "detector ~1/5, the tick itself ~1/6, residual filters ~1/8, the rest input "
        f"handling), so 2 s needs the tick at <= {budget:.0f} us, a compiled per-tick core "
        "shared by the node and the replay (as `_msoc` is for the MSO search), not tuning. "
        "The batch engine is no way out: its `lfilter` residuals agree with the stream's "
        "within 1e-9 relative, not bit for bit, and it is not much faster (the row above).",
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


def start_node(bench: Bench, env: dict[str, str], log: Path) -> tuple[subprocess.Popen, float]:
    """Start fdi_node; return (process, seconds from Popen to ready)."""
    if not bench.spin_until(lambda: _unmatched(bench), 30):
        sys.exit("bench_startup: a previous fdi_node is still matched after 30 s")
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "spacecraft_fdi.ros.fdi_node", "--ros-args",
                             "-p", "qos_depth:=1000", "-p", "input_timeout_s:=5.0"],
                            env=env, stdout=open(log, "wb"), stderr=subprocess.STDOUT)
    if not bench.spin_until(lambda: _matched(bench) or proc.poll() is not None, 120):
        _stop(proc)
        sys.exit(f"bench_startup: fdi_node not ready in 120 s (log {log})")
    if proc.poll() is not None:
        sys.exit(f"bench_startup: fdi_node exited with {proc.returncode} (log {log})")
    return proc, time.perf_counter() - t0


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
    args = parser.parse_args()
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
    mem: dict[str, dict[str, float]] = {}
    lat = {}
    try:
        for state in ("off", "cold", "warm"):
            n = args.repeat if state == "warm" else 1
            start[state] = []
            for i in range(n):
                proc, t = start_node(bench, envs[state], tmp / f"fdi_{state}{i}.log")
                start[state].append(t)
                time.sleep(0.5)   # let the node settle (first timers) before reading memory
                mem[state] = _status(proc.pid)
                last = state == "warm" and i == n - 1
                if last:
                    lat = latency(bench, args.samples, tmp, env)
                    mem["warm_after_latency"] = _status(proc.pid)
                _stop(proc)
            print(f"start {state}: " + ", ".join(f"{t:.2f}" for t in start[state])
                  + f" s; RSS {mem[state]['VmRSS']:.0f} MB")
        for name, (med, p99, nn) in lat.items():
            print(f"latency {name:10s}: median {med:.3f} ms, p99 {p99:.3f} ms ({nn} samples)")
    finally:
        bench.node.destroy_node()
    imports = import_times(envs["warm"])
    tick = core_tick_us(envs["warm"])
    print(f"core tick: median {tick[0]:.0f} us, p99 {tick[1]:.0f} us")
    for name, ms in imports:
        print(f"import {name}: {ms:.0f} ms")
    section = _section(args, rep, start, mem, lat, imports, tick)
    print(section)
    if not args.no_write:
        print(f"wrote {write_section(HEADING, section)}")


def _section(args, rep, start, mem, lat, imports, tick) -> str:
    med = statistics.median
    pp = lat["pingpong"]
    fl, iso = lat["flags"], lat["isolation"]
    ok = lambda c: "met" if c else "**not met**"  # noqa: E731
    lines = [
        HEADING, "",
        f"One run of `python bench/bench_startup.py --repeat {args.repeat} --samples "
        f"{args.samples}`; CPython {platform.python_version()}, Fast DDS on localhost. "
        f"**The machine has 2 cores shared with other engineers' work while this ran**: wall "
        "times are upper bounds. Cache states: `off` = `SPACECRAFT_FDI_CACHE=off` (everything "
        "derived with sympy in the process, the behaviour before the cache), `cold` = an empty "
        "cache directory (derived, then stored), `warm` = the stored entries (median of "
        f"{args.repeat}).", "",
        "| figure | off (no cache) | cold | warm | goal | |", "|---|---:|---:|---:|---:|---|",
        f"| fdi_node process start -> ready (s) | {start['off'][0]:.2f} | {start['cold'][0]:.2f}"
        f" | {med(start['warm']):.2f} | <= 1.5 | {ok(med(start['warm']) <= 1.5)} |",
        f"| `replay` of case3 (2000 s) end to end (s) | {rep['off'][0]:.2f} | "
        f"{rep['cold'][0]:.2f} | {med(rep['warm']):.2f} | <= 2 | {ok(med(rep['warm']) <= 2)} |",
        f"| the same, `--engine batch` (s) | | | {med(rep['batch']):.2f} | | |",
        f"| fdi_node VmRSS after ready (MB) | {mem['off']['VmRSS']:.0f} | "
        f"{mem['cold']['VmRSS']:.0f} | {mem['warm']['VmRSS']:.0f} | <= 100 | "
        f"{ok(mem['warm']['VmRSS'] <= 100)} |",
        f"| fdi_node VmHWM (peak RSS, MB) | {mem['off']['VmHWM']:.0f} | "
        f"{mem['cold']['VmHWM']:.0f} | {mem['warm']['VmHWM']:.0f} | | |",
        "",
        "The replay's own split (last run, its `read ... s, run ... s`): " + ", ".join(
            f"{k} {r:.2f} s reading the bag + {u:.2f} s building and running the core" for k, (r, u)
            in SPLIT.items()) + "; the rest is process start and imports.",
        "",
        *why_replay(rep, SPLIT),
        "",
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
