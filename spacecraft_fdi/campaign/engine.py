# SPDX-License-Identifier: Apache-2.0
"""Campaign execution on dask.distributed: streaming records, resume, final tables.

Layout of the output directory ``DIR``:

* ``campaign.json``: name, source file, digest of what determines the records, run count;
  ``--resume`` refuses a directory written by a different campaign (other digest).
* ``records.jsonl``: one JSON record per (run, configuration), appended and flushed (fsync)
  as each run finishes, in completion order. It is the campaign's ground truth while it runs.
* ``runs.parquet``: the same records sorted by (run index, configuration), typed columns,
  written once at the end (and at the end of a partial ``--max-runs`` invocation).
* ``summary.json`` and ``figures/*.png`` (:mod:`spacecraft_fdi.campaign.stats`,
  :mod:`spacecraft_fdi.campaign.figures`).

Why JSON lines first and Parquet at the end: a Parquet file is only readable once its footer
is written, so it cannot be appended to record by record; a JSON line is complete or absent,
so a campaign killed at any point leaves every finished run on disk (a torn last line is
dropped on resume). Parquet is then the analysis table: typed, columnar, lists kept as lists
(fired residuals, diagnoses), read by pandas, polars, duckdb or pyarrow.

Execution: ``workers == 0`` runs in this process (tests, debugging); otherwise a
``LocalCluster(processes=True, n_workers=N, threads_per_worker=1)`` is started, or
``scheduler="tcp://host:8786"`` submits to an existing cluster unchanged. One task per few
runs (consecutive runs, longest first, up to ``batch_s`` simulated seconds: :func:`batches`;
a lost task of several runs goes again run by run, uncharged); pipelines are cached per worker
process (:mod:`spacecraft_fdi.campaign.run`).

Failures (issue 23) are of two kinds, told apart by the record's ``failure`` field:

* ``run``: the run raised (a bad scenario, a configuration that does not build). The run's own
  fault: recorded once with its ``error``, never retried, not re-run by ``--resume``.
* ``infrastructure``: the task never produced records: its worker was killed or lost
  (``KilledWorker``, a closed connection, a cancelled future) or it exceeded ``run_timeout_s``.
  It is submitted again, at most ``retries`` times; still failing, it is recorded with
  ``failure: infrastructure`` and ``--resume`` runs it again. The local cluster is started with
  ``distributed.scheduler.allowed-failures = 0`` so that this count is the only one (an
  existing scheduler keeps its own, which adds to it). At most one run per worker thread is
  in flight (the client submits the next as one finishes), so a worker lost charges only the
  runs it was running, never one merely queued on it.
* The per-run timeout is enforced inside the task: a watchdog thread raises
  :class:`RunTimeout` (a ``BaseException``, so the run's own ``except Exception`` does not
  record it as a run error) in the thread running it, at its next Python bytecode; a task stuck
  inside native code for ``TIMEOUT_GRACE_S`` more ends its worker process (``os._exit``: the
  nanny starts a fresh one and the run counts as lost). In-process (``workers=0``) there is
  no such last resort.
* A cluster with no worker for ``no_worker_timeout_s`` (every worker killed, a scheduler whose
  workers are gone) stops the campaign with a one-line :class:`CampaignError`; the records
  already on disk stay, and ``--resume`` continues.

Records are checked against the ``runs.parquet`` schema twice before the final write: every
pending run's identity fields before anything runs (a seed that does not fit the int64 column
would otherwise fail the table after hours of runs), and each run's records as they arrive (a
record that does not fit becomes a ``run`` failure naming the field, so the final table is
always writable). If the final write fails all the same (a full disk), the error is one line
and ``records.jsonl`` still holds every record: ``--resume`` writes the tables again.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from spacecraft_fdi.budget import clear_in_thread, raise_in_thread
from spacecraft_fdi.campaign.run import _failed, execute_run
from spacecraft_fdi.campaign.spec import Campaign, FdiSetup, RunSpec
from spacecraft_fdi.errors import CampaignError
from spacecraft_fdi.progress import Progress, Step

RECORDS = "records.jsonl"
META = "campaign.json"
TABLE = "runs.parquet"

RETRIES = 2
"""Default number of re-submissions of a run lost to the infrastructure (``--retries``)."""

RUN_TIMEOUT_S = 3600.0
"""Default per-run wall-time limit, s (``--run-timeout``; a 7210 s nominal run takes ~10 s)."""

NO_WORKER_TIMEOUT_S = 60.0
"""Default time the cluster may have no worker before the campaign stops, s
(``--no-worker-timeout``)."""

TIMEOUT_GRACE_S = 60.0
"""After a timeout, how long a run stuck in native code may take to notice it before its
worker process is ended, s."""

CONNECT_TIMEOUT_S = 20.0
"""Default time to reach an existing scheduler, s (``--connect-timeout``)."""

POLL_S = 0.5
"""How often the client looks at the cluster while no run finishes, s."""

BATCH_S = 3600.0
"""Default simulated time per task, s (``--batch-seconds``): consecutive runs (longest first)
are packed into one task up to this total, so a worker does not idle for a round trip to the
client between two short runs (six 600 s fault runs per task; a 7210 s nominal run alone).
A task holds at most half of a worker thread's share of the campaign (a small campaign still
spreads over every worker)."""

INFRASTRUCTURE = "infrastructure"
"""``failure`` of a record lost to the infrastructure (``run``: the run's own error)."""


class RunTimeout(BaseException):
    """Raised by the watchdog in the thread of a run that exceeded its time (see module
    docstring; a ``BaseException`` so that ``execute_run`` does not record it as a run error)."""


@dataclass(frozen=True)
class CampaignOutcome:
    """What one invocation did.

    Attributes:
        out_dir: Output directory.
        ran: Runs executed by this invocation.
        skipped: Runs already recorded (``--resume``).
        remaining: Runs still not recorded (``max_runs`` stopped early).
        failed: Records of this invocation with an error (run or infrastructure).
        wall_s: Wall time of the execution (s).
        records: Every record in ``DIR`` after this invocation (sorted).
        infrastructure: Runs of this invocation lost to the infrastructure after every retry
            (``--resume`` runs them again).
        retried: Re-submissions of runs lost to the infrastructure.
    """

    out_dir: Path
    ran: int
    skipped: int
    remaining: int
    failed: int
    wall_s: float
    records: tuple[dict[str, Any], ...]
    infrastructure: int = 0
    retried: int = 0


def read_records(out_dir: Path, *, repair: bool = False) -> list[dict[str, Any]]:
    """Records of ``DIR/records.jsonl``; a torn last line (killed mid-write) is ignored, and
    with ``repair`` truncated away so appends start on a clean line.

    Raises:
        CampaignError: a line other than the last that is not a JSON record.
    """
    path = out_dir / RECORDS
    if not path.is_file():
        return []
    raw = path.read_bytes()
    lines = raw.split(b"\n")
    out = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            if not isinstance(rec, dict) or "run_id" not in rec:
                raise ValueError("no run_id")
        except ValueError as exc:
            if i == len(lines) - 1:  # torn last line: the run is simply not recorded
                if repair:
                    with path.open("r+b") as fh:
                        fh.truncate(len(raw) - len(line))
                break
            raise CampaignError(f"{path}:{i + 1}: not a campaign record ({exc})") from None
        if i == len(lines) - 1 and repair:  # complete but unterminated: terminate it
            with path.open("ab") as fh:
                fh.write(b"\n")
        out.append(rec)
    return out


def _prepare(campaign: Campaign, out_dir: Path, resume: bool) -> set[str]:
    out_dir.mkdir(parents=True, exist_ok=True)
    meta = {"name": campaign.name, "file": str(campaign.path) if campaign.path else None,
            "digest": campaign.digest, "runs": len(campaign.runs),
            "configurations": [c.name for c in campaign.configurations]}
    meta_path = out_dir / META
    records = out_dir / RECORDS
    if records.exists() and records.stat().st_size > 0 and not resume:
        raise CampaignError(f"{out_dir}: already holds campaign records ({RECORDS}); give "
                            "--resume to continue it or another --out")
    if resume and meta_path.is_file():
        try:
            old = json.loads(meta_path.read_text(encoding="utf-8"))
        except ValueError as exc:
            raise CampaignError(f"{meta_path}: not valid JSON ({exc})") from None
        if old.get("digest") != meta["digest"]:
            raise CampaignError(f"{meta_path}: written by a different campaign (digest "
                                f"{str(old.get('digest'))[:12]} != {meta['digest'][:12]}): "
                                "resume only the same campaign file and configuration")
    meta_path.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    expected = {c.name for c in campaign.configurations}
    have: dict[str, set[str]] = {}
    for r in read_records(out_dir, repair=True):
        if r.get("failure") == INFRASTRUCTURE:
            continue  # lost to the infrastructure: not recorded, run again
        have.setdefault(r["run_id"], set()).add(str(r.get("configuration")))
    return {rid for rid, cs in have.items() if expected <= cs}


class _Sink:
    """Append records to ``records.jsonl``, one flushed and fsynced line each."""

    def __init__(self, path: Path) -> None:
        self.fh = path.open("a", encoding="utf-8")

    def write(self, records: Sequence[dict[str, Any]]) -> None:
        for r in records:
            self.fh.write(json.dumps(r, sort_keys=True, allow_nan=False) + "\n")
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self) -> None:
        self.fh.close()


def need(module: str) -> Any:
    """Import an optional dependency of the ``campaign`` extra, or say how to install it.

    Raises:
        CampaignError: the module is not installed.
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise CampaignError(f"campaign: the Python module '{module}' is not installed: "
                            f"{install_hint()}") from None


def install_hint(kind: str | None = None) -> str:
    """How to install the campaign's optional dependencies, by install kind
    (:func:`~spacecraft_fdi.resources.install_kind`; ``kind`` overrides it): the package's
    ``campaign`` extra in a pip install; on a ROS (colcon) install, where the package is not a
    pip distribution, the modules by their pip names into the venv of the README's ROS
    section (Noble's system Python refuses pip installs, PEP 668)."""
    if kind is None:
        from spacecraft_fdi.resources import install_kind

        kind = install_kind()
    if kind == "ros":
        return ("pip install 'dask[distributed]' pyarrow tqdm (on this ROS install: in a venv "
                "created with --system-site-packages, as the README's ROS section describes; "
                "Noble's system Python refuses pip installs, PEP 668)")
    return "pip install 'spacecraft_fdi[campaign]' (dask[distributed], pyarrow, tqdm)"


def _progress(enabled: bool | Progress | None) -> Progress:
    """The campaign's progress: a given one; True: a bar (lines off a terminal); False:
    none; None: the command's (:func:`spacecraft_fdi.progress.using`), else a bar on a
    terminal only (a library call prints nothing to a pipe)."""
    from spacecraft_fdi import progress

    if isinstance(enabled, Progress):
        return enabled
    if enabled is None:
        cur = progress.current()
        if cur is not None:
            return cur
        p = Progress()
        p.enabled = p.tty
        return p
    return Progress(enabled=enabled, tty=True if enabled else None)


RunFn = Callable[[RunSpec, Sequence[FdiSetup], "str | None"], list[dict[str, Any]]]
"""What a task runs: :func:`~spacecraft_fdi.campaign.run.execute_run` (tests give others)."""


def attempt(run_fn: RunFn, run: RunSpec, configurations: Sequence[FdiSetup],
            sim_config: str | None, timeout_s: float | None, hard_exit: bool
            ) -> tuple[list[dict[str, Any]] | None, str | None]:
    """One attempt of a run: ``(records, None)``, or ``(None, why)`` when it exceeded
    ``timeout_s`` (module docstring). ``hard_exit``: in a worker process, end it when the run
    does not stop within :data:`TIMEOUT_GRACE_S` of the timeout."""
    if not timeout_s:
        return run_fn(run, configurations, sim_config), None
    tid = threading.get_ident()
    lock = threading.Lock()
    state = {"finished": False, "fired": False}
    finished = threading.Event()

    def watchdog() -> None:
        if finished.wait(timeout_s):
            return
        with lock:
            if state["finished"]:
                return
            state["fired"] = True
            raise_in_thread(tid, RunTimeout)
        if hard_exit and not finished.wait(TIMEOUT_GRACE_S):
            os._exit(70)  # stuck in native code: the nanny starts a fresh worker

    threading.Thread(target=watchdog, name=f"timeout-{run.index}", daemon=True).start()
    why = f"RunTimeout: the run took longer than {timeout_s:g} s (--run-timeout)"
    try:
        try:
            return run_fn(run, configurations, sim_config), None
        finally:
            with lock:
                state["finished"] = True
                if state["fired"]:  # not raised yet: take it back
                    clear_in_thread(tid)
            finished.set()
    except RunTimeout:
        return None, why


def attempt_batch(run_fn: RunFn, runs: Sequence[RunSpec], configurations: Sequence[FdiSetup],
                  sim_config: str | None, timeout_s: float | None, hard_exit: bool
                  ) -> list[tuple[list[dict[str, Any]] | None, str | None]]:
    """One task of several runs (:data:`BATCH_S`): :func:`attempt` of each in turn (each with
    its own timeout), the outcomes in the same order."""
    return [attempt(run_fn, run, configurations, sim_config, timeout_s, hard_exit)
            for run in runs]


def batches(runs: Sequence[RunSpec], batch_s: float) -> list[tuple[RunSpec, ...]]:
    """``runs`` in their order, cut into consecutive tasks of at most ``batch_s`` simulated
    seconds (a longer run alone; ``batch_s`` 0: one run per task).

    Example:
        >>> from types import SimpleNamespace as R
        >>> [len(b) for b in batches([R(duration_s=d) for d in (7210, 600, 600, 600)], 1200)]
        [1, 2, 1]
    """
    out: list[tuple[RunSpec, ...]] = []
    cur: list[RunSpec] = []
    total = 0.0
    for run in runs:
        if cur and total + run.duration_s > batch_s:
            out.append(tuple(cur))
            cur, total = [], 0.0
        cur.append(run)
        total += run.duration_s
    if cur:
        out.append(tuple(cur))
    return out


def _lost(run: RunSpec, campaign: Campaign, why: str, attempts: int) -> list[dict[str, Any]]:
    """The records of a run lost to the infrastructure after ``attempts`` attempts."""
    recs = [_failed(run, s, why, 0.0, failure=INFRASTRUCTURE) for s in campaign.configurations]
    for r in recs:
        r["attempts"] = attempts
    return recs


def _done(recs: list[dict[str, Any]], attempts: int) -> list[dict[str, Any]]:
    for r in recs:
        r["attempts"] = attempts
    return recs


def _serial(pending: Sequence[RunSpec], campaign: Campaign, run_fn: RunFn, retries: int,
            timeout_s: float | None, stats: dict[str, int]) -> Iterator[list[dict[str, Any]]]:
    for run in pending:
        for n in range(1, retries + 2):
            recs, why = attempt(run_fn, run, campaign.configurations, campaign.sim_config,
                                timeout_s, False)
            if recs is not None:
                yield _done(recs, n)
                break
            if n <= retries:
                stats["retried"] += 1
        else:
            yield _lost(run, campaign, str(why), retries + 1)


def _threads(client: Any) -> int:
    """Worker threads the scheduler knows (0 when it cannot be asked)."""
    try:
        return int(sum(client.nthreads().values()))
    except Exception:  # noqa: BLE001 - an unreachable scheduler has no worker for us
        return 0


def check_scheduler_address(address: str) -> str:
    """A dask scheduler address (``tcp://host:port``, ``host:port``, ``tls://...``), checked
    without connecting: a known scheme, a host and a port in 1..65535.

    Raises:
        CampaignError: a malformed address (one line naming it and the expected form).
    """
    dd = need("distributed")
    form = "expected tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786"
    text = address.strip() if isinstance(address, str) else ""
    if not text:
        raise CampaignError(f"campaign: --scheduler {address!r}: an empty address ({form})")
    try:
        scheme, loc = dd.comm.addressing.parse_address(text, strict=False)
        dd.comm.registry.get_backend(scheme)
        if scheme == "inproc":
            raise ValueError("an in-process address cannot be reached from this process")
        host, port = dd.comm.addressing.parse_host_port(loc)
        if not host or not isinstance(port, int) or not 0 < port < 65536:
            raise ValueError(f"port {port!r} is not in 1..65535")
    except (ValueError, TypeError) as exc:
        msg = " ".join(str(exc).split())
        raise CampaignError(f"campaign: --scheduler {address!r}: not a scheduler address "
                            f"({msg}; {form})") from None
    return text


def connect(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``, connected within
    ``timeout_s``.

    Raises:
        CampaignError: a malformed address, or no scheduler answering there within the time
            (one line; nothing is left running).
    """
    dd = need("distributed")
    text = check_scheduler_address(address)
    try:
        return dd.Client(text, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError, ValueError, AssertionError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise CampaignError(f"campaign: --scheduler {text}: cannot connect within "
                            f"{timeout_s:g} s (--connect-timeout): {msg}") from None


def _distributed(pending: Sequence[RunSpec], campaign: Campaign, *, workers: int,
                 scheduler: str | None, run_fn: RunFn, retries: int, timeout_s: float | None,
                 no_worker_timeout_s: float, stats: dict[str, int], batch_s: float = 0.0,
                 connect_timeout_s: float = CONNECT_TIMEOUT_S) -> Iterator[list[dict[str, Any]]]:
    import logging

    import dask

    dd = need("distributed")
    Client, LocalCluster = dd.Client, dd.LocalCluster
    cluster = None
    if scheduler:
        client = connect(scheduler, connect_timeout_s)
    else:
        # a worker lost once fails its task at once: the retries below are the only ones
        with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR)
        client = Client(cluster)
    prefix = f"campaign-{campaign.digest[:12]}"
    live: dict[Any, tuple[tuple[RunSpec, ...], int]] = {}

    def submit(runs: tuple[RunSpec, ...], n: int) -> None:
        fut = client.submit(attempt_batch, run_fn, runs, campaign.configurations,
                            campaign.sim_config, timeout_s, True,
                            key=f"{prefix}-{runs[0].index}-n{len(runs)}-a{n}", pure=False,
                            retries=0)
        live[fut] = (runs, n)

    try:
        # longest runs first: no long nominal run is left alone at the end while the other
        # workers idle; consecutive short runs packed into tasks of batch_s. At most one task
        # per worker thread is in flight (submitted as others finish): a worker lost then
        # concerns only the runs of the task it was running; a task of one run is charged the
        # attempt, a task of several goes again run by run, uncharged.
        order = sorted(pending, key=lambda r: (-r.duration_s, r.index))
        # a task holds at most half a worker thread's share, so a small campaign still
        # spreads over every worker
        share = sum(r.duration_s for r in order) / (2 * max(_threads(client), workers, 1))
        queue = [(b, 1) for b in batches(order, min(batch_s, share))]
        queue.reverse()                       # pop() from the end
        idle_since: float | None = None
        while live or queue:
            slots = max(_threads(client), 1)
            while queue and len(live) < slots:
                submit(*queue.pop())
            try:
                done = dd.wait(list(live), timeout=POLL_S, return_when="FIRST_COMPLETED").done
            except TimeoutError:
                done = set()
            for fut in done:
                runs, n = live.pop(fut)
                outcomes: list[tuple[list[dict[str, Any]] | None, str | None]] | None
                try:
                    outcomes = fut.result()
                except Exception as exc:  # noqa: BLE001 - the task itself never raises
                    outcomes = None
                    lost_why = f"{type(exc).__name__}: {exc} (worker lost)"
                fut.release()
                if outcomes is None:
                    if len(runs) > 1:
                        # a task of several runs lost: which run lost it is unknown, so none
                        # is charged; each goes again alone, where a loss is its own
                        queue.extend(((run,), n) for run in reversed(runs))
                        continue
                    outcomes = [(None, lost_why)]
                for run, (recs, why) in zip(runs, outcomes, strict=True):
                    if recs is not None:
                        yield _done(recs, n)
                    elif n <= retries:
                        stats["retried"] += 1
                        queue.append(((run,), n + 1))   # next to go, alone
                    else:
                        yield _lost(run, campaign, f"{why} after {n} attempts", n)
            if done or _threads(client):
                idle_since = None
                continue
            now = time.monotonic()
            idle_since = now if idle_since is None else idle_since
            if now - idle_since >= no_worker_timeout_s:
                raise CampaignError(
                    f"campaign: the cluster ({scheduler or 'local'}) has had no worker for "
                    f"{no_worker_timeout_s:g} s (--no-worker-timeout) with "
                    f"{len(live) + len(queue)} runs pending: stopped; the finished records "
                    "are kept, run again with --resume")
    finally:
        for fut in live:
            fut.cancel()
        client.close()
        if cluster is not None:
            cluster.close()


def run_campaign(campaign: Campaign, out_dir: str | Path, *, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False,
                 max_runs: int | None = None, progress: bool | Progress | None = None,
                 figures: bool = True,
                 on_records: Callable[[list[dict[str, Any]]], None] | None = None,
                 retries: int = RETRIES, run_timeout_s: float | None = RUN_TIMEOUT_S,
                 no_worker_timeout_s: float = NO_WORKER_TIMEOUT_S,
                 run_fn: RunFn = execute_run, batch_s: float = BATCH_S,
                 connect_timeout_s: float = CONNECT_TIMEOUT_S) -> CampaignOutcome:
    """Run (or resume) a campaign into ``out_dir`` (module docstring).

    Args:
        workers: Local worker processes (``None``: ``os.cpu_count()``; ``0``: in-process).
        scheduler: Address of an existing dask scheduler (``workers`` is then ignored).
        resume: Continue a directory that already holds records (skip recorded runs; runs
            lost to the infrastructure are run again).
        max_runs: Execute at most this many pending runs, then finalise (partial tables).
        progress: A :class:`~spacecraft_fdi.progress.Progress`, or True (a bar, even when
            stderr is not a terminal), False (none), ``None`` (the command's
            progress, :func:`spacecraft_fdi.progress.using`; else a bar only when stderr is a
            terminal).
        figures: Write ``figures/*.png``.
        on_records: Called with each finished run's records (after they are on disk).
        retries: Re-submissions of a run lost to the infrastructure (worker lost, timeout).
        run_timeout_s: Wall-time limit of one run, s (``None``: none).
        no_worker_timeout_s: Stop when the cluster has had no worker this long, s.
        connect_timeout_s: Time to reach ``scheduler``, s (then a one-line error).
        run_fn: What a task runs (:func:`~spacecraft_fdi.campaign.run.execute_run`; must be
            picklable by value or importable on the workers).
        batch_s: Simulated time packed into one task, s (:data:`BATCH_S`; 0: one run per
            task). The records do not depend on it.

    Raises:
        CampaignError: a non-empty ``out_dir`` without ``resume``, a different campaign's
            directory, a bad option, an unreachable scheduler, a cluster without workers for
            ``no_worker_timeout_s``, a run whose identity does not fit the table, or a failed
            final write (the records stay in ``records.jsonl``).
    """
    out = Path(out_dir)
    if workers is not None and workers < 0:
        raise CampaignError(f"campaign: --workers must be >= 0, got {workers}")
    if max_runs is not None and max_runs < 0:
        raise CampaignError(f"campaign: --max-runs must be >= 0, got {max_runs}")
    if isinstance(retries, bool) or not isinstance(retries, int) or not 0 <= retries <= 100:
        raise CampaignError(f"campaign: --retries must be an integer in 0..100, got {retries!r}")
    for name, value in (("--run-timeout", run_timeout_s),
                        ("--no-worker-timeout", no_worker_timeout_s),
                        ("--connect-timeout", connect_timeout_s)):
        if value is not None and not (isinstance(value, (int, float))
                                      and 0 < value < float("inf")):
            raise CampaignError(f"campaign: {name} must be a finite number of seconds > 0, "
                                f"got {value!r}")
    if scheduler is not None:
        scheduler = check_scheduler_address(scheduler)
    if isinstance(batch_s, bool) or not isinstance(batch_s, (int, float)) \
            or not 0 <= batch_s < float("inf"):
        raise CampaignError(f"campaign: --batch-seconds must be a finite number of seconds "
                            f">= 0, got {batch_s!r}")
    _preflight(campaign)
    done = _prepare(campaign, out, resume)
    pending = [r for r in campaign.runs if r.run_id not in done]
    skipped = len(campaign.runs) - len(pending)
    if max_runs is not None:
        pending = pending[:max_runs]
    n_workers = (os.cpu_count() or 1) if workers is None else workers
    sink = _Sink(out / RECORDS)
    counts = {"ran": 0, "failed": 0, "lost": 0}
    stats = {"retried": 0}
    by_index = {r.index: r for r in pending}
    t0 = time.perf_counter()
    with _progress(progress).task(f"campaign {campaign.name}", len(pending),
                                  unit="runs") as step:
        _execute(pending, campaign, scheduler, n_workers, run_fn, retries, run_timeout_s,
                 no_worker_timeout_s, stats, by_index, sink, counts, step, on_records,
                 float(batch_s), connect_timeout_s)
    ran, failed, lost = counts["ran"], counts["failed"], counts["lost"]
    wall = time.perf_counter() - t0
    records = finalize(campaign, out, figures=figures)
    remaining = len(campaign.runs) - skipped - ran + lost
    return CampaignOutcome(out_dir=out, ran=ran, skipped=skipped, remaining=remaining,
                           failed=failed, wall_s=wall, records=tuple(records),
                           infrastructure=lost, retried=stats["retried"])


def _execute(pending: Sequence[RunSpec], campaign: Campaign, scheduler: str | None,
             n_workers: int, run_fn: RunFn, retries: int, run_timeout_s: float | None,
             no_worker_timeout_s: float, stats: dict[str, int], by_index: dict[int, RunSpec],
             sink: _Sink, counts: dict[str, int], step: Step,
             on_records: Callable[[list[dict[str, Any]]], None] | None,
             batch_s: float = 0.0, connect_timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Run ``pending`` and stream their records into ``sink`` (``counts``: ran, failed,
    lost; ``step``: the progress, runs done)."""
    try:
        if not pending:
            stream: Iterator[list[dict[str, Any]]] = iter(())
        elif scheduler is None and n_workers == 0:
            stream = _serial(pending, campaign, run_fn, retries, run_timeout_s, stats)
        else:
            stream = _distributed(pending, campaign, workers=max(n_workers, 1),
                                  scheduler=scheduler, run_fn=run_fn, retries=retries,
                                  timeout_s=run_timeout_s,
                                  no_worker_timeout_s=no_worker_timeout_s, stats=stats,
                                  batch_s=batch_s, connect_timeout_s=connect_timeout_s)
        for recs in stream:
            recs = _checked(recs, by_index, campaign)
            sink.write(recs)
            counts["ran"] += 1
            counts["failed"] += sum(1 for r in recs if r.get("error"))
            counts["lost"] += any(r.get("failure") == INFRASTRUCTURE for r in recs)
            step(counts["ran"], "")
            if on_records is not None:
                on_records(recs)
    finally:
        sink.close()


def _preflight(campaign: Campaign) -> None:
    """Every run's identity fields through the table schema, before anything runs."""
    rows = [_failed(r, c, "", 0.0) for r in campaign.runs for c in campaign.configurations]
    try:
        _table(rows)
    except CampaignError as exc:
        raise CampaignError(f"{campaign.path or campaign.name}: {exc}") from None


def _checked(recs: list[dict[str, Any]], by_index: dict[int, RunSpec], campaign: Campaign
             ) -> list[dict[str, Any]]:
    """A run's records, each through the table schema; one that does not fit becomes a run
    failure naming the field (the final ``runs.parquet`` must always be writable)."""
    out = []
    for r in recs:
        try:
            _table([r])
        except CampaignError as exc:
            run = by_index.get(int(r.get("index", -1)))
            setup = next((c for c in campaign.configurations
                          if c.name == r.get("configuration")), None)
            if run is None or setup is None:
                raise CampaignError(f"campaign: a record of no pending run ({exc})") from None
            bad = _failed(run, setup, f"RecordError: {exc}", float(r.get("wall_time_s") or 0.0))
            bad["attempts"] = r.get("attempts")
            r = bad
        out.append(r)
    return out


def finalize(campaign: Campaign | None, out_dir: Path, *, figures: bool = True
             ) -> list[dict[str, Any]]:
    """Write ``runs.parquet``, ``summary.json`` and the figures from ``records.jsonl``.

    A run recorded more than once (re-executed after a torn write, or after an infrastructure
    failure on ``--resume``) keeps its first record that is not an infrastructure failure.

    Raises:
        CampaignError: a table that cannot be written (one line; ``records.jsonl`` is intact).
    """
    from spacecraft_fdi.campaign.stats import summarize_records

    records = sorted(read_records(out_dir), key=lambda r: (r["index"], r["configuration"]))
    best: dict[tuple[str, str], dict[str, Any]] = {}
    for r in records:
        k = (r["run_id"], r["configuration"])
        old = best.get(k)
        if old is None or (old.get("failure") == INFRASTRUCTURE
                           and r.get("failure") != INFRASTRUCTURE):
            best[k] = r
    unique = sorted(best.values(), key=lambda r: (r["index"], r["configuration"]))
    n = len(records)
    try:
        write_table(unique, out_dir / TABLE)
        summary = summarize_records(unique, campaign=campaign)
        (out_dir / "summary.json").write_text(
            json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    except OSError as exc:
        raise CampaignError(f"{out_dir}: cannot write the tables: {exc.strerror or exc}; the "
                            f"{n} records are kept in {RECORDS} (--resume writes them again)"
                            ) from None
    if figures:
        from spacecraft_fdi.campaign.figures import write_figures

        write_figures(unique, summary, out_dir / "figures")
    return unique


_JSON_COLUMNS = ("estimates",)
"""Columns whose values are mappings with open keys: stored as JSON text in Parquet."""


def _table(records: Sequence[dict[str, Any]]) -> Any:
    """The records as a pyarrow table with the explicit schema (``estimates`` as JSON text).

    Raises:
        CampaignError: a value that does not fit its column (names the run and the field).
    """
    pa = need("pyarrow")

    s, f, i, b = pa.string(), pa.float64(), pa.int64(), pa.bool_()
    schema = pa.schema([
        ("index", i), ("run_id", s), ("configuration", s), ("kind", s), ("entry", s),
        ("components", pa.list_(s)), ("faults", pa.list_(s)), ("types", pa.list_(s)),
        ("size", s), ("magnitudes", pa.list_(f)), ("onsets_s", pa.list_(f)), ("seed", i),
        ("duration_s", f), ("detected", b), ("detection_delay_s", f), ("first_residual", s),
        ("fired", pa.list_(s)), ("candidates", pa.list_(pa.list_(s))),
        ("diagnoses", pa.list_(pa.list_(s))), ("best_diagnosis", pa.list_(s)),
        ("isolation_source", s), ("estimates", s), ("unexplained", b),
        ("false_alarms", i), ("message_time_s", f), ("correct_isolation", b),
        ("exact_isolation", b), ("pair_in_diagnoses", b), ("error", s), ("failure", s),
        ("attempts", i), ("wall_time_s", f),
    ])
    cols: dict[str, list[Any]] = {name: [] for name in schema.names}
    for r in records:
        for name in schema.names:
            v = r.get(name)
            if name in _JSON_COLUMNS:
                v = json.dumps(v or {}, sort_keys=True)
            cols[name].append(v)
    try:
        return pa.Table.from_pydict(cols, schema=schema)
    except (pa.ArrowException, OverflowError, TypeError, ValueError):
        pass
    for r in records:   # find the record and the field at fault
        for name, typ in zip(schema.names, schema.types):
            v = r.get(name)
            if name in _JSON_COLUMNS:
                continue
            try:
                pa.array([v], type=typ)
            except (pa.ArrowException, OverflowError, TypeError, ValueError) as exc:
                msg = " ".join(str(exc).split())[:200]
                raise CampaignError(f"run {r.get('run_id')!r} ({r.get('configuration')}): "
                                    f"field '{name}' = {str(v)[:80]} does not fit the "
                                    f"{typ} column of {TABLE} ({type(exc).__name__}: {msg})"
                                    ) from None
    raise CampaignError(f"the records do not fit the {TABLE} schema")


def write_table(records: Sequence[dict[str, Any]], path: Path) -> None:
    """``runs.parquet`` (explicit schema, :func:`_table`). Atomic replace.

    Raises:
        CampaignError: a record that does not fit the schema.
        OSError: the file cannot be written.
    """
    pq = need("pyarrow.parquet")

    table = _table(records)
    tmp = path.with_suffix(".parquet.tmp")
    try:
        pq.write_table(table, tmp)
        tmp.replace(path)
    finally:
        if tmp.is_file():
            tmp.unlink()
