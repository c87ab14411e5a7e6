# SPDX-License-Identifier: Apache-2.0
"""Matrix and bar figures of the report: fault-signature matrices, directional isolability.

Every function writes one PNG (matplotlib, Agg backend) and returns its path. Colours are
colour-blind safe (blue/orange/grey) and every cell also carries a glyph, so the figures read in
greyscale too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.analysis.signature import signature_matrix
from spacecraft_fdi.report.names import tex

SENSITIVE = "#1f5fa8"
ISOLABLE = "#a5d8ff"
NOT_ISOLABLE = "#f08c00"
DIAGONAL = "#dee2e6"
UNDETECTABLE = "#c92a2a"


def _plt():  # -> matplotlib.pyplot
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_signature(arrs: Sequence[Arr], faults: Sequence[str], path: str | Path, *,
                   title: str, dpi: int = 150) -> Path:
    """Draw the fault-signature matrix (ARRs x faults) as a coloured grid with ``1`` marks.

    Rows are the ARRs in the given order, columns the faults; a filled cell means the ARR is
    sensitive to the fault. The row label also lists the ARR's equations when there are few
    rows (up to 16).
    """
    plt = _plt()
    from matplotlib.colors import ListedColormap

    h = signature_matrix(arrs, faults)
    n, m = h.shape
    with_eqs = n <= 16
    row_labels = [f"{a.id}  ({' '.join(a.equations)})" if with_eqs else a.id for a in arrs]
    label_w = max((len(s) for s in row_labels), default=4) * 0.075 + 0.4
    cell = 0.42 if n <= 16 else max(0.13, min(0.3, 12.0 / n))
    fig_w = label_w + m * 0.62 + 0.5
    fig_h = 1.3 + n * cell
    fig, ax = plt.subplots(figsize=(fig_w, fig_h))
    ax.imshow(h, cmap=ListedColormap(["#f8f9fa", SENSITIVE]), vmin=0, vmax=1, aspect="auto",
              interpolation="nearest")
    if n <= 60:
        for i in range(n):
            for j in range(m):
                if h[i, j]:
                    ax.text(j, i, "1", ha="center", va="center", color="white",
                            fontsize=8 if n <= 30 else 6, weight="bold", in_layout=False)
    ax.set_xticks(range(m), [tex(f) for f in faults], fontsize=10)
    ax.xaxis.tick_top()
    ax.set_yticks(range(n), row_labels, fontsize=8 if n <= 30 else 6.5,
                  family="monospace" if with_eqs else None)
    ax.set_xticks(np.arange(-0.5, m), minor=True)
    ax.set_yticks(np.arange(-0.5, n), minor=True)
    ax.grid(which="minor", color="white", linewidth=1.2)
    ax.tick_params(which="minor", length=0)
    ax.set_title(title, fontsize=10, pad=28)
    fig.tight_layout()
    out = _save(fig, path, dpi)
    plt.close(fig)
    return out


GLYPH_AREA = 42.0
"""Marker area (points^2) of an isolability cell's mark: the glyph about 8 points high, the
size of the tick labels."""


def plot_isolability(panels: Mapping[str, Mapping[str, Sequence[str]]],
                     detectable: Mapping[str, Sequence[str]], faults: Sequence[str],
                     path: str | Path, *, title: str, dpi: int = 150) -> Path:
    """Draw one directional isolability matrix per panel, side by side.

    Args:
        panels: Panel title -> isolability map (fault -> faults it is NOT isolable from).
        detectable: Panel title -> detectable faults.
        faults: Row/column order.
        path: Output PNG.
        title: Figure title.

    Cell (row fi, column fj): blue ``✓`` if fi is isolable from fj (some residual reacts to fi
    and not to fj), orange ``✗`` if not; a red row marks an undetectable fault.
    """
    plt = _plt()
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    k = len(panels)
    m = len(faults)
    ncols = min(k, 3)
    nrows = (k + ncols - 1) // ncols
    size = 0.36 * m + 1.2
    fig_h = size * nrows + 1.3 + 0.7 * (nrows - 1)
    fig, axes = plt.subplots(nrows, ncols, figsize=(size * ncols + 0.6, fig_h), squeeze=False)
    cmap = ListedColormap([NOT_ISOLABLE, ISOLABLE, DIAGONAL, UNDETECTABLE])
    for idx, (name, iso) in enumerate(panels.items()):
        ax = axes[idx // ncols][idx % ncols]
        det = set(detectable[name])
        grid = np.zeros((m, m), dtype=int)
        for i, fi in enumerate(faults):
            blocked = set(iso.get(fi, ()))
            for j, fj in enumerate(faults):
                if i == j:
                    grid[i, j] = 2
                elif fi not in det:
                    grid[i, j] = 3
                else:
                    grid[i, j] = 0 if fj in blocked else 1
        ax.imshow(grid, cmap=cmap, vmin=0, vmax=3, interpolation="nearest")
        # each glyph kind one scatter of text markers: a text artist per cell cost most of
        # a report's drawing time (m^2 artists per panel, each laid out on its own)
        for code, glyph, colour in ((1, "✓", "#1c4f8a"), (0, "✗", "black")):
            rows, cols = np.nonzero(grid == code)
            if rows.size:
                ax.scatter(cols, rows, marker=f"${glyph}$", s=GLYPH_AREA, c=colour,
                           linewidths=0)
        ax.set_xticks(range(m), [tex(f) for f in faults], fontsize=8, rotation=90)
        ax.set_yticks(range(m), [tex(f) for f in faults], fontsize=8)
        ax.set_xticks(np.arange(-0.5, m), minor=True)
        ax.set_yticks(np.arange(-0.5, m), minor=True)
        ax.grid(which="minor", color="white", linewidth=1.0)
        ax.tick_params(which="minor", length=0)
        n_bad = int((grid == 0).sum())
        n_undet = sum(1 for f in faults if f not in det)
        sub = f"{n_bad} ordered pair{'s' if n_bad != 1 else ''} not isolable"
        if n_undet:
            sub = f"{n_undet} undetectable; " + sub
        ax.set_title(f"{name}\n{sub}", fontsize=9)
        ax.set_xlabel("from fault $f_j$", fontsize=8)
        if idx % ncols == 0:
            ax.set_ylabel("fault $f_i$", fontsize=8)
    for idx in range(k, nrows * ncols):
        axes[idx // ncols][idx % ncols].axis("off")
    handles = [Patch(facecolor=ISOLABLE, label="✓ $f_i$ isolable from $f_j$"),
               Patch(facecolor=NOT_ISOLABLE, label="✗ not isolable (no residual reacts to "
                                                     "$f_i$ and not to $f_j$)"),
               Patch(facecolor=UNDETECTABLE, label="$f_i$ undetectable")]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 0.0))
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0.4 / fig_h, 1, 1 - 0.1 / fig_h), h_pad=3.5)
    out = _save(fig, path, dpi)
    plt.close(fig)
    return out


def plot_selection(rows: Sequence[tuple[str, str, int, float, bool]], path: str | Path, *,
                   title: str, dpi: int = 150) -> Path:
    """Bar chart of selection results: ``(ARR set, solver, count, time_s, optimal)`` rows.

    Left panel: number of ARRs selected (hatched = not proven optimal); right: solve time, ms
    (log scale).
    """
    plt = _plt()
    sets = list(dict.fromkeys(r[0] for r in rows))
    solvers = list(dict.fromkeys(r[1] for r in rows))
    colours = {"ilp": "#1f5fa8", "bpso": "#f08c00", "greedy": "#2f9e44"}
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(max(7.0, 2.2 * len(sets) + 3), 3.4))
    width = 0.8 / max(len(solvers), 1)
    for k, solver in enumerate(solvers):
        xs, counts, times, hatches = [], [], [], []
        for i, s in enumerate(sets):
            for r in rows:
                if r[0] == s and r[1] == solver:
                    xs.append(i + (k - (len(solvers) - 1) / 2) * width)
                    counts.append(r[2])
                    times.append(max(r[3] * 1e3, 1e-3))
                    hatches.append("" if r[4] else "//")
        bars = ax1.bar(xs, counts, width, color=colours.get(solver, "#868e96"), label=solver,
                       edgecolor="black", linewidth=0.5)
        for b, hch, c in zip(bars, hatches, counts):
            b.set_hatch(hch)
            ax1.text(b.get_x() + b.get_width() / 2, b.get_height() + 0.1, str(c),
                     ha="center", va="bottom", fontsize=8)
        ax2.bar(xs, times, width, color=colours.get(solver, "#868e96"), label=solver,
                edgecolor="black", linewidth=0.5)
    for ax in (ax1, ax2):
        ax.set_xticks(range(len(sets)), sets, fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    ax1.set_ylabel("ARRs selected")
    ax1.set_ylim(0, max(r[2] for r in rows) * 1.25 + 1)
    ax2.set_yscale("log")
    ax2.set_ylabel("solve time (ms, log scale)")
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=colours.get(s_, "#868e96"), edgecolor="black", label=s_)
               for s_ in solvers]
    handles.append(Patch(facecolor="white", edgecolor="black", hatch="//",
                         label="hatched: optimality not proven"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8,
               frameon=False)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    out = _save(fig, path, dpi)
    plt.close(fig)
    return out


def _save(fig, path: str | Path, dpi: int) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    return out
