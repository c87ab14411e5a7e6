# SPDX-License-Identifier: Apache-2.0
"""The FDI core shared by the live node and offline replay (no ROS imports).

Read in this order: :mod:`~spacecraft_fdi.fdi.pipeline` (an
:class:`~spacecraft_fdi.contract.FdiConfig` -> a :class:`~spacecraft_fdi.fdi.pipeline.Pipeline`:
model, interface, residuals, thresholds, sensor hypotheses), :mod:`~spacecraft_fdi.fdi.core`
(``FdiCore``: stamp guard, stream alignment, residuals, the runtime
:class:`~spacecraft_fdi.detection.detector.Detector`), then the drivers: ``batch.py`` (the same
policy vectorised), ``replay.py`` (over samples, summaries), ``calibration.py``; helpers
``timeguard.py`` and ``estimation.py``. The configuration and output records are in
:mod:`spacecraft_fdi.contract`.

Example:
    >>> from spacecraft_fdi.fdi import FdiConfig, FdiCore
    >>> core = FdiCore(FdiConfig.default())
    >>> core.ingest("gyro", 0.0, (0.0, 0.0, 0.0))   # no tick complete yet
    []
"""

from __future__ import annotations

from spacecraft_fdi.contract import FdiConfig, FdiOutput
from spacecraft_fdi.fdi.core import STATES, FdiCore

__all__ = ["STATES", "FdiConfig", "FdiCore", "FdiOutput"]
