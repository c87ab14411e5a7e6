# SPDX-License-Identifier: Apache-2.0
"""Bags to stream samples: the adapter between rosbag2 MCAP files and the ROS-free replay.

:func:`read_bag_checked` converts every sensor message exactly as ``fdi_node`` does
(:class:`spacecraft_fdi.bag.convert.StreamCodec`, driven by the interface file) and reports
what is wrong with the bag (:class:`BagReport`); :func:`read_bag_samples` is the same
reading, strict about malformed messages, without the report; :func:`replay_bag` reads a bag
and runs :func:`spacecraft_fdi.fdi.replay.replay_samples` on it.

What the report checks (design notes: ``docs/fault-catalogue.md``, ``docs/detection.md``):

* **file level** (from :mod:`spacecraft_fdi.bag.reader`): a file without summary (truncated or
  written by a killed process) read up to its last complete record; log times that go back
  in file order; files of a rosbag2 directory not listed in ``metadata.yaml`` or missing;
* **malformed messages**: a sensor message that does not convert (a JointState without
  wheel1..3, with a joint named twice or with mismatched lengths, CDR that does not
  deserialise, bytes that are not one whole message of the declared type: cut short, or
  with bytes after it, e.g. an Imu under a Vector3Stamped channel,
  :func:`spacecraft_fdi.bag.cdr.length_problem`) is skipped and counted with its log time
  and reason, never decoded into values, as ``fdi_node`` skips and counts it
  (``conversion_errors``), so the node's own log always replays. A topic of the wrong
  *type* is still an error: that is a different bag, not a bad message;
* **per stream**, from the message stamps in log-time order: no message at all; zero
  (unset) stamps (every stamp 0, or a 0 after the stream's first sample: a first stamp of 0
  is a simulation clock starting at 0); single stamps far ahead of both neighbours (spikes,
  then left out of the checks below); stamps going back (or repeating); **sample gaps**:
  intervals between successive new stamps longer than :data:`GAP_FACTOR` × the stream's
  median interval (its nominal period, estimated from the bag), with the samples they lose;
  a stream starting later or ending earlier than the bag by more than that.

Times in warnings are seconds from the bag start (``BagSamples.start_s``, the replay
summary's ``start_stamp``: the same clock as its ``alarms``), except log times (the MCAP log
clock, absolute seconds), which say so.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spacecraft_fdi.contract import FdiConfig, FdiOutput, Interface
from spacecraft_fdi.errors import BagError, MessageError
from spacecraft_fdi.fdi.replay import (
    COMMANDS_TOPIC,
    TRUTH_FAULTS_TOPIC,
    BagSamples,
    ReplayResult,
    replay_samples,
)

GAP_FACTOR = 1.5
"""A sample gap is an interval longer than this many nominal (median) periods."""
MAX_LISTED = 100
"""At most this many gaps (and skipped-message log times) are listed per stream in the JSON
(the counts are always complete)."""
_SHOWN = 5
"""Times named in a warning line."""


@dataclass(frozen=True)
class BagWarning:
    """One thing wrong with a bag that replay goes on with (``--strict``: exit 2).

    ``kind``: ``truncated``, ``summary_unreadable``, ``log_time_back``, ``unlisted_file``,
    ``missing_file``, ``chunk_index``, ``summary_channels``, ``chunk_crc_missing`` (file
    level), ``malformed`` (messages skipped), ``missing_stream``,
    ``zero_stamps``, ``stamp_spikes``, ``stamps_back``, ``gaps``, ``late_start``,
    ``early_end`` (per stream).
    ``source``: the file or topic at fault. ``time_s``: s from the bag start (stamp clock);
    ``log_time_s``: absolute MCAP log time (s); ``count``: how many occurrences;
    ``times``: their times (s from bag start, or log times for ``malformed``,
    ``zero_stamps``, ``log_time_back``), at most :data:`MAX_LISTED`.
    """

    kind: str
    source: str
    message: str
    time_s: float | None = None
    log_time_s: float | None = None
    count: int = 1
    times: tuple[float, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The replay JSON's ``warnings`` entry."""
        out: dict[str, Any] = {"kind": self.kind, "source": self.source, "count": self.count,
                               "message": self.message}
        if self.time_s is not None:
            out["time"] = round(self.time_s, 6)
        if self.log_time_s is not None:
            out["log_time"] = round(self.log_time_s, 6)
        if self.times:
            out["times"] = [round(t, 6) for t in self.times]
        return out


@dataclass(frozen=True)
class StreamGaps:
    """Sample gaps of one stream (from its stamps; ``period_s`` = median interval, s)."""

    topic: str
    samples: int
    period_s: float | None
    count: int = 0
    missing_samples: int = 0
    longest_s: float = 0.0
    gaps: tuple[tuple[float, float], ...] = ()
    """``(time_s from bag start of the last sample before the gap, gap length_s)``, at most
    :data:`MAX_LISTED`."""

    def to_dict(self) -> dict[str, Any]:
        """The replay JSON's ``stream_gaps`` entry."""
        return {"topic": self.topic, "samples": self.samples,
                "period_s": None if self.period_s is None else round(self.period_s, 9),
                "count": self.count, "missing_samples": self.missing_samples,
                "longest_s": round(self.longest_s, 6),
                "gaps": [{"time": round(t, 6), "length_s": round(d, 6)} for t, d in self.gaps]}


@dataclass(frozen=True)
class BagReport:
    """What :func:`read_bag_checked` found wrong with a bag."""

    warnings: tuple[BagWarning, ...] = ()
    stream_gaps: dict[str, StreamGaps] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    """topic -> malformed messages skipped."""

    def summary_fields(self) -> dict[str, Any]:
        """``warnings`` and ``stream_gaps`` for the replay JSON."""
        return {"warnings": [w.to_dict() for w in self.warnings],
                "stream_gaps": {s: g.to_dict() for s, g in self.stream_gaps.items()}}


@dataclass(frozen=True)
class CheckedBag:
    """Samples and report of :func:`read_bag_checked`."""

    samples: BagSamples
    report: BagReport


def read_bag_samples(path: str | Path | Sequence[str | Path], *,
                     topics: dict[str, str] | None = None, fast: bool = True,
                     crc_check: bool = True, interface: Interface | None = None) -> BagSamples:
    """Read the sensor streams (and ``/truth/faults`` if present) of a bag, strictly: a
    malformed sensor message raises (see :func:`read_bag_checked` for the lenient reading
    with a report, what ``replay`` and ``calibrate`` use).

    Raises:
        BagError: unreadable bag (CRC mismatch, corrupt chunk...), or none of the sensor
            topics in it.
        MessageError: a sensor message of the wrong type or with bad joint names.
    """
    return _read(path, topics=topics, fast=fast, crc_check=crc_check, skip_malformed=False,
                 interface=interface).samples


def read_bag_checked(path: str | Path | Sequence[str | Path], *,
                     topics: dict[str, str] | None = None, fast: bool = True,
                     crc_check: bool = True, interface: Interface | None = None) -> CheckedBag:
    """Read the sensor streams (and ``/truth/faults`` if present) of a bag, and check it.

    Only the sensor topics and ``/truth/faults`` are read (other chunks are skipped through
    the MCAP chunk index). Each sensor message goes through its stream's
    :meth:`~spacecraft_fdi.bag.convert.StreamCodec.cdr_decoder` when the bag's schema is the
    installed definition (exactly the ``(stamp, values)`` of ``deserialize_message`` +
    ``decode``, strict), else, or for any buffer the fast decoder does not accept, through
    ``deserialize_message`` + :meth:`~spacecraft_fdi.bag.convert.StreamCodec.decode` (the
    ``fdi_node`` path); a message that path refuses is skipped and reported. Header-less
    streams (``stamp: receipt``) are stamped with the message's log time.
    ``fast=False`` takes the generic path for every message.

    Args:
        path: ``.mcap`` file, rosbag2 directory or list of split files.
        topics: stream -> topic (default: the interface's topics).
        fast: Use the fast CDR decoders where they apply (default).
        crc_check: Check chunk CRCs (and data/summary CRCs where stored); default on.
        interface: The streams (default: the packaged probe's interface).

    Raises:
        BagError: unreadable bag (CRC mismatch, corrupt chunk, not MCAP...), or no message
            on any sensor topic (every sensor message malformed included).
        MessageError: a sensor topic of the wrong message type.
    """
    return _read(path, topics=topics, fast=fast, crc_check=crc_check, skip_malformed=True,
                 interface=interface)


def _read(path: str | Path | Sequence[str | Path], *, topics: dict[str, str] | None,
          fast: bool, crc_check: bool, skip_malformed: bool,
          interface: Interface | None = None) -> CheckedBag:
    from spacecraft_fdi.bag.cdr import length_problem, require_definition
    from spacecraft_fdi.bag.convert import (
        codecs,
        default_interface,
        truth_faults_active,
        truth_faults_active_cdr,
    )
    from spacecraft_fdi.bag.reader import ReadIssue, read_bag_raw
    from spacecraft_fdi.bag.schema import message_class

    iface = interface if interface is not None else default_interface()
    table = codecs(iface)
    topic_map = dict(topics or iface.topics)
    by_topic = {t: s for s, t in topic_map.items()}
    samples: list[tuple[str, float, tuple[float, ...]]] = []
    stamps: dict[str, list[float]] = {s: [] for s in topic_map}
    zeros: dict[str, list[int]] = {}
    skipped: dict[str, list[tuple[int, str]]] = {}
    onset = None
    wanted = [*by_topic, TRUTH_FAULTS_TOPIC, COMMANDS_TOPIC]
    resets: list[int] = []
    classes: dict[str, Any] = {}
    decoders: dict[tuple[str, str, bytes], Any] = {}
    issues: list[ReadIssue] = []

    def decode(topic: str, msgtype: str, data: bytes) -> Any:
        # rclpy (~0.1 s to import) only when a message has no raw-CDR path
        from rclpy.serialization import deserialize_message

        cls = classes.get(msgtype)
        if cls is None:
            cls = message_class(msgtype)
            require_definition(msgtype)   # BagError (not skipped): no .msg to check with
            classes[msgtype] = cls
        # rclpy ignores what follows the fields it reads: the length is checked first
        problem = length_problem(msgtype, data)
        if problem is not None:
            raise MessageError(f"{_where(path)}topic '{topic}': {problem}")
        try:
            return deserialize_message(data, cls)
        except Exception as exc:  # noqa: BLE001 - rclpy raises plain exceptions
            raise BagError(f"{_where(path)}topic '{topic}': cannot deserialise a {msgtype}: "
                           f"{exc}") from None

    append = samples.append
    arrivals: list[float] = []
    arrive = arrivals.append
    # Ground truth is only decoded until the onset is found, from raw CDR first. Before the
    # onset the truth messages are byte for byte the same but for the stamp (CDR bytes 4-12,
    # the header's sec and nanosec): a buffer equal to the last quiet one outside those bytes
    # decodes to the same "no fault active" and is skipped without decoding.
    quiet: tuple[str, bytes, bytes] | None = None
    for log_time, topic, msgtype, data, schema in read_bag_raw(
            path, topics=wanted, crc_check=crc_check, issues=issues):
        if topic == COMMANDS_TOPIC:
            # an operator command fdi_node executed (its fdi/reset service): the replay clears
            # detection before the samples logged after it, as the node did
            command = _command(bytes(data), msgtype)
            if command is None:
                skipped.setdefault(topic, []).append(
                    (log_time, "not a spacecraft_fdi/command/1 JSON std_msgs/msg/String"))
            elif command == "reset":
                resets.append(len(samples))
            continue
        if topic == TRUTH_FAULTS_TOPIC:
            if onset is None:
                if quiet is not None and quiet[0] == msgtype and data[12:] == quiet[2] and \
                        data[:4] == quiet[1]:
                    continue
                got_truth = truth_faults_active_cdr(msgtype, data) if fast else None
                try:
                    stamp, active = got_truth if got_truth is not None else \
                        truth_faults_active(decode(topic, msgtype, data))
                except (BagError, MessageError, KeyError, ValueError, TypeError,
                        AttributeError) as exc:
                    if not skip_malformed:
                        raise
                    skipped.setdefault(topic, []).append((log_time, _reason(exc, topic)))
                    continue
                if active:
                    onset = stamp
                elif got_truth is not None and len(data) > 12:
                    quiet = (msgtype, bytes(data[:4]), bytes(data[12:]))
            continue
        stream = by_topic[topic]
        codec = table[stream]
        key = (topic, msgtype, schema)
        try:
            fastdec = decoders[key]
        except KeyError:
            if msgtype != codec.msgtype:
                raise MessageError(f"{_where(path)}topic '{topic}': expected a "
                                   f"{codec.msgtype}, got {msgtype}") from None
            fastdec = decoders[key] = (codec.cdr_decoder(msgtype, schema) if fast else None)
        got = fastdec(data) if fastdec is not None else None
        if got is None:
            try:
                ns, vals = codec.decode(decode(topic, msgtype, data), topic=topic,
                                        receipt_ns=log_time)
                stamp = ns * 1e-9
            except (BagError, MessageError) as exc:
                if not skip_malformed:
                    raise
                skipped.setdefault(topic, []).append((log_time, _reason(exc, topic)))
                continue
        else:
            stamp, vals = got[0] * 1e-9, got[1]
        seen = stamps[stream]
        if stamp == 0.0 and seen:   # a first stamp of 0 is sim time starting at 0
            zeros.setdefault(stream, []).append(log_time)
        append((stream, stamp, vals))
        arrive(log_time * 1e-9)
        seen.append(stamp)
    if not samples:
        lost = (f" ({sum(map(len, skipped.values()))} malformed messages skipped)"
                if skipped else "")
        raise BagError(f"{path}: none of the topics {sorted(by_topic)} has a message{lost} "
                       "(is this a spacecraft_fdi bag? see the README's topic table)")
    data_out = BagSamples(samples=samples, fault_onset_s=onset,
                          counts={s: len(v) for s, v in stamps.items()},
                          table=dict(iface.streams_table), resets=tuple(resets),
                          arrivals=arrivals)
    report = _report(data_out, topic_map, stamps, zeros, skipped, issues)
    return CheckedBag(samples=data_out, report=report)


def _command(data: bytes, msgtype: str) -> str | None:
    """The ``command`` of a ``/fdi/commands`` message (``std_msgs/msg/String`` holding
    ``{"schema": "spacecraft_fdi/command/1", "command": ...}``), or ``None`` if it is not one."""
    import json

    from spacecraft_fdi.bag.cdr import read_string_message

    if msgtype != "std_msgs/msg/String":
        return None
    text = read_string_message(data)
    if text is None or len(text) > 4096:
        return None
    try:
        doc = json.loads(text)
    except ValueError:
        return None
    if not isinstance(doc, dict) or doc.get("schema") != "spacecraft_fdi/command/1":
        return None
    command = doc.get("command")
    return command if isinstance(command, str) else None


def _median(x: Any) -> float:
    """``numpy.median`` of a non-empty 1-D array of finite numbers, the same number (the
    middle one, or the mean of the middle two), without the 20 ms of importing numpy.ma that
    the first ``numpy.median`` of a process costs (its NaN check)."""
    import numpy as np

    s = np.sort(np.asarray(x, dtype=float))
    n = s.size
    return float(s[n // 2]) if n % 2 else float((s[n // 2 - 1] + s[n // 2]) / 2.0)


def _where(path: Any) -> str:
    return f"{path}: " if isinstance(path, (str, Path)) else ""


def _reason(exc: Exception, topic: str) -> str:
    """The error's text after its ``[FILE: ]topic 'T': `` prefix (the warning names both)."""
    text = str(exc)
    prefix = f"topic '{topic}': "
    i = text.find(prefix)
    return text[i + len(prefix):] if i >= 0 else text


def _times(ts: Sequence[float]) -> str:
    shown = ", ".join(f"{t:.3f}" for t in ts[:_SHOWN])
    return shown + (f", ... ({len(ts) - _SHOWN} more)" if len(ts) > _SHOWN else "")


def _report(data: BagSamples, topic_map: dict[str, str], stamps: dict[str, list[float]],
            zeros: dict[str, list[int]], skipped: dict[str, list[tuple[int, str]]],
            issues: Sequence[Any]) -> BagReport:
    import numpy as np

    arrays = {s: np.asarray(v, dtype=float) for s, v in stamps.items()}
    # = data.start_s (the min over every sample), from the arrays: 10x faster
    start = min((float(a.min()) for a in arrays.values() if a.size), default=0.0)
    warnings: list[BagWarning] = []
    for i in issues:
        warnings.append(BagWarning(
            i.kind, i.topic or i.path, i.message, count=i.count,
            log_time_s=None if i.log_time_ns is None else i.log_time_ns * 1e-9))
    for topic, items in skipped.items():
        reasons = sorted({r for _t, r in items})
        lt = [t * 1e-9 for t, _r in items]
        more = f"; and {len(reasons) - 1} other kinds" if len(reasons) > 1 else ""
        warnings.append(BagWarning(
            "malformed", topic,
            f"topic '{topic}': skipped {len(items)} malformed messages ({reasons[0]}{more}) "
            f"at log times {_times(lt)} s", log_time_s=lt[0], count=len(items),
            times=tuple(lt[:MAX_LISTED])))
    gaps_out: dict[str, StreamGaps] = {}
    spans: dict[str, tuple[float, float, float]] = {}
    for stream, topic in topic_map.items():
        name = f"stream '{stream}' (topic {topic})"
        st = arrays[stream]
        if st.size == 0:
            lost = len(skipped.get(topic, ()))
            why = f"all {lost} of its messages malformed" if lost else "no message"
            warnings.append(BagWarning(
                "missing_stream", topic,
                f"{name}: {why} in the bag: every residual that reads it stays STALE"))
            gaps_out[stream] = StreamGaps(topic=topic, samples=0, period_s=None)
            continue
        keep = st != 0.0
        keep[0] = True
        nz = st[keep] if keep.any() and st.any() else st[:0]
        z = zeros.get(stream, [])
        if z:
            lt = [t * 1e-9 for t in z]
            what = (f"every stamp is 0 ({st.size} messages)" if nz.size == 0 else
                    f"{len(z)} of {st.size} stamps are 0 after the first, at log times "
                    f"{_times(lt)} s")
            warnings.append(BagWarning(
                "zero_stamps", topic, f"{name}: {what} (header.stamp unset)",
                log_time_s=lt[0], count=len(z), times=tuple(lt[:MAX_LISTED])))
        if nz.size == 0:
            gaps_out[stream] = StreamGaps(topic=topic, samples=int(st.size), period_s=None)
            continue
        nz = _drop_spikes(nz, name, start, warnings, topic)
        run_max = np.maximum.accumulate(nz)
        back = np.flatnonzero(nz[1:] <= run_max[:-1]) + 1   # not newer than all before it
        if back.size:
            bt = nz[back] - start
            first = int(back[0])
            warnings.append(BagWarning(
                "stamps_back", topic,
                f"{name}: {back.size} stamps not newer than an earlier one (going back or "
                f"repeated), first at t={bt[0]:.3f} s after t={run_max[first - 1] - start:.3f} s",
                time_s=float(bt[0]), count=int(back.size),
                times=tuple(float(t) for t in bt[:MAX_LISTED])))
        adv = np.concatenate(([True], nz[1:] > run_max[:-1]))
        seq = nz[adv]                              # what the core uses: strictly increasing
        d = np.diff(seq)
        period = _median(d) if d.size else None
        g = StreamGaps(topic=topic, samples=int(st.size), period_s=period)
        if period is not None and period > 0.0:
            spans[stream] = (float(seq[0]), float(seq[-1]), period)
            big = np.flatnonzero(d > GAP_FACTOR * period)
            if big.size:
                lengths = d[big]
                missing = int(np.sum(np.maximum(np.rint(lengths / period) - 1, 1)))
                at = seq[big] - start
                g = StreamGaps(topic=topic, samples=int(st.size), period_s=period,
                               count=int(big.size), missing_samples=missing,
                               longest_s=float(lengths.max()),
                               gaps=tuple((float(t), float(x)) for t, x in
                                          zip(at[:MAX_LISTED], lengths[:MAX_LISTED],
                                              strict=True)))
                k = int(np.argmax(lengths))
                warnings.append(BagWarning(
                    "gaps", topic,
                    f"{name}: {big.size} sample gaps (> {GAP_FACTOR:g} x its {period:.4g} s "
                    f"period, ~{missing} samples missing), the longest {lengths[k]:.3f} s "
                    f"after t={at[k]:.3f} s; at t={_times(list(at))} s",
                    time_s=float(at[0]), count=int(big.size),
                    times=tuple(float(t) for t in at[:MAX_LISTED])))
        gaps_out[stream] = g
    if spans:
        t0 = min(s[0] for s in spans.values())
        t1 = max(s[1] for s in spans.values())
        for stream, (a, b, period) in spans.items():
            topic = topic_map[stream]
            name = f"stream '{stream}' (topic {topic})"
            if a - t0 > GAP_FACTOR * period:
                warnings.append(BagWarning(
                    "late_start", topic, f"{name}: first sample at t={a - start:.3f} s, "
                    f"{a - t0:.3f} s after the first of the other streams", time_s=a - start))
            if t1 - b > GAP_FACTOR * period:
                warnings.append(BagWarning(
                    "early_end", topic, f"{name}: last sample at t={b - start:.3f} s, "
                    f"{t1 - b:.3f} s before the bag ends", time_s=b - start))
    return BagReport(warnings=tuple(warnings), stream_gaps=gaps_out,
                     skipped={t: len(v) for t, v in skipped.items()})


def _drop_spikes(nz: Any, name: str, start: float, warnings: list[BagWarning],
                 topic: str) -> Any:
    """Remove single stamps far ahead of both neighbours (the next stamp continues from the
    previous one), with a ``stamp_spikes`` warning: one bad stamp must not turn every later
    sample into "going back", nor make a gap of its jump (its place is a one-sample gap)."""
    import numpy as np

    if nz.size < 3:
        return nz
    d = np.diff(nz)
    pos = d[d > 0]
    if not pos.size:
        return nz
    limit = GAP_FACTOR * _median(pos)
    a, b, c = nz[:-2], nz[1:-1], nz[2:]
    spike = np.flatnonzero((b - a > limit) & (c < b) & (c >= a) & (c - a <= 2 * limit)) + 1
    if not spike.size:
        return nz
    ahead = nz[spike] - nz[spike - 1]
    at = nz[spike - 1] - start
    warnings.append(BagWarning(
        "stamp_spikes", topic,
        f"{name}: {spike.size} stamps far ahead of both neighbours (the largest "
        f"{ahead.max():.6g} s ahead), after t={_times(list(at))} s: left out (their place "
        "is a gap)",
        time_s=float(at[0]), count=int(spike.size),
        times=tuple(float(t) for t in at[:MAX_LISTED])))
    return np.delete(nz, spike)


def replay_bag(path: str | Path | Sequence[str | Path], *, config: FdiConfig,
               engine: str = "stream", callback: Callable[[FdiOutput], None] | None = None,
               topics: dict[str, str] | None = None, crc_check: bool = True) -> ReplayResult:
    """Read a bag and replay it (see :func:`replay_samples`). ``callback`` gets every
    :class:`FdiOutput` in tick order (the hook ``replay --out`` uses). The summary also
    holds ``warnings`` and ``stream_gaps`` (:meth:`BagReport.summary_fields`).

    Raises:
        BagError: unreadable bag or no sensor topic.
    """
    from spacecraft_fdi import native
    from spacecraft_fdi.fdi.pipeline import load_pipeline_interface

    with native.use(config.native):     # the bag's decoders and chunk scan too
        checked = read_bag_checked(path, topics=topics, crc_check=crc_check,
                                   interface=load_pipeline_interface(config))
    result = replay_samples(checked.samples, config=config, engine=engine, callback=callback)
    result.summary.update(checked.report.summary_fields())
    return result
