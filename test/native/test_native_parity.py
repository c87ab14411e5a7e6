# SPDX-License-Identifier: Apache-2.0
"""The parity suite: every native kernel against its Python twin, through the one switch.

One table (:data:`CASES`), one case per kernel of ``spacecraft_fdi.native.KERNELS`` (a kernel
without a case fails :func:`test_every_kernel_has_a_parity_case`). Each case builds its
object or calls its function under ``engine="native"`` and under ``engine="python"`` on the
same seeded inputs and returns something comparable: MSO sets, cover counts, monitor verdicts,
persistence states and sequential alarms, residual values (bit for bit, ``repr``), decoded
messages, MCAP rows. Then the end-to-end check: the whole core over a faulty recording with
``FdiConfig.native`` ``native`` and ``python`` gives identical outputs, and the batch engine
agrees with the stream engine under both. The per-kernel files (test_cdr_native.py,
test_mcap_native.py, test_detection_monitors.py, ...) go deeper on damaged inputs and argument
checks; ``bench/fuzz_native.py`` is the long randomised run.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from spacecraft_fdi import native
from spacecraft_fdi.errors import UnknownEngine, UnknownNameError

pytestmark = pytest.mark.skipif(not all(native.available().values()),
                                reason="a native kernel is not built")


def _mso(engine: str) -> Any:
    from spacecraft_fdi.analysis.structure.mso import find_mso_masks

    rng = np.random.default_rng(11)
    out = []
    for _ in range(20):
        n = int(rng.integers(4, 14))
        inc = [int(rng.integers(1, 1 << 6)) for _ in range(n)]
        out.append(sorted(find_mso_masks(inc, engine=engine, limit=10**6)))
    return out


def _cover(engine: str) -> Any:
    from spacecraft_fdi.analysis.signature import signature_matrix
    from spacecraft_fdi.selection import exact
    from spacecraft_fdi.selection.cover import directional_matrices, reduce_rows
    from spacecraft_fdi.selection.synthetic import random_arrs

    out = []
    for seed in range(4):
        arrs, faults = random_arrs(n_arrs=30, n_faults=10, density=0.35, seed=seed)
        a = reduce_rows(directional_matrices(arrs, faults)[2])
        h = signature_matrix(arrs, faults)
        r = exact.min_cover(a, h, directional=True, engine=engine)
        out.append((r.status, r.count, None if r.x is None else r.x.tolist(), r.nodes))
    return out


def _monitor(engine: str) -> Any:
    from spacecraft_fdi.detection.monitors import ChannelMonitor, ChannelSettings

    rng = np.random.default_rng(3)
    s = ChannelSettings("g1", range=(-1.0, 1.0), rail=0.5, lsb=1e-4, noise_sigma=0.01,
                        frozen_samples=5)
    mon = ChannelMonitor(s, engine=engine)
    assert mon.engine == engine
    x = rng.normal(0.0, 0.01, 3000)
    x[500:520] = x[499]                      # frozen
    x[1000:1010] = 0.5                       # at the rail
    x[1500] = math.nan
    x[2000:2100] += rng.normal(0.0, 0.2, 100)  # noisy
    return [mon.update(float(v)) for v in x]


def _detect(engine: str) -> Any:
    from spacecraft_fdi.detection.persistence import Persistence
    from spacecraft_fdi.detection.sequential import SequentialParams, SequentialTest

    rng = np.random.default_rng(5)
    per = Persistence(4, on=3, off=5, engine=engine)
    assert (per._k is None) == (engine == "python")
    params = [SequentialParams(block_ticks=10, k=0.5, h=5.0, mu=0.0, sigma=0.3,
                               window_blocks=30, window_limit=0.4), None,
              SequentialParams(block_ticks=5, k=0.5, h=4.0, mu=0.1, sigma=0.5,
                               window_blocks=20, window_limit=0.6), None]
    seq = SequentialTest(params, engine=engine)
    out = []
    for tick in range(2000):
        v = rng.normal(0.0, 1.0, 4) + (2.0 if tick > 1200 else 0.0)
        valid = [bool(b) for b in rng.random(4) > 0.02]
        states = per.step(v.tolist(), [2.5] * 4, invalid=[not b for b in valid])
        out.append((tuple(states), tuple(seq.step(tick, v.tolist(), valid))))
    return out


def _svf(engine: str) -> Any:
    from spacecraft_fdi.contract import FdiConfig
    from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs

    bank = build_pipeline(FdiConfig.default(arrs=resolve_arrs("paper"))).bank
    st = bank.stream(engine=engine)
    assert st.engine == engine
    rng = np.random.default_rng(2)
    out = []
    for k in range(600):
        x = rng.normal(0.0, 1.0, len(bank.signals))
        if k == 300:
            x[0] = math.nan
        out.append(repr(st.step(x.tolist())))
    return out


def _lfilter(engine: str) -> Any:
    """The batch filters of the paper bank over a recording with a NaN and a gap (bit for
    bit), and random recursive filters of 1 to 5 taps on signals with NaN, inf, 1e308, -0."""
    from spacecraft_fdi.contract import FdiConfig
    from spacecraft_fdi.fdi.pipeline import build_pipeline, resolve_arrs
    from spacecraft_fdi.residuals.compile import lfilter

    bank = build_pipeline(FdiConfig.default(arrs=resolve_arrs("paper"))).bank
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 1.0, (800, len(bank.signals)))
    have = np.ones_like(x, dtype=bool)
    have[:40, 1] = False
    cols: list[np.ndarray] = []
    r, warm = bank.batch(x, have, filtered=cols, engine=engine)
    out = [r.tobytes(), warm.tobytes(), *(c.tobytes() for c in cols)]
    kern = native.kernel("lfilter", engine)
    for k in range(300):
        b = rng.normal(size=int(rng.integers(1, 6))) * 10.0 ** rng.uniform(-3, 3)
        a = np.concatenate(([rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 2.0)],
                            0.3 * rng.normal(size=int(rng.integers(1, 5)))))
        sig = rng.normal(size=int(rng.integers(1, 200))) * 10.0 ** rng.uniform(-5, 5)
        if k % 5 == 0:
            odd = (math.nan, math.inf, -math.inf, 1e308, -0.0)[k % 25 // 5]
            sig[rng.integers(0, sig.size)] = odd
        y = lfilter(b, a, sig, kern)
        out.append(np.where(np.isnan(y), math.nan, y).tobytes())   # one NaN payload
    return out


def _cdr(engine: str) -> Any:
    from spacecraft_fdi.bag import cdr

    rng = np.random.default_rng(9)
    bufs = [cdr.encode_joint_state(int(rng.integers(0, 2**31)), 5, "base",
                                   ("wheel1", "wheel2", "wheel3"), rng.normal(size=3).tolist(),
                                   rng.normal(size=3).tolist(), rng.normal(size=3).tolist())
            for _ in range(50)]
    dec = cdr.decoder("decode_joint_state", engine)
    out = [repr(dec(b)) for b in bufs]
    out += [repr(dec(b[:n])) for b in bufs[:5] for n in (0, 3, 17, len(b) - 1)]
    hdr = cdr.decoder("decode_header", engine)
    out += [repr(hdr(b)) for b in bufs[:10]]
    return out


def _mcap(engine: str) -> Any:
    """A short simulator recording read back under ``engine`` (the chunk scan and the
    decoders): every sample of every stream."""
    from spacecraft_fdi.bag.samples import read_bag_samples

    with native.use(engine):
        data = read_bag_samples(_bag())
    return [repr(x) for x in data.samples]


_BAG: list[Any] = []


def _bag() -> Any:
    if not _BAG:
        import tempfile
        from pathlib import Path

        pytest.importorskip("rclpy")
        from spacecraft_fdi.ros.simbag import write_sim_bag
        from spacecraft_fdi.sim import Simulator, load_scenario, load_sim_config

        path = Path(tempfile.mkdtemp(prefix="parity-")) / "run.mcap"
        write_sim_bag(path, Simulator(load_sim_config(), load_scenario("case3"), duration=8.0))
        _BAG.append(path)
    return _BAG[0]


def _sim(engine: str) -> Any:
    """A run without faults of the probe's simulator (the C closed loop where it applies)."""
    from spacecraft_fdi.sim import load_scenario, load_sim_config
    from spacecraft_fdi.sim.simulator import simulate

    with native.use(engine):
        res = simulate(load_sim_config(), load_scenario("nominal"), seed=7, duration=60.0,
                       truth=False)
    return {k: (d.stamps_ns.tobytes(), d.values.tobytes()) for k, d in res.streams.items()}


CASES: dict[str, Callable[[str], Any]] = {
    "mso": _mso, "cover": _cover, "monitor": _monitor, "detect": _detect, "svf": _svf,
    "lfilter": _lfilter, "cdr": _cdr, "mcap": _mcap, "sim": _sim,
}
"""Kernel switch name -> a run of its objects under one engine."""


def test_every_kernel_has_a_parity_case():
    assert set(CASES) == set(native.KERNELS)


@pytest.mark.parametrize("name", sorted(CASES))
def test_kernel_equals_its_twin(name):
    got = CASES[name]("native")
    assert got and got == CASES[name]("python")


def test_the_core_is_the_same_with_and_without_the_kernels_stream_and_batch():
    from spacecraft_fdi.contract import FdiConfig
    from spacecraft_fdi.fdi.batch import interleave, run_batch, run_streaming
    from spacecraft_fdi.fdi.core import FdiCore
    from spacecraft_fdi.fdi.pipeline import resolve_arrs
    from spacecraft_fdi.sim import load_sim_config
    from spacecraft_fdi.sim.scenario import scenario_from_dict
    from spacecraft_fdi.sim.simulator import simulate

    sc = scenario_from_dict({"duration": 200.0, "seed": 4, "faults": [
        {"target": "gyro2", "type": "bias", "start": 100.0, "magnitude": 0.002}]})
    res = simulate(load_sim_config(), sc, truth=False)
    streams = {s: (d.stamps_ns, d.values.copy()) for s, d in res.streams.items()}
    streams["gyro"][1][700, 0] = math.nan
    samples = interleave(streams)
    base = FdiConfig.default(arrs=resolve_arrs("paper"))
    runs = {}
    for eng in ("native", "python"):
        cfg = dataclasses.replace(base, native=eng)
        core = FdiCore(cfg)
        assert core._runner.engine == eng
        runs[eng] = run_streaming(core, samples)
        batch = run_batch(cfg, streams)
        assert [o.states for o in batch] == [o.states for o in runs[eng]], eng
        assert [o.candidates for o in batch] == [o.candidates for o in runs[eng]], eng
    assert len(runs["native"]) > 1500 and any(o.fired for o in runs["native"])
    for a, b in zip(runs["native"], runs["python"], strict=True):
        assert repr(a) == repr(b)


def test_the_lfilter_kernel_refuses_what_is_not_its_recursion():
    """FIR filters (scipy convolves), a[0] = 0, more taps than it holds and buffers of two
    lengths are refused with one line; the caller (residuals/compile.py ``lfilter``) sends
    the first and third to scipy instead."""
    from spacecraft_fdi.residuals.compile import LFILTER_MAX_TAPS, lfilter

    kern = native.kernel("lfilter", "native")
    x, y = np.ones(4), np.empty(4)
    for b, a, out, match in (
            ((1.0,), (2.0,), y, "a FIR filter"), ((1.0,), (0.0, 1.0), y, r"a\[0\] must not"),
            ((1.0,), (1.0,) * (LFILTER_MAX_TAPS + 1), y, "1 to 64 coefficients"),
            ((1.0,), (1.0, 0.5), np.empty(3), "one length"),
            (("x",), (1.0, 0.5), y, "must be real number")):
        with pytest.raises((ValueError, TypeError), match=match):
            kern.lfilter(b, a, x, out)
    fir = lfilter((1.0, 2.0), (2.0,), np.array([1.0, 1.0]), kern)     # scipy's path
    long = lfilter((1.0,), (1.0,) + (0.0,) * LFILTER_MAX_TAPS, np.array([1.0, 1.0]), kern)
    assert fir.tolist() == [0.5, 1.5] and long.tolist() == [1.0, 1.0]


def test_the_switch_refuses_what_it_does_not_know(monkeypatch):
    with pytest.raises(UnknownEngine, match=r"native kernel 'svf': unknown engine 'gpu'"):
        native.kernel("svf", "gpu")
    with pytest.raises(UnknownNameError, match=r"native kernel 'fpga' does not exist"):
        native.kernel("fpga")
    monkeypatch.setenv(native.ENV_VAR, "fast")
    with pytest.raises(UnknownEngine, match=r"\$SPACECRAFT_FDI_NATIVE: unknown engine 'fast'"):
        native.default_engine()
    monkeypatch.setenv(native.ENV_VAR, "python")
    assert native.kernel("svf") is None and native.default_engine() == "python"
    monkeypatch.setitem(native._loaded, "svf", None)       # as if it were not built
    with pytest.raises(UnknownEngine, match=r"engine 'native' asked for, but the C extension "
                                            r"spacecraft_fdi\.native\._svfc is not built"):
        native.kernel("svf", "native")


def test_the_fuzz_harness_runs_and_finds_no_difference(capsys):
    import importlib.util

    from conftest import ROOT

    spec = importlib.util.spec_from_file_location("fuzz_native", ROOT / "bench" / "fuzz_native.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert set(mod.CASES) == set(native.KERNELS)
    assert mod.main(["--rounds", "3", "--seed", "100"]) == 0
    assert "differences: 0" in capsys.readouterr().out
