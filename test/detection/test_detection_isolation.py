# SPDX-License-Identifier: Apache-2.0
"""Isolation against the paper's signature: candidates, ambiguity groups, exoneration rules."""

from __future__ import annotations

import pytest

from spacecraft_fdi.detection.detector import Detector
from spacecraft_fdi.detection.isolation import Isolator
from spacecraft_fdi.fdi import FdiConfig
from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs

IDS = tuple(f"ARR{i}" for i in range(1, 9))


@pytest.fixture(scope="module")
def pipe():
    return build_pipeline(FdiConfig.default(arrs=resolve_arrs("paper")))


@pytest.fixture(scope="module")
def iso(pipe):
    return pipe.make_isolator()


def _cands(iso, fired, settled=True):
    quiet = [r for r in IDS if r not in fired]
    return iso.candidates(fired=fired, quiet=quiet, settled=settled)


def test_sensitivity_classes_read_from_the_generated_residuals(pipe):
    s = pipe.sensitivity
    assert s[("ARR1", "f_w1")] == "direct"
    assert s[("ARR4", "f1")] == "derivative"
    assert s[("ARR4", "f2")] == "modulated"
    assert s[("ARR5", "f1")] == "modulated"
    assert (s[("ARR7", "f1")], s[("ARR7", "f3")], s[("ARR7", "f_phi")]) == (
        "direct", "integral", "derivative")
    assert (s[("ARR8", "f2")], s[("ARR8", "f_theta")]) == ("direct", "derivative")


@pytest.mark.parametrize(("fired", "expected"), [
    ({"ARR7"}, (("f_phi",),)),
    ({"ARR8"}, (("f_theta",),)),
    ({"ARR4", "ARR5", "ARR6", "ARR7"}, (("f1", "f3"),)),
    ({"ARR1"}, (("f_w1",),)),
    ({"ARR2"}, (("f_w2",),)),
    ({"ARR4", "ARR5", "ARR6", "ARR8"}, (("f2",),)),
])
def test_paper_patterns(iso, fired, expected):
    groups, support, _ = _cands(iso, fired)
    assert groups == expected
    for g in groups:
        for f in g:
            assert set(support[f]) == fired


def test_a_weakly_moved_residual_does_not_exonerate(iso):
    # gyro 1 fault that moves ARR5 only through (Ix - Iz)*g3*f1: ARR5 quiet. Still [f1, f3]
    # (ARR5 is 'modulated' for both): not "no candidate", not another fault.
    groups, _, exon = _cands(iso, {"ARR4", "ARR6", "ARR7"})
    assert groups == (("f1", "f3"),)
    # gyro 3 fault moving ARR7 only through w0*integral(f3): ARR7 quiet does not rule f3 out,
    # while quiet ARR7 (direct for f1) does rule out f1 -> [f3]
    groups, _, exon = _cands(iso, {"ARR4", "ARR5", "ARR6"})
    assert groups == (("f3",),)
    assert exon["f1"] == ("ARR7",) and exon["f2"] == ("ARR8",)


def test_before_the_pattern_settles_nothing_is_exonerated(iso):
    groups, _, exon = _cands(iso, {"ARR7"}, settled=False)
    assert groups == (("f1", "f3"), ("f_phi",))
    assert exon == {}


def test_unexplained_pattern_gives_no_candidate(iso):
    groups, support, _ = _cands(iso, {"ARR1", "ARR8"})
    assert groups == () and support == {}


def test_detector_refines_monotonically_without_flapping(pipe):
    det = Detector(IDS, [1.0] * 8, pipe.make_isolator(), on=1, off=3, latch=False, settle_s=1.0,
                   eval_rate_hz=10.0, episode_reset_s=0.0, max_cardinality=2,
                   late_confirm_s=0.0)
    i7, i4 = IDS.index("ARR7"), IDS.index("ARR4")

    def tick(t, hot):
        r = [2.0 if i in hot else 0.0 for i in range(8)]
        return det.step(t, r, stale=[False] * 8, invalid=[False] * 8).candidates

    seen = [tick(0.0, {i7}), tick(0.5, {i7}), tick(1.0, {i7, i4}), tick(1.5, {i4}),
            tick(2.5, {i4}), tick(3.0, set()), tick(3.1, set()), tick(3.2, set()), tick(3.3, set())]
    # ARR7 alone, unsettled: wide; ARR4 joins: f1/f3 (f_phi no longer explains it); ARR7 quiet
    # again but still part of the episode: stays [f1, f3]; once settled, the quiet ARR6 (which
    # an abrupt gyro-3 fault moves through Iz*der(f3)) rules f3 out; episode ends: nothing
    assert seen[0] == (("f1", "f3"), ("f_phi",))
    assert seen[2] == seen[3] == (("f1", "f3"),)
    assert seen[4] == (("f1",),)
    assert seen[-1] == ()


def test_isolator_groups_identical_columns():
    iso = Isolator({"A": ("x", "y"), "B": ("z",)}, ("x", "y", "z"),
                   {("A", "x"): "direct", ("A", "y"): "direct", ("B", "z"): "direct"})
    assert iso.candidates(fired={"A"}, quiet={"B"}, settled=True)[0] == (("x", "y"),)
