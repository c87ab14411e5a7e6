# SPDX-License-Identifier: Apache-2.0
"""Multiple-fault diagnosis: minimal hitting sets (against brute force), ranking with monitor
evidence, consistency with today's single-fault isolator on the paper's ARRs."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from spacecraft_fdi.detection.diagnosis import (
    Diagnosis,
    exonerated_by,
    minimal_diagnoses,
    monitor_evidence,
    rank_diagnoses,
)
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.sim.names import COMPONENTS

SIGNAL_FAULT = {sig: fault for fault, sig in COMPONENTS.values()}


@pytest.fixture(scope="module")
def pipe():
    from spacecraft_fdi.fdi import FdiConfig
    from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs

    return build_pipeline(FdiConfig.default(arrs=resolve_arrs("paper"), thresholds=None))


def _diagnose(pipe, fired, *, settled=True, monitors=None, k=2):
    quiet = [r for r in pipe.residual_ids if r not in fired]
    exon = exonerated_by(quiet, pipe.signature, pipe.sensitivity) if settled else {}
    return rank_diagnoses(fired={r: pipe.signature[r] for r in fired}, faults=pipe.faults,
                          monitors=monitors, exonerated=exon, max_cardinality=k)


def test_concurrent_uv_x_bias_and_wheel_1_friction(pipe):
    # UV x bias fires ARR7, wheel 1 friction ARR1; the other residuals stay quiet
    ds = _diagnose(pipe, {"ARR7", "ARR1"})
    assert ("f_phi", "f_w1") in [d.faults for d in ds]
    assert ds[0].faults == ("f_phi", "f_w1")
    assert ds[0].support == {"f_phi": ("ARR7",), "f_w1": ("ARR1",)}
    # before the pattern settles nothing is exonerated: wider, the pair still among them
    wide = _diagnose(pipe, {"ARR7", "ARR1"}, settled=False)
    assert ("f_phi", "f_w1") in [d.faults for d in wide] and len(wide) > len(ds)
    assert all(d.cardinality == 2 for d in wide)
    # single-fault reasoning finds nothing: today's 'unexplained'
    assert _diagnose(pipe, {"ARR7", "ARR1"}, k=1) == ()


@pytest.mark.parametrize(("fired", "first"), [
    ({"ARR7"}, {("f_phi",)}),
    ({"ARR8"}, {("f_theta",)}),
    ({"ARR4", "ARR5", "ARR6", "ARR7"}, {("f1",), ("f3",)}),
    ({"ARR1"}, {("f_w1",)}),
    ({"ARR4", "ARR5", "ARR6", "ARR8"}, {("f2",)}),
])
def test_a_single_fault_gives_its_singleton_first(pipe, fired, first):
    ds = _diagnose(pipe, fired)
    assert {d.faults for d in ds[:len(first)]} == first
    assert all(d.cardinality == 1 for d in ds[:len(first)])
    assert [d.rank for d in ds] == list(range(len(ds)))


def test_cardinality_one_equals_the_single_fault_isolator(pipe):
    iso = pipe.make_isolator()
    ids = pipe.residual_ids
    for n in range(1, len(ids) + 1):
        for fired in itertools.combinations(ids, n):
            quiet = [r for r in ids if r not in fired]
            for settled in (False, True):
                groups, _, _ = iso.candidates(fired=fired, quiet=quiet, settled=settled)
                exon = exonerated_by(quiet, pipe.signature, pipe.sensitivity) if settled else ()
                ds = minimal_diagnoses([frozenset(pipe.signature[r]) for r in fired],
                                       faults=pipe.faults, exonerated=exon, max_cardinality=1)
                assert {d[0] for d in ds} == {f for g in groups for f in g}, (fired, settled)


def test_monitor_evidence_names_the_unit(pipe):
    # gyro 1 saturation: residuals alone leave f1 / f3; a RAIL verdict on g1 names gyro 1
    fired = {"ARR4", "ARR5", "ARR6", "ARR7"}
    mons = monitor_evidence({"g1": "RAIL"}, SIGNAL_FAULT)
    ds = _diagnose(pipe, fired, monitors=mons)
    assert ds[0].faults == ("f1",) and ds[0].monitor_hits == 1
    assert ds[0].support["f1"] == ("ARR4", "ARR5", "ARR6", "ARR7", "monitor:g1:RAIL")
    assert ("f3",) not in [d.faults for d in ds]


def test_monitor_evidence_wins_over_exoneration(pipe):
    # gyro 1 frozen while the body rate is steady: no residual fires, ARR7 (direct in f1)
    # stays quiet; the monitor still names gyro 1
    mons = monitor_evidence({"g1": "FROZEN"}, SIGNAL_FAULT)
    exon = exonerated_by(pipe.residual_ids, pipe.signature, pipe.sensitivity)
    assert "f1" in exon
    ds = rank_diagnoses(fired={}, faults=pipe.faults, monitors=mons, exonerated=exon)
    assert [d.faults for d in ds] == [("f1",)]
    assert ds[0].to_json() == {"faults": ["f1"], "support": {"f1": ["monitor:g1:FROZEN"]},
                               "cardinality": 1, "monitor_hits": 1, "explained": 1,
                               "posterior": 1.0, "tied": False, "rank": 0}
    # a wheel-1 friction fault at the same time: the pair
    ds = _diagnose(pipe, {"ARR1"}, monitors=mons)
    assert ds[0].faults == ("f1", "f_w1")


def test_no_diagnosis_within_the_bound_is_empty(pipe):
    # three wheels at once need three faults
    assert _diagnose(pipe, {"ARR1", "ARR2", "ARR3"}) == ()
    assert {d.faults for d in _diagnose(pipe, {"ARR1", "ARR2", "ARR3"}, k=3)} == {
        ("f_w1", "f_w2", "f_w3")}
    a, b, c = frozenset("a"), frozenset("b"), frozenset("c")
    assert minimal_diagnoses([a, b, c], faults="abc", max_cardinality=2) == ()
    assert minimal_diagnoses([a | b], faults="abc", exonerated="ab") == ()
    assert minimal_diagnoses([], faults="abc") == ((),)
    assert rank_diagnoses(fired={}, faults="abc") == ()


def test_ranking_by_cardinality_then_evidence_then_priors_never_file_order():
    conflicts = {"R1": "ab", "R2": "bc", "R3": "cd", "R4": "ad"}
    # {a, c} and {b, d} each explain all four conflicts twice over: with equal priors they are
    # tied, listed by name whatever the model order (was: model order d c b a put {b, d} first)
    for order in ("dcba", "abcd", "cadb"):
        ds = rank_diagnoses(fired=conflicts, faults=order)
        assert [d.faults for d in ds] == [("a", "c"), ("b", "d")]
        assert [d.tied for d in ds] == [True, True]
        assert [d.posterior for d in ds] == pytest.approx([0.5, 0.5])
    assert ds[0].explained == 4 and ds[0].score == (2, 0, -4)
    # a more failure-prone unit breaks the tie, in either file order
    for order in ("dcba", "abcd"):
        ds = rank_diagnoses(fired=conflicts, faults=order, failure_rates={"d": 1e-4})
        assert [d.faults for d in ds] == [("b", "d"), ("a", "c")]
        assert [d.tied for d in ds] == [False, False]
        assert ds[0].posterior > 0.5 and sum(d.posterior for d in ds) == pytest.approx(1.0)
    ds = rank_diagnoses(fired={"R1": "ab", "R2": "ac", "R3": "ad"}, faults="abcd",
                        max_cardinality=3)
    assert [d.faults for d in ds] == [("a",), ("b", "c", "d")]
    # more explained conflicts rank higher at equal cardinality
    ds = rank_diagnoses(fired={"R1": "ab", "R2": "b", "R3": "cd", "R4": "c"}, faults="abcd")
    assert [d.faults for d in ds] == [("b", "c")]
    ds = rank_diagnoses(fired={"R1": "ab", "R2": "abc", "R3": "cd"}, faults="abcd")
    assert [d.faults for d in ds][:2] == [("a", "c"), ("b", "c")]
    assert [d.explained for d in ds] == [4, 4, 3, 3]


def test_priors_rank_single_faults_and_can_outweigh_nothing_but_evidence():
    # equal evidence: the rarer unit ranks lower; cardinality and evidence still come first
    ds = rank_diagnoses(fired={"R1": "ab"}, faults="ab", failure_rates={"a": 1e-7, "b": 1e-5})
    assert [d.faults for d in ds] == [("b",), ("a",)]
    assert ds[0].posterior > 0.98
    ds = rank_diagnoses(fired={"R1": "ab"}, faults="ab", monitors={"monitor:x:FROZEN": "a"},
                        failure_rates={"a": 1e-9, "b": 1e-3})
    assert [d.faults for d in ds] == [("a",)]           # the monitor names the unit


@pytest.mark.parametrize("rate", [0.0, -1e-5, float("nan"), float("inf"), 0.5, True, "1e-5"])
def test_bad_failure_rates_are_refused_naming_the_fault(rate):
    with pytest.raises(ConfigError, match=r"failure rate of fault 'a' must be a number in "
                                          r"\(0, 0.01\] \(1/h\)"):
        rank_diagnoses(fired={"R1": "ab"}, faults="ab", failure_rates={"a": rate})
    with pytest.raises(ConfigError, match=r"failure rate for unknown fault\(s\) \['z'\]"):
        rank_diagnoses(fired={"R1": "ab"}, faults="ab", failure_rates={"z": 1e-5})


def test_order_does_not_depend_on_the_conflict_order():
    rng = np.random.default_rng(3)
    faults = tuple("abcdefg")
    conflicts = [frozenset(rng.choice(faults, size=rng.integers(1, 4), replace=False))
                 for _ in range(5)]
    ref = minimal_diagnoses(conflicts, faults=faults, max_cardinality=3)
    for _ in range(10):
        perm = [conflicts[i] for i in rng.permutation(len(conflicts))]
        assert minimal_diagnoses(perm, faults=faults, max_cardinality=3) == ref


def _brute(conflicts, faults, exonerated, k):
    allowed = [f for f in faults if f not in set(exonerated)]
    hits = [set(s) for n in range(k + 1) for s in itertools.combinations(allowed, n)
            if all(set(s) & c for c in conflicts)]
    return {frozenset(h) for h in hits if not any(o < h for o in hits)}


def test_minimal_diagnoses_equal_brute_force_on_random_conflict_sets():
    rng = np.random.default_rng(11)
    for _ in range(600):
        nf = int(rng.integers(1, 8))
        faults = tuple(f"f{i}" for i in rng.permutation(nf))
        conflicts = [frozenset(rng.choice(faults, size=rng.integers(1, nf + 1), replace=False))
                     for _ in range(rng.integers(0, 7))]
        exon = [f for f in faults if rng.random() < 0.15]
        k = int(rng.integers(1, 4))
        got = minimal_diagnoses(conflicts, faults=faults, exonerated=exon, max_cardinality=k)
        assert {frozenset(d) for d in got} == _brute(conflicts, faults, exon, k)
        assert len(set(got)) == len(got)
        order = {f: i for i, f in enumerate(faults)}
        keys = [(len(d), sorted(order[f] for f in d)) for d in got]
        assert keys == sorted(keys)
        assert all(list(d) == sorted(d) for d in got)


@pytest.mark.parametrize("bound", [0, -1, 9, 2.0, True, "2", None])
def test_bound_is_validated(bound):
    with pytest.raises(ConfigError, match=r"max_cardinality must be an integer in 1\.\.8"):
        minimal_diagnoses([frozenset("a")], faults="a", max_cardinality=bound)
    with pytest.raises(ConfigError, match="max_cardinality"):
        rank_diagnoses(fired={"R": "a"}, faults="a", max_cardinality=bound)


def test_bad_inputs_are_refused(pipe):
    with pytest.raises(ConfigError, match=r"conflict \['a', 'z'\] names unknown fault\(s\) "
                                          r"\['z'\]"):
        minimal_diagnoses([frozenset("az")], faults="abc")
    with pytest.raises(ConfigError, match=r"exonerated fault\(s\) \['z'\] not among"):
        minimal_diagnoses([frozenset("a")], faults="abc", exonerated=["z"])
    with pytest.raises(ConfigError, match="faults are not distinct"):
        minimal_diagnoses([frozenset("a")], faults="aab")
    with pytest.raises(ConfigError, match="quiet residual 'ARR99' is not in the signature"):
        exonerated_by(["ARR99"], pipe.signature, pipe.sensitivity)
    with pytest.raises(ConfigError, match="monitor alarm on signal 'ux'"):
        monitor_evidence({"ux": "FROZEN"}, SIGNAL_FAULT)


def test_exonerated_by_uses_the_isolators_strong_classes(pipe):
    exon = exonerated_by(["ARR4", "ARR5", "ARR7"], pipe.signature, pipe.sensitivity)
    # ARR4: Ix*der(f1) (derivative) exonerates f1; ARR7: -f1 direct, der(f_phi);
    # ARR7's w0*integral(f3) and ARR5's gyroscopic terms do not
    assert exon["f1"] == ("ARR4", "ARR7")
    assert "f_phi" in exon
    assert "f3" not in exon or "ARR7" not in exon["f3"]
    iso = pipe.make_isolator()
    for (r, f), _cls in pipe.sensitivity.items():
        assert (f in exonerated_by([r], pipe.signature, pipe.sensitivity)) == iso.exonerates(r, f)


def test_diagnosis_json_is_plain():
    d = Diagnosis(faults=("a", "b"), support={"a": ("R1",), "b": ("R2", "monitor:x:FROZEN")},
                  rank=1, monitor_hits=1, explained=2)
    assert d.to_json() == {"faults": ["a", "b"],
                           "support": {"a": ["R1"], "b": ["R2", "monitor:x:FROZEN"]},
                           "cardinality": 2, "monitor_hits": 1, "explained": 2,
                           "posterior": 1.0, "tied": False, "rank": 1}
