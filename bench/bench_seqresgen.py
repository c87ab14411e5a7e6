# SPDX-License-Identifier: Apache-2.0
"""Benchmark: which MSOs get a residual, ours against the Fault Diagnosis Toolbox's SeqResGen.

FDT (``faultdiagnosistoolbox``, an oracle here, never the implementation) on its own example
models (``faultdiagnosistoolbox.models``: three tank, electric motor): for each MSO, residual
equation each of its equations in turn until one works, ``Gamma = model.Matching(rest)``,
``model.SeqResGen(Gamma, red, name)`` into a temporary directory (FDT writes source files there;
they are never imported or run). Ours: the same model converted to the model language (``dx`` of
``DiffConstraint(dx, x)`` becomes ``der(x)``, the constraint dropped; parameters 1.0) and
``generate_residual`` on the same equation set (the MSO without its differential constraints). A
row per model: MSOs, FDT residuals, ours, both, FDT only, ours only::

    python bench/bench_seqresgen.py [--packaged] [--no-write]

``--packaged`` adds both packaged examples in FDT's form (:func:`to_fdt`: FDT's own MSO sets
of the whole model; tens of minutes of CPU on this machine, most of it FDT's SeqResGen and our
derivation of the skewed gyros' 168 MSOs under the library's generous budgets).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import tempfile
import time
from typing import Any

sys.path.insert(0, os.path.dirname(__file__))

from results import write_section

HEADING = "## bench/bench_seqresgen.py: residual coverage against FDT SeqResGen"


def _convert(fmodel: Any) -> tuple[Any, list[int], dict[int, str]]:
    """Our model of an FDT symbolic model; the FDT indices of its differential constraints
    and FDT equation index -> our equation id."""
    import sympy as sp

    from spacecraft_fdi.model import model_from_dict

    diff: dict[str, str] = {}
    dc: list[int] = []
    for i, rel in enumerate(fmodel.syme):
        if isinstance(rel, list):           # [dx, x, 'diff']: a differential constraint
            dc.append(i)
            diff[str(rel[0])] = str(rel[1])
    reps = {sp.Symbol(k): sp.Function("der")(sp.Symbol(v)) for k, v in diff.items()}
    eqs = []
    ids: dict[int, str] = {}
    signals = {*map(str, fmodel.x), *map(str, fmodel.z)} - set(diff)
    for i, rel in enumerate(fmodel.syme):
        if i in dc:
            continue
        ids[i] = f"E{i}"
        body = (rel.lhs - rel.rhs if isinstance(rel, sp.Equality) else rel).xreplace(reps)
        names = sorted(str(v) for v in body.free_symbols if str(v) in signals)
        eqs.append({"id": f"E{i}", "lhs": names[0], "expr": f"0 = {sp.sstr(body)}"})
    unknown = [x for x in fmodel.x if x not in diff]
    m = model_from_dict({"name": fmodel.name.replace(" ", "_").lower(),
                         "parameters": {p: 1.0 for p in fmodel.parameters},
                         "signals": {"unknown": unknown, "measured": list(fmodel.z)},
                         "faults": list(fmodel.f), "equations": eqs})
    return m, dc, ids


def to_fdt(model: Any) -> tuple[Any, dict[int, str]]:
    """FDT's symbolic model of one of ours (FDT's own way, as ``test/structural_oracle.py``
    does structurally): ``der(x)`` of an unknown becomes a variable ``d_x`` with
    ``DiffConstraint('d_x', 'x')`` (``dd_x`` for a second derivative), a known signal's
    derivative a known signal ``d_z``; parameters stay symbols. Returns the model and FDT
    equation index -> our equation id (the differential constraints come last)."""
    import faultdiagnosistoolbox as fdt
    import sympy as sp

    from spacecraft_fdi.model.expr import der
    from spacecraft_fdi.residuals.generate import derivative_order

    unknown = list(model.unknown)
    known = list(model.known)
    dvars: dict[tuple[str, int], sp.Symbol] = {}
    rels = []
    ids: dict[int, str] = {}
    for i, eq in enumerate(model.equations):
        body = eq.residual
        reps = {}
        for app in sorted(body.atoms(der), key=lambda a: -derivative_order(a)[1]):
            name, k = derivative_order(app)
            for j in range(1, k + 1):
                dvars.setdefault((name, j), sp.Symbol("d" * j + "_" + name))
            reps[app] = dvars[(name, k)]
        rels.append(body.xreplace(reps))
        ids[i] = eq.id
    xs = unknown + [str(v) for (n, _k), v in dvars.items() if n in unknown]
    zs = known + [str(v) for (n, _k), v in dvars.items() if n in known]
    for (name, k), v in dvars.items():
        if name in unknown:
            prev = name if k == 1 else "d" * (k - 1) + "_" + name
            rels.append(fdt.DiffConstraint(str(v), prev))
    model_def = {"type": "Symbolic", "x": xs, "f": list(model.faults), "z": zs,
                 "parameters": list(model.parameters), "rels": rels}
    with contextlib.redirect_stdout(io.StringIO()):
        return fdt.DiagnosisModel(model_def, name=model.name), ids


def run_packaged(path: str) -> dict[str, Any]:
    """FDT's SeqResGen on the FDT form of a packaged model's structural MSOs (FDT's own MSO
    sets), ours on the same sets (with the library's generous budgets)."""
    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.errors import ResidualError
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.residuals.generate import generate_residual

    ours_model = load_model(path)
    fmodel, ids = to_fdt(ours_model)
    msos = fmodel.MSO()
    fdt_ok: set[int] = set()
    ours_ok: set[int] = set()
    t_fdt = t_ours = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            for k, mso in enumerate(msos):
                t0 = time.process_time()
                if _fdt_generates(fmodel, mso, k):
                    fdt_ok.add(k)
                t_fdt += time.process_time() - t0
        finally:
            os.chdir(cwd)
    for k, mso in enumerate(msos):
        eqs = tuple(ids[int(e)] for e in mso if int(e) in ids)
        faults = tuple(f for f in ours_model.faults
                       if any(f in ours_model.equation(e).faults for e in eqs))
        t0 = time.process_time()
        try:
            generate_residual(ours_model, Arr(f"MSO{k + 1}", eqs, faults, ()))
            ours_ok.add(k)
        except ResidualError:
            pass
        t_ours += time.process_time() - t0
    return {"model": ours_model.name, "msos": len(msos), "fdt": len(fdt_ok),
            "ours": len(ours_ok), "both": len(fdt_ok & ours_ok),
            "fdt_only": sorted(fdt_ok - ours_ok), "ours_only": sorted(ours_ok - fdt_ok),
            "t_fdt": t_fdt, "t_ours": t_ours}


def _fdt_generates(fmodel: Any, mso: Any, k: int) -> bool:
    """FDT SeqResGen builds a generator for ``mso`` with some residual equation (tried in
    the MSO's order, the first that works counts)."""
    for red in mso:
        rest = [int(e) for e in mso if int(e) != int(red)]
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                gamma = fmodel.Matching(rest)
                fmodel.SeqResGen(gamma, int(red), f"R{k}")
            return True
        except Exception:
            continue
    return False


def run_model(name: str, fmodel: Any) -> dict[str, Any]:
    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.errors import ResidualError
    from spacecraft_fdi.residuals.generate import generate_residual

    ours_model, dc, ids = _convert(fmodel)
    msos = fmodel.MSO()
    fdt_ok: set[int] = set()
    ours_ok: set[int] = set()
    t_fdt = t_ours = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            for k, mso in enumerate(msos):
                t0 = time.process_time()
                if _fdt_generates(fmodel, mso, k):
                    fdt_ok.add(k)
                t_fdt += time.process_time() - t0
        finally:
            os.chdir(cwd)
    for k, mso in enumerate(msos):
        eqs = tuple(ids[int(e)] for e in mso if int(e) not in dc)
        faults = tuple(sorted({f for e in eqs for f in ours_model.equation(e).signals
                               if f in ours_model.faults}))
        t0 = time.process_time()
        try:
            generate_residual(ours_model, Arr(f"MSO{k + 1}", eqs, faults, ()))
            ours_ok.add(k)
        except ResidualError:
            pass
        t_ours += time.process_time() - t0
    return {"model": name, "msos": len(msos), "fdt": len(fdt_ok), "ours": len(ours_ok),
            "both": len(fdt_ok & ours_ok), "fdt_only": sorted(fdt_ok - ours_ok),
            "ours_only": sorted(ours_ok - fdt_ok), "t_fdt": t_fdt, "t_ours": t_ours}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--packaged", action="store_true",
                    help="also the packaged examples (minutes: every structural MSO)")
    args = ap.parse_args(argv)
    import faultdiagnosistoolbox.models as fm

    rows = [run_model(n, getattr(fm, n)) for n in ("three_tank", "electric_motor")]
    if args.packaged:       # no budget session open: the library's generous limits
        rows += [run_packaged(f"config/models/{n}.yaml")
                 for n in ("deep_space_probe", "skewed_gyros")]
    lines = ["| model | MSOs | FDT SeqResGen | ours | both | FDT only | ours only "
             "| CPU FDT / ours |", "|---|---:|---:|---:|---:|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['model']} | {r['msos']} | {r['fdt']} | {r['ours']} | {r['both']} | "
                     f"{r['fdt_only'] or '-'} | {r['ours_only'] or '-'} | "
                     f"{r['t_fdt']:.1f} s / {r['t_ours']:.1f} s |")
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_section(HEADING, HEADING + "\n\nFDT's example models "
                      "(faultdiagnosistoolbox.models) and, with --packaged, the packaged "
                      "examples in FDT's form; MSO k = FDT's k-th MSO (0-based); FDT counts "
                      "when SeqResGen builds a generator with some residual equation of the "
                      "MSO; ours: generate_residual on the same equations.\n\n" + text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
