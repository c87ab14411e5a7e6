# SPDX-License-Identifier: Apache-2.0
"""Pointing and rate errors of the probe's true state, for judging a recovery (issue 27).

The controller holds the small-angle attitude at zero in the frame rotating at ``w0`` about
the pitch axis, so the **pointing error** is ``sqrt(phi^2 + theta^2 + psi^2)`` of the true
attitude (rad) and the **rate error** ``|w - (0, -w0, 0)|`` of the true body rate (rad/s).
:class:`ErrorStats` accumulates both over the truth samples from a start time on (the fault
onset), and over a final window, so that a closed-loop run with recovery can be compared with
one without (``bench/bench_recovery.py``; sim_node logs them at the end of a run).

Example:
    >>> s = ErrorStats(w0=0.001, start_s=1.0, final_from_s=2.0)
    >>> s.attitude(0.5, (1.0, 0.0, 0.0)); s.attitude(1.5, (0.0, 0.003, 0.004))
    >>> s.attitude(2.5, (0.0, 0.0, 0.001)); s.rate(1.5, (0.0, -0.001, 0.0))
    >>> round(s.pointing_max, 6), round(s.pointing_final_rms, 6), s.rate_max
    (0.005, 0.001, 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class ErrorStats:
    """Max and RMS of the pointing (rad) and rate (rad/s) errors from ``start_s`` on, and
    their RMS from ``final_from_s`` on (s, the samples' clock)."""

    def __init__(self, *, w0: float, start_s: float, final_from_s: float) -> None:
        self.w0 = float(w0)
        self.start_s = float(start_s)
        self.final_from_s = float(final_from_s)
        self.pointing_max = self.rate_max = 0.0
        self._p = [0.0, 0, 0.0, 0]      # sum sq, n, final sum sq, final n
        self._r = [0.0, 0, 0.0, 0]

    @staticmethod
    def _add(acc: list[float], stamp_s: float, v: float, final_from: float) -> None:
        acc[0] += v * v
        acc[1] += 1
        if stamp_s >= final_from:
            acc[2] += v * v
            acc[3] += 1

    def attitude(self, stamp_s: float, phi_theta_psi: Sequence[float]) -> None:
        """One true attitude sample (rad)."""
        if stamp_s < self.start_s:
            return
        v = math.sqrt(sum(x * x for x in phi_theta_psi))
        self.pointing_max = max(self.pointing_max, v)
        self._add(self._p, stamp_s, v, self.final_from_s)

    def rate(self, stamp_s: float, w: Sequence[float]) -> None:
        """One true body-rate sample (rad/s)."""
        if stamp_s < self.start_s:
            return
        wx, wy, wz = w
        v = math.sqrt(wx * wx + (wy + self.w0) ** 2 + wz * wz)
        self.rate_max = max(self.rate_max, v)
        self._add(self._r, stamp_s, v, self.final_from_s)

    @staticmethod
    def _rms(total: float, n: float) -> float:
        return math.sqrt(total / n) if n else math.nan

    @property
    def pointing_rms(self) -> float:
        return self._rms(self._p[0], self._p[1])

    @property
    def pointing_final_rms(self) -> float:
        return self._rms(self._p[2], self._p[3])

    @property
    def rate_rms(self) -> float:
        return self._rms(self._r[0], self._r[1])

    @property
    def rate_final_rms(self) -> float:
        return self._rms(self._r[2], self._r[3])

    def line(self) -> str:
        """One log line with every figure (what sim_node logs; the HIL tests parse it)."""
        return (f"truth errors from {self.start_s:g} s: pointing rms {self.pointing_rms:.6g} "
                f"max {self.pointing_max:.6g} rad, rate rms {self.rate_rms:.6g} max "
                f"{self.rate_max:.6g} rad/s; from {self.final_from_s:g} s: pointing rms "
                f"{self.pointing_final_rms:.6g} rad, rate rms {self.rate_final_rms:.6g} rad/s")
