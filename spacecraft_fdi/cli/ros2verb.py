# SPDX-License-Identifier: Apache-2.0
"""``ros2 fdi ...``: the ``spacecraft-fdi`` commands as a ros2cli verb.

After ``colcon build`` and ``source install/setup.bash`` an ament_python package's console
scripts land in ``install/lib/spacecraft_fdi/`` (where ``ros2 run`` looks), not on ``PATH``: the
bare ``spacecraft-fdi`` of the README is then ``ros2 run spacecraft_fdi spacecraft-fdi``. The
ROS way to give a package a command is a ros2cli verb, the way ros2bag adds ``ros2 bag``: an
entry point in the ``ros2cli.command`` group (setup.py) naming a ``CommandExtension`` class.
:class:`FdiCommand` is that class: ``ros2 fdi analyze``, ``ros2 fdi replay BAG``... take exactly
the arguments of ``spacecraft-fdi analyze``, ``spacecraft-fdi replay BAG``... and run the same
code (:func:`spacecraft_fdi.cli.add_arguments`, :func:`spacecraft_fdi.cli.dispatch`); errors
read ``ros2 fdi CMD: error: ...``, exit code 2.

ros2cli is imported only if it is installed (a ROS install; it is not on PyPI): the class
subclasses ``ros2cli.command.CommandExtension`` there and is a plain class with the same
interface otherwise, so the venv and the tests can load the entry point too.

Example:
    >>> import argparse
    >>> verb = FdiCommand()
    >>> parser = argparse.ArgumentParser(prog="ros2 fdi")
    >>> verb.add_arguments(parser, "ros2 fdi")
    >>> parser.parse_args(["analyze", "--mode", "paper"]).command
    'analyze'
"""

from __future__ import annotations

import argparse
from typing import Any

from spacecraft_fdi import cli

try:  # a ROS install: be a real ros2cli extension (its plugin-system version check runs)
    from ros2cli.command import CommandExtension as _Base  # type: ignore[import-not-found]
except ImportError:  # the venv (no ros2cli on PyPI): the same interface, duck-typed
    _Base = object


class FdiCommand(_Base):  # type: ignore[misc]
    """Fault detection and isolation: analyze, select, simulate, replay, report, campaign..."""

    NAME: str | None = None
    EXTENSION_POINT_VERSION = "0.1"

    def add_arguments(self, parser: argparse.ArgumentParser, cli_name: str, *,
                      argv: Any = None) -> None:
        """Add the ``spacecraft-fdi`` subcommands to ros2cli's parser for ``ros2 fdi``."""
        cli.add_arguments(parser)

    def main(self, *, parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
        """Run the subcommand; the exit code of ``spacecraft-fdi`` with the same arguments."""
        return cli.dispatch(parser, args, prog="ros2 fdi")
