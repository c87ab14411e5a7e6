# SPDX-License-Identifier: Apache-2.0
"""Residual plots of a fault case in the style of the paper's Figs. 2-6.

One panel per residual: the faulty run solid, the nominal run of the same seed dashed (drawn
under the faulty trace: with the same seed both coincide until the fault acts), the
±threshold band shaded, the fault onset as a dotted line; residuals that fired have a red
trace, a red frame, and their first alarm marked. The y range leaves out the filters' warm-up
(first 2 % of the run) and covers the threshold band, the nominal run (0.1-99.9 percentiles)
and the faulty run (its whole excursion when the residual fired, else 0.1-99.9 percentiles);
a panel whose trace leaves that range says "clipped".
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

FIRED = "#c92a2a"
QUIET = "#1f5fa8"
NOMINAL = "#495057"
BAND = "#d3f9d8"


def _fmt_unit(unit: str) -> str:
    return {"scaled": "scaled (see docs)", "model units": "model units"}.get(unit, unit)


def plot_case(run: Any, path: str | Path, *, onset: float | None, title: str,
              start_s: float = 0.0, dpi: int = 130) -> Path:
    """Draw every residual of ``run`` (a :class:`~spacecraft_fdi.report.cases_section.SetRun`).

    Args:
        run: Residual traces of one ARR set on one case and its nominal run.
        path: Output PNG.
        onset: Fault onset time (s, scenario clock) or ``None``.
        title: Figure title.
        start_s: Recording start (s); the time axis shows scenario time.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    n = len(run.ids)
    ncols = 2 if n > 3 else 1
    nrows = max(1, math.ceil(n / ncols))
    import textwrap

    lines = textwrap.wrap(title, 125)[:2] or [""]
    width, height = 6.0 * ncols, 1.75 * nrows + 1.35 + 0.2 * (len(lines) - 1)
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height),
                             sharex=True, squeeze=False)
    fired = set(run.summary["fired"])
    first_fault: dict[str, float] = {}
    fault_code = 2  # STATE_CODES.index("FAULT")
    for i, rid in enumerate(run.ids):
        hits = np.nonzero(run.states[:, i] == fault_code)[0]
        if hits.size:
            first_fault[rid] = float(run.t[hits[0]])
    for i, rid in enumerate(run.ids):
        ax = axes[i % nrows][i // nrows]  # column-wise: ARR1..4 left, ARR5..8 right
        r = run.r[:, i]
        rn = run.r_nom[:, i] if run.r_nom.size else np.zeros(0)
        thr = float(run.thresholds[i])
        is_fired = rid in fired
        colour = FIRED if is_fired else QUIET
        if math.isfinite(thr):
            ax.axhspan(-thr, thr, color=BAND, alpha=0.8, lw=0, zorder=0)
            ax.axhline(thr, color="#2f9e44", lw=0.6, ls="--", zorder=1)
            ax.axhline(-thr, color="#2f9e44", lw=0.6, ls="--", zorder=1)
        if rn.size:
            ax.plot(run.t_nom, rn, color=NOMINAL, lw=0.8, ls=(0, (4, 2)), zorder=2,
                    label="nominal")
        ax.plot(run.t, r, color=colour, lw=0.9, zorder=3, label="faulty")
        if onset is not None:
            ax.axvline(onset, color="black", lw=0.9, ls=":", zorder=4)
        # y range: skip the filters' warm-up (first 2 % of the run); a fired residual shows
        # its whole excursion, a quiet one a robust range; always the threshold band.
        t = run.t
        settled = t >= t[0] + 0.02 * (t[-1] - t[0]) if t.size else np.zeros(0, dtype=bool)
        rs = r[settled & np.isfinite(r)]
        tn = run.t_nom
        nsettled = (tn >= tn[0] + 0.02 * (tn[-1] - tn[0])) if tn.size else np.zeros(0, bool)
        rns = rn[nsettled & np.isfinite(rn)] if rn.size else rn
        parts = [np.percentile(rns, [0.1, 99.9])] if rns.size else []
        if rs.size:
            parts.append(np.array([rs.min(), rs.max()]) if is_fired
                         else np.percentile(rs, [0.1, 99.9]))
        if math.isfinite(thr):
            parts.append(np.array([-thr, thr]))
        if parts:
            lo = float(min(p[0] for p in parts))
            hi = float(max(p[1] for p in parts))
            pad = 0.12 * (hi - lo) if hi > lo else max(abs(hi), 1e-12)
            ax.set_ylim(lo - pad, hi + pad)
            finite = r[np.isfinite(r)]
            if finite.size and (finite.max() > hi + pad or finite.min() < lo - pad):
                ax.text(0.995, 0.96, "clipped", transform=ax.transAxes, ha="right", va="top",
                        fontsize=7, color="#868e96", zorder=6,
                        bbox={"facecolor": "white", "edgecolor": "none", "pad": 1.0,
                              "alpha": 0.8})
        head = rid
        if rid in first_fault:
            tf = first_fault[rid]
            ax.axvline(tf, color=FIRED, lw=0.8, ls="-", alpha=0.6, zorder=4)
            head += f" — fired at {tf:.1f} s"
            if onset is not None:
                head += f" (+{tf - onset:.1f} s)"
        elif is_fired:
            head += " — fired"
        else:
            head += " — quiet"
        ax.set_title(head, fontsize=9, loc="left", color=FIRED if is_fired else "#212529",
                     weight="bold" if is_fired else "normal", pad=3)
        ax.set_ylabel(_fmt_unit(run.units[i]), fontsize=8)
        ax.tick_params(labelsize=7.5)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useMathText=True)
        ax.yaxis.get_offset_text().set_fontsize(7)
        ax.grid(alpha=0.25, lw=0.5)
        if is_fired:
            for sp in ax.spines.values():
                sp.set_edgecolor(FIRED)
                sp.set_linewidth(1.4)
    for j in range(n, nrows * ncols):
        axes[j % nrows][j // nrows].axis("off")
    for c in range(ncols):
        axes[nrows - 1][c].set_xlabel("time (s)", fontsize=8.5)
        axes[nrows - 1][c].tick_params(labelbottom=True)
    handles = [Line2D([], [], color=QUIET, lw=1.2, label="faulty run (quiet residual)"),
               Line2D([], [], color=FIRED, lw=1.2, label="faulty run (fired residual)"),
               Line2D([], [], color=NOMINAL, lw=1.0, ls=(0, (4, 2)),
                      label="nominal run, same seed"),
               Patch(facecolor=BAND, edgecolor="#2f9e44", label="± threshold"),
               Line2D([], [], color="black", lw=1.0, ls=":", label="fault onset")]
    fig.legend(handles=handles, loc="lower center", ncol=5, fontsize=8, frameon=False)
    fig.suptitle("\n".join(lines), fontsize=10.5, y=1 - 0.12 / height, va="top")
    # Fixed margins in inches (tight_layout costs ~1 s per figure with eight panels).
    top_in, bottom_in, left_in, right_in = 0.8 + 0.2 * (len(lines) - 1), 0.85, 0.75, 0.2
    gap_h, gap_w = 0.5, 0.85
    ax_h = (height - top_in - bottom_in - gap_h * (nrows - 1)) / nrows
    ax_w = (width - left_in - right_in - gap_w * (ncols - 1)) / ncols
    fig.subplots_adjust(left=left_in / width, right=1 - right_in / width,
                        bottom=bottom_in / height, top=1 - top_in / height,
                        hspace=gap_h / ax_h, wspace=gap_w / ax_w)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
