# SPDX-License-Identifier: Apache-2.0
"""The report's digraph layout, name typesetting and Markdown/HTML document model."""

from __future__ import annotations

import itertools

import pytest

from spacecraft_fdi.analysis.digraph import build_digraph
from spacecraft_fdi.report.document import Document
from spacecraft_fdi.report.graph import INPUT_GROUP, digraph_layout, model_edges, plot_digraph
from spacecraft_fdi.report.names import tex


@pytest.fixture(scope="module")
def system_model(packaged_model):
    return packaged_model.restrict()


def test_figure_edges_are_the_analysis_digraph(system_model):
    graph = build_digraph(system_model)
    expected = sorted((u, v, d["equation"]) for u, v, d in graph.edges(data=True))
    assert sorted(model_edges(system_model)) == expected
    assert ("hx", "wx", "C12") in expected and ("f1", "g1", "C1") in expected


def test_layout_places_every_vertex_without_overlap(system_model):
    lay = digraph_layout(system_model)
    names = set(system_model.signals) | set(system_model.faults)
    assert set(lay.pos) == names
    for a, b in itertools.combinations(lay.pos, 2):
        (x1, y1), (x2, y2) = lay.pos[a], lay.pos[b]
        assert (x1 - x2) ** 2 + (y1 - y2) ** 2 > 0.5 ** 2, (a, b)
    assert {lay.classes[n] for n in names} == {"unknown", "measured", "input", "fault"}


def test_layout_follows_the_signal_flow_by_subsystem(system_model):
    lay = digraph_layout(system_model)
    order = [g for col in lay.columns for g in col.groups]
    assert order[0] == INPUT_GROUP
    assert order.index("wheels") < order.index("dynamics") < order.index("kinematics") \
        < order.index("uv")
    x = {n: p[0] for n, p in lay.pos.items()}
    assert x["ux"] < x["varpi1"] < x["hx"] < x["wx"] < x["phi"] < x["phi_u"]
    # Each fault sits next to the vertex it acts on.
    for eq in system_model.equations:
        for f in eq.faults:
            (fx, fy), (tx, ty) = lay.pos[f], lay.pos[eq.lhs]
            assert ((fx - tx) ** 2 + (fy - ty) ** 2) ** 0.5 < 1.0, f


def test_full_level_layout_handles_the_feedback_loop(packaged_model, tmp_path):
    full = packaged_model.restrict("full")
    lay = digraph_layout(full)
    assert set(full.signals) <= set(lay.pos)
    png = plot_digraph(full, tmp_path / "full.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(("name", "expected"), [
    ("varpi1", r"$\varpi_{1}$"), ("phi_hat", r"$\hat{\phi}$"), ("wx", r"$\omega_{x}$"),
    ("ux", "$u_{x}$"), ("theta_u", r"$\theta_{u}$"), ("f_w1", "$f_{w1}$"),
    ("f_phi", r"$f_{\phi}$"), ("g1", "$g_{1}$"), ("speed", r"$\mathrm{speed}$"),
])
def test_tex_names(name, expected):
    assert tex(name) == expected


def test_document_renders_markdown_and_escaped_html():
    doc = Document("T")
    doc.heading("Part A")
    doc.paragraph("a **bold** `x<y` word")
    doc.table(["k", "v|w"], [["1", "<b>"]], caption="cap")
    doc.figure("figures/a.png", "the figure")
    doc.note("not built", kind="unavailable")
    md = doc.to_markdown()
    assert md.startswith("# T\n")
    assert "[Part A](#part-a)" in md
    assert "| k | v\\|w |" in md and "| 1 | <b> |" in md
    assert "![the figure](figures/a.png)" in md
    assert "> **Unavailable:** not built" in md
    html = doc.to_html()
    assert '<h2 id="part-a">Part A</h2>' in html
    assert "<b>bold</b>" in html and "<code>x&lt;y</code>" in html
    assert "<td style=\"text-align:left\">&lt;b&gt;</td>" in html
    assert '<img src="figures/a.png"' in html
    assert 'class="note unavailable"' in html
