# SPDX-License-Identifier: Apache-2.0
"""The declarative system model: file format, parser, validated model objects.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> model = load_model()
    >>> model.restrict("system").faults
    ('f1', 'f2', 'f3', 'f_phi', 'f_theta', 'f_w1', 'f_w2', 'f_w3')
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from spacecraft_fdi.model.expr import der, integral, parse_equality, time_derivative
    from spacecraft_fdi.model.loader import load_model, model_from_dict, read_yaml, strip_lines
    from spacecraft_fdi.model.model import FULL_LEVEL, Equation, Model

# The names are imported on first use (PEP 562): the expression parser needs sympy, and a
# process that only reads YAML through read_yaml (an fdi_node starting from the residual
# cache, residuals/cache.py) must not import it.
_WHERE = {"der": "expr", "integral": "expr", "parse_equality": "expr",
          "time_derivative": "expr", "load_model": "loader", "model_from_dict": "loader",
          "read_yaml": "loader", "strip_lines": "loader", "FULL_LEVEL": "model",
          "Equation": "model", "Model": "model"}


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)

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
