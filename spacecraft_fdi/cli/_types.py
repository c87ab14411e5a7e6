# SPDX-License-Identifier: Apache-2.0
"""argparse ``type=`` functions for the numeric options: every number is checked against a range.

Python integers are unbounded and ``float()`` takes ``1e300``: an option such as
``replay --on 99999999999999999999`` or ``--max-time-jump 1e300`` used to reach a native
kernel or an integer conversion and end in a traceback. Each numeric option of the command
line is parsed by :func:`int_in` or :func:`float_in`, which refuse a value outside the
option's range with one line stating the bound broken and the range (``--on must be <=
100000 (an integer in [1, 100000], ticks), got 99999999999999999999``), exit code 2. An
option that sets a core setting takes the range, unit and help of the setting's one
declaration (:func:`setting_type`, :func:`setting_help`, from
:meth:`spacecraft_fdi.contract.FdiConfig.settings`), the ones fdi_node's parameter of that name
is declared with too, so ``replay --rate 5000`` is refused as the node refuses
``eval_rate_hz:=5000.0``.

Example:
    >>> on = setting_type("persistence_on")
    >>> on("5")
    5
    >>> on("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be >= 1 (an integer in [1, 100000], ticks), got 0
    >>> float_in(0.0, 10.0, low_open=True, unit="s")("nan")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be a finite number, got nan
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from spacecraft_fdi.contract import MAX_SEED, FdiConfig

__all__ = ["MAX_SEED", "MAX_WORKERS", "float_in", "int_in", "node_range", "seed", "setting_help",
           "setting_type"]

MAX_WORKERS = 1024
"""Largest ``--workers`` (worker processes of report and campaign)."""


def _show(x: float) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def int_in(low: int, high: int, *, unit: str = "") -> Callable[[str], int]:
    """An argparse type: an integer in ``[low, high]``."""
    what = f"an integer in [{low}, {high}]" + (f", {unit}" if unit else "")

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low} ({what}), got {text}")
        if value > high:
            raise argparse.ArgumentTypeError(f"must be <= {high} ({what}), got {text}")
        return value

    parse.__name__ = "integer"
    return parse


def float_in(low: float, high: float, *, low_open: bool = False,
             unit: str = "") -> Callable[[str], float]:
    """An argparse type: a finite number in ``[low, high]`` (``(low, high]`` if ``low_open``)."""
    lo, hi = _show(float(low)), _show(float(high))
    what = f"a number in {'(' if low_open else '['}{lo}, {hi}]" + (f", {unit}" if unit else "")

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {value}")
        if value < low or (low_open and value == low):
            sign = ">" if low_open else ">="
            raise argparse.ArgumentTypeError(f"must be {sign} {lo} ({what}), got {text}")
        if value > high:
            raise argparse.ArgumentTypeError(f"must be <= {hi} ({what}), got {text}")
        return value

    parse.__name__ = "number"
    return parse


def setting_type(name: str) -> Callable[[str], float] | Callable[[str], int]:
    """The argparse type of an option that sets core setting ``name``: the range and unit of
    its one declaration (:meth:`spacecraft_fdi.contract.FdiConfig.settings`), the same that
    fdi_node's parameter of that name is declared with (ros/params.core_params)."""
    spec = FdiConfig.settings()[name]
    assert spec.range is not None and spec.kind in (int, float), name
    low, high = spec.range
    parse: Callable[[str], float] | Callable[[str], int]
    if spec.kind is int:
        parse = int_in(int(low), int(high), unit=spec.unit)
    else:
        parse = float_in(float(low), float(high), low_open=spec.low_open, unit=spec.unit)
    parse.setting = name  # type: ignore[union-attr]  # test/project/test_settings.py reads it
    return parse


node_range = setting_type
"""The former name of :func:`setting_type`."""


def setting_help(name: str, fallback: str | None = None) -> str:
    """``--help`` text of an option that sets core setting ``name``: its declared doc and
    default with the unit (``fallback``: what a ``None`` default means).

    Example:
        >>> setting_help("eval_rate_hz")
        'evaluation clock rate of the residuals (default 10 Hz)'
    """
    spec = FdiConfig.settings()[name]
    if spec.default is None:
        return f"{spec.doc.split(';')[0]} (default: {fallback or 'none'})"
    if spec.kind is bool:
        return spec.doc
    shown = f"{spec.default:g}" if isinstance(spec.default, float) else str(spec.default)
    unit = f" {spec.unit}" if spec.unit and spec.kind is float else ""
    return f"{spec.doc} (default {shown}{unit})"


seed = int_in(0, MAX_SEED)
"""A noise or solver seed: an integer in ``[0, 2**63 - 1]`` (what numpy's ``SeedSequence``
takes and what an int64 column of a results table holds)."""
