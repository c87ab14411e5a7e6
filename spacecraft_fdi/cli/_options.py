# SPDX-License-Identifier: Apache-2.0
"""Command-line options shared by ``replay`` and ``calibrate`` (FdiConfig from arguments).

Defaults are not repeated here: an option left out keeps :class:`FdiConfig`'s default, the
same one fdi_node's parameters start from. Nor are the ranges: an option that is also an
fdi_node parameter takes the node's declared range (:func:`~spacecraft_fdi.cli._types.
node_range`), so replay and the node accept the same values.
"""

from __future__ import annotations

import argparse
from dataclasses import fields
from pathlib import Path
from typing import Any

from spacecraft_fdi.cli._types import float_in, node_range

MAX_CUTOFF_HZ = 1000.0
"""Largest ``--cutoff``, Hz (the highest evaluation rate fdi_node accepts; a cutoff at or above
half the rate is refused by the filter design, naming the rate)."""

MAX_LEAK_S = 1.0e9
"""Largest ``--leak`` time constant, s (about 32 years: beyond it the leak is no leak)."""


def _default(name: str) -> Any:
    from spacecraft_fdi.fdi.core import FdiConfig

    return next(f.default for f in fields(FdiConfig) if f.name == name)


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
    p.add_argument("--rate", type=node_range("eval_rate_hz"), default=None, metavar="HZ",
                   help=f"evaluation rate (default {_default('eval_rate_hz'):g} Hz)")
    p.add_argument("--max-staleness", type=node_range("max_staleness_s"), default=None, metavar="S",
                   help="a stream older than this at a tick is STALE "
                   f"(default {_default('max_staleness_s'):g} s)")
    p.add_argument("--cutoff", type=float_in(0.0, MAX_CUTOFF_HZ, low_open=True, unit="Hz"),
                   default=None, metavar="HZ",
                   help="state-variable filter cutoff (default: the thresholds file's, 0.1 Hz)")
    p.add_argument("--leak", type=float_in(0.0, MAX_LEAK_S, low_open=True, unit="s"),
                   default=None, metavar="S",
                   help="leaky-integrator time constant (default: thresholds file's, 1000 s)")
    p.add_argument("--limits", default=None, metavar="FILE",
                   help="limits file overriding the interface's plausibility ranges and "
                   "monitor settings (default: none)")
    p.add_argument("--max-time-jump", type=node_range("max_time_jump_s"), default=None, metavar="S",
                   help="stamp jump that is quarantined or starts a new segment "
                   f"(default {_default('max_time_jump_s'):g} s)")
    p.add_argument("--max-cardinality",
                   type=node_range("max_diagnosis_cardinality"), default=None, metavar="N",
                   help="largest multiple-fault diagnosis "
                   f"(default {_default('max_diagnosis_cardinality')})")
    if thresholds:
        p.add_argument("--thresholds", default=None, metavar="FILE",
                       help="thresholds file (default: the model's, thresholds/NAME.yaml "
                       "beside models/NAME.yaml)")
        p.add_argument("--on", type=node_range("persistence_on"), default=None, metavar="N",
                       help="consecutive exceedances that set FAULT "
                       f"(default {_default('persistence_on')})")
        p.add_argument("--off", type=node_range("persistence_off"), default=None, metavar="M",
                       help="consecutive in-bounds ticks that clear FAULT "
                       f"(default {_default('persistence_off')})")
        p.add_argument("--latch", action="store_true", default=None,
                       help="keep FAULT once set")


def config_from_args(args: argparse.Namespace, *, thresholds: bool = True) -> Any:
    """Build the :class:`~spacecraft_fdi.fdi.core.FdiConfig` the options describe."""
    from spacecraft_fdi.fdi.core import FdiConfig
    from spacecraft_fdi.fdi.pipeline import ARR_MODES, resolve_arrs
    from spacecraft_fdi.model import load_model

    given = {"eval_rate_hz": args.rate, "max_staleness_s": args.max_staleness,
             "filter_cutoff_hz": args.cutoff, "leak_time_s": args.leak,
             "max_time_jump_s": args.max_time_jump,
             "max_diagnosis_cardinality": args.max_cardinality}
    over: dict[str, Any] = {k: v for k, v in given.items() if v is not None}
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
        persistence = {"persistence_on": args.on, "persistence_off": args.off,
                       "latch": args.latch}
        over.update({k: v for k, v in persistence.items() if v is not None})
    else:
        over["thresholds"] = None
    if args.model:
        return FdiConfig.for_model(over.pop("model"), **over)
    return FdiConfig.default(**over)


def add_budget_options(p: argparse.ArgumentParser) -> None:
    """Add ``--time-budget S`` and ``--quiet`` (symbolic time budget, progress on stderr;
    ``spacecraft_fdi/budget.py``)."""
    from spacecraft_fdi.budget import DEFAULT_TOTAL_S, TimeBudget

    d = TimeBudget.interactive(DEFAULT_TOTAL_S)
    p.add_argument("--time-budget", type=float, default=DEFAULT_TOTAL_S, metavar="S",
                   help="seconds for all the symbolic work (residual derivation, fault "
                   f"sensitivity; default {DEFAULT_TOTAL_S:g}); each residual also has "
                   f"{d.residual_s:g} s, each candidate {d.candidate_s:g} s, each symbolic "
                   f"sensitivity {d.sensitivity_s:g} s, then a numeric one (docs/residuals.md, "
                   "'Time budgets')")
    p.add_argument("--quiet", action="store_true",
                   help="no progress on stderr (a bar on a terminal, else a line every 5 s)")


def budget_session(args: argparse.Namespace) -> Any:
    """The :func:`spacecraft_fdi.budget.session` the options describe (a context manager).

    Raises:
        OptionError: ``--time-budget`` not a positive number of seconds.
    """
    from spacecraft_fdi.budget import Progress, TimeBudget, check_seconds, session

    total = check_seconds(args.time_budget, "--time-budget")
    return session(TimeBudget.interactive(total), progress=Progress(enabled=not args.quiet))
