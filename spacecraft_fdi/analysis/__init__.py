# SPDX-License-Identifier: Apache-2.0
"""Diagnosability analysis of a model: the paper's method (paper, complete) and structural.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> result = analyze(load_model())             # paper mode, the model's default level
    >>> [a.id for a in result.arrs][:3], result.non_isolable
    (['ARR1', 'ARR2', 'ARR3'], (('f1', 'f3'),))
"""

from __future__ import annotations

from spacecraft_fdi.analysis.result import AnalysisResult, Arr, Label
from spacecraft_fdi.errors import UnknownAnalysisOption
from spacecraft_fdi.model.model import Model

ANALYSIS_MODES: tuple[str, ...] = ("paper", "complete", "structural")
"""Modes of :func:`analyze`."""

CAUSALITIES: tuple[str, ...] = ("der", "int", "mixed")
"""Causality assumptions of the structural mode."""

__all__ = ["ANALYSIS_MODES", "CAUSALITIES", "AnalysisResult", "Arr", "Label", "analyze"]


def analyze(model: Model, *, mode: str = "paper", level: str | None = None,
            causality: str = "mixed") -> AnalysisResult:
    """Analyse ``model`` at one diagnosis level.

    Args:
        model: A loaded model (:func:`spacecraft_fdi.model.load_model`), whole or restricted.
        mode: ``"paper"`` (the paper's one pass), ``"complete"`` (its rules to a fixed point) or
            ``"structural"`` (DM decomposition and MSO sets, ``analysis.structural``).
        level: Diagnosis level; ``None`` means the model's ``default_level``, ``"full"`` every
            equation of the file. A model already restricted is analysed as it is when
            ``level`` is ``None``.
        causality: Structural mode only: ``"der"``, ``"int"`` or ``"mixed"``.

    Raises:
        AnalysisError: unknown mode or causality; a search bound was hit.
        ModelError: unknown level.
    """
    if mode not in ANALYSIS_MODES:
        raise UnknownAnalysisOption(f"unknown analysis mode '{mode}' "
                                    f"(modes: {', '.join(ANALYSIS_MODES)})")
    if causality not in CAUSALITIES:
        raise UnknownAnalysisOption(f"unknown causality '{causality}' "
                            f"(causalities: {', '.join(CAUSALITIES)})")
    if level is None and model.level != "full":
        restricted = model  # already restricted by the caller
    else:
        restricted = model.restrict(level)
    if mode == "structural":
        from spacecraft_fdi.analysis.structural import analyze_structural

        return analyze_structural(restricted, causality=causality)
    from spacecraft_fdi.analysis.paper import analyze_labels

    return analyze_labels(restricted, mode=mode)
