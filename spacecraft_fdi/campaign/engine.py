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
``scheduler="tcp://host:8786"`` submits to an existing cluster unchanged. One task per run;
pipelines are cached per worker process (:mod:`spacecraft_fdi.campaign.run`). A task that dies
(worker lost) is recorded with its error like a run that raises.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from spacecraft_fdi.campaign.run import _failed, execute_run
from spacecraft_fdi.campaign.spec import Campaign, RunSpec
from spacecraft_fdi.errors import CampaignError

RECORDS = "records.jsonl"
META = "campaign.json"
TABLE = "runs.parquet"


@dataclass(frozen=True)
class CampaignOutcome:
    """What one invocation did.

    Attributes:
        out_dir: Output directory.
        ran: Runs executed by this invocation.
        skipped: Runs already recorded (``--resume``).
        remaining: Runs still not recorded (``max_runs`` stopped early).
        failed: Records of this invocation with an error.
        wall_s: Wall time of the execution (s).
        records: Every record in ``DIR`` after this invocation (sorted).
    """

    out_dir: Path
    ran: int
    skipped: int
    remaining: int
    failed: int
    wall_s: float
    records: tuple[dict[str, Any], ...]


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
                            "pip install 'spacecraft_fdi[campaign]' (dask[distributed], "
                            "pyarrow, tqdm)") from None


def _progress(total: int, enabled: bool | None, desc: str) -> Any:
    tqdm = need("tqdm").tqdm

    show = sys.stderr.isatty() if enabled is None else enabled
    return tqdm(total=total, disable=not show, desc=desc, unit="run", dynamic_ncols=True,
                smoothing=0.05)


def _serial(pending: Sequence[RunSpec], campaign: Campaign) -> Iterator[list[dict[str, Any]]]:
    for run in pending:
        yield execute_run(run, campaign.configurations, campaign.sim_config)


def _distributed(pending: Sequence[RunSpec], campaign: Campaign, *, workers: int,
                 scheduler: str | None) -> Iterator[list[dict[str, Any]]]:
    import logging

    dd = need("distributed")
    Client, LocalCluster, as_completed = dd.Client, dd.LocalCluster, dd.as_completed
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except OSError as exc:
            raise CampaignError(f"campaign: --scheduler {scheduler}: cannot connect ({exc})"
                                ) from None
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        by_key = {}
        futures = []
        # longest runs first (dask runs tasks in submission order): no long nominal run is
        # left alone at the end while the other workers idle
        for run in sorted(pending, key=lambda r: (-r.duration_s, r.index)):
            fut = client.submit(execute_run, run, campaign.configurations, campaign.sim_config,
                                key=f"campaign-{campaign.digest[:12]}-{run.index}", pure=False,
                                retries=0)
            by_key[fut.key] = run
            futures.append(fut)
        for fut in as_completed(futures):
            run = by_key[fut.key]
            try:
                yield fut.result()
            except Exception as exc:  # noqa: BLE001 - lost worker etc.: recorded
                err = f"{type(exc).__name__}: {exc} (task failed on the cluster)"
                yield [_failed(run, s, err, 0.0) for s in campaign.configurations]
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_campaign(campaign: Campaign, out_dir: str | Path, *, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False,
                 max_runs: int | None = None, progress: bool | None = None,
                 figures: bool = True,
                 on_records: Callable[[list[dict[str, Any]]], None] | None = None
                 ) -> CampaignOutcome:
    """Run (or resume) a campaign into ``out_dir`` (module docstring).

    Args:
        workers: Local worker processes (``None``: ``os.cpu_count()``; ``0``: in-process).
        scheduler: Address of an existing dask scheduler (``workers`` is then ignored).
        resume: Continue a directory that already holds records (skip recorded runs).
        max_runs: Execute at most this many pending runs, then finalise (partial tables).
        progress: Progress bar (``None``: only when stderr is a terminal).
        figures: Write ``figures/*.png``.
        on_records: Called with each finished run's records (after they are on disk).

    Raises:
        CampaignError: a non-empty ``out_dir`` without ``resume``, a different campaign's
            directory, a bad ``workers``/``max_runs``, or an unreachable scheduler.
    """
    out = Path(out_dir)
    if workers is not None and workers < 0:
        raise CampaignError(f"campaign: --workers must be >= 0, got {workers}")
    if max_runs is not None and max_runs < 0:
        raise CampaignError(f"campaign: --max-runs must be >= 0, got {max_runs}")
    done = _prepare(campaign, out, resume)
    pending = [r for r in campaign.runs if r.run_id not in done]
    skipped = len(campaign.runs) - len(pending)
    if max_runs is not None:
        pending = pending[:max_runs]
    n_workers = (os.cpu_count() or 1) if workers is None else workers
    sink = _Sink(out / RECORDS)
    failed = ran = 0
    t0 = time.perf_counter()
    bar = _progress(len(pending), progress, campaign.name)
    try:
        if not pending:
            stream: Iterator[list[dict[str, Any]]] = iter(())
        elif scheduler is None and n_workers == 0:
            stream = _serial(pending, campaign)
        else:
            stream = _distributed(pending, campaign, workers=max(n_workers, 1),
                                  scheduler=scheduler)
        for recs in stream:
            sink.write(recs)
            ran += 1
            failed += sum(1 for r in recs if r.get("error"))
            bar.update(1)
            if on_records is not None:
                on_records(recs)
    finally:
        bar.close()
        sink.close()
    wall = time.perf_counter() - t0
    records = finalize(campaign, out, figures=figures)
    remaining = len(campaign.runs) - skipped - ran
    return CampaignOutcome(out_dir=out, ran=ran, skipped=skipped, remaining=remaining,
                           failed=failed, wall_s=wall, records=tuple(records))


def finalize(campaign: Campaign | None, out_dir: Path, *, figures: bool = True
             ) -> list[dict[str, Any]]:
    """Write ``runs.parquet``, ``summary.json`` and the figures from ``records.jsonl``."""
    from spacecraft_fdi.campaign.stats import summarize_records

    records = sorted(read_records(out_dir), key=lambda r: (r["index"], r["configuration"]))
    # a run re-executed after a torn write may appear twice: keep the first of each
    seen: set[tuple[str, str]] = set()
    unique = []
    for r in records:
        k = (r["run_id"], r["configuration"])
        if k not in seen:
            seen.add(k)
            unique.append(r)
    write_table(unique, out_dir / TABLE)
    summary = summarize_records(unique, campaign=campaign)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n",
                                          encoding="utf-8")
    if figures:
        from spacecraft_fdi.campaign.figures import write_figures

        write_figures(unique, summary, out_dir / "figures")
    return unique


_JSON_COLUMNS = ("estimates",)
"""Columns whose values are mappings with open keys: stored as JSON text in Parquet."""


def write_table(records: Sequence[dict[str, Any]], path: Path) -> None:
    """``runs.parquet`` (explicit schema; ``estimates`` as JSON text). Atomic replace."""
    pa = need("pyarrow")
    pq = need("pyarrow.parquet")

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
        ("exact_isolation", b), ("pair_in_diagnoses", b), ("error", s), ("wall_time_s", f),
    ])
    cols: dict[str, list[Any]] = {name: [] for name in schema.names}
    for r in records:
        for name in schema.names:
            v = r.get(name)
            if name in _JSON_COLUMNS:
                v = json.dumps(v or {}, sort_keys=True)
            cols[name].append(v)
    table = pa.Table.from_pydict(cols, schema=schema)
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    tmp.replace(path)
