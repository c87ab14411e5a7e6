# SPDX-License-Identifier: Apache-2.0
"""The Fault Diagnosis Toolbox (FDT) as the oracle of the structural tests.

The FDT model is built here straight from the model's sympy equations (not from
``spacecraft_fdi.analysis.structure``), the way FDT's own examples do: ``der(x)`` of an unknown
becomes a symbol ``dx`` plus ``DiffConstraint('dx', 'x')``; ``der(z)`` of a known signal is
known, so it stays ``z``. If FDT is missing, :func:`fdt` fails the test loudly in the project
venv (``./run test``) and skips it, with the reason, where the venv's test extras are not
installed (``colcon test`` on a ROS install: conftest's ``need_extra``).
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from conftest import need_extra

from spacecraft_fdi.model.expr import der
from spacecraft_fdi.model.model import Model

INSTALL_HINT = ("the Fault Diagnosis Toolbox is the oracle of the structural tests and is not "
                "installed: pip install 'faultdiagnosistoolbox==0.12.5' (or pip install -e "
                "'.[test]')")


def fdt():
    """Import faultdiagnosistoolbox; fail the test in the project venv (never a silent skip
    there), skip it with the reason on a ROS install."""
    try:
        import faultdiagnosistoolbox
    except ImportError as exc:  # pragma: no cover - the environment has it
        need_extra("faultdiagnosistoolbox", f"{INSTALL_HINT}; {exc}")
    return faultdiagnosistoolbox


def fdt_model(model: Model):
    """Return (FDT DiagnosisModel, equation names) for ``model``; names: ids, then ``D_x``.

    FDT's ``MatrixStruc`` model: 1 = the unknown is in the equation, and for the differential
    constraint of x: 2 at x, 3 at dx (FDT's own encoding of ``DiffConstraint``).
    """
    tool = fdt()
    unknown = list(model.unknown)
    known = set(model.known)
    dvars: list[str] = []
    rows: list[set[str]] = []
    for eq in model.equations:
        expr = eq.residual
        plain = expr.xreplace({app: sp.Integer(0) for app in expr.atoms(der)})
        names = {str(s) for s in plain.free_symbols} & set(unknown)
        for app in expr.atoms(der):
            name = str(app.args[0])
            if name in known:
                continue
            if name in unknown:
                names.add(f"d{name}")
                if name not in dvars:
                    dvars.append(name)
        rows.append(names)
    ordered = [x for x in unknown if x in dvars]
    xs = unknown + [f"d{x}" for x in ordered]
    col = {x: j for j, x in enumerate(xs)}
    n = len(rows) + len(ordered)
    big_x = np.zeros((n, len(xs)), dtype=np.int64)
    for i, names in enumerate(rows):
        for name in names:
            big_x[i, col[name]] = 1
    for k, x in enumerate(ordered):
        big_x[len(rows) + k, col[x]] = 2
        big_x[len(rows) + k, col[f"d{x}"]] = 3
    big_f = np.zeros((n, len(model.faults)), dtype=np.int64)
    for i, eq in enumerate(model.equations):
        for j, f in enumerate(model.faults):
            if f in eq.faults:
                big_f[i, j] = 1
    model_def = {"type": "MatrixStruc", "X": big_x, "F": big_f, "Z": [],
                 "x": xs, "f": list(model.faults), "z": list(model.known)}
    names = list(model.equation_ids) + [f"D_{x}" for x in ordered]
    return tool.DiagnosisModel(model_def, name=model.name), names


def fdt_msos(dm, names: list[str]) -> list[frozenset[str]]:
    """FDT's MSO sets as sets of equation names."""
    return [frozenset(names[int(i)] for i in m) for m in dm.MSO()]


def fdt_usable(dm, names: list[str], mso: frozenset[str], causality: str) -> bool:
    """FDT: is the MSO realisable in ``causality`` for some residual equation?"""
    if len(mso) == 1:
        return True  # one equation in known signals only: algebraic (FDT cannot sweep it)
    index = {n: i for i, n in enumerate(names)}
    eqs = np.array(sorted(index[n] for n in mso), dtype=np.int64)
    return bool(np.any(dm.MSOCausalitySweep(eqs, causality=causality)))


def fdt_isolable(dm, causality: str) -> np.ndarray:
    """FDT's isolability matrix in our orientation: True where fault i is isolable from j."""
    im = dm.IsolabilityAnalysis(causality=causality)
    out = im == 0
    np.fill_diagonal(out, False)
    return out
