# SPDX-License-Identifier: Apache-2.0
"""Signal-level channel monitors: frozen, noise level, rail / flat top, range; streaming ==
vectorised; calibration and the file form; bad settings refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from spacecraft_fdi.detection.monitors import (
    ALARMS,
    CODES,
    VERDICTS,
    ChannelMonitor,
    ChannelSettings,
    MonitorBank,
    calibrate_channels,
    native_available,
    noise_bounds,
    nominal_sigma,
    run_channel,
    settings_from_dict,
    settings_to_dict,
)
from spacecraft_fdi.errors import ConfigError, UnknownEngine

RATE = 10.0
# config/sim.yaml: gyro ARW 1e-7 rad/sqrt(s) at 10 Hz, UV 1.75e-4 rad, tachometer 2e-3 rad/s
CHANNELS = {"g1": (-1.1e-3, 1e-7 * math.sqrt(RATE)), "phi_u": (1e-3, 1.75e-4),
            "varpi1": (30.0, 2e-3)}


def _nominal(signal: str, n: int, seed: int, *, motion: bool = True) -> np.ndarray:
    mean, sigma = CHANNELS[signal]
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    x = mean + sigma * rng.standard_normal(n)
    if motion:   # slow motion: a sinusoid of 20 noise sigmas, period 600 s, and a ramp
        x += 20 * sigma * np.sin(2 * np.pi * t / 600.0) + 1e-3 * sigma * t
    return x


@pytest.fixture(scope="module")
def settings() -> dict[str, ChannelSettings]:
    data = {s: [_nominal(s, 20000, 100 + i), _nominal(s, 20000, 200 + i)]
            for i, s in enumerate(CHANNELS)}
    return {s.signal: s for s in calibrate_channels(data, rate_hz=RATE)}


def _verdicts(settings: ChannelSettings, x: np.ndarray) -> list[str]:
    return [VERDICTS[c] for c in run_channel(settings, x)]


def _first(verdicts: list[str], want: str) -> int | None:
    return next((i for i, v in enumerate(verdicts) if v == want), None)


def _no_alarm_before(verdicts: list[str], k: int) -> bool:
    return not any(v in ALARMS for v in verdicts[:k])


def test_calibration_recovers_the_white_noise_sigma_under_slow_motion(settings):
    for sig, (_mean, sigma) in CHANNELS.items():
        s = settings[sig]
        assert s.noise_sigma == pytest.approx(sigma, rel=0.03)
        assert (s.frozen_samples, s.noise_window, s.repeat) == (50, 300, 3)


@pytest.mark.parametrize("signal", list(CHANNELS))
def test_channel_frozen_at_its_last_value_is_detected_within_10_s(settings, signal):
    s = settings[signal]
    x = _nominal(signal, 6000, 7)
    k0 = 4000
    x[k0:] = x[k0 - 1]
    v = _verdicts(s, x)
    assert _no_alarm_before(v, k0)
    k = _first(v, "FROZEN")
    assert k is not None and k0 <= k <= k0 + 10 * RATE
    assert (k - k0) / RATE == pytest.approx(5.0, abs=0.05)
    assert set(v[k:]) == {"FROZEN"}


@pytest.mark.parametrize("signal", list(CHANNELS))
def test_noise_increase_x5_is_detected_within_60_s(settings, signal):
    s = settings[signal]
    x = _nominal(signal, 8000, 8)
    k0 = 5000
    extra = np.random.default_rng(9).standard_normal(3000)
    x[k0:] += math.sqrt(25.0 - 1.0) * CHANNELS[signal][1] * extra     # sigma x5 in all
    v = _verdicts(s, x)
    assert _no_alarm_before(v, k0)
    k = _first(v, "NOISE_HIGH")
    assert k is not None and k0 < k <= k0 + 60 * RATE
    assert (k - k0) / RATE < 10.0          # about 3 s with the default 30 s window


@pytest.mark.parametrize("signal", list(CHANNELS))
def test_noise_decrease_x0_1_is_noise_low(settings, signal):
    s = settings[signal]
    mean, sigma = CHANNELS[signal]
    x = _nominal(signal, 8000, 10)
    k0 = 5000
    quiet = np.random.default_rng(11).standard_normal(3000)
    x[k0:] = mean + 0.1 * sigma * quiet
    v = _verdicts(s, x)
    assert _no_alarm_before(v, k0)
    k = _first(v, "NOISE_LOW")
    assert k is not None and k0 < k <= k0 + 60 * RATE
    assert set(v[k:]) == {"NOISE_LOW"}


def test_rail_value_at_the_limit_and_flat_top():
    sigma = 3e-7
    s = ChannelSettings("g1", noise_sigma=sigma, rail=0.02)
    rng = np.random.default_rng(3)
    x = 1e-4 + sigma * rng.standard_normal(3000)
    at = x.copy()
    at[2000:] = 0.02                            # pinned at the configured rail
    v = _verdicts(s, at)
    assert _no_alarm_before(v, 2000)
    assert _first(v, "RAIL") == 2000 + s.repeat - 1
    assert set(v[2000 + s.repeat - 1:]) == {"RAIL"}
    below = x.copy()
    below[2000:] = -0.0190                      # clipping near (not at) the limit: flat top
    v = _verdicts(s, below)
    assert _first(v, "RAIL") == 2000 + s.flat_samples + s.repeat - 2
    assert set(v[_first(v, "RAIL"):]) == {"RAIL"}
    noisy = x.copy()
    noisy[2000:] += 0.019                       # near the rail but moving: not a flat top
    v = _verdicts(s, noisy)
    assert "RAIL" not in v
    low = x.copy()
    low[2000:] = 0.005                          # flat, but far from the rail: frozen
    v = _verdicts(s, low)
    assert "RAIL" not in v and "FROZEN" in v


def test_out_of_range_beats_rail_and_clears_again():
    s = ChannelSettings("phi_u", rail=0.5, range=(-0.3, 0.3), repeat=2, frozen_samples=5)
    x = np.concatenate([np.linspace(0.0, 0.1, 20), [0.6, 0.6, 0.6], np.linspace(0.1, 0.2, 20)])
    v = _verdicts(s, x)
    assert v[20] != "OUT_OF_RANGE" and v[21] == v[22] == "OUT_OF_RANGE"
    assert v[23] == "OUT_OF_RANGE" and v[24] == "OK"     # repetition both ways


@pytest.mark.parametrize("signal", list(CHANNELS))
def test_nominal_long_run_gives_no_verdict(settings, signal):
    # 2e5 samples (5.6 h at 10 Hz) of white noise + slow motion, quantised too for the gyro
    s = settings[signal]
    x = _nominal(signal, 200_000, 12)
    if signal == "g1":
        lsb = 1e-8                              # 24-bit IRU read-out (config/sim.yaml)
        x = np.round(x / lsb) * lsb
        s = ChannelSettings(**{**{f: getattr(s, f) for f in (
            "noise_sigma", "frozen_samples", "noise_window", "noise_pfa", "repeat")},
            "lsb": lsb}, signal="g1")
    codes = run_channel(s, x)
    warm = s.noise_window + s.repeat     # window full at sample N + 2, confirmed repeat - 1 later
    assert set(codes[:warm].tolist()) == {CODES["WARMUP"]}
    assert set(codes[warm:].tolist()) == {CODES["OK"]}


def test_tachometer_torque_steps_do_not_read_as_noise(settings):
    # closed-loop command steps (wheel acceleration steps of 10 rad/s^2 every 10 s) give
    # isolated second-difference spikes of 200 statistic sigmas: clipped, each moves the
    # window sum by 16/N of its mean
    s = settings["varpi1"]
    x = _nominal("varpi1", 20000, 13, motion=False)
    acc = np.where((np.arange(20000) // 100) % 2 == 0, 5.0, -5.0)      # rad/s^2
    x += np.cumsum(acc) / RATE
    v = run_channel(s, x)
    assert not any(VERDICTS[c] in ALARMS for c in v.tolist())


def test_noise_bounds_hold_their_false_alarm_probability():
    # Monte Carlo of independent windows: the Pearson three-moment bounds
    rng = np.random.default_rng(4)
    n, pfa, windows = 100, 1e-2, 40000
    lo, hi = noise_bounds(n, pfa)
    x = rng.standard_normal((windows, n + 2))
    d = x[:, 2:] - 2 * x[:, 1:-1] + x[:, :-2]
    stat = np.minimum(d * d, 16 * 6.0).sum(axis=1) / (6.0 * n)
    assert 0.7 * pfa < (stat > hi).mean() < 1.3 * pfa
    assert 0.7 * pfa < (stat < lo).mean() < 1.3 * pfa


ENGINES = ["python", pytest.param("native", marks=pytest.mark.skipif(
    not native_available(), reason="the C extension _monitorc is not built"))]


def _stream(settings: ChannelSettings, x: np.ndarray, engine: str = "auto") -> np.ndarray:
    m = ChannelMonitor(settings, engine=engine)
    assert engine == "auto" or m.engine == engine
    return np.array([CODES[m.update(float(v))] for v in x], dtype=np.int8)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("case", range(6))
def test_vectorised_equals_streaming_sample_by_sample(case, engine):
    rng = np.random.default_rng(50 + case)
    n = 6000
    sigma = 10.0 ** rng.uniform(-7, -2)
    x = sigma * (rng.uniform(-3, 3) + rng.standard_normal(n))
    lsb = [0.0, sigma / 4][case % 2]
    # episodes: frozen, x5 noise, x0.1 noise, spike, pinned at rail, out of range, NaN / inf
    x[800:900] = x[799]
    x[1500:2100] += 5 * sigma * rng.standard_normal(600)
    x[2600:3500] = x[2600] + 0.1 * sigma * rng.standard_normal(900)
    x[3700] += 1e6 * sigma                       # a huge outlier (round-off test, unclipped)
    x[4000:4050] = 50 * sigma
    x[4300:4310] = 1e3 * sigma
    x[rng.integers(0, n, 30)] = np.nan
    x[rng.integers(0, n, 5)] = np.inf
    if lsb:
        x = np.round(x / lsb) * lsb
    s = ChannelSettings("c", lsb=lsb, noise_sigma=sigma, frozen_samples=int(rng.integers(2, 60)),
                        noise_window=int(rng.integers(10, 400)), repeat=int(rng.integers(1, 5)),
                        rail=50 * sigma if case % 3 else None,
                        range=(-200 * sigma, 2e6 * sigma) if case != 4 else None,
                        flat_samples=int(rng.integers(2, 8)),
                        noise_clip=1000.0 if case >= 4 else 4.0)
    vec = run_channel(s, x)
    assert np.array_equal(vec, _stream(s, x, engine))
    seen = {VERDICTS[c] for c in vec.tolist()}
    assert {"OK", "WARMUP", "FROZEN", "NOISE_HIGH", "NOISE_LOW"} <= seen


@pytest.mark.parametrize("engine", ENGINES)
def test_streaming_is_robust_to_non_finite_samples_and_reset(engine):
    s = ChannelSettings("g1", noise_sigma=1.0, frozen_samples=10, noise_window=20)
    m = ChannelMonitor(s, engine=engine)
    rng = np.random.default_rng(1)
    for v in rng.standard_normal(100):
        m.update(v)
    assert m.verdict == "OK"
    assert m.update(float("nan")) == "OK" and m.update(float("inf")) == "OK"
    assert m.nonfinite == 2
    assert math.isfinite(m.noise_ratio)
    m.reset()
    assert m.verdict == "WARMUP" and math.isnan(m.noise_ratio)
    assert m.update(0.5) == "WARMUP"
    assert m.nonfinite == 2         # a count of the monitor's life, not reset


@pytest.mark.skipif(not native_available(), reason="the C extension _monitorc is not built")
def test_native_and_python_monitors_agree_on_every_statistic():
    # the noise ratio (the running sum, re-synchronised by fsum) and the counters too, on
    # a stream with extreme values (1e300, denormals) and non-finite samples
    rng = np.random.default_rng(9)
    x = rng.standard_normal(3000)
    x[100:160] = x[99]
    x[500] = 1e300
    x[900:905] = 5e-320
    x[rng.integers(0, 3000, 20)] = np.nan
    s = ChannelSettings("c", noise_sigma=1.0, frozen_samples=30, noise_window=50, rail=4.0,
                        range=(-1e301, 1e301), noise_clip=1000.0)
    a, b = ChannelMonitor(s, engine="native"), ChannelMonitor(s, engine="python")
    for i, v in enumerate(x.tolist()):
        assert a.update(v) == b.update(v), i
        assert a.code == b.code
        assert a.noise_ratio == b.noise_ratio or (math.isnan(a.noise_ratio)
                                                  and math.isnan(b.noise_ratio))
        if i == 2000:
            a.reset()
            b.reset()
    assert a.nonfinite == b.nonfinite > 0


def test_monitor_engine_errors():
    s = ChannelSettings("g1")
    with pytest.raises(UnknownEngine, match=r"monitors: unknown engine 'c' \(choose auto, "
                                            r"native, python\)"):
        ChannelMonitor(s, engine="c")
    with pytest.raises(UnknownEngine, match="unknown engine 'fast'"):
        MonitorBank([s], engine="fast")
    assert ChannelMonitor(s, engine="python").engine == "python"
    assert ChannelMonitor(s).engine == ("native" if native_available() else "python")
    for engine in ("python", "native") if native_available() else ("python",):
        m = ChannelMonitor(s, engine=engine)
        with pytest.raises(ValueError, match="could not convert string to float: 'x'"):
            m.update("x")  # type: ignore[arg-type]
        assert m.verdict == "WARMUP"            # a refused sample changes nothing
        m.update("1.5")  # type: ignore[arg-type]   # float(value), on both engines


def test_settings_beyond_the_native_rings_run_in_python():
    # files cannot give such a window (MAX_WINDOW_SAMPLES): set past the check, the engine
    # choice still guards the native rings
    s = ChannelSettings("g1")
    object.__setattr__(s, "frozen_samples", 2**41)
    assert ChannelMonitor(s).engine == "python"
    if native_available():
        with pytest.raises(ConfigError, match="channel 'g1': the native monitor cannot take"):
            ChannelMonitor(s, engine="native")


@pytest.mark.skipif(not native_available(), reason="the C extension _monitorc is not built")
def test_native_monitor_refuses_bad_construction():
    from spacecraft_fdi.native import _monitorc  # type: ignore[attr-defined]

    good = (VERDICTS, 50, 5, 0.0, 1.0, 0.9, False, 0.0, 0.0, 300, 1.0, 2.0, 16.0, 3, 1e-12)
    assert _monitorc.Monitor(*good).code == CODES["WARMUP"]
    with pytest.raises(ValueError, match="expected 7 verdicts, got 2"):
        _monitorc.Monitor(("OK", "WARMUP"), *good[1:])
    for pos, bad in ((1, 1), (2, 1), (9, 5), (13, 0)):
        args = list(good)
        args[pos] = bad
        with pytest.raises(ValueError, match="window sizes out of range"):
            _monitorc.Monitor(*args)
    with pytest.raises(TypeError, match="positional arguments only"):
        _monitorc.Monitor(*good, extra=1)
    m = _monitorc.Monitor(*good)
    big = list(good)
    big[9] = 100000             # refused before any of it is written into m
    with pytest.raises(TypeError, match="already initialised"):
        m.__init__(*big)
    ref = _monitorc.Monitor(*good)
    assert [m.update(float(i % 7)) for i in range(400)] == \
        [ref.update(float(i % 7)) for i in range(400)]
    half = _monitorc.Monitor.__new__(_monitorc.Monitor)
    big = list(good)
    big[1] = 1 << 40            # the rings cannot be allocated
    with pytest.raises(MemoryError):
        half.__init__(*big)
    with pytest.raises(TypeError, match="not initialised"):   # nothing half-built is used
        half.update(1.0)
    with pytest.raises(TypeError, match="not initialised"):
        _monitorc.Monitor.__new__(_monitorc.Monitor).update(1.0)


def test_monitor_bank():
    bank = MonitorBank([ChannelSettings("g1", frozen_samples=5, repeat=1),
                        ChannelSettings("phi_u", frozen_samples=5, repeat=1)])
    assert bank.signals == ("g1", "phi_u")
    for i in range(10):
        bank.update("g1", 1.0)
        bank.update("phi_u", float(i))
    assert dict(bank.verdicts) == {"g1": "FROZEN", "phi_u": "OK"}
    assert dict(bank.alarms) == {"g1": "FROZEN"}
    assert bank.evidence() == ("monitor:g1:FROZEN",)
    bank.update("phi_u", float("nan"))
    assert bank.nonfinite["phi_u"] == 1
    bank.reset("g1")
    assert bank.verdicts["g1"] == "WARMUP" and bank.evidence() == ()
    with pytest.raises(ConfigError, match="no channel settings for signal 'g9'"):
        bank.update("g9", 0.0)
    with pytest.raises(ConfigError, match="channel 'g1' is configured twice"):
        MonitorBank([ChannelSettings("g1"), ChannelSettings("g1")])
    with pytest.raises(ConfigError, match="expected ChannelSettings"):
        MonitorBank(["g1"])  # type: ignore[list-item]


@pytest.mark.parametrize(("field", "value", "match"), [
    ("lsb", -1e-8, "channel 'g1': lsb must be a finite number >= 0"),
    ("lsb", float("nan"), "channel 'g1': lsb must be"),
    ("noise_sigma", 0.0, "channel 'g1': noise_sigma must be a finite number > 0"),
    ("frozen_samples", 1, "channel 'g1': frozen_samples must be an integer >= 2"),
    ("frozen_samples", 5.0, "channel 'g1': frozen_samples must be an integer"),
    ("noise_window", 9, "channel 'g1': noise_window must be an integer >= 10"),
    ("noise_pfa", 0.0, "channel 'g1': noise_pfa must be a probability"),
    ("noise_pfa", 0.5, "channel 'g1': noise_pfa must be a probability"),
    ("rail", -0.02, "channel 'g1': rail must be a finite number > 0"),
    ("range", (1.0, -1.0), r"channel 'g1': range must be a pair \[lo, hi\]"),
    ("range", (0.0, float("inf")), "channel 'g1': range must be a pair"),
    ("range", (0.0,), "channel 'g1': range must be a pair"),
    ("repeat", 0, "channel 'g1': repeat must be an integer >= 1"),
    ("repeat", True, "channel 'g1': repeat must be an integer"),
    ("flat_samples", 1, "channel 'g1': flat_samples must be an integer >= 2"),
    ("flat_fraction", 1.5, r"channel 'g1': flat_fraction must be in \(0, 1\]"),
    ("noise_clip", 1.0, r"channel 'g1': noise_clip must be a number in \(1, 1000\]"),
    ("noise_clip", math.inf, "channel 'g1': noise_clip must be a number in"),
])
def test_bad_settings_are_refused(field, value, match):
    with pytest.raises(ConfigError, match=match):
        ChannelSettings("g1", **{field: value})


def test_bad_signal_name_is_refused():
    with pytest.raises(ConfigError, match="signal must be a non-empty name"):
        ChannelSettings("")


def test_run_channel_refuses_a_2d_array():
    with pytest.raises(ConfigError, match="values of channel 'g1' must be 1-D"):
        run_channel(ChannelSettings("g1"), np.zeros((3, 2)))


def test_calibration_errors():
    x = _nominal("g1", 3000, 1)
    with pytest.raises(ConfigError, match=r"lsb names \['g2'\]"):
        calibrate_channels({"g1": x}, lsb={"g2": 1e-8})
    with pytest.raises(ConfigError, match="channel 'g1' has 98 finite second differences"):
        calibrate_channels({"g1": x[:100]})
    with pytest.raises(ConfigError, match="channel 'varpi1' has no nominal noise"):
        calibrate_channels({"varpi1": np.full(3000, 30.0)})
    with pytest.raises(ConfigError, match="rate_hz must be positive"):
        calibrate_channels({"g1": x}, rate_hz=0.0)
    with pytest.raises(ConfigError, match="channel 'g1' must be 1-D"):
        calibrate_channels({"g1": np.zeros((2, 2000))})


def test_calibration_options_and_nan_tolerance():
    x = _nominal("phi_u", 5000, 2)
    x[::97] = np.nan
    (s,) = calibrate_channels({"phi_u": x}, lsb={"phi_u": 1e-6}, rails={"phi_u": 0.5},
                              ranges={"phi_u": (-1.0, 1.0)}, rate_hz=4.0, frozen_s=2.5,
                              noise_window_s=60.0, repeat=2)
    assert s.noise_sigma == pytest.approx(1.75e-4, rel=0.05)
    assert (s.lsb, s.rail, s.range, s.frozen_samples, s.noise_window, s.repeat) == (
        1e-6, 0.5, (-1.0, 1.0), 10, 240, 2)
    assert nominal_sigma([x[:2500], x[2500:]]) == pytest.approx(s.noise_sigma, rel=0.01)


def test_settings_file_round_trip(settings):
    items = [*settings.values(), ChannelSettings("theta_u", rail=0.5, range=(-1.0, 1.0))]
    text = yaml.safe_dump({"monitors": settings_to_dict(items)}, sort_keys=False)
    back = settings_from_dict(yaml.safe_load(text)["monitors"])
    assert back == items


def test_settings_file_errors():
    with pytest.raises(ConfigError, match=r"x\.yaml: monitors must be a mapping with 'channels'"):
        settings_from_dict([], source="x.yaml")
    with pytest.raises(ConfigError, match=r"x\.yaml: monitors\.channels\.g1: unknown field\(s\) "
                                          r"\['windw'\]"):
        settings_from_dict({"channels": {"g1": {"windw": 3}}}, source="x.yaml")
    with pytest.raises(ConfigError, match=r"x\.yaml: monitors\.channels\.g1 must be a mapping"):
        settings_from_dict({"channels": {"g1": 3}}, source="x.yaml")
    with pytest.raises(ConfigError, match=r"x\.yaml: monitor settings of channel 'g1': "
                                          "repeat must be"):
        settings_from_dict({"channels": {"g1": {"repeat": 0}}}, source="x.yaml")
