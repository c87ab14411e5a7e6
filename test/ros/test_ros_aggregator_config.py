# SPDX-License-Identifier: Apache-2.0
"""config/diagnostic_aggregator.yaml: a valid aggregator params file that groups every status
fdi_node publishes into exactly one of Components / Residuals / Streams / Node.

diagnostic_aggregator is C++ and not installable in the venv, so its matching and naming rules
are restated here from its Jazzy sources (``generic_analyzer.cpp``: ``regex`` is a full
``std::regex_match``, ``expected``/``name`` exact, ``startswith`` a prefix, ``contains`` a
substring; ``status_item.hpp``: an item's output name is ``<analyzer path>/<name with "/" -> " ">``
with a leading ``remove_prefix`` stripped). The status names are the real ones: built by the
node's own :class:`~spacecraft_fdi.ros.outputs.OutputBuilder` for the packaged selection.
"""

from __future__ import annotations

import re

import pytest
import yaml
from conftest import ROOT

CONFIG = ROOT / "config" / "diagnostic_aggregator.yaml"
ANALYZER_TYPES = {"diagnostic_aggregator/GenericAnalyzer", "diagnostic_aggregator/AnalyzerGroup"}
MATCHERS = ("startswith", "contains", "name", "expected", "regex", "find_and_remove_prefix")
GENERIC_KEYS = {"type", "path", "timeout", "num_items", "discard_stale", "remove_prefix",
                *MATCHERS}


def _params() -> dict:
    doc = yaml.safe_load(CONFIG.read_text(encoding="utf-8"))
    assert list(doc) == ["/**"], "keyed '/**': applies to the aggregator under any name/namespace"
    return doc["/**"]["ros__parameters"]


def _leaves(analyzers: dict, base: str) -> list[tuple[str, dict]]:
    """(output path, GenericAnalyzer params) of every leaf, AnalyzerGroups flattened."""
    out = []
    for key, a in analyzers.items():
        if not isinstance(a, dict):
            continue  # pub_rate, path, ... at the top
        assert a.get("type") in ANALYZER_TYPES, f"analyzer {key!r}: type {a.get('type')!r}"
        assert isinstance(a.get("path"), str) and a["path"], f"analyzer {key!r}: no path"
        path = f"{base}/{a['path']}"
        if a["type"].endswith("AnalyzerGroup"):
            assert set(a) == {"type", "path", "analyzers"}, key
            out += _leaves(a["analyzers"], path)
        else:
            assert set(a) <= GENERIC_KEYS, f"analyzer {key!r}: unknown {set(a) - GENERIC_KEYS}"
            assert any(m in a for m in MATCHERS), f"analyzer {key!r} matches nothing"
            for m in (*MATCHERS, "remove_prefix"):
                if m in a:
                    assert isinstance(a[m], list) and all(isinstance(v, str) for v in a[m]), \
                        f"analyzer {key!r}: {m} must be a list of strings"
            out.append((path, a))
    return out


def _matches(a: dict, name: str) -> bool:
    return (any(re.fullmatch(r, name) for r in a.get("regex", []))
            or name in a.get("expected", []) or name in a.get("name", [])
            or any(name.startswith(s) for s in a.get("startswith", []))
            or any(name.startswith(s) for s in a.get("find_and_remove_prefix", []))
            or any(s in name for s in a.get("contains", [])))


def _output_name(path: str, a: dict, name: str) -> str:
    nice = name.replace("/", " ")
    for chaff in (*a.get("remove_prefix", []), *a.get("find_and_remove_prefix", [])):
        chaff = chaff.replace("/", " ")
        if nice.startswith(chaff):
            nice = nice[len(chaff):]
        nice = nice.removeprefix(" ")
        if nice.startswith(":"):
            nice = nice[2:]
    return f"{path}/{nice}"


def _status_names(prefix: str) -> list[str]:
    """What fdi_node (node name ``prefix``) puts on /diagnostics for one tick."""
    from spacecraft_fdi.fdi.core import FdiOutput
    from spacecraft_fdi.ros.outputs import OutputBuilder
    from spacecraft_fdi.selection import load_selection
    from spacecraft_fdi.sim.names import COMPONENTS, STREAMS

    arrs = load_selection().arrs
    ids = tuple(a.id for a in arrs)
    from spacecraft_fdi.interface import load_interface

    builder = OutputBuilder(ids, {a.id: tuple(a.faults) for a in arrs}, prefix=prefix,
                            interface=load_interface())
    out = FdiOutput(stamp_s=20.0, residuals=(0.0,) * len(ids), thresholds=(1.0,) * len(ids),
                    states=("OK",) * len(ids), fired=(), candidates=(), support={},
                    stream_status=dict.fromkeys(STREAMS, "OK"),
                    component_status=dict.fromkeys(COMPONENTS, "OK"))
    names = [s.name for s in builder.diagnostics_msg(out).status]
    return [*names, f"{prefix}: node"]  # the live node's own status (counters)


def test_aggregator_config_is_a_valid_analyzer_tree():
    params = _params()
    assert isinstance(params["pub_rate"], float) and params["pub_rate"] > 0
    leaves = _leaves(params, params.get("path", "") or "")
    assert [p for p, _ in leaves] == ["/FDI/Components", "/FDI/Residuals", "/FDI/Streams",
                                      "/FDI/Node"]
    for path, a in leaves:
        assert isinstance(a.get("timeout", 5.0), float) and a.get("timeout", 5.0) > 0, path
        for r in a.get("regex", []):
            re.compile(r)


@pytest.mark.parametrize("prefix", ["fdi_node", "sc1/fdi_node", "probe_b/fdi"])
def test_every_status_lands_in_exactly_one_group(prefix):
    leaves = _leaves(_params(), "")
    names = _status_names(prefix)
    groups = {"components": "/FDI/Components", "residuals": "/FDI/Residuals",
              "streams": "/FDI/Streams", "isolation": "/FDI/Node", "node": "/FDI/Node"}
    outputs = []
    for name in names:
        hits = [(path, a) for path, a in leaves if _matches(a, name)]
        assert len(hits) == 1, f"{name!r} matched by {[p for p, _ in hits]}"
        (path, a), = hits
        kind = name.split(": ", 1)[1].split("/", 1)[0]
        assert path == groups[kind], name
        outputs.append(_output_name(path, a, name))
    assert len(set(outputs)) == len(outputs), "two statuses would merge in the aggregator"
    if prefix == "fdi_node":  # the default node: the prefix is removed, the leaf name is left
        assert "/FDI/Components/gyro1" in outputs and "/FDI/Residuals/ARR1" in outputs
        assert "/FDI/Streams/gyro" in outputs and "/FDI/Node/isolation" in outputs
        assert "/FDI/Node/node" in outputs


def test_two_namespaced_nodes_stay_apart_in_the_aggregate():
    leaves = _leaves(_params(), "")
    seen: dict[str, str] = {}
    for prefix in ("fdi_node", "sc1/fdi_node", "sc2/fdi_node"):
        for name in _status_names(prefix):
            (path, a), = [(p, a) for p, a in leaves if _matches(a, name)]
            out = _output_name(path, a, name)
            assert out not in seen, f"{name!r} and {seen.get(out)!r} both become {out!r}"
            seen[out] = name
