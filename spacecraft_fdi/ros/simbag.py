"""Write a simulation to a rosbag2 MCAP: exactly the samples sim_node publishes, plus truth."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from spacecraft_fdi.bag import BagWriter
from spacecraft_fdi.ros.convert import msgtype_of_stream, sample_to_msg, topic_of, truth_to_msg
from spacecraft_fdi.sim import SENSOR_STREAMS, TRUTH_STREAMS, Simulator


def write_sim_bag(path: str | Path, simulator: Simulator, *, compression: str = "zstd",
                  progress: Callable[[float], None] | None = None) -> dict[str, int]:
    """Run ``simulator`` and write every sample to ``path``; return ``{topic: count}``.

    ``progress`` (optional) is called with the simulated time (s from start) about every 10 s
    of simulated time.
    """
    counts: dict[str, int] = {}
    start_ns = round(simulator.config.start_time * 1e9)
    next_report = 0
    with BagWriter(path, compression=compression) as bag:
        for stream in (*SENSOR_STREAMS, *(TRUTH_STREAMS if simulator.truth else ())):
            bag.add_topic(topic_of(stream), msgtype_of_stream(stream))
        reuse: dict[str, object] = {}
        topics = {s: topic_of(s) for s in (*SENSOR_STREAMS, *TRUTH_STREAMS)}
        for sample in simulator.events():
            stream = sample.stream
            topic = topics[stream]
            if stream in reuse:
                fill = sample_to_msg if stream in SENSOR_STREAMS else truth_to_msg
                msg = fill(stream, sample.stamp_s, sample.values, stamp_ns=sample.stamp_ns,
                           out=reuse[stream])
            elif stream in SENSOR_STREAMS:
                msg = reuse[stream] = sample_to_msg(stream, sample.stamp_s, sample.values,
                                                    stamp_ns=sample.stamp_ns)
            else:
                msg = truth_to_msg(stream, sample.stamp_s, sample.values, stamp_ns=sample.stamp_ns)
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
