"""Offline replay: run :class:`FdiCore` over a recorded rosbag2 MCAP, as fast as it can.

Messages are read with :func:`spacecraft_fdi.bag.read_bag` (our bags, ``ros2 bag record`` or
``rosbags``), converted with :func:`spacecraft_fdi.ros.convert.msg_to_sample` exactly as
``fdi_node`` converts them, and fed in log-time order to :meth:`FdiCore.ingest`. Ground truth
(``/truth/faults``, written by the simulator) gives the fault onset for ``detection_delay``.

Summary (``replay --json``) keys:

* ``duration``: s between the first and the last sensor sample;
* ``first_alarm_time``: s from the first sensor sample to the first tick with a residual in
  FAULT, or ``null``;
* ``fired``: sorted ids of the residuals that ever reached FAULT;
* ``alarms``: ``[{residual, time}]``, every transition into FAULT (time from bag start);
* ``candidates``: the final isolation: the candidate groups (each a sorted list of faults) at
  the end of the last alarm episode, ``[]`` when nothing fired (or nothing explains it);
* ``detection_delay``: ``first_alarm_time - fault_onset`` (s) when the bag has ground truth
  with a fault (else absent); ``fault_onset``: s from bag start;
* ``support``: candidate fault -> residuals supporting it (last episode);
* ``unexplained``: true when the last episode's fired pattern matches no single fault;
* ``arrs``, ``ticks``, ``stats`` (the core's counters), ``start_stamp`` (s, bag clock).

Example:
    >>> result = replay_bag("case1.mcap", config=FdiConfig.default())   # doctest: +SKIP
    >>> result.summary["candidates"]                                    # doctest: +SKIP
    [['f_phi']]
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from spacecraft_fdi.analysis.result import equation_sort_key
from spacecraft_fdi.errors import BagError
from spacecraft_fdi.fdi.core import FdiConfig, FdiCore, FdiOutput
from spacecraft_fdi.signals import DEFAULT_TOPICS, STREAMS

TRUTH_FAULTS_TOPIC = "/truth/faults"


@dataclass
class BagSamples:
    """A bag's stream samples in log-time order, and the ground-truth fault onset."""

    samples: list[tuple[str, float, tuple[float, ...]]]
    fault_onset_s: float | None = None
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def start_s(self) -> float | None:
        return min((s[1] for s in self.samples), default=None)

    def arrays(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per-stream ``(stamps_ns, values)`` for :func:`spacecraft_fdi.fdi.batch.run_batch`."""
        out: dict[str, tuple[list[int], list[tuple[float, ...]]]] = {s: ([], []) for s in STREAMS}
        for stream, stamp, vals in self.samples:
            out[stream][0].append(round(stamp * 1e9))
            out[stream][1].append(vals)
        return {s: (np.asarray(t, dtype=np.int64),
                    np.asarray(v, dtype=float).reshape(-1, len(STREAMS[s])))
                for s, (t, v) in out.items()}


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


@dataclass
class ReplayResult:
    """Outputs of a replay and its summary (``summary`` is the ``--json`` document)."""

    summary: dict[str, Any]
    outputs: list[FdiOutput]
    core: FdiCore | None


class SummaryBuilder:
    """Accumulate outputs tick by tick; :meth:`result` gives the summary (module docstring)."""

    def __init__(self) -> None:
        self.fired: set[str] = set()
        self.alarms: list[tuple[str, float]] = []
        self.prev: set[str] = set()
        self.first_alarm: float | None = None
        self.final: tuple[tuple[str, ...], ...] = ()
        self.support: dict[str, list[str]] = {}
        self.unexplained = False
        self.ticks = 0

    def add(self, o: FdiOutput) -> None:
        self.ticks += 1
        now = set(o.fired)
        if now != self.prev:
            for rid in sorted(now - self.prev, key=equation_sort_key):
                self.alarms.append((rid, o.stamp_s))
            self.prev = now
        if now and self.first_alarm is None:
            self.first_alarm = o.stamp_s
        self.fired |= now
        if now or o.candidates:
            # inside an alarm episode: its latest isolation (empty = no single fault explains
            # the pattern); after the episode the last value is kept
            self.final = o.candidates
            self.support = {f: list(v) for f, v in o.support.items()}
            self.unexplained = not o.candidates

    def result(self, *, residual_ids: Sequence[str], start_s: float, end_s: float,
               fault_onset_s: float | None = None) -> dict[str, Any]:
        first = None if self.first_alarm is None else self.first_alarm - start_s
        out: dict[str, Any] = {
            "duration": round(end_s - start_s, 6),
            "first_alarm_time": None if first is None else round(first, 6),
            "fired": sorted(self.fired, key=equation_sort_key),
            "alarms": [{"residual": r, "time": round(t - start_s, 6)} for r, t in self.alarms],
            "candidates": [list(g) for g in self.final],
            "support": self.support,
            "unexplained": bool(self.fired) and self.unexplained,
            "arrs": list(residual_ids),
            "ticks": self.ticks,
        }
        if fault_onset_s is not None:
            out["fault_onset"] = round(fault_onset_s - start_s, 6)
            out["detection_delay"] = (None if first is None
                                      else round(first - (fault_onset_s - start_s), 6))
        return out


def summarize(outputs: Iterable[FdiOutput], *, residual_ids: Sequence[str], start_s: float,
              end_s: float, fault_onset_s: float | None = None) -> dict[str, Any]:
    """Build the replay summary (keys in the module docstring) from a sequence of outputs."""
    b = SummaryBuilder()
    for o in outputs:
        b.add(o)
    return b.result(residual_ids=residual_ids, start_s=start_s, end_s=end_s,
                    fault_onset_s=fault_onset_s)


def replay_samples(data: BagSamples, *, config: FdiConfig, engine: str = "stream",
                   callback: Callable[[FdiOutput], None] | None = None,
                   keep_outputs: bool = True) -> ReplayResult:
    """Run the core over samples already read (``engine``: ``stream`` = :class:`FdiCore`,
    the node's code path; ``batch`` = :func:`~spacecraft_fdi.fdi.batch.run_batch`)."""
    from spacecraft_fdi.fdi.batch import run_batch, run_streaming

    kept: list[FdiOutput] = []
    builder = SummaryBuilder()

    def sink(o: FdiOutput) -> None:
        builder.add(o)
        if keep_outputs:
            kept.append(o)
        if callback is not None:
            callback(o)

    core: FdiCore | None = None
    if engine == "stream":
        core = FdiCore(config)
        run_streaming(core, data.samples, callback=sink)
        ids = core.residual_ids
        stats = dict(core.stats)
    elif engine == "batch":
        from spacecraft_fdi.fdi.setup import build_pipeline

        pipe = build_pipeline(config)
        run_batch(pipe, data.arrays(), callback=sink)
        ids = pipe.residual_ids
        stats = {"samples": len(data.samples)}
    else:
        raise ValueError(f"engine must be 'stream' or 'batch', got {engine!r}")
    start = data.start_s or 0.0
    end = max((s[1] for s in data.samples), default=start)
    summary = builder.result(residual_ids=ids, start_s=start, end_s=end,
                             fault_onset_s=data.fault_onset_s)
    summary["stats"] = stats
    summary["start_stamp"] = start
    return ReplayResult(summary=summary, outputs=kept, core=core)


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
