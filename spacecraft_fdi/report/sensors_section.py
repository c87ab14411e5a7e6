# SPDX-License-Identifier: Apache-2.0
"""Report section on sensor placement: minimal sets of extra measurements (``sensors``).

Numbers come from :func:`spacecraft_fdi.sensors.place_sensors` (the call ``spacecraft-fdi
sensors --level L --causality C --max-size 3`` makes), for every level and causality. The
search is bounded to sets of at most :data:`MAX_SIZE` extra sensors so that the full level
(15 unknowns) stays fast; ``complete`` in report.json says whether every size was tried.
"""

from __future__ import annotations

import time
from typing import Any

from spacecraft_fdi.model import FULL_LEVEL, Model
from spacecraft_fdi.report.document import Document

MAX_SIZE = 3
"""Largest number of extra sensors searched per set."""

CAUSALITIES = ("der", "mixed", "int")


def section_sensors(doc: Document, model: Model) -> dict[str, Any]:
    """Write the sensor-placement section; return ``{level: {causality: sensors JSON}}``."""
    from spacecraft_fdi.sensors import place_sensors

    doc.heading("Sensor placement")
    doc.paragraph(
        "Which unknown signals would, if measured, make every fault detectable and every "
        "ordered pair of faults isolable (as far as measuring every unknown would)? Each row "
        "lists the inclusion-minimal sets of extra measurements, smallest first, under one "
        "causality; ∅ means no extra sensor is needed. Structural test (MSO-based "
        f"diagnosability with a sensor equation y = x per new sensor), sets of up to {MAX_SIZE} "
        "sensors.")
    levels = list(dict.fromkeys([model.default_level, *model.levels, FULL_LEVEL]))
    out: dict[str, Any] = {"max_size": MAX_SIZE, "results": {}, "times_s": {}}
    rows = []
    for level in levels:
        sub = model.restrict(level)
        out["results"][level] = {}
        out["times_s"][level] = {}
        for c in CAUSALITIES:
            t0 = time.perf_counter()
            res = place_sensors(sub, causality=c, max_size=MAX_SIZE)
            out["times_s"][level][c] = round(time.perf_counter() - t0, 4)
            js = res.to_json()
            out["results"][level][c] = js
            sets = js["sets"]
            if sets == [[]]:
                text = "∅ (already fully diagnosable)"
            elif not sets:
                text = f"none of ≤ {MAX_SIZE} sensors reaches the target"
            else:
                shown = sets[:6]
                text = " · ".join("{" + " ".join(s) + "}" for s in shown)
                if len(sets) > 6:
                    text += f" · … ({len(sets)} sets)"
            now = []
            if js["undetectable_now"]:
                now.append("undetectable " + " ".join(js["undetectable_now"]))
            if js["non_isolable_now"]:
                pairs = js["non_isolable_now"]
                now.append(f"{len(pairs)} ordered pair(s) not isolable")
            rows.append([f"**{level}**" if c == CAUSALITIES[0] else "", c,
                         "; ".join(now) or "fully diagnosable", text])
    doc.table(["level", "causality", "now", "minimal sets of extra measurements"], rows)
    best = out["results"][model.default_level]
    hints = []
    for c in CAUSALITIES:
        sets = best[c]["sets"]
        if sets and sets != [[]]:
            hints.append(f"under {c} causality at level {model.default_level}, measuring "
                         f"{' and '.join(sets[0])} is the smallest fix "
                         f"({len(sets[0])} sensor(s))")
    if hints:
        doc.paragraph("Suggestion: " + "; ".join(hints) + ".")
    return out
