# SPDX-License-Identifier: Apache-2.0
"""Loading and validating interface files (format: ``docs/interface-format.md``).

An interface file says, for one model, which topics and message fields carry its measured and
input signals, and which components (units that can fail) it has. It is checked on its own
(names, types, field paths against the message layouts of ``msgtypes.py``) and against the
model (:func:`check_against_model`): every error is one line naming the file, the stream or
component and the field.

Example:
    >>> iface = load_interface()
    >>> [s.name for s in iface.streams]
    ['gyro', 'uv_sensor', 'wheels', 'torque_cmd']
    >>> iface.stream("wheels").channels[0].path.text
    'velocity[wheel1]'
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Any

from spacecraft_fdi.contract import (
    MAX_FAILURE_RATE_PER_H,
    Channel,
    Component,
    Interface,
    StampSource,
    Stream,
)
from spacecraft_fdi.errors import InterfaceError
from spacecraft_fdi.interface.fieldpath import check_path, parse_path
from spacecraft_fdi.interface.msgtypes import has_header, unsupported_reason
from spacecraft_fdi.interface.rosnames import topic_name_error
from spacecraft_fdi.model.loader import read_yaml, strip_lines
from spacecraft_fdi.model.model import Model

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_TOPIC = re.compile(r"^~?/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$")
_TOP_KEYS = {"name", "model", "description", "streams", "components"}
_STREAM_KEYS = {"topic", "type", "rate_hz", "frame_id", "stamp", "fields", "constants"}
_FIELD_KEYS = {"path", "unit", "range", "monitor"}
_COMP_KEYS = {"fault", "signal", "hardware_id", "fault_types", "failure_rate"}
FAULT_TYPES: tuple[str, ...] = ("bias", "drift", "step", "intermittent", "scale", "stuck",
                                "noise", "dropout", "saturation", "friction")
"""Fault shapes a component may list under ``fault_types``."""
MONITOR_KEYS: tuple[str, ...] = ("lsb", "noise_sigma", "frozen_samples", "noise_window",
                                 "noise_pfa", "rail", "repeat", "flat_samples", "flat_fraction",
                                 "noise_clip")
"""Monitor settings a channel may override (``detection/monitors.ChannelSettings``; its
``range`` is the channel's ``range``)."""


@lru_cache(maxsize=1)
def packaged_interface() -> Interface:
    """The packaged probe's interface, loaded once (what the probe's simulator, campaigns and
    the nodes use by default)."""
    return load_interface()


def interface_path_for(model_path: str | Path) -> Path:
    """The interface file beside a model file: ``X/models/NAME.yaml`` ->
    ``X/interfaces/NAME.yaml`` (else ``interfaces/NAME.yaml`` in the model's directory)."""
    model_path = Path(model_path)
    if model_path.parent.name == "models":
        return model_path.parent.parent / "interfaces" / model_path.name
    return model_path.parent / "interfaces" / model_path.name


def load_interface(path: str | Path | None = None, *, model: Model | None = None) -> Interface:
    """Read and check an interface file (default: the packaged probe's).

    Args:
        path: The file.
        model: When given, also :func:`check_against_model`.

    Raises:
        InterfaceError: unreadable file, unknown key, bad name, topic, type or field path, two
            streams for one signal... (the message names the file, stream and field).
    """
    if path is None:
        from spacecraft_fdi.resources import config_path

        path = config_path("interfaces", "deep_space_probe.yaml")
    file = Path(path)
    raw = strip_lines(read_yaml(file, error=InterfaceError))
    iface = interface_from_dict(raw, source=file)
    if model is not None:
        check_against_model(iface, model)
    return iface


def _fail(src: str, where: str, msg: str) -> InterfaceError:
    return InterfaceError(f"{src}: {where}: {msg}" if where else f"{src}: {msg}")


def _keys(raw: Any, allowed: set[str], src: str, where: str) -> dict[str, Any]:
    if not isinstance(raw, Mapping):
        raise _fail(src, where, f"must be a mapping, got {type(raw).__name__}")
    unknown = sorted(set(map(str, raw)) - allowed)
    if unknown:
        raise _fail(src, where, f"unknown key(s) {unknown} (allowed: {sorted(allowed)})")
    return dict(raw)


def _name(value: Any, src: str, where: str) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise _fail(src, where, f"must be a name (letters, digits, '_'), got {value!r}")
    return value


def _number(value: Any, src: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(float(value)):
        raise _fail(src, where, f"must be a finite number, got {value!r}")
    return float(value)


def interface_from_dict(raw: Any, *, source: str | Path = "<memory>") -> Interface:
    """Build an :class:`~spacecraft_fdi.contract.Interface` from parsed YAML (see
    :func:`load_interface`)."""
    src = str(source)
    top = _keys(raw, _TOP_KEYS, src, "")
    for key in ("name", "model", "streams"):
        if key not in top:
            raise _fail(src, "", f"missing key '{key}'")
    name = _name(top["name"], src, "name")
    model = _name(top["model"], src, "model")
    streams_raw = top["streams"]
    if not isinstance(streams_raw, Mapping) or not streams_raw:
        raise _fail(src, "streams", "must be a non-empty mapping stream -> definition")
    streams = [_stream(str(k), v, src) for k, v in streams_raw.items()]
    seen: dict[str, str] = {}
    topics: dict[str, str] = {}
    for s in streams:
        if s.topic in topics:
            raise _fail(src, f"streams.{s.name}.topic",
                        f"'{s.topic}' is also stream '{topics[s.topic]}''s topic")
        topics[s.topic] = s.name
        for c in s.channels:
            if c.signal in seen:
                raise _fail(src, f"streams.{s.name}.fields.{c.signal}",
                            f"signal '{c.signal}' is also carried by stream '{seen[c.signal]}' "
                            f"(one stream per signal)")
            seen[c.signal] = s.name
    comps_raw = top.get("components") or {}
    if not isinstance(comps_raw, Mapping):
        raise _fail(src, "components", "must be a mapping component -> definition")
    components = [_component(str(k), v, src) for k, v in comps_raw.items()]
    faults: dict[str, str] = {}
    for comp in components:
        if comp.fault in faults:
            raise _fail(src, f"components.{comp.name}.fault",
                        f"fault '{comp.fault}' is also component '{faults[comp.fault]}''s")
        faults[comp.fault] = comp.name
    desc = top.get("description") or ""
    return Interface(name=name, model=model, streams=tuple(streams),
                     components=tuple(components),
                     path=Path(source) if source != "<memory>" else None,
                     description=" ".join(str(desc).split()))


def _stream(name: str, raw: Any, src: str) -> Stream:
    where = f"streams.{name}"
    _name(name, src, where)
    d = _keys(raw, _STREAM_KEYS, src, where)
    for key in ("topic", "type", "fields"):
        if key not in d:
            raise _fail(src, where, f"missing key '{key}'")
    topic = d["topic"]
    rule = topic_name_error(topic)
    if rule is not None:
        raise _fail(src, f"{where}.topic", f"not a ROS topic name: {topic!r}: {rule}")
    if not _TOPIC.match(topic):
        raise _fail(src, f"{where}.topic", f"not a ROS topic name here: {topic!r}: an "
                    "interface topic is plain: tokens of letters, digits and '_', each "
                    "starting with a letter, separated by '/' (no substitutions)")
    msgtype = d["type"]
    why = unsupported_reason(msgtype)
    if why is not None:
        raise _fail(src, f"{where}.type", f"unsupported message type {msgtype!r}: {why}")
    rate = d.get("rate_hz")
    if rate is not None:
        rate = _number(rate, src, f"{where}.rate_hz")
        if rate <= 0:
            raise _fail(src, f"{where}.rate_hz", f"must be positive (Hz), got {rate}")
    stamp_raw = d.get("stamp", "header" if has_header(msgtype) else "receipt")
    try:
        stamp = StampSource(stamp_raw)
    except ValueError:
        raise _fail(src, f"{where}.stamp", f"must be 'header' or 'receipt', got "
                    f"{stamp_raw!r}") from None
    if stamp is StampSource.HEADER and not has_header(msgtype):
        raise _fail(src, f"{where}.stamp", f"{msgtype} has no header: use 'receipt'")
    frame_id = d.get("frame_id", "")
    if not isinstance(frame_id, str):
        raise _fail(src, f"{where}.frame_id", f"must be a string, got {frame_id!r}")
    if frame_id and not has_header(msgtype):
        raise _fail(src, f"{where}.frame_id", f"{msgtype} has no header to carry it")
    fields = d["fields"]
    if not isinstance(fields, Mapping) or not fields:
        raise _fail(src, f"{where}.fields", "must be a non-empty mapping signal -> field path")
    channels = [_channel(str(sig), v, msgtype, src, f"{where}.fields.{sig}")
                for sig, v in fields.items()]
    paths: dict[str, str] = {}
    for c in channels:
        if c.path.text in paths:
            raise _fail(src, f"{where}.fields.{c.signal}",
                        f"field '{c.path.text}' also carries '{paths[c.path.text]}'")
        paths[c.path.text] = c.signal
    constants: dict[str, float] = {}
    for key, value in (d.get("constants") or {}).items():
        cwhere = f"{where}.constants.{key}"
        try:
            check_path(msgtype, parse_path(str(key)))
        except ValueError as exc:
            raise _fail(src, cwhere, str(exc)) from None
        if str(key) in paths:
            raise _fail(src, cwhere, f"field also carries signal '{paths[str(key)]}'")
        constants[str(key)] = _number(value, src, cwhere)
    return Stream(name=name, topic=topic, msgtype=msgtype, channels=tuple(channels),
                  rate_hz=rate, frame_id=frame_id, stamp=stamp,
                  constants=MappingProxyType(constants))


def _channel(signal: str, raw: Any, msgtype: str, src: str, where: str) -> Channel:
    _name(signal, src, where)
    d = {"path": raw} if isinstance(raw, str) else _keys(raw, _FIELD_KEYS, src, where)
    if "path" not in d:
        raise _fail(src, where, "missing key 'path'")
    try:
        path = parse_path(d["path"])
        check_path(msgtype, path)
    except ValueError as exc:
        raise _fail(src, where, str(exc)) from None
    unit = d.get("unit", "")
    if not isinstance(unit, str):
        raise _fail(src, f"{where}.unit", f"must be a string, got {unit!r}")
    rng = d.get("range")
    rng_t: tuple[float, float] | None = None
    if rng is not None:
        if not isinstance(rng, (list, tuple)) or len(rng) != 2:
            raise _fail(src, f"{where}.range", f"must be [lo, hi], got {rng!r}")
        lo, hi = (_number(v, src, f"{where}.range") for v in rng)
        if not lo < hi:
            raise _fail(src, f"{where}.range", f"needs lo < hi, got [{lo}, {hi}]")
        rng_t = (lo, hi)
    mon = d.get("monitor") or {}
    if not isinstance(mon, Mapping):
        raise _fail(src, f"{where}.monitor", "must be a mapping setting -> value")
    bad = sorted(set(map(str, mon)) - set(MONITOR_KEYS) - {"checks"})
    if bad:
        raise _fail(src, f"{where}.monitor", f"unknown setting(s) {bad} (settings: "
                    f"{', '.join(MONITOR_KEYS)}; checks: the channel checks by name)")
    if "checks" in mon:   # extra channel checks by registered name (detection/extensions.py)
        from spacecraft_fdi.detection.extensions import parse_entries
        from spacecraft_fdi.errors import ConfigError

        try:
            checks = parse_entries(mon["checks"], where=f"{where}.monitor.checks")
        except ConfigError as exc:
            raise _fail(src, "", str(exc)) from None
        check_t = tuple((n, MappingProxyType(dict(o))) for n, o in checks)
        mon = {k: v for k, v in mon.items() if k != "checks"}
    else:
        check_t = ()
    if mon:   # values checked now (types, ranges, window bounds), not first at configure
        from spacecraft_fdi.detection.monitors import ChannelSettings
        from spacecraft_fdi.errors import ConfigError

        try:
            ChannelSettings(signal, **{str(k): v for k, v in mon.items()})
        except ConfigError as exc:
            reason = str(exc).split(": ", 1)[-1]
            field = next((k for k in sorted(map(str, mon), key=len, reverse=True)
                          if reason.startswith(k)), "")
            raise _fail(src, f"{where}.monitor" + (f".{field}" if field else ""),
                        reason) from None
    return Channel(signal=signal, path=path, unit=unit, range=rng_t,
                   monitor=MappingProxyType(dict(mon)), checks=check_t)


def _component(name: str, raw: Any, src: str) -> Component:
    where = f"components.{name}"
    _name(name, src, where)
    d = _keys(raw, _COMP_KEYS, src, where)
    if "fault" not in d:
        raise _fail(src, where, "missing key 'fault'")
    fault = _name(d["fault"], src, f"{where}.fault")
    # no signal (absent or null): a process fault (a lost solar-array string, a resistance
    # increase) that no measurement of its own reports; no sensor hypothesis, no monitor
    signal = "" if d.get("signal") is None else _name(d["signal"], src, f"{where}.signal")
    hw = d.get("hardware_id", name)
    if not isinstance(hw, str):
        raise _fail(src, f"{where}.hardware_id", f"must be a string, got {hw!r}")
    types = d.get("fault_types") or []
    if not isinstance(types, list) or any(t not in FAULT_TYPES for t in types):
        raise _fail(src, f"{where}.fault_types", f"must be a list of {', '.join(FAULT_TYPES)}; "
                    f"got {types!r}")
    rate = d.get("failure_rate")
    if rate is not None:
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or \
                not 0 < rate <= MAX_FAILURE_RATE_PER_H:
            raise _fail(src, f"{where}.failure_rate", f"must be a number in (0, "
                        f"{MAX_FAILURE_RATE_PER_H}] (failures per hour), got {rate!r}")
        rate = float(rate)
    return Component(name=name, fault=fault, signal=signal, hardware_id=hw,
                     fault_types=tuple(types), failure_rate_per_h=rate)


def check_against_model(iface: Interface, model: Model) -> None:
    """Check that an interface fits a model.

    Every stream signal is a measured or input signal of the model; every measured and input
    signal is carried by a stream; every component's fault is a model fault and its signal a
    stream signal.

    Raises:
        InterfaceError: the first misfit (naming the file, stream or component and the signal).
    """
    src = iface.source
    known = set(model.measured) | set(model.inputs)
    carried: set[str] = set()
    for s in iface.streams:
        for c in s.channels:
            if c.signal not in known:
                what = "an unknown signal" if c.signal in model.unknown else "not a signal"
                raise _fail(src, f"streams.{s.name}.fields.{c.signal}",
                            f"'{c.signal}' is {what} of model {model.name} ({model.source}); "
                            f"streams carry measured and input signals: "
                            f"{', '.join(sorted(known))}")
            carried.add(c.signal)
    missing = [n for n in (*model.measured, *model.inputs) if n not in carried]
    if missing:
        raise _fail(src, "streams", f"no stream carries the model's signal(s) "
                    f"{', '.join(missing)} ({model.source})")
    for comp in iface.components:
        if comp.fault not in model.faults:
            raise _fail(src, f"components.{comp.name}.fault",
                        f"'{comp.fault}' is not a fault of model {model.name} (faults: "
                        f"{', '.join(model.faults)})")
        if comp.signal and comp.signal not in carried:
            raise _fail(src, f"components.{comp.name}.signal",
                        f"no stream carries '{comp.signal}'")
