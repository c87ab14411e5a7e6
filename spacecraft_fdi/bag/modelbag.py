# SPDX-License-Identifier: Apache-2.0
"""Write a model-driven simulation (``spacecraft_fdi.modelsim``) to a rosbag2 MCAP.

Topics and message types come from the interface (``config/interfaces/NAME.yaml``): each
stream's samples (:func:`spacecraft_fdi.modelsim.stream_samples`) are encoded with the
interface's field paths by :class:`spacecraft_fdi.bag.convert.StreamCodec` (its fast CDR
encoder where the layout is one :mod:`spacecraft_fdi.bag.cdr` knows, else the message class
and rclpy serialisation); the log time of each message is its sample stamp. Every stream is
written at its interface ``rate_hz`` on the scenario's grid (a 1 Hz thermistor beside 10 Hz
streams: every tenth instant; :func:`~spacecraft_fdi.modelsim.streams.stream_samples`), without
the samples a ``dropout`` fault removed.

Ground truth (``truth=True``), once per sample after the streams of that instant:

* ``/truth/faults`` -- ``diagnostic_msgs/msg/DiagnosticArray``, one status per interface
  component, as the probe's simulator writes it: name ``truth/<component>``, hardware_id the
  component's (else its name), level ERROR while a scenario fault acts on the component's
  fault symbol else OK, values ``active`` (``1``/``0``) and ``deviation`` (the fault symbol's
  value, ``repr`` of a float);
* ``/truth/states`` -- ``std_msgs/msg/Float64MultiArray``: ``data`` = the true states, one
  ``layout.dim`` entry per state (``label`` = the state's name, ``size`` 1, ``stride`` 1), in
  the compiled model's state order. Header-less: the stamp is the log time.

Speed: the truth messages are serialised with rclpy once, then re-stamped (``/truth/faults``,
while no component's truth changes) or refilled in place (``/truth/states``: ``data`` is the
message's last field, so its doubles are the last bytes); bench/bench_modelsim.py.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from spacecraft_fdi.bag.convert import StreamCodec
from spacecraft_fdi.bag.schema import message_class
from spacecraft_fdi.bag.writer import BagWriter, serialize
from spacecraft_fdi.contract import Interface
from spacecraft_fdi.modelsim import SimResult, component_truth, stream_samples

TRUTH_FAULTS_TOPIC = "/truth/faults"
TRUTH_STATES_TOPIC = "/truth/states"
_DIAG = "diagnostic_msgs/msg/DiagnosticArray"
_F64MA = "std_msgs/msg/Float64MultiArray"
_STAMP = struct.Struct("<iI")
"""``header.stamp`` (sec, nanosec) right after the 4-byte little-endian CDR encapsulation."""


def write_model_bag(result: SimResult, interface: Interface, out_path: str | Path, *,
                    truth: bool = True, compression: str = "zstd") -> dict[str, int]:
    """Write ``result`` to ``out_path`` with ``interface``'s topics; return ``{topic: count}``.

    Raises:
        InterfaceError: a stream carries a signal the simulated model does not produce.
        BagError: a message type without an installed Python class, a bad compression name.
        OSError: the file cannot be written.
    """
    streams = stream_samples(result, interface)
    writers: list[tuple[str, str, Callable[[int, Sequence[float]], bytes] | None,
                        StreamCodec, Any, list[int]]] = []
    for stream in interface.streams:
        codec = StreamCodec(stream)
        st, vals = streams[stream.name]
        writers.append((stream.topic, stream.msgtype, codec.cdr_encoder(), codec, vals,
                        [*st.tolist(), -1]))
    cursor = [0] * len(writers)
    comps = component_truth(result, interface) if truth else {}
    hw = {c.name: c.hardware_id or c.name for c in interface.components}
    counts: dict[str, int] = {}
    with BagWriter(out_path, compression=compression) as bag:
        for topic, msgtype, _enc, _codec, _values, _st in writers:
            bag.add_topic(topic, msgtype)
        if truth:
            bag.add_topic(TRUTH_FAULTS_TOPIC, _DIAG)
            bag.add_topic(TRUTH_STATES_TOPIC, _F64MA)
            n_states = len(result.states)
            states_msg = _states_message(result.states)
            states_msg.data = [0.0] * n_states
            states_cdr = bytearray(serialize(states_msg)[1])
            states_pack = struct.Struct(f"<{n_states}d")
            states = np.array([result.truth[s] for s in result.states]).reshape(n_states, -1)
            diag = _diagnostics()
        reuse: dict[str, Any] = {}
        last_rows: list[tuple[str, str, bool, float]] | None = None
        last_diag = bytearray()
        for k, ns in enumerate(result.stamps_ns.tolist()):
            for w, (topic, msgtype, enc, codec, values, stamps) in enumerate(writers):
                j = cursor[w]
                if stamps[j] != ns:
                    continue
                cursor[w] = j + 1
                row = values[j].tolist()
                if enc is not None:
                    bag.write_serialized(topic, msgtype, enc(ns, row), ns)
                else:
                    reuse[topic] = codec.encode(ns, row, out=reuse.get(topic))
                    bag.write(topic, reuse[topic], ns)
                counts[topic] = counts.get(topic, 0) + 1
            if not truth:
                continue
            rows = [(name, hw[name], bool(ct.active[k]), float(ct.value[k]))
                    for name, ct in comps.items()]
            if rows != last_rows:     # else only the stamp changes: patch the last bytes
                last_rows = rows
                last_diag = bytearray(serialize(diag(ns, rows))[1])
            else:
                _STAMP.pack_into(last_diag, 4, *divmod(ns, 1_000_000_000))
            bag.write_serialized(TRUTH_FAULTS_TOPIC, _DIAG, bytes(last_diag), ns)
            if n_states:   # data is the message's last field: its doubles end the bytes
                states_pack.pack_into(states_cdr, len(states_cdr) - 8 * n_states,
                                      *states[:, k].tolist())
            bag.write_serialized(TRUTH_STATES_TOPIC, _F64MA, bytes(states_cdr), ns)
            counts[TRUTH_FAULTS_TOPIC] = counts.get(TRUTH_FAULTS_TOPIC, 0) + 1
            counts[TRUTH_STATES_TOPIC] = counts.get(TRUTH_STATES_TOPIC, 0) + 1
    return counts


def _states_message(states: Sequence[str]) -> Any:
    cls = message_class(_F64MA)
    dim = message_class("std_msgs/msg/MultiArrayDimension")
    msg = cls()
    msg.layout.dim = [dim(label=s, size=1, stride=1) for s in states]
    return msg


def _diagnostics() -> Callable[[int, list[tuple[str, str, bool, float]]], Any]:
    array = message_class(_DIAG)
    status = message_class("diagnostic_msgs/msg/DiagnosticStatus")
    kv = message_class("diagnostic_msgs/msg/KeyValue")
    time = message_class("builtin_interfaces/msg/Time")
    ok, error = status.OK, status.ERROR

    def build(ns: int, rows: list[tuple[str, str, bool, float]]) -> Any:
        msg = array()
        sec, nsec = divmod(ns, 1_000_000_000)
        msg.header.stamp = time(sec=sec, nanosec=nsec)
        for name, hardware_id, active, value in rows:
            msg.status.append(status(
                level=error if active else ok, name=f"truth/{name}", hardware_id=hardware_id,
                message="fault active" if active else "no fault",
                values=[kv(key="active", value="1" if active else "0"),
                        kv(key="deviation", value=repr(value))]))
        return msg
    return build
