# SPDX-License-Identifier: Apache-2.0
"""Report section "Monte Carlo campaign" (``spacecraft-fdi report --campaign DIR``).

Reads what ``spacecraft-fdi campaign`` wrote into ``DIR`` (``summary.json``, ``figures/*.png``)
and adds: the goals table per FDI configuration (false alarms per nominal hour with the 95 %
upper bound, detection and correct isolation over the medium and large sizes with their
Clopper-Pearson intervals, median delay), the detection table per fault type and size, the pair
results, and the campaign's figures (copied into the report's ``figures/`` as
``campaign_*.png``). Nothing is recomputed: the report shows the campaign as it was run.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from spacecraft_fdi.errors import ReportError


def load_campaign_summary(campaign_dir: str | Path) -> dict[str, Any]:
    """``DIR/summary.json`` of a campaign directory.

    Raises:
        ReportError: no such directory, no ``summary.json`` or not one written by ``campaign``.
    """
    d = Path(campaign_dir)
    path = d / "summary.json"
    if not d.is_dir():
        raise ReportError(f"report --campaign: {d}: no such directory")
    if not path.is_file():
        raise ReportError(f"report --campaign: {path}: missing (run spacecraft-fdi campaign "
                          f"FILE --out {d} first)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise ReportError(f"report --campaign: {path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("configurations"), dict):
        raise ReportError(f"report --campaign: {path}: not a campaign summary (no "
                          "'configurations')")
    return data


def _pct(r: Mapping[str, Any]) -> str:
    if r.get("p") is None:
        return "-"
    return f"{r['p']:.1%} [{r['lo95']:.1%}, {r['hi95']:.1%}] ({r['k']}/{r['n']})"


def _num(v: Any, fmt: str = "{:.3g}") -> str:
    return "-" if v is None else fmt.format(v)


def section_campaign(doc: Any, campaign_dir: str | Path, figures: Path, rel: str
                     ) -> tuple[list[str], dict[str, Any]]:
    """Append the section; return ``(figure file names, JSON for report.json)``."""
    d = Path(campaign_dir)
    s = load_campaign_summary(d)
    doc.heading("Monte Carlo campaign")
    doc.paragraph(
        f"Campaign **{s.get('campaign') or d.name}** (`{d}`): {s['runs']} runs, {s['records']} "
        f"records (run x FDI configuration), {s.get('errors', 0)} with an error"
        + ("" if s.get("complete", True) else "; **incomplete** (resume it to finish)")
        + ". Each run is simulated once in memory and replayed under every configuration. "
        "Proportions carry exact 95 % Clopper-Pearson intervals; the false-alarm rate its "
        "one-sided 95 % Poisson upper bound (2.996 / T h for no event). Definitions: "
        "`docs/campaigns.md`.")
    rows = []
    for name, c in s["configurations"].items():
        fa, g = c["nominal"], c["medium_and_large"]
        rows.append([name, f"{fa['false_alarms']} in {fa['hours']:.1f} h ({fa['seeds']} seeds)",
                     _num(fa.get("upper95_per_h")), _pct(g["detection"]),
                     _pct(g["correct_isolation"]), _num(g["delay_s"]["median"], "{:.1f}"),
                     _pct(c["pairs"].get("true_pair_in_diagnoses", {})),
                     str(c.get("errors", 0))])
    doc.table(["configuration", "false alarms (nominal)", "FA/h 95 % upper", "detection "
               "(medium+large)", "correct isolation (medium+large)", "median delay s",
               "pairs: true pair diagnosed", "errors"], rows,
              caption="Campaign goals per FDI configuration (issue 12: 0 false alarms with "
                      "upper bound <= 0.03/h over >= 100 h; detection >= 99 %, isolation >= "
                      "95 % on medium and large sizes).",
              align=["l", "r", "r", "r", "r", "r", "r", "r"])
    for name, c in s["configurations"].items():
        trows = []
        for ftype, sizes in c["by_type"].items():
            for size, cell in sizes.items():
                trows.append([ftype, size, _pct(cell["detection"]),
                              _pct(cell["correct_isolation"]),
                              _num(cell["delay_s"]["median"], "{:.1f}"),
                              _num(cell["delay_s"]["p90"], "{:.1f}"), str(cell["errors"])])
        if trows:
            doc.table(["fault type", "size", "detection", "correct isolation", "median delay s",
                       "p90 delay s", "errors"], trows,
                      caption=f"Single faults by type and size, **{name}** (all components).",
                      align=["l", "l", "r", "r", "r", "r", "r"])
    noise = s.get("noise") or {}
    if noise:
        doc.paragraph("Noise that sets the detection limit (per sample): " + "; ".join(
            f"{k} {v['sigma_per_sample']:.3g} {v['unit']}" for k, v in noise.items()) + ".")
    names: list[str] = []
    src = d / "figures"
    captions = {
        "detection": "Detection probability against fault size per fault type and component",
        "confusion": "Isolation confusion matrix (injected component -> best diagnosis)",
        "delays": "Detection-delay distributions per fault type and configuration",
        "false_alarms": "False alarms per nominal hour and 95 % upper bound",
        "comparison": "Configurations compared: detection, isolation, delay (medium + large)",
    }
    if src.is_dir():
        for png in sorted(src.glob("*.png")):
            target = f"campaign_{png.name}"
            shutil.copy(png, figures / target)
            names.append(target)
            stem = png.stem
            key = next((k for k in captions if stem.startswith(k)), None)
            config = stem[len(key) + 1:] if key and stem != key else ""
            cap = captions.get(key or "", stem) + (f": **{config}**" if config else "") + "."
            doc.figure(f"{rel}/{target}", cap)
    return names, {"dir": str(d), "summary": s}
