# SPDX-License-Identifier: Apache-2.0
"""The ``strong`` selection criterion: keep every pair the full set isolates robustly.

A quiet residual rules a fault out only if the fault enters it directly or through its
derivative (``docs/detection.md``); the strong criterion keeps, for every ordered pair the full
set isolates that way, an ARR that does it (``docs/selection.md``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from selection_cases import PAPER_FAULTS, paper_arrs

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import SelectionError
from spacecraft_fdi.model import load_model
from spacecraft_fdi.selection import CRITERIA, load_selection, select_arrs
from spacecraft_fdi.selection.cover import strong_matrices
from spacecraft_fdi.selection.sensitivity import robust_pairs, strong_sensitivity

ALL8 = ("ARR1", "ARR2", "ARR3", "ARR4", "ARR5", "ARR6", "ARR7", "ARR8")
# ARR -> faults entering the generated residual directly or through der(f) (docs/detection.md)
PAPER_STRONG = {
    "ARR1": ("f_w1",), "ARR2": ("f_w2",), "ARR3": ("f_w3",),
    "ARR4": ("f1",), "ARR5": ("f2",), "ARR6": ("f3",),
    "ARR7": ("f1", "f_phi"), "ARR8": ("f2", "f_theta"),
}


@pytest.fixture(scope="module")
def model():
    return load_model()


def _robust(arrs: list[Arr], strong: dict[str, tuple[str, ...]]) -> set[tuple[str, str]]:
    """Ordered pairs (fi, fj) with an ARR quiet under fi and strongly sensitive to fj."""
    return {(fi, fj) for a in arrs for fj in strong[a.id] for fi in PAPER_FAULTS
            if fi != fj and fi not in a.faults}


def test_strong_criterion_is_listed() -> None:
    assert CRITERIA == ("directional", "pairwise", "strong")


def test_strong_sensitivity_of_the_papers_arrs(model) -> None:
    sens = strong_sensitivity(model, paper_arrs(), PAPER_FAULTS)
    assert sens.ids == ALL8 and not sens.unusable
    assert sens.strong == PAPER_STRONG
    assert sens.classes[("ARR4", "f3")] == "modulated"   # (Iz-Iy)*(g2-f2)*(g3-f3)
    assert sens.classes[("ARR7", "f3")] == "integral"
    # generated signature = structural signature for the minimal paper ARRs
    assert {a: tuple(f for j, f in enumerate(PAPER_FAULTS) if sens.g[i, j])
            for i, a in enumerate(sens.ids)} == {a.id: a.faults for a in paper_arrs()}


@pytest.mark.parametrize("solver", ["ilp", "greedy", "bpso"])
def test_strong_on_the_papers_arrs_keeps_all_eight(model, solver: str) -> None:
    res = select_arrs(paper_arrs(), PAPER_FAULTS, criterion="strong", model=model,
                      solver=solver, seed=2)
    assert res.selected == ALL8 and res.count == 8 and res.criterion == "strong"
    assert res.optimal is (solver == "ilp")
    assert res.robust_kept is True and res.structural_kept is True
    assert dict(res.strong) == PAPER_STRONG
    expected = _robust(paper_arrs(), PAPER_STRONG)
    assert set(res.robust_pairs) == expected and len(expected) == 50
    # the selection keeps an exonerating ARR for every robust pair of the full set
    assert _robust(list(res.arrs), PAPER_STRONG) >= set(res.robust_pairs)
    # the pairs behind case1 / case2 of the replay
    assert ("f_phi", "f3") in expected and ("f_theta", "f2") in expected
    # gyro 1 and gyro 3 stay an ambiguity: nothing exonerates one under the other
    assert ("f1", "f3") not in expected and ("f3", "f1") not in expected
    assert res.robust_isolability["f1"] == ("f3", "f_phi")
    assert res.detectable == PAPER_FAULTS and res.non_isolable == (("f1", "f3"),)


def test_each_paper_arr_is_needed_for_a_robust_pair(model) -> None:
    full = _robust(paper_arrs(), PAPER_STRONG)
    for drop in ("ARR4", "ARR5", "ARR6"):
        rest = [a for a in paper_arrs() if a.id != drop]
        assert full - _robust(rest, PAPER_STRONG), drop


def test_directional_optimum_loses_the_robust_pairs_of_case1_and_case2(model) -> None:
    res = select_arrs(paper_arrs(), PAPER_FAULTS)          # default: directional
    assert res.criterion == "directional" and res.selected == (
        "ARR1", "ARR2", "ARR3", "ARR4", "ARR7", "ARR8")
    assert res.robust_pairs == () and res.robust_kept is None
    lost = _robust(paper_arrs(), PAPER_STRONG) - _robust(list(res.arrs), PAPER_STRONG)
    assert ("f_phi", "f3") in lost and ("f_theta", "f2") in lost


def test_strong_without_model_is_rejected() -> None:
    with pytest.raises(SelectionError, match="criterion 'strong' needs the model"):
        select_arrs(paper_arrs(), PAPER_FAULTS, criterion="strong")


def test_unknown_criterion_is_rejected(model) -> None:
    with pytest.raises(SelectionError, match=r"unknown criterion 'robust' \(choose .*strong\)"):
        select_arrs(paper_arrs(), PAPER_FAULTS, criterion="robust", model=model)


def test_arr_without_residual_is_left_out(model) -> None:
    bad = Arr("BAD", ("C1",), ("f1",), ())       # one equation, not overdetermined
    res = select_arrs([*paper_arrs(), bad], PAPER_FAULTS, criterion="strong", model=model)
    assert res.selected == ALL8 and set(res.unusable) == {"BAD"}
    assert "no residual" in res.unusable["BAD"]
    with pytest.raises(SelectionError, match="no ARR's residual can be generated"):
        select_arrs([bad], PAPER_FAULTS, criterion="strong", model=model)


def test_strong_matrices_rows_and_shape_check() -> None:
    arrs = [Arr("A", ("C1",), ("f1", "f2"), ()), Arr("B", ("C2",), ("f2",), ())]
    s = np.array([[1, 0], [0, 1]])
    g = np.array([[1, 1], [0, 1]])
    _, m2, _, labels = strong_matrices(arrs, ("f1", "f2"), s, g)
    assert m2.tolist() == [[0, 1]] and labels == [("f1",), ("f2",), ("f1", "robust", "f2")]
    assert robust_pairs(s, g, ("f1", "f2")) == (("f1", "f2"),)
    with pytest.raises(SelectionError, match="S and G must be 2 ARRs x 2 faults"):
        strong_matrices(arrs, ("f1", "f2"), s[:1], g)


def test_cli_strong_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sel.json"
    assert main(["select", "--mode", "paper", "--criterion", "strong", "--no-write",
                 "--json", str(out)]) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["criterion"] == "strong" and doc["selected"] == list(ALL8)
    assert doc["robust_kept"] is True and doc["structural_kept"] is True
    assert ["f_phi", "f3"] in doc["robust_pairs"] and len(doc["robust_pairs"]) == 50
    assert doc["strong_sensitivity"]["ARR6"] == ["f3"] and doc["unusable"] == {}
    assert doc["selection_file"] is None
    text = capsys.readouterr().out
    assert "8 of 8 ARRs" in text and "robust pairs of the full set: 50, all kept" in text


def test_cli_default_criterion_is_still_directional(tmp_path: Path) -> None:
    out = tmp_path / "sel.json"
    assert main(["select", "--no-write", "--json", str(out)]) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["criterion"] == "directional" and doc["count"] == 6
    assert "robust_pairs" not in doc


def test_packaged_selection_file_is_the_strong_paper_selection(tmp_path: Path) -> None:
    """config/selection.yaml is what `select --mode paper --criterion strong` writes."""
    target = tmp_path / "selection.yaml"
    assert main(["select", "--mode", "paper", "--criterion", "strong", "--out", str(target),
                 "--json", str(tmp_path / "s.json")]) == 0
    packaged = load_selection()
    assert load_selection(target) == packaged
    assert packaged.criterion == "strong" and packaged.selected == ALL8


def test_selection_file_records_the_criterion(tmp_path: Path) -> None:
    from spacecraft_fdi.resources import packaged_model_path
    from spacecraft_fdi.selection import Selection, write_selection

    sel = Selection(model=packaged_model_path(), level="system", mode="paper", causality=None,
                    solver="ilp", optimal=True, arrs=tuple(paper_arrs()), criterion="strong")
    path = write_selection(tmp_path / "s.yaml", sel)
    assert "criterion: strong" in path.read_text(encoding="utf-8")
    assert load_selection(path).criterion == "strong"
    plain = write_selection(tmp_path / "p.yaml", Selection(
        model=packaged_model_path(), level="system", mode="paper", causality=None,
        solver="manual", optimal=False, arrs=tuple(paper_arrs())))
    assert "criterion" not in plain.read_text(encoding="utf-8")
    assert load_selection(plain).criterion is None


def test_cli_warns_when_the_default_file_gets_a_non_strong_selection(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "selection.yaml"
    monkeypatch.setattr("spacecraft_fdi.selection.default_selection_path", lambda: target)
    assert main(["select", "--mode", "paper", "--install-default"]) == 0
    assert "--criterion strong" in capsys.readouterr().err
    assert load_selection(target).selected == ("ARR1", "ARR2", "ARR3", "ARR4", "ARR7", "ARR8")


# -- observer residuals (issue 22 item 2): preferred against, never needed on the skewed gyros
def test_observer_rows_are_left_out_only_when_others_detect_every_fault() -> None:
    from spacecraft_fdi.selection.sensitivity import StrongSensitivity, prefer_non_observers

    base = dict(ids=("A", "B"), faults=("f1", "f2"), s=np.array([[1, 0], [0, 0]], np.uint8),
                classes={("A", "f1"): "direct", ("B", "f1"): "transient",
                         ("B", "f2"): "modulated"}, unusable={}, observers=("B",))
    needed = StrongSensitivity(g=np.array([[1, 0], [1, 1]], np.uint8), **base)
    assert prefer_non_observers(needed) is needed           # f2: only the observer sees it
    spare = StrongSensitivity(g=np.array([[1, 1], [1, 1]], np.uint8), **base)
    out = prefer_non_observers(spare)
    assert out.ids == ("A",) and "observer residual" in out.unusable["B"]
    again = StrongSensitivity.from_dict(json.loads(json.dumps(spare.to_dict())))
    assert again.to_dict() == spare.to_dict() and again.observers == ("B",)


@pytest.mark.slow
def test_skewed_gyros_strong_selection_is_unchanged_with_the_observer_residuals() -> None:
    """The 31 MSOs that get an observer residual now join the stored signature as rows that
    are never strong (their classes are transient or modulated) and, conservatively, see
    every fault of their structural signature: the strong selection is still the packaged
    nine. (Without the preference the ILP returned another nine, MSO12 and MSO160 instead
    of MSO65 and MSO114: the extra columns change the tie-break.)"""
    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.selection.sensitivity import StrongSensitivity

    root = Path(__file__).resolve().parents[2]
    m = load_model(root / "config" / "models" / "skewed_gyros.yaml")
    res = analyze(m, mode="structural", causality="mixed")
    old = StrongSensitivity.from_dict(json.loads(
        (root / "test" / "data" / "skewed_gyros_strong.json").read_text(encoding="utf-8")))
    by = {a.id: a for a in res.arrs}
    rows = {a: (old.s[i], old.g[i]) for i, a in enumerate(old.ids)}
    classes = dict(old.classes)
    for a in old.unusable:
        rows[a] = (np.zeros(len(old.faults), np.uint8),
                   np.array([f in by[a].faults for f in old.faults], np.uint8))
        classes.update({(a, f): "transient" for f in by[a].faults})
    ids = tuple(a.id for a in res.arrs if a.id in rows)
    merged = StrongSensitivity(ids=ids, faults=old.faults,
                               s=np.array([rows[a][0] for a in ids]),
                               g=np.array([rows[a][1] for a in ids]), classes=classes,
                               unusable={}, numeric=old.numeric,
                               coefficients=dict(old.coefficients),
                               observers=tuple(sorted(old.unusable)))
    sel = select_arrs(res.arrs, res.faults, criterion="strong", model=m, sensitivity=merged,
                      time_limit_s=120.0, tie_break_s=60.0)
    packaged = load_selection(root / "config" / "selections" / "skewed_gyros.yaml")
    assert sel.selected == packaged.selected
    assert len(sel.unusable) == 31 and all("observer" in v for v in sel.unusable.values())
