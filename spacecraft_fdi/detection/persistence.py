# SPDX-License-Identifier: Apache-2.0
"""Persistence (debouncing) of threshold exceedances, one state machine per residual.

States (:class:`spacecraft_fdi.contract.ResidualState`):

* ``OK``: in bounds (or an active fault clearing has not started);
* ``PENDING``: exceeding its threshold for fewer than ``on`` consecutive ticks;
* ``FAULT``: ``on`` consecutive exceedances set the fault; ``off`` consecutive in-bounds ticks
  clear it (never, when ``latch``);
* ``STALE`` / ``INVALID``: no usable input this tick. The counters are frozen and an active
  fault stays active (it is reported as STALE/INVALID but still listed as fired).

Example:
    >>> p = Persistence(1, on=2, off=2)
    >>> [str(p.step([v], [1.0])[0]) for v in (2, 2, 0, 0, 0)]
    ['PENDING', 'FAULT', 'FAULT', 'OK', 'OK']
"""

from __future__ import annotations

from collections.abc import Sequence

from spacecraft_fdi.contract import ResidualState
from spacecraft_fdi.errors import ConfigError

_OK, _PENDING, _FAULT = ResidualState.OK, ResidualState.PENDING, ResidualState.FAULT
_STALE, _INVALID = ResidualState.STALE, ResidualState.INVALID


class Persistence:
    """Vector of N-on / M-off persistence state machines.

    Args:
        count: Number of residuals.
        on: Consecutive exceedances that set FAULT (>= 1).
        off: Consecutive in-bounds ticks that clear FAULT (>= 1).
        latch: Keep FAULT once set.
    """

    def __init__(self, count: int, *, on: int, off: int, latch: bool = False) -> None:
        if on < 1 or off < 1:
            raise ConfigError(f"persistence: on and off must be >= 1, got on={on} off={off}")
        self.on, self.off, self.latch = int(on), int(off), bool(latch)
        self.on_count = [0] * count
        self.off_count = [0] * count
        self.active = [False] * count

    def step(self, values: Sequence[float], thresholds: Sequence[float], *,
             stale: Sequence[bool] | None = None,
             invalid: Sequence[bool] | None = None) -> list[ResidualState]:
        """Advance one tick; return the state of each residual."""
        out: list[ResidualState] = []
        for i, v in enumerate(values):
            if stale is not None and stale[i]:
                out.append(_STALE)
                continue
            if invalid is not None and invalid[i]:
                out.append(_INVALID)
                continue
            if abs(v) > thresholds[i]:
                self.on_count[i] += 1
                self.off_count[i] = 0
                if self.on_count[i] >= self.on:
                    self.active[i] = True
            else:
                self.on_count[i] = 0
                self.off_count[i] += 1
                if self.active[i] and not self.latch and self.off_count[i] >= self.off:
                    self.active[i] = False
            if self.active[i]:
                out.append(_FAULT)
            elif self.on_count[i] > 0:
                out.append(_PENDING)
            else:
                out.append(_OK)
        return out
