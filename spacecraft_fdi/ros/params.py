# SPDX-License-Identifier: Apache-2.0
"""fdi_node parameters: one table of names, defaults, descriptors (ranges, units, read-only).

The table drives the node's ``declare_parameter`` calls, the params file ``config/fdi.yaml``
check and the docs. Values out of range or of the wrong type are refused by rclpy at declare
time; :func:`declare_all` turns that into one :class:`~spacecraft_fdi.errors.ConfigError` that
names the node, the parameter, the value given and the accepted range. ``sim_node`` has its own
table (:data:`spacecraft_fdi.ros.sim_node.PARAMS`) and passes it as ``specs``.

Unknown names are refused too (:func:`refuse_unknown`): rclpy keeps every ``-p`` / params-file
override for the node in ``Node._parameter_overrides`` whether or not it is ever declared, so a
misspelled ``-p log_pth:=x`` would otherwise run silently without a log. After
:func:`declare_all` (and rclpy's own ``use_sim_time`` and ``start_type_description_service``)
any override that names no declared parameter stops the node with
``unknown parameter 'log_pth' (did you mean 'log_path'?)`` (``difflib.get_close_matches``).
``qos_overrides.*`` are refused as well: the nodes do not enable rclpy's QoS overriding, so
they would be ignored.

Params files are keyed ``/**:`` (every node, any namespace), so one file applies to a node
started under any namespace or name; :func:`params_file_text` writes that key by default.

Example:
    >>> PARAMS["eval_rate_hz"].range
    (0.1, 1000.0)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from spacecraft_fdi.contract import Interface
from spacecraft_fdi.errors import ConfigError


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter.

    Attributes:
        default: default value (its Python type fixes the ROS parameter type).
        description: one line, with the unit.
        range: inclusive (min, max) for numbers, or None.
        read_only: cannot change after start (only via a params file / --ros-args -p).
        choices: the accepted values of a string parameter, or None (any).
    """

    default: Any
    description: str
    range: tuple[float, float] | None = None
    read_only: bool = True
    choices: tuple[str, ...] | None = None


PARAMS: Mapping[str, ParamSpec] = {
    "autostart": ParamSpec(True, "configure and activate the managed (lifecycle) node at start; "
                           "false = stay unconfigured until a lifecycle manager (or "
                           "`ros2 lifecycle set`) drives the transitions"),
    "model": ParamSpec("", "model file (YAML); empty = the packaged model"),
    "interface": ParamSpec("", "interface file (streams, topics, message fields, components); "
                           "empty = interfaces/NAME.yaml beside the model's models/NAME.yaml"),
    "selection": ParamSpec("", "ARR selection file; empty = the model's default "
                           "(packaged model: config/selection.yaml)"),
    "thresholds": ParamSpec("", "residual thresholds file; empty = the model's default "
                            "(packaged model: config/thresholds.yaml)"),
    "limits": ParamSpec("", "limits file overriding the interface's plausibility ranges and "
                        "monitor settings; empty = none"),
    "qos_depth": ParamSpec(10, "input subscription history depth (KEEP_LAST), messages",
                           (1, 10000)),
    "qos_reliability": ParamSpec("best_effort", "input subscriptions' reliability: best_effort "
                                 "(sensor-data QoS) or reliable (matches reliable publishers "
                                 "only)", choices=("best_effort", "reliable")),
    "eval_rate_hz": ParamSpec(10.0, "evaluation clock rate of the residuals, Hz", (0.1, 1000.0)),
    "max_staleness_s": ParamSpec(0.5, "a stream older than this (message time) is STALE, s",
                                 (0.001, 3600.0)),
    "input_timeout_s": ParamSpec(0.5, "wall-clock input silence before the STALE check runs, "
                                 "s (guards fast simulations against CPU hiccups)",
                                 (0.001, 3600.0)),
    "persistence_on": ParamSpec(3, "consecutive exceedances that set FAULT, ticks", (1, 100000)),
    "persistence_off": ParamSpec(10, "consecutive in-bound ticks that clear FAULT, ticks",
                                 (1, 100000)),
    "latch": ParamSpec(False, "keep FAULT once set (until restart)"),
    "max_time_jump_s": ParamSpec(10.0, "a sample this far ahead of/behind the other streams' "
                                 "clock is quarantined; a jump most streams share starts a new "
                                 "segment, s", (0.01, 86400.0)),
    "episode_reset_s": ParamSpec(3600.0, "an alarm episode ends after this long with nothing "
                                 "firing (message time), s", (0.0, 1.0e7)),
    "max_diagnosis_cardinality": ParamSpec(2, "largest multiple-fault diagnosis, faults",
                                           (1, 8)),
    "late_confirm_s": ParamSpec(120.0, "sequential-only evidence the best diagnosis does not "
                                "explain joins an open episode after persisting this long, s",
                                (0.0, 1.0e6)),
    "sequential_tests": ParamSpec(True, "run the calibrated block CUSUM and long-horizon tests"),
    "monitors": ParamSpec(True, "run the calibrated signal-level channel monitors"),
    "estimates": ParamSpec(True, "estimate the size and shape of the diagnosed faults"),
    "adaptive_thresholds": ParamSpec(True, "widen nonlinear residuals' thresholds by their "
                                     "filtering bound"),
    "stale_check_period_s": ParamSpec(0.1, "wall-clock period of the input-silence check, s",
                                      (0.01, 60.0)),
    "diagnostics_period_s": ParamSpec(1.0, "/diagnostics at least this often (message time), "
                                      "and on every level change, s", (0.0, 3600.0),
                                      read_only=False),
    "log_path": ParamSpec("", "MCAP log of every input and output; empty = no log"),
    "log_overwrite": ParamSpec(False, "overwrite an existing log_path; false = log to the first "
                               "free STEM-<k>.mcap instead (said in the node's log)"),
    "log_split_size_mb": ParamSpec(0.0, "split the log past this size, MiB (a rosbag2 bag "
                                   "directory); 0 = one MCAP file",
                                   (0.0, 1.0e6)),
    "log_max_files": ParamSpec(0, "keep at most this many split files (oldest deleted); "
                               "0 = keep all", (0, 100000)),
    "log_chunk_size_kb": ParamSpec(256, "MCAP chunk size, KiB: after SIGKILL the log is "
                                   "recoverable up to the last complete chunk", (1, 1048576)),
    "log_flush_period_s": ParamSpec(2.0, "also end an MCAP chunk after this much wall time, s",
                                    (0.01, 3600.0)),
    "log_compression": ParamSpec("zstd", "MCAP chunk compression: zstd, lz4 or none",
                                 choices=("zstd", "lz4", "none")),
    "log_queue_size": ParamSpec(100000, "messages queued for the log's writer thread; beyond "
                                "that a message is dropped and counted (log_dropped)",
                                (1, 10000000)),
}
"""fdi_node parameter name -> spec, in declaration order."""

CHOICES: Mapping[str, tuple[str, ...]] = {name: spec.choices for name, spec in PARAMS.items()
                                          if spec.choices is not None}
"""fdi_node string parameters with a fixed set of values."""


def descriptor(name: str, spec: ParamSpec) -> Any:
    """Return the rcl_interfaces ParameterDescriptor of one parameter."""
    from rcl_interfaces.msg import (
        FloatingPointRange,
        IntegerRange,
        ParameterDescriptor,
        ParameterType,
    )

    kinds = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
             float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
    desc = ParameterDescriptor(name=name, type=kinds[type(spec.default)],
                               description=spec.description, read_only=spec.read_only)
    if spec.choices is not None:
        desc.additional_constraints = "one of: " + ", ".join(spec.choices)
    if spec.range is not None:
        low, high = spec.range
        if isinstance(spec.default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                            to_value=float(high), step=0.0)]
        else:
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    return desc


def check_value(name: str, value: Any, *, specs: Mapping[str, ParamSpec] = PARAMS,
                owner: str = "fdi_node") -> None:
    """Raise ConfigError if ``value`` is not acceptable for parameter ``name`` of ``owner``.

    Raises:
        KeyError: ``name`` is not in ``specs``.
        ConfigError: wrong type, out of range, not one of the choices, empty topic name.
    """
    spec = specs[name]
    kind = type(spec.default)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise ConfigError(f"{owner} parameter '{name}': expected {kind.__name__}, got "
                          f"{type(value).__name__} {value!r}"
                          + (" (write e.g. 10.0, not 10)" if kind is float else ""))
    if spec.range is not None and not spec.range[0] <= value <= spec.range[1]:
        raise ConfigError(f"{owner} parameter '{name}' = {value!r} is out of range "
                          f"[{spec.range[0]}, {spec.range[1]}] ({spec.description})")
    if spec.choices is not None and value not in spec.choices:
        raise ConfigError(f"{owner} parameter '{name}' = {value!r}: must be one of "
                          f"{', '.join(spec.choices)}")
    if name.startswith("topics.") and not (isinstance(value, str) and value.strip()):
        raise ConfigError(f"{owner} parameter '{name}': empty topic name")
    if name.startswith("topics."):
        from spacecraft_fdi.interface.rosnames import topic_name_error

        rule = topic_name_error(value)
        if rule is not None:
            raise ConfigError(f"{owner} parameter '{name}' = {value!r}: not a valid ROS topic "
                              f"name: {rule}")


def refuse_unknown(node: Any, *, skip_prefix: str | None = None,
                   explain: Callable[[str], str | None] | None = None) -> None:
    """Raise ConfigError if a parameter override (``-p``, params file) names no declared
    parameter of ``node``; call it after every parameter is declared. ``skip_prefix``:
    overrides under it are not judged (fdi_node passes ``topics.`` when its interface file
    could not be read: configure then fails on that file, naming it). ``explain``: a better
    reason for a name, if it has one (fdi_node: a ``topics.<stream>`` of a stream the
    interface does not have).

    Example message: ``unknown parameter 'log_pth' (did you mean 'log_path'?)``.

    Raises:
        ConfigError: the first unknown name (sorted), with the nearest declared names.
    """
    import difflib

    overrides = getattr(node, "_parameter_overrides", {}) or {}
    unknown = sorted(name for name in overrides if not node.has_parameter(name)
                     and not (skip_prefix and name.startswith(skip_prefix)))
    if not unknown:
        return
    name = unknown[0]
    more = f"; {len(unknown) - 1} more unknown: {', '.join(unknown[1:])}" if len(unknown) > 1 \
        else ""
    reason = explain(name) if explain is not None else None
    if reason is not None:
        raise ConfigError(f"unknown parameter '{name}': {reason}{more}")
    declared = sorted(node._parameters) if hasattr(node, "_parameters") else []
    close = difflib.get_close_matches(name, declared, n=1, cutoff=0.6)
    hint = f" (did you mean '{close[0]}'?)" if close else \
        f" (parameters: see `ros2 param list /{node.get_name()}` or docs/ros.md)"
    raise ConfigError(f"unknown parameter '{name}'{hint}{more}")


def topic_params(interface: Interface) -> dict[str, ParamSpec]:
    """The ``topics.<stream>`` parameters of an interface: one per input stream, defaulting
    to the interface's topic (declared once the ``model``/``interface`` parameters are read).

    Example:
        >>> from spacecraft_fdi.interface import load_interface
        >>> spec = topic_params(load_interface())["topics.uv_sensor"]
        >>> spec.default, spec.description
        ('/uv_sensor', 'input topic, geometry_msgs/msg/Vector3Stamped (phi_u, theta_u: rad)')
    """
    out = {}
    for s in interface.streams:
        units = sorted({c.unit for c in s.channels if c.unit})
        what = ", ".join(s.signals) + (f": {', '.join(units)}" if units else "")
        out[f"topics.{s.name}"] = ParamSpec(s.topic, f"input topic, {s.msgtype} ({what})")
    return out


def declare_all(node: Any, specs: Mapping[str, ParamSpec] = PARAMS) -> dict[str, Any]:
    """Declare every parameter of ``specs`` on ``node``; return name -> value (checked).

    Messages name the node (``node.get_name()``), e.g.
    ``sim_node parameter 'real_time_factor' = 0.0 out of range [0.001, 10000.0] (...)``.

    Raises:
        ConfigError: a value from a params file or ``-p`` is of the wrong type or out of range.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    owner = node.get_name()
    values: dict[str, Any] = {}
    for name, spec in specs.items():
        try:
            param = node.declare_parameter(name, spec.default, descriptor(name, spec))
        except InvalidParameterTypeException as exc:
            hint = " (write e.g. 10.0, not 10)" if isinstance(spec.default, float) else ""
            given = getattr(node, "_parameter_overrides", {}).get(name)
            shown = f", got {given.value!r}" if given is not None else ""
            raise ConfigError(f"{owner} parameter '{name}': wrong type, expected "
                              f"{type(spec.default).__name__}{shown}{hint} "
                              f"({spec.description})") from exc
        except InvalidParameterValueException as exc:
            given = getattr(node, "_parameter_overrides", {}).get(name)
            shown = f" = {given.value!r}" if given is not None else ""
            rng = f" out of range [{spec.range[0]}, {spec.range[1]}]" if spec.range else ""
            raise ConfigError(f"{owner} parameter '{name}'{shown}{rng} "
                              f"({spec.description})") from exc
        value = param.value
        if isinstance(spec.default, float) and isinstance(value, int):
            value = float(value)
        check_value(name, value, specs=specs, owner=owner)
        values[name] = value
    return values


def node_params(interface: Interface | None = None) -> dict[str, ParamSpec]:
    """Every fdi_node parameter for an interface (default the packaged probe's): the static
    :data:`PARAMS` and the interface's :func:`topic_params`."""
    if interface is None:
        from spacecraft_fdi.interface import packaged_interface

        interface = packaged_interface()
    return {**PARAMS, **topic_params(interface)}


def params_file_text(values: Mapping[str, Any] | None = None, *,
                     specs: Mapping[str, ParamSpec] | None = None,
                     node_name: str = "/**") -> str:
    """Return a ROS params-file YAML (``/**: ros__parameters: ...``, i.e. any node in any
    namespace; or ``node_name``): the defaults of ``specs`` (default :func:`node_params` of
    the packaged interface) updated with ``values``; dotted names (``topics.gyro``) become
    nested maps.

    Example:
        >>> params_file_text({"eval_rate_hz": 20.0}).splitlines()[:3]
        ['/**:', '  ros__parameters:', '    autostart: true']
    """
    import yaml

    if specs is None:
        specs = node_params()
    merged = {name: spec.default for name, spec in specs.items()}
    merged.update(values or {})
    nested: dict[str, Any] = {}
    for name, value in merged.items():
        head, _, tail = name.partition(".")
        if tail:
            nested.setdefault(head, {})[tail] = value
        else:
            nested[name] = value
    text: str = yaml.safe_dump({node_name: {"ros__parameters": nested}}, sort_keys=False)
    return text
