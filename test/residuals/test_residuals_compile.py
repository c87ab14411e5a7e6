# SPDX-License-Identifier: Apache-2.0
"""Compiled residuals: batch == streaming, filter accuracy, NaN does not poison."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spacecraft_fdi.analysis import analyze
from spacecraft_fdi.errors import ResidualError, UnknownEngine
from spacecraft_fdi.model import load_model
from spacecraft_fdi.residuals import generate_residuals
from spacecraft_fdi.residuals.compile import (
    FilterSpec,
    PySvf,
    compile_residuals,
    native_available,
    svf_matrices,
)

NATIVE = pytest.mark.skipif(not native_available(), reason="the C extension _svfc is not built")
ENGINES = ["python", pytest.param("native", marks=NATIVE)]


@pytest.fixture(scope="module")
def bank():
    model = load_model()
    res = generate_residuals(model, analyze(model, mode="paper").arrs)
    return compile_residuals(res, model.parameters, rate_hz=10.0, held_inputs=model.inputs)


def _signals(n: int, k: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    base = rng.normal(size=k) * 30.0
    return base + np.cumsum(rng.normal(size=(n, k)), axis=0) * 1e-3


@pytest.mark.parametrize("engine", ENGINES)
def test_batch_equals_streaming(bank, engine):
    x = _signals(5000, len(bank.signals))
    have = np.ones_like(x, dtype=bool)
    have[:40, 2] = False  # one signal starts late
    rb, wb = bank.batch(x, have)
    st = bank.stream(engine=engine)
    assert st.engine == engine
    rows, warm = [], []
    for xi, hi in zip(x, have, strict=True):
        rows.append(st.step(xi, hi))
        warm.append(st.warm.copy())
    rs = np.array(rows)
    scale = np.max(np.abs(rb), axis=0)
    assert np.all(np.max(np.abs(rb - rs), axis=0) <= 1e-9 * scale)
    assert np.array_equal(np.array(warm), wb)


def test_svf_derivative_of_a_ramp_and_a_sine():
    # the SVF's first derivative of a ramp converges to the slope, of a slow sine to its rate
    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.residuals import generate_residual

    model = load_model()
    r = generate_residual(model, Arr("ARR8", ("C2", "C5", "C16"), ("f2", "f_theta"), ()))
    bank = compile_residuals([r], model.parameters, rate_hz=10.0, spec=FilterSpec(cutoff_hz=0.1))
    t = np.arange(0, 200, 0.1)
    slope = 2e-4
    # theta_u ramps at slope, g2 = slope - w0: the relation holds, the residual must vanish
    x = np.column_stack([slope - model.parameters["w0"] + 0 * t, slope * t])
    res, warm = bank.batch(x)
    assert np.max(np.abs(res[warm])) < 1e-3 * slope   # warm-up tail
    assert np.max(np.abs(res[-500:])) < 1e-6 * slope   # settled: exact
    w = 2 * math.pi * 0.005
    x = np.column_stack([1e-3 * w * np.cos(w * t) - model.parameters["w0"], 1e-3 * np.sin(w * t)])
    res, warm = bank.batch(x)
    # a 0.005 Hz signal through a 0.1 Hz filter: relative error ~ phase lag of 3 poles
    assert np.max(np.abs(res[warm])) < 0.2 * 1e-3 * w


def test_svf_matrices_are_a_stable_discretisation():
    ad, bd = svf_matrices(3, 0.1, 0.1)
    assert np.all(np.abs(np.linalg.eigvals(ad)) < 1)
    # unit DC gain on the filtered signal, zero steady-state derivatives
    x = np.linalg.solve(np.eye(3) - ad, bd)
    assert np.allclose(x, [1.0, 0.0, 0.0], atol=1e-12)


def test_bad_rate_and_empty_bank_are_refused():
    model = load_model()
    with pytest.raises(ResidualError, match="no residuals"):
        compile_residuals([], model.parameters, rate_hz=10.0)
    res = generate_residuals(model, analyze(model, mode="paper").arrs[:1])
    with pytest.raises(ResidualError, match="rate_hz must be positive"):
        compile_residuals(res, model.parameters, rate_hz=0.0)
    with pytest.raises(ResidualError, match="cutoff_hz must be a positive number"):
        FilterSpec(cutoff_hz=-1.0)


def test_batch_wrong_width_is_refused(bank):
    with pytest.raises(ResidualError, match="expected 11 columns"):
        bank.batch(np.zeros((10, 3)))


def test_a_residuals_numbers_do_not_depend_on_the_bank():
    model = load_model()
    res = generate_residuals(model, analyze(model, mode="paper").arrs)
    full = compile_residuals(res, model.parameters, rate_hz=10.0)
    alone = compile_residuals([res[7]], model.parameters, rate_hz=10.0)
    x = _signals(2000, len(full.signals), seed=3)
    cols = [full.signals.index(s) for s in alone.signals]
    a, _ = full.batch(x)
    b, _ = alone.batch(x[:, cols])
    assert np.array_equal(a[:, 7], b[:, 0])


def test_derivative_order_beyond_the_filter_is_refused():
    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.model import model_from_dict
    from spacecraft_fdi.residuals import generate_residual

    m = model_from_dict({
        "name": "m", "signals": {"unknown": ["x"], "measured": ["y"], "inputs": ["u"]},
        "faults": ["f"],
        "equations": [{"id": "E1", "lhs": "y", "expr": "y = x + f"},
                      {"id": "E2", "lhs": "x", "expr": "der(der(x)) = u"}]})
    r = generate_residual(m, Arr("R", ("E1", "E2"), ("f",), ()))
    compile_residuals([r], {}, rate_hz=10.0)  # order 3: second derivative fine
    with pytest.raises(ResidualError, match="needs derivative order 2"):
        compile_residuals([r], {}, rate_hz=10.0, spec=FilterSpec(order=2))


@NATIVE
@pytest.mark.parametrize("order", [2, 3, 5])
def test_native_svf_tick_gives_the_python_bits(order):
    # random filters (held inputs among them), inputs spanning 1e-300 .. 1e300, late starts
    rng = np.random.default_rng(order)
    from spacecraft_fdi.native import _svfc  # type: ignore[attr-defined]

    ad = rng.normal(size=(order, order)) * 0.3
    bd = rng.normal(size=order)
    half = [bool(h) for h in rng.integers(0, 2, 7)]
    a = _svfc.Svf(order, tuple(map(tuple, ad.tolist())), tuple(bd.tolist()), tuple(half), 0.1)
    b = PySvf(order, ad.tolist(), bd.tolist(), half, 0.1)
    for k in range(400):
        if k % 97 == 0:
            j = int(rng.integers(0, 7))
            v = float(rng.normal() * 10.0 ** rng.integers(-300, 300))
            a.start(j, v)
            b.start(j, v)
        x = (rng.normal(size=7) * 10.0 ** rng.integers(-300, 300, 7)).tolist()
        assert a.update(x) == b.update(x), k


def test_stream_engine_errors(bank):
    with pytest.raises(UnknownEngine, match="residual stream: unknown engine 'c'"):
        bank.stream(engine="c")
    st = bank.stream(engine="python")
    with pytest.raises(ValueError, match="expected 11 signal values, got 2"):
        st.step([0.0, 0.0])
    with pytest.raises(ValueError, match="Svf: x must have 11 entries, got 3"):
        PySvf(3, [[1.0] * 3] * 3, [0.0] * 3, [False] * 11, 0.1).update([0.0] * 3)
    with pytest.raises(ValueError, match="ad must be 3 x 3 and bd 3 long"):
        PySvf(3, [[1.0] * 2] * 3, [0.0] * 3, [False], 0.1)
    with pytest.raises(ResidualError, match="SVF order must be >= 2, got 1"):
        PySvf(1, [[1.0]], [0.0], [False], 0.1)


@NATIVE
def test_native_svf_refuses_bad_input_and_changes_nothing():
    from spacecraft_fdi.native import _svfc  # type: ignore[attr-defined]

    eye = ((1.0, 0.0), (0.0, 1.0))
    s = _svfc.Svf(2, eye, (1.0, 0.0), (False, True), 0.1)
    with pytest.raises(ValueError, match=r"order must be in 2\.\.16, got 1"):
        _svfc.Svf(1, ((1.0,),), (1.0,), (False,), 0.1)
    with pytest.raises(ValueError, match="ad must have 2 rows, got 1"):
        _svfc.Svf(2, (eye[0],), (1.0, 0.0), (False,), 0.1)
    with pytest.raises(ValueError, match="an ad row must have 2 entries, got 3"):
        _svfc.Svf(2, ((1.0, 0.0, 0.0), eye[1]), (1.0, 0.0), (False,), 0.1)
    with pytest.raises(TypeError, match="positional arguments only"):
        _svfc.Svf(2, eye, (1.0, 0.0), (False,), 0.1, extra=1)
    with pytest.raises(TypeError, match="already initialised"):
        s.__init__(2, eye, (1.0, 0.0), (False,), 0.1)
    with pytest.raises(TypeError, match="not initialised"):
        _svfc.Svf.__new__(_svfc.Svf).update([0.0, 0.0])
    with pytest.raises(IndexError, match="signal 2 out of range \\(2 signals\\)"):
        s.start(2, 1.0)
    before = s.update([1.0, 2.0])
    with pytest.raises(ValueError, match="x must have 2 entries, got 1"):
        s.update([1.0])
    with pytest.raises(ValueError, match="could not convert string to float: 'x'"):
        s.update([1.0, "x"])
    after = _svfc.Svf(2, eye, (1.0, 0.0), (False, True), 0.1)
    after.update([1.0, 2.0])
    assert s.update([1.0, 2.0]) == after.update([1.0, 2.0]) != before   # refused: no change
    with pytest.raises(TypeError, match="already initialised"):    # before reading dt
        after.__init__(2, eye, (1.0, 0.0), (False, True), 1000.0)
    assert s.update([1.0, 2.0]) == after.update([1.0, 2.0])


@NATIVE
def test_native_svf_converts_as_float_and_survives_callbacks():
    from spacecraft_fdi.native import _svfc  # type: ignore[attr-defined]

    eye = ((1.0, 0.0), (0.0, 1.0))
    c, p = (k(2, eye, (1.0, 0.0), (False, True), 0.1) for k in (_svfc.Svf, PySvf))
    c.start(-1, 2.0)             # list indexing, as PySvf
    p.start(-1, 2.0)
    assert c.update(["1.5", 2]) == p.update(["1.5", 2])     # float(v) of each, as PySvf

    xs: list[object] = []

    class Clears:           # its __float__ empties the list being read
        def __float__(self) -> float:
            xs.clear()
            return 1.0

    xs += [Clears(), 1.5]
    assert len(c.update(xs)) == 4           # read from a private copy: no crash
    half: list[object] = [False]

    class Fails:
        def __bool__(self) -> bool:
            raise RuntimeError("no truth")

    half.append(Fails())
    bad = _svfc.Svf.__new__(_svfc.Svf)
    with pytest.raises(RuntimeError, match="no truth"):
        bad.__init__(2, eye, (1.0, 0.0), half, 0.1)
    with pytest.raises(TypeError, match="not initialised"):   # a failed init leaves nothing
        bad.update([0.0, 0.0])


def test_filter_orders_beyond_the_native_tick_run_in_python():
    from spacecraft_fdi.residuals.compile import SVF_NATIVE_MAX_ORDER

    model = load_model()
    res = generate_residuals(model, analyze(model, mode="paper").arrs)
    bank = compile_residuals(res[:1], model.parameters, rate_hz=10.0,
                             spec=FilterSpec(order=SVF_NATIVE_MAX_ORDER + 1))
    assert bank.stream().engine == "python"
    assert len(bank.stream().step([0.1] * len(bank.signals))) == 1
    if native_available():
        with pytest.raises(ResidualError, match="native SVF takes orders up to 16, got 17"):
            bank.stream(engine="native")
