# SPDX-License-Identifier: Apache-2.0
"""Composed and random models for tests and benchmarks (built through ``model_from_dict``).

* :func:`copies`: k copies of a model with every signal, fault and equation renamed per copy
  (suffix ``_1``, ``_2``...), optionally coupled through one shared equation that relates an
  unknown of copy 1 to the same unknown of copy 2 and a new measurement (a relative sensor).
* :func:`random_model`: a seeded random model (unknowns, known signals, one fault per faulty
  equation, some derivatives), the kind of model the Fault Diagnosis Toolbox is cross-checked on.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> two = copies(load_model().restrict("system"), 2)
    >>> len(two.equations), two.faults[:2]
    (34, ('f1_1', 'f2_1'))
    >>> len(random_model(7).equations) > 0
    True
"""

from __future__ import annotations

import random
import re
from typing import Any

from spacecraft_fdi.model import model_from_dict
from spacecraft_fdi.model.model import Model


def model_dict(model: Model) -> dict[str, Any]:
    """Return the model-file mapping of ``model`` (levels dropped: one level, ``full``)."""
    return {
        "name": model.name,
        "parameters": dict(model.parameters),
        "signals": {"unknown": list(model.unknown), "measured": list(model.measured),
                    "inputs": list(model.inputs)},
        "faults": list(model.faults),
        "equations": [{"id": e.id, "group": e.group, "lhs": e.lhs, "expr": e.expr}
                      for e in model.equations],
    }


def _rename(text: str, names: dict[str, str]) -> str:
    if not names:
        return text
    pattern = re.compile(r"\b(" + "|".join(sorted(map(re.escape, names), key=len,
                                                      reverse=True)) + r")\b")
    return pattern.sub(lambda m: names[m.group(1)], text)


def copies(model: Model, k: int, *, coupled: bool = False, coupling_unknown: str | None = None
           ) -> Model:
    """Return ``k`` renamed copies of ``model`` in one model.

    With ``coupled=True`` (k >= 2) one equation ``y_c = x_1 - x_2`` (``x`` = ``coupling_unknown``,
    default the first unknown; ``y_c`` a new measurement) couples copies 1 and 2.

    Raises:
        ValueError: ``k < 1``, or ``coupled`` with ``k < 2``.
    """
    if k < 1 or (coupled and k < 2):
        raise ValueError(f"copies: need k >= 1 (k >= 2 when coupled), got k={k}")
    base = model_dict(model)
    signals = [*model.unknown, *model.measured, *model.inputs, *model.faults]
    out: dict[str, Any] = {
        "name": f"{model.name}_x{k}{'_coupled' if coupled else ''}",
        "parameters": base["parameters"],
        "signals": {"unknown": [], "measured": [], "inputs": []},
        "faults": [],
        "equations": [],
    }
    for i in range(1, k + 1):
        names = {n: f"{n}_{i}" for n in signals}
        for cls in ("unknown", "measured", "inputs"):
            out["signals"][cls] += [names[n] for n in base["signals"][cls]]
        out["faults"] += [names[f] for f in base["faults"]]
        for eq in base["equations"]:
            out["equations"].append({"id": f"{eq['id']}_{i}", "group": eq["group"],
                                     "lhs": names[eq["lhs"]],
                                     "expr": _rename(eq["expr"], names)})
    if coupled:
        x = coupling_unknown or model.unknown[0]
        out["signals"]["measured"].append("y_c")
        out["equations"].append({"id": "Ccouple", "group": "coupling", "lhs": "y_c",
                                 "expr": f"y_c = {x}_1 - {x}_2"})
    return model_from_dict(out)


def random_model(seed: int, *, n_unknown: int | None = None, n_known: int | None = None,
                 n_equations: int | None = None, n_faults: int | None = None,
                 p_derivative: float = 0.3) -> Model:
    """Return a seeded random model with sparse equations (sizes drawn unless given).

    Each equation holds 1-3 unknowns (possibly differentiated), 0-2 known signals (possibly
    differentiated) and at most one fault; every fault is in exactly one equation (the Fault
    Diagnosis Toolbox's convention). The same seed gives the same model.
    """
    rng = random.Random(seed)
    nx = n_unknown if n_unknown is not None else rng.randint(3, 9)
    nz = n_known if n_known is not None else rng.randint(2, 5)
    ne = n_equations if n_equations is not None else nx + rng.randint(1, 4)
    nf = n_faults if n_faults is not None else rng.randint(2, min(6, ne))
    nf = min(nf, ne)
    xs = [f"x{i}" for i in range(1, nx + 1)]
    zs = [f"z{i}" for i in range(1, nz + 1)]
    fs = [f"f{i}" for i in range(1, nf + 1)]
    faulty = set(rng.sample(range(ne), nf))
    fault_of = dict(zip(sorted(faulty), fs, strict=True))
    used_x: set[str] = set()
    used_z: set[str] = set()
    eqs = []
    for i in range(ne):
        ux = rng.sample(xs, rng.randint(1, min(3, nx)))
        uz = rng.sample(zs, rng.randint(0, min(2, nz)))
        if not uz and not ux[1:] and i not in fault_of:
            uz = [rng.choice(zs)]
        used_x.update(ux)
        used_z.update(uz)
        terms = [f"der({v})" if rng.random() < p_derivative else v for v in ux]
        terms += [f"der({v})" if rng.random() < p_derivative / 2 else v for v in uz]
        if i in fault_of:
            terms.append(fault_of[i])
        lhs_term, *rest = terms
        expr = f"{lhs_term} = " + (" + ".join(f"c{j % 3}*{t}" for j, t in enumerate(rest))
                                   if rest else "0")
        lhs = ux[0]
        eqs.append({"id": f"e{i + 1}", "lhs": lhs, "expr": expr})
    # Keep every declared name in use (the loader accepts unused ones, but keep it tidy).
    data = {
        "name": f"random_{seed}",
        "parameters": {"c0": 1.0, "c1": 2.0, "c2": 3.0},
        "signals": {"unknown": [x for x in xs if x in used_x],
                    "measured": [z for z in zs if z in used_z] or [zs[0]], "inputs": []},
        "faults": fs,
        "equations": eqs,
    }
    return model_from_dict(data)
