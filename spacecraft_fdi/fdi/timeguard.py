# SPDX-License-Identifier: Apache-2.0
"""Stamp guard: which samples enter the alignment, and where a new segment starts.

One bad stamp must not make the core evaluate a tick per period across the gap it opens (one
gyro message stamped 1e5 s ahead once meant a million ticks, a gigabyte and a node deaf to
SIGINT), nor make it ignore everything that follows. The guard keeps a *clock*, the latest
accepted stamp of the streams the residuals read, and judges every sample against it:

* a sample not later than its stream's previous accepted stamp is ``duplicate`` /
  ``out_of_order`` (ignored and counted, as before) unless it is more than
  ``max_time_jump_s`` behind the clock (a jump back, below);
* a sample more than ``max_time_jump_s`` ahead of the clock, or behind it, is held in its
  stream's *quarantine* (bounded, :data:`QUARANTINE`) and counted (``time_jump``). A stamp that
  one stream alone got wrong stays there: that stream goes STALE, the others carry on;
* when the quarantined samples of a strict majority of the read streams agree (their first
  stamps within ``max_time_jump_s`` of each other), the whole system jumped (a bag with a
  two-day gap, a restarted simulator, a link that came back after a long outage): a **new
  segment** starts there. The core finishes the old segment, restarts the alignment and the
  residual filters as at start-up (warm-up INVALID), keeps the detector's state and counters,
  and then ingests the released samples (``segments`` counts them).

Every accepted sample moves the clock by at most ``max_time_jump_s``, so the work per sample is
bounded by ``max_time_jump_s * eval_rate_hz`` ticks. The batch engine runs the same guard over
the samples in stamp order, so both engines see the same samples and the same segments.

Example:
    >>> g = StampGuard(("a", "b", "c"), jump_ns=10)
    >>> [g.accept(s, t)[0] for s, t in (("a", 0), ("b", 1), ("c", 2), ("a", 500))]
    ['accept', 'accept', 'accept', 'quarantine']
    >>> g.accept("b", 501)[0]
    'segment'
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence

QUARANTINE = 64
"""Samples kept per stream while its stamps disagree with the clock."""

ACCEPT, REJECT, QUARANTINED, SEGMENT = "accept", "reject", "quarantine", "segment"
_NONE: tuple[tuple[str, int, object], ...] = ()   # nothing released (every sample but a segment's)


class StampGuard:
    """The stamp policy of the module docstring, stream by stream.

    Args:
        used: Streams the residuals read (they drive the clock and vote for segments).
        jump_ns: ``max_time_jump_s`` in ns.
    """

    def __init__(self, used: Iterable[str], *, jump_ns: int) -> None:
        self.used = frozenset(used)
        self.jump_ns = int(jump_ns)
        self.clock: int | None = None
        self.last: dict[str, int] = {}
        self.quarantine: dict[str, deque[tuple[int, object]]] = {}
        self.counts = {"duplicate": 0, "out_of_order": 0, "time_jump": 0, "segments": 0}

    def accept(self, stream: str, ns: int, payload: object = None
               ) -> tuple[str, Sequence[tuple[str, int, object]]]:
        """Judge one sample.

        Returns:
            ``(verdict, released)``: ``accept`` (use it), ``reject`` (duplicate or out of order,
            counted), ``quarantine`` (held, counted) or ``segment`` (a new segment starts: the
            caller finishes the old one, resets, and ingests ``released`` = ``(stream, ns,
            payload)`` in stamp order, this sample among them).
        """
        clock = self.clock
        jump = self.jump_ns
        prev = self.last.get(stream)
        if clock is not None and (ns > clock + jump or ns < clock - jump):
            if stream not in self.used and prev is not None and abs(ns - prev) <= jump \
                    and ns > prev:
                # an unread stream on its own consistent clock: not our business
                self.last[stream] = ns
                return ACCEPT, _NONE
            q = self.quarantine.setdefault(stream, deque(maxlen=QUARANTINE))
            if q and ns <= q[-1][0]:
                self.counts["duplicate" if ns == q[-1][0] else "out_of_order"] += 1
                return REJECT, _NONE
            q.append((ns, payload))
            self.counts["time_jump"] += 1
            released = self._vote()
            if released is None:
                return QUARANTINED, _NONE
            self.counts["segments"] += 1
            return SEGMENT, released
        if prev is not None and ns <= prev:
            self.counts["duplicate" if ns == prev else "out_of_order"] += 1
            return REJECT, _NONE
        self.last[stream] = ns
        if stream in self.used and (clock is None or ns > clock):
            self.clock = ns
        # a stream back in line with the clock forgets its quarantine
        if stream in self.quarantine:
            del self.quarantine[stream]
        return ACCEPT, _NONE

    def _vote(self) -> list[tuple[str, int, object]] | None:
        voters = [s for s in self.used if s in self.last or s in self.quarantine]
        heads = sorted((q[0][0], s) for s, q in self.quarantine.items() if q and s in self.used)
        if not heads:
            return None
        need = len(voters) // 2 + 1
        best: list[str] = []
        for i in range(len(heads)):   # largest cluster of first stamps within jump_ns
            group = [s for t, s in heads if heads[i][0] <= t <= heads[i][0] + self.jump_ns]
            if len(group) > len(best):
                best = group
        if len(best) < need:
            return None
        released: list[tuple[str, int, object]] = []
        for s in best:
            released.extend((s, t, p) for t, p in self.quarantine.pop(s))
        released.sort(key=lambda r: r[1])
        self.clock = None
        self.last = {}
        return released
