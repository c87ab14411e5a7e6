# SPDX-License-Identifier: Apache-2.0
"""The paper's method on the packaged model: published lists (paper mode), complete mode, CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pytest
import yaml

from spacecraft_fdi.analysis import analyze
from spacecraft_fdi.analysis.digraph import build_digraph
from spacecraft_fdi.analysis.paper import derive, overdetermined, overdetermined_part
from spacecraft_fdi.analysis.result import Label
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import AnalysisError, ModelError
from spacecraft_fdi.model import load_model


def L(faults: str, known: str, eqs: str) -> Label:
    return Label(frozenset(faults.split()), frozenset(known.split()), frozenset(eqs.split()))


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def paper(model):
    return analyze(model, mode="paper")


@pytest.fixture(scope="module")
def complete(model):
    return analyze(model, mode="complete")


# --- the weighted digraph -------------------------------------------------------------------

def test_digraph_edges_weights_and_classes(model) -> None:
    g = build_digraph(model.restrict("system"))
    assert isinstance(g, nx.MultiDiGraph)
    assert {(u, d["equation"]) for u, _, d in g.in_edges("wx", data=True)} == {
        ("wy", "C12"), ("wz", "C12"), ("hx", "C12")}
    assert {(u, d["equation"]) for u, _, d in g.in_edges("g1", data=True)} == {
        ("wx", "C1"), ("f1", "C1")}
    assert g.in_degree("theta") == 1 and g.in_degree("hx") == 1 and g.in_degree("ux") == 0
    classes = nx.get_node_attributes(g, "class")
    assert classes["wx"] == "unknown" and classes["g1"] == "measured"
    assert classes["ux"] == "input" and classes["f_w1"] == "fault"
    assert "Ix" not in g  # parameters are not vertices
    assert g.number_of_edges() == sum(len(e.rhs_vertices) for e in model.restrict().equations)


# --- paper mode: the paper's published results ------------------------------------------------

def test_paper_strongly_derivable(paper) -> None:
    assert set(paper.strongly_derivable) == {
        "g1", "g2", "g3", "phi_u", "theta_u", "varpi1", "varpi2", "varpi3", "hx", "hy", "hz"}
    assert paper.strongly_derivable["g1"] == (L("", "g1", ""),)
    assert paper.strongly_derivable["hx"] == (L("", "varpi1", "C21"),)
    assert paper.strongly_derivable["hz"] == (L("", "varpi3", "C23"),)


def test_paper_fault_dependent_derivable_with_the_papers_labels(paper) -> None:
    assert dict(paper.fault_derivable) == {
        "wx": (L("f1", "g1", "C1"),),
        "wy": (L("f2", "g2", "C2"),),
        "wz": (L("f3", "g3", "C3"),),
        "phi": (L("f_phi", "phi_u", "C4"),),
        "theta": (L("f_theta", "theta_u", "C5"),),
        "ux": (L("f_w1", "varpi1", "C18"),),
        "uy": (L("f_w2", "varpi2", "C19"),),
        "uz": (L("f_w3", "varpi3", "C20"),),
    }


def test_paper_step2_labels(paper) -> None:
    """Section 3's Step-2 list, with the equation-number typos corrected (METHOD.md §5)."""
    labels = {v: [Label(frozenset(x["faults"]), frozenset(x["known"]),
                        frozenset(x["equations"])) for x in xs]
              for v, xs in paper.extra["labels"].items()}
    assert labels["varpi1"][1:] == [L("", "varpi1", "C21"), L("f_w1", "ux", "C18")]
    assert labels["wx"] == [L("f1", "g1", "C1"), L("f2 f3", "g2 g3 varpi1", "C2 C3 C12 C21")]
    assert labels["wy"] == [L("f2", "g2", "C2"), L("f1 f3", "g1 g3 varpi2", "C1 C3 C13 C22")]
    assert labels["wz"] == [L("f3", "g3", "C3"), L("f1 f2", "g1 g2 varpi3", "C1 C2 C14 C23")]
    assert labels["phi"] == [L("f_phi", "phi_u", "C4"),
                             L("f1 f3 f_phi", "g1 g3 phi_u", "C1 C3 C4 C15 C17")]
    assert labels["theta"] == [L("f_theta", "theta_u", "C5"), L("f2", "g2", "C2 C16")]
    assert labels["psi"] == [L("f3 f_phi", "g3 phi_u", "C3 C4 C17")]


def test_paper_ar_nodes_and_arrs(paper) -> None:
    assert paper.ar_nodes == tuple(sorted(
        ["varpi1", "varpi2", "varpi3", "wx", "wy", "wz", "phi", "theta"]))
    got = {a.id: (a.node, a.equations, a.faults) for a in paper.arrs}
    assert got == {
        "ARR1": ("varpi1", ("C18", "C21"), ("f_w1",)),
        "ARR2": ("varpi2", ("C19", "C22"), ("f_w2",)),
        "ARR3": ("varpi3", ("C20", "C23"), ("f_w3",)),
        "ARR4": ("wx", ("C1", "C2", "C3", "C12", "C21"), ("f1", "f2", "f3")),
        "ARR5": ("wy", ("C1", "C2", "C3", "C13", "C22"), ("f1", "f2", "f3")),
        "ARR6": ("wz", ("C1", "C2", "C3", "C14", "C23"), ("f1", "f2", "f3")),
        "ARR7": ("phi", ("C1", "C3", "C4", "C15", "C17"), ("f1", "f3", "f_phi")),
        "ARR8": ("theta", ("C2", "C5", "C16"), ("f2", "f_theta")),
    }
    arr1 = paper.arr("ARR1")
    assert set(arr1.labels) == {L("f_w1", "ux", "C18"), L("", "varpi1", "C21")}
    assert arr1.known == ("ux", "varpi1")
    assert paper.arr("ARR4").known == ("g1", "g2", "g3", "varpi1")


def test_paper_signature_table(paper) -> None:
    """Fault signature of section 4: f1:{4,5,6,7} f2:{4,5,6,8} ... f_w3:{3}."""
    table = {f: {int(a.id[3:]) for a in paper.arrs if f in a.faults} for f in paper.faults}
    assert table == {"f1": {4, 5, 6, 7}, "f2": {4, 5, 6, 8}, "f3": {4, 5, 6, 7}, "f_phi": {7},
                     "f_theta": {8}, "f_w1": {1}, "f_w2": {2}, "f_w3": {3}}


def test_paper_detectability_and_isolability(paper) -> None:
    assert paper.detectable == paper.faults and paper.undetectable == ()
    assert paper.non_isolable == (("f1", "f3"),)
    assert paper.extra["theorem2_pairs"] == [["f1", "f3"]]
    assert [s["undetectable"] for s in paper.extra["step5"]] == [["f3"], ["f1"]]
    # a literal rerun of Steps 1-4 without C1 (or C3) would separate them (docs/paper-method.md)
    assert paper.extra["step5_rerun"]["non_isolable"] == []
    # directional: Theorem 2 hides the one-way failures (METHOD.md §6)
    assert paper.isolability["f_phi"] == ("f1", "f3")
    assert paper.isolability["f_theta"] == ("f2",)
    assert paper.isolability["f2"] == ()


def test_paper_arr_equation_sets_are_those_of_eq11(model, paper) -> None:
    """Each ARR's equations are exactly what eq. 11's residual needs, and overdetermined."""
    system = model.restrict()
    for arr in paper.arrs:
        assert overdetermined(system, arr.equations), arr
        faults = set().union(*(system.equation(e).faults for e in arr.equations))
        known = set().union(*(system.equation(e).signals & set(system.known)
                              for e in arr.equations))
        assert set(arr.faults) == faults and set(arr.known) == known
        assert set(arr.labels[0].equations | arr.labels[1].equations) == set(arr.equations)


# --- complete mode ----------------------------------------------------------------------------

def test_complete_every_arr_is_structurally_overdetermined(model, complete) -> None:
    system = model.restrict()
    assert len(complete.arrs) == 25
    for arr in complete.arrs:
        n_unknown = len(set().union(*(system.equation(e).signals & set(system.unknown)
                                      for e in arr.equations)))
        assert len(arr.equations) > n_unknown, arr
        assert overdetermined(system, arr.equations), arr
        # proper structurally overdetermined: every equation carries redundancy
        assert overdetermined_part(system, arr.equations) == set(arr.equations), arr
    cores = [overdetermined_part(system, a.equations) for a in complete.arrs]
    assert len(set(cores)) == len(cores)  # one ARR per redundant core


def test_complete_contains_the_papers_sets_and_separates_f1_f3(model, paper, complete) -> None:
    sets = {a.equations for a in complete.arrs}
    assert {a.equations for a in paper.arrs[3:]} <= sets  # ARR4..ARR8 as they are
    # ARR1..ARR3 ({C18, C21}...) by their redundant core: the wheel equation alone
    assert [a.equations for a in complete.arrs[:3]] == [("C18",), ("C19",), ("C20",)]
    assert [overdetermined_part(model, a.equations) for a in paper.arrs[:3]] == [
        {"C18"}, {"C19"}, {"C20"}]
    assert ("C1", "C3", "C12", "C13", "C21", "C22") in sets  # f1 f3, no f2 (gyroscopic term)
    assert ("C1", "C2", "C12", "C14", "C21", "C23") in sets  # f1 f2, no f3
    assert ("C2", "C3", "C12", "C13", "C21", "C22") in sets  # f2 f3, no f1
    assert complete.detectable == complete.faults
    assert complete.non_isolable == ()
    assert all(v == () for v in complete.isolability.values())
    ids = [a.id for a in complete.arrs]
    assert ids == [f"ARR{k}" for k in range(1, len(ids) + 1)]
    sizes = [len(a.equations) for a in complete.arrs]
    assert sizes == sorted(sizes)


def test_complete_is_deterministic(model, complete) -> None:
    again = analyze(model, mode="complete")
    assert again.to_json() == complete.to_json()


@pytest.mark.parametrize(
    ("level", "mode", "n_arrs", "undetectable", "groups"),
    [
        ("assembly", "paper", 3, ("f1", "f2", "f3", "f_phi", "f_theta"), ()),
        ("assembly", "complete", 3, ("f1", "f2", "f3", "f_phi", "f_theta"), ()),
        ("subsystem", "paper", 2, (), (("f1", "f3", "f_phi"), ("f2", "f_theta"))),
        ("subsystem", "complete", 2, (), (("f1", "f3", "f_phi"), ("f2", "f_theta"))),
        ("system", "paper", 8, (), (("f1", "f3"),)),
        ("system", "complete", 25, (), ()),
        ("full", "paper", 9, (), (("f1", "f3"),)),
        ("full", "complete", 26, (), ()),
    ],
)
def test_levels(model, level, mode, n_arrs, undetectable, groups) -> None:
    r = analyze(model, mode=mode, level=level)
    assert r.level == level
    assert len(r.arrs) == n_arrs
    assert r.undetectable == undetectable
    assert r.non_isolable == groups


def test_full_level_adds_only_a_controller_based_wheel2_arr(model) -> None:
    system, full = analyze(model, level="system"), analyze(model, level="full")
    extra = [a for a in full.arrs if a.equations not in {b.equations for b in system.arrs}]
    assert [(a.node, a.equations, a.faults) for a in extra] == [
        ("uy", ("C7", "C10", "C10a", "C19"), ("f_w2",))]
    assert full.isolability == system.isolability


def test_complete_bound_raises(model) -> None:
    with pytest.raises(AnalysisError, match=r"complete mode: more than 10 labels"):
        derive(model.restrict(), mode="complete", max_labels=10)


def test_bad_mode_causality_level(model) -> None:
    with pytest.raises(AnalysisError, match=r"unknown analysis mode 'nope' \(modes: paper, "
                                            r"complete, structural\)"):
        analyze(model, mode="nope")
    with pytest.raises(AnalysisError, match=r"unknown causality 'x'"):
        analyze(model, causality="x")
    with pytest.raises(ModelError, match=r"unknown level 'orbit'"):
        analyze(model, level="orbit")
    with pytest.raises(AnalysisError, match=r"unknown mode 'structural' for the label analysis"):
        derive(model.restrict(), mode="structural")


def test_small_model_single_fault_equation(tmp_path: Path) -> None:
    """Def. 6 (2): a vertex both strongly and fault-dependent derivable is an AR node."""
    data = {"name": "pair", "signals": {"unknown": [], "measured": ["y1", "y2"]},
            "faults": ["f"], "equations": [{"id": "E1", "lhs": "y2", "expr": "y2 = y1 + f"}]}
    path = tmp_path / "pair.yaml"
    path.write_text(yaml.safe_dump(data))
    r = analyze(load_model(path))
    assert r.level == "full"
    assert [(a.node, a.equations, a.faults) for a in r.arrs] == [("y1", ("E1",), ("f",))]
    assert r.detectable == ("f",)


# --- JSON and CLI -----------------------------------------------------------------------------

def test_json_keys_and_sorted_lists(paper) -> None:
    doc = json.loads(json.dumps(paper.to_json()))
    for key in ("model", "mode", "faults", "detectable", "undetectable", "non_isolable",
                "ar_nodes", "arrs", "strongly_derivable", "fault_derivable", "isolability"):
        assert key in doc
    assert doc["model"] == "deep_space_probe" and doc["mode"] == "paper"
    assert doc["non_isolable"] == [["f1", "f3"]]
    assert doc["ar_nodes"] == sorted(doc["ar_nodes"])
    for arr in doc["arrs"]:
        assert set(arr) >= {"id", "node", "equations", "faults", "known"}
        assert arr["faults"] == sorted(arr["faults"]) and arr["known"] == sorted(arr["known"])
        nums = [int(e[1:]) for e in arr["equations"]]
        assert nums == sorted(nums)
    assert doc["fault_derivable"]["wx"] == [{"faults": ["f1"], "known": ["g1"],
                                              "equations": ["C1"]}]


def test_cli_tables_and_json_file(tmp_path: Path, capsys) -> None:
    out = tmp_path / "r.json"
    assert main(["analyze", "--mode", "paper", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "AR nodes (Def. 6): phi theta varpi1 varpi2 varpi3 wx wy wz" in text
    assert "Non-isolable groups (Theorem 2 + Step 5): {f1 f3}" in text
    assert "ARR7  phi     C1 C3 C4 C15 C17" in text
    doc = json.loads(out.read_text())
    assert len(doc["arrs"]) == 8 and doc["level"] == "system"


def test_cli_json_stdout_complete_full(capsys) -> None:
    assert main(["analyze", "--mode", "complete", "--level", "full", "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["mode"] == "complete" and doc["level"] == "full" and doc["non_isolable"] == []


def test_cli_errors(tmp_path: Path, capsys) -> None:
    assert main(["analyze", "--level", "nope"]) == 2
    assert "unknown level 'nope'" in capsys.readouterr().err
    assert main(["analyze", str(tmp_path / "missing.yaml")]) == 2
    assert "cannot read" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_subprocess_packaged_model() -> None:
    proc = subprocess.run([sys.executable, "-m", "spacecraft_fdi", "analyze", "--json", "-"],
                          capture_output=True, text=True, env=dict(os.environ), check=True,
                          timeout=120)
    assert json.loads(proc.stdout)["detectable"] == [
        "f1", "f2", "f3", "f_phi", "f_theta", "f_w1", "f_w2", "f_w3"]
