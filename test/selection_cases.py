# SPDX-License-Identifier: Apache-2.0
"""The paper's eight ARRs (eq. 11 and its signature table), shared by the selection tests."""

from __future__ import annotations

from spacecraft_fdi.analysis.result import Arr

PAPER_FAULTS: tuple[str, ...] = ("f1", "f2", "f3", "f_phi", "f_theta", "f_w1", "f_w2", "f_w3")

_TABLE = {  # id: (equations, faults, known), from docs/paper_model.md
    "ARR1": (("C18", "C21"), ("f_w1",), ("ux", "varpi1")),
    "ARR2": (("C19", "C22"), ("f_w2",), ("uy", "varpi2")),
    "ARR3": (("C20", "C23"), ("f_w3",), ("uz", "varpi3")),
    "ARR4": (("C1", "C2", "C3", "C12", "C21"), ("f1", "f2", "f3"), ("g1", "g2", "g3", "varpi1")),
    "ARR5": (("C1", "C2", "C3", "C13", "C22"), ("f1", "f2", "f3"), ("g1", "g2", "g3", "varpi2")),
    "ARR6": (("C1", "C2", "C3", "C14", "C23"), ("f1", "f2", "f3"), ("g1", "g2", "g3", "varpi3")),
    "ARR7": (("C1", "C3", "C4", "C15", "C17"), ("f1", "f3", "f_phi"), ("g1", "g3", "phi_u")),
    "ARR8": (("C2", "C5", "C16"), ("f2", "f_theta"), ("g2", "theta_u")),
}


def paper_arrs() -> list[Arr]:
    """The paper's ARR1..ARR8 as :class:`Arr` objects."""
    return [Arr(i, eqs, faults, known) for i, (eqs, faults, known) in _TABLE.items()]
