# SPDX-License-Identifier: Apache-2.0
"""config/foxglove/spacecraft_fdi.json: a valid Foxglove layout whose panels read the topics
and fields fdi_node (and ``replay --out``) publish, in the packaged selection's residual order.

Layout format (what Foxglove's "Import layout" takes): ``configById`` (panel id
``"<PanelType>!<id>"`` -> panel config), ``layout`` (a binary split tree of panel ids:
``{"direction": "row"|"column", "first", "second", "splitPercentage"}``), ``globalVariables``,
``userNodes``, ``playbackConfig``. Message paths are ``<topic>.<field>[<index>]``.
"""

from __future__ import annotations

import json
import re

import pytest
from conftest import ROOT

LAYOUT = ROOT / "config" / "foxglove" / "spacecraft_fdi.json"
PANEL_ID = re.compile(r"^(?P<type>[A-Za-z][\w. ]*)!(?P<id>\w+)$")
PATH = re.compile(r"^(?P<topic>/[\w/]+)\.(?P<field>[a-z_]\w*)(?:\[(?P<index>\d+)\])?$")


@pytest.fixture(scope="module")
def layout() -> dict:
    return json.loads(LAYOUT.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def selection():
    from spacecraft_fdi.selection import load_selection

    return load_selection()


def _leaves(node, out: list[str]) -> list[str]:
    if isinstance(node, str):
        out.append(node)
        return out
    assert set(node) <= {"direction", "first", "second", "splitPercentage"}, node
    assert node["direction"] in ("row", "column")
    assert 0 < node.get("splitPercentage", 50) < 100
    _leaves(node["first"], out)
    _leaves(node["second"], out)
    return out


def _published() -> dict[str, type]:
    """Absolute topic -> message class of what fdi_node publishes in the root namespace."""
    from spacecraft_fdi.ros.outputs import OUTPUT_TYPES, OutputTopics

    return {topic: OUTPUT_TYPES[key] for key, topic in OutputTopics().absolute("/").items()}


def _panels(layout: dict, kind: str) -> list[dict]:
    return [cfg for pid, cfg in layout["configById"].items()
            if PANEL_ID.match(pid).group("type") == kind]


def test_layout_is_a_complete_foxglove_layout(layout):
    assert set(layout) == {"configById", "globalVariables", "userNodes", "playbackConfig",
                           "layout"}
    for pid in layout["configById"]:
        assert PANEL_ID.match(pid), pid
    leaves = _leaves(layout["layout"], [])
    assert len(leaves) == len(set(leaves)), "a panel appears twice in the layout tree"
    assert set(leaves) == set(layout["configById"]), "panels without a place, or vice versa"
    kinds = {PANEL_ID.match(p).group("type") for p in leaves}
    assert kinds == {"Plot", "StateTransitions", "DiagnosticSummary", "RawMessages"}


def test_every_message_path_names_a_published_topic_and_field(layout):
    published = _published()
    paths = [p["value"] for kind in ("Plot", "StateTransitions") for cfg in _panels(layout, kind)
             for p in cfg["paths"]]
    assert paths
    for value in paths:
        m = PATH.match(value)
        assert m, f"not a <topic>.<field>[i] path: {value}"
        cls = published.get(m.group("topic"))
        assert cls is not None, f"{value}: the node publishes no {m.group('topic')}"
        fields = cls.get_fields_and_field_types()
        assert m.group("field") in fields, f"{value}: {cls.__name__} has no {m.group('field')}"
    for cfg in _panels(layout, "DiagnosticSummary"):
        assert cfg["topicToRender"] == "/diagnostics" and "/diagnostics" in published
    (raw,) = _panels(layout, "RawMessages")
    assert raw["topicPath"] == "/fdi/isolation" and "/fdi/isolation" in published


def test_plots_pair_each_residual_with_its_threshold_in_selection_order(layout, selection):
    ids = [a.id for a in selection.arrs]
    plots = _panels(layout, "Plot")
    assert len(plots) == len(ids)
    for i, (rid, cfg) in enumerate(zip(ids, plots)):
        values = [p["value"] for p in cfg["paths"]]
        assert values == [f"/fdi/residuals.data[{i}]", f"/fdi/thresholds.data[{i}]"], rid
        assert all(p["label"].startswith(rid) for p in cfg["paths"]), \
            f"plot {i} is labelled for another residual than {rid}: stale layout?"
        assert rid in cfg["foxglovePanelTitle"]
        assert cfg["xAxisVal"] == "timestamp" and cfg["isSynced"]


def test_state_transitions_show_every_residual_state(layout, selection):
    ids = [a.id for a in selection.arrs]
    (states,) = _panels(layout, "StateTransitions")
    assert [p["value"] for p in states["paths"]] == [
        f"/fdi/states.data[{i}]" for i in range(len(ids))]
    assert [p["label"] for p in states["paths"]] == ids
