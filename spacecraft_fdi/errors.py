# SPDX-License-Identifier: Apache-2.0
"""Exceptions raised by spacecraft_fdi.

Every exception subclasses :class:`FdiError` and a builtin, so callers can catch either the
specific class, ``FdiError`` (anything from this package) or the builtin they already expect.
**Every bad-input error is a ``ValueError``**: a malformed file, an unknown option value (mode,
solver, criterion, causality, engine: :class:`OptionError` and its domain subclasses) or an
unknown name (:class:`UnknownNameError`, also a ``KeyError`` for mapping-style callers). A
``RuntimeError`` subclass means the input was fine and a computation could not finish (a
search bound, a solver failure). Messages name the file, equation, entry, field or topic at
fault.

Example:
    >>> issubclass(UnknownAnalysisOption, ValueError), issubclass(UnknownAnalysisOption,
    ...                                                            AnalysisError)
    (True, True)
    >>> str(UnknownNameError("no stream 'gyro9'"))
    "no stream 'gyro9'"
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


class InterfaceError(FdiError, ValueError):
    """An interface file is malformed or does not fit its model (names file, stream, field)."""


class CampaignError(FdiError, ValueError):
    """A Monte Carlo campaign file or output directory is malformed (names file, entry, field)."""


class OptionError(FdiError, ValueError):
    """An option value that does not exist (unknown mode, solver, criterion, engine...)."""


class UnknownEngine(OptionError):
    """An engine switch outside ``auto``, ``native``, ``python``, or ``native`` where the C
    kernel is not built (``spacecraft_fdi/native``: the one switch of every native kernel)."""


class UnknownAnalysisOption(AnalysisError, OptionError):
    """An unknown analysis mode, causality, engine or requirement (bad input, not a failure)."""


class UnknownSelectionOption(SelectionError, OptionError):
    """An unknown selection solver or criterion, or a malformed ARR set given to select."""


class UnknownNameError(FdiError, KeyError, ValueError):
    """A name that does not exist: an equation id, ARR, stream, component, signal (the message
    lists the known ones)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class BudgetExceeded(FdiError, RuntimeError):
    """A symbolic step ran out of its time budget (``spacecraft_fdi/budget.py``).

    Attributes:
        what: The step, e.g. ``MSO12: candidate B4/...``.
        seconds: Its budget, s.
        scope: The deadline object that ran out (to tell nested budgets apart).
    """

    def __init__(self, what: str, seconds: float, *, scope: object = None) -> None:
        super().__init__(f"{what}: out of its time budget ({seconds:g} s)")
        self.what = what
        self.seconds = seconds
        self.scope = scope


class ResidualTimeout(ResidualError):
    """No residual of an ARR could be derived within its time budget (a ``ResidualError``, so
    every caller that skips an unbuildable ARR skips it too, with this reason)."""
