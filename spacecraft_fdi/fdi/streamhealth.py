# SPDX-License-Identifier: Apache-2.0
"""Per-stream frequency and timestamp status, as diagnostic_updater names them.

ROS users read a topic's health from ``diagnostic_updater``'s two standard tasks, and tools
(rqt_runtime_monitor, Foxglove's diagnostics panel, aggregator analyzers) show their keys; each
``streams/<stream>`` status of fdi_node carries the same keys, computed here without ROS
(ros/diagnostics_updater semantics, ``diagnostic_updater/_update_functions.py``, jazzy):

* **FrequencyStatus**: the arrivals counted over a window of the last :data:`WINDOW_REPORTS`
  reports (one report per ``/diagnostics`` emission): ``Events in window``, ``Events since
  startup``, ``Duration of window (s)``, ``Actual frequency (Hz)``, and from the interface's
  declared ``rate_hz`` ``Target frequency (Hz)``, ``Minimum acceptable frequency (Hz)`` and
  ``Maximum acceptable frequency (Hz)`` (the rate times ``1 -/+`` :data:`FREQ_TOLERANCE`). Its
  summary: ``No events recorded.``, ``Frequency too low.``, ``Frequency too high.`` or
  ``Desired frequency met``.
* **TimeStampStatus**: the delay ``arrival - stamp`` of the samples since the last report:
  ``Earliest timestamp delay:``, ``Latest timestamp delay:``, the acceptable bounds
  (:data:`MIN_ACCEPTABLE_DELAY_S`, :data:`MAX_ACCEPTABLE_DELAY_S`) and the counts of reports
  that saw a stamp too far in the future (``Early diagnostic update count:``), too far in the
  past (``Late ...``) or a zero stamp (``Zero seen ...``). Summary: ``Timestamps are
  reasonable.``, ``No data since last update.``, ``Timestamps too far in future seen.``,
  ``Timestamps too far in past seen.``, ``Zero timestamp seen.``.

Times are the caller's: the node passes its clock (sim time when ``use_sim_time``, so a run at
``real_time_factor`` 20 still measures the simulated rate), the replay the bag's log times.
Values are strings formatted as diagnostic_updater formats them (``%f``, ``%d``). The two
summaries are added as ``frequency_status`` and ``timestamp_status``; they do not change the
stream's level, which stays the core's OK/STALE/INVALID (a slow stream is STALE there once it
misses its timeout).

Example:
    >>> h = StreamHealth(rate_hz=10.0)
    >>> for k in range(1, 11):
    ...     h.tick(arrival_ns=k * 100_000_000 + 5_000_000, stamp_ns=k * 100_000_000)
    >>> kv = h.report(now_ns=1_050_000_000)
    >>> kv["frequency_status"], kv["Events in window"], kv["Target frequency (Hz)"]
    ('Desired frequency met', '10', '10.000000')
    >>> kv["timestamp_status"], kv["Latest timestamp delay:"]
    ('Timestamps are reasonable.', '0.005000')
"""

from __future__ import annotations

from collections import deque

WINDOW_REPORTS = 5
"""Reports the frequency window spans (diagnostic_updater's ``window_size``)."""

FREQ_TOLERANCE = 0.1
"""Relative tolerance on the declared rate (diagnostic_updater's ``tolerance``)."""

MIN_ACCEPTABLE_DELAY_S = -1.0
"""Earliest acceptable ``arrival - stamp`` (s; negative: a stamp in the future)."""

MAX_ACCEPTABLE_DELAY_S = 5.0
"""Latest acceptable ``arrival - stamp`` (s)."""


class StreamHealth:
    """Frequency and timestamp status of one stream (module docstring)."""

    def __init__(self, *, rate_hz: float | None, start_ns: int = 0) -> None:
        self.rate_hz = rate_hz if rate_hz is not None and rate_hz > 0 else None
        self.count = 0
        self._window: deque[tuple[int, int]] = deque([(start_ns, 0)], maxlen=WINDOW_REPORTS)
        self.early_count = self.late_count = self.zero_count = 0
        self._min_delta = self._max_delta = 0.0
        self._deltas_valid = False
        self._zero_seen = False

    def tick(self, *, arrival_ns: int, stamp_ns: int | None) -> None:
        """One sample arrived at ``arrival_ns`` with header stamp ``stamp_ns`` (``None``: a
        header-less type, no timestamp status)."""
        self.count += 1
        if stamp_ns is None:
            return
        if stamp_ns == 0:
            self._zero_seen = True
            return
        delta = (arrival_ns - stamp_ns) * 1e-9
        if not self._deltas_valid or delta > self._max_delta:
            self._max_delta = delta
        if not self._deltas_valid or delta < self._min_delta:
            self._min_delta = delta
        self._deltas_valid = True

    def report(self, *, now_ns: int) -> dict[str, str]:
        """The keys of both tasks at ``now_ns``; moves the frequency window and resets the
        timestamp extremes, as one diagnostic_updater update does."""
        then_ns, then_count = self._window[0]
        events = self.count - then_count
        window_s = (now_ns - then_ns) * 1e-9
        freq = events / window_s if window_s > 0 else 0.0
        self._window.append((now_ns, self.count))
        out: dict[str, str] = {}
        if events == 0:
            out["frequency_status"] = "No events recorded."
        elif self.rate_hz is not None and freq < self.rate_hz * (1 - FREQ_TOLERANCE):
            out["frequency_status"] = "Frequency too low."
        elif self.rate_hz is not None and freq > self.rate_hz * (1 + FREQ_TOLERANCE):
            out["frequency_status"] = "Frequency too high."
        else:
            out["frequency_status"] = "Desired frequency met"
        out["Events in window"] = f"{events:d}"
        out["Events since startup"] = f"{self.count:d}"
        out["Duration of window (s)"] = f"{window_s:f}"
        out["Actual frequency (Hz)"] = f"{freq:f}"
        if self.rate_hz is not None:
            out["Target frequency (Hz)"] = f"{self.rate_hz:f}"
            out["Minimum acceptable frequency (Hz)"] = f"{self.rate_hz * (1 - FREQ_TOLERANCE):f}"
            out["Maximum acceptable frequency (Hz)"] = f"{self.rate_hz * (1 + FREQ_TOLERANCE):f}"
        status = "Timestamps are reasonable."
        if not self._deltas_valid and not self._zero_seen:
            status = "No data since last update."
        else:
            if self._deltas_valid and self._min_delta < MIN_ACCEPTABLE_DELAY_S:
                status = "Timestamps too far in future seen."
                self.early_count += 1
            if self._deltas_valid and self._max_delta > MAX_ACCEPTABLE_DELAY_S:
                status = "Timestamps too far in past seen."
                self.late_count += 1
            if self._zero_seen:
                status = "Zero timestamp seen."
                self.zero_count += 1
        out["timestamp_status"] = status
        out["Earliest timestamp delay:"] = f"{self._min_delta:f}"
        out["Latest timestamp delay:"] = f"{self._max_delta:f}"
        out["Earliest acceptable timestamp delay:"] = f"{MIN_ACCEPTABLE_DELAY_S:f}"
        out["Latest acceptable timestamp delay:"] = f"{MAX_ACCEPTABLE_DELAY_S:f}"
        out["Late diagnostic update count:"] = f"{self.late_count:d}"
        out["Early diagnostic update count:"] = f"{self.early_count:d}"
        out["Zero seen diagnostic update count:"] = f"{self.zero_count:d}"
        self._deltas_valid = self._zero_seen = False
        self._min_delta = self._max_delta = 0.0
        return out
