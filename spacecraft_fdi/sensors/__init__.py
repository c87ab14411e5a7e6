# SPDX-License-Identifier: Apache-2.0
"""Sensor placement: the minimal sets of extra measurements for full diagnosability.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> p = place_sensors(load_model().restrict("system"), causality="int")
    >>> p.sets[0]
    ('wy', 'psi')
"""

from __future__ import annotations

from spacecraft_fdi.sensors.placement import (
    Diagnosability,
    SensorPlacement,
    diagnosability,
    place_sensors,
)

__all__ = ["Diagnosability", "SensorPlacement", "diagnosability", "place_sensors"]
