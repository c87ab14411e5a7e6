# SPDX-License-Identifier: Apache-2.0
"""The declarative system model: file format, parser, validated model objects.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> model = load_model()
    >>> model.restrict("system").faults
    ('f1', 'f2', 'f3', 'f_phi', 'f_theta', 'f_w1', 'f_w2', 'f_w3')
"""

from __future__ import annotations

from spacecraft_fdi.model.expr import der, integral, parse_equality, time_derivative
from spacecraft_fdi.model.loader import load_model, model_from_dict, read_yaml, strip_lines
from spacecraft_fdi.model.model import FULL_LEVEL, Equation, Model

__all__ = [
    "FULL_LEVEL",
    "Equation",
    "Model",
    "der",
    "integral",
    "load_model",
    "model_from_dict",
    "parse_equality",
    "read_yaml",
    "strip_lines",
    "time_derivative",
]
