# SPDX-License-Identifier: Apache-2.0
"""fdi_node benchmark: end-to-end latency over DDS and CPU use at 10, 100 and 1000 Hz input.

Latency: this process publishes one sample per stream per step (gyro last: its stamp completes
the evaluation tick) and times the arrival of the node's ``/fdi/flags`` and ``/fdi/isolation``
for that tick. The baseline, measured in the same run with the same message types and QoS, is a
bare rclpy ping-pong: a second process (``--echo``) answers each ``/gyro``-typed ping with an
Int32MultiArray. "Node adds" = median(fdi) - median(ping-pong). Goal: <= 0.5 ms median.

CPU: all four streams at R Hz each (stamps = wall time), eval 10 Hz; fdi_node's CPU (utime +
stime from /proc over the window) and whether it keeps up (messages received = sent, last tick
within 2 evaluation periods of the last stamp). Goal: keeps up at 1000 Hz.

Usage: ``python bench/bench_node.py [--samples N] [--window S] [--no-write]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results import RESULTS, write_section

HEADING = "## bench/bench_node.py: fdi_node latency and CPU"
NOTE = (" `received` is read from the node's `/diagnostics` counters, snapshotted when the last "
        "step's tick completes, so up to 3 messages published after it are not counted yet")
STREAM_VALUES = {"uv_sensor": (0.0, 0.0), "wheels": (0.0, 0.0, 0.0),
                 "torque_cmd": (0.0, 0.0, 0.0), "gyro": (0.0, 0.0, 0.0)}


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="bench_node_log_"))
    env["PYTHONUNBUFFERED"] = "1"
    os.environ.update(env)
    return env


def echo_main() -> None:
    """The ping-pong peer: answer every /bench/ping (Imu) with a /bench/pong Int32MultiArray."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Int32MultiArray

    from spacecraft_fdi.ros.qos import sensor_qos

    rclpy.init()
    node = rclpy.create_node("bench_echo")
    pub = node.create_publisher(Int32MultiArray, "/bench/pong",
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))

    def on_ping(msg: Imu) -> None:
        pub.publish(Int32MultiArray(data=[msg.header.stamp.sec, msg.header.stamp.nanosec]))

    node.create_subscription(Imu, "/bench/ping", on_ping, sensor_qos(depth=10))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, Exception):
        pass
    rclpy.try_shutdown()


class Bench:
    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import Imu
        from std_msgs.msg import Int32MultiArray, String

        from spacecraft_fdi.ros.convert import stream_classes
        from spacecraft_fdi.ros.qos import sensor_qos

        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("bench_driver")
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.pubs = {s: self.node.create_publisher(c, f"/{s}", sensor_qos(depth=100))
                     for s, c in stream_classes().items()}
        self.ping = self.node.create_publisher(Imu, "/bench/ping", sensor_qos(depth=10))
        self.t_flags: dict[int, float] = {}
        self.t_iso: dict[int, float] = {}
        self.t_pong: dict[int, float] = {}
        self.counters: dict[str, str] = {}
        self.n_diag = 0
        self.last_stamp = 0.0
        self.subs = [
            self.node.create_subscription(Int32MultiArray, "/fdi/flags", self._on_flags, 100),
            self.node.create_subscription(String, "/fdi/isolation", self._on_iso, 100),
            self.node.create_subscription(Int32MultiArray, "/bench/pong", self._on_pong, 100),
            self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 100),
        ]
        self._pending_tick: int | None = None

    # flags carry no stamp: they belong to the tick just sent (one in flight at a time)
    def _on_flags(self, _msg) -> None:
        if self._pending_tick is not None and self._pending_tick not in self.t_flags:
            self.t_flags[self._pending_tick] = time.perf_counter()

    def _on_iso(self, msg) -> None:
        stamp = json.loads(msg.data)["stamp"]
        self.last_stamp = stamp
        self.t_iso.setdefault(round(stamp * 1e3), time.perf_counter())

    def _on_pong(self, msg) -> None:
        key = msg.data[0] * 1000 + msg.data[1] // 1_000_000
        self.t_pong.setdefault(key, time.perf_counter())

    def _on_diag(self, msg) -> None:
        self.n_diag += 1
        for s in msg.status:
            if s.name == "fdi_node: node":
                self.counters = {kv.key: kv.value for kv in s.values}

    def spin_until(self, pred, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)
            if pred():
                return True
        return False

    def publish(self, stream: str, stamp_s: float) -> None:
        from spacecraft_fdi.ros.convert import sample_to_msg

        self.pubs[stream].publish(sample_to_msg(stream, stamp_s, STREAM_VALUES[stream]))

    def latency_fdi(self, k0: int, n: int) -> list[float]:
        out = []
        for k in range(k0, k0 + n):
            stamp = k * 0.1
            for s in ("uv_sensor", "wheels", "torque_cmd"):
                self.publish(s, stamp)
            key = round(stamp * 1e3)
            self._pending_tick = key
            t0 = time.perf_counter()
            self.publish("gyro", stamp)
            if self.spin_until(lambda key=key: key in self.t_flags and key in self.t_iso, 0.5):
                out.append((self.t_flags[key] - t0, self.t_iso[key] - t0))
            self._pending_tick = None
            self.spin_until(lambda: False, 0.005)
        return out

    def latency_pingpong(self, k0: int, n: int) -> list[float]:
        from spacecraft_fdi.ros.convert import sample_to_msg

        out = []
        for k in range(k0, k0 + n):
            msg = sample_to_msg("gyro", k * 0.001, (0.0, 0.0, 0.0))
            key = msg.header.stamp.sec * 1000 + msg.header.stamp.nanosec // 1_000_000
            t0 = time.perf_counter()
            self.ping.publish(msg)
            if self.spin_until(lambda key=key: key in self.t_pong, 0.5):
                out.append(self.t_pong[key] - t0)
            self.spin_until(lambda: False, 0.005)
        return out


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def load_run(bench: Bench, pid: int, rate: float, window: float, t_start: float) -> dict:
    """All four streams at ``rate`` Hz (stamps = t_start + elapsed) for ``window`` s."""
    n_diag = bench.n_diag
    for s in STREAM_VALUES:        # a step that brings up-to-date counters first
        bench.publish(s, t_start - 1.5)
    bench.spin_until(lambda: bench.n_diag >= n_diag + 1, 5.0)
    bench.spin_until(lambda: False, 0.2)
    before = dict(bench.counters)
    sent = 0
    c0, w0 = cpu_seconds(pid), time.monotonic()
    period = 1.0 / rate
    k = 0
    while True:
        now = time.monotonic() - w0
        if now >= window:
            break
        due = k * period
        if due > now:
            if due - now > 0.002:
                bench.spin_until(lambda: False, min(due - now, 0.01))
            continue
        stamp = t_start + due
        for s in STREAM_VALUES:
            bench.publish(s, stamp)
            sent += 1
        k += 1
        if k % 10 == 0:
            bench.ex.spin_once(timeout_sec=0)
    last_sent = t_start + (k - 1) * period
    caught = bench.spin_until(lambda: bench.last_stamp >= last_sent - 0.2, 5.0)
    lag_wall = time.monotonic() - w0 - window
    c1, w1 = cpu_seconds(pid), time.monotonic()
    # one more step 1.5 s later completes the ticks and brings a /diagnostics with the counters
    n_diag = bench.n_diag
    for s in STREAM_VALUES:
        bench.publish(s, last_sent + 1.5)
        sent += 1
    bench.spin_until(lambda: bench.n_diag >= n_diag + 1, 5.0)
    bench.spin_until(lambda: False, 0.2)
    got = sum(int(bench.counters.get(f"received.{s}", 0)) - int(before.get(f"received.{s}", 0))
              for s in STREAM_VALUES)
    return {"rate": rate, "sent": sent, "received": got, "cpu": (c1 - c0) / (w1 - w0),
            "caught_up": caught, "lag_s": max(lag_wall, 0.0), "last_stamp": last_sent}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=300, help="latency samples per block")
    parser.add_argument("--window", type=float, default=6.0, help="CPU window per rate, s")
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    parser.add_argument("--echo", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo:
        echo_main()
        return
    env = _env()
    tmp = Path(tempfile.mkdtemp(prefix="bench_node_"))
    fdi = subprocess.Popen([sys.executable, "-m", "spacecraft_fdi.ros.fdi_node", "--ros-args",
                            "-p", "qos_depth:=1000", "-p", "input_timeout_s:=5.0"],
                           env=env, stdout=open(tmp / "fdi.log", "wb"),
                           stderr=subprocess.STDOUT)
    echo = subprocess.Popen([sys.executable, __file__, "--echo"], env=env,
                            stdout=open(tmp / "echo.log", "wb"),
                            stderr=subprocess.STDOUT)
    bench = Bench()
    try:
        ok = bench.spin_until(lambda: all(p.get_subscription_count() for p in bench.pubs.values())
                              and bench.ping.get_subscription_count() > 0
                              and all(s.get_publisher_count() for s in bench.subs), 60)
        if not ok:
            sys.exit("bench_node: DDS discovery failed (fdi_node / echo not matched in 60 s)")
        bench.latency_fdi(0, 30)           # warm-up (filters, discovery of all readers)
        bench.latency_pingpong(0, 30)
        fdi_lat, pp_lat = [], []
        k = 30
        for _block in range(3):            # interleaved blocks: same conditions for both
            fdi_lat += bench.latency_fdi(k, args.samples)
            k += args.samples
            pp_lat += bench.latency_pingpong(k, args.samples)
        flags = sorted(x[0] * 1e3 for x in fdi_lat)
        iso = sorted(x[1] * 1e3 for x in fdi_lat)
        pp = sorted(x * 1e3 for x in pp_lat)

        def q(v: list[float], p: float) -> float:
            return v[min(len(v) - 1, int(p * len(v)))]

        lat = {"flags": (statistics.median(flags), q(flags, 0.99), len(flags)),
               "isolation": (statistics.median(iso), q(iso, 0.99), len(iso)),
               "pingpong": (statistics.median(pp), q(pp, 0.99), len(pp))}
        for name, (med, p99, n) in lat.items():
            print(f"latency {name:10s}: median {med:.3f} ms, p99 {p99:.3f} ms ({n} samples)")
        t_start = (k + 100) * 0.1
        loads = []
        for rate in (10.0, 100.0, 1000.0):
            r = load_run(bench, fdi.pid, rate, args.window, t_start)
            t_start = r["last_stamp"] + 10.0
            loads.append(r)
            print(f"input {rate:6.0f} Hz x 4 streams: fdi_node CPU {r['cpu'] * 100:5.1f} %, "
                  f"received {r['received']}/{r['sent']}, caught up {r['caught_up']}")
    finally:
        for p in (fdi, echo):
            p.send_signal(signal.SIGINT)
        for p in (fdi, echo):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
    if not args.no_write:
        write_section(HEADING, _section(lat, loads, args))
        print(f"updated {RESULTS}")


def _section(lat: dict, loads: list[dict], args: argparse.Namespace) -> str:
    adds = lat["flags"][0] - lat["pingpong"][0]
    adds_iso = lat["isolation"][0] - lat["pingpong"][0]
    lines = [
        HEADING, "",
        f"fdi_node (packaged selection, eval 10 Hz, no log) and this script as separate "
        f"processes over Fast DDS on localhost; {platform.python_implementation()} "
        f"{platform.python_version()}, {os.cpu_count()} cores shared with other work. Latency: "
        f"one tick per step, from publishing the sample that completes the tick to receiving "
        f"the output; the baseline is a bare rclpy ping-pong with another process (same "
        f"message types and QoS), {3 * args.samples} samples each in 3 interleaved blocks.",
        "",
        "| path | median ms | p99 ms | samples |", "|---|---:|---:|---:|",
    ]
    names = {"pingpong": "rclpy ping-pong (baseline)", "flags": "sensor -> /fdi/flags",
             "isolation": "sensor -> /fdi/isolation"}
    for key in ("pingpong", "flags", "isolation"):
        med, p99, n = lat[key]
        lines.append(f"| {names[key]} | {med:.3f} | {p99:.3f} | {n} |")
    p99_add = lat["flags"][1] - lat["pingpong"][1]
    met = "met" if adds <= 0.25 and p99_add <= 1.0 else "**not met**"
    lines += ["", f"The node adds {adds:.3f} ms (flags) and {adds_iso:.3f} ms (isolation) to the "
              f"median ping-pong, {p99_add:.3f} ms (flags) to its p99. Goals: <= 0.5 ms median "
              f"(issue 6); <= 0.25 ms median and <= 1 ms p99 to /fdi/flags (issue 15): {met}.",
              "",
              f"CPU of fdi_node with all four input streams at R Hz each for {args.window:g} s "
              "(eval 10 Hz; `caught up` = last tick within 0.2 s of the last stamp within 5 s)."
              + NOTE + ":",
              "", "| input rate per stream | messages/s | fdi_node CPU % of one core | "
              "received/sent | caught up |", "|---:|---:|---:|---:|---|"]
    for r in loads:
        lines.append(f"| {r['rate']:.0f} Hz | {4 * r['rate']:.0f} | {r['cpu'] * 100:.1f} | "
                     f"{r['received']}/{r['sent']} | {'yes' if r['caught_up'] else 'no'} |")
    return "\n".join(lines) + "\n"



if __name__ == "__main__":
    main()
