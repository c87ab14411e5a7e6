# SPDX-License-Identifier: Apache-2.0
"""Stream frequency and timestamp status (fdi/streamhealth.py) against diagnostic_updater's
semantics: the same keys, window, tolerance and summaries, on explicit clocks."""

from __future__ import annotations

from spacecraft_fdi.fdi.streamhealth import StreamHealth

S = 1_000_000_000


def _feed(h, start_s, end_s, rate_hz, delay_s=0.01):
    n = round((end_s - start_s) * rate_hz)
    for k in range(n):
        t = start_s + k / rate_hz
        h.tick(arrival_ns=round((t + delay_s) * S), stamp_ns=round(t * S))


def test_frequency_over_a_window_of_five_reports():
    h = StreamHealth(rate_hz=10.0)
    for second in range(8):
        _feed(h, second, second + 1, 10.0)
        kv = h.report(now_ns=(second + 1) * S)
    # the window reaches back WINDOW_REPORTS reports (diagnostic_updater's ring of 5): 5 s
    assert kv["Events in window"] == "50"
    assert kv["Duration of window (s)"] == "5.000000"
    assert kv["Actual frequency (Hz)"] == "10.000000"
    assert kv["Events since startup"] == "80"
    assert kv["frequency_status"] == "Desired frequency met"
    assert kv["Minimum acceptable frequency (Hz)"] == "9.000000"
    assert kv["Maximum acceptable frequency (Hz)"] == "11.000000"


def test_too_low_too_high_and_no_events():
    low, high, none = (StreamHealth(rate_hz=10.0) for _ in range(3))
    _feed(low, 0, 1, 5.0)
    _feed(high, 0, 1, 20.0)
    assert low.report(now_ns=S)["frequency_status"] == "Frequency too low."
    assert high.report(now_ns=S)["frequency_status"] == "Frequency too high."
    kv = none.report(now_ns=S)
    assert kv["frequency_status"] == "No events recorded."
    assert kv["timestamp_status"] == "No data since last update."
    free = StreamHealth(rate_hz=None)                 # no declared rate: no bounds, no target
    _feed(free, 0, 1, 3.0)
    kv = free.report(now_ns=S)
    assert kv["frequency_status"] == "Desired frequency met"
    assert "Target frequency (Hz)" not in kv


def test_timestamp_delays_early_late_and_zero_are_counted_per_report():
    h = StreamHealth(rate_hz=10.0)
    h.tick(arrival_ns=10 * S, stamp_ns=12 * S)        # 2 s in the future
    h.tick(arrival_ns=10 * S, stamp_ns=9 * S)
    kv = h.report(now_ns=10 * S)
    assert kv["timestamp_status"] == "Timestamps too far in future seen."
    assert kv["Earliest timestamp delay:"] == "-2.000000"
    assert kv["Latest timestamp delay:"] == "1.000000"
    assert kv["Early diagnostic update count:"] == "1"
    h.tick(arrival_ns=20 * S, stamp_ns=10 * S)        # 10 s late
    kv = h.report(now_ns=20 * S)
    assert kv["timestamp_status"] == "Timestamps too far in past seen."
    assert kv["Late diagnostic update count:"] == "1"
    assert kv["Early diagnostic update count:"] == "1"
    h.tick(arrival_ns=21 * S, stamp_ns=0)
    kv = h.report(now_ns=21 * S)
    assert kv["timestamp_status"] == "Zero timestamp seen."
    assert kv["Zero seen diagnostic update count:"] == "1"
    h.tick(arrival_ns=22 * S, stamp_ns=None)          # header-less: frequency only
    kv = h.report(now_ns=22 * S)
    assert kv["timestamp_status"] == "No data since last update."
    assert kv["Events since startup"] == "5"
