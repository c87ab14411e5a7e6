# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi select``: JSON keys, the selection file it writes, and its round trip."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from selection_cases import PAPER_FAULTS, paper_arrs

from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.resources import packaged_model_path
from spacecraft_fdi.selection import Selection, load_selection, select_arrs, write_selection

KEYS = {"selected", "count", "solver", "optimal", "detectable", "non_isolable", "isolability",
        "time_s"}


def _run(tmp_path: Path, *extra: str) -> dict:
    out = tmp_path / "sel.json"
    assert main(["select", *extra, "--json", str(out)]) == 0
    return json.loads(out.read_text(encoding="utf-8"))


def test_cli_paper_mode_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    doc = _run(tmp_path, "--mode", "paper", "--no-write")
    assert KEYS <= set(doc)
    assert doc["selected"] == ["ARR1", "ARR2", "ARR3", "ARR4", "ARR7", "ARR8"]
    assert doc["count"] == 6 and doc["solver"] == "ilp" and doc["optimal"] is True
    assert doc["detectable"] == list(PAPER_FAULTS)
    assert doc["non_isolable"] == [["f1", "f3"]]
    # equal to the full set's, as `analyze` reports it
    assert doc["detectable"] == doc["full"]["detectable"]
    assert doc["non_isolable"] == doc["full"]["non_isolable"]
    assert doc["isolability"] == doc["full"]["isolability"]
    assert doc["isolability"]["f1"] == ["f3"]
    assert doc["selection_file"] is None
    assert "6 of 8 ARRs" in capsys.readouterr().out


def test_cli_json_matches_analyze(tmp_path: Path) -> None:
    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.model import load_model

    result = analyze(load_model(), mode="paper")
    doc = _run(tmp_path, "--no-write")
    assert doc["detectable"] == list(result.detectable)
    assert doc["non_isolable"] == [list(g) for g in result.non_isolable]
    assert doc["isolability"] == {f: list(v) for f, v in result.isolability.items()}


@pytest.mark.parametrize("solver", ["bpso", "greedy"])
def test_cli_heuristic_solvers(tmp_path: Path, solver: str) -> None:
    doc = _run(tmp_path, "--solver", solver, "--seed", "3", "--no-write")
    assert doc["solver"] == solver and doc["optimal"] is False and doc["count"] == 6


def test_cli_writes_the_selection_file(tmp_path: Path) -> None:
    target = tmp_path / "cfg" / "selection.yaml"
    doc = _run(tmp_path, "--out", str(target))
    assert doc["selection_file"] == str(target)
    sel = load_selection(target)
    assert sel.selected == tuple(doc["selected"])
    assert sel.mode == "paper" and sel.level == "system" and sel.solver == "ilp"
    assert sel.optimal is True and sel.causality is None
    assert sel.model == packaged_model_path().resolve()
    assert sel.arrs[0].equations == ("C18", "C21")


def test_cli_stdout_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["select", "--no-write", "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["count"] == 6


def test_cli_unknown_level_fails_cleanly(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["select", "--level", "nope", "--no-write"]) == 2
    assert "unknown level 'nope'" in capsys.readouterr().err


def test_selection_file_round_trip(tmp_path: Path) -> None:
    res = select_arrs(paper_arrs(), PAPER_FAULTS)
    sel = Selection(model=packaged_model_path(), level="system", mode="paper", causality=None,
                    solver=res.solver, optimal=res.optimal, arrs=res.arrs)
    path = write_selection(tmp_path / "s.yaml", sel)
    back = load_selection(path)
    assert back.selected == res.selected
    assert back.arrs == res.arrs
    assert back.model == packaged_model_path().resolve()
    assert (back.level, back.mode, back.causality, back.solver, back.optimal) == (
        "system", "paper", None, "ilp", True)


def test_packaged_selection_file_is_the_strong_paper_selection() -> None:
    # `select --mode paper --criterion strong` (test_selection_strong.py checks it is exactly
    # what the command writes); the structural optimum (6 ARRs) loses practical isolation
    sel = load_selection()
    assert sel.mode == "paper" and sel.solver == "ilp" and sel.optimal is True
    assert sel.criterion == "strong"
    assert sel.selected == ("ARR1", "ARR2", "ARR3", "ARR4", "ARR5", "ARR6", "ARR7", "ARR8")
    assert sel.model == packaged_model_path().resolve()


def test_empty_selection_file_is_rejected(tmp_path: Path) -> None:
    bad = tmp_path / "s.yaml"
    bad.write_text("model: m.yaml\nlevel: system\nmode: paper\narrs: []\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="'arrs' must be a non-empty list"):
        load_selection(bad)


@pytest.mark.parametrize("mode", ["complete", "structural"])
def test_cli_other_modes_keep_diagnosability(tmp_path: Path, mode: str) -> None:
    doc = _run(tmp_path, "--mode", mode, "--no-write")
    assert doc["mode"] == mode and doc["optimal"] is True
    assert doc["count"] < doc["full"]["count"]
    for key in ("detectable", "non_isolable", "isolability"):
        assert doc[key] == doc["full"][key]
