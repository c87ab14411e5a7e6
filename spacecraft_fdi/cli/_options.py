# SPDX-License-Identifier: Apache-2.0
"""Command-line options shared by ``replay`` and ``calibrate`` (FdiConfig from arguments).

Defaults, ranges and help are not repeated here: an option that sets a core setting is added
with :func:`add_setting_option`, which reads the setting's one declaration
(:meth:`~spacecraft_fdi.contract.FdiConfig.settings`: range, unit, doc, default) and records
the option in :data:`SETTING_OPTIONS`; an option left out keeps FdiConfig's default, the same
one fdi_node's parameters start from. The filter defaults are ``FilterSpec``'s
(``residuals/compile.py``), said in the help by name (importing it here would make ``--help``
load numpy).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from spacecraft_fdi.cli._types import setting_help, setting_type
from spacecraft_fdi.contract import FdiConfig

SETTING_OPTIONS: dict[str, str] = {}
"""argparse ``dest`` of an option -> the FdiConfig setting it sets (every option added by
:func:`add_setting_option`; :func:`config_from_args` copies them)."""

_FALLBACK = {"filter_cutoff_hz": "the thresholds file's, else FilterSpec's cutoff_hz",
             "leak_time_s": "the thresholds file's, else FilterSpec's leak_time_s"}


def add_setting_option(p: argparse.ArgumentParser, flag: str, name: str, *,
                       metavar: str | None = None) -> None:
    """Add option ``flag`` setting core setting ``name`` (type, range and help from its
    declaration; a flag for a bool setting)."""
    spec = FdiConfig.settings()[name]
    dest = flag.lstrip("-").replace("-", "_")
    if spec.kind is bool:
        p.add_argument(flag, action="store_true", default=None, help=setting_help(name))
    elif spec.kind is str:
        p.add_argument(flag, choices=spec.choices, default=None, help=setting_help(name))
    else:
        p.add_argument(flag, type=setting_type(name), default=None, metavar=metavar,
                       help=setting_help(name, _FALLBACK.get(name)))
    SETTING_OPTIONS[dest] = name


def add_core_options(p: argparse.ArgumentParser, *, thresholds: bool = True) -> None:
    """Add ``--arrs --model --selection --rate --cutoff --leak`` (+ ``--thresholds``,
    persistence) to a parser."""
    p.add_argument("--arrs", default=None, metavar="paper|complete|structural|FILE",
                   help="ARR set: every ARR of an analysis mode (unselected) or a selection "
                   "file (default: the model's, selections/NAME.yaml beside models/NAME.yaml "
                   "- what fdi_node uses)")
    p.add_argument("--model", default=None, metavar="FILE",
                   help="model file (default: the packaged model); its interface, selection "
                   "and thresholds default to the files beside it (docs/interface-format.md)")
    p.add_argument("--interface", default=None, metavar="FILE",
                   help="interface file: streams, topics, message fields, components "
                   "(default: interfaces/NAME.yaml beside the model's models/NAME.yaml)")
    add_setting_option(p, "--rate", "eval_rate_hz", metavar="HZ")
    add_setting_option(p, "--max-staleness", "max_staleness_s", metavar="S")
    add_setting_option(p, "--cutoff", "filter_cutoff_hz", metavar="HZ")
    add_setting_option(p, "--leak", "leak_time_s", metavar="S")
    p.add_argument("--limits", default=None, metavar="FILE",
                   help="limits file overriding the interface's plausibility ranges and "
                   "monitor settings (default: none)")
    add_setting_option(p, "--max-time-jump", "max_time_jump_s", metavar="S")
    add_setting_option(p, "--max-cardinality", "max_diagnosis_cardinality", metavar="N")
    add_setting_option(p, "--native", "native")
    if thresholds:
        p.add_argument("--thresholds", default=None, metavar="FILE",
                       help="thresholds file (default: the model's, thresholds/NAME.yaml "
                       "beside models/NAME.yaml)")
        add_setting_option(p, "--on", "persistence_on", metavar="N")
        add_setting_option(p, "--off", "persistence_off", metavar="M")
        add_setting_option(p, "--latch", "latch")


def config_from_args(args: argparse.Namespace, *, thresholds: bool = True) -> Any:
    """Build the :class:`~spacecraft_fdi.fdi.core.FdiConfig` the options describe."""
    from spacecraft_fdi.fdi.pipeline import ARR_MODES, resolve_arrs
    from spacecraft_fdi.model import load_model

    over: dict[str, Any] = {name: getattr(args, dest) for dest, name in SETTING_OPTIONS.items()
                            if getattr(args, dest, None) is not None}
    if args.model:
        over["model"] = Path(args.model)
    if getattr(args, "interface", None):
        over["interface"] = Path(args.interface)
    if args.limits:
        over["limits"] = Path(args.limits)
    if args.arrs in ARR_MODES:
        model = load_model(args.model) if args.model else None
        over["arrs"] = resolve_arrs(args.arrs, model=model)
    elif args.arrs:
        over["selection"] = Path(args.arrs)
    if thresholds:
        if args.thresholds:
            over["thresholds"] = Path(args.thresholds)
    else:
        over["thresholds"] = None
    if args.model:
        return FdiConfig.for_model(over.pop("model"), **over)
    return FdiConfig.default(**over)


def add_budget_options(p: argparse.ArgumentParser, *, fast_share: float | None = None
                       ) -> None:
    """Add ``--time-budget S`` and ``--quiet`` (symbolic time budget, progress on stderr;
    ``spacecraft_fdi/budget.py``; ``fast_share`` as the command's :func:`budget_session`)."""
    from spacecraft_fdi.budget import DEFAULT_TOTAL_S, TimeBudget
    from spacecraft_fdi.residuals.cover import UPGRADE_FIRST_S

    d = TimeBudget.interactive(DEFAULT_TOTAL_S, fast_share=fast_share)
    p.add_argument("--time-budget", type=float, default=DEFAULT_TOTAL_S, metavar="S",
                   help="CPU seconds for deriving residuals and their fault sensitivities "
                   f"(default {DEFAULT_TOTAL_S:g}). A whole ARR set (residuals --mode "
                   f"structural, select --criterion strong): until "
                   f"{d.fast_share * 100:g} %% every ARR first gets its fast form "
                   f"({d.fast_s:g} s each, no sympy.solve, marked 'fast form') and numeric "
                   "sensitivities, then the time left upgrades them to symbolic residuals "
                   f"(each {UPGRADE_FIRST_S:g} s, then {d.residual_s:g} s, then the rest). "
                   f"An ARR asked for on its own: symbolic in the first "
                   f"{d.symbolic_share * 100:g} %% (each residual {d.residual_s:g} s, each "
                   f"candidate {d.candidate_s:g} s, each sensitivity {d.sensitivity_s:g} s), "
                   "then its fast form (docs/residuals.md, 'Time budgets')")
    from spacecraft_fdi.progress import add_quiet_option

    add_quiet_option(p)


def budget_session(args: argparse.Namespace, *, fast_share: float | None = None) -> Any:
    """The :func:`spacecraft_fdi.budget.session` the options describe (a context manager;
    ``fast_share``: :meth:`TimeBudget.interactive`'s).

    Raises:
        OptionError: ``--time-budget`` not a positive number of seconds.
    """
    from spacecraft_fdi.budget import Progress, TimeBudget, check_seconds, session

    total = check_seconds(args.time_budget, "--time-budget")
    return session(TimeBudget.interactive(total, fast_share=fast_share),
                   progress=Progress(enabled=not args.quiet))
