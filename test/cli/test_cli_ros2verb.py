# SPDX-License-Identifier: Apache-2.0
"""``ros2 fdi ...``: the ros2cli verb entry point is declared, loads, and runs the same commands.

ros2cli itself is not on PyPI; these tests drive the verb the way ros2cli's
``add_subparsers_on_demand`` and ``main`` do (an extension instance per entry point of the
``ros2cli.command`` group, a subparser named after the entry point whose ``add_arguments`` the
extension fills, ``extension.main(parser=..., args=...)``), from the installed distribution's
metadata, which is what ros2cli reads.
"""

from __future__ import annotations

import argparse
import contextlib
import io
from importlib.metadata import entry_points

import pytest

from spacecraft_fdi import cli


def _verb():
    (ep,) = [ep for ep in entry_points(group="ros2cli.command") if ep.name == "fdi"]
    assert ep.value == "spacecraft_fdi.cli.ros2verb:FdiCommand"
    extension = ep.load()()
    extension.NAME = ep.name                        # what ros2cli's get_command_extensions does
    assert extension.EXTENSION_POINT_VERSION == "0.1"
    return extension


def _ros2(argv: list[str]) -> tuple[int, str, str]:
    """``ros2 ARGV`` as ros2cli's cli.main runs a command extension."""
    extension = _verb()
    parser = argparse.ArgumentParser(prog="ros2")
    sub = parser.add_subparsers(title="Commands", metavar="")
    sub.dest = " command"                           # ros2cli's collision-free dest
    command_parser = sub.add_parser(extension.NAME)
    command_parser.set_defaults(_command=extension)
    extension.add_arguments(command_parser, f"ros2 {extension.NAME}")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        args = parser.parse_args(argv)
        rc = args._command.main(parser=command_parser, args=args)
    return rc, out.getvalue(), err.getvalue()


def test_ros2_fdi_runs_the_same_command_as_spacecraft_fdi():
    rc, out, _err = _ros2(["fdi", "analyze", "--mode", "paper"])
    ref = io.StringIO()
    with contextlib.redirect_stdout(ref):
        assert cli.main(["analyze", "--mode", "paper"]) == 0
    assert rc == 0 and out == ref.getvalue() and "ARR8" in out


def test_ros2_fdi_errors_are_one_line_naming_the_verb(tmp_path):
    rc, _out, err = _ros2(["fdi", "analyze", str(tmp_path / "missing.yaml")])
    assert rc == 2
    assert err.startswith("ros2 fdi analyze: error: ") and err.count("\n") == 1, err


def test_ros2_fdi_without_a_subcommand_prints_its_help():
    rc, out, _err = _ros2(["fdi"])
    assert rc == 0 and "replay" in out and "analyze" in out


def test_every_subcommand_is_reachable_through_the_verb():
    extension = _verb()
    parser = argparse.ArgumentParser(prog="ros2 fdi")
    extension.add_arguments(parser, "ros2 fdi")
    for name in cli.SUBCOMMANDS:
        with pytest.raises(SystemExit) as exc, contextlib.redirect_stdout(io.StringIO()):
            parser.parse_args([name, "--help"])
        assert exc.value.code == 0, name
