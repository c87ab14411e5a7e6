# SPDX-License-Identifier: Apache-2.0
"""Persistence (debouncing) of threshold exceedances, one state machine per residual.

States (:class:`spacecraft_fdi.contract.ResidualState`):

* ``OK``: in bounds (or an active fault clearing has not started);
* ``PENDING``: exceeding its threshold for fewer than ``on`` consecutive ticks;
* ``FAULT``: ``on`` consecutive exceedances set the fault; ``off`` consecutive in-bounds ticks
  clear it (never, when ``latch``);
* ``STALE`` / ``INVALID``: no usable input this tick. The counters are frozen and an active
  fault stays active (it is reported as STALE/INVALID but still listed as fired).

:meth:`Persistence.step` runs in C when the optional extension ``_detectc`` is built (over the
same Python lists of counters; :meth:`Persistence.step_python` is the same step in Python,
the reference: test_detection_persistence.py compares the two tick by tick).

Example:
    >>> p = Persistence(1, on=2, off=2)
    >>> [str(p.step([v], [1.0])[0]) for v in (2, 2, 0, 0, 0)]
    ['PENDING', 'FAULT', 'FAULT', 'OK', 'OK']
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from spacecraft_fdi import native
from spacecraft_fdi.contract import ResidualState
from spacecraft_fdi.detection.extensions import register_residual_test
from spacecraft_fdi.errors import ConfigError

_OK, _PENDING, _FAULT = ResidualState.OK, ResidualState.PENDING, ResidualState.FAULT
_STALE, _INVALID = ResidualState.STALE, ResidualState.INVALID
_STATES = (_OK, _PENDING, _FAULT, _STALE, _INVALID)


def native_available() -> bool:
    """Whether the C extension ``_detectc`` (the native persistence and sequential-test
    steps) was built and imports."""
    return native.built("detect") is not None


class Persistence:
    """Vector of N-on / M-off persistence state machines.

    Args:
        count: Number of residuals.
        on: Consecutive exceedances that set FAULT (>= 1).
        off: Consecutive in-bounds ticks that clear FAULT (>= 1).
        latch: Keep FAULT once set.
        engine: ``auto``, ``native`` or ``python`` (``None``: the process default;
            ``spacecraft_fdi/native``).
    """

    def __init__(self, count: int, *, on: int, off: int, latch: bool = False,
                 engine: str | None = None) -> None:
        if on < 1 or off < 1:
            raise ConfigError(f"persistence: on and off must be >= 1, got on={on} off={off}")
        self._k: Any = native.kernel("detect", engine, what="persistence")
        self.on, self.off, self.latch = int(on), int(off), bool(latch)
        self.on_count = [0] * count
        self.off_count = [0] * count
        self.active = [False] * count

    def step(self, values: Sequence[float], thresholds: Sequence[float], *,
             stale: Sequence[bool] | None = None,
             invalid: Sequence[bool] | None = None) -> list[ResidualState]:
        """Advance one tick; return the state of each residual."""
        if self._k is not None:
            return self._k.persistence(values, thresholds, stale, invalid,  # type: ignore[no-any-return]
                                       self.on_count, self.off_count, self.active, self.on,
                                       self.off, self.latch, _STATES)
        return self.step_python(values, thresholds, stale=stale, invalid=invalid)

    def step_python(self, values: Sequence[float], thresholds: Sequence[float], *,
                    stale: Sequence[bool] | None = None,
                    invalid: Sequence[bool] | None = None) -> list[ResidualState]:
        """:meth:`step` in Python (without the C extension; the reference of the native
        one)."""
        on_count, off_count, active = self.on_count, self.off_count, self.active
        n = len(values)
        # the native step's checks, made up front by both (nothing changes on a refusal)
        if not (len(on_count) == len(off_count) == len(active) == n):
            raise ValueError(f"state lists must be lists of {n} entries")
        if len(thresholds) < n:
            raise ValueError("persistence: too few thresholds")
        if (stale is not None and len(stale) < n) or (invalid is not None and len(invalid) < n):
            raise ValueError("persistence: too few stale/invalid flags")
        out: list[ResidualState] = []
        on, off, latch = self.on, self.off, self.latch
        for i, v in enumerate(values):
            if stale is not None and stale[i]:
                out.append(_STALE)
                continue
            if invalid is not None and invalid[i]:
                out.append(_INVALID)
                continue
            if abs(v) > thresholds[i]:
                c = on_count[i] = on_count[i] + 1
                off_count[i] = 0
                if c >= on:
                    active[i] = True
            else:
                if on_count[i]:
                    on_count[i] = 0
                c = off_count[i] = off_count[i] + 1
                if active[i] and not latch and c >= off:
                    active[i] = False
            if active[i]:
                out.append(_FAULT)
            elif on_count[i] > 0:
                out.append(_PENDING)
            else:
                out.append(_OK)
        return out


# the registered residual test "threshold" (detection/extensions.py): the Detector's own
# primary test (its states); the factory has nothing extra to run. Left out of a thresholds
# file's tests, the thresholds are infinite (Pipeline.make_detector).
register_residual_test("threshold", lambda ctx, opts: _no_options("threshold", ctx.source, opts))


def _no_options(name: str, source: str, options: object) -> None:
    if options:
        raise ConfigError(f"{source}: tests: '{name}' takes no options here (on, off and latch "
                          "are FdiConfig settings)")
