# SPDX-License-Identifier: Apache-2.0
"""What one logged output message costs fdi_node: published and serialised, or serialised once.

fdi_node publishes each tick's outputs (``/fdi/flags``, ``/fdi/isolation``, ``/fdi/states``,
``/fdi/residuals``, ``/diagnostics`` when due) and, with the MCAP log on, logs each one
serialised. Before, it published the message object (rclpy converts it to C and rmw
serialises it) and serialised it again for the log; now (``FdiNode._send``) it serialises
once (``rclpy.serialization.serialize_message``) and publishes those bytes (``publish`` of
``bytes``: rmw's serialised path), which the log then records. This measures both paths per
message of real ticks (the packaged configuration over case 3, ``OutputBuilder`` as the node
builds them, its node status included), in one process with a raw subscription matched on
every topic, and the unlogged path (the message object published) for reference. Process CPU
per message, best of ``--repeat`` rounds of ``--n`` messages.

Usage: ``python bench/bench_publish.py [--n 2000] [--repeat 5] [--no-write]``
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time

from results import write_section

HEADING = "## bench/bench_publish.py: a logged output message, published then serialised or " \
    "serialised once"


def _messages() -> dict[str, object]:
    """One message per output topic, from the last tick of case 3 (alarm, diagnosis)."""
    from spacecraft_fdi.fdi import FdiConfig, FdiCore
    from spacecraft_fdi.fdi.batch import interleave
    from spacecraft_fdi.fdi.calibration import simulate_streams
    from spacecraft_fdi.ros.outputs import OutputBuilder, node_status

    streams, _onset = simulate_streams("case3", duration=1100.0)
    core = FdiCore(FdiConfig.default())
    last = None
    for stream, stamp_s, values in interleave(streams):
        for out in core.ingest(stream, stamp_s, values):
            last = out
    assert last is not None
    builder = OutputBuilder(core.residual_ids, dict(core.signature), interface=core.interface,
                            diagnostics_period_s=0.0)
    counters = {f"received.{s}": 11000 for s in streams} | {
        f"core.{k}": v for k, v in core.stats.items()}
    return dict(builder.iter_build(last, extra_diagnostics=lambda: (node_status(counters),)))


def _best(fn, n: int, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        for _ in range(n):
            fn()
        best = min(best, time.process_time() - t0)
    return best / n * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="bench_publish_log_"))
    import rclpy
    from rclpy.serialization import serialize_message

    msgs = _messages()
    rclpy.init()
    node = rclpy.create_node("bench_publish")
    rows = []
    try:
        for key, msg in msgs.items():
            topic = f"/bench_publish/{key}"
            pub = node.create_publisher(type(msg), topic, 10)
            node.create_subscription(type(msg), topic, lambda _m: None, 10, raw=True)
            size = len(serialize_message(msg))
            before = _best(lambda p=pub, m=msg: (p.publish(m), serialize_message(m)),
                           args.n, args.repeat)
            now = _best(lambda p=pub, m=msg: p.publish(serialize_message(m)), args.n,
                        args.repeat)
            unlogged = _best(lambda p=pub, m=msg: p.publish(m), args.n, args.repeat)
            rows.append((key, type(msg).__name__, size, before, now, unlogged))
            print(f"{key}: {before:.1f} -> {now:.1f} us (unlogged {unlogged:.1f} us)",
                  flush=True)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    total_before = sum(r[3] for r in rows)
    total_now = sum(r[4] for r in rows)
    lines = [HEADING, "",
             f"`python bench/bench_publish.py --n {args.n} --repeat {args.repeat}` (Python "
             f"{platform.python_version()}, Fast DDS, one process, a raw subscription matched "
             "on each topic): process CPU per message of the last tick of case 3, best of "
             f"{args.repeat} rounds. Logged before = `publish(msg)` + `serialize_message(msg)`; "
             "logged now = `publish(serialize_message(msg))`, the bytes logged; unlogged = "
             "`publish(msg)` (what fdi_node does without a log).", "",
             "| topic | type | CDR bytes | logged before, us | logged now, us | unlogged, us |",
             "|---|---|---:|---:|---:|---:|"]
    lines += [f"| {k} | {t} | {b} | {x:.1f} | {y:.1f} | {z:.1f} |" for k, t, b, x, y, z in rows]
    lines += [f"| **one tick** | | | **{total_before:.1f}** | **{total_now:.1f}** | "
              f"{sum(r[5] for r in rows):.1f} |", ""]
    if not args.no_write:
        write_section(HEADING, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
