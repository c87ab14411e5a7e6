# SPDX-License-Identifier: Apache-2.0
"""The README demo: offline analysis, a simulated fault case over ROS 2, the report.

First prints the offline analysis of the packaged model (the paper's method and the structural
method, and the ARR selection the node evaluates). Then starts ``sim_node`` and ``fdi_node`` as
separate processes (real DDS, localhost only), runs the simulator faster than real time, logs
every input and output of the FDI node to an MCAP file,
prints the alarms as they arrive and the final diagnosis (fired residuals, candidate faults,
detection delay), checks that ``replay`` of the log reproduces it, and says how to open the log
in Foxglove. Last, writes the report (``spacecraft-fdi report``) into ``OUT_DIR/report``.

Run::

    python -m spacecraft_fdi.demo                      # case3 (gyro 1 saturation), x25
    python -m spacecraft_fdi.demo --case case1 --rtf 20 --out-dir demo_out
    python -m spacecraft_fdi.demo --short              # fault at 120 s of a 200 s run (~10 s)

Exit codes: 0 done, 1 a node failed or DDS discovery failed (message says what to check),
2 bad arguments.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from spacecraft_fdi import gcpolicy
from spacecraft_fdi.errors import OptionError

CASES = ("nominal", "case1", "case2", "case3", "case4", "case5")
DISCOVERY_HELP = (
    "DDS discovery failed: {what}. Check that both processes use the same ROS_DOMAIN_ID "
    "(now {domain}) and RMW_IMPLEMENTATION, that ROS_AUTOMATIC_DISCOVERY_RANGE allows localhost "
    "(now {range}), and that shared memory (/dev/shm) and UDP on the loopback interface are not "
    "blocked (containers: run with --ipc=host or a larger /dev/shm).")


class DemoError(RuntimeError):
    """The demo cannot complete (a node failed, discovery failed, timeout)."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m spacecraft_fdi.demo", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--case", default="case3", help="packaged scenario (nominal, case1..case5) "
                   "or a scenario YAML file (default case3)")
    p.add_argument("--seed", type=int, default=None, help="simulation seed (default: the "
                   "scenario's)")
    p.add_argument("--rtf", type=float, default=25.0,
                   help="real-time factor (default 25; much faster and the node, logging every "
                   "message on a small machine, starts to drop samples: the demo says so)")
    p.add_argument("--short", action="store_true",
                   help="move the fault onset to 120 s and stop at 200 s (quick look)")
    p.add_argument("--out-dir", type=Path, default=Path("demo_out"),
                   help="where fdi_log.mcap and the node logs go (default demo_out/)")
    p.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else one derived from the pid "
                   "so a demo never talks to a running system)")
    p.add_argument("--discovery-timeout", type=float, default=60.0, metavar="S")
    p.add_argument("--no-report", action="store_true",
                   help="skip the report (OUT_DIR/report/report.md, about 30-40 s)")
    return p


def _print_analysis() -> None:
    """Print the offline side: paper vs structural diagnosability and the online selection."""
    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.selection.file import load_selection

    model = load_model()
    print(f"offline analysis of {model.name} ({model.source}), level {model.default_level}:")
    for mode, causality in (("paper", None), ("complete", None), ("structural", "mixed")):
        res = analyze(model, mode=mode, causality=causality or "mixed")
        groups = " ".join("{" + " ".join(g) + "}" for g in res.non_isolable) or "none"
        label = mode if causality is None else f"{mode} ({causality} causality)"
        print(f"  {label:29s} {len(res.arrs):3d} ARRs, detectable {len(res.detectable)}/"
              f"{len(res.faults)}, non-isolable groups: {groups}")
    sel = load_selection()
    print(f"  online selection ({sel.mode}, {sel.solver}): {' '.join(sel.selected)}\n",
          flush=True)


def _scenario_file(case: str, *, short: bool, out_dir: Path) -> tuple[Path, dict[str, Any]]:
    import yaml

    from spacecraft_fdi.resources import config_path

    path = Path(case) if Path(case).suffix in (".yaml", ".yml") else config_path(
        "scenarios", f"{case}.yaml")
    if not path.is_file():
        raise DemoError(f"no scenario '{case}' (packaged: {', '.join(CASES)}; or a .yaml file)")
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    if short:
        from spacecraft_fdi.sim.scenario import shortened

        doc = shortened(doc, onset_s=120.0, tail_s=80.0)
        path = out_dir / f"{path.stem}_short.yaml"
        path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path, doc


class _Child:
    def __init__(self, name: str, module: str, ros_args: Sequence[str], *, env: dict[str, str],
                 log: Path) -> None:
        self.name = name
        self.log = log
        self._out = open(log, "wb")
        self.proc = subprocess.Popen([sys.executable, "-m", module, "--ros-args", *ros_args],
                                     stdout=self._out, stderr=subprocess.STDOUT, env=env)

    def poll(self) -> int | None:
        return self.proc.poll()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 15.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self._out.close()
        return self.proc.returncode

    def tail(self, n: int = 15) -> str:
        lines = self.log.read_text(encoding="utf-8", errors="replace").splitlines()
        return "\n".join("    " + line for line in lines[-n:])


def _print_alarm(rec: dict[str, Any], seen: set[str], shown: list[Any]) -> None:
    new = [r for r in rec["fired"] if r not in seen]
    seen.update(rec["fired"])
    if new:
        print(f"  t = {rec['stamp']:8.1f} s  FAULT on {', '.join(new)}", flush=True)
    if rec["candidates"] and rec["candidates"] != shown[0]:
        shown[0] = rec["candidates"]
        groups = " | ".join("[" + ", ".join(g) + "]" for g in rec["candidates"])
        print(f"  t = {rec['stamp']:8.1f} s  candidates {groups}", flush=True)


def run(args: argparse.Namespace) -> int:
    out_dir = args.out_dir.resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get("ROS_DOMAIN_ID", 1 + os.getpid() % 100))
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("ROS_LOG_DIR", str(out_dir / "ros_log"))
    env["PYTHONUNBUFFERED"] = "1"
    if "AMENT_PREFIX_PATH" not in env and (Path(sys.prefix) / "share" / "ament_index").is_dir():
        env["AMENT_PREFIX_PATH"] = sys.prefix
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                                            "ROS_LOG_DIR")})
    if "AMENT_PREFIX_PATH" in env:
        os.environ["AMENT_PREFIX_PATH"] = env["AMENT_PREFIX_PATH"]

    scenario, doc = _scenario_file(args.case, short=args.short, out_dir=out_dir)
    seed = args.seed if args.seed is not None else int(doc.get("seed", 0))
    duration = float(doc["duration"])
    onset = min((f["start"] for f in doc.get("faults") or []), default=None)
    log = out_dir / "fdi_log.mcap"
    for stale in [log, *out_dir.glob("fdi_log_*.mcap")]:
        stale.unlink(missing_ok=True)
    print(f"spacecraft_fdi demo: scenario {scenario.name} seed {seed}, {duration:g} s simulated "
          f"at x{args.rtf:g} (~{duration / args.rtf:.0f} s), ROS_DOMAIN_ID={domain}", flush=True)
    if onset is not None:
        faults = ", ".join(f"{f['target']} {f['type']}" for f in doc["faults"])
        print(f"  injected: {faults} from t = {onset:g} s", flush=True)

    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import String

    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("fdi_demo_listener", context=ctx)
    records: list[dict[str, Any]] = []
    node.create_subscription(String, "/fdi/isolation",
                             lambda m: records.append(json.loads(m.data)), 1000)
    fdi = sim = None
    try:
        fdi = _Child("fdi_node", "spacecraft_fdi.ros.fdi_node", [
            "-p", f"log_path:={log}", "-p", "qos_depth:=200", "-p", "input_timeout_s:=2.0",
            "-p", "qos_reliability:=reliable"],
            env=env, log=out_dir / "fdi_node.log")
        sim = _Child("sim_node", "spacecraft_fdi.ros.sim_node", [
            "-p", f"scenario:={scenario}", "-p", f"seed:={seed}",
            "-p", f"real_time_factor:={args.rtf}", "-p", "wait_for_subscribers:=1",
            "-p", f"wait_timeout:={args.discovery_timeout}", "-p", "publish_truth:=false",
            "-p", "qos_depth:=200", "-p", "qos_reliability:=reliable"], env=env,
            log=out_dir / "sim_node.log")
        seen: set[str] = set()
        shown: list[Any] = [[]]
        done_at = None
        deadline = time.monotonic() + args.discovery_timeout + duration / args.rtf * 3 + 60
        printed = 0
        while True:
            _spin(node, ctx)
            if done_at is None:   # after the inputs end, held values are no news: no printing
                for rec in records[printed:]:
                    _print_alarm(rec, seen, shown)
            printed = len(records)
            if fdi.poll() is not None:
                raise DemoError(f"fdi_node exited with code {fdi.poll()}:\n{fdi.tail()}")
            code = sim.poll()
            if code is not None and done_at is None:
                if code == 1:
                    raise DemoError(DISCOVERY_HELP.format(
                        what="sim_node saw no subscriber on the sensor topics within "
                        f"{args.discovery_timeout:g} s", domain=domain,
                        range=env["ROS_AUTOMATIC_DISCOVERY_RANGE"]) + f"\n{sim.tail()}")
                if code != 0:
                    raise DemoError(f"sim_node exited with code {code}:\n{sim.tail()}")
                done_at = time.monotonic()
            if done_at is not None and records and all(
                    v == "STALE" for v in records[-1]["streams"].values()):
                break
            if done_at is not None and time.monotonic() - done_at > 30:
                raise DemoError("fdi_node did not report the end of the inputs within 30 s")
            if time.monotonic() > deadline:
                raise DemoError("the demo timed out")
        if not records:
            raise DemoError(DISCOVERY_HELP.format(
                what="the demo received nothing from fdi_node", domain=domain,
                range=env["ROS_AUTOMATIC_DISCOVERY_RANGE"]))
        if fdi.stop(signal.SIGINT) != 0:
            raise DemoError(f"fdi_node did not shut down cleanly:\n{fdi.tail()}")
    except DemoError as exc:
        print(f"spacecraft_fdi demo: error: {exc}", file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        print("spacecraft_fdi demo: interrupted", file=sys.stderr)
        return 130
    finally:
        for child in (sim, fdi):
            if child is not None:
                child.stop(signal.SIGINT)
        node.destroy_node()
        ctx.try_shutdown()
    code = _report(log, onset=onset, out_dir=out_dir)
    if code == 0 and not args.no_report:
        from spacecraft_fdi.report import build_report

        print("\nwriting the report (analysis tables, figures, the five fault cases)...",
              flush=True)
        started = time.monotonic()
        path = build_report(out_dir=out_dir / "report")
        print(f"report: {path} (and report.html beside it), {time.monotonic() - started:.0f} s")
    return code


def _spin(node: Any, ctx: Any) -> None:
    from rclpy.executors import SingleThreadedExecutor

    executor = getattr(_spin, "executor", None)
    if executor is None:
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        _spin.executor = executor  # type: ignore[attr-defined]
    executor.spin_once(timeout_sec=0.05)


def _report(log: Path, *, onset: float | None, out_dir: Path) -> int:
    from spacecraft_fdi.analysis.result import equation_sort_key
    from spacecraft_fdi.bag import bag_topics, read_bag
    from spacecraft_fdi.interface import packaged_interface

    inputs = packaged_interface().topics.values()

    last_input = max(m.message.header.stamp.sec + m.message.header.stamp.nanosec * 1e-9
                     for m in read_bag(log, topics=list(inputs)))
    recs = [json.loads(m.message.data) for m in read_bag(log, topics=["/fdi/isolation"])]
    recs = [r for r in recs if r["stamp"] <= last_input + 1e-9]
    fired = sorted({x for r in recs for x in r["fired"]}, key=equation_sort_key)
    first = next((r["stamp"] for r in recs if r["fired"]), None)
    final = next((r for r in reversed(recs) if r["candidates"]), None)
    print("\ndiagnosis (fdi_node, live over DDS):")
    print(f"  fired residuals : {', '.join(fired) if fired else 'none'}")
    if final is not None:
        for s in final["support"]:
            print(f"  candidate       : [{', '.join(s['faults'])}]  "
                  f"supported by {', '.join(s['residuals'])}")
    else:
        print("  candidates      : none")
    ranked = next((r for r in reversed(recs) if r.get("diagnoses")), None)
    if ranked is not None:
        best = ranked["diagnoses"][0]
        fault = best["faults"][0] if best["faults"] else ""
        print(f"  best diagnosis  : [{', '.join(best['faults'])}]  supported by "
              f"{', '.join(best['support'].get(fault, []))}")
        for f, e in ranked.get("estimates", {}).items():
            print(f"  estimate        : {f} {e['shape']} {e['value']:.3g} "
                  f"+- {e['sigma']:.2g} (from {e['residual']})")
    if first is not None:
        delay = f" (detection delay {first - onset:.1f} s)" if onset is not None else ""
        print(f"  first alarm     : t = {first:.1f} s{delay}")
    topics = bag_topics(log)
    total = sum(n for _t, n in topics.values())
    import re

    sim_log = (out_dir / "sim_node.log").read_text(encoding="utf-8", errors="replace")
    found = re.search(r"scenario done: (\d+) messages published", sim_log)
    got = sum(topics.get(t, ("", 0))[1] for t in inputs)
    if found:
        sent = int(found.group(1))
        lost = sent - got
        print(f"  inputs received : {got} of {sent} published by sim_node"
              + (f"  ({lost} lost: the node could not keep up, lower --rtf)" if lost > 0
                 else ""))
    print(f"\nMCAP log: {log} ({log.stat().st_size / 1e6:.1f} MB, {total} messages on "
          f"{len(topics)} topics)")
    try:
        from spacecraft_fdi.bag.samples import replay_bag
        from spacecraft_fdi.fdi.core import FdiConfig

        summary = replay_bag(log, config=FdiConfig.default()).summary
        same = summary["fired"] == fired and summary["candidates"] == (
            final["candidates"] if final else [])
        print(f"  spacecraft-fdi replay {log.name}: fired {summary['fired']}, candidates "
              f"{summary['candidates']} -> {'same as live' if same else 'DIFFERENT'}")
    except Exception as exc:  # noqa: BLE001 - the cross-check is informative only
        print(f"  (replay cross-check skipped: {exc})")
    from spacecraft_fdi.resources import config_path

    print("\nopen it in Foxglove: File > Open local file > " + str(log) +
          "\n  with the layout (Layouts > Import from file) "
          f"{config_path('foxglove', 'spacecraft_fdi.json')}:"
          "\n  residuals vs thresholds (/fdi/residuals.data[i], /fdi/thresholds.data[i]), "
          "state transitions (/fdi/states.data[i]),\n  Diagnostics (/diagnostics), "
          "Raw Messages (/fdi/isolation, JSON)."
          f"\n  node logs: {out_dir / 'fdi_node.log'}, {out_dir / 'sim_node.log'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        gcpolicy.apply()
    except OptionError as exc:
        print(f"spacecraft_fdi demo: error: {exc}", file=sys.stderr)
        return 2
    if args.rtf <= 0:
        print("spacecraft_fdi demo: error: --rtf must be > 0", file=sys.stderr)
        return 2
    if not args.out_dir.parent.exists():
        print(f"spacecraft_fdi demo: error: {args.out_dir.parent} does not exist",
              file=sys.stderr)
        return 2
    try:
        _print_analysis()
        return run(args)
    except DemoError as exc:
        print(f"spacecraft_fdi demo: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())

