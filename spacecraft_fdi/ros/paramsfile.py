# SPDX-License-Identifier: Apache-2.0
"""The ROS command line's ``--params-file`` files, checked before ``rclpy.init``.

rcl parses params files itself (in C): a non-UTF-8 byte ends ``rclpy.init`` in a traceback and
a duplicate key keeps the last value silently. Both nodes call :func:`check_params_files` on
``sys.argv`` first, so those files get the same one-line errors as every other file the
package reads (``model.loader.read_yaml``), and a ``topics.<stream>`` value that is not a
valid ROS topic name is refused naming the file, line and parameter. ROS command-line
parsing belongs to the ROS adapter; this module itself imports no ROS package.

Example:
    >>> check_params_files(["fdi_node", "--params-file", "ignored-outside-ros-args"])
    []
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.interface.rosnames import topic_name_error
from spacecraft_fdi.model.loader import LINE_KEY, read_yaml


def check_params_files(argv: Sequence[str], *, error: type[Exception] = ConfigError) -> list[Path]:
    """Read every ``--params-file PATH`` of a ROS command line with :func:`read_yaml`.

    rcl parses params files itself (in C): a non-UTF-8 byte ends ``rclpy.init`` in a traceback
    and a duplicate key keeps the last value silently. A node calls this on ``sys.argv`` before
    ``rclpy.init`` so those files get the same one-line errors as every other file (ROS-free:
    it only scans the arguments after ``--ros-args``, up to ``--``). Returns the paths checked.
    """
    paths: list[Path] = []
    in_ros = False
    args = list(argv)
    for i, arg in enumerate(args):
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and arg == "--params-file" and i + 1 < len(args):
            paths.append(Path(args[i + 1]))
        elif in_ros and arg.startswith("--params-file="):
            paths.append(Path(arg.split("=", 1)[1]))
    for path in paths:
        _check_topic_params(path, read_yaml(path, error=error), error)
    return paths


def _check_topic_params(path: Path, doc: Any, error: type[Exception]) -> None:
    """Refuse a ``topics.<stream>`` value of a params file that is not a valid ROS topic name
    (rclpy would raise inside ``create_subscription``), naming the file, line and parameter."""
    if not isinstance(doc, dict):
        return
    for node, body in doc.items():
        params = body.get("ros__parameters") if isinstance(body, dict) else None
        if node == LINE_KEY or not isinstance(params, dict):
            continue
        found: list[tuple[str, Any, Any]] = []
        for key, value in params.items():
            if key == "topics" and isinstance(value, dict):
                found += [(f"topics.{k}", v, value.get(LINE_KEY, "?"))
                          for k, v in value.items() if k != LINE_KEY]
            elif isinstance(key, str) and key.startswith("topics."):
                found.append((key, value, params.get(LINE_KEY, "?")))
        for name, value, line in found:
            rule = topic_name_error(value)
            if rule is not None:
                raise error(f"{path}:{line}: {node}: parameter '{name}' = {value!r}: not a "
                            f"valid ROS topic name: {rule}")
