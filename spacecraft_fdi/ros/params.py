# SPDX-License-Identifier: Apache-2.0
"""fdi_node parameters: one table of names, defaults, descriptors (ranges, units, when writable).

The settings of the core are not declared here: each is a field of
:class:`~spacecraft_fdi.contract.FdiConfig` declared once with its default, range, unit and doc
(``contract.setting``), and :func:`core_params` derives its :class:`ParamSpec` from that
declaration. Only the node's own parameters (files, QoS, log, timers) are declared in this
module. The table drives the node's ``declare_parameter`` calls, ``config/fdi.yaml``
(:func:`params_file_text`) and the docs/ros.md table (:func:`docs_table`); both files are
generated (``python -m spacecraft_fdi.ros.params --write``) and a test checks that they are up
to date. Values out of range or of the wrong type are refused by rclpy at declare time;
:func:`declare_all` turns that into one :class:`~spacecraft_fdi.errors.ConfigError` that names
the node, the parameter, the value given and the accepted range. ``sim_node`` has its own table
(:data:`spacecraft_fdi.ros.sim_node.PARAMS`) and passes it as ``specs``.

When a parameter can change (``ParamSpec.read_at``): ``start`` ones only at start (params file,
``-p``; read-only descriptors); ``configure`` ones while the lifecycle node is *unconfigured*
(read by ``on_configure``); ``activate`` ones while *unconfigured* or *inactive* (read by
``on_activate``); ``always`` ones in any state. fdi_node refuses a write in another state with
the reason (:func:`write_refusal`).

Unknown names are refused too (:func:`refuse_unknown`): rclpy keeps every ``-p`` / params-file
override for the node in ``Node._parameter_overrides`` whether or not it is ever declared, so a
misspelled ``-p log_pth:=x`` would otherwise run silently without a log. After
:func:`declare_all` (and rclpy's own ``use_sim_time`` and ``start_type_description_service``)
any override that names no declared parameter stops the node with
``unknown parameter 'log_pth' (did you mean 'log_path'?)`` (``difflib.get_close_matches``).
``qos_overrides.<topic>.<publisher|subscription>.<policy>`` are rclpy's QoS overrides: fdi_node
creates every subscription and publisher with ``QoSOverridingOptions.with_default_policies()``
(history, depth, reliability), so they are accepted when they name one of its topics and one of
those policies (:func:`qos_override_error`); anything else under ``qos_overrides.`` is refused.

Params files are keyed ``/**:`` (every node, any namespace), so one file applies to a node
started under any namespace or name; :func:`params_file_text` writes that key by default.

Example:
    >>> PARAMS["eval_rate_hz"].range
    (0.1, 1000.0)
    >>> PARAMS["eval_rate_hz"].read_at, PARAMS["autostart"].read_at
    ('configure', 'start')
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from spacecraft_fdi.contract import FdiConfig, Interface
from spacecraft_fdi.errors import ConfigError

READ_AT = ("start", "configure", "activate", "always")
"""When a node parameter is read, hence when it may be written (module docstring)."""

WRITABLE_IN = {"start": (), "configure": ("unconfigured",),
               "activate": ("unconfigured", "inactive"),
               "always": ("unconfigured", "inactive", "active")}
"""``read_at`` -> the lifecycle states in which a write is accepted."""


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter.

    Attributes:
        default: default value (its Python type fixes the ROS parameter type).
        description: one line, with the unit.
        range: inclusive (min, max) for numbers, or None.
        choices: the accepted values of a string parameter, or None (any).
        read_at: when the node reads it (:data:`READ_AT`): ``start`` parameters are read-only
            (params file / ``-p`` only); the others are writable in the states of
            :data:`WRITABLE_IN`.
        unit: the unit of a number ('' for flags, names and counts without one).
    """

    default: Any
    description: str
    range: tuple[float, float] | None = None
    choices: tuple[str, ...] | None = None
    read_at: str = "start"
    unit: str = ""

    def __post_init__(self) -> None:
        if self.read_at not in READ_AT:
            raise ConfigError(f"ParamSpec: read_at must be one of {', '.join(READ_AT)}, got "
                              f"{self.read_at!r}")

    @property
    def read_only(self) -> bool:
        """Only given at start (a read-only descriptor)."""
        return self.read_at == "start"


def core_params() -> dict[str, ParamSpec]:
    """The fdi_node parameters that are core settings, derived from their one declaration
    (:meth:`~spacecraft_fdi.contract.FdiConfig.settings`, those with ``node=True``); read at
    configure (:func:`~spacecraft_fdi.ros.fdi_node.make_config`).

    Example:
        >>> spec = core_params()["persistence_on"]
        >>> spec.default, spec.range, spec.description
        (3, (1, 100000), 'consecutive exceedances that set FAULT, ticks')
    """
    out: dict[str, ParamSpec] = {}
    for name, s in FdiConfig.settings().items():
        if not s.node:
            continue
        if s.low_open or s.default is None:   # rclpy ranges are closed; a value is needed
            raise ConfigError(f"FdiConfig setting '{name}': a node parameter needs a default "
                              f"and a closed range")
        out[name] = ParamSpec(s.default, s.description, s.range, choices=s.choices,
                              read_at="configure", unit=s.unit)
    return out


_NODE_HEAD: Mapping[str, ParamSpec] = {
    "autostart": ParamSpec(True, "configure and activate the managed (lifecycle) node at start; "
                           "false = stay unconfigured until a lifecycle manager (or "
                           "`ros2 lifecycle set`) drives the transitions"),
    "model": ParamSpec("", "model file (YAML); empty = the packaged model", read_at="configure"),
    "interface": ParamSpec("", "interface file (streams, topics, message fields, components); "
                           "empty = interfaces/NAME.yaml beside the model's models/NAME.yaml",
                           read_at="configure"),
    "selection": ParamSpec("", "ARR selection file; empty = the model's default "
                           "(packaged model: config/selection.yaml)", read_at="configure"),
    "thresholds": ParamSpec("", "residual thresholds file; empty = the model's default "
                            "(packaged model: config/thresholds.yaml)", read_at="configure"),
    "limits": ParamSpec("", "limits file overriding the interface's plausibility ranges and "
                        "monitor settings; empty = none", read_at="configure"),
    "qos_depth": ParamSpec(10, "input subscription history depth (KEEP_LAST; reliable inputs "
                           "use at least 5000, ros/qos.py), messages", (1, 10000),
                           read_at="activate", unit="messages"),
    "qos_reliability": ParamSpec("best_effort", "input subscriptions' reliability: best_effort "
                                 "(sensor-data QoS) or reliable (matches reliable publishers "
                                 "only)", choices=("best_effort", "reliable"),
                                 read_at="activate"),
}

_NODE_TAIL: Mapping[str, ParamSpec] = {
    "input_timeout_s": ParamSpec(0.5, "wall-clock input silence before the STALE check runs, "
                                 "s (guards fast simulations against CPU hiccups)",
                                 (0.001, 3600.0), read_at="always", unit="s"),
    "stale_check_period_s": ParamSpec(0.1, "wall-clock period of the input-silence check, s",
                                      (0.01, 60.0), read_at="activate", unit="s"),
    "diagnostics_period_s": ParamSpec(1.0, "/diagnostics at least this often (message time), "
                                      "and on every level change, s", (0.0, 3600.0),
                                      read_at="always", unit="s"),
    "log_path": ParamSpec("", "MCAP log of every input and output; empty = no log",
                          read_at="configure"),
    "log_overwrite": ParamSpec(False, "overwrite an existing log_path; false = log to the first "
                               "free STEM-<k>.mcap instead (said in the node's log)",
                               read_at="configure"),
    "log_split_size_mb": ParamSpec(0.0, "split the log past this size (a rosbag2 bag "
                                   "directory); 0 = one MCAP file, MiB",
                                   (0.0, 1.0e6), read_at="configure", unit="MiB"),
    "log_max_files": ParamSpec(0, "keep at most this many split files (oldest deleted); "
                               "0 = keep all", (0, 100000), read_at="configure"),
    "log_chunk_size_kb": ParamSpec(256, "MCAP chunk size: after SIGKILL the log is "
                                   "recoverable up to the last complete chunk, KiB",
                                   (1, 1048576), read_at="configure", unit="KiB"),
    "log_flush_period_s": ParamSpec(2.0, "also end an MCAP chunk after this much wall time, s",
                                    (0.01, 3600.0), read_at="configure", unit="s"),
    "log_compression": ParamSpec("zstd", "MCAP chunk compression: zstd, lz4 or none",
                                 choices=("zstd", "lz4", "none"), read_at="configure"),
    "log_queue_size": ParamSpec(100000, "messages queued for the log's writer thread; beyond "
                                "that a message is dropped and counted (log_dropped)",
                                (1, 10000000), read_at="configure"),
}

PARAMS: Mapping[str, ParamSpec] = {**_NODE_HEAD, **core_params(), **_NODE_TAIL}
"""fdi_node parameter name -> spec, in declaration order: the node's files and QoS, the core
settings (:func:`core_params`, from FdiConfig's declarations), the node's timers and log."""

NODE_ONLY: frozenset[str] = frozenset({*_NODE_HEAD, *_NODE_TAIL})
"""The fdi_node parameters declared here (not core settings)."""


def write_refusal(name: str, spec: ParamSpec, state: str) -> str | None:
    """Why a write of parameter ``name`` in lifecycle ``state`` is refused (``None``: it is
    accepted).

    Example:
        >>> write_refusal("eval_rate_hz", PARAMS["eval_rate_hz"], "active")
        "'eval_rate_hz' is read at configure: deactivate and cleanup first"
        >>> write_refusal("eval_rate_hz", PARAMS["eval_rate_hz"], "unconfigured") is None
        True
    """
    if state in WRITABLE_IN[spec.read_at]:
        return None
    if spec.read_at == "start":
        return f"'{name}' is read at start only (a params file or -p)"
    if state not in ("inactive", "active"):
        return f"'{name}' cannot be set while the node is {state}"
    if spec.read_at == "configure":
        steps = "deactivate and cleanup first" if state == "active" else "cleanup first"
    else:
        steps = "deactivate first"
    return f"'{name}' is read at {spec.read_at}: {steps}"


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
    constraints = []
    if spec.choices is not None:
        constraints.append("one of: " + ", ".join(spec.choices))
    if not spec.read_only:
        constraints.append(f"read at {spec.read_at}: writable while "
                           + " or ".join(WRITABLE_IN[spec.read_at]))
    desc.additional_constraints = "; ".join(constraints)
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
                   explain: Callable[[str], str | None] | None = None,
                   accept: Callable[[str], bool] | None = None) -> None:
    """Raise ConfigError if a parameter override (``-p``, params file) names no declared
    parameter of ``node``; call it after every parameter is declared. ``skip_prefix``:
    overrides under it are not judged (fdi_node passes ``topics.`` when its interface file
    could not be read: configure then fails on that file, naming it). ``explain``: a better
    reason for a name, if it has one (fdi_node: a ``topics.<stream>`` of a stream the
    interface does not have). ``accept``: a name that is valid though not declared (yet):
    fdi_node's ``qos_overrides.*`` of its topics, declared by rclpy when the entity is created.

    Example message: ``unknown parameter 'log_pth' (did you mean 'log_path'?)``.

    Raises:
        ConfigError: the first unknown name (sorted), with the nearest declared names.
    """
    import difflib

    overrides = getattr(node, "_parameter_overrides", {}) or {}
    unknown = sorted(name for name in overrides if not node.has_parameter(name)
                     and not (skip_prefix and name.startswith(skip_prefix))
                     and not (accept is not None and accept(name)))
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
        out[f"topics.{s.name}"] = ParamSpec(s.topic, f"input topic, {s.msgtype} ({what})",
                                            read_at="activate")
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


QOS_PREFIX = "qos_overrides."
QOS_POLICIES: Mapping[str, tuple[str, ...] | None] = {
    "history": ("keep_last", "keep_all", "system_default"),
    "depth": None,
    "reliability": ("reliable", "best_effort", "system_default"),
}
"""The policies fdi_node lets ``qos_overrides`` change
(``QoSOverridingOptions.with_default_policies()``) -> their accepted words (depth: an integer)."""


def qos_override_error(name: str, value: Any, *, subscriptions: Iterable[str],
                       publishers: Iterable[str]) -> str | None:
    """Why ``qos_overrides.<topic>.<subscription|publisher>.<policy>`` = ``value`` would not
    apply to a node with these (resolved) topics (``None``: it applies). rclpy would otherwise
    ignore a misspelled one, or fail at activate on a bad value.

    Example:
        >>> qos_override_error("qos_overrides./gyro.subscription.reliability", "reliable",
        ...                    subscriptions=["/gyro"], publishers=[]) is None
        True
        >>> qos_override_error("qos_overrides./gyro.publisher.depth", 5,
        ...                    subscriptions=["/gyro"], publishers=["/fdi/flags"])
        'fdi_node has no publisher on /gyro (publishers: /fdi/flags)'
    """
    parts = name[len(QOS_PREFIX):].split(".") if name.startswith(QOS_PREFIX) else []
    if len(parts) != 3:
        return ("expected qos_overrides.<topic>.<publisher|subscription>.<policy> "
                "(docs/ros.md, Parameters)")
    topic, entity, policy = parts
    topics = {"subscription": sorted(subscriptions), "publisher": sorted(publishers)}
    if entity not in topics:
        return f"'{entity}' is neither 'publisher' nor 'subscription'"
    if topic not in topics[entity]:
        return (f"fdi_node has no {entity} on {topic} ({entity}s: "
                f"{', '.join(topics[entity]) or 'none'})")
    if policy not in QOS_POLICIES:
        return (f"policy '{policy}' cannot be overridden (fdi_node allows "
                f"{', '.join(QOS_POLICIES)})")
    words = QOS_POLICIES[policy]
    if words is None:
        if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= 100000:
            return f"depth must be an integer in [0, 100000], got {value!r}"
    elif value not in words:
        return f"{policy} must be one of {', '.join(words)}, got {value!r}"
    return None


_TYPES = {bool: "bool", int: "int", float: "double", str: "string"}
_WRITABLE_WORDS = {"start": "no (start only)", "configure": "unconfigured",
                   "activate": "unconfigured, inactive", "always": "any state"}
"""docs/ros.md's words for :data:`WRITABLE_IN`."""


def _shown(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return f"`{value}`" if value else '`""`'
    return str(value)


def _shown_range(spec: ParamSpec) -> str:
    if spec.choices is not None:
        return ", ".join(spec.choices)
    if spec.range is None:
        return ""
    def num(x: float) -> str:
        if isinstance(x, int):
            return str(x)
        return f"{x:g}".replace("e+0", "e").replace("e+", "e")

    return " – ".join(num(x) for x in spec.range)


def docs_table(specs: Mapping[str, ParamSpec] | None = None) -> str:
    """The docs/ros.md parameter table (Markdown), generated from :data:`PARAMS`: name, type,
    default, range, when writable, meaning (the description; a core setting's is its
    FdiConfig declaration).

    Example:
        >>> docs_table().splitlines()[0]
        '| name | type | default | range | writable | meaning |'
    """
    rows = ["| name | type | default | range | writable | meaning |",
            "|---|---|---|---|---|---|"]
    for name, spec in (PARAMS if specs is None else specs).items():
        origin = "" if name in NODE_ONLY else " (core setting: `FdiConfig`)"
        rows.append(f"| `{name}` | {_TYPES[type(spec.default)]} | {_shown(spec.default)} | "
                    f"{_shown_range(spec)} | {_WRITABLE_WORDS[spec.read_at]} | "
                    f"{spec.description}{origin} |")
    return "\n".join(rows) + "\n"


PARAMS_FILE_HEAD = """\
# fdi_node parameters (ROS 2 params-file format):
#   ros2 run spacecraft_fdi fdi_node --ros-args --params-file config/fdi.yaml
# Every parameter, its unit, range and when it can be set: docs/ros.md (or `ros2 param describe
# /fdi_node NAME`). Keyed "/**" (any node name, any namespace): the file applies under
# -r __ns:=/sc1 too. An unknown (e.g. misspelled) parameter stops the node with exit code 2.
# GENERATED from the declarations (contract.FdiConfig, ros/params.py):
#   python -m spacecraft_fdi.ros.params --write
"""


def commented_params_file() -> str:
    """``config/fdi.yaml``: :func:`params_file_text` of the packaged interface's parameters,
    each line commented with its description (written by ``python -m
    spacecraft_fdi.ros.params --write``; a test checks that the shipped file is this)."""
    specs = node_params()
    lines = [line for line in params_file_text(specs=specs).splitlines()]
    out = []
    names = iter(specs)
    for line in lines:
        stripped = line.strip()
        if (line.startswith("    ") and not stripped.endswith(":")) or line.startswith("      "):
            name = next(names)
            out.append(f"{line}  # {specs[name].description}")
        elif stripped == "topics:":
            out.append(f"{line}  # one per stream of the interface (these: the probe's)")
        else:
            out.append(line)
    return PARAMS_FILE_HEAD + "\n".join(out) + "\n"


DOCS_BEGIN = "<!-- parameters table: generated by python -m spacecraft_fdi.ros.params --write -->"
DOCS_END = "<!-- end of the generated parameters table -->"


def docs_with_table(text: str) -> str:
    """docs/ros.md's text with the table between :data:`DOCS_BEGIN` and :data:`DOCS_END`
    replaced by :func:`docs_table`.

    Raises:
        ConfigError: the markers are missing.
    """
    if DOCS_BEGIN not in text or DOCS_END not in text:
        raise ConfigError(f"docs/ros.md: the markers {DOCS_BEGIN!r} and {DOCS_END!r} are "
                          f"missing")
    head, rest = text.split(DOCS_BEGIN, 1)
    _old, tail = rest.split(DOCS_END, 1)
    return f"{head}{DOCS_BEGIN}\n{docs_table()}{DOCS_END}{tail}"


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m spacecraft_fdi.ros.params [--write | --check] [ROOT]``: regenerate (or check)
    config/fdi.yaml and the docs/ros.md parameter table from the declarations."""
    import argparse
    from pathlib import Path

    p = argparse.ArgumentParser(prog="python -m spacecraft_fdi.ros.params")
    p.add_argument("--write", action="store_true", help="rewrite the files")
    p.add_argument("root", nargs="?", default=str(Path(__file__).resolve().parents[2]))
    args = p.parse_args(argv)
    root = Path(args.root)
    targets = {root / "config" / "fdi.yaml": commented_params_file(),
               root / "docs" / "ros.md": docs_with_table(
                   (root / "docs" / "ros.md").read_text(encoding="utf-8"))}
    stale = [path for path, text in targets.items()
             if path.read_text(encoding="utf-8") != text]
    if args.write:
        for path in stale:
            path.write_text(targets[path], encoding="utf-8")
            print(f"wrote {path}")
        return 0
    for path in stale:
        print(f"{path}: out of date (python -m spacecraft_fdi.ros.params --write)")
    return 1 if stale else 0


if __name__ == "__main__":
    import sys

    sys.exit(main())
