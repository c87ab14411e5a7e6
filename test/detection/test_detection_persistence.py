# SPDX-License-Identifier: Apache-2.0
"""Persistence state machine: N on, M off, latch, STALE/INVALID freeze the counters."""

from __future__ import annotations

import pytest

from spacecraft_fdi.detection.persistence import Persistence, native_available
from spacecraft_fdi.detection.sequential import SequentialParams, SequentialTest
from spacecraft_fdi.errors import ConfigError


def _run(p, values, **flags):
    out = []
    for i, v in enumerate(values):
        kw = {k: [f[i]] for k, f in flags.items()}
        out.append(p.step([v], [1.0], **kw)[0])
    return out


def test_n_on_m_off():
    p = Persistence(1, on=3, off=2)
    assert _run(p, [2, 2, 0, 2, 2, 2, 2, 0, 2, 0, 0, 0]) == [
        "PENDING", "PENDING", "OK", "PENDING", "PENDING", "FAULT", "FAULT",
        "FAULT", "FAULT", "FAULT", "OK", "OK"]


def test_latch_keeps_fault():
    p = Persistence(1, on=1, off=1, latch=True)
    assert _run(p, [2, 0, 0, 0]) == ["FAULT"] * 4


def test_stale_and_invalid_freeze_counters_and_keep_an_active_fault():
    p = Persistence(1, on=2, off=2)
    states = _run(p, [2, 9, 2, 0, 0, 0], stale=[0, 1, 0, 0, 0, 0], invalid=[0, 0, 0, 0, 0, 0])
    assert states == ["PENDING", "STALE", "FAULT", "FAULT", "OK", "OK"]
    p = Persistence(1, on=1, off=3)
    states = _run(p, [2, 0, 0, 0, 0], invalid=[0, 0, 1, 0, 0])
    assert states == ["FAULT", "FAULT", "INVALID", "FAULT", "OK"]
    assert p.active == [False]


def test_vector_of_machines_is_independent():
    p = Persistence(2, on=1, off=1)
    assert p.step([2.0, 0.0], [1.0, 1.0]) == ["FAULT", "OK"]
    assert p.step([0.0, 2.0], [1.0, 1.0]) == ["OK", "FAULT"]


def test_bad_counts_are_refused():
    with pytest.raises(ConfigError, match="on and off must be >= 1"):
        Persistence(1, on=0, off=1)


NATIVE = pytest.mark.skipif(not native_available(), reason="the C extension _detectc is not built")


@NATIVE
@pytest.mark.parametrize("latch", [False, True])
def test_native_persistence_is_the_python_step(latch):
    import random

    rng = random.Random(int(latch))
    a = Persistence(6, on=3, off=4, latch=latch)
    b = Persistence(6, on=3, off=4, latch=latch)
    thr = [1.0, 0.5, 2.0, 1.0, 1e-300, 1e300]
    for _ in range(3000):
        vals = [rng.choice([0.0, 0.9, 1.1, 3.0, -3.0, float("nan"), float("inf"), 1e308])
                for _ in range(6)]
        stale = [rng.random() < 0.05 for _ in range(6)] if rng.random() < 0.3 else None
        invalid = [rng.random() < 0.05 for _ in range(6)] if rng.random() < 0.3 else None
        assert a.step(vals, thr, stale=stale, invalid=invalid) == \
            b.step_python(vals, thr, stale=stale, invalid=invalid)
        assert (a.on_count, a.off_count, a.active) == (b.on_count, b.off_count, b.active)
    assert all(type(x) is bool for x in a.active) and all(type(x) is int for x in a.on_count)


@NATIVE
def test_native_sequential_accumulation_is_the_python_step():
    import random

    from spacecraft_fdi.detection.sequential import SequentialParams, SequentialTest

    rng = random.Random(5)
    params = [SequentialParams(block_ticks=5, k=0.5, h=4.0, mu=0.0, sigma=1.0,
                               window_blocks=4, window_limit=0.8), None,
              SequentialParams(block_ticks=3, k=0.5, h=float("inf"), mu=0.1, sigma=0.5)]
    a, b = SequentialTest(params), SequentialTest(params)
    for tick in range(-50, 2000):
        vals = [rng.gauss(1.5 if tick > 900 else 0.0, 1.0) for _ in range(3)]
        if rng.random() < 0.02:
            vals[rng.randrange(3)] = float("nan")
        valid = [rng.random() > 0.02 for _ in range(3)]
        assert a.step(tick, vals, valid) == b.step_python(tick, vals, valid)
        assert (a._block, a._sum, a._count, a._bad, a.s_pos, a.s_neg, a.blocks, a.dropped) == \
            (b._block, b._sum, b._count, b._bad, b.s_pos, b.s_neg, b.blocks, b.dropped)
    assert any(a.alarm) and a.blocks[0] > 300
    # a tick beyond int64 runs the Python step
    assert a.step(2**70, [0.0] * 3, [True] * 3) == b.step_python(2**70, [0.0] * 3, [True] * 3)


@NATIVE
def test_native_detection_steps_refuse_bad_state():
    from spacecraft_fdi.detection.persistence import _STATES
    from spacecraft_fdi.native import _detectc  # type: ignore[attr-defined]

    with pytest.raises(ValueError, match="state lists must be lists of 2 entries"):
        _detectc.persistence([0.0, 0.0], [1.0, 1.0], None, None, [0], [0, 0], [False, False],
                             1, 1, False, _STATES)
    with pytest.raises(ValueError, match="too few thresholds"):
        _detectc.persistence([0.0], [], None, None, [0], [0], [False], 1, 1, False, _STATES)
    with pytest.raises(ValueError, match="states must be a 5-tuple"):
        _detectc.persistence([0.0], [1.0], None, None, [0], [0], [False], 1, 1, False, ())
    with pytest.raises(TypeError, match="bad operand type for abs"):
        _detectc.persistence(["x"], [1.0], None, None, [0], [0], [False], 1, 1, False, _STATES)
    with pytest.raises(ValueError, match="too few values or valid flags"):
        _detectc.sequential(0, [], [], [1], [None], [0.0], [0], [False], print)
    with pytest.raises(ZeroDivisionError):
        _detectc.sequential(0, [1.0], [True], [1], [5], [0.0], [0], [False], lambda i: 1 / 0)


ENGINES = ["python", pytest.param("native", marks=NATIVE)]


@pytest.mark.parametrize("engine", ENGINES)
def test_both_steps_refuse_mismatched_input_before_any_change(engine):
    p = Persistence(2, on=1, off=1)
    step = p.step if engine == "native" else p.step_python
    with pytest.raises(ValueError, match="state lists must be lists of 1 entries"):
        step([5.0], [1.0])
    with pytest.raises(ValueError, match="too few thresholds"):
        step([5.0, 5.0], [1.0])
    with pytest.raises(ValueError, match="too few stale/invalid flags"):
        step([5.0, 5.0], [1.0, 1.0], stale=[False])
    assert p.on_count == [0, 0] and p.active == [False, False]
    t = SequentialTest([SequentialParams(block_ticks=10, k=0.5, h=5.0, mu=0.0, sigma=1.0)] * 2)
    seq = t.step if engine == "native" else t.step_python
    with pytest.raises(ValueError, match="too few values or valid flags"):
        seq(0, [0.0], [True, True])


def test_native_persistence_compares_as_python():
    # ints beyond 2**53, float32 and other non-float values are compared as Python compares
    # them; only two exact floats take the double comparison
    import numpy as np

    cases = [([2**53 + 1], [2.0**53]), ([10**400], [1.0]), ([3j], [1.0]),
             (np.array([1.0000001], dtype=np.float32), [1.0000001]), ([-2.0], [1.0])]
    for values, thr in cases:
        a, b = Persistence(1, on=1, off=1), Persistence(1, on=1, off=1)
        assert a.step(values, thr) == b.step_python(values, thr), values


@NATIVE
def test_native_steps_survive_lists_changed_under_them():
    from spacecraft_fdi.detection.persistence import _STATES
    from spacecraft_fdi.native import _detectc  # type: ignore[attr-defined]

    on, off, act = [0] * 8, [0] * 8, [False] * 8

    class Clears:           # its items empty the state lists while the step runs
        def __len__(self) -> int:
            return 8

        def __getitem__(self, i: int) -> float:
            if i == 1:
                on.clear(), off.clear(), act.clear()
            return 1.0

    with pytest.raises(IndexError):
        _detectc.persistence(Clears(), [0.5] * 8, None, None, on, off, act, 2, 2, False,
                             _STATES)


def test_sequential_block_ticks_must_be_positive():
    for bad in (0, -3, 1.5, True):
        with pytest.raises(ConfigError, match="block_ticks must be an integer >= 1"):
            SequentialParams(block_ticks=bad, k=0.5, h=5.0, mu=0.0, sigma=1.0)
