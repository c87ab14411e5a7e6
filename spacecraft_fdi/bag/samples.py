"""Bags to stream samples: the adapter between rosbag2 MCAP files and the ROS-free replay.

:func:`read_bag_samples` converts every sensor message exactly as ``fdi_node`` does
(:mod:`spacecraft_fdi.ros.convert`); :func:`replay_bag` reads a bag and runs
:func:`spacecraft_fdi.fdi.replay.replay_samples` on it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from spacecraft_fdi.errors import BagError
from spacecraft_fdi.fdi.core import FdiConfig, FdiOutput
from spacecraft_fdi.fdi.replay import (
    TRUTH_FAULTS_TOPIC,
    BagSamples,
    ReplayResult,
    replay_samples,
)
from spacecraft_fdi.signals import DEFAULT_TOPICS


def read_bag_samples(path: str | Path | Sequence[str | Path], *,
                     topics: dict[str, str] | None = None, fast: bool = True) -> BagSamples:
    """Read the sensor streams (and ``/truth/faults`` if present) of a bag.

    Only the sensor topics and ``/truth/faults`` are read (other chunks are skipped through
    the MCAP chunk index). Each sensor message goes through
    :func:`spacecraft_fdi.ros.convert.cdr_sample_decoder` when the bag's schema is the
    installed definition (exactly the ``(stamp, values)`` of ``deserialize_message`` +
    ``msg_to_sample``, strict), else, or for any buffer the fast decoder does not accept,
    through ``deserialize_message`` + :func:`~spacecraft_fdi.ros.convert.msg_to_sample`
    (the ``fdi_node`` path). ``fast=False`` takes the generic path for every message.

    Args:
        path: ``.mcap`` file, rosbag2 directory or list of split files.
        topics: stream -> topic (default :data:`spacecraft_fdi.signals.DEFAULT_TOPICS`).
        fast: Use the fast CDR decoders where they apply (default).

    Raises:
        BagError: unreadable bag, or none of the sensor topics in it.
        MessageError: a sensor message of the wrong type or with bad joint names.
    """
    from rclpy.serialization import deserialize_message

    from spacecraft_fdi.bag import read_bag_raw
    from spacecraft_fdi.bag.schema import message_class
    from spacecraft_fdi.ros.convert import cdr_sample_decoder, msg_to_sample, msg_to_truth

    topic_map = dict(topics or DEFAULT_TOPICS)
    by_topic = {t: s for s, t in topic_map.items()}
    samples: list[tuple[str, float, tuple[float, ...]]] = []
    counts = {s: 0 for s in topic_map}
    onset = None
    wanted = [*by_topic, TRUTH_FAULTS_TOPIC]
    classes: dict[str, Any] = {}
    decoders: dict[tuple[str, str, bytes], Any] = {}

    def decode(topic: str, msgtype: str, data: bytes) -> Any:
        cls = classes.get(msgtype)
        if cls is None:
            cls = classes[msgtype] = message_class(msgtype)
        try:
            return deserialize_message(data, cls)
        except Exception as exc:  # noqa: BLE001 - rclpy raises plain exceptions
            raise BagError(f"{path}: topic '{topic}': cannot deserialise a {msgtype}: "
                           f"{exc}") from None

    append = samples.append
    # raw CDR first: ground truth is only decoded until the onset is found
    for _log_time, topic, msgtype, data, schema in read_bag_raw(path, topics=wanted):
        if topic == TRUTH_FAULTS_TOPIC:
            if onset is None:
                stamp, vals = msg_to_truth("truth_faults", decode(topic, msgtype, data))
                n = len(vals) // 2
                if any(v != 0.0 for v in vals[:n]):
                    onset = stamp
            continue
        stream = by_topic[topic]
        key = (topic, msgtype, schema)
        try:
            fastdec = decoders[key]
        except KeyError:
            fastdec = decoders[key] = (cdr_sample_decoder(stream, msgtype, schema)
                                       if fast else None)
        got = fastdec(data) if fastdec is not None else None
        if got is None:
            stamp, vals = msg_to_sample(stream, decode(topic, msgtype, data), topic=topic)
        else:
            stamp, vals = got[0] * 1e-9, got[1]
        append((stream, stamp, vals))
        counts[stream] += 1
    if not samples:
        raise BagError(f"{path}: none of the topics {sorted(by_topic)} has a message "
                       "(is this a spacecraft_fdi bag? see the README's topic table)")
    return BagSamples(samples=samples, fault_onset_s=onset, counts=counts)


def replay_bag(path: str | Path | Sequence[str | Path], *, config: FdiConfig,
               engine: str = "stream", callback: Callable[[FdiOutput], None] | None = None,
               topics: dict[str, str] | None = None) -> ReplayResult:
    """Read a bag and replay it (see :func:`replay_samples`). ``callback`` gets every
    :class:`FdiOutput` in tick order (the hook ``replay --out`` uses).

    Raises:
        BagError: unreadable bag or no sensor topic.
    """
    data = read_bag_samples(path, topics=topics)
    return replay_samples(data, config=config, engine=engine, callback=callback)
