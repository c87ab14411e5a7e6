# SPDX-License-Identifier: Apache-2.0
"""Exceptions raised by spacecraft_fdi.

Every exception subclasses :class:`FdiError` and a builtin, so callers can catch either the
specific class, ``FdiError`` (anything from this package) or the builtin they already expect
(``ValueError`` for bad input, ``RuntimeError`` for a computation that cannot finish).
Messages name the file, equation, entry, field or topic at fault.
"""

from __future__ import annotations


class FdiError(Exception):
    """Base class of every error raised by spacecraft_fdi."""


class ModelError(FdiError, ValueError):
    """A model file is malformed or inconsistent (names the file and equation id)."""


class ScenarioError(FdiError, ValueError):
    """A simulation scenario or simulator configuration is malformed (names file, entry, field)."""


class ConfigError(FdiError, ValueError):
    """A configuration file (selection, thresholds, parameters) is malformed."""


class BagError(FdiError, ValueError):
    """An MCAP/rosbag2 file cannot be read or lacks what is needed (names file and topic)."""


class AnalysisError(FdiError, RuntimeError):
    """An analysis cannot be completed (e.g. a search bound was hit)."""


class SelectionError(FdiError, RuntimeError):
    """ARR selection failed (infeasible program, solver failure)."""


class ResidualError(FdiError, ValueError):
    """A residual cannot be generated or compiled from the model and ARR."""


class ReportError(FdiError, RuntimeError):
    """The report cannot be built as asked (``strict`` and a section is unavailable)."""


class MessageError(FdiError, ValueError):
    """A ROS message cannot be converted to a stream sample (names the topic and field)."""


class CampaignError(FdiError, ValueError):
    """A Monte Carlo campaign file or output directory is malformed (names file, entry, field)."""
