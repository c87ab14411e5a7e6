# SPDX-License-Identifier: Apache-2.0
"""A campaign across machines (issue 26): a dask scheduler and workers as separate processes.

The scheduler and each worker are started as their own processes on the loopback, exactly as
on a cluster of machines (``python -m distributed.cli.dask_scheduler`` is the ``dask
scheduler`` console script, ``...dask_worker`` is ``dask worker``), on ports the OS picks
(``--port 0``, the address read back from ``--scheduler-file``). The campaign starts with one
worker; a second joins after the first run has finished, and the first is killed (SIGKILL of
its process group: nanny and worker) while runs are still pending. The records must equal the
serial run's, field for field (``comparable``). Workers are awaited with
``Client.wait_for_workers``, never with a sleep; every process is ended on the way out, pass or
fail. Also here: the one-line errors of a malformed or unreachable ``--scheduler``.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="the campaign extra (pip install "
                    "'spacecraft_fdi[campaign]') is not installed")

import spacecraft_fdi
from spacecraft_fdi.campaign.engine import check_scheduler_address, run_campaign
from spacecraft_fdi.campaign.run import comparable
from spacecraft_fdi.campaign.spec import load_campaign
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import CampaignError

CAMPAIGN = """\
name: cluster
duration: 300.0
onset: 100.0
seeds: [1]
configurations:
  - {name: paper, arrs: paper}
faults:
  - {targets: [uv_y, uv_x], type: bias, sizes: {large: 5.0e-3}}
  - {targets: [gyro1], type: saturation, sizes: {medium: 1.0e-3}}
  - {targets: [wheel1, wheel2], type: friction, sizes: {large: 5.0e-3}}
nominal: {count: 3, duration: 300.0, first_seed: 1000}
"""

START_TIMEOUT_S = 120.0
"""Longest wait for the scheduler's file or a worker to register (a loaded 2-core machine)."""


class LoopbackCluster:
    """A scheduler and named workers, each its own process (group), on 127.0.0.1."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.client = None
        self.address = ""
        repo = str(Path(spacecraft_fdi.__file__).resolve().parents[1])
        self.env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            p for p in (repo, os.environ.get("PYTHONPATH", "")) if p)}

    def _spawn(self, name: str, args: list[str]) -> subprocess.Popen[bytes]:
        log = (self.root / f"{name}.log").open("wb")
        proc = subprocess.Popen([sys.executable, "-m", *args], stdout=log,
                                stderr=subprocess.STDOUT, env=self.env, cwd=self.root,
                                start_new_session=True)   # its own group: kill takes all
        log.close()
        self.procs[name] = proc
        return proc

    def __enter__(self) -> LoopbackCluster:
        from distributed import Client

        try:
            sched_file = self.root / "scheduler.json"
            proc = self._spawn("scheduler", [
                "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                "--no-dashboard", "--scheduler-file", str(sched_file)])
            # Client(scheduler_file=...) waits for the file the scheduler writes once it listens
            self.client = Client(scheduler_file=str(sched_file), timeout=f"{START_TIMEOUT_S}s")
            assert proc.poll() is None, self.logs()
            self.address = self.client.scheduler.address
        except BaseException:
            self.close()
            raise
        return self

    def add_worker(self, name: str) -> None:
        """Start worker ``name`` (one process with a nanny, one thread); returns at once."""
        self._spawn(name, [
            "distributed.cli.dask_worker", self.address, "--name", name, "--nworkers", "1",
            "--nthreads", "1", "--no-dashboard", "--death-timeout", "60"])

    def wait_for(self, n: int) -> None:
        assert self.client is not None
        self.client.wait_for_workers(n, timeout=START_TIMEOUT_S)

    def names(self) -> set[str]:
        assert self.client is not None
        return {str(w.get("name")) for w in self.client.scheduler_info()["workers"].values()}

    def busy(self, name: str) -> bool:
        """Whether worker ``name`` is running a task now."""
        assert self.client is not None
        addr = [a for a, w in self.client.scheduler_info()["workers"].items()
                if str(w.get("name")) == name]
        return bool(addr) and bool(self.client.processing(workers=addr).get(addr[0]))

    def kill(self, name: str) -> None:
        """SIGKILL worker ``name``'s process group (nanny and worker: it leaves for good)."""
        proc = self.procs[name]
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)

    def logs(self) -> str:
        return "\n".join(f"--- {p.name}\n" + p.read_text(errors="replace")[-2000:]
                         for p in sorted(self.root.glob("*.log")))

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
        for proc in self.procs.values():
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                    proc.wait(timeout=15)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    try:
                        os.killpg(proc.pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
                    proc.wait(timeout=15)

    def __exit__(self, *exc: object) -> None:
        self.close()


@pytest.mark.slow
def test_separate_scheduler_and_workers_a_late_one_and_a_killed_one_give_the_serial_records(
        tmp_path):
    path = tmp_path / "cluster.yaml"
    path.write_text(CAMPAIGN, encoding="utf-8")
    campaign = load_campaign(path)
    serial = run_campaign(campaign, tmp_path / "serial", workers=0, progress=False,
                          figures=False)
    assert serial.failed == 0 and serial.ran == len(campaign.runs) == 8

    root = tmp_path / "cluster"
    root.mkdir()
    with LoopbackCluster(root) as lc:
        lc.add_worker("a")
        lc.wait_for(1)
        seen: list[int] = []
        state = {"killed_at": None, "busy": None}

        def on_records(recs):
            seen.append(recs[0]["index"])
            if len(seen) == 1:
                lc.add_worker("b")                     # joins late, mid-campaign
            elif state["killed_at"] is None and len(seen) >= 2:
                lc.wait_for(2)                          # b is there before a goes
                busy = lc.busy("a")
                if busy or len(seen) >= 4:              # a leaves, preferably mid-run
                    lc.kill("a")
                    state["killed_at"], state["busy"] = len(seen), busy

        got = run_campaign(campaign, tmp_path / "remote", scheduler=lc.address,
                           progress=False, figures=False, on_records=on_records,
                           no_worker_timeout_s=120.0)
        left = lc.names()
    assert state["killed_at"] is not None and state["killed_at"] < len(campaign.runs), \
        "worker a must leave while runs are pending"
    assert left == {"b"}
    assert got.ran == len(campaign.runs) and got.failed == 0 and got.infrastructure == 0
    assert sorted(seen) == list(range(len(campaign.runs)))
    assert comparable(got.records) == comparable(serial.records)


@pytest.mark.parametrize("address, why", [
    ("nonsense", "missing port number"),
    ("http://127.0.0.1:8786", "unknown address scheme 'http'"),
    ("tcp://127.0.0.1:notaport", "invalid literal"),
    ("tcp://127.0.0.1:99999", "not in 1..65535"),
    ("inproc://x:1", "in-process address"),
    ("   ", "an empty address"),
])
def test_a_malformed_scheduler_address_is_a_one_line_error(address, why, tmp_path, capsys):
    with pytest.raises(CampaignError, match=r"not a scheduler address|empty address") as err:
        check_scheduler_address(address)
    assert why in str(err.value) and "tcp://HOST:PORT" in str(err.value)
    assert main(["campaign", "smoke", "--out", str(tmp_path / "o"), "--scheduler",
                 address]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and why in lines[0]
    assert not (tmp_path / "o" / "records.jsonl").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_an_unreachable_scheduler_is_a_one_line_error_within_the_timeout(tmp_path, capsys):
    address = f"tcp://127.0.0.1:{_free_port()}"      # nothing listens there
    t0 = time.monotonic()
    with pytest.raises(CampaignError, match=r"cannot connect within 1 s \(--connect-timeout\)"):
        run_campaign(load_campaign("smoke"), tmp_path / "a", scheduler=address,
                     connect_timeout_s=1.0, progress=False, figures=False)
    assert main(["campaign", "smoke", "--out", str(tmp_path / "b"), "--scheduler", address,
                 "--connect-timeout", "1"]) == 2
    assert time.monotonic() - t0 < 60.0                # twice 1 s, never the default wait
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and address in lines[0] and "cannot connect within 1 s" in lines[0]
    with pytest.raises(CampaignError, match="--connect-timeout must be a finite number"):
        run_campaign(load_campaign("smoke"), tmp_path / "c", scheduler=address,
                     connect_timeout_s=0.0)
