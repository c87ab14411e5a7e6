# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi report``: errors on bad input, and a quick run without fault cases."""

from __future__ import annotations

import json

import pytest

from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import ModelError, ReportError, ScenarioError
from spacecraft_fdi.report import build_report


def test_bad_model_path_is_a_clear_error(tmp_path, capsys):
    missing = tmp_path / "no_such_model.yaml"
    assert main(["report", str(missing), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "spacecraft-fdi report: error:" in err and "no_such_model.yaml" in err
    assert "cannot read" in err
    with pytest.raises(ModelError, match=r"no_such_model\.yaml: cannot read"):
        build_report(missing, out_dir=tmp_path / "r")
    assert not (tmp_path / "r" / "report.md").exists()


def test_invalid_model_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nsignals: {unknown: [a]}\nfaults: []\nequations:\n"
                   "  - {id: C1, group: g, lhs: a, expr: 'a = b'}\n", encoding="utf-8")
    with pytest.raises(ModelError, match=r"bad\.yaml"):
        build_report(bad, out_dir=tmp_path / "r")


def test_unknown_case_is_a_clear_error_before_any_work(tmp_path):
    with pytest.raises(ScenarioError, match="case9"):
        build_report(out_dir=tmp_path / "r", cases=["case9"])
    assert not (tmp_path / "r" / "report.md").exists()


@pytest.mark.parametrize("duration", [0.0, -5.0, float("nan")])
def test_bad_duration_is_a_clear_error(tmp_path, duration):
    with pytest.raises(ScenarioError, match="duration must be a positive"):
        build_report(out_dir=tmp_path / "r", cases=["case1"], duration=duration)


@pytest.mark.slow
def test_report_without_cases_says_so(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["report", "--out", str(out), "--cases", "none", "--no-full-graph"]) == 0
    assert "report written to" in capsys.readouterr().out
    data = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert data["options"]["cases"] == []
    assert "figures/digraph_full.png" not in data["figures"]
    text = (out / "report.md").read_text(encoding="utf-8")
    assert "no fault case requested" in text
    # sensor placement numbers are those of `spacecraft-fdi sensors --json`
    expected_path = tmp_path / "sensors.json"
    assert main(["sensors", "--causality", "int", "--max-size", "3",
                 "--json", str(expected_path)]) == 0
    expected = json.loads(expected_path.read_text(encoding="utf-8"))
    got = data["sensors"]["results"]["system"]["int"]
    assert got["sets"] == expected["sets"]
    assert got["non_isolable_now"] == expected["non_isolable_now"]


@pytest.mark.slow
def test_missing_upstream_module_is_reported_not_skipped(tmp_path, monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "spacecraft_fdi.sensors", None)  # import now fails
    out = tmp_path / "r"
    assert main(["report", "--out", str(out), "--cases", "none", "--no-full-graph"]) == 0
    err = capsys.readouterr().err
    assert "section 'Sensor placement' unavailable" in err
    data = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert "Sensor placement" in data["unavailable"]
    text = (out / "report.md").read_text(encoding="utf-8")
    assert "> **Unavailable:** an upstream module is not available yet" in text
    assert "sections not built: **Sensor placement**" in text



def test_strict_mode_fails_on_the_first_unavailable_section(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "spacecraft_fdi.analysis.digraph", None)
    with pytest.raises(ReportError, match="Model and weighted digraph"):
        build_report(out_dir=tmp_path / "s", cases=[], full_graph=False, strict=True)


def test_workers_must_be_positive(tmp_path):
    with pytest.raises(ReportError, match="workers must be >= 1"):
        build_report(out_dir=tmp_path / "r", cases=[], workers=0)


@pytest.mark.slow
def test_process_pool_gives_the_replay_numbers(tmp_path):
    """The fault-case section alone (where the pool is: ``build_report`` stores its JSON part
    as ``report.json``'s ``cases`` unchanged); the other sections, the same for every probe
    report, are test_report_build's."""
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.report.build import FIGURES_DIR, _jsonable
    from spacecraft_fdi.report.cases_section import section_cases
    from spacecraft_fdi.report.document import Document

    figures = tmp_path / "r" / FIGURES_DIR
    figures.mkdir(parents=True)
    _figs, cases = section_cases(Document("t"), load_model(), ["case5", "case2"],
                                 duration=300.0, seed=None, figures=figures, rel=FIGURES_DIR,
                                 workers=2)
    data = json.loads(json.dumps(_jsonable({"cases": cases})))  # as report.json holds it
    assert data["cases"]["workers"] == 2 and data["cases"]["nominal_runs"] == 2
    bag = tmp_path / "case2.mcap"
    assert main(["simulate", "--scenario", "case2", "--duration", "300", "--out",
                 str(bag)]) == 0
    summary = tmp_path / "s.json"
    assert main(["replay", str(bag), "--arrs", "paper", "--engine", "batch",
                 "--json", str(summary)]) == 0
    expected = json.loads(summary.read_text(encoding="utf-8"))
    got = data["cases"]["cases"]["case2"]["sets"]["paper"]
    for k in ("duration", "first_alarm_time", "fired", "alarms", "candidates"):
        assert got[k] == expected[k], k
