# SPDX-License-Identifier: Apache-2.0
"""Offline replay: run :class:`FdiCore` over recorded stream samples, as fast as it can.

ROS-free: the samples come from :func:`spacecraft_fdi.bag.samples.read_bag_samples` (our bags,
``ros2 bag record`` or ``rosbags``, converted exactly as ``fdi_node`` converts messages), and
:func:`spacecraft_fdi.bag.samples.replay_bag` does both. Ground truth (``/truth/faults``,
written by the simulator) gives the fault onset for ``detection_delay``.

Summary (``replay --json``) keys (JSON Schema ``config/schemas/replay_summary.schema.json``,
``spacecraft_fdi/results.py``):

* ``schema``: ``spacecraft_fdi/replay_summary/1``, the format's version;
* ``duration``: s between the first and the last sensor sample;
* ``first_alarm_time``: s from the first sensor sample to the first tick with a residual in
  FAULT or a signal-level monitor in alarm, or ``null``;
* ``fired``: sorted ids of the residuals that ever reached FAULT;
* ``alarms``: ``[{residual, time}]``, every transition into FAULT (time from bag start);
* ``candidates``: the final isolation: the candidate groups (each a sorted list of faults) at
  the end of the last alarm episode, ``[]`` when nothing fired (or nothing explains it);
* ``detection_delay``: ``first_alarm_time - fault_onset`` (s) when the bag has ground truth
  with a fault (else absent); ``fault_onset``: s from bag start;
* ``support``: candidate fault -> residuals supporting it (last episode);
* ``diagnoses``: the last episode's ranked minimal diagnoses (single and multiple faults, up
  to ``max_diagnosis_cardinality``), best first: ``[{faults, support, cardinality,
  monitor_hits, explained, posterior, tied, rank}]``; ``support`` maps each fault to the
  residuals and monitor evidence (``monitor:g1:FROZEN``) it explains;
* ``unexplained``: true when something fired (or a monitor alarmed) and no diagnosis within the
  cardinality bound explains the last episode (``candidates`` may be empty while a
  two-fault diagnosis explains it);
* ``monitor_alarms``: ``[{signal, verdict, time}]``, every transition of a signal-level
  monitor into an alarm (time from bag start);
* ``evidence``: residual -> the tests that fired it (``threshold``, ``cusum``, ``window``),
  over the whole run;
* ``episodes``: one per alarm episode ``{start, end, first_candidates, first_diagnosis,
  history: [{time, added, candidates, best}]}`` (times from bag start; ``end`` null while
  open): the diagnosis at first confirmed detection and how later evidence changed it;
* ``glitches``: per stream ``{samples: values rejected by the glitch gate, channels: {signal:
  count}}`` (``detection/glitch.py``: single samples implausible relative to their
  neighbours, replaced by their window's median before the filters and the monitors);
* ``reconstructed``: accommodation (``fdi/accommodation.py``), per reconstructed sensor
  signal ``{component, fault, stream, first_time, last_time, ticks, without, value, sigma,
  max_sigma, residuals, reasons}``: ticks with a value and ticks its unit was FAULT without one
  (``reasons`` says why); the stream engine only (the batch engine does not reconstruct: its
  ``reconstructed`` is ``{}``);
* ``arrs``, ``ticks``, ``stats`` (the core's counters), ``start_stamp`` (s, bag clock).

Example (skipped in the doctest run: it needs a recorded bag, e.g. from ``sim_node`` or
``spacecraft-fdi simulate``):
    >>> from spacecraft_fdi.bag.samples import replay_bag
    >>> result = replay_bag("case1.mcap", config=FdiConfig.default())   # doctest: +SKIP
    >>> result.summary["candidates"]                                    # doctest: +SKIP
    [['f_phi']]
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spacecraft_fdi.analysis.result import equation_sort_key
from spacecraft_fdi.contract import FdiConfig, FdiOutput
from spacecraft_fdi.detection.detector import DetectorOutput
from spacecraft_fdi.detection.diagnosis import Diagnosis
from spacecraft_fdi.fdi.core import FdiCore
from spacecraft_fdi.results import REPLAY_SUMMARY_SCHEMA

TRUTH_FAULTS_TOPIC = "/truth/faults"

COMMANDS_TOPIC = "/fdi/commands"
"""Where fdi_node publishes and logs the operator commands it executed (``reset``), as
``std_msgs/msg/String`` JSON of schema ``spacecraft_fdi/command/1``."""


@dataclass
class BagSamples:
    """A bag's stream samples in log-time order, and the ground-truth fault onset."""

    samples: list[tuple[str, float, tuple[float, ...]]]
    fault_onset_s: float | None = None
    counts: dict[str, int] = field(default_factory=dict)
    table: Mapping[str, Sequence[str]] = field(default_factory=dict)
    """Stream -> its signals (the interface's ``streams_table``)."""
    resets: tuple[int, ...] = ()
    """Operator resets recorded in the bag (``/fdi/commands``, :data:`COMMANDS_TOPIC`): each
    the index of the first sample logged after it; the replay clears detection there
    (:meth:`FdiCore.clear_detection`), as the node did."""
    arrivals: Sequence[float] = ()
    """Each sample's log (arrival) time (s), when the bag gave it: the replay runs the node's
    silence check where they show one (:func:`~spacecraft_fdi.fdi.batch.run_streaming`), so
    the core's restart rule applies as it did live."""

    @property
    def start_s(self) -> float | None:
        return min((s[1] for s in self.samples), default=None)

    def arrays(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per-stream ``(stamps_ns, values)`` for :func:`spacecraft_fdi.fdi.batch.run_batch`."""
        out: dict[str, tuple[list[int], list[tuple[float, ...]]]] = {s: ([], [])
                                                                     for s in self.table}
        for stream, stamp, vals in self.samples:
            out[stream][0].append(round(stamp * 1e9))
            out[stream][1].append(vals)
        return {s: (np.asarray(t, dtype=np.int64),
                    np.asarray(v, dtype=float).reshape(-1, len(self.table[s])))
                for s, (t, v) in out.items()}


@dataclass
class ReplayResult:
    """Outputs of a replay and its summary (``summary`` is the ``--json`` document)."""

    summary: dict[str, Any]
    outputs: list[FdiOutput]
    core: FdiCore | None
    actions: list[Any] = field(default_factory=list)
    """Recovery actions the model's recovery table fired (``recovery/engine.py``:
    :class:`~spacecraft_fdi.recovery.engine.FiredAction`), in firing order: what fdi_node
    publishes on ``fdi/actions`` for the same samples."""


class SummaryBuilder:
    """Accumulate outputs tick by tick; :meth:`result` gives the summary (module docstring)."""

    def __init__(self) -> None:
        self.fired: set[str] = set()
        self.alarms: list[tuple[str, float]] = []
        self.prev: set[str] = set()
        self.first_alarm: float | None = None
        self.final: tuple[tuple[str, ...], ...] = ()
        self.final_diag: tuple[Diagnosis, ...] = ()
        self.support: dict[str, list[str]] = {}
        self.unexplained = False
        self.ticks = 0
        self.mon_prev: dict[str, str] = {}
        self.mon_alarms: list[tuple[str, str, float]] = []
        self.evidence: dict[str, set[str]] = {}
        self.episodes: list[dict[str, Any]] = []
        self._ep_start: float | None = None
        self._last_stamp = 0.0
        self.estimates: dict[str, Any] = {}
        self.reconstructed: dict[str, dict[str, Any]] = {}

    @property
    def last_stamp_s(self) -> float:
        """Stamp of the last tick added, s (0.0 before any)."""
        return self._last_stamp

    def add(self, o: FdiOutput) -> None:
        self.add_at(o.stamp_s, o)

    def add_at(self, stamp_s: float, o: FdiOutput | DetectorOutput) -> None:
        """:meth:`add` of a tick given as its stamp (s) and what the summary reads of it: an
        :class:`FdiOutput` or the :class:`DetectorOutput` it wraps (the campaign's shared
        replay, :func:`~spacecraft_fdi.fdi.batch.run_batch_shared`)."""
        self.ticks += 1
        self._last_stamp = stamp_s
        if not (o.fired or o.monitors or o.evidence or o.candidates or o.diagnoses
                or o.estimates or self.prev or self.mon_prev) \
                and o.episode_start is None and self._ep_start is None:
            return      # a quiet tick after quiet ticks: nothing below would change
        now = set(o.fired)
        if now != self.prev:
            for rid in sorted(now - self.prev, key=equation_sort_key):
                self.alarms.append((rid, stamp_s))
            self.prev = now
        mons = o.monitors
        if mons or self.mon_prev:
            for sig, verdict in mons.items():
                if self.mon_prev.get(sig) != verdict:
                    self.mon_alarms.append((sig, verdict, stamp_s))
            self.mon_prev = dict(mons)
        if (now or mons) and self.first_alarm is None:
            self.first_alarm = stamp_s
        self.fired |= now
        for rid, tests in o.evidence.items():
            self.evidence.setdefault(rid, set()).update(tests)
        if o.episode_start != self._ep_start:
            if self._ep_start is not None and self.episodes:
                self.episodes[-1]["end"] = stamp_s
            self._ep_start = o.episode_start
            if o.episode_start is not None:
                self.episodes.append({"start": o.episode_start, "end": None,
                                      "first_candidates": None, "first_diagnosis": None,
                                      "history": []})
        if o.episode_start is not None and self.episodes:
            ep = self.episodes[-1]
            if ep["first_candidates"] is None and (o.candidates or o.diagnoses):
                ep["first_candidates"] = [list(g) for g in o.candidates]
                ep["first_diagnosis"] = list(o.diagnoses[0].faults) if o.diagnoses else []
            if len(o.history) != len(ep["history"]):
                ep["history"] = list(o.history)
        if now or o.candidates or o.diagnoses or mons:
            # inside an alarm episode: its latest isolation (empty = no single fault explains
            # the pattern); after the episode the last value is kept
            self.final = o.candidates
            self.final_diag = o.diagnoses
            self.support = {f: list(v) for f, v in o.support.items()}
            self.unexplained = not o.diagnoses
        if o.estimates:
            self.estimates = {f: dict(v) for f, v in o.estimates.items()}
        if isinstance(o, FdiOutput) and o.reconstructed:   # the campaign's shared replay
            self._add_reconstructed(o)                     # reconstructs nothing

    def _add_reconstructed(self, o: FdiOutput) -> None:
        """Accommodation (``fdi/accommodation.py``): per signal, the ticks with and without a
        value, the first and last, the residuals used and the reasons for none."""
        for sig, rec in o.reconstructed.items():
            e = self.reconstructed.setdefault(sig, {
                "component": rec.component, "fault": rec.fault, "stream": rec.stream,
                "first_time": None, "last_time": None, "ticks": 0, "without": 0,
                "value": None, "sigma": None, "max_sigma": None, "residuals": [],
                "reasons": []})
            if rec.value is None:
                e["without"] += 1
                if rec.reason not in e["reasons"]:
                    e["reasons"].append(rec.reason)
                continue
            j = rec.to_json()
            e["ticks"] += 1
            if e["first_time"] is None:
                e["first_time"] = o.stamp_s
            e["last_time"] = o.stamp_s
            e["value"], e["sigma"] = j["value"], j["sigma"]
            if j["sigma"] is not None:
                e["max_sigma"] = j["sigma"] if e["max_sigma"] is None else max(
                    e["max_sigma"], j["sigma"])
            if rec.residual not in e["residuals"]:
                e["residuals"].append(rec.residual)

    def result(self, *, residual_ids: Sequence[str], start_s: float, end_s: float,
               fault_onset_s: float | None = None) -> dict[str, Any]:
        first = None if self.first_alarm is None else self.first_alarm - start_s

        def rel(t: float | None) -> float | None:
            return None if t is None else round(t - start_s, 6)

        episodes = []
        for ep in self.episodes:
            episodes.append({
                "start": rel(ep["start"]), "end": rel(ep["end"]),
                "first_candidates": ep["first_candidates"] or [],
                "first_diagnosis": ep["first_diagnosis"] or [],
                "history": [{"time": rel(h.time_s), "added": list(h.added),
                             "candidates": [list(g) for g in h.candidates],
                             "best": list(h.best)} for h in ep["history"]],
            })
        out: dict[str, Any] = {
            "schema": REPLAY_SUMMARY_SCHEMA,
            "duration": round(end_s - start_s, 6),
            "first_alarm_time": None if first is None else round(first, 6),
            "fired": sorted(self.fired, key=equation_sort_key),
            "alarms": [{"residual": r, "time": round(t - start_s, 6)} for r, t in self.alarms],
            "candidates": [list(g) for g in self.final],
            "diagnoses": [d.to_json() for d in self.final_diag],
            "support": self.support,
            "unexplained": bool(self.fired or self.mon_alarms) and self.unexplained,
            "monitor_alarms": [{"signal": s, "verdict": v, "time": round(t - start_s, 6)}
                               for s, v, t in self.mon_alarms],
            "evidence": {r: sorted(v) for r, v in sorted(self.evidence.items(),
                                                         key=lambda kv: equation_sort_key(
                                                             kv[0]))},
            "estimates": self.estimates,
            "reconstructed": {sig: {**e, "first_time": rel(e["first_time"]),
                                    "last_time": rel(e["last_time"])}
                              for sig, e in self.reconstructed.items()},
            "episodes": episodes,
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
                   keep_outputs: bool = True, recovery: bool = True,
                   on_action: Callable[[Any], None] | None = None) -> ReplayResult:
    """Run the core over samples already read (``engine``: ``stream`` = :class:`FdiCore`,
    the node's code path; ``batch`` = :func:`~spacecraft_fdi.fdi.batch.run_batch`).

    With ``recovery`` the model's recovery table (``X/recovery/NAME.yaml``, when there is one:
    ``docs/recovery.md``) runs over the outputs as in fdi_node; the fired actions are in
    ``ReplayResult.actions`` and each goes to ``on_action`` right after its tick's
    ``callback``."""
    from spacecraft_fdi.fdi.batch import run_batch, run_streaming

    kept: list[FdiOutput] = []
    builder = SummaryBuilder()
    rec: list[Any] = []     # [RecoveryEngine] once the pipeline is known
    earlier: list[Any] = []  # actions fired before a restart (the node's table restarts too)
    resets = [0]

    def sink(o: FdiOutput) -> None:
        builder.add(o)
        if keep_outputs:
            kept.append(o)
        if callback is not None:
            callback(o)
        if rec:
            if core is not None and core.resets != resets[0]:   # the core's restart rule
                resets[0] = core.resets
                earlier.extend(rec[0].fired)
                rec[0] = _recovery_engine(core.pipeline)[0]
            for a in rec[0].step(o):
                if on_action is not None:
                    on_action(a)

    core: FdiCore | None = None
    glitches: dict[str, dict[str, int]] = {}
    if data.resets and engine != "stream":
        from spacecraft_fdi.errors import OptionError

        raise OptionError(f"the bag records {len(data.resets)} operator reset(s) "
                          f"({COMMANDS_TOPIC}); only the stream engine reproduces them: "
                          "use engine 'stream'")
    if engine == "stream":
        core = FdiCore(config)
        if recovery:
            rec.extend(_recovery_engine(core.pipeline))
        run_streaming(core, data.samples, callback=sink, keep=False, resets=data.resets,
                      arrivals=data.arrivals if len(data.arrivals) == len(data.samples)
                      else None)
        ids = core.residual_ids
        stats = dict(core.stats)
        glitches = {s: dict(v) for s, v in core.glitches.items()}
    elif engine == "batch":
        from spacecraft_fdi.fdi.pipeline import build_pipeline

        pipe = build_pipeline(config)
        if recovery:
            rec.extend(_recovery_engine(pipe))
        run_batch(pipe, data.arrays(), callback=sink, glitches=glitches)
        ids = pipe.residual_ids
        stats = {"samples": len(data.samples),
                 "glitches": sum(sum(v.values()) for v in glitches.values()),
                 "loop_failures": sum(getattr(pipe.bank, "last_loop_failures", ()))}
    else:
        raise ValueError(f"engine must be 'stream' or 'batch', got {engine!r}")
    start = data.start_s or 0.0
    end = max((s[1] for s in data.samples), default=start)
    summary = builder.result(residual_ids=ids, start_s=start, end_s=end,
                             fault_onset_s=data.fault_onset_s)
    summary["stats"] = stats
    summary["glitches"] = glitch_summary(glitches)
    summary["start_stamp"] = start
    return ReplayResult(summary=summary, outputs=kept, core=core,
                        actions=[*earlier, *rec[0].fired] if rec else [])


def _recovery_engine(pipe: Any) -> list[Any]:
    """``[RecoveryEngine]`` of the pipeline's model's recovery table, ``[]`` without one."""
    from spacecraft_fdi.recovery import RecoveryEngine, table_for_pipeline

    table = table_for_pipeline(pipe)
    return [RecoveryEngine(table)] if table is not None else []


def glitch_summary(counts: Mapping[str, Mapping[str, int]]) -> dict[str, Any]:
    """The summary's ``glitches``: stream -> ``{samples, channels}`` (values rejected by the
    glitch gate; the streams of ``counts``, every one listed).

    Example:
        >>> glitch_summary({"wheels": {"varpi1": 1, "varpi2": 0}})
        {'wheels': {'samples': 1, 'channels': {'varpi1': 1, 'varpi2': 0}}}
    """
    return {s: {"samples": int(sum(c.values())), "channels": {k: int(v) for k, v in c.items()}}
            for s, c in counts.items()}
