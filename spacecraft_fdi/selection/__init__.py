# SPDX-License-Identifier: Apache-2.0
"""ARR selection (paper §2.3): the fewest ARRs with the same detectability and isolability.

Example:
    >>> from spacecraft_fdi.selection import select_arrs
    >>> from spacecraft_fdi.analysis.result import Arr
    >>> arrs = [Arr("A", ("C1",), ("f1",), ()), Arr("B", ("C2",), ("f1", "f2"), ())]
    >>> select_arrs(arrs, ("f1", "f2")).selected
    ('A', 'B')
"""

from __future__ import annotations

from spacecraft_fdi.selection.cover import (
    CRITERIA,
    cover_matrices,
    directional_matrices,
    natural_key,
    reduce_rows,
    strong_matrices,
)
from spacecraft_fdi.selection.file import (
    Selection,
    default_selection_path,
    load_selection,
    write_selection,
)
from spacecraft_fdi.selection.select import SOLVERS, SelectionResult, diagnosability, select_arrs
from spacecraft_fdi.selection.sensitivity import (
    StrongSensitivity,
    robust_pairs,
    strong_sensitivity,
)
from spacecraft_fdi.selection.solvers import BpsoParams

__all__ = [
    "CRITERIA",
    "SOLVERS",
    "BpsoParams",
    "Selection",
    "SelectionResult",
    "StrongSensitivity",
    "cover_matrices",
    "default_selection_path",
    "diagnosability",
    "directional_matrices",
    "load_selection",
    "natural_key",
    "reduce_rows",
    "robust_pairs",
    "select_arrs",
    "strong_matrices",
    "strong_sensitivity",
    "write_selection",
]
