# SPDX-License-Identifier: Apache-2.0
"""``spacecraft-fdi residuals``: print the residuals generated from the model for an ARR set,
or show/clear the on-disk residual cache (``--cache-info``, ``--clear-cache``;
``spacecraft_fdi/residuals/cache.py``)."""

from __future__ import annotations

import argparse
import sys

from spacecraft_fdi.cli._io import check_output, write_json
from spacecraft_fdi.cli._options import add_budget_options, budget_session


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``residuals`` subcommand."""
    p = subparsers.add_parser(
        "residuals",
        help="derive and print the residual of each ARR from the model",
        description="For each ARR (every ARR of an analysis mode, or a selection file), derive "
        "its residual from the model equations with sympy (residual equation, matching, "
        "solve/integrate, substitution; see docs/residuals.md) and print it with the ARR id, "
        "its equations and faults, and how each fault enters it.",
    )
    p.add_argument("model", nargs="?", default=None, metavar="MODEL",
                   help="model file (default: the packaged deep_space_probe)")
    p.add_argument("--mode", choices=("paper", "complete", "structural"), default=None,
                   help="every ARR of this analysis mode (default: paper, unless --selection)")
    p.add_argument("--level", default=None, help="model level (default: the model's)")
    p.add_argument("--selection", default=None, metavar="FILE",
                   help="the ARRs of a selection file instead of a mode")
    p.add_argument("--pretty", action="store_true", help="sympy pretty-printing")
    p.add_argument("--steps", action="store_true", help="also print how each unknown is computed")
    p.add_argument("--json", default=None, metavar="FILE", help="write the residuals as JSON")
    p.add_argument("--cache-info", action="store_true",
                   help="print where the residual cache is, its entries and size, and exit "
                   "(with --json: that as JSON)")
    p.add_argument("--clear-cache", action="store_true",
                   help="delete every residual cache entry and exit (the next start derives "
                   "the residuals again, with sympy)")
    add_budget_options(p)
    p.set_defaults(func=run)


def _cache(args: argparse.Namespace) -> int:
    from spacecraft_fdi.residuals import cache

    if args.clear_cache:
        n = cache.clear_cache()
        sys.stdout.write(f"residual cache {cache.cache_dir()}: removed {n} file(s)\n")
    if args.cache_info:
        info = cache.cache_info()
        if args.json:
            write_json(args.json, info)
            return 0
        if info.get("refused"):
            sys.stdout.write(f"residual cache: {info['dir']}: not used ({info['refused']})\n")
            return 0
        if not info["enabled"]:
            sys.stdout.write(f"residual cache: off (${cache.ENV_VAR})\n")
            return 0
        kinds = ", ".join(f"{k} {n}" for k, n in sorted(info["entries"].items())) or "none"
        sys.stdout.write(f"residual cache: {info['dir']}\n  entries: {kinds}\n"
                         f"  size: {info['bytes'] / 1024:.1f} KiB\n"
                         f"  generator version: {info['generator_version']}\n")
    return 0


def run(args: argparse.Namespace) -> int:
    """Generate and print (or the cache options)."""
    check_output(args.json, "--json")
    if args.cache_info or args.clear_cache:
        return _cache(args)
    import sympy as sp

    from spacecraft_fdi import budget
    from spacecraft_fdi.errors import ResidualTimeout
    from spacecraft_fdi.fdi import pipeline
    from spacecraft_fdi.fdi.pipeline import resolve_arrs
    from spacecraft_fdi.model import load_model
    from spacecraft_fdi.residuals import generate_residual
    from spacecraft_fdi.residuals.sensitivity import classify_fault

    with budget_session(args) as ses:
        model = load_model(args.model)
        mode = None if args.selection else (args.mode or "paper")
        if args.selection:
            arrs = resolve_arrs(args.selection)
        else:
            arrs = resolve_arrs(mode or "paper", model=model, level=args.level)
        skipped = dict(pipeline.SKIPPED_WHY) if mode == "structural" else {}
        out = sys.stderr if args.json == "-" else sys.stdout
        docs = []
        numeric = unclassified = 0
        fast = 0
        with budget.task("fault sensitivity", len(arrs)) as step:
            for k, a in enumerate(arrs):
                step(k, a.id)
                try:
                    r = generate_residual(model, a)
                except ResidualTimeout as exc:   # out of time: skipped, with the reason
                    skipped[a.id] = str(exc)
                    out.write(f"{a.id}  equations {{{' '.join(a.equations)}}}  skipped: {exc}\n")
                    continue
                sens: dict[str, str] = {}
                methods: dict[str, str] = {}
                for f in model.faults:
                    c, how = classify_fault(r, f, faults=model.faults,
                                            parameters=model.parameters)
                    if c != "none":
                        sens[f] = c
                        methods[f] = how
                numeric += sum(1 for h in methods.values() if h == "numeric")
                unclassified += sum(1 for h in methods.values() if h == "unclassified")
                fast += r.derivation == "fast"
                out.write(f"{a.id}  equations {{{' '.join(a.equations)}}}  faults "
                          f"{{{' '.join(a.faults)}}}  residual equation {r.residual_equation}"
                          + ("  (fast form)" if r.derivation == "fast" else "") + "\n")
                if args.steps:
                    for s in r.steps:
                        if s.how == "loop":     # solved by Newton each tick: its equation
                            out.write(f"    {s.variable}: 0 = {s.value}    ({s.equation}, loop "
                                      f"{' '.join(s.group)}, Newton)\n")
                        elif s.how == "state":
                            out.write(f"    der({s.variable}) = {s.value}    ({s.equation}, "
                                      "state)\n")
                        else:
                            out.write(f"    {s.variable} = {s.value}    ({s.equation}, "
                                      f"{s.how})\n")
                body = sp.pretty(r.expr, use_unicode=True) if args.pretty else f"r = {r.expr}"
                out.write("    " + body.replace("\n", "\n    ") + "\n")
                out.write("    fault response: " + ", ".join(
                    f"{f} {c}" + (f" ({methods[f]})" if methods[f] != "symbolic" else "")
                    for f, c in sens.items()) + "\n")
                docs.append({"id": a.id, "equations": list(a.equations),
                             "faults": list(a.faults),
                             "residual_equation": r.residual_equation, "residual": str(r.expr),
                             "fault_residual": str(r.fault_expr), "known": list(r.known),
                             "steps": [{"variable": s.variable, "equation": s.equation,
                                        "how": s.how, "value": str(s.value)} for s in r.steps],
                             "derivation": r.derivation,
                             "sensitivity": sens, "sensitivity_method": methods,
                             "cost": list(r.cost)})
        elapsed = budget.now() - ses.started
        timed_out = {i: w for i, w in skipped.items() if "time budget" in w}
        if timed_out or numeric or ses.notes:
            shown = " ".join(list(timed_out)[:20]) + (" ..." if len(timed_out) > 20 else "")
            sys.stderr.write(
                f"note: time budget {args.time_budget:g} s (used {elapsed:.1f} s of CPU): "
                f"{len(docs) - fast} residual(s) derived symbolically, {fast} in the fast "
                f"form (marked 'fast form'), {len(timed_out)} ARR(s) skipped on time "
                f"({shown or '-'}), {numeric} fault sensitivit"
                f"{'y' if numeric == 1 else 'ies'} classified numerically (marked 'numeric'), "
                f"{unclassified} unclassified (marked 'unclassified'), {len(ses.notes)} "
                f"note(s){'; --json lists them' if args.json else ''}\n")
    if args.json:
        write_json(args.json, {"model": model.name, "residuals": docs, "skipped": skipped,
                               "time_budget_s": args.time_budget,
                               "cpu_s": round(elapsed, 3), "notes": list(ses.notes)})
    return 0
