# SPDX-License-Identifier: Apache-2.0
"""The ``spacecraft-fdi`` command line: one subcommand per module in this package.

Each subcommand module defines ``register(subparsers)``, which adds its parser and sets
``func`` (called with the parsed arguments, returning an exit code). Modules import their heavy
dependencies inside ``func`` so that ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from collections.abc import Sequence
from typing import NoReturn

from spacecraft_fdi import gcpolicy
from spacecraft_fdi.cli._io import check_finite_options
from spacecraft_fdi.errors import FdiError
from spacecraft_fdi.resources import package_version

SUBCOMMANDS: tuple[str, ...] = (
    "analyze",
    "interface",
    "select",
    "sensors",
    "residuals",
    "simulate",
    "calibrate",
    "replay",
    "report",
    "campaign",
)
"""Subcommand modules, in the order ``--help`` lists them."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, ``spacecraft-fdi CMD: error: ...``, exit 2
    (argparse's own first prints the usage); a range refused by a ``type=`` function of
    :mod:`spacecraft_fdi.cli._types` reads ``--on must be an integer in [1, 100000] ...``."""

    def error(self, message: str) -> NoReturn:
        m = re.fullmatch(r"argument ([^:]+): (must .*)", message, flags=re.DOTALL)
        if m is not None:
            message = f"{m.group(1).split('/')[-1]} {m.group(2)}"
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n"
                  if m is None else f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every available subcommand registered."""
    parser = _Parser(
        prog="spacecraft-fdi",
        description="Fault detection and isolation for a deep-space spacecraft: analyse a model, "
        "select ARRs, simulate faults, replay recorded MCAP bags, write a report.",
    )
    add_arguments(parser)
    return parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--version``, ``--debug`` and every subcommand to ``parser``.

    Shared by ``spacecraft-fdi`` and the ``ros2 fdi`` verb (:mod:`spacecraft_fdi.cli.ros2verb`).
    """
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"spacecraft_fdi.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"spacecraft_fdi.cli.{name}":
                continue  # not written yet
            raise
        module.register(sub)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit code (2 for bad input)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:   # --help and --version: 0, raised as argparse does
        if exc.code == 2:
            return 2            # bad option: one line on stderr (_Parser.error)
        raise
    return dispatch(parser, args)


def dispatch(parser: argparse.ArgumentParser, args: argparse.Namespace, *,
             prog: str = "spacecraft-fdi") -> int:
    """Run the subcommand ``args`` selected; errors are one line ``PROG CMD: error: ...``."""
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        gcpolicy.apply()        # the process is the package's own (gcpolicy.py)
        check_finite_options(args)
        code = int(args.func(args) or 0)
        _flush_stdout()
        return code
    except FdiError as exc:
        if args.debug:
            raise
        print(f"{prog} {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        # Writers name their path themselves (FdiError above); this is the net for the tables
        # printed to a stdout that cannot take them (``> /dev/full``) and any other site.
        if args.debug:
            raise
        where = exc.filename if exc.filename is not None else "<stdout>"
        print(f"{prog} {args.command}: error: {where}: cannot write: "
              f"{exc.strerror or exc}", file=sys.stderr)
        _discard_stdout()
        return 2
    except KeyboardInterrupt:
        return 130


def _flush_stdout() -> None:
    try:
        sys.stdout.flush()
    except OSError:
        _discard_stdout()
        raise


def _discard_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's exit flush does not print a traceback."""
    try:
        sys.stdout = open(os.devnull, "w", encoding="utf-8")  # lives until exit
    except OSError:
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
