# SPDX-License-Identifier: Apache-2.0
"""Selection that keeps detection (issue 22 item 4): per fault, a residual within a factor 2 of
the full set's best fault-to-noise ratio, or the fault named as given up with the reason."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from spacecraft_fdi.analysis import analyze
from spacecraft_fdi.analysis.result import Arr
from spacecraft_fdi.cli import main
from spacecraft_fdi.detection.thresholds import (
    ThresholdEntry,
    Thresholds,
    load_thresholds,
)
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.model import load_model
from spacecraft_fdi.residuals.compile import FilterSpec, svf_matrices
from spacecraft_fdi.selection import load_selection, select_arrs
from spacecraft_fdi.selection.detection import (
    DETECTION_FACTOR,
    derivative_step_peak,
    detection_report,
    detection_rows,
    fault_to_noise,
)
from spacecraft_fdi.selection.sensitivity import StrongSensitivity, strong_sensitivity

ROOT = Path(__file__).resolve().parents[2]
SKEWED_MODEL = ROOT / "config" / "models" / "skewed_gyros.yaml"
SKEWED_SELECTION = ROOT / "config" / "selections" / "skewed_gyros.yaml"
SKEWED_STRONG = ROOT / "test" / "data" / "skewed_gyros_strong.json"
SKEWED_FULL_THRESHOLDS = ROOT / "test" / "data" / "skewed_gyros_full_thresholds.yaml"


def _keeps_detection(sel) -> None:
    """Every fault: a selected residual within a factor 2 of the full set's best, or given up
    with a reason."""
    det = sel.detection
    assert det and det["factor"] == DETECTION_FACTOR
    for f in sel.faults:
        row = det["faults"][f]
        if "given_up" in row:
            assert row["given_up"] and f in det["given_up"]
            continue
        assert row["selected"]["arr"] in sel.selected, (f, row)
        assert row["selected"]["fn"] >= row["full"]["fn"] / DETECTION_FACTOR - 1e-9, (f, row)
        assert row["kept"], (f, row)


@pytest.fixture(scope="module")
def probe():
    m = load_model()
    return m, analyze(m, mode="paper")


def test_derivative_step_peak_matches_the_discretised_filter() -> None:
    spec = FilterSpec()
    ad, bd = svf_matrices(spec.order, spec.cutoff_hz, 0.01)
    x = np.zeros(spec.order)
    peak = 0.0
    for _ in range(6000):  # 60 s of a unit step
        x = ad @ x + bd
        peak = max(peak, x[1])
    assert peak == pytest.approx(derivative_step_peak(spec), rel=1e-3)
    wc = 2 * math.pi * spec.cutoff_hz
    assert derivative_step_peak(spec) == pytest.approx(2 * wc * math.exp(-2))  # order 3


def test_probe_paper_strong_keeps_a_fast_residual_for_every_fault(probe) -> None:
    m, res = probe
    sel = select_arrs(res.arrs, res.faults, criterion="strong", model=m)
    _keeps_detection(sel)
    assert sel.detection["given_up"] == {}
    best = {f: row["full"]["arr"] for f, row in sel.detection["faults"].items()}
    assert best == {"f1": "ARR4", "f2": "ARR5", "f3": "ARR6", "f_phi": "ARR7",
                    "f_theta": "ARR8", "f_w1": "ARR1", "f_w2": "ARR2", "f_w3": "ARR3"}
    assert sel.count == 8  # unchanged: the packaged selection stays all eight


def test_the_directional_optimum_loses_gyro_3s_fast_residual(probe) -> None:
    """docs/selection.md case 4: without ARR6, gyro 3's saturation is found 21 s late."""
    m, res = probe
    sens = strong_sensitivity(m, res.arrs, res.faults)
    fn = fault_to_noise(sens, res.arrs, load_thresholds())
    _, _, given_up = detection_rows(fn)
    directional = select_arrs(res.arrs, res.faults).selected
    keep = np.array([a in directional for a in fn.ids])
    rep = detection_report(fn, keep, given_up)
    lost = sorted(f for f, row in rep["faults"].items() if not row["kept"])
    assert lost == ["f2", "f3"]  # ARR5 and ARR6: only modulated/integral terms remain
    assert rep["faults"]["f3"]["selected"] is None


def _synthetic():
    """f1 enters A (F/N 1) and B (F/N 100), both directly; the robust pairs need A or B (and
    C), so without the detection rows the lower id A wins."""
    faults = ("f1", "f2")
    arrs = [Arr("A", ("E1",), ("f1",), ()), Arr("B", ("E2",), ("f1",), ()),
            Arr("C", ("E3",), ("f2",), ())]
    s = np.array([[1, 0], [1, 0], [0, 1]], dtype=np.uint8)
    g = np.array([[1, 0], [1, 0], [0, 1]], dtype=np.uint8)
    sens = StrongSensitivity(
        ids=("A", "B", "C"), faults=faults, s=s, g=g,
        classes={("A", "f1"): "direct", ("B", "f1"): "direct",
                 ("C", "f2"): "direct"},
        unusable={}, coefficients={("A", "f1"): 1.0, ("B", "f1"): -100.0, ("C", "f2"): 2.0})
    th = Thresholds(entries=(ThresholdEntry("A", ("E1",), 1.0, nominal_sigma=1.0),
                             ThresholdEntry("B", ("E2",), 1.0, nominal_sigma=1.0),
                             ThresholdEntry("C", ("E3",), 1.0, nominal_sigma=1.0)),
                    eval_rate_hz=10.0, cutoff_hz=0.1, leak_time_s=1000.0)
    return arrs, faults, sens, th


def test_detection_rows_change_the_optimum_to_the_fast_residual(probe) -> None:
    m, _ = probe
    arrs, faults, sens, th = _synthetic()
    plain = select_arrs(arrs, faults, criterion="strong", model=m, sensitivity=sens,
                        thresholds=th, keep_detection=False)
    assert plain.selected == ("A", "C") and plain.detection == {}
    kept = select_arrs(arrs, faults, criterion="strong", model=m, sensitivity=sens,
                       thresholds=th)
    assert kept.selected == ("B", "C") and kept.optimal
    _keeps_detection(kept)
    assert kept.detection["faults"]["f1"]["full"] == {"arr": "B", "fn": 100.0}


def test_a_fault_without_a_rated_residual_is_given_up_with_the_reason(probe) -> None:
    m, _ = probe
    arrs, faults, sens, th = _synthetic()
    no_c = Thresholds(entries=th.entries[:2], eval_rate_hz=10.0, cutoff_hz=0.1,
                      leak_time_s=1000.0)
    sel = select_arrs(arrs, faults, criterion="strong", model=m, sensitivity=sens,
                      thresholds=no_c)
    assert set(sel.detection["given_up"]) == {"f2"}
    assert "C are not rated (no nominal sigma" in sel.detection["given_up"]["f2"]
    _keeps_detection(sel)


def test_selection_file_and_cli_report_the_check(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sel.yaml"
    assert main(["select", "--mode", "paper", "--criterion", "strong", "--out", str(out),
                 "--json", str(tmp_path / "s.json")]) == 0
    printed = capsys.readouterr().out
    assert "fast detection" in printed and "f3         full ARR6" in printed
    doc = json.loads((tmp_path / "s.json").read_text(encoding="utf-8"))
    assert doc["detection"]["faults"]["f3"]["selected"]["arr"] == "ARR6"
    sel = load_selection(out)
    assert sel.detection is not None
    assert sel.detection["faults"]["f_w1"]["full"][0] == "ARR1"
    assert main(["select", "--mode", "paper", "--criterion", "strong", "--no-write",
                 "--no-keep-detection"]) == 0
    assert "fast detection: not checked" in capsys.readouterr().out


def test_missing_thresholds_file_is_a_clear_error(tmp_path: Path) -> None:
    m = load_model()
    res = analyze(m, mode="paper")
    with pytest.raises(ConfigError, match=r"nope\.yaml"):
        select_arrs(res.arrs, res.faults, criterion="strong", model=m,
                    thresholds=tmp_path / "nope.yaml")


def test_cli_missing_thresholds_file_is_one_line(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["select", "--mode", "paper", "--criterion", "strong", "--no-write",
                 "--thresholds", str(tmp_path / "nope.yaml")]) == 2  # before any residual
    err = capsys.readouterr().err.strip()
    assert "nope.yaml" in err and len(err.splitlines()) == 1 and "Traceback" not in err


@pytest.fixture(scope="module")
def skewed():
    m = load_model(SKEWED_MODEL)
    res = analyze(m, mode="structural", causality="mixed")
    sens = StrongSensitivity.from_dict(json.loads(SKEWED_STRONG.read_text(encoding="utf-8")))
    assert sens.coefficients, "stored signature without response coefficients"
    return m, res, sens


def test_skewed_gyros_packaged_selection_keeps_detection_against_every_mso(skewed) -> None:
    """The packaged settings (`select MODEL --mode structural --criterion strong`), re-run on the
    stored signature with the nominal sigmas of all 137 usable MSOs: for every fault the
    packaged nine keep a residual within a factor 2 of the best of the 137."""
    m, res, sens = skewed
    sel = select_arrs(res.arrs, res.faults, criterion="strong", model=m, sensitivity=sens,
                      thresholds=SKEWED_FULL_THRESHOLDS, time_limit_s=120.0, tie_break_s=60.0)
    _keeps_detection(sel)
    assert sel.detection["given_up"] == {}
    assert sel.selected == load_selection(SKEWED_SELECTION).selected  # unchanged
    det = sel.detection["faults"]
    # the best of the full set is often outside the nine (f_g1: MSO41), yet within 2x
    assert det["f_g1"]["full"]["arr"] == "MSO41" and det["f_g1"]["selected"]["arr"] == "MSO5"
    assert max(len(row["unrated"]) for row in det.values()) <= 2  # 6 pairs: no constant c


def test_skewed_gyros_with_the_packaged_thresholds_rates_only_the_nine(skewed) -> None:
    """The model's own thresholds file holds the nine selected MSOs only: the check is made
    among them and each fault lists the strong residuals it could not rate."""
    m, res, sens = skewed
    sel = select_arrs(res.arrs, res.faults, criterion="strong", model=m, sensitivity=sens,
                      time_limit_s=120.0, tie_break_s=60.0)
    _keeps_detection(sel)
    assert sel.selected == load_selection(SKEWED_SELECTION).selected
    assert sel.detection["thresholds_file"].endswith("thresholds/skewed_gyros.yaml")
    assert all(len(row["unrated"]) >= 16 for row in sel.detection["faults"].values())


@pytest.mark.slow
def test_stored_coefficients_match_fresh_residuals(skewed) -> None:
    """The stored response coefficients of a sample (the best residuals and the packaged
    nine's best) are what the residual generator gives now."""
    m, res, sens = skewed
    ids = {"MSO5", "MSO41", "MSO132", "MSO17"}
    fresh = strong_sensitivity(m, [a for a in res.arrs if a.id in ids], res.faults)
    assert fresh.coefficients == pytest.approx(
        {k: v for k, v in sens.coefficients.items() if k[0] in ids})
    assert fresh.coefficients
