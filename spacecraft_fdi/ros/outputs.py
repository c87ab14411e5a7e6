# SPDX-License-Identifier: Apache-2.0
"""FdiOutput -> standard ROS 2 messages, shared by ``fdi_node`` and ``replay --out``.

One :class:`OutputBuilder` turns each :class:`~spacecraft_fdi.fdi.core.FdiOutput` (one
evaluation tick of the FDI core) into the messages the live node publishes, so a results MCAP
written offline holds the same topics and the same content as the node's own log.

Topics (standard message types only). The node publishes the ``fdi/*`` names *relative*, so
they resolve in its namespace (``/fdi/residuals`` in the root namespace, ``/sc1/fdi/residuals``
under ``-r __ns:=/sc1``) and each is remappable (``-r fdi/flags:=alarms``); ``/diagnostics``
stays absolute, as every ROS diagnostics publisher and the aggregator expect:

==================  ====================================  ====================================
topic               type                                  content
==================  ====================================  ====================================
fdi/residuals       std_msgs/msg/Float64MultiArray        residual values (model units), NaN
                                                          when STALE/INVALID; one layout dim,
                                                          label = residual ids joined by ","
fdi/states          std_msgs/msg/Int32MultiArray          per residual state code (STATE_CODES)
fdi/flags           std_msgs/msg/Int32MultiArray          per residual fault flag (1 = FAULT)
fdi/isolation       std_msgs/msg/String                   JSON: stamp, fired, states,
                                                          candidates, support, components
fdi/thresholds      std_msgs/msg/Float64MultiArray        thresholds, same layout (latched)
/diagnostics        diagnostic_msgs/msg/DiagnosticArray   one status per component, residual,
                                                          stream, plus isolation
==================  ====================================  ====================================

Diagnostics follow diagnostic_updater's conventions: every status is named
``"<node>: <path>"`` where ``<node>`` is the publishing node's name (diagnostic_updater uses
``get_name()``; here the fully qualified name without its leading ``/``, so that two
``fdi_node`` instances in different namespaces never share a status name: ``fdi_node:
components/gyro1`` in the root namespace, ``sc1/fdi_node: components/gyro1`` under ``/sc1``).
``<path>`` is ``components/<c>``, ``residuals/<id>``, ``streams/<s>``, ``isolation`` or
``node``; diagnostic_aggregator's GenericAnalyzer turns "/" inside a name into " ", so the
hierarchy is rebuilt by analyzer paths (``startswith``/``contains`` + ``remove_prefix`` on
``"fdi_node: components/"``), not by the slashes. ``hardware_id`` never repeats the prefix
(Foxglove shows ``"<hardware_id>: <name>"``): the component for components, the resolved input
topic for streams, empty for computed statuses (residuals, isolation, node).

Components and streams (their statuses, names and hardware ids) come from the interface file
(:class:`~spacecraft_fdi.contract.Interface`); states are the contract's enums.

Example:
    >>> from spacecraft_fdi.interface import load_interface
    >>> builder = OutputBuilder(("ARR1", "ARR4"), {"ARR1": ("f_w1",), "ARR4": ("f1", "f3")},
    ...                         interface=load_interface())
    >>> builder.residual_label
    'ARR1,ARR4'
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Float64MultiArray, Int32MultiArray, MultiArrayDimension, String

from spacecraft_fdi.contract import (
    ComponentState,
    FdiOutput,
    Interface,
    ResidualState,
    StreamState,
)
from spacecraft_fdi.results import ISOLATION_SCHEMA

STATE_CODES: Mapping[ResidualState, int] = {s: i for i, s in enumerate(ResidualState)}
"""Residual state -> integer code on ``/fdi/states`` (OK 0, PENDING 1, FAULT 2, STALE 3,
INVALID 4: the order of :class:`~spacecraft_fdi.contract.ResidualState`)."""

DIAG_PREFIX = "fdi_node"
"""Default status-name prefix (the node name): ``"fdi_node: components/gyro1"``; the live node
passes its own :func:`diag_prefix`."""


def diag_prefix(fully_qualified_name: str) -> str:
    """Status-name prefix of a node: its fully qualified name without the leading ``/``.

    Example:
        >>> diag_prefix("/fdi_node"), diag_prefix("/sc1/fdi_node")
        ('fdi_node', 'sc1/fdi_node')
    """
    return fully_qualified_name.lstrip("/")

_LEVELS: Mapping[str, bytes] = {
    ResidualState.OK: DiagnosticStatus.OK,
    ResidualState.PENDING: DiagnosticStatus.WARN,
    ComponentState.SUSPECT: DiagnosticStatus.WARN,
    ResidualState.INVALID: DiagnosticStatus.WARN,
    ResidualState.FAULT: DiagnosticStatus.ERROR,
    ResidualState.STALE: DiagnosticStatus.STALE,
}
"""State (residual, stream or component: the contract's str-valued enums) -> level."""


@dataclass(frozen=True)
class OutputTopics:
    """Output topic names as the node creates them: relative (resolved in the node's namespace,
    remappable with ``-r``) except ``/diagnostics``."""

    residuals: str = "fdi/residuals"
    states: str = "fdi/states"
    flags: str = "fdi/flags"
    isolation: str = "fdi/isolation"
    thresholds: str = "fdi/thresholds"
    diagnostics: str = "/diagnostics"

    def absolute(self, namespace: str = "/") -> OutputTopics:
        """The names resolved in ``namespace`` (what a bag records: absolute topic names).

        Example:
            >>> OutputTopics().absolute("/sc1").residuals
            '/sc1/fdi/residuals'
        """
        base = "/" + namespace.strip("/")
        resolve = {key: topic if topic.startswith("/") else
                   f"{base.rstrip('/')}/{topic}" for key, topic in self.items()}
        return OutputTopics(**resolve)

    def items(self) -> tuple[tuple[str, str], ...]:
        """Return ``(key, topic)`` pairs in publication order."""
        return tuple((key, getattr(self, key)) for key in
                     ("flags", "isolation", "states", "residuals", "thresholds", "diagnostics"))


OUTPUT_TYPES: Mapping[str, type] = {
    "residuals": Float64MultiArray,
    "states": Int32MultiArray,
    "flags": Int32MultiArray,
    "isolation": String,
    "thresholds": Float64MultiArray,
    "diagnostics": DiagnosticArray,
    "commands": String,
    "actions": String,
}
"""Output key -> message class (``commands``: the operator commands executed, fdi/commands;
``actions``: the recovery actions fired, fdi/actions)."""

ACTIONS_KEY = "actions"
ACTIONS_TOPIC = "fdi/actions"
"""Where fdi_node publishes (relative: in its namespace) and logs the recovery actions its
recovery table fired, ``std_msgs/msg/String`` JSON of schema ``spacecraft_fdi/action/1``
(``docs/recovery.md``)."""


def level_of(status: ResidualState | StreamState | ComponentState | str) -> bytes:
    """Return the DiagnosticStatus level (bytes) of a state.

    Raises:
        KeyError: not a state of the contract (a core/adapter mismatch, never silently OK).
    """
    return _LEVELS[str(status)]


def stamp_msg(stamp_s: float) -> Time:
    """Return a builtin_interfaces/Time for a stamp in seconds (rounded to ns)."""
    ns = round(stamp_s * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _support_of(support: Mapping[str, Sequence[str]], group: Sequence[str]) -> list[str]:
    """Residual ids supporting a candidate group (``FdiOutput.support``: fault -> residuals)."""
    return sorted({r for fault in group for r in support.get(fault, ())})


class OutputBuilder:
    """Build the output messages for each FDI evaluation tick.

    Args:
        residual_ids: residual ids in core order (fixes the array order on every topic).
        signature: residual id -> faults it is sensitive to.
        diagnostics_period_s: ``/diagnostics`` is emitted at least this often (in stamp
            time) and on every change of any level; 0 emits on every tick.
        interface: The components and streams (their statuses on ``/diagnostics``).
        prefix: status-name prefix (:func:`diag_prefix` of the publishing node).
        stream_hardware_ids: stream -> DiagnosticStatus.hardware_id of its status (the node
            passes its resolved input topics); default the interface's topics.
    """

    def __init__(self, residual_ids: Sequence[str], signature: Mapping[str, Sequence[str]], *,
                 interface: Interface, diagnostics_period_s: float = 1.0,
                 prefix: str = DIAG_PREFIX,
                 stream_hardware_ids: Mapping[str, str] | None = None) -> None:
        self.residual_ids: tuple[str, ...] = tuple(residual_ids)
        self.signature = {rid: tuple(signature.get(rid, ())) for rid in self.residual_ids}
        self.interface = interface
        self.diagnostics_period_s = float(diagnostics_period_s)
        self.prefix = prefix
        self.stream_hardware_ids = dict(interface.topics)
        self.stream_hardware_ids.update(stream_hardware_ids or {})
        self.residual_label = ",".join(self.residual_ids)
        self._last_diag_stamp: float | None = None
        self._last_levels: tuple[Any, ...] | None = None
        self.stream_counters: Callable[[], Mapping[str, Mapping[str, Any]]] | None = None
        """Per-stream counters shown in ``streams/<stream>`` (the node sets it to the
        core's sample-gap counters, ``FdiCore.stream_gaps``: ``gaps``, ``missing_samples``,
        ``period_s``, and ``glitches`` / ``glitches[<signal>]``, the values the glitch gate
        rejected, docs/detection.md)."""
        self.stream_health: Callable[[], Mapping[str, Mapping[str, str]]] | None = None
        """Per-stream frequency and timestamp status keys (``fdi/streamhealth.py``), called
        once per ``/diagnostics`` message (each call moves their window)."""

    # -- arrays --------------------------------------------------------------------------------
    def _layout(self, array: Any) -> Any:
        n = len(self.residual_ids)
        array.layout.dim = [MultiArrayDimension(label=self.residual_label, size=n, stride=n)]
        array.layout.data_offset = 0
        return array

    def residuals_msg(self, values: Sequence[float]) -> Float64MultiArray:
        """Float64MultiArray of residual values (NaN kept: Foxglove shows a gap)."""
        return self._layout(Float64MultiArray(data=[float(v) for v in values]))

    def thresholds_msg(self, thresholds: Sequence[float]) -> Float64MultiArray:
        """Float64MultiArray of thresholds in residual order (published once, latched)."""
        return self.residuals_msg(thresholds)

    def states_msg(self, states: Sequence[ResidualState]) -> Int32MultiArray:
        """Int32MultiArray of state codes (:data:`STATE_CODES`)."""
        return self._layout(Int32MultiArray(data=[STATE_CODES[ResidualState(s)]
                                                  for s in states]))

    def flags_msg(self, states: Sequence[ResidualState]) -> Int32MultiArray:
        """Int32MultiArray of fault flags: 1 where the residual state is FAULT."""
        return self._layout(Int32MultiArray(data=[int(s == ResidualState.FAULT)
                                                  for s in states]))

    # -- isolation -----------------------------------------------------------------------------
    def isolation_dict(self, out: FdiOutput) -> dict[str, Any]:
        """Plain-data view of one output (the JSON of ``/fdi/isolation``; states as their
        words)."""
        groups = [sorted(g) for g in out.candidates]
        return {
            "schema": ISOLATION_SCHEMA,
            "stamp": float(out.stamp_s),
            "residual_ids": list(self.residual_ids),
            "fired": sorted(out.fired),
            "states": {rid: str(s) for rid, s in zip(self.residual_ids, out.states,
                                                     strict=True)},
            "candidates": groups,
            "support": [{"faults": g, "residuals": _support_of(out.support, g)}
                        for g in groups],
            "components": {c: str(s) for c, s in out.component_status.items()},
            "streams": {s: str(v) for s, v in out.stream_status.items()},
            "diagnoses": [d.to_json() for d in out.diagnoses],
            "evidence": {r: list(v) for r, v in out.evidence.items()},
            "monitors": dict(out.monitors),
            "estimates": {f: dict(v) for f, v in out.estimates.items()},
            "episode_start": out.episode_start,
            "first_diagnosis": list(out.history[0].best) if out.history else [],
        }

    def isolation_msg(self, out: FdiOutput) -> String:
        """std_msgs/String holding :meth:`isolation_dict` as compact JSON (NaN-free)."""
        return String(data=json.dumps(self.isolation_dict(out), separators=(",", ":")))

    # -- diagnostics ---------------------------------------------------------------------------
    def diagnostics_msg(self, out: FdiOutput, *, extra: Sequence[DiagnosticStatus] = ()) \
            -> DiagnosticArray:
        """DiagnosticArray: components, residuals, streams and isolation (plus ``extra``)."""
        iso = self.isolation_dict(out)
        values = out.residuals
        thresholds = out.thresholds
        statuses: list[DiagnosticStatus] = []
        suspects = {f for g in iso["candidates"] for f in g}
        best = iso["diagnoses"][0]["faults"] if iso["diagnoses"] else []
        for unit in self.interface.components:
            comp, fault, signal = unit.name, unit.fault, unit.signal
            status = iso["components"].get(comp, "OK")
            monitor = iso["monitors"].get(signal)
            if monitor and status in (ComponentState.OK, ComponentState.SUSPECT):
                status = "FAULT"     # a signal-level monitor names this unit directly
            groups = [",".join(g) for g in iso["candidates"] if fault in g]
            message = status if not groups else f"{status}: candidate in [{'; '.join(groups)}]"
            if monitor:
                message += f" (monitor {monitor})"
            est = iso["estimates"].get(fault)
            extra_kv = [KeyValue(key="monitor", value=monitor or "OK"),
                        KeyValue(key="in_best_diagnosis", value=str(fault in best).lower())]
            if est:
                extra_kv += [KeyValue(key="estimate_shape", value=str(est["shape"])),
                             KeyValue(key="estimate", value=_num(est["value"])),
                             KeyValue(key="estimate_sigma", value=_num(est["sigma"]))]
            rec = out.reconstructed.get(signal) if signal else None
            if rec is not None:     # accommodation (fdi/accommodation.py)
                extra_kv += [KeyValue(key="reconstructed", value=_num(rec.value)),
                             KeyValue(key="reconstructed_sigma", value=_num(rec.sigma)),
                             KeyValue(key="reconstructed_from", value=rec.residual or
                                      f"none: {rec.reason}")]
            statuses.append(DiagnosticStatus(
                level=level_of(status), name=f"{self.prefix}: components/{comp}",
                message=message, hardware_id=unit.hardware_id or comp,
                values=[KeyValue(key="fault", value=fault), KeyValue(key="signal", value=signal),
                        KeyValue(key="status", value=status),
                        KeyValue(key="candidate", value=str(fault in suspects).lower()),
                        *extra_kv]))
        for rid, state, value, thr in zip(self.residual_ids, iso["states"].values(), values,
                                          thresholds):
            statuses.append(DiagnosticStatus(
                level=level_of(state), name=f"{self.prefix}: residuals/{rid}", message=state,
                hardware_id="",
                values=[KeyValue(key="value", value=_num(value)),
                        KeyValue(key="threshold", value=_num(thr)),
                        KeyValue(key="faults", value=",".join(self.signature[rid]))]))
        counters = self.stream_counters() if self.stream_counters is not None else {}
        health = self.stream_health() if self.stream_health is not None else {}
        for stream in self.interface.stream_names:
            status = iso["streams"].get(stream, "OK")
            kv = [KeyValue(key="status", value=status)]
            kv += [KeyValue(key=k, value=_num(v)) for k, v in counters.get(stream, {}).items()]
            kv += [KeyValue(key=k, value=v) for k, v in health.get(stream, {}).items()]
            statuses.append(DiagnosticStatus(
                level=level_of(status), name=f"{self.prefix}: streams/{stream}", message=status,
                hardware_id=self.stream_hardware_ids.get(stream, ""), values=kv))
        if iso["candidates"] or iso["diagnoses"]:
            level = DiagnosticStatus.ERROR
            message = "candidates: " + (" | ".join(",".join(g) for g in iso["candidates"])
                                        or "-")
            if iso["diagnoses"]:
                message += "; best diagnosis: " + ",".join(iso["diagnoses"][0]["faults"])
        elif iso["fired"] or iso["monitors"]:
            level, message = DiagnosticStatus.WARN, "fired, no diagnosis within the bound"
        elif any(v != "OK" for v in iso["streams"].values()):
            bad = [k for k, v in iso["streams"].items() if v != "OK"]
            level = DiagnosticStatus.STALE if all(
                iso["streams"][k] == StreamState.STALE for k in bad) else DiagnosticStatus.WARN
            message = "inputs not OK: " + ", ".join(f"{k} {iso['streams'][k]}" for k in bad)
        elif any(s == ResidualState.PENDING for s in iso["states"].values()):
            level, message = DiagnosticStatus.WARN, "pending"
        else:
            level, message = DiagnosticStatus.OK, "no fault"
        statuses.append(DiagnosticStatus(
            level=level, name=f"{self.prefix}: isolation", message=message, hardware_id="",
            values=[KeyValue(key="fired", value=",".join(iso["fired"])),
                    *[KeyValue(key=f"support[{','.join(s['faults'])}]",
                               value=",".join(s["residuals"])) for s in iso["support"]],
                    *[KeyValue(key=f"diagnosis[{d['rank']}]", value=",".join(d["faults"]))
                      for d in iso["diagnoses"][:5]],
                    *[KeyValue(key=f"evidence[{r}]", value=",".join(v))
                      for r, v in iso["evidence"].items()],
                    *[KeyValue(key=f"estimate[{f}]",
                               value=f"{e['shape']} {_num(e['value'])} +- {_num(e['sigma'])}")
                      for f, e in iso["estimates"].items()]]))
        statuses.extend(extra)
        array = DiagnosticArray(status=statuses)
        array.header.stamp = stamp_msg(out.stamp_s)
        return array

    def diagnostics_due(self, out: FdiOutput) -> bool:
        """Whether ``/diagnostics`` is emitted for this tick (period elapsed or a level changed).

        Deterministic in the stamps: the node and ``replay --out`` emit on the same ticks.
        """
        levels = (tuple(str(s) for s in out.states),
                  tuple(sorted((c, str(s)) for c, s in out.component_status.items())),
                  tuple(sorted((c, str(s)) for c, s in out.stream_status.items())),
                  tuple(tuple(sorted(g)) for g in out.candidates),
                  tuple(sorted(out.monitors.items())),
                  tuple(d.faults for d in out.diagnoses[:1]))
        due = (self._last_diag_stamp is None or levels != self._last_levels
               or out.stamp_s - self._last_diag_stamp >= self.diagnostics_period_s
               or out.stamp_s < self._last_diag_stamp)
        if due:
            self._last_diag_stamp = float(out.stamp_s)
            self._last_levels = levels
        return due

    def iter_build(self, out: FdiOutput, *,
                   extra_diagnostics: Callable[[], Sequence[DiagnosticStatus]] | None = None,
                   wanted: Callable[[str], bool] | None = None,
                   ) -> Iterator[tuple[str, Any]]:
        """Yield ``(key, message)`` for one tick lazily, latency-critical topics first
        (``flags``, ``isolation``, ``states``, ``residuals``, then ``diagnostics`` when due), so
        a publisher can send each one as soon as it is built.

        Keys are the fields of :class:`OutputTopics` (``thresholds`` is not per tick);
        ``extra_diagnostics`` is called only when ``/diagnostics`` is due. ``wanted(key)``,
        asked just before ``isolation``, ``states`` and ``residuals`` are built, false skips
        that message (the node: no subscriber and no log); each is a function of this tick
        alone, so skipping one changes nothing later. ``flags`` and ``diagnostics`` (whose
        period state moves with every tick) are always built.
        """
        yield "flags", self.flags_msg(out.states)
        if wanted is None or wanted("isolation"):
            yield "isolation", self.isolation_msg(out)
        if wanted is None or wanted("states"):
            yield "states", self.states_msg(out.states)
        if wanted is None or wanted("residuals"):
            yield "residuals", self.residuals_msg(out.residuals)
        if self.diagnostics_due(out):
            extra = extra_diagnostics() if extra_diagnostics is not None else ()
            yield "diagnostics", self.diagnostics_msg(out, extra=extra)

    def build(self, out: FdiOutput) -> list[tuple[str, Any]]:
        """All messages of one tick (:meth:`iter_build` as a list)."""
        return list(self.iter_build(out))


def _num(value: Any) -> str:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return str(value)
    return "nan" if math.isnan(number) else f"{number:.6g}"


def node_status(counters: Mapping[str, Any], *, level: bytes = DiagnosticStatus.OK,
                message: str = "running", prefix: str = DIAG_PREFIX) -> DiagnosticStatus:
    """DiagnosticStatus ``"<prefix>: node"`` carrying the node's counters (KeyValue pairs)."""
    return DiagnosticStatus(level=level, name=f"{prefix}: node", message=message,
                            hardware_id="",
                            values=[KeyValue(key=str(k), value=str(v))
                                    for k, v in counters.items()])
