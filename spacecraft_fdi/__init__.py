# SPDX-License-Identifier: Apache-2.0
"""spacecraft_fdi: onboard fault detection and isolation for a deep-space spacecraft.

The core (``model``, ``analysis``, ``selection``, ``residuals``, ``detection``, ``sim``) never
imports rclpy; the ROS 2 adapters live in ``spacecraft_fdi.ros`` and ``spacecraft_fdi.bag``.
"""

from __future__ import annotations

from spacecraft_fdi.resources import package_version

__version__ = package_version()

__all__ = ["__version__"]
