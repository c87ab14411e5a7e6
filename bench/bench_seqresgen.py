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

``--packaged`` adds the three packaged examples (the probe, the skewed gyros, the thermal loop)
in FDT's form (:func:`to_fdt`: FDT's own MSO sets of the whole model), MSO by MSO
(:func:`run_packaged`): FDT's SeqResGen tried every way FDT offers (each residual equation,
FDT's mixed-causality matching, ``diffres`` int and der), in a child process under a CPU
limit (``--fdt-limit``), and ours under our budget (``--ours-limit``); each answer is cached
per MSO in the on-disk cache (``$SPACECRAFT_FDI_CACHE``), so a re-run costs nothing. A cold
run is tens of minutes of CPU on this machine (most of it the skewed gyros' 168 MSOs).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import sys
import tempfile
import time
from pathlib import Path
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
        # sorted by order, then name: the differential constraints come in the same order
        # in every process (a set's order changes with the hash seed)
        for app in sorted(body.atoms(der), key=lambda a: (-derivative_order(a)[1], str(a))):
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


def _fdt_try(fmodel: Any, mso: Any, k: int) -> dict[str, Any]:
    """FDT's SeqResGen on one MSO, every way FDT offers: each equation of the MSO as the
    residual equation (in the MSO's order), the rest matched by ``model.Matching`` (FDT's
    mixed-causality matching: its ``matchType`` is algebraic, int, der or mixed), and for a
    differential constraint as the residual equation both ``diffres='int'`` and ``'der'``.
    The first that builds a generator is the answer: ``{ok, red, diffres, causality}``;
    else ``{ok: False, why}`` with each attempt's exception (first line)."""
    from faultdiagnosistoolbox.CodeGeneration import SeqResGenCausality

    why = []
    for red in mso:
        rest = [int(e) for e in mso if int(e) != int(red)]
        dc = isinstance(fmodel.syme[int(red)], list)
        for diffres in (("int", "der") if dc else ("int",)):
            try:
                with contextlib.redirect_stdout(io.StringIO()):
                    gamma = fmodel.Matching(rest)
                    fmodel.SeqResGen(gamma, int(red), f"R{k}", diffres=diffres)
                return {"ok": True, "red": fmodel.e[int(red)], "diffres": diffres,
                        "causality": SeqResGenCausality(gamma, fmodel.syme[int(red)],
                                                        diffres),
                        "match": gamma.matchType,
                        "unsound": _unsound(fmodel, Path(f"R{k}.py").read_text())}
            except Exception as exc:  # FDT's failure is the measurement
                first = (str(exc).splitlines() or [""])[0][:80]
                why.append(f"{fmodel.e[int(red)]}/{diffres}: {type(exc).__name__} {first}")
    return {"ok": False, "why": why}


_BODY = re.compile(r"# Residual generator body\n(.*?)\n\s*(?:# Update|return)", re.S)
_ASSIGN = re.compile(r"^\s*(\w+)\s*=\s*(.*?)\s*(?:#.*)?$")


def _unsound(fmodel: Any, source: str) -> str | None:
    """Why FDT's generated generator (``source``, read as text: never imported, compiled or
    run) cannot compute its residual, else ``None``: an unknown used before the line that
    computes it (an algebraic loop FDT sequenced equation by equation), or sympy's
    imaginary unit ``I`` (the first root sympy's ``solve`` returned is complex)."""
    m = _BODY.search(source)
    if m is None:
        return "no residual generator body in the generated file"
    unknown = {str(x) for x in fmodel.x}
    states = set(re.findall(r"state\['(\w+)'\]", source))
    done: set[str] = set(states)
    for line in m.group(1).splitlines():
        a = _ASSIGN.match(line)
        if a is None:
            continue
        used = set(re.findall(r"\b[A-Za-z_]\w*\b", a.group(2)))
        early = sorted((used & unknown) - done)
        if early:
            return f"{a.group(1)} uses {', '.join(early)} before it is computed"
        if "I" in used:
            return f"{a.group(1)} is complex (sympy's first root: {a.group(2)[:40]})"
        done.add(a.group(1))
    return None


def _fdt_child(conn: Any, fmodel: Any, mso: Any, k: int, cpu_s: float) -> None:
    """Child process of :func:`fdt_limited`: CPU limit, a scratch directory, the answer."""
    import resource

    soft = max(1, int(cpu_s))
    resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 5))
    t0 = time.process_time()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)          # FDT writes its generator's source files there (never run)
        out = _fdt_try(fmodel, mso, k)
    out["cpu_s"] = time.process_time() - t0
    conn.send(out)
    conn.close()


def fdt_limited(fmodel: Any, mso: Any, k: int, cpu_s: float) -> dict[str, Any]:
    """:func:`_fdt_try` in a forked child limited to ``cpu_s`` of CPU (RLIMIT_CPU: sympy's
    solve inside SeqResGen cannot be interrupted otherwise); ``{ok: None, timeout: True}``
    when the limit (or a wall-clock bound of 10x it, for a loaded machine) ends it."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    here, there = ctx.Pipe(duplex=False)
    p = ctx.Process(target=_fdt_child, args=(there, fmodel, mso, k, cpu_s))
    t0 = time.time()
    p.start()
    there.close()
    got: dict[str, Any] | None = None
    if here.poll(10 * cpu_s + 30):
        try:
            got = here.recv()
        except EOFError:
            got = None
    p.join(5)
    if p.is_alive():
        p.kill()
        p.join()
    if got is None:
        return {"ok": None, "timeout": True, "cpu_s": cpu_s, "wall_s": time.time() - t0}
    got["wall_s"] = time.time() - t0
    return got


def _our_causality(res: Any) -> str:
    """Our generator's causality in FDT's words: ``int`` with integrated states and no
    derivative of a signal, ``der`` with derivatives and no state, ``mixed`` with both,
    ``algebraic`` with neither; ``+loop`` when an algebraic loop is solved by Newton."""
    import sympy as sp

    from spacecraft_fdi.model.expr import der

    has_der = bool(sp.sympify(res.expr).atoms(der))
    has_state = bool(res.states)
    kind = {(False, False): "algebraic", (True, False): "int", (False, True): "der",
            (True, True): "mixed"}[(has_state, has_der)]
    return kind + ("+loop" if res.loops else "")


def _ours(model: Any, arr: Any, cpu_s: float) -> dict[str, Any]:
    """``generate_residual`` on one MSO within ``cpu_s`` (our own budget: the per-ARR
    limit, a candidate limit of a quarter of it)."""
    from spacecraft_fdi import budget
    from spacecraft_fdi.errors import ResidualError, ResidualTimeout
    from spacecraft_fdi.residuals.generate import generate_residual

    t0 = time.process_time()
    lim = budget.TimeBudget(residual_s=cpu_s, candidate_s=max(cpu_s / 4, 1.0))
    with budget.session(lim):
        try:
            r = generate_residual(model, arr)
            out = {"ok": True, "red": r.residual_equation, "causality": _our_causality(r)}
        except ResidualTimeout as exc:
            out = {"ok": None, "timeout": True, "why": str(exc).splitlines()[0][-120:]}
        except ResidualError as exc:
            msg = str(exc).splitlines()[0]
            out = {"ok": False, "why": msg[msg.find("refused:"):] if "refused:" in msg
                   else msg[-240:]}
    out["cpu_s"] = time.process_time() - t0
    return out


def _cached(kind: str, key: dict[str, Any], compute: Any, *, cached_only: bool = False
            ) -> dict[str, Any] | None:
    """``compute()`` through the on-disk cache (``$SPACECRAFT_FDI_CACHE``, kinds
    ``seqresgen_fdt`` and ``seqresgen_ours``): a re-run of the bench reuses every MSO's
    answer. A timeout is not stored: a CPU or wall limit hit on a loaded machine must not
    become the answer of every later run (the next run tries that MSO again)."""
    from spacecraft_fdi import diskcache

    hit = diskcache.read_entry(kind, key)
    if hit is not None and "result" in hit:
        return dict(hit["result"])
    if cached_only:
        return None
    out: dict[str, Any] = compute()
    if not out.get("timeout"):
        diskcache.write_entry(kind, key, {"result": out})
    return out


def run_packaged(path: str, *, fdt_cpu_s: float = 60.0, ours_cpu_s: float = 120.0,
                 cached_only: bool = False) -> dict[str, Any]:
    """Per MSO of a packaged model (FDT's own MSO sets of its FDT form, :func:`to_fdt`):
    FDT SeqResGen (:func:`fdt_limited`) and ours (:func:`_ours`), each with a CPU limit per
    MSO; both answers cached per MSO (:func:`_cached`). The MSO is named by our structural
    analysis's id for the same equation set. ``cached_only``: MSOs without both cached
    answers are left out and counted (``not_run``): a partial table from an interrupted run."""
    import hashlib

    from faultdiagnosistoolbox import __version__ as fdt_version

    from spacecraft_fdi.analysis import analyze
    from spacecraft_fdi.analysis.result import Arr
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.residuals import cache

    ours_model = load_model(path)
    sha = hashlib.sha256(open(path, "rb").read()).hexdigest()
    fmodel, ids = to_fdt(ours_model)
    msos = fmodel.MSO()
    named = {frozenset(a.equations): a.id
             for a in analyze(ours_model, mode="structural", level="full",
                              causality="mixed").arrs}
    ver = cache.versions()
    rows: list[dict[str, Any]] = []
    not_run = 0
    for k, mso in enumerate(msos):
        eqs = tuple(sorted(ids[int(e)] for e in mso if int(e) in ids))
        faults = tuple(f for f in ours_model.faults
                       if any(f in ours_model.equation(e).faults for e in eqs))
        base: dict[str, Any] = {"model_sha256": sha, "equations": list(eqs)}
        t0 = time.process_time()
        f = _cached("seqresgen_fdt", {**base, "fdt": fdt_version, "cpu_s": fdt_cpu_s,
                                      "check": 1,
                                      "rows": sorted(str(fmodel.syme[int(e)])
                                                     for e in mso)},
                    lambda mso=mso, k=k: fdt_limited(fmodel, mso, k, fdt_cpu_s),
                    cached_only=cached_only)
        o = _cached("seqresgen_ours", {**base, "versions": ver, "cpu_s": ours_cpu_s, "msg": 2},
                    lambda eqs=eqs, faults=faults, k=k: _ours(
                        ours_model, Arr(f"MSO{k + 1}", eqs, faults, ()), ours_cpu_s),
                    cached_only=cached_only)
        if f is None or o is None:
            not_run += 1
            continue
        f = _our_names(f, fmodel, ids)
        rows.append({"k": k, "id": named.get(frozenset(eqs), f"fdt{k}"), "equations": eqs,
                     "fdt": f, "ours": o, "cpu_s": time.process_time() - t0})
        print(f"  {ours_model.name} {rows[-1]['id']}: FDT {_verdict(f)}, ours {_verdict(o)}",
              file=sys.stderr, flush=True)
    rows.sort(key=lambda r: (len(r["id"]), r["id"]))
    fdt_ok = {r["k"] for r in rows if r["fdt"]["ok"]}
    ours_ok = {r["k"] for r in rows if r["ours"]["ok"]}
    sound = {r["k"] for r in rows if r["fdt"]["ok"] and not r["fdt"].get("unsound")}
    return {"model": ours_model.name, "msos": len(msos), "fdt": len(fdt_ok),
            "fdt_sound": len(sound), "ours": len(ours_ok), "both": len(fdt_ok & ours_ok),
            "fdt_only": [r["id"] for r in rows if r["k"] in fdt_ok - ours_ok],
            "ours_only": [r["id"] for r in rows if r["k"] in ours_ok - fdt_ok],
            "fdt_timeouts": [r["id"] for r in rows if r["fdt"].get("timeout")],
            "ours_timeouts": [r["id"] for r in rows if r["ours"].get("timeout")],
            "t_fdt": sum(r["fdt"].get("cpu_s", 0.0) for r in rows),
            "t_ours": sum(r["ours"].get("cpu_s", 0.0) for r in rows), "rows": rows,
            "not_run": not_run}


def _our_names(f: dict[str, Any], fmodel: Any, ids: dict[int, str]) -> dict[str, Any]:
    """FDT's answer with its equation names (``e9``) as ours (``S1``; a differential
    constraint ``der(T_p)``), ``diffres`` kept only where the residual equation is one."""
    import re

    names = {}
    for i, e in enumerate(fmodel.e):
        rel = fmodel.syme[i]
        names[e] = ids[i] if i in ids else f"der({rel[1]})"

    def sub(text: str) -> str:
        return re.sub(r"\be\d+\b", lambda m: names.get(m.group(0), m.group(0)), text)

    out = dict(f)
    if "red" in out:
        out["red"] = names.get(out["red"], out["red"])
        if not out["red"].startswith("der("):
            out.pop("diffres", None)
    if "why" in out:
        out["why"] = [sub(w).replace("/int:", ":") if not sub(w).startswith("der(") else sub(w)
                      for w in out["why"]]
    return out


def _why_ours(why: str) -> str:
    """Our refusal, shortened for the table (the stored text is the message's tail)."""
    at = why.find("to the unknowns")
    if at >= 0:
        return "no residual equation and matching " + why[at:]
    return why


def _verdict(r: dict[str, Any]) -> str:
    if r.get("timeout"):
        return "timeout"
    if not r["ok"]:
        return "none"
    extra = f", diffres {r['diffres']}" if "diffres" in r else ""
    bad = f"; **not runnable**: {r['unsound']}" if r.get("unsound") else ""
    return f"{r['causality']} ({r['red']}{extra}){bad}"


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


PACKAGED = ("deep_space_probe", "skewed_gyros", "thermal_loop")


def _mso_table(r: dict[str, Any], *, all_rows: bool) -> list[str]:
    """Per-MSO lines of a packaged model: every MSO (``all_rows``) or only those where FDT
    and ours differ, either timed out, or neither generates one; then causality counts."""
    from collections import Counter

    lines = [f"#### {r['model']}", ""]
    pick = [x for x in r["rows"] if all_rows or not (x["fdt"]["ok"] and x["ours"]["ok"])
            or x["fdt"].get("unsound")]
    if pick:
        lines += ["| MSO | equations | FDT SeqResGen (causality, residual eq./diffres) | "
                  "ours (causality, residual eq.) |", "|---|---|---|---|"]
        for x in pick:
            fw = _verdict(x["fdt"]) if x["fdt"]["ok"] is not False else \
                "none: " + "; ".join(x["fdt"]["why"][:2]) + \
                (f" (+{len(x['fdt']['why']) - 2} more)" if len(x["fdt"]["why"]) > 2 else "")
            ow = _verdict(x["ours"]) if x["ours"]["ok"] is not False else \
                "none: " + _why_ours(x["ours"]["why"])
            lines.append(f"| {x['id']} | {' '.join(x['equations'])} | {fw} | {ow} |")
    else:
        lines.append("Both generate a residual for every MSO.")
    cf = Counter(x["fdt"]["causality"] for x in r["rows"] if x["fdt"]["ok"])
    co = Counter(x["ours"]["causality"] for x in r["rows"] if x["ours"]["ok"])
    lines += ["", "Causality of the generators: FDT " +
              ", ".join(f"{k} {v}" for k, v in sorted(cf.items())) + "; ours " +
              ", ".join(f"{k} {v}" for k, v in sorted(co.items())) + ".", ""]
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--packaged", action="store_true",
                    help="also the packaged examples (every structural MSO, per MSO)")
    ap.add_argument("--models", default=",".join(PACKAGED),
                    help="packaged models for --packaged (comma-separated; default all three)")
    ap.add_argument("--fdt-limit", type=float, default=60.0, metavar="S",
                    help="CPU s per MSO for FDT's SeqResGen (a child process; default 60)")
    ap.add_argument("--ours-limit", type=float, default=120.0, metavar="S",
                    help="CPU s per MSO for our derivation (our budget; default 120)")
    ap.add_argument("--cached-only", action="store_true",
                    help="packaged models: only the MSOs already in the cache (a partial run)")
    args = ap.parse_args(argv)
    import faultdiagnosistoolbox.models as fm

    rows = [run_model(n, getattr(fm, n)) for n in ("three_tank", "electric_motor")]
    if args.packaged:
        models = Path(__file__).resolve().parent.parent / "config" / "models"
        rows += [run_packaged(str(models / f"{n}.yaml"), fdt_cpu_s=args.fdt_limit,
                              ours_cpu_s=args.ours_limit, cached_only=args.cached_only)
                 for n in args.models.split(",") if n]
    lines = ["| model | MSOs | FDT SeqResGen (of them runnable) | ours | both | FDT only "
             "| ours only | timed out FDT / ours | CPU FDT / ours |",
             "|---|---:|---:|---:|---:|---|---|---|---|"]
    for r in rows:
        tmo = (f"{len(r['fdt_timeouts'])} / {len(r['ours_timeouts'])}"
               if "fdt_timeouts" in r else "-")
        fdt_n = f"{r['fdt']} ({r['fdt_sound']})" if "fdt_sound" in r else str(r["fdt"])
        msos = (f"{r['msos'] - r['not_run']} of {r['msos']} (the others not run)"
                if r.get("not_run") else str(r["msos"]))
        lines.append(f"| {r['model']} | {msos} | {fdt_n} | {r['ours']} | {r['both']} | "
                     f"{', '.join(map(str, r['fdt_only'])) or '-'} | "
                     f"{', '.join(map(str, r['ours_only'])) or '-'} | {tmo} | "
                     f"{r['t_fdt']:.1f} s / {r['t_ours']:.1f} s |")
    detail: list[str] = []
    for r in rows:
        if "rows" in r:
            detail += _mso_table(r, all_rows=r["msos"] <= 30)
    text = "\n".join(lines)
    print(text)
    print("\n".join(detail))
    if not args.no_write:
        limits = (f" Per MSO: FDT at most {args.fdt_limit:g} s of CPU (a forked child under "
                  f"RLIMIT_CPU), ours at most {args.ours_limit:g} s (our own budget); both "
                  "answers cached per MSO in `$SPACECRAFT_FDI_CACHE` (kinds `seqresgen_fdt`, "
                  "`seqresgen_ours`).") if args.packaged else ""
        write_section(HEADING, HEADING + "\n\nFDT's example models "
                      "(faultdiagnosistoolbox.models) and, with --packaged, the packaged "
                      "examples in FDT's form; MSO k = FDT's k-th MSO (0-based) on FDT's own "
                      "models, our structural analysis's id on the packaged ones; FDT counts "
                      "when SeqResGen builds a generator with some residual equation of the "
                      "MSO (each in turn, FDT's mixed-causality matching of the rest, "
                      "diffres int then der for a differential constraint); ours: "
                      "generate_residual on the same equations." + limits + "\n\n" + text +
                      "\n\n" + "\n".join(detail))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
