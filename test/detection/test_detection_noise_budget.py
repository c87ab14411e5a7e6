# SPDX-License-Identifier: Apache-2.0
"""The noise test's false-alarm budget (issue 26): the per-window probability derived from a
per-hour rate (``noise_pfa_for``, the sliding window tested at every sample), the rate the
monitor really gives on white Gaussian noise against its design, the packaged settings and the
flight campaign's nominal seed 1073, whose gyro 3 channel alarmed NOISE_LOW at the old 1e-7
per window."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from spacecraft_fdi.detection.monitors import (
    CODES,
    NOISE_BUDGET_ALARMS,
    NOISE_BUDGET_CHANNELS,
    NOISE_BUDGET_HOURS,
    NOISE_PFA,
    NOISE_RATE_PER_H,
    ChannelSettings,
    calibrate_channels,
    noise_bounds,
    noise_pfa_for,
    run_channel,
    settings_from_dict,
)
from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.resources import config_path

RATE = 10.0


def _onsets(codes: np.ndarray, verdict: str) -> int:
    hit = codes == CODES[verdict]
    return int(np.count_nonzero(hit[1:] & ~hit[:-1]) + bool(hit[0]))


def test_budget_is_declared_once_and_derived():
    # 0.01 expected false alarms in 1000 h over 8 channels and 2 sides
    assert NOISE_RATE_PER_H == pytest.approx(
        NOISE_BUDGET_ALARMS / (NOISE_BUDGET_HOURS * NOISE_BUDGET_CHANNELS * 2))
    assert NOISE_RATE_PER_H == pytest.approx(6.25e-7)
    assert NOISE_PFA == pytest.approx(NOISE_RATE_PER_H / (3600 * RATE))
    assert ChannelSettings("g1").noise_pfa == NOISE_PFA
    lo, hi = noise_bounds(300, NOISE_PFA)
    assert (round(lo, 2), round(hi, 2)) == (0.44, 1.97)
    # a channel at another rate gets the same hourly rate: its windows per hour scale
    x = np.random.default_rng(3).standard_normal(5000)
    (s,) = calibrate_channels({"g1": x}, rate_hz=1.0)
    assert s.noise_pfa == pytest.approx(NOISE_RATE_PER_H / 3600)
    (s,) = calibrate_channels({"g1": x}, rate_hz=1.0, noise_pfa=1e-5)
    assert s.noise_pfa == 1e-5


@pytest.mark.parametrize("rate_per_h, rate_hz", [(0.0, 10.0), (1e-6, 0.0), (math.nan, 10.0),
                                                 (1e-6, math.inf), (True, 10.0)])
def test_bad_budget_is_refused(rate_per_h, rate_hz):
    with pytest.raises(ConfigError, match="must be finite and positive"):
        noise_pfa_for(rate_per_h, rate_hz)


def test_sliding_window_rate_stays_within_its_design():
    # White Gaussian noise through the real monitor with a design rate high enough to count:
    # 200 false alarms per hour and side at 10 Hz -> pfa 5.6e-3 per window. The share of
    # samples whose window is beyond a bound is the per-window pfa (the Pearson fit); the
    # confirmed NOISE_LOW / NOISE_HIGH onsets per hour stay under the design rate (union
    # bound over the windows tested: measured 4-10 /h, excursions of S last tens of samples)
    # and are not vacuous.
    design = 200.0
    n_win = 300
    pfa = noise_pfa_for(design, RATE)
    s = ChannelSettings("g1", noise_sigma=1.0, noise_window=n_win, noise_pfa=pfa,
                        frozen_samples=50)
    x = np.random.default_rng(26).standard_normal(200_000)          # 5.6 h at 10 Hz
    hours = len(x) / RATE / 3600
    codes = run_channel(s, x)
    lo, hi = noise_bounds(n_win, pfa)
    d = x[2:] - 2 * x[1:-1] + x[:-2]
    q = np.minimum(d * d, 16 * 6.0)
    c = np.concatenate(([0.0], np.cumsum(q)))
    ratio = (c[n_win:] - c[:-n_win]) / (6.0 * n_win)
    for frac in ((ratio < lo).mean(), (ratio > hi).mean()):
        assert 0.5 * pfa < frac < 2.0 * pfa
    for verdict in ("NOISE_LOW", "NOISE_HIGH"):
        per_h = _onsets(codes, verdict) / hours
        assert 0.01 * design < per_h < design, (verdict, per_h)


def _packaged_monitors() -> dict[str, ChannelSettings]:
    doc = yaml.safe_load(config_path("thresholds.yaml").read_text(encoding="utf-8"))
    return {s.signal: s for s in settings_from_dict(doc["monitors"])}


def test_packaged_settings_carry_the_flight_budget():
    mons = _packaged_monitors()
    assert len(mons) == NOISE_BUDGET_CHANNELS
    for s in mons.values():
        assert s.noise_window == 300
        assert s.noise_pfa == pytest.approx(NOISE_PFA, rel=1e-9)


@pytest.mark.slow
def test_flight_seed_1073_gyro3_no_longer_reads_noise_low():
    # the flight campaign's nominal run seed 1073 (7210 s): at the old 1e-7 per window the
    # gyro 3 channel went NOISE_LOW at 5726.7 s (its window ratio fell to 0.502 < 0.529); at
    # the flight budget's bound (0.44) no channel alarms over the whole run
    from spacecraft_fdi.campaign.run import simulate_run
    from spacecraft_fdi.campaign.spec import load_campaign

    c = load_campaign("flight")
    (run,) = [r for r in c.runs if r.kind == "nominal" and r.seed == 1073]
    streams, _start = simulate_run(run, c.sim_config, c.configurations[0])
    mons = _packaged_monitors()
    channels = {"gyro": ("g1", "g2", "g3"), "uv_sensor": ("phi_u", "theta_u"),
                "wheels": ("varpi1", "varpi2", "varpi3")}
    for stream, names in channels.items():
        stamps, values = streams[stream]
        for i, name in enumerate(names):
            codes = run_channel(mons[name], values[:, i])
            assert set(codes[400:].tolist()) == {CODES["OK"]}, name
    stamps, values = streams["gyro"]
    old = ChannelSettings("g3", noise_sigma=mons["g3"].noise_sigma, noise_pfa=1e-7)
    codes = run_channel(old, values[:, 2])
    first = int(np.flatnonzero(codes == CODES["NOISE_LOW"])[0])
    assert stamps[first] / 1e9 == pytest.approx(5726.7, abs=0.05)
