"""Offline replay: run :class:`FdiCore` over recorded stream samples, as fast as it can.

ROS-free: the samples come from :func:`spacecraft_fdi.bag.samples.read_bag_samples` (our bags,
``ros2 bag record`` or ``rosbags``, converted exactly as ``fdi_node`` converts messages), and
:func:`spacecraft_fdi.bag.samples.replay_bag` does both. Ground truth (``/truth/faults``,
written by the simulator) gives the fault onset for ``detection_delay``.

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
    >>> from spacecraft_fdi.bag.samples import replay_bag
    >>> result = replay_bag("case1.mcap", config=FdiConfig.default())   # doctest: +SKIP
    >>> result.summary["candidates"]                                    # doctest: +SKIP
    [['f_phi']]
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spacecraft_fdi.analysis.result import equation_sort_key
from spacecraft_fdi.fdi.core import FdiConfig, FdiCore, FdiOutput
from spacecraft_fdi.signals import STREAMS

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
