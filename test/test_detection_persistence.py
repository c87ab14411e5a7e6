# SPDX-License-Identifier: Apache-2.0
"""Persistence state machine: N on, M off, latch, STALE/INVALID freeze the counters."""

from __future__ import annotations

import pytest

from spacecraft_fdi.detection.persistence import Persistence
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
