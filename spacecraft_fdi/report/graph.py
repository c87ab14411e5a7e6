# SPDX-License-Identifier: Apache-2.0
"""The weighted directed graph of a model (the paper's Fig. 1), laid out by subsystem.

Layout (model-agnostic, deterministic):

1. Each signal gets the *home group* of the equation that computes it (its ``lhs``); signals no
   equation computes (known inputs) form a leftmost pseudo-group ``inputs``.
2. Groups are ordered by signal flow: a greedy feedback-arc ordering (Eades-Lin-Smyth) of the
   group graph, then longest-path layering; groups in one layer are stacked in one column
   (at the packaged model's system level: inputs | wheels | dynamics | gyro over kinematics | uv).
3. Within a group, signals are split into sub-columns by the longest path of the group's own
   condensed subgraph (``varpi`` before ``h`` in the wheels), then ordered by barycentre sweeps
   to reduce crossings (starting from the model file's order).
4. Each fault sits next to the vertex it acts on, on the side farthest from other edges.

Edges go from every right-hand-side vertex to the left-hand side, labelled with the equation id.
Edges between neighbouring columns are straight; longer, backward or same-column edges are arcs.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> layout = digraph_layout(load_model().restrict())
    >>> layout.columns[0].groups
    ('inputs',)
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import networkx as nx

from spacecraft_fdi.model import Model
from spacecraft_fdi.report.names import tex

INPUT_GROUP = "inputs"
"""Pseudo-group of signals no equation computes (known inputs)."""

CLASS_STYLE: dict[str, dict[str, object]] = {
    "unknown": {"marker": "o", "face": "#ffffff", "edge": "#333333", "text": "#111111",
                "label": "unknown variable (X)"},
    "measured": {"marker": "o", "face": "#2b6cb0", "edge": "#1a4670", "text": "#ffffff",
                 "label": "measured output (Y)"},
    "input": {"marker": "s", "face": "#2f9e44", "edge": "#1e6b2d", "text": "#ffffff",
              "label": "known input (command)"},
    "fault": {"marker": "^", "face": "#e03131", "edge": "#8f1d1d", "text": "#8f1d1d",
              "label": "fault (F)"},
}
"""Vertex class -> marker, colours and legend label."""


@dataclass(frozen=True)
class Column:
    """One column of the layout: its x position and the groups stacked in it (top to bottom)."""

    x: float
    groups: tuple[str, ...]


@dataclass(frozen=True)
class GroupBox:
    """The rectangle around one group's vertices (data coordinates) and its equation ids."""

    group: str
    x0: float
    y0: float
    x1: float
    y1: float
    equations: tuple[str, ...]


@dataclass(frozen=True)
class Layout:
    """Vertex positions, classes, edges (src, dst, equation id), columns and group boxes."""

    pos: dict[str, tuple[float, float]]
    classes: dict[str, str]
    edges: tuple[tuple[str, str, str], ...]
    columns: tuple[Column, ...]
    boxes: tuple[GroupBox, ...]
    layer: dict[str, int]


_FAULT_OFFSETS = ((-0.45, 0.5), (0.45, 0.5), (-0.45, -0.5), (0.45, -0.5), (0.0, 0.6),
                  (0.0, -0.6), (-0.6, 0.0), (0.6, 0.0))
"""Candidate positions of a fault relative to its target, in order of preference."""


def _seg_dist(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    """Distance from point ``p`` to segment ``ab``."""
    ax_, ay = a
    dx, dy = b[0] - ax_, b[1] - ay
    n = dx * dx + dy * dy
    t = 0.0 if n == 0 else max(0.0, min(1.0, ((p[0] - ax_) * dx + (p[1] - ay) * dy) / n))
    return ((p[0] - ax_ - t * dx) ** 2 + (p[1] - ay - t * dy) ** 2) ** 0.5


def model_edges(model: Model) -> list[tuple[str, str, str]]:
    """Return the weighted digraph's edges ``(rhs vertex, lhs vertex, equation id)``.

    The graph is :func:`spacecraft_fdi.analysis.digraph.build_digraph`'s, so the figure shows
    exactly the graph the method works on.
    """
    from spacecraft_fdi.analysis.digraph import build_digraph

    return [(u, v, str(data["equation"]))
            for u, v, data in build_digraph(model).edges(data=True)]


def _eades_order(nodes: Sequence[str], weights: dict[tuple[str, str], int]) -> list[str]:
    """Greedy feedback-arc-set ordering; ties broken by the order of ``nodes``."""
    rank = {n: i for i, n in enumerate(nodes)}
    remaining = set(nodes)
    left: list[str] = []
    right: list[str] = []

    def deg(n: str, out: bool) -> int:
        return sum(w for (a, b), w in weights.items()
                   if a in remaining and b in remaining and a != b and (a if out else b) == n)

    while remaining:
        changed = True
        while changed:
            changed = False
            for n in sorted(remaining, key=lambda n: -rank[n]):
                if deg(n, True) == 0:
                    right.insert(0, n)
                    remaining.discard(n)
                    changed = True
            for n in sorted(remaining, key=lambda n: rank[n]):
                if n in remaining and deg(n, False) == 0:
                    left.append(n)
                    remaining.discard(n)
                    changed = True
        if remaining:
            best = max(sorted(remaining, key=lambda n: rank[n]),
                       key=lambda n: deg(n, True) - deg(n, False))
            left.append(best)
            remaining.discard(best)
    return left + right


def _layers(order: Sequence[str], weights: dict[tuple[str, str], int]) -> dict[str, int]:
    """Longest-path layers of the DAG left by ``order`` (backward edges ignored)."""
    idx = {n: i for i, n in enumerate(order)}
    layer = {n: 0 for n in order}
    for n in order:
        for (a, b) in weights:
            if b == n and a in idx and idx[a] < idx[n]:
                layer[n] = max(layer[n], layer[a] + 1)
    return layer


def digraph_layout(model: Model, *, row_gap: float = 1.15, col_gap: float = 2.2,
                   sub_gap: float = 1.3) -> Layout:
    """Compute the subsystem layout of ``model``'s digraph (see module docstring)."""
    edges = model_edges(model)
    faults = set(model.faults)
    classes = {}
    home: dict[str, str] = {}
    for eq in model.equations:
        home.setdefault(eq.lhs, eq.group)
    vertices = [s for s in model.signals if any(s in (u, v) for u, v, _ in edges)]
    for s in vertices:
        classes[s] = model.signal_class(s)
        home.setdefault(s, INPUT_GROUP)
    for f in model.faults:
        classes[f] = "fault"
    group_names: list[str] = []
    if any(home[s] == INPUT_GROUP for s in vertices):
        group_names.append(INPUT_GROUP)
    for eq in model.equations:
        if eq.group not in group_names and any(home.get(s) == eq.group for s in vertices):
            group_names.append(eq.group)
    sig_edges = [(u, v, e) for u, v, e in edges if u not in faults and v not in faults]
    gweights: dict[tuple[str, str], int] = defaultdict(int)
    for u, v, _ in sig_edges:
        if home[u] != home[v]:
            gweights[(home[u], home[v])] += 1
    order = _eades_order(group_names, gweights)
    glayer = _layers(order, gweights)

    # Sub-columns inside each group: longest path over the group's condensed subgraph.
    sub: dict[str, int] = {}
    for g in group_names:
        members = [s for s in vertices if home[s] == g]
        h = nx.DiGraph()
        h.add_nodes_from(members)
        h.add_edges_from((u, v) for u, v, _ in sig_edges if home[u] == g and home[v] == g)
        cond = nx.condensation(h)
        depth: dict[int, int] = {}
        for c in nx.topological_sort(cond):
            preds = list(cond.predecessors(c))
            depth[c] = 1 + max(depth[p] for p in preds) if preds else 0
        for c, data in cond.nodes(data=True):
            for s in data["members"]:
                sub[s] = depth[c]
    width = {g: 1 + max((sub[s] for s in vertices if home[s] == g), default=0)
             for g in group_names}

    # Columns: one per group layer; each layer as wide as its widest group.
    n_layers = 1 + max(glayer.values(), default=0)
    layer_groups = [[g for g in order if glayer[g] == k] for k in range(n_layers)]
    layer_width = [max(width[g] for g in gs) for gs in layer_groups]
    layer_x = []
    x = 0.0
    for k in range(n_layers):
        layer_x.append(x)
        x += (layer_width[k] - 1) * sub_gap + col_gap
    xcoord = {s: layer_x[glayer[home[s]]] + sub[s] * sub_gap for s in vertices}

    # Order within each (x) column by barycentre sweeps, starting from file order.
    file_rank = {s: i for i, s in enumerate(vertices)}
    slots: dict[tuple[str, int], list[str]] = defaultdict(list)
    for s in vertices:
        slots[(home[s], sub[s])].append(s)
    nbrs: dict[str, set[str]] = defaultdict(set)
    for u, v, _ in sig_edges:
        if u != v:
            nbrs[u].add(v)
            nbrs[v].add(u)
    rel: dict[str, float] = {}

    def place() -> None:
        for members in slots.values():
            n = len(members)
            for i, s in enumerate(members):
                rel[s] = i - (n - 1) / 2
    place()
    keys = sorted(slots, key=lambda k: (glayer[k[0]], k[1], order.index(k[0])))
    for _ in range(4):
        for sweep in (keys, list(reversed(keys))):
            for key in sweep:
                members = slots[key]

                def bary(s: str, members: list[str] = members) -> tuple[float, int]:
                    other = [rel[n] for n in nbrs[s] if n not in members]
                    return (sum(other) / len(other) if other else rel[s], file_rank[s])
                slots[key] = sorted(members, key=bary)
                place()

    # Vertical stacking of the groups of one layer (top to bottom in Eades order).
    pos: dict[str, tuple[float, float]] = {}
    heights = {g: max(len(slots[(g, k)]) for k in range(width[g])) for g in group_names}
    total = [sum(heights[g] for g in gs) + 0.9 * (len(gs) - 1) for gs in layer_groups]
    columns = []
    spans: dict[str, tuple[float, float, float, float]] = {}
    for k, gs in enumerate(layer_groups):
        y_top = total[k] / 2
        for g in gs:
            hgt = heights[g]
            centre = y_top - (hgt - 1) / 2
            for s in vertices:
                if home[s] == g:
                    pos[s] = (xcoord[s], (centre - rel[s]) * row_gap)
            spans[g] = (layer_x[k], layer_x[k] + (width[g] - 1) * sub_gap,
                        (y_top - hgt + 1) * row_gap, y_top * row_gap)
            y_top -= hgt + 0.9
        columns.append(Column(layer_x[k], tuple(gs)))

    # Faults: next to the vertex they act on, on the side farthest from other edges.
    segments = [(pos[u], pos[v]) for u, v, _ in sig_edges if u in pos and v in pos and u != v]
    fault_home: dict[str, str] = {}
    for f in model.faults:
        targets = [v for u, v, _ in edges if u == f and v in pos]
        if not targets:
            continue
        tx = sum(pos[t][0] for t in targets) / len(targets)
        ty = sum(pos[t][1] for t in targets) / len(targets)
        best, best_score = None, -1.0
        for ox, oy in _FAULT_OFFSETS:
            c = (tx + ox, ty + oy * row_gap)
            score = min([_seg_dist(c, a, b) for a, b in segments]
                        + [((c[0] - p[0]) ** 2 + (c[1] - p[1]) ** 2) ** 0.5 * 0.6
                           for p in pos.values()])
            if score > best_score + 0.05:
                best, best_score = c, score
        pos[f] = best
        fault_home[f] = home[targets[0]]

    boxes: list[GroupBox] = []
    for g in group_names:
        x0, x1, y0, y1 = spans[g]
        for f, fg in fault_home.items():
            if fg == g:
                x0, x1 = min(x0, pos[f][0] - 0.35), max(x1, pos[f][0])
                y0, y1 = min(y0, pos[f][1]), max(y1, pos[f][1])
        eq_ids = tuple(eq.id for eq in model.equations if eq.group == g)
        boxes.append(GroupBox(g, x0 - 0.5, y0 - 0.5, x1 + 0.5, y1 + 0.45, eq_ids))
    layer = {s: glayer[home[s]] for s in vertices}
    for f, fg in fault_home.items():
        layer[f] = glayer[fg]
    return Layout(pos, classes, tuple(edges), tuple(columns), tuple(boxes), layer)


def plot_digraph(model: Model, path: str | Path, *, title: str | None = None,
                 dpi: int = 150) -> Path:
    """Draw the model's weighted digraph (layout of :func:`digraph_layout`) to a PNG file.

    Args:
        model: The (restricted) model to draw.
        path: Output PNG file.
        title: Figure title (default: model name and level).
        dpi: Resolution.

    Returns:
        The PNG path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    lay = digraph_layout(model)
    geometry = _edge_geometry(lay)
    xs = [p[0] for p in lay.pos.values()]
    ys = [p[1] for p in lay.pos.values()]
    for _u, _v, _eq, rad, _f in geometry:
        (x1, y1), (x2, y2) = lay.pos[_u], lay.pos[_v]
        # The Bezier midpoint: how far an arc bulges out.
        xs.append((x1 + x2) / 2 + 0.5 * rad * (y2 - y1))
        ys.append((y1 + y2) / 2 - 0.5 * rad * (x2 - x1))
    xmin, xmax = min(xs) - 0.9, max(xs) + 0.9
    ymin, ymax = min(ys) - 0.7, max(ys) + 1.0
    for b in lay.boxes:
        ymax = max(ymax, b.y1 + 0.55)
        ymin = min(ymin, b.y0 - 0.2)
    scale = 1.15
    width = max((xmax - xmin) * scale, 9.0)
    ncol = 6 if width >= 13 else 3
    legend_h = 0.32 * math.ceil(7 / ncol) + 0.35      # inches below the drawing
    height = (ymax - ymin) * scale + legend_h + 0.45   # + title
    fig = plt.figure(figsize=(width, height))
    ax = fig.add_axes((0.0, legend_h / height, 1.0, (ymax - ymin) * scale / height))
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.axis("off")

    palette = ["#fff4e6", "#e7f5ff", "#ebfbee", "#f3f0ff", "#fff9db", "#fff0f6", "#e6fcf5",
               "#f8f9fa"]
    for i, b in enumerate(lay.boxes):
        ax.add_patch(FancyBboxPatch((b.x0, b.y0), b.x1 - b.x0, b.y1 - b.y0,
                                    boxstyle="round,pad=0.02,rounding_size=0.15",
                                    facecolor=palette[i % len(palette)], edgecolor="#adb5bd",
                                    linewidth=0.8, zorder=0))
        eqs = _eq_range(b.equations)
        name = b.group if b.group != INPUT_GROUP else "known inputs"
        ax.text((b.x0 + b.x1) / 2, b.y1 + 0.06, f"{name}" + (f"  ({eqs})" if eqs else ""),
                ha="center", va="bottom", fontsize=9, color="#495057", weight="bold", zorder=1)

    node_pts = {"unknown": 15.0, "measured": 15.0, "input": 14.0, "fault": 8.0}
    label_pos: list[tuple[float, float]] = []
    for u, v, eq, rad, is_fault in geometry:
        (x1, y1), (x2, y2) = lay.pos[u], lay.pos[v]
        colour = "#c92a2a" if is_fault else "#495057"
        patch = FancyArrowPatch(
            (x1, y1), (x2, y2), connectionstyle=f"arc3,rad={rad}", arrowstyle="-|>",
            mutation_scale=11, linewidth=1.0 if not is_fault else 0.9, color=colour,
            shrinkA=node_pts[lay.classes[u]] + 1, shrinkB=node_pts[lay.classes[v]] + 2,
            zorder=2, linestyle="-" if not is_fault else (0, (3, 1.5)))
        ax.add_patch(patch)
        # Label at the curve's midpoint (quadratic Bezier with arc3's control point),
        # nudged along the edge if it would sit on top of another label.
        mx, my = (x1 + x2) / 2, (y1 + y2) / 2
        dx, dy = x2 - x1, y2 - y1
        cx, cy = mx + rad * dy, my - rad * dx
        t = 0.5 if not is_fault else 0.45
        for _attempt in range(6):
            bx = (1 - t) ** 2 * x1 + 2 * (1 - t) * t * cx + t ** 2 * x2
            by = (1 - t) ** 2 * y1 + 2 * (1 - t) * t * cy + t ** 2 * y2
            if all(abs(bx - px) > 0.38 or abs(by - py) > 0.2 for px, py in label_pos):
                break
            t += 0.1 if _attempt % 2 == 0 else -0.2 * (_attempt // 2 + 1) + 0.1
            t = min(max(t, 0.25), 0.8)
        label_pos.append((bx, by))
        ax.text(bx, by, eq, fontsize=7, ha="center", va="center", color=colour, zorder=4,
                bbox={"boxstyle": "round,pad=0.12", "facecolor": "white",
                      "edgecolor": "none", "alpha": 0.9})

    for name, (x, y) in lay.pos.items():
        cls = lay.classes[name]
        st = CLASS_STYLE[cls]
        size = node_pts[cls]
        ax.plot([x], [y], marker=st["marker"], markersize=2 * size if cls != "fault" else 13,
                markerfacecolor=st["face"], markeredgecolor=st["edge"], markeredgewidth=1.3,
                linestyle="none", zorder=5)
        if cls == "fault":
            ax.text(x - 0.17, y + 0.02, tex(name), fontsize=10, ha="right", va="center",
                    color=st["text"], zorder=6)
        else:
            ax.text(x, y, tex(name), fontsize=11, ha="center", va="center", color=st["text"],
                    zorder=6)

    handles = [Line2D([], [], marker=st["marker"], linestyle="none", markersize=10,
                      markerfacecolor=st["face"], markeredgecolor=st["edge"],
                      label=str(st["label"]))
               for cls, st in CLASS_STYLE.items() if cls in lay.classes.values()]
    handles.append(Line2D([], [], color="#495057", label="edge: rhs → lhs, label = equation"))
    handles.append(Line2D([], [], color="#c92a2a", linestyle=(0, (3, 1.5)),
                          label="fault edge"))
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), ncol), fontsize=8.5,
               frameon=False, bbox_to_anchor=(0.5, 0.01))
    fig.suptitle(title or f"Weighted digraph of {model.name} (level: {model.level})",
                 fontsize=12, y=0.995, va="top")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def _edge_geometry(lay: Layout) -> list[tuple[str, str, str, float, bool]]:
    """Return ``(u, v, equation, arc3 rad, is_fault_edge)`` for each drawable edge.

    Straight between neighbouring layers; arcs of a fixed bulge (data units, independent of
    length) for same-column, long forward and backward edges; parallel edges fan out.
    """
    seen: dict[tuple[str, str], int] = defaultdict(int)
    out = []
    for u, v, eq in lay.edges:
        if u not in lay.pos or v not in lay.pos or u == v:
            continue
        (x1, y1), (x2, y2) = lay.pos[u], lay.pos[v]
        dist = max(((x2 - x1) ** 2 + (y2 - y1) ** 2) ** 0.5, 1e-6)
        k = seen[(u, v)]
        seen[(u, v)] += 1
        is_fault = lay.classes.get(u) == "fault"
        lu, lv = lay.layer.get(u, 0), lay.layer.get(v, 0)
        bulge = 0.0  # signed offset of the arc's midpoint, data units
        if not is_fault:
            if abs(x2 - x1) < 1e-6:                  # same column: nested arcs on the left,
                span = max(1, round(dist / 1.15))    # the right stays free for outgoing edges
                size = (0.2 if y2 < y1 else 0.4) + 0.4 * (span - 1)
                bulge = size if y2 < y1 else -size
            elif x2 < x1:                            # backward: over the top
                bulge = 0.9 + 0.05 * dist
            elif lv - lu > 1 or (lv == lu and abs(y2 - y1) > 1e-6 and x2 - x1 > 2):
                bulge = -0.45                        # long forward edge
        bulge += 0.2 * k
        out.append((u, v, eq, 2 * bulge / dist, is_fault))
    return out


def _eq_range(ids: Sequence[str]) -> str:
    """``C1 C2 C3`` -> ``C1-C3`` when consecutive, else a comma list."""
    if not ids:
        return ""
    import re

    nums = []
    for i in ids:
        m = re.fullmatch(r"([A-Za-z]+)(\d+)", i)
        if not m:
            return ", ".join(ids)
        nums.append((m.group(1), int(m.group(2))))
    if len({p for p, _ in nums}) == 1 and [n for _, n in nums] == list(
            range(nums[0][1], nums[0][1] + len(nums))):
        return ids[0] if len(ids) == 1 else f"{ids[0]}–{ids[-1]}"
    return ", ".join(ids)
