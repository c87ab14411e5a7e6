# SPDX-License-Identifier: Apache-2.0
"""The report built once (packaged model, case1 over 1100 s): files, figures, numbers vs the CLI.

Every number of the report's tables is in report.json; these tests run ``analyze``, ``select``
(and ``simulate`` + ``replay``) through the command line and compare their JSON outputs with it.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from spacecraft_fdi.cli import main
from spacecraft_fdi.report import build_report
from spacecraft_fdi.report.analysis_section import MODES

CASE, DURATION = "case1", 1100.0  # fault onset at 1000 s
pytestmark = pytest.mark.slow  # the report built once: 1100 s of case 1, figures
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    md = build_report(out_dir=out, cases=[CASE], duration=DURATION)
    data = json.loads((out / "report.json").read_text(encoding="utf-8"))
    return out, md, data


def _cli_json(tmp_path, argv):
    path = tmp_path / "out.json"
    assert main([*argv, "--json", str(path)]) == 0
    return json.loads(path.read_text(encoding="utf-8"))


def test_report_files_exist(report):
    out, md, data = report
    assert md == out / "report.md"
    for name in ("report.md", "report.html", "report.json"):
        assert (out / name).stat().st_size > 1000, name
    text = md.read_text(encoding="utf-8")
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Being built" not in text   # the placeholder written first is replaced
    assert data["figures"], "no figure listed"
    for fig in data["figures"]:
        assert (out / fig).is_file(), fig
        assert f"]({fig})" in text, f"{fig} not referenced by report.md"
        assert f'src="{fig}"' in html, f"{fig} not referenced by report.html"
    referenced = set(re.findall(r"\]\((figures/[^)]+\.png)\)", text))
    assert referenced == set(data["figures"])
    assert data["model"] == "deep_space_probe" and data["level"] == "system"


def test_every_figure_is_a_valid_non_empty_png(report):
    import matplotlib.image as mpimg

    out, _md, data = report
    for fig in data["figures"]:
        raw = (out / fig).read_bytes()
        assert raw[:8] == PNG_SIGNATURE, fig
        img = mpimg.imread(out / fig)
        assert img.shape[0] >= 200 and img.shape[1] >= 300, (fig, img.shape)
        # not blank: a real drawing has many distinct colours and dark pixels
        rgb = (img[..., :3].reshape(-1, 3) * 255).astype(np.uint32)
        packed = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
        assert len(np.unique(packed)) > 20, fig
        assert (rgb.mean(axis=1) < 128).mean() > 0.001, fig


def test_expected_figures_are_present(report):
    _out, _md, data = report
    names = {f.split("/", 1)[1] for f in data["figures"]}
    for name in ("digraph_system.png", "digraph_full.png", "signature_paper.png",
                 "signature_complete.png", "isolability.png", "selection.png"):
        assert name in names, name


_KEYS = ("faults", "detectable", "undetectable", "non_isolable", "isolability", "ar_nodes",
         "arrs", "strongly_derivable", "fault_derivable", "msos")


@pytest.mark.parametrize(("key", "mode", "causality"),
                         [(k, m, c) for k, m, c, _t in MODES])
def test_analysis_numbers_equal_analyze_json(report, tmp_path, key, mode, causality):
    _out, _md, data = report
    argv = ["analyze", "--mode", mode]
    if causality:
        argv += ["--causality", causality]
    expected = _cli_json(tmp_path, argv)
    got = data["analysis"]["results"]["system"][key]
    for k in _KEYS:
        assert got.get(k) == expected.get(k), (key, k)


def test_other_levels_equal_analyze_json(report, tmp_path):
    _out, _md, data = report
    for level in ("assembly", "subsystem", "full"):
        expected = _cli_json(tmp_path, ["analyze", "--mode", "paper", "--level", level])
        got = data["analysis"]["results"][level]["paper"]
        assert got["arrs"] == expected["arrs"] and \
            got["non_isolable"] == expected["non_isolable"], level


def test_markdown_tables_hold_the_analysis_numbers(report):
    _out, md, data = report
    text = md.read_text(encoding="utf-8")
    paper = data["analysis"]["results"]["system"]["paper"]
    for arr in paper["arrs"]:
        row = (f"| {arr['id']} | {arr['node']} | {' '.join(arr['equations'])} | "
               f"{' '.join(arr['faults'])} | {' '.join(arr['known'])} |")
        assert row in text, row
    assert f"**AR nodes** ({len(paper['ar_nodes'])}): {' '.join(paper['ar_nodes'])}." in text
    for vertex in paper["strongly_derivable"]:
        assert f"| {vertex} | {{" in text, vertex
    groups = " ".join("[" + " ".join(g) + "]" for g in paper["non_isolable"])
    assert groups in text


@pytest.mark.parametrize("solver", ["ilp", "bpso", "greedy"])
def test_selection_numbers_equal_select_json(report, tmp_path, solver):
    _out, md, data = report
    expected = _cli_json(tmp_path, ["select", "--mode", "paper", "--solver", solver,
                                    "--no-write"])
    got = data["selection"]["paper"][solver]
    for k in ("selected", "count", "total", "optimal", "detectable", "non_isolable"):
        assert got[k] == expected[k], (solver, k)
    row = (f"| paper | {solver} | {expected['count']} / {expected['total']} |")
    assert row in md.read_text(encoding="utf-8")


def test_case_numbers_equal_simulate_and_replay_json(report, tmp_path):
    _out, md, data = report
    case = data["cases"]["cases"][CASE]
    bag = tmp_path / f"{CASE}.mcap"
    assert main(["simulate", "--scenario", CASE, "--duration", str(DURATION),
                 "--out", str(bag)]) == 0
    text = md.read_text(encoding="utf-8")
    for arrs, key in (("paper", "paper"), (None, "selection")):
        argv = ["replay", str(bag), "--engine", "batch"]
        if arrs:
            argv += ["--arrs", arrs]
        expected = _cli_json(tmp_path, argv)
        got = case["sets"][key]
        for k in ("duration", "first_alarm_time", "fired", "alarms", "candidates",
                  "detection_delay", "fault_onset"):
            assert got.get(k) == expected.get(k), (key, k)
        row = f"| {key} | "
        assert row in text
    assert case["seed"] == 11 and case["duration"] == DURATION
    assert case["expected"] == ["f_phi"]
    paper = case["sets"]["paper"]
    fired = " ".join(paper["fired"]) or "∅"
    assert f"| **{CASE}** | paper | f_phi | {case['fault_onset']:.1f} | {fired} |" in text
    expected_verdict = "isolated" if paper["candidates"] == [["f_phi"]] else None
    if expected_verdict:
        assert paper["isolation"] == expected_verdict
    assert f"figures/case_{CASE}_paper.png" in data["figures"]


def test_case_section_reports_every_arr_set(report):
    _out, _md, data = report
    cases = data["cases"]
    assert set(cases["sets"]) >= {"paper", "selection", "complete-ilp"}
    assert cases["sets"]["paper"] == [f"ARR{i}" for i in range(1, 9)]
    c = cases["cases"][CASE]
    for key in cases["sets"]:
        s = c["sets"][key]
        assert set(s["fault_to_noise"]) == set(cases["sets"][key])
        assert set(s["units"]) == set(cases["sets"][key])
    assert c["sets"]["paper"]["units"]["ARR1"] == "N·m"
    assert c["sets"]["paper"]["units"]["ARR7"] == "rad/s"


def test_nothing_is_unavailable(report):
    _out, _md, data = report
    assert data["unavailable"] == {}


def test_the_report_says_none_as_none_and_reproduces_with_its_model(report):
    _out, md, _data = report
    md = md.read_text(encoding="utf-8") if hasattr(md, "read_text") else str(md)
    assert "None" not in md.replace("`None`", "")
    assert "None causality" not in md


def test_reproduce_commands_carry_the_model_path():
    from spacecraft_fdi.report.build import _how_to_read
    from spacecraft_fdi.report.document import Document

    doc = Document("t")
    _how_to_read(doc, "config/models/skewed_gyros.yaml", ["st_x_bias"], 100.0, 3)
    text = doc.to_markdown()
    assert "spacecraft-fdi report config/models/skewed_gyros.yaml --out DIR" in text
    for cmd in ("analyze", "select"):
        assert f"spacecraft-fdi {cmd} config/models/skewed_gyros.yaml --mode" in text, text
