# SPDX-License-Identifier: Apache-2.0
"""Thresholds: calibration method, file round trip, bad files, the calibrate command."""

from __future__ import annotations

import numpy as np
import pytest

from spacecraft_fdi.cli import main
from spacecraft_fdi.detection.thresholds import (
    calibrate_thresholds,
    load_thresholds,
    write_thresholds,
)
from spacecraft_fdi.errors import ConfigError


def test_method_and_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    a = rng.normal(size=10000)
    b = np.concatenate([np.zeros(9999), [5.0]])  # MAD 0: the max rules
    thr = calibrate_thresholds(["A", "B"], [["C1", "C2"], ["C3"]], [a, b], eval_rate_hz=10.0,
                               cutoff_hz=0.1, leak_time_s=1000.0, margin=1.5, k_sigma=6.0)
    ea, eb = thr.entries
    assert ea.threshold == pytest.approx(max(1.5 * np.max(np.abs(a)), 6.0 * ea.nominal_sigma),
                                         rel=1e-5)
    assert eb.threshold == pytest.approx(7.5)
    path = write_thresholds(tmp_path / "t.yaml", thr)
    back = load_thresholds(path)
    assert back.lookup(["C2", "C1"]) == ea.threshold
    assert (back.eval_rate_hz, back.cutoff_hz, back.leak_time_s) == (10.0, 0.1, 1000.0)
    with pytest.raises(ConfigError, match=r"no threshold for residual X \{C9\}"):
        back.lookup(["C9"], "X")


def test_packaged_thresholds_cover_paper_and_complete():
    from spacecraft_fdi.fdi.pipeline import resolve_arrs

    thr = load_thresholds()
    for mode in ("paper", "complete"):
        for a in resolve_arrs(mode):
            assert thr.lookup(a.equations, a.id) > 0


@pytest.mark.parametrize(("text", "match"), [
    ("[]", "must be a mapping"),
    ("eval_rate_hz: 10\nfilter: {cutoff_hz: 0.1, leak_time_s: 1000}\n", "missing key 'residuals'"),
    ("eval_rate_hz: -1\nfilter: {cutoff_hz: 0.1, leak_time_s: 1}\nresiduals: []\n",
     "'eval_rate_hz' must be a positive number"),
    ("eval_rate_hz: 10\nfilter: {cutoff_hz: 0.1, leak_time_s: 1}\nresiduals:\n"
     "  - {id: A, equations: [C1], threshold: 0}\n", r"residuals\[0\] \(A\): 'threshold'"),
    ("eval_rate_hz: 10\nfilter: {cutoff_hz: 0.1, leak_time_s: 1}\nresiduals:\n"
     "  - {id: A, threshold: 1}\n", r"residuals\[0\] \(A\): 'equations'"),
])
def test_bad_files_are_refused(tmp_path, text, match):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_thresholds(p)


def test_bad_margin_is_refused():
    with pytest.raises(ConfigError, match="margin must be >= 1"):
        calibrate_thresholds(["A"], [["C1"]], [np.ones(3)], eval_rate_hz=10, cutoff_hz=0.1,
                             leak_time_s=1.0, margin=0.5)
    with pytest.raises(ConfigError, match="no valid nominal sample"):
        calibrate_thresholds(["A"], [["C1"]], [np.full(3, np.nan)], eval_rate_hz=10,
                             cutoff_hz=0.1, leak_time_s=1.0)


def test_calibrate_command_on_a_short_simulation(tmp_path, capsys):
    out = tmp_path / "thr.yaml"
    assert main(["calibrate", "--arrs", "paper", "--simulate", "nominal", "--seeds", "7",
                 "--duration", "120", "--out", str(out)]) == 0
    thr = load_thresholds(out)
    assert [e.id for e in thr.entries] == [f"ARR{i}" for i in range(1, 9)]
    assert all(e.ticks > 0 for e in thr.entries)
    assert "wrote" in capsys.readouterr().out
    assert main(["calibrate", "--out", str(out)]) == 2


def test_batch_thresholds_are_the_per_tick_rule_bit_for_bit():
    """The batch engine widens every tick's thresholds at once (``widened_rows``); the stream
    engine one tick at a time (``widened``): the same floats, NaN bounds, infinities, 1e308
    (whose doubling overflows) and -0.0 included."""
    from spacecraft_fdi.detection.detector import widened, widened_rows

    rng = np.random.default_rng(24)
    specials = np.array([np.nan, np.inf, -np.inf, 1e308, -1e308, -0.0, 0.0, 5e-324])
    thresholds = [*rng.uniform(0.0, 3.0, 9).tolist(), np.inf]
    bounds = rng.lognormal(-3.0, 2.0, (400, 10))
    pick = rng.random(bounds.shape) < 0.2
    bounds[pick] = rng.choice(specials, pick.sum())
    rows = widened_rows(thresholds, bounds)
    assert len(rows) == 400
    for row, b in zip(rows, bounds.tolist()):
        expected = widened(thresholds, b)
        assert [x.hex() for x in row] == [x.hex() for x in expected]


@pytest.mark.parametrize("bounds", [np.zeros((3, 1)), np.zeros(2), np.zeros((3, 2), np.float32)])
def test_batch_thresholds_refuse_bounds_of_another_shape_or_type(bounds):
    from spacecraft_fdi.detection.detector import widened_rows

    with pytest.raises(ValueError, match=r"widened_rows: bounds must be float64 \(ticks, 2\)"):
        widened_rows([1.0, 2.0], bounds)
