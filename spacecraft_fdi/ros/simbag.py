# SPDX-License-Identifier: Apache-2.0
"""Write a simulation to a rosbag2 MCAP: exactly the samples sim_node publishes, plus truth.

Hot path: the sensor streams and the numeric truth streams are encoded straight from the
sample values with :mod:`spacecraft_fdi.bag.cdr` (precompiled layouts of the same messages
:func:`~spacecraft_fdi.ros.convert.sample_to_msg` / ``truth_to_msg`` build: identical to their
rclpy serialisation except that alignment padding is zero instead of uninitialised memory);
``/truth/faults`` (DiagnosticArray, one message a second) goes through rclpy. When the
installed message definitions are not the layouts ``cdr`` knows, every stream takes the rclpy
path (``fast=False`` forces it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from spacecraft_fdi.bag import BagWriter, cdr
from spacecraft_fdi.bag.convert import codecs, default_interface
from spacecraft_fdi.contract import Interface
from spacecraft_fdi.ros.convert import (
    FRAME_TRUTH,
    msgtype_of_stream,
    sample_to_msg,
    topic_of,
    truth_to_msg,
)
from spacecraft_fdi.sim import SENSOR_STREAMS, TRUTH_STREAMS, Simulator
from spacecraft_fdi.sim.names import WHEEL_JOINTS

Encoder = Callable[[int, Sequence[float]], bytes]
"""``(stamp_ns, values) -> CDR bytes`` of one stream sample."""

_NO_ORIENTATION = (-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
_ZERO9 = (0.0,) * 9
_ZERO3 = (0.0, 0.0, 0.0)
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


def fast_encoders(interface: Interface | None = None) -> dict[str, Encoder]:
    """Stream -> fast CDR encoder for the streams whose message layout :mod:`cdr` knows (the
    interface's streams through :meth:`~spacecraft_fdi.bag.convert.StreamCodec.cdr_encoder`,
    and ``truth_angular_velocity``, ``truth_attitude``, ``truth_wheels``); each gives the
    bytes of ``serialize(sample_to_msg(stream, ...))`` (``truth_to_msg`` for truth) up to
    padding.

    Example:
        >>> enc = fast_encoders()["uv_sensor"]
        >>> len(enc(1_500_000_000, (0.01, -0.02)))
        52
    """
    out: dict[str, Encoder] = {}
    for name, codec in codecs(interface or default_interface()).items():
        enc = codec.cdr_encoder()
        if enc is not None:
            out[name] = enc
    v3s = cdr.encode_vector3_stamped
    js = cdr.encode_joint_state
    div = divmod
    giga = 1_000_000_000
    if cdr.layout_matches("geometry_msgs/msg/Vector3Stamped"):
        def vec3(ns: int, v: Sequence[float]) -> bytes:
            sec, nsec = div(ns, giga)
            return v3s(sec, nsec, FRAME_TRUTH, float(v[0]), float(v[1]), float(v[2]))
        out["truth_angular_velocity"] = vec3
        out["truth_attitude"] = vec3
    if cdr.layout_matches("sensor_msgs/msg/JointState"):
        def truth_wheels(ns: int, v: Sequence[float]) -> bytes:
            sec, nsec = div(ns, giga)
            return js(sec, nsec, FRAME_TRUTH, WHEEL_JOINTS, (), [float(x) for x in v[:3]],
                      [float(x) for x in v[3:6]])
        out["truth_wheels"] = truth_wheels
    return out


def write_sim_bag(path: str | Path, simulator: Simulator, *, compression: str = "zstd",
                  progress: Callable[[float], None] | None = None,
                  fast: bool = True) -> dict[str, int]:
    """Run ``simulator`` and write every sample to ``path``; return ``{topic: count}``.

    ``progress`` (optional) is called with the simulated time (s from start) about every 10 s
    of simulated time. ``fast=False`` serialises every message with rclpy (the reference the
    fast encoders are tested against).
    """
    counts: dict[str, int] = {}
    start_ns = round(simulator.config.start_time * 1e9)
    next_report = 0
    encoders = fast_encoders() if fast else {}
    with BagWriter(path, compression=compression) as bag:
        for stream in (*SENSOR_STREAMS, *(TRUTH_STREAMS if simulator.truth else ())):
            bag.add_topic(topic_of(stream), msgtype_of_stream(stream))
        reuse: dict[str, object] = {}
        all_streams = (*SENSOR_STREAMS, *TRUTH_STREAMS)
        topics = {s: topic_of(s) for s in all_streams}
        msgtypes = {s: msgtype_of_stream(s) for s in all_streams}
        write_serialized = bag.write_serialized
        for sample in simulator.events():
            stream = sample.stream
            topic = topics[stream]
            enc = encoders.get(stream)
            if enc is not None:
                write_serialized(topic, msgtypes[stream], enc(sample.stamp_ns, sample.values),
                                 sample.stamp_ns)
            else:
                if stream in reuse:
                    fill = sample_to_msg if stream in SENSOR_STREAMS else truth_to_msg
                    msg = fill(stream, sample.stamp_s, sample.values, stamp_ns=sample.stamp_ns,
                               out=reuse[stream])
                elif stream in SENSOR_STREAMS:
                    msg = reuse[stream] = sample_to_msg(stream, sample.stamp_s, sample.values,
                                                        stamp_ns=sample.stamp_ns)
                else:
                    msg = truth_to_msg(stream, sample.stamp_s, sample.values,
                                       stamp_ns=sample.stamp_ns)
                    if stream != "truth_faults":
                        reuse[stream] = msg
                bag.write(topic, msg, sample.stamp_ns)
            counts[topic] = counts.get(topic, 0) + 1
            if progress is not None and sample.stamp_ns - start_ns >= next_report:
                progress((sample.stamp_ns - start_ns) * 1e-9)
                next_report += 10_000_000_000
    if progress is not None:
        progress(simulator.duration)
    return counts
