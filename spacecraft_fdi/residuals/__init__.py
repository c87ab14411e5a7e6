# SPDX-License-Identifier: Apache-2.0
"""Residuals generated from the model and ARR equation sets, compiled to numeric evaluators.

* :mod:`~spacecraft_fdi.residuals.generate`: sympy derivation (no ARR formula in code).
* :mod:`~spacecraft_fdi.residuals.compile`: state-variable filters for derivatives, leaky
  integrators for integrals, one compiled bank run batch or streaming.
* :mod:`~spacecraft_fdi.residuals.cover`: a command's ARR set within its time budget (fast
  forms for all first, symbolic upgrades with the time left).
"""

from __future__ import annotations

from spacecraft_fdi.residuals.generate import Residual, generate_residual, generate_residuals

__all__ = ["Residual", "generate_residual", "generate_residuals"]
