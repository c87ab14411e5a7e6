# SPDX-License-Identifier: Apache-2.0
"""Benchmark: campaign runs per CPU-second before and after issue 26, the flight campaign's cost.

A slice of the flight campaign (``config/campaigns/flight.yaml``: the standard fault grid and
500 nominal runs of 7210 s = 1001.4 h): every ``--every``-th fault or pair run and the first
``--nominal`` nominal runs, each executed in-process by ``execute_run`` (simulate once, replay
under the three configurations: what a worker does per task), under this tree and under a
baseline tree (``--baseline REV``, default the commit before issue 26's engine:
``git archive`` of it into a temporary directory, its C extensions built, run in a subprocess
with the same slice; the campaign file is this tree's, so both run the same runs). Both
measurements run at the same time (the same load on both).

Figures: CPU seconds (user + system of the measuring process, ``time.process_time``) per
run, by kind; runs per CPU-second; the ratio after / before. CPU time is what the load steals
least of (a process not scheduled uses none), so the ratio survives a busy machine better than
wall times do; the 1-min load average before and after is recorded all the same. The records
of both trees are compared (``comparable``: equal, or the first difference is printed and the
benchmark fails).

Projection: the flight campaign's CPU seconds = fault runs x the mean CPU per fault run +
nominal runs x the mean CPU per nominal run (the slice's own means), and its wall time on two
workers that each get a whole core (CPU / 2, plus the cluster's cold start), the goal being
<= 30 min.

Writes its section of RESULTS.md (``--no-write`` to skip).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HEADING = "## bench/bench_campaign_throughput.py: campaign runs per CPU-second (issue 26)"
BASELINE = "62a9f9a"
"""The commit before issue 26's engine (one replay per configuration, one run per task)."""


def _slice(campaign, every: int, nominal: int):
    faults = [r for r in campaign.runs if r.kind != "nominal"]
    noms = [r for r in campaign.runs if r.kind == "nominal"]
    return faults[::every] + noms[:nominal]


def measure(campaign_file: str, every: int, nominal: int, out: str) -> None:
    """The slice, run by run in this process (this interpreter's ``spacecraft_fdi``)."""
    from spacecraft_fdi.campaign.run import comparable, execute_run, pipeline_for, sim_config_for
    from spacecraft_fdi.campaign.spec import load_campaign

    c = load_campaign(campaign_file)
    runs = _slice(c, every, nominal)
    for s in c.configurations:          # the worker's cold start: not timed
        pipeline_for(s)
    sim_config_for(c.sim_config)
    execute_run(runs[0], c.configurations, c.sim_config)
    per, records = [], []
    for run in runs:
        c0 = time.process_time()
        recs = execute_run(run, c.configurations, c.sim_config)
        per.append({"index": run.index, "kind": run.kind, "duration_s": run.duration_s,
                    "cpu_s": time.process_time() - c0})
        records.extend(recs)
    Path(out).write_text(json.dumps({"per_run": per, "records": comparable(records)},
                                    sort_keys=True), encoding="utf-8")


def _baseline_tree(rev: str, where: Path) -> Path:
    tree = where / f"baseline-{rev}"
    tree.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    subprocess.run([sys.executable, "setup.py", "-q", "build_ext", "--inplace"], cwd=tree,
                   check=True, capture_output=True)
    return tree


def _start(tree: Path, args: argparse.Namespace, out: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    env.setdefault("SPACECRAFT_FDI_CACHE", str(tree / ".cache-fdi"))
    return subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--measure",
                             str(out), "--campaign", args.campaign, "--every", str(args.every),
                             "--nominal", str(args.nominal)], cwd=tree, env=env)


def _stats(per: list[dict]) -> dict[str, dict[str, float]]:
    out = {}
    for kind in ("fault", "nominal"):
        xs = [p for p in per if (p["kind"] == "nominal") == (kind == "nominal")]
        if xs:
            cpu = sum(p["cpu_s"] for p in xs)
            sim = sum(p["duration_s"] for p in xs)
            out[kind] = {"runs": len(xs), "cpu_s": cpu, "per_run": cpu / len(xs),
                         "sim_per_cpu": sim / cpu}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--campaign", default=str(ROOT / "config" / "campaigns" / "flight.yaml"))
    parser.add_argument("--every", type=int, default=46, help="every k-th fault/pair run "
                        "(default 46: 20 of the 920)")
    parser.add_argument("--nominal", type=int, default=1, help="nominal runs (default 1)")
    parser.add_argument("--baseline", default=BASELINE, metavar="REV",
                        help=f"commit to compare with (default {BASELINE})")
    parser.add_argument("--before", metavar="JSON", default=None,
                        help="reuse a baseline measurement saved by --save-before (same "
                        "slice; the baseline tree does not change) instead of running it")
    parser.add_argument("--save-before", metavar="JSON", default=None,
                        help="keep the baseline measurement in JSON")
    parser.add_argument("--measure", metavar="JSON", help=argparse.SUPPRESS)
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = parser.parse_args()
    if args.measure:
        measure(args.campaign, args.every, args.nominal, args.measure)
        return
    sys.path.insert(0, str(ROOT / "bench"))
    from results import write_section

    from spacecraft_fdi.campaign.spec import load_campaign

    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        procs = {"after": _start(ROOT, args, Path(tmp) / "after.json")}
        if args.before is None:
            base = _baseline_tree(args.baseline, Path(tmp))
            procs["before"] = _start(base, args, Path(tmp) / "before.json")
        for name, p in procs.items():
            if p.wait() != 0:
                raise SystemExit(f"bench: the {name} measurement failed (exit {p.returncode})")
        wall = time.perf_counter() - t0
        got = {k: json.loads((Path(tmp) / f"{k}.json").read_text()) for k in procs}
        if args.before is not None:
            got["before"] = json.loads(Path(args.before).read_text())
        if args.save_before:
            Path(args.save_before).write_text(json.dumps(got["before"]), encoding="utf-8")
    load1 = os.getloadavg()
    a, b = got["after"]["records"], got["before"]["records"]
    if a != b:
        diff = next((x, y) for x, y in zip(b, a, strict=False) if x != y)
        keys = sorted(k for k in diff[0] if diff[0].get(k) != diff[1].get(k))
        raise SystemExit(f"bench: records differ from the baseline, first {diff[0]['run_id']} "
                         f"{diff[0]['configuration']}: {keys}")
    st = {k: _stats(v["per_run"]) for k, v in got.items()}
    flight = load_campaign(args.campaign)
    n_fault = sum(1 for r in flight.runs if r.kind != "nominal")
    n_nom = sum(1 for r in flight.runs if r.kind == "nominal")
    runs_slice = len(got["after"]["per_run"])
    how = ("before and after measured side by side" if args.before is None else
           "before reused from an earlier measurement of the same slice on this machine")
    lines = [HEADING, "",
             f"`python bench/bench_campaign_throughput.py --every {args.every} --nominal "
             f"{args.nominal}` (Python {platform.python_version()}, 2 shared cores; 1-min load "
             f"average {load0[0]:.1f} before, {load1[0]:.1f} after: other sessions' jobs "
             f"shared the cores; {wall:.0f} s wall; {how}). Slice "
             f"of `{Path(args.campaign).name}`: {runs_slice} runs "
             f"({st['after'].get('fault', {}).get('runs', 0)} fault/pair of 600 s, "
             f"{st['after'].get('nominal', {}).get('runs', 0)} nominal of 7210 s) x "
             f"{len(flight.configurations)} configurations, run in-process by `execute_run`; "
             f"before = commit `{args.baseline}` (one replay per distinct configuration, one "
             f"run per task). Records identical (checked).", "",
             "| runs | tree | CPU s per run | simulated s per CPU s | runs per CPU s | "
             "after / before |", "|---|---|---:|---:|---:|---:|"]
    for kind, label in (("fault", "fault/pair, 600 s"), ("nominal", "nominal, 7210 s")):
        if kind not in st["after"]:
            continue
        for tree in ("before", "after"):
            s = st[tree][kind]
            ratio = (st["before"][kind]["per_run"] / s["per_run"]) if tree == "after" else None
            lines.append(f"| {label} | {tree} | {s['per_run']:.2f} | {s['sim_per_cpu']:,.0f} | "
                         f"{1 / s['per_run']:.2f} | {'' if ratio is None else f'{ratio:.2f}'} |")
    proj = {}
    for tree in ("before", "after"):
        s = st[tree]
        proj[tree] = n_fault * s["fault"]["per_run"] + n_nom * s["nominal"]["per_run"]
    lines += ["",
              f"Flight campaign ({len(flight.runs)} runs: {n_fault} fault/pair, {n_nom} nominal; "
              f"{sum(r.duration_s for r in flight.runs) / 3600:.0f} h simulated) from these "
              f"per-run figures: **{proj['after']:,.0f} CPU s** after ({proj['before']:,.0f} "
              f"before, x{proj['before'] / proj['after']:.2f}); on 2 workers with a core each "
              f"**{proj['after'] / 2 / 60:.1f} min** ({proj['before'] / 2 / 60:.1f} min before) "
              f"plus the cold start; goal <= 30 min: "
              f"{'met' if proj['after'] / 2 <= 1800 else 'NOT met'} (projection from CPU time "
              f"measured under the load above; a loaded machine gives the workers less than a "
              f"core each, and the wall time grows by that factor)."]
    section = "\n".join(lines) + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)


if __name__ == "__main__":
    main()
