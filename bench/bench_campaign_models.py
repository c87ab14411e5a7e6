# SPDX-License-Identifier: Apache-2.0
"""Campaigns of the packaged examples on the model-driven simulator (issue 22 item 7).

``python bench/bench_campaign_models.py DIR`` runs (or resumes: run it again after an
interruption) every packaged model campaign, ``config/campaigns/<model>.yaml`` for each model of
``config/models/`` other than the probe (whose summary is the standard campaign's,
``bench/campaign_standard/``), on 2 workers into ``DIR/<model>/``, copies its ``summary.json``,
``runs.parquet`` and ``figures/`` to ``bench/campaign_<model>/`` and writes the section
"Model campaigns" of bench/RESULTS.md from the summaries. ``--wall S`` records the wall time
of a campaign that was run by ``spacecraft-fdi campaign`` into the same directory instead
(the resume then runs nothing and only re-reads the records). ``--only NAME`` runs (or
re-reads) that model's campaign alone and replaces only its subsection, keeping the others';
``--workers N`` (default 2) sets the local workers.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import time
from pathlib import Path
from typing import Any

from results import write_section

from spacecraft_fdi.campaign.engine import run_campaign
from spacecraft_fdi.campaign.spec import describe, load_campaign
from spacecraft_fdi.resources import config_path

HEADING = "## Model campaigns: the packaged examples on the model-driven simulator"
BENCH = Path(__file__).resolve().parent


def model_campaigns() -> list[str]:
    """Packaged models (not the probe) that have a packaged campaign of their name."""
    from spacecraft_fdi.resources import packaged_model_path

    probe = packaged_model_path().resolve()
    return [m.stem for m in sorted(config_path("models").glob("*.yaml"))
            if m.resolve() != probe and config_path("campaigns", m.name).is_file()]


def _pct(cell: dict[str, Any]) -> str:
    p = cell["p"]
    return "—" if p is None else f"{100 * p:.1f} % ({cell['k']}/{cell['n']})"


def _delay(cell: dict[str, Any]) -> str:
    d = cell["delay_s"]
    return "—" if d["median"] is None else f"{d['median']:.1f} / {d['max']:.1f}"


def section_for(name: str, summary: dict[str, Any], desc: str, wall: str, workers: int = 2
                ) -> list[str]:
    lines = [f"### {name} (config/campaigns/{name}.yaml)", "",
             f"`spacecraft-fdi campaign {name} --out DIR --workers {workers}`; {desc}. {wall} "
             f"Outputs in `bench/campaign_{name}/` (`summary.json`, `runs.parquet`, "
             "`figures/`).", "",
             "| configuration | false alarms / nominal h (95 % UB per h) | detection, "
             "medium+large | correct isolation | exact | pairs: true pair in diagnoses |",
             "|---|---|---:|---:|---:|---:|"]
    for cname, s in summary["configurations"].items():
        fa, g = s["nominal"], s["medium_and_large"]
        lines.append(f"| {cname} | {fa['false_alarms']} / {fa['hours']:.1f} h "
                     f"({fa['upper95_per_h']:.3g}/h) | {_pct(g['detection'])} | "
                     f"{_pct(g['correct_isolation'])} | {_pct(g['exact_isolation'])} | "
                     f"{_pct(s['pairs']['true_pair_in_diagnoses'])} |")
    for cname, s in summary["configurations"].items():
        lines += ["", f"Per fault type and size ({cname}; delay s after onset: median / max "
                  "over the detected runs):", "",
                  "| type | size | detection | correct isolation | delay median / max |",
                  "|---|---|---:|---:|---:|"]
        for ftype, sizes in s["by_type"].items():
            for size in ("small", "medium", "large"):
                if size in sizes:
                    c = sizes[size]
                    lines.append(f"| {ftype} | {size} | {_pct(c['detection'])} | "
                                 f"{_pct(c['correct_isolation'])} | {_delay(c)} |")
        for what, label in (("detection", "detected"), ("correct_isolation", "isolated")):
            misses = [f"{key} {size} {c[what]['k']}/{c[what]['n']}"
                      for key, sizes in s["cells"].items() for size, c in sizes.items()
                      if size in ("medium", "large") and c[what]["k"] < c[what]["n"]]
            lines += ["", f"Medium/large cells not {label} every time: "
                      + ("; ".join(misses) if misses else "none") + "."]
        fa = s["nominal"]
        lines += ["", f"False alarms: {fa['false_alarms']} in {fa['hours']:.1f} nominal h "
                  f"({fa['runs']} runs); with none the one-sided 95 % bound is 2.996 / T = "
                  f"{fa['upper95_per_h']:.3g}/h: the bound is set by the nominal hours run "
                  "(0.03/h needs 100 h)."]
    figs = sorted((BENCH / f"campaign_{name}" / "figures").glob("*.png"))
    if figs:
        lines += [""] + [f"![{p.stem}](campaign_{name}/figures/{p.name})" for p in figs]
    return lines


def _subsections() -> dict[str, list[str]]:
    """The current RESULTS.md subsections of this section (``### NAME (...)``), by name."""
    from results import RESULTS

    text = RESULTS.read_text(encoding="utf-8") if RESULTS.exists() else ""
    start = text.find(HEADING)
    if start < 0:
        return {}
    end = text.find("\n## ", start + len(HEADING))
    body = text[start:end if end >= 0 else len(text)].splitlines()
    out: dict[str, list[str]] = {}
    cur: list[str] | None = None
    for line in body:
        if line.startswith("### "):
            cur = out.setdefault(line[4:].split(" ", 1)[0], [])
        if cur is not None:
            cur.append(line)
    return {k: _strip_blank(v) for k, v in out.items()}


def _strip_blank(lines: list[str]) -> list[str]:
    while lines and not lines[-1].strip():
        lines = lines[:-1]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="campaign output root (DIR/<model>/)")
    parser.add_argument("--wall", type=float, default=None, metavar="S",
                        help="wall time of a campaign already run into DIR/<model>/ by the CLI")
    parser.add_argument("--load", default=None, help="load average to record with --wall")
    parser.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    parser.add_argument("--only", default=None, metavar="NAME",
                        help="this model's campaign alone (the other subsections are kept)")
    parser.add_argument("--workers", type=int, default=2, metavar="N", help="local workers")
    args = parser.parse_args()
    lines = [HEADING, "",
             f"`python bench/bench_campaign_models.py DIR` (Python "
             f"{platform.python_version()}, the shared 2-core machine). The probe's campaign "
             "summary is the standard campaign's (section above, `bench/campaign_standard/`); "
             "each other packaged example has its own campaign file, run on the model-driven "
             "simulator (docs/campaigns.md, \"Model campaigns\").", ""]
    names = model_campaigns()
    if args.only is not None:
        if args.only not in names:
            parser.error(f"--only {args.only}: no packaged model campaign of that name "
                         f"({', '.join(names)})")
        names = [args.only]
    kept = _subsections()
    for name in model_campaigns():
        if name not in names:
            lines += [*kept.get(name, []), ""]
            continue
        c = load_campaign(name)
        out = args.out / name
        load = args.load or " ".join(f"{x:.1f}" for x in os.getloadavg())
        t0 = time.perf_counter()
        outcome = run_campaign(c, out, workers=args.workers,
                               resume=(out / "records.jsonl").exists())
        wall_s = args.wall if args.wall is not None else time.perf_counter() - t0
        dest = BENCH / f"campaign_{name}"
        dest.mkdir(exist_ok=True)
        for f in ("summary.json", "runs.parquet"):
            shutil.copy(out / f, dest / f)
        if (dest / "figures").exists():
            shutil.rmtree(dest / "figures")
        shutil.copytree(out / "figures", dest / "figures")
        import json

        summary = json.loads((dest / "summary.json").read_text(encoding="utf-8"))
        plural = "s" if args.workers != 1 else ""
        wall = (f"Wall time {wall_s / 60:.1f} min on {args.workers} worker{plural} (load "
                f"average {load}, shared "
                f"with other work); {outcome.failed} failed records, "
                f"{summary['infrastructure_failures']} lost.")
        lines += [*section_for(name, summary, describe(c), wall, args.workers), ""]
    section = "\n".join(lines).rstrip("\n") + "\n"
    print(section)
    if not args.no_write:
        write_section(HEADING, section)


if __name__ == "__main__":
    main()
