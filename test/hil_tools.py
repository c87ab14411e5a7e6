# SPDX-License-Identifier: Apache-2.0
"""Helpers of the node and HIL tests: node processes, a listening test node, log reading.

Real processes over real DDS (the session's private ROS_DOMAIN_ID from conftest); every wait
is a poll with a timeout, never a bare sleep.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pytest


class NodeProcess:
    """``python -m MODULE --ros-args ...`` as a child process, output in ``log``."""

    def __init__(self, module: str, ros_args: Sequence[str], *, env: dict[str, str],
                 log: Path, cwd: Path | None = None) -> None:
        self.module = module
        self.log = log
        self._out = open(log, "wb")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", module, "--ros-args", *ros_args],
            stdout=self._out, stderr=subprocess.STDOUT, env=env, cwd=cwd)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def text(self) -> str:
        return self.log.read_text(encoding="utf-8", errors="replace")

    def send(self, sig: int) -> None:
        if self.alive():
            self.proc.send_signal(sig)

    def wait(self, timeout: float = 60.0) -> int:
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
            self._out.close()
            pytest.fail(f"{self.module} did not exit within {timeout} s:\n{self.text()[-3000:]}")
        self._out.close()
        return rc

    def stop(self, sig: int = signal.SIGINT, timeout: float = 60.0) -> int:
        self.send(sig)
        return self.wait(timeout)


class Listener:
    """A test node collecting what fdi_node publishes (isolation JSON, diagnostics, flags).

    ``ns``: the fdi_node's namespace (its ``fdi/*`` outputs are relative); ``prefix``: its
    diagnostics status-name prefix (fully qualified node name without the leading "/").
    """

    def __init__(self, name: str = "hil_listener", *, ns: str = "",
                 prefix: str = "fdi_node") -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import Float64MultiArray, String

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.prefix = prefix
        self.isolation: list[dict[str, Any]] = []
        # /diagnostics kept serialised and decoded when read (:attr:`diagnostics`): a node
        # status of ~60 KeyValues per tick cost the suite's listeners ~25 s of CPU decoded
        # on arrival, most of it never read
        self._diagnostics_raw: list[bytes] = []
        self._diagnostics: dict[int, Any] = {}
        self.residuals: list[Any] = []
        self.subs = [
            self.node.create_subscription(String, f"{ns}/fdi/isolation",
                                          lambda m: self.isolation.append(_checked(m)), 1000),
            self.node.create_subscription(DiagnosticArray, "/diagnostics",
                                          self._diagnostics_raw.append, 1000, raw=True),
            self.node.create_subscription(Float64MultiArray, f"{ns}/fdi/residuals",
                                          self.residuals.append, 1000),
        ]

    def spin(self, seconds: float = 0.0) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def pace(self, due: float, give_up: float, caught_up: Callable[[], bool]) -> None:
        """A feeder's wait after publishing one instant: until ``due`` (monotonic s: the
        pace) and then until ``caught_up()`` (the node has output that instant's tick) or
        ``give_up``, taking outputs meanwhile. It blocks in the executor until an output
        arrives or a deadline is due: no polling, the CPU is the node's under test."""
        while True:
            now = time.monotonic()
            if now >= due and (caught_up() or now >= give_up):
                return
            self.spin(min(0.01, (give_up if now >= due else due) - now))

    def spin_until(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.spin(0.02)
            if predicate():
                return
        pytest.fail(f"timed out after {timeout:.0f} s waiting for {what}")

    def _diagnostic(self, i: int) -> Any:
        """The ``i``-th ``/diagnostics`` message received, decoded once."""
        msg = self._diagnostics.get(i)
        if msg is None:
            from diagnostic_msgs.msg import DiagnosticArray
            from rclpy.serialization import deserialize_message

            msg = self._diagnostics[i] = deserialize_message(self._diagnostics_raw[i],
                                                             DiagnosticArray)
        return msg

    @property
    def diagnostics(self) -> list[Any]:
        """Every ``/diagnostics`` message received (DiagnosticArray), in order."""
        return [self._diagnostic(i) for i in range(len(self._diagnostics_raw))]

    def statuses(self, name: str) -> list[Any]:
        """Every DiagnosticStatus received with this exact name, in order."""
        return [s for arr in self.diagnostics for s in arr.status if s.name == name]

    def node_counters(self) -> dict[str, str]:
        """The counters of the newest node status (searched from the newest message back:
        a poll decodes what arrived since the last one, not the whole history)."""
        name = f"{self.prefix}: node"
        for i in reversed(range(len(self._diagnostics_raw))):
            found = [s for s in self._diagnostic(i).status if s.name == name]
            if found:
                return {kv.key: kv.value for kv in found[-1].values}
        return {}

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def wait_matched(listener: Listener, entities: Sequence[Any], timeout: float = 30.0,
                 *, what: str = "DDS matches") -> None:
    """Spin ``listener`` until every publisher has a subscriber / subscription a publisher."""
    def ok() -> bool:
        for e in entities:
            getter = getattr(e, "get_subscription_count", None) or e.get_publisher_count
            if getter() < 1:
                return False
        return True

    listener.spin_until(ok, timeout, what)


def fdi_node_args(*, log_path: Path | None = None, params: dict[str, Any] | None = None,
                  params_file: Path | None = None) -> list[str]:
    args: list[str] = []
    if params_file is not None:
        args += ["--params-file", str(params_file)]
    merged = dict(params or {})
    if log_path is not None:
        merged["log_path"] = str(log_path)
    for key, value in merged.items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        args += ["-p", f"{key}:={text}"]
    return args


def _checked(msg: Any) -> dict[str, Any]:
    """The JSON of one live ``/fdi/isolation`` message, after the typed decoder validated it
    against the shipped schema (every DDS test thereby checks the node's live output)."""
    from spacecraft_fdi.results import IsolationResult

    IsolationResult.from_msg(msg)
    return json.loads(msg.data)


def log_isolation(paths: Any) -> list[dict[str, Any]]:
    """The /fdi/isolation JSON records of an MCAP log (or results file), in log order."""
    from spacecraft_fdi.bag import read_bag

    return [json.loads(m.message.data) for m in read_bag(paths, topics=["/fdi/isolation"])]


def ros_env_with(env: dict[str, str], **extra: str) -> dict[str, str]:
    out = dict(env)
    out.update(extra)
    return out


def kill_quietly(*procs: NodeProcess) -> None:
    for p in procs:
        if p.alive():
            p.proc.kill()
            try:
                p.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        try:
            p._out.close()
        except OSError:
            pass


def first_difference(node: Sequence[dict[str, Any]], replay: Sequence[dict[str, Any]]) -> str:
    """Where the node's isolation records and a replay's first differ: the record's index and
    stamp and each differing key with both values (an assertion message that says what
    differs, not the first 200 characters of two long lists)."""
    if len(replay) < len(node):
        return f"the replay has {len(replay)} records, the node {len(node)}"
    for k, (a, b) in enumerate(zip(node, replay)):
        if a != b:
            keys = sorted(set(a) | set(b))
            diff = "; ".join(f"{key}: node {a.get(key)!r}, replay {b.get(key)!r}"
                             for key in keys if a.get(key) != b.get(key))
            return f"record {k} (stamp {a.get('stamp')}) of {len(node)}: {diff[:3000]}"
    return "no difference"


__all__ = ["Listener", "NodeProcess", "fdi_node_args", "first_difference", "kill_quietly",
           "log_isolation", "os", "ros_env_with", "wait_matched"]
