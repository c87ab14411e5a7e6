# SPDX-License-Identifier: Apache-2.0
"""Detection and isolation: thresholds (calibration), persistence, signature-based isolation."""

from __future__ import annotations

from spacecraft_fdi.detection.isolation import Isolator
from spacecraft_fdi.detection.persistence import Persistence

__all__ = ["Isolator", "Persistence"]
