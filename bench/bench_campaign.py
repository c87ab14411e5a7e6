# SPDX-License-Identifier: Apache-2.0
"""Benchmark: campaign throughput on dask.distributed, speedup 2 vs 1 worker, standard campaign.

Default (``python bench/bench_campaign.py``): a reduced standard campaign (the packaged
``config/campaigns/standard.yaml`` with one seed per cell and ``--nominal`` nominal runs;
every component x fault type x size, the pairs) is run three times in one invocation: serially
(in-process), on a ``LocalCluster`` of 1 worker and of 2 workers (processes, one thread each).
The clusters are started and warmed (every worker builds its pipelines) before the clock starts,
then the campaign is submitted to them through ``scheduler=`` (the ``--scheduler`` path), so
the figures are the throughput of the runs themselves; the cold start (cluster + pipelines) is
reported apart. Records of the three executions must be equal (checked). From the measured
throughput (simulated s per wall s) it extrapolates the standard campaign's wall time on 2
workers. Goal (issue 12): speedup >= 1.7; standard campaign <= 20 min on 2 workers.

``--standard DIR`` runs the full standard campaign on 2 workers into DIR (resumable: run it
again to continue) and copies its ``summary.json`` and ``figures/`` to ``bench/campaign_standard/``;
``--campaign flight`` makes it the flight campaign (``config/campaigns/flight.yaml``: the
standard fault grid and 1000 nominal hours), ``--skip-reduced`` skips the reduced measurement.

Writes its section of RESULTS.md (``--no-write`` to skip).
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

from results import RESULTS, write_section

from spacecraft_fdi.campaign.engine import run_campaign
from spacecraft_fdi.campaign.run import comparable
from spacecraft_fdi.campaign.spec import Campaign, campaign_from_dict, describe, load_campaign
from spacecraft_fdi.model.loader import read_yaml
from spacecraft_fdi.resources import config_path

HEADING = "## bench/bench_campaign.py: Monte Carlo campaign throughput"
STANDARD_OUT = Path(__file__).resolve().parent / "campaign_standard"


def reduced(nominal: int, seeds: int, every: int) -> Campaign:
    """The standard campaign with ``seeds`` seed(s) per cell, every ``every``-th fault or pair
    run, and ``nominal`` nominal runs."""
    from dataclasses import replace

    path = config_path("campaigns", "standard.yaml")
    doc = read_yaml(path)
    doc["name"] = "standard-reduced"
    doc["seeds"] = {"first": 1, "count": seeds}
    doc["nominal"] = {**doc["nominal"], "count": nominal}
    c = campaign_from_dict(doc, source=path)
    runs = [r for r in c.runs if r.kind == "nominal" or r.index % every == 0]
    return replace(c, runs=tuple(replace(r, index=i) for i, r in enumerate(runs)))


def _warm(cluster_workers: int, campaign: Campaign):
    from distributed import Client, LocalCluster

    from spacecraft_fdi.campaign.run import pipeline_for, sim_config_for

    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=cluster_workers, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    client = Client(cluster)

    def warm(configs, sim):
        for c in configs:
            pipeline_for(c)
        sim_config_for(sim)
        return os.getpid()

    client.run(warm, campaign.configurations, campaign.sim_config)
    return cluster, client, time.perf_counter() - t0


def _cpu() -> float:
    """CPU seconds (user + system) this process has used."""
    import resource

    u = resource.getrusage(resource.RUSAGE_SELF)
    return u.ru_utime + u.ru_stime


def measure(campaign: Campaign, lines: list[str]) -> None:
    sim_s = sum(r.duration_s for r in campaign.runs)
    results = {}
    cpu: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), _cpu()
        serial = run_campaign(campaign, Path(tmp) / "serial", workers=0, progress=False,
                              figures=False)
        results["serial (in-process)"] = (time.perf_counter() - t0, None)
        cpu["serial (in-process)"] = [_cpu() - c0]
        base = comparable(serial.records)
        print(f"serial: {results['serial (in-process)'][0]:.1f} s", flush=True)
        for n in (1, 2):
            cluster, client, cold = _warm(n, campaign)
            try:
                before = client.run(_cpu)
                t0 = time.perf_counter()
                out = run_campaign(campaign, Path(tmp) / f"w{n}",
                                   scheduler=cluster.scheduler_address, progress=False,
                                   figures=False)
                wall = time.perf_counter() - t0
                after = client.run(_cpu)
                used = [after[w] - before[w] for w in after]
            finally:
                client.close()
                cluster.close()
            got = comparable(out.records)
            if got != base:
                diff = next((a, b) for a, b in zip(base, got, strict=False) if a != b)
                keys = sorted(k for k in diff[0] if diff[0].get(k) != diff[1].get(k))
                raise AssertionError(f"{n} worker(s): records differ from serial, first "
                                     f"{diff[0]['run_id']} {diff[0]['configuration']}: "
                                     + "; ".join(f"{k}: {diff[0].get(k)!r} != "
                                                 f"{diff[1].get(k)!r}" for k in keys))
            results[f"LocalCluster {n} worker{'s' if n > 1 else ''}"] = (wall, cold)
            cpu[f"LocalCluster {n} worker{'s' if n > 1 else ''}"] = used
            print(f"{n} workers: {wall:.1f} s (cold start {cold:.1f} s)", flush=True)
    load = os.getloadavg()[0]
    one = results["LocalCluster 1 worker"][0]
    two = results["LocalCluster 2 workers"][0]
    lines.append(f"Campaign: {describe(campaign)}.")
    lines.append("")
    lines.append("| execution | wall s | runs/s | simulated s per wall s | CPU s per worker | "
                 "cores obtained | cold start s |")
    lines.append("|---|---:|---:|---:|---:|---:|---:|")
    for name, (wall, cold) in results.items():
        lines.append(f"| {name} | {wall:.1f} | {len(campaign.runs) / wall:.2f} | "
                     f"{sim_s / wall:,.0f} | {' + '.join(f'{c:.1f}' for c in cpu[name])} | "
                     f"{sum(cpu[name]) / wall:.2f} | {'-' if cold is None else f'{cold:.1f}'} |")
    speedup = one / two
    c1 = sum(cpu["LocalCluster 1 worker"])
    c2 = cpu["LocalCluster 2 workers"]
    idle = c1 / max(c2)  # each worker on a core of its own: makespan = the busiest worker's CPU
    standard = load_campaign("standard")
    std_s = sum(r.duration_s for r in standard.runs)
    est = std_s / (sim_s / two)
    est_idle = std_s * (sum(c2) / sim_s) / 2
    lines.append("")
    lines.append(f"Speedup 2 vs 1 worker: **{speedup:.2f}** (goal >= 1.7: "
                 f"{'met' if speedup >= 1.7 else 'NOT met'}); 1-min load average at the end "
                 f"{load:.1f} on 2 cores (other jobs share them: the speedup falls with load). "
                 f"Records of the three executions are identical (checked). Cold start = "
                 f"LocalCluster start + each worker building the three pipelines, paid once.")
    lines.append("")
    lines.append(f"The wall-clock speedup is bounded by the cores the workers obtained (column "
                 f"'cores obtained' = CPU s / wall s; 2.0 on an idle machine). Idle-machine "
                 f"projection from the CPU the tasks used (makespan = the busiest worker's CPU "
                 f"time, so load imbalance and the scheduler's overhead are included): speedup "
                 f"**{idle:.2f}** (goal >= 1.7: {'met' if idle >= 1.7 else 'NOT met'}); the "
                 f"standard campaign in **{est_idle / 60:.1f} min** on 2 idle workers (goal <= "
                 f"20 min: {'met' if est_idle <= 1200 else 'NOT met'}).")
    lines.append("")
    lines.append(f"Extrapolated standard campaign ({len(standard.runs)} runs, "
                 f"{std_s / 3600:.0f} h simulated, x {len(standard.configurations)} "
                 f"configurations) on 2 workers at this throughput: **{est / 60:.1f} min** "
                 f"(goal <= 20 min: {'met' if est <= 1200 else 'NOT met'}), plus the cold start.")


def standard(out_dir: Path, lines: list[str], name: str = "standard") -> None:
    c = load_campaign(name)
    t0 = time.perf_counter()
    outcome = run_campaign(c, out_dir, workers=2, resume=(out_dir / "records.jsonl").exists())
    wall = time.perf_counter() - t0
    STANDARD_OUT.mkdir(exist_ok=True)
    shutil.copy(out_dir / "summary.json", STANDARD_OUT / "summary.json")
    shutil.copy(out_dir / "runs.parquet", STANDARD_OUT / "runs.parquet")
    if (STANDARD_OUT / "figures").exists():
        shutil.rmtree(STANDARD_OUT / "figures")
    shutil.copytree(out_dir / "figures", STANDARD_OUT / "figures")
    lines.append("")
    lines.append(f"Campaign {c.name} on 2 workers: {outcome.ran} runs in {wall / 60:.1f} min "
                 f"({outcome.skipped} resumed, {outcome.failed} failed records; 1-min load "
                 f"average at the end {os.getloadavg()[0]:.1f}); summary and figures in "
                 f"bench/campaign_standard/.")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    parser.add_argument("--nominal", type=int, default=2, help="nominal runs in the reduced "
                        "campaign (default 2)")
    parser.add_argument("--seeds", type=int, default=1, help="seeds per cell (default 1)")
    parser.add_argument("--every", type=int, default=1, help="keep every k-th fault/pair run "
                        "of the reduced campaign (default 1: all; 4 on a busy machine)")
    parser.add_argument("--standard", metavar="DIR", default=None,
                        help="also run the full standard campaign into DIR (2 workers)")
    parser.add_argument("--campaign", default="standard", choices=("standard", "flight"),
                        help="the campaign --standard runs and commits (default standard; "
                        "flight: the standard fault grid and 1000 nominal hours)")
    parser.add_argument("--skip-reduced", action="store_true",
                        help="with --standard: do not measure the reduced campaign first")
    args = parser.parse_args()
    lines = [HEADING, "",
             f"`python bench/bench_campaign.py` (Python {platform.python_version()}, 2 shared "
             "cores): in-memory simulate + batch replay under the paper ARRs, the packaged "
             "selection and the gyro-separating set, runs packed into tasks of --batch-seconds "
             "(default 3600 s).", ""]
    if not (args.skip_reduced and args.standard):
        measure(reduced(args.nominal, args.seeds, args.every), lines)
    if args.standard:
        standard(Path(args.standard), lines, args.campaign)
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)
        print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
