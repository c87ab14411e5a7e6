# SPDX-License-Identifier: Apache-2.0
"""Build the whole report: ``report.md``, ``report.html``, ``report.json`` and ``figures/*.png``.

Each section calls the real APIs of the package (analysis, selection, sensor placement,
simulator, replay). A section whose upstream piece is missing or fails is not skipped silently:
the report shows an *Unavailable* note with the reason, ``report.json`` lists it under
``unavailable``, and :func:`build_report` with ``strict=True`` raises instead.

Example (skipped in the doctest run: it simulates, replays and plots case 1, about a minute):
    >>> from spacecraft_fdi.report import build_report
    >>> path = build_report(out_dir="/tmp/r", cases=["case1"], duration=600)  # doctest: +SKIP
    >>> path.name                                                             # doctest: +SKIP
    'report.md'
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from spacecraft_fdi import progress
from spacecraft_fdi.errors import ReportError, ScenarioError
from spacecraft_fdi.model import load_model
from spacecraft_fdi.report.document import Document
from spacecraft_fdi.resources import package_version

FIGURES_DIR = "figures"
"""Sub-directory of the output directory holding the PNG figures."""


def build_report(model_path: str | Path | None = None, *, out_dir: str | Path,
                 cases: Sequence[str] | None = None, duration: float | None = None,
                 seed: int | None = None, full_graph: bool = True,
                 strict: bool = False, workers: int | None = None,
                 campaign: str | Path | None = None) -> Path:
    """Write the report into ``out_dir`` and return the path of ``report.md``.

    Args:
        model_path: Model file (default: the packaged ``deep_space_probe`` model).
        out_dir: Output directory (created); holds ``report.md``, ``report.html``,
            ``report.json`` and ``figures/``.
        cases: Fault scenarios to simulate and replay (packaged names such as ``"case1"`` or
            scenario files); ``None`` = every packaged ``case*`` scenario; ``[]`` = none. For
            a model other than the packaged probe: model scenario files or names in
            ``X/scenarios/NAME/`` beside ``X/models/NAME.yaml`` (``None``: all of them but
            ``nominal``), run by the model-driven simulator (``report/model_cases_section.py``).
        duration: Override every scenario's duration (s).
        seed: Override every scenario's seed (one nominal run is then shared by all cases).
        full_graph: Also draw the digraph of level ``full``.
        strict: Raise :class:`ReportError` if any section is unavailable instead of noting it.
        campaign: A campaign output directory (``spacecraft-fdi campaign --out DIR``): adds
            the section "Monte Carlo campaign" (``report/campaign_section.py``).
        workers: Processes for the fault cases (``None``: 2, or 1 when this process runs other
            threads, where fork is unsafe; 1 = everything in this process).

    Raises:
        ModelError: the model file cannot be read or is invalid.
        ScenarioError: a case name or file is not a valid scenario.
        ScenarioError: also for a ``duration`` that is not a positive number.
        ReportError: ``strict`` and a section could not be built.
    """
    t_start = time.perf_counter()
    if workers is not None and workers < 1:
        raise ReportError(f"report: workers must be >= 1, got {workers}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ScenarioError(f"report: duration must be a positive number of seconds, "
                            f"got {duration!r}")
    if campaign is not None:  # a bad directory fails up front, in one line
        from spacecraft_fdi.report.campaign_section import load_campaign_summary

        load_campaign_summary(campaign)
    model = load_model(model_path)
    probe = _is_probe(model)
    if probe:
        case_list = _resolve_cases(cases)
    else:  # another model: its scenarios beside it, model-driven simulator (docs/report.md)
        from spacecraft_fdi.report.model_cases_section import resolve_model_cases

        case_list = resolve_model_cases(model.path, cases)
    out = Path(out_dir)
    figures = out / FIGURES_DIR
    figures.mkdir(parents=True, exist_ok=True)
    for old in figures.glob("*.png"):
        old.unlink()
    # a full disk or a report.md that cannot be written fails now, in a second, not after the
    # sections (minutes with fault cases): report.md says it is being built until it is
    (out / "report.md").write_text(
        f"# FDI report: {model.name}\n\nBeing built (started "
        f"{datetime.now(timezone.utc).isoformat(timespec='seconds')}): if this line stays, "
        f"the build did not finish.\n", encoding="utf-8")

    doc = Document(f"FDI report: {model.name}")
    data: dict[str, Any] = {
        "model": model.name,
        "model_path": str(model.path),
        "level": model.default_level,
        "version": package_version(),
        "generated": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "options": {"cases": list(case_list), "duration": duration, "seed": seed},
        "unavailable": {},
        "partial": {},
        "timings_s": {},
        "figures": [],
    }
    fig_list: list[str] = data["figures"]
    unavailable: dict[str, str] = data["unavailable"]
    timings: dict[str, float] = data["timings_s"]
    intro_at = len(doc.blocks)

    done = [0]

    def mark(title: str) -> None:  # progress: which section (the command's, if any)
        step(done[0], title)
        done[0] += 1

    def section(title: str, fn: Callable[[], Any]) -> Any:
        mark(title)
        start = len(doc.blocks)
        t0 = time.perf_counter()
        try:
            return fn()
        except ImportError as exc:
            reason = (f"an upstream module is not available yet ({exc}); this section needs "
                      "it")
        except Exception as exc:
            if strict:
                raise
            reason = f"{type(exc).__name__}: {exc}"
        finally:
            timings[title] = round(time.perf_counter() - t0, 4)
        if strict:
            raise ReportError(f"report section '{title}' unavailable: {reason}")
        del doc.blocks[start:]
        doc.heading(title)
        doc.note(reason, kind="unavailable")
        unavailable[title] = reason
        return None

    with progress.task("report", N_SECTIONS + (campaign is not None)) as step:
        _sections(section, mark, doc, model, data, figures, full_graph, probe, case_list, duration,
                  seed, workers, campaign, fig_list, unavailable)
    _how_to_read(doc, model_path, case_list, duration, seed)

    timings["total"] = round(time.perf_counter() - t_start, 3)
    _intro(doc, intro_at, model, data)
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text(doc.to_markdown(), encoding="utf-8")
    (out / "report.html").write_text(doc.to_html(), encoding="utf-8")
    fig_list[:] = [f"{FIGURES_DIR}/{f}" for f in fig_list]
    (out / "report.json").write_text(json.dumps(_jsonable(data), indent=1, sort_keys=False),
                                     encoding="utf-8")
    return out / "report.md"


N_SECTIONS = 8
"""Sections :func:`build_report` builds (the campaign's one more): the progress total."""


def _sections(section: Callable[[str, Callable[[], Any]], Any], mark: Callable[[str], None],
              doc: Document, model: Any,
              data: dict[str, Any], figures: Path, full_graph: bool, probe: bool,
              case_list: Sequence[str], duration: float | None, seed: int | None,
              workers: int | None, campaign: str | Path | None, fig_list: list[str],
              unavailable: dict[str, str]) -> None:
    """Every section in order, each through ``section`` (its progress step and its note when
    it cannot be built); ``mark``: the progress step of a section not attempted."""
    from spacecraft_fdi.report import analysis_section as A

    fig_list += section("Model and weighted digraph", lambda: A.section_model(
        doc, model, figures, FIGURES_DIR, full_graph=full_graph)) or []
    analyses = section("Derivable nodes and AR nodes (paper method)",
                       lambda: _analyses_and_labels(doc, model, data))
    if analyses is not None:
        fig_list += section("ARRs and fault-signature matrices", lambda: A.section_arrs(
            doc, analyses, figures, FIGURES_DIR)) or []
        fig_list += section("Detectability and isolability by mode",
                            lambda: A.section_diagnosability(doc, analyses, figures,
                                                             FIGURES_DIR)) or []
        fig_list += section("Per diagnosis level", lambda: A.section_levels(
            doc, analyses, figures, FIGURES_DIR)) or []
        fig_list += section("ARR selection", lambda: _selection(doc, analyses, figures,
                                                                data)) or []
    else:
        for title in ("ARRs and fault-signature matrices",
                      "Detectability and isolability by mode", "Per diagnosis level",
                      "ARR selection"):
            mark(title)
            doc.heading(title)
            reason = "needs the analysis (spacecraft_fdi.analysis.analyze), unavailable above"
            doc.note(reason, kind="unavailable")
            unavailable[title] = reason
    section("Sensor placement", lambda: _sensors(doc, model, data))
    if probe:
        fig_list += section("Fault cases", lambda: _cases(
            doc, model, case_list, duration, seed, figures, data, workers)) or []
    else:
        section("Fault cases", lambda: _model_cases(doc, model, case_list, duration, seed,
                                                    data))
    if campaign is not None:
        fig_list += section("Monte Carlo campaign", lambda: _campaign(
            doc, campaign, figures, data)) or []


def _resolve_cases(cases: Sequence[str] | None) -> tuple[str, ...]:
    """Validate case names up front (so a typo fails before minutes of work)."""
    from spacecraft_fdi.sim.scenario import load_scenario, packaged_scenarios

    if cases is None:
        return tuple(c for c in packaged_scenarios() if c.startswith("case"))
    for c in cases:
        load_scenario(c)  # raises ScenarioError naming the case
    return tuple(cases)


def _analyses_and_labels(doc: Document, model, data: dict[str, Any]):
    from spacecraft_fdi.report import analysis_section as A

    an = A.run_analyses(model)
    data["analysis"] = {
        "default_level": an.default_level,
        "levels": list(an.levels),
        "modes": [k for k, *_r in A.MODES],
        "results": {lvl: {k: r.to_json() for k, r in per.items()}
                    for lvl, per in an.results.items()},
        "errors": {lvl: dict(e) for lvl, e in an.errors.items() if e},
        "times_s": {lvl: {k: round(t, 5) for k, t in per.items()}
                    for lvl, per in an.times_s.items()},
    }
    for key, *_r, title in A.MODES:
        reason = an.errors[an.default_level].get(key)
        if reason is not None:
            data["unavailable"][f"analysis {title}"] = reason
    paper = an.get("paper")
    if paper is None:
        raise ReportError("paper-mode analysis failed: "
                           f"{an.errors[an.default_level].get('paper')}")
    data["labels"] = A.section_labels(doc, paper)
    return an


def _selection(doc: Document, an, figures: Path, data: dict[str, Any]) -> list[str]:
    from spacecraft_fdi.report.selection_section import run_selection, section_selection

    results = run_selection(an)
    figs, js = section_selection(doc, an, results, figures, FIGURES_DIR)
    data["selection"] = js
    return figs


def _sensors(doc: Document, model, data: dict[str, Any]) -> None:
    from spacecraft_fdi.report.sensors_section import section_sensors

    data["sensors"] = section_sensors(doc, model)


def _cases(doc: Document, model, cases: Sequence[str], duration: float | None,
           seed: int | None, figures: Path, data: dict[str, Any],
           workers: int | None) -> list[str]:
    from spacecraft_fdi.report.cases_section import section_cases

    figs, js = section_cases(doc, model, cases, duration=duration, seed=seed, figures=figures,
                             rel=FIGURES_DIR, workers=workers)
    data["cases"] = js
    for key, why in js.get("notes", {}).items():
        data["partial"][f"Fault cases: ARR set {key}"] = why
    return figs


def _is_probe(model: Any) -> bool:
    from spacecraft_fdi.resources import packaged_model_path

    return Path(model.path).resolve() == packaged_model_path().resolve()


def _model_cases(doc: Document, model: Any, cases: Sequence[str], duration: float | None,
                 seed: int | None, data: dict[str, Any]) -> None:
    from spacecraft_fdi.report.model_cases_section import section_model_cases

    data["cases"] = section_model_cases(doc, model, cases, duration=duration, seed=seed)


def _campaign(doc: Document, campaign: str | Path, figures: Path, data: dict[str, Any]
              ) -> list[str]:
    from spacecraft_fdi.report.campaign_section import section_campaign

    figs, js = section_campaign(doc, campaign, figures, FIGURES_DIR)
    data["campaign"] = js
    return figs


def _intro(doc: Document, at: int, model, data: dict[str, Any]) -> None:
    intro = Document(doc.title)
    intro.paragraph(
        f"Generated by `spacecraft-fdi report` {data['version']} on {data['generated']} for "
        f"model **{model.name}** (`{model.path}`), default level **{model.default_level}**, "
        f"in {data['timings_s']['total']:.1f} s. Every number below is computed by the "
        "package's own analysis, selection, simulation and replay code; `report.json` holds "
        "them all. See `docs/report.md` for how to read each section.")
    if data["unavailable"]:
        intro.note("sections not built: " + "; ".join(
            f"**{k}** ({v})" for k, v in data["unavailable"].items()), kind="unavailable")
    if data["partial"]:
        intro.note("parts left out: " + "; ".join(
            f"**{k}** ({v if len(v) < 200 else v[:197] + '…'})"
            for k, v in data["partial"].items()), kind="unavailable")
    doc.blocks[at:at] = intro.blocks


def _how_to_read(doc: Document, model_path: str | Path | None, cases: Sequence[str],
                 duration: float | None, seed: int | None) -> None:
    doc.heading("Reproduce")
    cmd = ["spacecraft-fdi report"]
    if model_path is not None:
        cmd.append(str(model_path))
    cmd.append("--out DIR")
    if cases:
        cmd.append("--cases " + ",".join(cases))
    if duration is not None:
        cmd.append(f"--duration {duration:g}")
    if seed is not None:
        cmd.append(f"--seed {seed}")
    model = f" {model_path}" if model_path is not None else ""
    doc.code(" ".join(cmd) + f"\nspacecraft-fdi analyze{model} --mode paper --json analysis.json"
             f"\nspacecraft-fdi analyze{model} --mode structural --json structural.json"
             f"\nspacecraft-fdi select{model} --mode paper --solver ilp --json selection.json"
             "\n# on a ROS install: ros2 fdi report ..., ros2 fdi analyze ... (same arguments)")


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item") and callable(value.item):  # numpy scalar
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


__all__ = ["FIGURES_DIR", "build_report"]
