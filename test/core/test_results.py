# SPDX-License-Identifier: Apache-2.0
"""Typed, versioned results (issue 25): the JSON Schemas of ``/fdi/isolation`` and of the replay
summary, the package's validator against ``jsonschema``, the typed decoder's round trip, and
the real outputs (the live node's isolation JSON is validated by every DDS test through
``hil_tools.Listener``; here the same builder's output over a replayed fault case and the
``replay --json`` file)."""

from __future__ import annotations

import copy
import dataclasses
import json
import random

import jsonschema
import pytest
from conftest import ROOT

from spacecraft_fdi.errors import ConfigError, MessageError
from spacecraft_fdi.results import (
    ISOLATION_SCHEMA,
    REPLAY_SUMMARY_SCHEMA,
    SCHEMA_FILES,
    IsolationResult,
    load_schema,
    parse_json,
    validate,
)

SCHEMAS = ROOT / "config" / "schemas"


@pytest.fixture(scope="module")
def case_outputs(tmp_path_factory):
    """Isolation dicts and the replay summary of a short gyro-1 fault bag (the probe)."""
    from spacecraft_fdi.bag.samples import replay_bag
    from spacecraft_fdi.contract import FdiConfig
    from spacecraft_fdi.ros.outputs import OutputBuilder
    from spacecraft_fdi.ros.simbag import write_sim_bag
    from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config

    tmp = tmp_path_factory.mktemp("res")
    path = tmp / "case.mcap"
    # paper case 3 (gyro 1 pinned at 1e-3 rad/s), its onset moved from 1850 s to 60 s
    (tmp / "short.yaml").write_text(
        "duration: 100.0\nseed: 13\nfaults:\n"
        "  - {target: gyro1, type: saturation, start: 60.0, magnitude: 1.0e-3}\n",
        encoding="utf-8")
    sim = Simulator(load_sim_config(), load_scenario(tmp / "short.yaml"))
    write_sim_bag(path, sim)
    config = FdiConfig.default()
    result = replay_bag(path, config=config)
    core = result.core
    builder = OutputBuilder(core.residual_ids, core.pipeline.signature,
                            interface=core.pipeline.interface)
    docs = [builder.isolation_dict(o) for o in result.outputs[:: 10]]
    docs += [builder.isolation_dict(o) for o in result.outputs[-50:]]
    return docs, result.summary, path


def test_every_schema_file_is_a_valid_draft_2020_12_schema_with_its_id():
    for schema_id, name in SCHEMA_FILES.items():
        doc = json.loads((SCHEMAS / name).read_text(encoding="utf-8"))
        jsonschema.Draft202012Validator.check_schema(doc)
        assert doc["$id"] == schema_id
        assert doc["properties"]["schema"] == {"const": schema_id}
        assert load_schema(schema_id)["$id"] == schema_id
    with pytest.raises(ConfigError, match="unknown result schema 'x/1'"):
        load_schema("x/1")


def test_the_replay_schema_copies_the_isolation_definitions_exactly():
    iso = load_schema(ISOLATION_SCHEMA)["$defs"]
    rep = load_schema(REPLAY_SUMMARY_SCHEMA)["$defs"]
    for name in ("diagnosis", "estimate", "faults"):
        assert rep[name] == iso[name], name


@pytest.mark.slow
def test_real_isolation_outputs_validate_and_round_trip(case_outputs):
    docs, _summary, _path = case_outputs
    schema = dict(load_schema(ISOLATION_SCHEMA))
    assert any(d["diagnoses"] for d in docs) and any(d["estimates"] for d in docs)
    for doc in docs:
        doc = json.loads(json.dumps(doc))           # what travels in std_msgs/String
        jsonschema.validate(doc, schema)
        typed = IsolationResult.from_dict(doc)
        assert typed.to_dict() == doc
        assert IsolationResult.from_json(json.dumps(doc)) == typed


def test_the_replay_summary_validates(case_outputs, tmp_path, capsys):
    from spacecraft_fdi import cli

    _docs, summary, path = case_outputs
    schema = dict(load_schema(REPLAY_SUMMARY_SCHEMA))
    doc = json.loads(json.dumps(summary))
    jsonschema.validate(doc, schema)
    validate(doc, REPLAY_SUMMARY_SCHEMA)
    assert doc["schema"] == REPLAY_SUMMARY_SCHEMA and doc["episodes"]
    out = tmp_path / "s.json"
    assert cli.main(["replay", str(path), "--json", str(out)]) == 0
    written = json.loads(out.read_text(encoding="utf-8"))
    jsonschema.validate(written, schema)
    validate(written, REPLAY_SUMMARY_SCHEMA)


def test_the_dataclasses_are_the_schemas_properties():
    props = set(load_schema(ISOLATION_SCHEMA)["properties"])
    names = {"stamp": "stamp_s", "episode_start": "episode_start_s"}
    fields = {f.name for f in dataclasses.fields(IsolationResult)}
    assert {names.get(p, p) for p in props} == fields
    from spacecraft_fdi.results import DiagnosisRecord, Estimate

    defs = load_schema(ISOLATION_SCHEMA)["$defs"]
    assert {f.name for f in dataclasses.fields(DiagnosisRecord)} == \
        set(defs["diagnosis"]["properties"])
    assert {f.name for f in dataclasses.fields(Estimate)} == set(defs["estimate"]["properties"])


def _mutations(doc, rng, n):
    """Damaged copies: a key dropped, added, or a value replaced by one of another type."""
    paths = []

    def walk(v, path):
        paths.append(path)
        if isinstance(v, dict):
            for k, x in v.items():
                walk(x, (*path, k))
        elif isinstance(v, list):
            for i, x in enumerate(v):
                walk(x, (*path, i))

    walk(doc, ())
    odd = [None, -1, 1.5, "X", [], {}, True, "FAULTY", [1], {"a": 1}]
    for _ in range(n):
        d = copy.deepcopy(doc)
        path = rng.choice(paths[1:])
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        kind = rng.random()
        if kind < 0.2 and isinstance(parent, dict):
            del parent[path[-1]]
        elif kind < 0.3 and isinstance(parent, dict):
            parent["unexpected_key"] = 1
        else:
            parent[path[-1]] = rng.choice(odd)
        yield d


@pytest.mark.slow
@pytest.mark.parametrize("schema_id", [ISOLATION_SCHEMA, REPLAY_SUMMARY_SCHEMA])
def test_the_package_validator_agrees_with_jsonschema(case_outputs, schema_id):
    docs, summary, _path = case_outputs
    base = json.loads(json.dumps(docs[-1] if schema_id == ISOLATION_SCHEMA else summary))
    schema = dict(load_schema(schema_id))
    rng = random.Random(7)
    checked = refused = 0
    for d in _mutations(base, rng, 400):
        ok_js = jsonschema.Draft202012Validator(schema).is_valid(d)
        try:
            validate(d, schema_id)
            ours = True
        except MessageError:
            ours = False
        assert ours == ok_js, json.dumps(d)[:300]
        checked += 1
        refused += not ours
    assert checked == 400 and refused > 200


def test_decoder_errors_are_one_line_naming_the_key(case_outputs):
    docs, _s, _p = case_outputs
    doc = json.loads(json.dumps(docs[-1]))
    bad = copy.deepcopy(doc)
    bad["states"][next(iter(bad["states"]))] = "BROKEN"
    with pytest.raises(MessageError, match=r"isolation result: states\.ARR\d: 'BROKEN' is not "
                                           r"one of OK, PENDING, FAULT, STALE, INVALID"):
        IsolationResult.from_dict(bad)
    with pytest.raises(MessageError, match=r"schema: 'spacecraft_fdi/isolation/9' is not"):
        IsolationResult.from_dict({**doc, "schema": "spacecraft_fdi/isolation/9"})
    with pytest.raises(MessageError, match=r"\(document\): missing key 'stamp'"):
        IsolationResult.from_dict({k: v for k, v in doc.items() if k != "stamp"})
    with pytest.raises(MessageError, match=r"unknown key 'extra'"):
        IsolationResult.from_dict({**doc, "extra": 1})
    with pytest.raises(MessageError, match="NaN is not JSON"):
        IsolationResult.from_json(json.dumps({**doc, "stamp": float("nan")}))
    with pytest.raises(MessageError, match="not JSON"):
        IsolationResult.from_json('{"schema": ')
    with pytest.raises(MessageError, match="expected a std_msgs/msg/String, got int"):
        IsolationResult.from_msg(3)
    with pytest.raises(MessageError, match="more than"):
        parse_json(" " * (16 * 1024 * 1024 + 1), what="x")


def test_from_msg_reads_a_real_std_msgs_string(case_outputs):
    from std_msgs.msg import String

    docs, _s, _p = case_outputs
    msg = String(data=json.dumps(docs[-1]))
    assert IsolationResult.from_msg(msg).to_dict() == docs[-1]
