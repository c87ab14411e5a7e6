# SPDX-License-Identifier: Apache-2.0
"""``fdi_node``: the onboard FDI as a managed (lifecycle) ROS 2 node, feeding the same FdiCore
as replay.

Lifecycle (rclpy's ``rclpy.lifecycle.LifecycleNode``; the standard services
``<node>/change_state``, ``<node>/get_state``, ... and ``<node>/transition_event``):

* **unconfigured** (after construction): only the parameters exist (declared with descriptors
  and checked; an unknown name is refused at once, before any transition). Every parameter
  that shapes the pipeline is writable here and read by the next configure; each parameter's
  ``read_at`` (``ros/params.py``) says in which states a write is accepted, and a write in
  another state is refused with the reason (``'eval_rate_hz' is read at configure: deactivate
  and cleanup first``; docs/ros.md, Parameters).
* **configure**: read the interface again if ``model``/``interface`` changed (its
  ``topics.<stream>`` parameters follow), load the model, selection and thresholds, generate
  and compile the residuals
  (:class:`FdiCore`), create the output publishers (lifecycle publishers: matched, silent).
  A bad file fails the transition (back to *unconfigured*; the reason is logged).
* **activate**: open the MCAP log (first activation after configure), subscribe to the inputs,
  start the input-silence timer, enable the publishers and publish the (latched) thresholds.
  Activating again after a *deactivate* starts a fresh FDI state (the node missed the inputs
  in between, so its filters would resume on stale states): the residuals re-warm up.
* **deactivate**: drop the subscriptions and the timer, disable the publishers, flush the log
  (the file stays open: a later activate appends to it).
* **cleanup** / **shutdown**: release the FdiCore and the publishers and finalise the log
  (summary, statistics, footer). After *shutdown* (finalized) ``main`` exits with code 0.

``autostart`` (default true) makes ``main`` run configure + activate itself, so
``ros2 run spacecraft_fdi fdi_node`` works as an unmanaged node; a failed autostart transition
exits with code 2 and one line naming the parameter or file at fault. With
``-p autostart:=false`` a lifecycle manager (or ``ros2 lifecycle set /fdi_node configure``)
drives it.

Inputs (sensor-data QoS: best effort, KEEP_LAST ``qos_depth``; reliable with
``qos_reliability:=reliable``; every subscription and publisher also takes rclpy's standard
``qos_overrides.<topic>.<entity>.<history|depth|reliability>``, :func:`qos_options`) are
the streams of the interface file (parameters ``model`` and ``interface``;
``docs/interface-format.md``): one ``topics.<stream>`` parameter each, declared
once the interface is read, defaulting to the interface's topic (the packaged probe's are
absolute, like a driver's; a relative value resolves in the node's namespace; remappable with
``--ros-args -r``). Each message is converted by its stream's
:class:`~spacecraft_fdi.bag.convert.StreamCodec` to a sample ``(stream, stamp_s, values)``
using its header stamp (never arrival time, so the result is the same with or without
``use_sim_time``; header-less types declared ``stamp: receipt`` take the node clock at
arrival, which is also the log time the MCAP log records) and fed to
:meth:`FdiCore.ingest` — the code path of
``spacecraft-fdi replay``. Each evaluation tick is published by
:class:`~spacecraft_fdi.ros.outputs.OutputBuilder` on the relative topics ``fdi/flags``,
``fdi/isolation``, ``fdi/states``, ``fdi/residuals`` (resolved in the node's namespace, each
remappable) and (at ``diagnostics_period_s`` and on change) the absolute ``/diagnostics``, with
status names ``<node>: <path>`` (:func:`~spacecraft_fdi.ros.outputs.diag_prefix`).

Input silence: a wall-clock timer calls :meth:`FdiCore.stale_check` with the message time
extrapolated from the newest stamp (newest stamp + wall time since it arrived), so streams go
STALE even when ``/clock`` stopped with the simulator. A stamp that jumps back after all inputs
went STALE (a restarted simulator) resets the FDI state; any other backward stamp is ignored by
the core and counted.

Run::

    ros2 run spacecraft_fdi fdi_node --ros-args --params-file config/fdi.yaml
    python -m spacecraft_fdi.ros.fdi_node --ros-args -p log_path:=fdi_log.mcap -r __ns:=/sc1
"""

from __future__ import annotations

import copy
import functools
import json
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

try:
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # pragma: no cover - layout of other rclpy versions
    RCLError = RuntimeError

from spacecraft_fdi import gcpolicy
from spacecraft_fdi.bag.convert import StreamCodec, codecs
from spacecraft_fdi.contract import FdiConfig, FdiOutput, Interface, StreamState
from spacecraft_fdi.errors import ConfigError, FdiError
from spacecraft_fdi.fdi.replay import COMMANDS_TOPIC
from spacecraft_fdi.results import COMMAND_SCHEMA
from spacecraft_fdi.ros.inputs import InputPath
from spacecraft_fdi.ros.nodelog import NodeLog
from spacecraft_fdi.ros.outputs import (
    ACTIONS_KEY,
    ACTIONS_TOPIC,
    OUTPUT_TYPES,
    OutputBuilder,
    OutputTopics,
    diag_prefix,
    node_status,
)
from spacecraft_fdi.ros.params import (
    PARAMS,
    QOS_PREFIX,
    ParamSpec,
    check_value,
    declare_all,
    qos_override_error,
    refuse_unknown,
    topic_params,
    write_refusal,
)
from spacecraft_fdi.ros.qos import history_depth, sensor_qos

NODE_NAME = "fdi_node"

WARNING_COUNTERS = frozenset({"nan_samples", "out_of_order", "duplicate", "unknown_stream",
                              "bad_width"})
"""Core counters whose increase is logged as a (throttled) warning."""

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
ERROR = TransitionCallbackReturn.ERROR


CONFIG_PARAMS: tuple[str, ...] = tuple(name for name, s in FdiConfig.settings().items()
                                      if s.node)
"""Node parameters copied one to one into :class:`~spacecraft_fdi.fdi.core.FdiConfig` fields:
the core settings declared with ``node=True`` (``contract.setting``; ros/params.core_params)."""


def qos_options() -> QoSOverridingOptions:
    """What every fdi_node subscription and publisher lets ``qos_overrides.<topic>.<entity>.*``
    change (rclpy's default policies: history, depth, reliability)."""
    return QoSOverridingOptions.with_default_policies()


def make_config(values: Mapping[str, Any]) -> FdiConfig:
    """FdiConfig from the node parameters (empty file names keep the model's defaults:
    :meth:`FdiConfig.for_model`).

    Raises:
        ConfigError: a model/interface/selection/thresholds file does not exist, or FdiConfig
            has no field for one of :data:`CONFIG_PARAMS` (the node would silently ignore it).
    """
    names = {f.name for f in fields(FdiConfig)}
    changes: dict[str, Any] = {}
    for key in ("model", "interface", "selection", "thresholds", "limits"):
        if values[key]:
            path = Path(values[key]).expanduser()
            if not path.is_file():
                raise ConfigError(f"fdi_node parameter '{key}': no such file: {path}")
            changes[key] = path
    for key in CONFIG_PARAMS:
        if key not in names:
            raise ConfigError(f"fdi_node parameter '{key}': spacecraft_fdi.fdi.core.FdiConfig "
                              f"has no field '{key}' (the node and the core disagree)")
        changes[key] = values[key]
    model = changes.pop("model", None)
    if model is not None:
        return FdiConfig.for_model(model, **changes)
    return FdiConfig.default(**changes)


def node_interface(values: Mapping[str, Any]) -> Interface:
    """The interface the node's ``model``/``interface`` parameters name (read at construction:
    the ``topics.<stream>`` parameters come from it).

    Raises:
        ConfigError: a missing file; InterfaceError: a bad interface file.
    """
    from spacecraft_fdi.fdi.pipeline import interface_file
    from spacecraft_fdi.interface import load_interface

    only = {**values, "selection": "", "thresholds": "", "limits": ""}  # checked at configure
    return load_interface(interface_file(make_config(only)))


def _recovery_engine(core: Any) -> Any:
    """The RecoveryEngine of the core's model's recovery table (the file beside the model,
    docs/recovery.md), or None without one. Raises ConfigError on a bad table."""
    from spacecraft_fdi.recovery import RecoveryEngine, table_for_pipeline

    table = table_for_pipeline(core.pipeline)
    return RecoveryEngine(table) if table is not None else None


def rss_kib() -> int:
    """Resident set size of this process, KiB (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as handle:
            return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024
    except (OSError, ValueError, IndexError):
        return 0


RESET_SERVICE = "fdi/reset"
"""The operator's reset service (``std_srvs/srv/Trigger``, relative to the node's namespace)."""


class FdiNode(LifecycleNode):
    """The FDI node (unconfigured after construction). Build it after ``rclpy.init()``; drive
    it with :meth:`trigger_configure` / :meth:`trigger_activate` (or the lifecycle services);
    call :meth:`close` before shutdown.

    Attributes:
        error: the reason of the last failed transition (one line), or None.
        finalized: a Future done once the node reached *finalized* (shutdown transition).

    Raises:
        ConfigError: a parameter is of the wrong type, out of range, or unknown.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.values = declare_all(self)
        self.interface: Interface | None = None
        self.interface_error: FdiError | None = None
        try:
            self.interface = node_interface(self.values)
        except FdiError as exc:
            # a missing/bad model or interface file fails *configure* (the lifecycle's
            # place for bad files), naming the file; the node itself starts
            self.interface_error = exc
        self._interface_key = (self.values["model"], self.values["interface"])
        self._specs: dict[str, ParamSpec] = dict(PARAMS)
        self._declaring = False
        self.inputs = InputPath({})
        """The input path (``ros/inputs.py``): raw message -> ``(stamp_s, values)``."""
        self.topics = OutputTopics()
        if self.interface is not None:
            specs = topic_params(self.interface)
            self._specs.update(specs)
            self.values.update(declare_all(self, specs))
            self.inputs = InputPath(codecs(self.interface))
            refuse_unknown(self, explain=self._explain_unknown, accept=self._qos_override_ok)
        else:
            refuse_unknown(self, skip_prefix="topics.", explain=self._explain_unknown,
                           accept=self._qos_override_ok)
        self.prefix = diag_prefix(self.get_fully_qualified_name())
        self.input_topics: dict[str, str] = {s: self.values[f"topics.{s}"]
                                             for s in self.codecs}
        self.config: Any = None
        self.core: Any = None
        self.recovery: Any = None
        """The recovery table's engine (recovery/engine.py), None without a table."""
        self.builder: OutputBuilder | None = None
        self.nodelog = NodeLog(self, self.values, {"log_errors": 0})
        """The MCAP log (``ros/nodelog.py``)."""
        self.error: str | None = None
        self.finalized = Future()
        self._pubs: dict[str, Any] = {}
        self._recon_pubs: Any = None    # ros/reconstructed.py, created at configure
        self._subs: list[Any] = []
        self._resolved: dict[str, str] = {}
        self._stale_timer: Any = None
        self._activations = 0
        self._reset_counters()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._guard_change_state()
        from std_srvs.srv import Trigger

        # the operator's reset (docs/ros.md, "Reset"): relative, like the outputs
        self._reset_service = self.create_service(Trigger, RESET_SERVICE, self._on_reset)

    def _on_reset(self, request: Any, response: Any) -> Any:
        """``fdi/reset`` (std_srvs/srv/Trigger): clear latched states and the alarm episode
        (:meth:`FdiCore.clear_detection`), publish and log the command on ``fdi/commands`` so
        that a replay of the log clears at the same place."""
        del request
        if self.core is None or not self._subs:
            response.success = False
            response.message = "fdi_node is not active: nothing to reset"
            return response
        self.core.clear_detection()
        self.counters["detection_resets"] = self.counters.get("detection_resets", 0) + 1
        stamp = self.core.newest_stamp_s
        doc = {"schema": COMMAND_SCHEMA, "command": "reset", "stamp": stamp,
               "source": RESET_SERVICE}
        self._emit("commands", OUTPUT_TYPES["commands"](
            data=json.dumps(doc, separators=(",", ":"))))
        where = ("before any sample" if stamp is None
                 else f"after the sample stamped {stamp:.3f} s")
        self.get_logger().info(f"reset: latched states, episode and diagnoses cleared "
                               f"({where})")
        response.success = True
        response.message = f"detection cleared {where}"
        return response

    def _qos_topics(self) -> tuple[list[str], list[str]]:
        """The node's (resolved) subscription and publisher topics, as ``qos_overrides`` name
        them."""
        subs = [self.resolve_topic_name(self.values[f"topics.{s}"]) for s in self.codecs]
        pubs = [self.resolve_topic_name(t) for _key, t in self.topics.items()]
        pubs.append(self.resolve_topic_name(COMMANDS_TOPIC.lstrip("/")))
        return subs, pubs

    def _qos_override_error(self, name: str) -> str | None:
        given = self._parameter_overrides.get(name)
        subs, pubs = self._qos_topics()
        if self.interface is None and ".subscription." in name:
            return None            # the inputs are unknown until the model can be read
        return qos_override_error(name, given.value if given is not None else None,
                                  subscriptions=subs, publishers=pubs)

    def _qos_override_ok(self, name: str) -> bool:
        return name.startswith(QOS_PREFIX) and self._qos_override_error(name) is None

    def _explain_unknown(self, name: str) -> str | None:
        """A ``qos_overrides.*`` that would not apply, or a ``topics.<stream>`` override for a
        stream the interface lacks (a params file written for another model, such as the
        probe's config/fdi.yaml)."""
        if name.startswith(QOS_PREFIX):
            return self._qos_override_error(name)
        if not name.startswith("topics.") or self.interface is None:
            return None
        return (f"interface {self.interface.name} ({self.interface.source}) has no stream "
                f"'{name[len('topics.'):]}' (streams: {', '.join(self.interface.stream_names)}); "
                f"a params file written for another model? (docs/ros.md, Parameters)")

    def _guard_change_state(self) -> None:
        """rclpy 7.1's change_state service raises RCLError (and so ends the spin: the node
        dies) on a transition that does not exist in the current state, e.g. ``activate``
        while unconfigured. Answer ``success: false`` instead, as rclcpp does."""
        service = self._service_change_state
        inner = service.callback

        def guarded(request: Any, response: Any) -> Any:
            try:
                return inner(request, response)
            except RCLError as exc:
                state = self._state_machine.current_state[1]
                self.get_logger().warning(
                    f"change_state: transition {request.transition.id} "
                    f"'{request.transition.label}' refused in state '{state}' ({exc})")
                response.success = False
                return response

        service.callback = guarded

    def _reset_counters(self) -> None:
        self.counters: dict[str, int] = {f"received.{s}": 0 for s in self.codecs}
        self.counters.update(conversion_errors=0, outputs=0, resets=0, log_errors=0,
                             internal_errors=0)
        self.nodelog.counters = self.counters        # log_errors is counted by the log
        self._last_stats: dict[str, Any] = {}
        self._newest_arrival = 0.0
        self._resets_seen = 0

    # -- lifecycle transitions -------------------------------------------------------------------
    def _fail(self, transition: str, exc: BaseException) -> TransitionCallbackReturn:
        self.error = str(exc)
        self.get_logger().error(f"{transition} failed: {exc}")
        return FAILURE

    def _crash(self, transition: str) -> TransitionCallbackReturn:
        # rclpy turns an exception of a transition callback into ERROR without a word: say it
        self.error = f"{transition}: internal error (see the traceback above)"
        self.get_logger().error(f"{transition} raised:\n{traceback.format_exc()}")
        return ERROR

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load model, selection, thresholds; build the residuals; create the publishers."""
        try:
            from spacecraft_fdi.fdi.core import FdiCore

            self._refresh_interface()
            self.config = make_config(self.values)
            self.core = FdiCore(self.config)
            self._resets_seen = 0
            self.recovery = _recovery_engine(self.core)
        except FdiError as exc:
            self._release()
            return self._fail("configure", exc)
        except Exception:  # noqa: BLE001 - reported, then the lifecycle's error processing
            self._release()
            return self._crash("configure")
        signature = {rid: tuple(f) for rid, f in dict(self.core.signature).items()}
        self.builder = OutputBuilder(self.core.residual_ids, signature,
                                     interface=self.core.interface,
                                     diagnostics_period_s=self.values["diagnostics_period_s"],
                                     prefix=self.prefix)
        self.builder.stream_counters = self._stream_gaps
        self._start_health()
        for key, topic in self.topics.items():
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            if key == "thresholds":
                qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self._pubs[key] = self.create_lifecycle_publisher(
                OUTPUT_TYPES[key], topic, qos, qos_overriding_options=qos_options())
        self._pubs["commands"] = self.create_lifecycle_publisher(
            OUTPUT_TYPES["commands"], COMMANDS_TOPIC.lstrip("/"),
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
            qos_overriding_options=qos_options())
        from spacecraft_fdi.ros.reconstructed import ReconstructedPublishers

        self._recon_pubs = ReconstructedPublishers(   # fdi/reconstructed/<stream> (issue 27)
            self, self.codecs, self.core.reconstructed_streams,
            qos_overriding_options=qos_options())
        # recovery actions (docs/recovery.md): reliable, like the commands
        self._pubs[ACTIONS_KEY] = self.create_lifecycle_publisher(
            OUTPUT_TYPES[ACTIONS_KEY], ACTIONS_TOPIC,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
            qos_overriding_options=qos_options())
        self._reset_counters()
        self._activations = 0
        self.error = None
        self.get_logger().info(
            f"configured: {len(self.core.residual_ids)} residuals "
            f"({', '.join(self.core.residual_ids)}), eval {self.values['eval_rate_hz']} Hz, "
            f"outputs {', '.join(p.topic_name for p in self._pubs.values())}")
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the log, subscribe, start the silence timer, enable and prime the publishers."""
        try:
            if not self.nodelog.active and self.values["log_path"]:
                self.nodelog.open()
            if self._activations:
                self._restart_core()
            types = {s: c.cls for s, c in self.codecs.items()}
            self.input_topics = {s: self.values[f"topics.{s}"] for s in self.codecs}
            reliable_in = self.values["qos_reliability"] == "reliable"
            qos = sensor_qos(reliable=reliable_in,
                             depth=history_depth(self.values["qos_depth"], reliable=reliable_in))
            for stream, topic in self.input_topics.items():
                msg_type = types[stream]
                # a copy each: rclpy applies qos_overrides to the profile it is given
                sub = self.create_subscription(
                    msg_type, topic, functools.partial(self._on_input, stream, msg_type),
                    copy.copy(qos), raw=True, qos_overriding_options=qos_options())
                self._subs.append(sub)
                self._resolved[stream] = sub.topic_name
                got = sub.qos_profile        # with its qos_overrides applied
                depth_override = f"{QOS_PREFIX}{sub.topic_name}.subscription.depth"
                self.nodelog.add_topic(
                    sub.topic_name, msg_type,
                    reliable=got.reliability == ReliabilityPolicy.RELIABLE,
                    depth=got.depth if depth_override in self._parameter_overrides
                    else self.values["qos_depth"])
            for key, pub in self._pubs.items():
                self.nodelog.add_output(pub, OUTPUT_TYPES[key])
            assert self.builder is not None
            self.builder.stream_hardware_ids.update(self._resolved)
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._stale_timer = self.create_timer(self.values["stale_check_period_s"],
                                                  self._on_stale_timer, clock=steady)
        except (FdiError, OSError) as exc:
            self._stop_inputs()
            return self._fail("activate", exc)
        except Exception:  # noqa: BLE001 - reported, then the lifecycle's error processing
            self._stop_inputs()
            return self._crash("activate")
        result = super().on_activate(state)      # enables the lifecycle publishers
        self._activations += 1
        self._emit("thresholds", self.builder.thresholds_msg(self.core.threshold_values))
        self.get_logger().info(
            f"active: inputs {self._resolved}, log {self.nodelog.name}")
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop: drop subscriptions and timer, disable the publishers, flush the log."""
        self._stop_inputs()
        result = super().on_deactivate(state)
        self.nodelog.flush()
        self.get_logger().info("inactive: inputs dropped, outputs disabled, log flushed")
        return result

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release the FDI core and the publishers; finalise the log."""
        self._release()
        self.get_logger().info("unconfigured: FDI released, log finalised")
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any state: release everything and finalise the log (then ``main`` exits 0)."""
        self._release()
        result = super().on_shutdown(state)
        self.finalized.set_result(True)
        return result

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """After a transition raised: release everything, back to *unconfigured*."""
        self._release()
        return SUCCESS

    def _stop_inputs(self) -> None:
        for sub in self._subs:
            self.destroy_subscription(sub)
        self._subs = []
        if self._stale_timer is not None:
            self.destroy_timer(self._stale_timer)
            self._stale_timer = None

    def _release(self) -> None:
        self._stop_inputs()
        for pub in self._pubs.values():
            self.destroy_lifecycle_publisher(pub)
        self._pubs = {}
        if self._recon_pubs is not None:
            self._recon_pubs.destroy()
            self._recon_pubs = None
        self.close()
        self.core = None
        self.builder = None

    def _restart_core(self) -> None:
        """At a re-activation: the configured core starts afresh in place (:meth:`FdiCore.reset`:
        the core settings are read at configure, so nothing is read or derived again)."""
        self.core.reset()
        self._resets_seen = self.core.resets     # not a restarted source: not counted
        self.recovery = _recovery_engine(self.core)
        signature = {rid: tuple(f) for rid, f in dict(self.core.signature).items()}
        self.builder = OutputBuilder(self.core.residual_ids, signature,
                                     interface=self.core.interface,
                                     diagnostics_period_s=self.values["diagnostics_period_s"],
                                     prefix=self.prefix)
        self.builder.stream_counters = self._stream_gaps
        self._start_health()
        self._last_stats = {}

    def _stream_gaps(self) -> Mapping[str, Mapping[str, Any]]:
        core = self.core
        return core.stream_gaps if core is not None else {}

    def _start_health(self) -> None:
        """Per-stream frequency and timestamp status (fdi/streamhealth.py), on the node clock;
        reported in each ``streams/<stream>`` status of ``/diagnostics``."""
        from spacecraft_fdi.contract import StampSource
        from spacecraft_fdi.fdi.streamhealth import StreamHealth

        assert self.core is not None and self.builder is not None
        now = self._now_ns()
        streams = self.core.interface.streams
        self.inputs.health = {s.name: StreamHealth(rate_hz=s.rate_hz, start_ns=now)
                              for s in streams}
        self.inputs.stamped = {s.name for s in streams if s.stamp == StampSource.HEADER}
        self.builder.stream_health = self._health_report

    def _health_report(self) -> Mapping[str, Mapping[str, str]]:
        now = self._now_ns()
        return {name: h.report(now_ns=now) for name, h in self.inputs.health.items()}

    @property
    def codecs(self) -> Mapping[str, StreamCodec]:
        """Stream -> its codec (:attr:`InputPath.codecs`)."""
        return self.inputs.codecs

    # -- logging (ros/nodelog.py) -----------------------------------------------------------
    @property
    def log(self) -> Any:
        """The open MCAP logger (:attr:`NodeLog.logger`), or ``None``."""
        return self.nodelog.logger

    @property
    def log_error(self) -> str | None:
        """The log's last failure (one line), or ``None``."""
        return self.nodelog.error

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _emit(self, key: str, msg: Any) -> None:
        """Publish one message (and log it at once: for messages outside the tick path)."""
        self._log_outputs([(key, self._send(key, msg))], self._now_ns())

    def _send(self, key: str, msg: Any) -> Any:
        """Publish ``msg`` on output ``key``; return what the log records of it.

        With the MCAP log active the message is serialised once, and the same bytes are
        published (``publish`` of bytes: rmw's serialised path) and logged: converting it twice
        cost twice the CPU (bench/bench_publish.py: a tick's messages 217 -> 119 us, its
        DiagnosticArray 181 -> 89 us). Without a log it is published as the message."""
        data = serialize_message(msg) if self.nodelog.active else msg
        try:
            self._pubs[key].publish(data)
        except RCLError:
            if self.context.ok():
                raise
            # shutting down (SIGINT/SIGTERM arrived during this callback): it is still logged
        return data

    def _log_outputs(self, sent: list[tuple[str, Any]], log_time_ns: int) -> None:
        if self.nodelog.active:
            self.nodelog.outputs([(self._pubs[key].topic_name, msg) for key, msg in sent],
                                 log_time_ns)

    # -- inputs --------------------------------------------------------------------------------
    def _on_input(self, stream: str, msg_type: type, data: bytes) -> None:
        self.counters[f"received.{stream}"] += 1
        arrival_ns = self._now_ns()
        try:
            self._process(stream, msg_type, data, arrival_ns)
        finally:  # logged after the outputs went out (off the latency path), at arrival time
            if self.nodelog.active:
                self.nodelog.input(self.input_topics_resolved(stream), msg_type, data,
                                   arrival_ns)

    def _process(self, stream: str, msg_type: type, data: bytes, arrival_ns: int) -> None:
        topic = self.input_topics_resolved(stream)
        try:
            stamp_s, values = self.inputs.decode(stream, msg_type, data, topic=topic,
                                                 arrival_ns=arrival_ns)
        except (FdiError, ValueError, TypeError, IndexError, KeyError) as exc:
            self.counters["conversion_errors"] += 1
            self.get_logger().warning(
                f"{topic}: message ignored ({exc}); "
                f"{self.counters['conversion_errors']} so far", throttle_duration_sec=2.0)
            return
        core = self.core
        newest = core.newest_stamp_s
        try:
            outputs = core.ingest(stream, stamp_s, values)
            if core.resets != self._resets_seen:     # before the outputs meet the table
                self._note_reset(newest, stamp_s)
            self._publish(outputs)
        except (ArithmeticError, ValueError, IndexError, KeyError, TypeError) as exc:
            # a numerical surprise in the core must not kill the onboard FDI: count, report
            self.counters["internal_errors"] += 1
            self.get_logger().error(
                f"{topic}: FDI evaluation failed ({type(exc).__name__}: "
                f"{exc}); {self.counters['internal_errors']} so far",
                throttle_duration_sec=5.0)
        if core.newest_stamp_s != newest:
            self._newest_arrival = time.monotonic()
        self._warn_on_new_counts()

    def input_topics_resolved(self, stream: str) -> str:
        """The resolved (remapped) topic name of a stream's subscription."""
        return self._resolved.get(stream, self.input_topics[stream])

    def _note_reset(self, newest: float | None, stamp_s: float) -> None:
        """The core reset itself (its restart rule, ``fdi/core.py``): count and say so."""
        self._resets_seen = self.core.resets
        self.counters["resets"] += 1
        back = f"from {newest:.3f} s " if newest is not None else ""
        self.get_logger().warning(
            f"message time went back {back}to {stamp_s:.3f} s after all inputs were STALE "
            f"(restarted source): FDI state reset ({self.counters['resets']} resets)")
        self.recovery = _recovery_engine(self.core)    # the table restarts with it

    def _publish(self, outputs: Sequence[FdiOutput]) -> None:
        assert self.builder is not None
        for out in outputs:
            self.counters["outputs"] += 1
            sent = []
            for key, msg in self.builder.iter_build(
                    out, extra_diagnostics=lambda: (self._node_status(),), wanted=self._wanted):
                sent.append((key, self._send(key, msg)))
            if out.reconstructed and self._recon_pubs is not None:
                self._recon_pubs.publish(out)
            if self.recovery is not None:
                sent.extend(self._send_actions(out))
            self._log_outputs(sent, self._now_ns())

    def _send_actions(self, out: FdiOutput) -> list[tuple[str, Any]]:
        """Run the recovery table over this tick; publish each fired action (fdi/actions)."""
        from std_msgs.msg import String

        sent = []
        for action in self.recovery.step(out):
            msg = String(data=action.to_text())
            sent.append((ACTIONS_KEY, self._send(ACTIONS_KEY, msg)))
            self.counters["actions"] = self.counters.get("actions", 0) + 1
            self.get_logger().warning(
                f"recovery action {action.seq}: {action.kind.value} {action.target} "
                f"(rule {action.rule}, diagnosis [{', '.join(action.diagnosis)}])")
        return sent

    def _wanted(self, key: str) -> bool:
        """Whether to build this tick's ``key`` message: the MCAP log records every output
        message, subscribed or not; without a log only a topic with a subscriber gets one (a
        late subscriber gets every tick from the next one on; docs/ros.md)."""
        return self.nodelog.active or self._pubs[key].get_subscription_count() > 0

    def _node_status(self) -> Any:
        from diagnostic_msgs.msg import DiagnosticStatus

        counters: dict[str, Any] = dict(self.counters)
        counters.update({f"core.{k}": v for k, v in self.core.stats.items()})
        counters["rss_kib"] = rss_kib()
        counters["qos_depth"] = history_depth(self.values["qos_depth"],
                                            reliable=self.values["qos_reliability"] == "reliable")
        counters.update(self.nodelog.status())
        if self.nodelog.error is not None:
            return node_status(counters, level=DiagnosticStatus.ERROR,
                               message=f"log failing: {self.nodelog.error}", prefix=self.prefix)
        return node_status(counters, prefix=self.prefix)

    def _warn_on_new_counts(self) -> None:
        # only the warning counters are compared (``samples`` changes on every message)
        stats = {k: v for k, v in self.core.stats.items() if k in WARNING_COUNTERS}
        if stats != self._last_stats:
            changed = {k: v for k, v in stats.items() if self._last_stats.get(k) != v and v}
            self._last_stats = stats
            if changed:
                self.get_logger().warning(f"input warnings (counts): {changed}",
                                          throttle_duration_sec=2.0)

    def _on_stale_timer(self) -> None:
        self.nodelog.check()
        newest = self.core.newest_stamp_s if self.core is not None else None
        if newest is None:
            return
        silence = time.monotonic() - self._newest_arrival
        if silence < self.values["input_timeout_s"]:
            return
        outputs = self.core.stale_check(newest + silence)
        if outputs:
            self._publish(outputs)
            last = outputs[-1]
            if all(v == StreamState.STALE for v in last.stream_status.values()):
                self.get_logger().warning("all inputs STALE", throttle_duration_sec=5.0)

    def _refresh_interface(self) -> None:
        """At configure: read the interface again if ``model`` or ``interface`` changed while
        unconfigured (or could not be read before); its ``topics.<stream>`` parameters follow
        (a stream's parameter kept when the new interface has that stream too).

        Raises:
            FdiError: the files cannot be read (configure fails, naming them).
        """
        key = (self.values["model"], self.values["interface"])
        if key == self._interface_key and self.interface_error is None:
            return
        self._interface_key = key
        try:
            interface = node_interface(self.values)
        except FdiError as exc:
            self.interface_error = exc
            raise
        self.interface_error = None
        new = topic_params(interface)
        for name in [n for n in self._specs if n.startswith("topics.") and n not in new]:
            self.undeclare_parameter(name)
            del self._specs[name]
            self.values.pop(name, None)
        fresh = {n: spec for n, spec in new.items() if not self.has_parameter(n)}
        self._specs.update(new)
        self._declaring = True
        try:
            self.values.update(declare_all(self, fresh))
        finally:
            self._declaring = False
        self.interface = interface
        self.inputs = InputPath(codecs(interface))
        self.input_topics = {s: self.values[f"topics.{s}"] for s in self.codecs}
        self.get_logger().info(f"interface {interface.name} ({interface.source}): inputs "
                               f"{', '.join(self.input_topics.values())}")
        stray = sorted(n for n in self._parameter_overrides
                       if n.startswith("topics.") and not self.has_parameter(n))
        if stray:     # given at start for the former interface: said, not silently dropped
            self.get_logger().warning(f"start-time override(s) {', '.join(stray)} ignored: "
                                      f"{self._explain_unknown(stray[0])}")

    def _lifecycle_state(self) -> str:
        return str(self._state_machine.current_state[1])

    def _on_set_parameters(self, params: list[Any]) -> Any:
        """Accept a write only in the states its parameter allows (``ParamSpec.read_at``:
        docs/ros.md, Parameters), with a checked value; then the node reads it where it reads
        that parameter (``on_configure``, ``on_activate`` or at once)."""
        from rcl_interfaces.msg import SetParametersResult

        state = self._lifecycle_state()
        for param in params:
            name = param.name
            if name in ("use_sim_time", "start_type_description_service") \
                    or name.startswith(QOS_PREFIX):
                continue     # rclpy's own (qos_overrides: declared read-only by rclpy)
            spec = self._specs.get(name)
            if spec is None:
                return SetParametersResult(successful=False,
                                           reason=f"unknown parameter '{name}'")
            if not self._declaring:
                reason = write_refusal(name, spec, state)
                if reason is not None:
                    return SetParametersResult(successful=False, reason=reason)
            try:
                check_value(name, param.value, specs=self._specs)
            except FdiError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        for param in params:
            spec = self._specs.get(param.name)
            if spec is None or self._declaring:
                continue
            value = param.value
            if isinstance(spec.default, float) and isinstance(value, int):
                value = float(value)
            self.values[param.name] = value
            if param.name == "diagnostics_period_s" and self.builder is not None:
                self.builder.diagnostics_period_s = float(value)
        return SetParametersResult(successful=True)

    def close(self) -> str:
        """Finalize the MCAP log (summary, statistics, footer). Safe to call twice.

        Returns:
            One line saying what became of the log ("" when there was none). A log that cannot
            be finalised (disk full) is reported, never raised: the FDI stops cleanly anyway.
        """
        line = self.nodelog.close()
        if line:
            self.get_logger().info(line)
        return line


EXECUTOR_ENV = "SPACECRAFT_FDI_EXECUTOR"
"""Environment variable choosing fdi_node's executor: ``events`` (default) or ``single``."""


def make_executor() -> Executor:
    """fdi_node's executor: rclpy's EventsExecutor (``rclpy.experimental``, in Jazzy's
    rclpy 7.1) unless ``SPACECRAFT_FDI_EXECUTOR=single`` or this rclpy lacks it, then the
    SingleThreadedExecutor. Each tick takes four input callbacks; the SingleThreadedExecutor
    rebuilds its wait set of every entity (parameter and lifecycle services, QoS event
    handlers, timer) in Python around them, the EventsExecutor dispatches from C++: about
    half the node's added latency (bench/RESULTS.md, docs/ros.md).

    Raises:
        ConfigError: ``SPACECRAFT_FDI_EXECUTOR`` is neither ``events`` nor ``single``.
    """
    choice = os.environ.get(EXECUTOR_ENV, "events").strip().lower() or "events"
    if choice not in ("events", "single"):
        raise ConfigError(f"{EXECUTOR_ENV}={choice!r}: expected 'events' or 'single'")
    if choice == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:  # an rclpy without it: the Python executor
            pass
        else:
            return EventsExecutor()
    return SingleThreadedExecutor()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``ros2 run spacecraft_fdi fdi_node``; returns the exit code.

    Exit codes: 0 after SIGINT/SIGTERM or the lifecycle shutdown transition (log finalised,
    or its state said), 2 for bad or unknown parameters, files, or a failed autostart.
    """
    from spacecraft_fdi.ros.paramsfile import check_params_files

    try:   # rcl parses params files in C: check them first for one-line errors
        check_params_files(list(args) if args is not None else sys.argv)
        gcpolicy.apply()
    except FdiError as exc:
        print(f"fdi_node: error: {exc}", file=sys.stderr, flush=True)
        return 2
    # SIGINT/SIGTERM are ours, not rclpy's: rclpy's handlers shut the context down at once, so
    # the line saying what became of the MCAP log could no longer reach /rosout ("Failed to
    # publish log message to rosout: publisher's context is invalid"). Ours raise
    # KeyboardInterrupt until the node spins (a signal during the residual generation stops
    # it), then only ask the spin loop to end; the log is finalised and said with the context
    # still valid, and the context is shut down last.
    rclpy.init(args=list(args) if args is not None else None,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    spinning = threading.Event()

    def on_signal(signum: int, _frame: Any) -> None:
        stop.set()
        if not spinning.is_set():
            raise KeyboardInterrupt

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        executor = make_executor()
        node = FdiNode()
    except FdiError as exc:
        print(f"fdi_node: error: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        return 0
    rc = 0
    try:
        if node.values["autostart"]:
            transitions: tuple[Callable[[], TransitionCallbackReturn], ...] = (
                node.trigger_configure, node.trigger_activate)
            for transition in transitions:
                if transition() != SUCCESS:
                    print(f"fdi_node: error: {node.error or 'lifecycle transition failed'}",
                          file=sys.stderr, flush=True)
                    rc = 2
                    break
        if rc == 0 and not stop.is_set():
            executor.add_node(node)
            spinning.set()
            while not node.finalized.done() and node.context.ok() and not stop.is_set():
                executor.spin_once(timeout_sec=0.2)
            # finalized by a change_state request: let its response and transition event out
            deadline = time.monotonic() + 0.3
            while node.context.ok() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass   # SIGINT while the residuals were being generated, or while spinning
    except RCLError:
        if node.context.ok():
            raise
    finally:
        spinning.clear()
        try:
            node.close()        # logs what became of the MCAP log (also on /rosout)
            node.destroy_node()
        finally:
            rclpy.try_shutdown()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    return rc


if __name__ == "__main__":
    sys.exit(main())
