# SPDX-License-Identifier: Apache-2.0
"""Sensor placement against FDT's SensorPlacementIsolability/Detectability, and its CLI."""

from __future__ import annotations

import contextlib
import io
import json

import pytest
from structural_oracle import fdt_model

from spacecraft_fdi.analysis.structural import analyze_structural, find_msos, mso_arrs
from spacecraft_fdi.analysis.structure.graph import structure_of
from spacecraft_fdi.analysis.structure.samples import random_model
from spacecraft_fdi.cli import main
from spacecraft_fdi.errors import AnalysisError, ModelError
from spacecraft_fdi.sensors import diagnosability, place_sensors

INT_SETS = [("wy", "psi"), ("theta", "psi"), ("wx", "wy", "wz"), ("wx", "wy", "phi"),
            ("wx", "wz", "theta"), ("wx", "phi", "theta"), ("wy", "wz", "phi"),
            ("wz", "phi", "theta")]


def _minimal(family: list[tuple[str, ...]]) -> list[tuple[str, ...]]:
    sets = [frozenset(s) for s in family]
    keep = {s for s in sets if not any(o < s for o in sets)}
    return sorted(tuple(sorted(s)) for s in keep)


def fdt_sensor_sets(model, *, detectability: bool) -> list[tuple[str, ...]] | None:
    """FDT's minimal sensor sets over the model's unknowns (None: FDT cannot answer)."""
    dm, _ = fdt_model(model)
    dm.PossibleSensorLocations(list(model.unknown))
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            res = (dm.SensorPlacementDetectability() if detectability
                   else dm.SensorPlacementIsolability())
    except TypeError:      # FDT refuses underdetermined models (returns None internally)
        return None
    if res is None:
        return None
    # FDT returns [] for "nothing needed" (detectability) and may return supersets.
    return _minimal([tuple(str(x) for x in s) for s in res[0]]) or [()]


def _mine(model, require: str) -> list[tuple[str, ...]]:
    return sorted(tuple(sorted(s)) for s in place_sensors(model, require=require).sets)


def test_packaged_model_mixed_needs_nothing(packaged_model):
    p = place_sensors(packaged_model.restrict("system"))
    assert p.sets == ((),)
    assert fdt_sensor_sets(packaged_model.restrict("system"), detectability=False) == [()]


def test_packaged_subsystem_equals_fdt(packaged_model):
    sub = packaged_model.restrict("subsystem")
    p = place_sensors(sub)
    assert list(p.sets) == INT_SETS
    assert _mine(sub, "isolability") == fdt_sensor_sets(sub, detectability=False)


def test_packaged_model_integral_causality(packaged_model):
    system = packaged_model.restrict("system")
    p = place_sensors(system, causality="int")
    assert list(p.sets) == INT_SETS
    doc = p.to_json()
    assert doc["smallest"] == 2 and doc["complete"] is True
    assert ["f1", "f3"] in doc["non_isolable_now"]
    # Check one answer with the full MSO analysis of the extended structure.
    s = structure_of(system).with_sensors(["wy", "psi"])
    arrs = mso_arrs(find_msos(s), "int")
    assert all(any(fi in a.faults and fj not in a.faults for a in arrs)
               for fi in system.faults for fj in system.faults if fi != fj)


@pytest.mark.slow
def test_random_models_equal_fdt():
    compared = 0
    for seed in range(120):
        model = random_model(seed)
        for require in ("isolability", "detectability"):
            theirs = fdt_sensor_sets(model, detectability=require == "detectability")
            if theirs is None:
                continue
            assert _mine(model, require) == theirs, (model.name, require)
            compared += 1
    assert compared > 200


def test_diagnosability_matches_structural_analysis(packaged_model):
    system = packaged_model.restrict("system")
    for c in ("der", "int", "mixed"):
        d = diagnosability(structure_of(system), causality=c)
        r = analyze_structural(system, causality=c)
        assert d.detectable == frozenset(r.detectable)
        want = {(fi, fj) for fi in r.detectable for fj in system.faults
                if fj != fi and fj not in r.isolability[fi]}
        assert d.isolable == want


def test_max_size_and_candidates(packaged_model):
    system = packaged_model.restrict("system")
    p = place_sensors(system, causality="int", max_size=2)
    assert list(p.sets) == INT_SETS[:2] and p.complete is False
    p = place_sensors(system, causality="int", candidates=["wx", "wy", "wz"])
    assert p.sets == (("wx", "wy", "wz"),)


def test_bad_inputs_raise(packaged_model):
    system = packaged_model.restrict("system")
    with pytest.raises(ModelError, match="sensor candidate 'g1' is not an unknown"):
        place_sensors(system, candidates=["g1"])
    with pytest.raises(AnalysisError, match="unknown causality 'x'"):
        place_sensors(system, causality="x")
    with pytest.raises(AnalysisError, match="unknown requirement 'all'"):
        place_sensors(system, require="all")
    with pytest.raises(AnalysisError, match="unknown causality"):
        diagnosability(structure_of(system), causality="y")


def test_cli_json(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["sensors", "--causality", "int", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["sets"][:2] == [["wy", "psi"], ["theta", "psi"]]
    assert doc["level"] == "system"
    text = capsys.readouterr().out
    assert "{wy, psi}" in text and "JSON written" in text


def test_cli_text_and_stdout_json(capsys):
    assert main(["sensors"]) == 0
    assert "no extra measurement needed" in capsys.readouterr().out
    assert main(["sensors", "--level", "subsystem", "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["smallest"] == 2


def test_cli_bad_candidate_exits_2(capsys):
    assert main(["sensors", "--candidates", "nope"]) == 2
    assert "sensor candidate 'nope'" in capsys.readouterr().err
