# SPDX-License-Identifier: Apache-2.0
"""Output and option helpers shared by the subcommands.

Every writer turns an ``OSError`` at its write site (full disk, missing directory, permission)
into a one-line :class:`~spacecraft_fdi.errors.FdiError` naming the path: :func:`write_json`
here, the selection, thresholds, report and MCAP writers in their subcommands.
:func:`check_finite_options` refuses ``inf``/``nan`` given to any numeric option (argparse's
``float`` accepts them).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from spacecraft_fdi.errors import ConfigError


def write_json(dest: str, doc: Any) -> Path | None:
    """Write ``doc`` as indented JSON to ``dest`` (``-`` = stdout; parent dirs are created).

    Returns the path written, or ``None`` for stdout.

    Raises:
        ConfigError: the file cannot be written (the message names it).
    """
    text = json.dumps(doc, indent=2) + "\n"
    if dest == "-":
        try:
            sys.stdout.write(text)
            sys.stdout.flush()
        except OSError as exc:
            raise ConfigError(f"<stdout>: cannot write JSON: {exc.strerror or exc}") from None
        return None
    path = Path(dest)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write JSON: {exc.strerror or exc}") from None
    return path


def check_finite_options(args: argparse.Namespace) -> None:
    """Refuse a parsed numeric option (or list of them) that is infinite or NaN.

    Raises:
        ConfigError: names the option, e.g. ``--rate must be a finite number, got inf``.
    """
    for dest, value in vars(args).items():
        values = value if isinstance(value, (list, tuple)) else [value]
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                option = "--" + dest.replace("_", "-")
                raise ConfigError(f"{option} must be a finite number, got {v}")
