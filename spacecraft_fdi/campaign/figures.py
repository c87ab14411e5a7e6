# SPDX-License-Identifier: Apache-2.0
"""Campaign figures (``DIR/figures/*.png``), read from the records and ``summary.json``.

* ``detection_<config>.png``: detection probability against fault size, one panel per fault
  type, one curve per component, with the Clopper-Pearson 95 % interval as error bars. The
  x axis is the size as given (log scale; ``scale`` faults as ``|factor - 1|``, ``dropout`` as
  the outage length, ``stuck`` at the last value drawn at the smallest position).
* ``delays.png``: detection-delay distributions (s after onset) per fault type, one box per
  configuration.
* ``confusion_<config>.png``: injected component -> best diagnosis (component, several, none)
  over the single-fault runs.
* ``false_alarms.png``: false alarms per hour of nominal message time and the 95 % upper bound,
  per configuration, against the 0.03/h goal.
* ``comparison.png``: per configuration, detection and correct isolation over the medium and
  large sizes (with 95 % intervals) and the median delay.

matplotlib with the Agg backend (no display); one function per figure, each returns its path.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from spacecraft_fdi.campaign.stats import FALSE_ALARM_GOAL_PER_H, clopper_pearson
from spacecraft_fdi.interface import packaged_interface


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _x(ftype: str, size: float | None, factor: bool = True) -> float | None:
    """Plot position of a size: ``|size|``; a probe ``scale`` (a factor) as ``|factor - 1|``
    (a model campaign's scale is already the relative error m, ``factor=False``)."""
    if size is None:
        return None
    return abs(size - 1.0) if ftype == "scale" and factor else abs(size)


def detection_curves(records: Sequence[Mapping[str, Any]], config: str, path: Path,
                     components: Sequence[str] | None = None, *, factor: bool = True) -> Path:
    """Detection probability vs size per fault type and component (module docstring), the
    components in ``components`` order (default: the packaged probe's); ``factor``: scale
    sizes are factors (the probe's; a model campaign's are the relative error m)."""
    plt = _plt()
    order = list(components) if components else list(packaged_interface().component_table)
    rows = [r for r in records if r["configuration"] == config and r["kind"] == "fault"
            and not r.get("error")]
    types = sorted({r["types"][0] for r in rows})
    n = max(len(types), 1)
    cols = min(n, 4)
    nrows = (n + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(4.0 * cols, 3.2 * nrows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax, ftype in zip(axes.flat, types, strict=False):
        mine = [r for r in rows if r["types"][0] == ftype]
        xs_all = [_x(ftype, r["magnitudes"][0], factor) for r in mine]
        floor = min((x for x in xs_all if x), default=1.0) / 3.0
        names = order
        for comp in [c for c in names if any(r["components"][0] == c for r in mine)]:
            cells: dict[float, list[bool]] = {}
            for r in mine:
                if r["components"][0] == comp:
                    x = _x(ftype, r["magnitudes"][0], factor)
                    cells.setdefault(floor if not x else x, []).append(bool(r["detected"]))
            xs = sorted(cells)
            ps, lo, hi = [], [], []
            for x in xs:
                k, m = sum(cells[x]), len(cells[x])
                a, b = clopper_pearson(k, m)
                ps.append(k / m)
                lo.append(k / m - a)
                hi.append(b - k / m)
            ax.errorbar(xs, ps, yerr=[lo, hi], marker="o", ms=4, capsize=2, lw=1.2, label=comp)
        ax.set_xscale("log")
        from matplotlib.ticker import NullFormatter

        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_ylim(-0.05, 1.05)
        unit = {"scale": "|factor - 1|" if factor else "|m|: reading (1 + m)·h",
                "dropout": "outage s", "friction": "N·m",
                "drift": "per s"}.get(ftype, "signal units")
        ax.set_title(ftype)
        ax.set_xlabel(f"size ({unit})")
        ax.set_ylabel("P(detect)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
    fig.suptitle(f"Detection probability against fault size: {config} (95 % Clopper-Pearson)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def delays(records: Sequence[Mapping[str, Any]], configs: Sequence[str], path: Path) -> Path:
    """Detection-delay boxes per fault type and configuration."""
    plt = _plt()
    rows = [r for r in records if r["kind"] == "fault" and r.get("detected")]
    types = sorted({r["types"][0] for r in rows}) or ["-"]
    fig, ax = plt.subplots(figsize=(max(6.0, 1.3 * len(types) * len(configs)), 4.0))
    width = 0.8 / max(len(configs), 1)
    for j, c in enumerate(configs):
        data = [[r["detection_delay_s"] for r in rows if r["configuration"] == c
                 and r["types"][0] == t] or [float("nan")] for t in types]
        pos = [i + (j - (len(configs) - 1) / 2) * width for i in range(len(types))]
        bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True,
                        manage_ticks=False, showfliers=True)
        for box in bp["boxes"]:
            box.set_facecolor(f"C{j}")
            box.set_alpha(0.6)
        ax.plot([], [], "s", color=f"C{j}", label=c)
    ax.set_xticks(range(len(types)), types)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("detection delay (s after onset)")
    ax.set_title("Detection-delay distributions (detected single-fault runs)")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def confusion(summary: Mapping[str, Any], config: str, path: Path) -> Path:
    """Injected component -> diagnosed (best diagnosis) counts."""
    plt = _plt()
    table = summary["configurations"][config]["confusion"]
    names = summary.get("components") or packaged_interface().component_table
    rows = [c for c in names if c in table]
    comps = [c for c in names if any(c in r for r in table.values())]
    others = sorted({k for r in table.values() for k in r} - set(comps) - {"none"})
    cols = comps + others + ["none"]
    import numpy as np

    m = np.array([[table[r].get(c, 0) for c in cols] for r in rows], dtype=float)
    frac = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(1.0 + 0.6 * len(cols), 1.2 + 0.45 * max(len(rows), 1)))
    ax.imshow(frac if rows else np.zeros((1, 1)), cmap="Blues", vmin=0, vmax=1, aspect="auto")
    for i in range(len(rows)):
        for j in range(len(cols)):
            if m[i, j]:
                ax.text(j, i, f"{int(m[i, j])}", ha="center", va="center", fontsize=7,
                        color="white" if frac[i, j] > 0.6 else "black")
    ax.set_xticks(range(len(cols)), cols, rotation=60, ha="right", fontsize=7)
    ax.set_yticks(range(len(rows)), rows, fontsize=8)
    ax.set_xlabel("best diagnosis (components)")
    ax.set_ylabel("injected")
    ax.set_title(f"Isolation confusion: {config}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def false_alarms(summary: Mapping[str, Any], path: Path) -> Path:
    """False-alarm rate per nominal hour with its one-sided 95 % upper bound."""
    plt = _plt()
    configs = list(summary["configurations"])
    fig, ax = plt.subplots(figsize=(1.5 + 1.4 * len(configs), 3.6))
    for i, c in enumerate(configs):
        fa = summary["configurations"][c]["nominal"]
        if fa["hours"] <= 0:
            continue
        ax.bar(i, fa["rate_per_h"], color=f"C{i}", alpha=0.8)
        ax.errorbar(i, fa["rate_per_h"], yerr=[[0], [fa["upper95_per_h"] - fa["rate_per_h"]]],
                    color="k", capsize=6)
        ax.text(i, fa["upper95_per_h"], f" {fa['false_alarms']} in {fa['hours']:.1f} h\n"
                f" <= {fa['upper95_per_h']:.3g}/h", ha="center", va="bottom", fontsize=7)
    ax.axhline(FALSE_ALARM_GOAL_PER_H, color="r", ls="--", lw=1, label="goal 0.03/h")
    tops = [summary["configurations"][c]["nominal"]["upper95_per_h"] or 0.0 for c in configs]
    ax.set_ylim(0.0, 1.3 * max([*tops, FALSE_ALARM_GOAL_PER_H]))
    ax.set_xticks(range(len(configs)), configs)
    ax.set_ylabel("false alarms per hour")
    ax.set_title("False-alarm rate, nominal message time (95 % upper bound)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def comparison(summary: Mapping[str, Any], path: Path) -> Path:
    """Detection / isolation (medium + large sizes) and median delay per configuration."""
    plt = _plt()
    configs = list(summary["configurations"])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(4.0 + 1.6 * len(configs), 3.6))
    w = 0.38
    for i, c in enumerate(configs):
        g = summary["configurations"][c]["medium_and_large"]
        for k, (key, lab) in enumerate((("detection", "detection"),
                                        ("correct_isolation", "correct isolation"))):
            r = g[key]
            if r["p"] is None:
                continue
            x = i + (k - 0.5) * w
            a1.bar(x, r["p"], w, color=f"C{k}", alpha=0.8, label=lab if i == 0 else None)
            a1.errorbar(x, r["p"], yerr=[[r["p"] - r["lo95"]], [r["hi95"] - r["p"]]],
                        color="k", capsize=3)
        d = g["delay_s"]["median"]
        if d is not None:
            a2.bar(i, d, color=f"C{i}", alpha=0.8)
    a1.axhline(0.99, color="C0", ls="--", lw=0.8)
    a1.axhline(0.95, color="C1", ls="--", lw=0.8)
    a1.set_xticks(range(len(configs)), configs)
    a1.set_ylim(0, 1.05)
    a1.set_title("medium + large sizes (95 % CI)", fontsize=10)
    a1.legend(fontsize=7, loc="lower left")
    a2.set_xticks(range(len(configs)), configs)
    a2.set_ylabel("median detection delay (s)")
    a2.set_title("delay, medium + large", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_figures(records: Sequence[Mapping[str, Any]], summary: Mapping[str, Any],
                  out_dir: Path) -> list[Path]:
    """Every figure of the module docstring into ``out_dir``; returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    configs = list(summary["configurations"])
    paths: list[Path] = []
    has_faults = any(r["kind"] == "fault" and not r.get("error") for r in records)
    for c in configs:
        if has_faults:
            paths.append(detection_curves(records, c, out_dir / f"detection_{c}.png",
                                          summary.get("components"),
                                          factor="model" not in summary))
            paths.append(confusion(summary, c, out_dir / f"confusion_{c}.png"))
    if has_faults:
        paths.append(delays(records, configs, out_dir / "delays.png"))
        paths.append(comparison(summary, out_dir / "comparison.png"))
    if any(summary["configurations"][c]["nominal"]["hours"] > 0 for c in configs):
        paths.append(false_alarms(summary, out_dir / "false_alarms.png"))
    return paths
