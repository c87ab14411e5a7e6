# SPDX-License-Identifier: Apache-2.0
"""The FDI core shared by the live node and offline replay (no ROS imports).

Example:
    >>> from spacecraft_fdi.fdi import FdiConfig, FdiCore
    >>> core = FdiCore(FdiConfig.default())          # doctest: +SKIP
    >>> outs = core.ingest("gyro", 0.0, (0.0, 0.0, 0.0))  # doctest: +SKIP
"""

from __future__ import annotations

from spacecraft_fdi.fdi.core import STATES, FdiConfig, FdiCore, FdiOutput

__all__ = ["STATES", "FdiConfig", "FdiCore", "FdiOutput"]
