# SPDX-License-Identifier: Apache-2.0
"""The bulk structural path (MsoTable, lazy records, streamed JSON, C causality) equals the
record-by-record reference: same records, same ``analyze --json`` bytes, same tables."""

from __future__ import annotations

import io
import json
import pickle

import pytest

from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.analysis.structural import (
    CAUSALITIES,
    analyze_structural,
    analyze_structural_reference,
    find_msos,
    find_msos_reference,
    mso_table,
    structure_of,
)
from spacecraft_fdi.analysis.structure import causality as causality_mod
from spacecraft_fdi.analysis.structure.causality import causality_flags
from spacecraft_fdi.analysis.structure.mso import find_mso_masks, native_available
from spacecraft_fdi.analysis.structure.records import MsoTable, RecordView
from spacecraft_fdi.analysis.structure.samples import copies, random_model
from spacecraft_fdi.cli import main
from spacecraft_fdi.cli.analyze import print_tables, write_json_chunks
from spacecraft_fdi.errors import ConfigError, UnknownEngine
from spacecraft_fdi.model import model_from_dict

DENSE = {"n_unknown": 10, "n_known": 5, "n_equations": 20}   # the bench's families B and C


def _models():
    yield from (random_model(seed) for seed in range(40))
    yield random_model(7004, **DENSE)       # 1,064 MSO sets, 5 differential constraints
    yield random_model(26014, **DENSE)      # 4,903 MSO sets, 26 equations (bench family C)


@pytest.mark.slow
def test_native_causality_equals_the_python_tests():
    assert native_available()
    for model in _models():
        s = structure_of(model)
        masks = find_mso_masks(s.incidence)
        native = causality_flags(s.incidence, s.differential, masks)
        python = causality_flags(s.incidence, s.differential, masks, engine="python")
        assert native == python, model.name


def test_causality_flags_are_the_per_set_verdicts():
    model = random_model(7004, **DENSE)
    s = structure_of(model)
    masks = find_mso_masks(s.incidence)
    flags = causality_flags(s.incidence, s.differential, masks)
    seen = set()
    for m, f in zip(masks, flags, strict=True):
        want = causality_mod.mso_causality(s.incidence, s.differential, m)
        assert (bool(f & causality_mod.DER), bool(f & causality_mod.INT)) == (
            want["der"], want["int"])
        seen.add(f)
    assert seen == {0, 1, 2, 3}   # every verdict occurs


def test_native_causality_refuses_bad_input():
    from spacecraft_fdi.native import _msoc  # type: ignore[attr-defined]

    with pytest.raises(ValueError, match=r"need 1\.\.64 equations"):
        _msoc.causality([], [], [])
    with pytest.raises(ValueError, match="bad differential constraint"):
        _msoc.causality([1, 3], [(5, 0, 1)], [3])
    with pytest.raises(ValueError, match="mask outside the equations"):
        _msoc.causality([1, 3], [(1, 0, 1)], [4])


def test_unknown_engines_are_refused():
    s = structure_of(random_model(3))
    with pytest.raises(UnknownEngine, match="MSO table: unknown engine 'fast'"):
        MsoTable.build(s, [], engine="fast")
    with pytest.raises(UnknownEngine, match="causality: unknown engine 'C'"):
        causality_flags(s.incidence, s.differential, [], engine="C")


@pytest.mark.slow
def test_bulk_table_equals_the_python_table():
    for model in _models():
        s = structure_of(model)
        masks = find_mso_masks(s.incidence)
        a = MsoTable.build(s, masks)
        b = MsoTable.build(s, masks, engine="python")
        assert (a.masks, a.fault_masks, a.known_masks, a.flags) == (
            b.masks, b.fault_masks, b.known_masks, b.flags), model.name


@pytest.mark.slow
def test_records_equal_the_reference():
    for model in _models():
        assert find_msos(model) == find_msos_reference(model), model.name
        assert find_msos(model, with_causality=False) == find_msos_reference(
            model, with_causality=False), model.name


def test_wide_structures_take_the_python_steps(packaged_model):
    """78 equations (> 64 bits): Python ints throughout, the same records and JSON."""
    model = copies(packaged_model.restrict("system"), 3)
    assert len(structure_of(model).equations) > 64
    assert find_msos(model) == find_msos_reference(model)
    r, q = analyze_structural(model, causality="int"), analyze_structural_reference(
        model, causality="int")
    assert "".join(r.json_chunks()) == json.dumps(q.to_json(), indent=2)


@pytest.mark.slow
@pytest.mark.parametrize("causality", CAUSALITIES)
def test_analysis_and_json_bytes_equal_the_reference(causality, packaged_model):
    models = [packaged_model.restrict("system"), *(random_model(s) for s in range(0, 40, 3)),
              random_model(7004, **DENSE)]
    for model in models:
        r = analyze_structural(model, causality=causality)
        q = analyze_structural_reference(model, causality=causality)
        assert r == q, model.name
        want = json.dumps(q.to_json(), indent=2)
        assert "".join(r.json_chunks()) == want, model.name
        assert json.dumps(r.to_json(), indent=2) == want, model.name
        # the tables: bulk columns for the lazy records, row by row for the reference
        a, b = io.StringIO(), io.StringIO()
        print_tables(r, out=a)
        print_tables(q, out=b)
        assert a.getvalue() == b.getvalue(), model.name


def test_no_usable_set_and_no_set_at_all():
    empty = model_from_dict({
        "name": "just_determined", "signals": {"unknown": ["x"], "measured": ["y"]},
        "faults": ["f"], "equations": [{"id": "e1", "lhs": "y", "expr": "y = x + f"}]})
    r = analyze_structural(empty)
    assert len(r.msos or ()) == 0 and len(r.arrs) == 0
    assert "".join(r.json_chunks()) == json.dumps(
        analyze_structural_reference(empty).to_json(), indent=2)
    for seed in range(40):
        model = random_model(seed)
        r = analyze_structural(model, causality="int")
        if len(r.arrs) == 0 and len(r.msos or ()) > 0:
            q = analyze_structural_reference(model, causality="int")
            assert "".join(r.json_chunks()) == json.dumps(q.to_json(), indent=2)
            a, b = io.StringIO(), io.StringIO()
            print_tables(r, out=a)
            print_tables(q, out=b)
            assert a.getvalue() == b.getvalue()
            return
    pytest.fail("no seed without an integral-causality ARR")  # pragma: no cover


def test_record_view_is_a_read_only_sequence(packaged_model):
    system = packaged_model.restrict("system")
    r = analyze_structural(system, causality="der")
    q = analyze_structural_reference(system, causality="der")
    arrs = r.arrs
    assert isinstance(arrs, RecordView) and len(arrs) == 39
    assert arrs == q.arrs and q.arrs == arrs and arrs == list(q.arrs)
    assert arrs != q.arrs[:-1] and arrs != "MSO1"
    assert arrs[0] is arrs[0] and isinstance(arrs[0], Arr)       # built once, on access
    assert arrs[-1] == q.arrs[-1] and arrs[2:5] == q.arrs[2:5]
    with pytest.raises(IndexError, match="out of range"):
        arrs[39]
    assert pickle.loads(pickle.dumps(arrs)) == q.arrs              # pickles as the tuple
    with pytest.raises(TypeError, match="unhashable"):   # as the tuple of records
        hash(arrs)
    assert "39 arr records of 55 MSO sets" in repr(arrs)
    table = mso_table(system)
    assert table.count("der") == 39 and table.count("int") == 5 and len(table) == 55
    assert r.msos is not None and r.msos[0] == q.msos[0]


def test_cli_json_streams_the_same_bytes(tmp_path, capsys, packaged_model):
    out = tmp_path / "deep" / "r.json"
    assert main(["analyze", "--mode", "structural", "--causality", "int", "--json",
                 str(out)]) == 0
    want = json.dumps(analyze_structural_reference(packaged_model.restrict("system"),
                                                   causality="int").to_json(), indent=2)
    assert out.read_text(encoding="utf-8") == want + "\n"
    capsys.readouterr()
    assert main(["analyze", "--mode", "structural", "--causality", "int", "--json", "-"]) == 0
    assert capsys.readouterr().out == want + "\n"


def test_unwritable_json_is_one_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"file/r\.json: cannot write JSON"):
        write_json_chunks(str(blocker / "r.json"), iter(["{}"]))
