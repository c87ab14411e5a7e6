# SPDX-License-Identifier: Apache-2.0
"""Progress on stderr for every long command (issue 22 item 3, issue 25 item 6).

One class, :class:`Progress`, for every command that can run over 5 s (``residuals``,
``select``, ``replay``, ``calibrate``, ``report``, ``campaign``, ``simulate``): a ``tqdm`` bar
when the stream is a terminal (a plain line-per-interval fallback when tqdm, an optional
dependency of the ``campaign`` extra, is missing), otherwise a line every ``interval_s``
(default 5 s) once a task has run that long, and one when such a task ends: a command that
finishes within the interval prints nothing more than its own output (and, on bad input, its
one-line error); ``interval_s`` 0 prints every step from the start; nothing with
``--quiet``. Progress never writes to stdout (tests and scripts parse it), and every line it
writes is complete, so an error line after it starts a line of its own; a bar is closed
(cleared) before the error propagates.
:func:`echo` writes a warning through the open bar (``tqdm.write``) so that it does not land on
the bar's line.

**Two kinds of task.** Items (``unit=None``): ``step(k, item)`` as item ``k`` (0-based)
starts: ``deriving residuals: MSO12 (3 of 40), 1.2 s elapsed, ETA 15 s``. Quantities
(``unit="s message time"``, ``"runs"``): ``step(done, item)`` with the amount done, and a
line as the task starts: ``replay: 120 of 600 s message time, 2.0 s elapsed, ETA 8 s`` (the
ETA from the rate since the first line past 0, so that a slow start does not skew it).
Both end with ``LABEL: N of N ... done in T s``.

**Cost.** A step on a non-terminal stream is one ``time.monotonic()`` (vDSO, no system call)
and a comparison; the hot loops (replay ticks, simulation steps) call it every few hundred
iterations at most, so it is not measurable.

**Interval.** ``interval_s`` defaults to :data:`DEFAULT_INTERVAL_S` (5 s), or to the
environment variable :data:`INTERVAL_ENV` (``SPACECRAFT_FDI_PROGRESS_INTERVAL=0``: a line at
every step, what the tests use).

**Reach.** A command opens its :class:`Progress` with :func:`using`; library code deep inside
(a report section, the fault cases) opens a :func:`task`, a no-op when no command opened one
(library callers, fdi_node, campaign workers get nothing).

Example:
    >>> import io
    >>> buf = io.StringIO()
    >>> p = Progress(buf, interval_s=0.0)
    >>> with p.task("replay", 10, unit="s message time") as step:
    ...     step(5, "")
    >>> print(buf.getvalue().splitlines()[1].split(",")[0])
    replay: 5 of 10 s message time
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import IO, Any

from spacecraft_fdi.errors import OptionError

DEFAULT_INTERVAL_S = 5.0
"""s between two lines of a running task when the stream is not a terminal."""

INTERVAL_ENV = "SPACECRAFT_FDI_PROGRESS_INTERVAL"
"""Environment variable overriding :data:`DEFAULT_INTERVAL_S` (seconds >= 0)."""

Step = Callable[[int, str], None]
"""``step(k, item)``: see :meth:`Progress.task`."""

_ACTIVE: list[Progress] = []
_BARS: list[Any] = []          # open tqdm bars, innermost last (for :func:`echo`)


def default_interval() -> float:
    """:data:`INTERVAL_ENV` if set, else :data:`DEFAULT_INTERVAL_S`.

    Raises:
        OptionError: the variable is not a number of seconds >= 0.
    """
    text = os.environ.get(INTERVAL_ENV)
    if text is None or not text.strip():
        return DEFAULT_INTERVAL_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise OptionError(f"{INTERVAL_ENV} must be a number of seconds >= 0, got {text!r}")
    return value


def _noop(k: int, item: str) -> None:
    return None


class Progress:
    """Progress on ``stream`` (stderr): a bar on a TTY, periodic lines otherwise.

    Args:
        stream: Where to write (default ``sys.stderr``, looked up when writing).
        enabled: False: nothing at all (``--quiet``).
        interval_s: Non-TTY: seconds between lines of a running task (default
            :func:`default_interval`).
        tty: Force the bar (True) or lines (False); default ``stream.isatty()``.
    """

    def __init__(self, stream: IO[str] | None = None, *, enabled: bool = True,
                 interval_s: float | None = None, tty: bool | None = None) -> None:
        self._stream = stream
        self.enabled = enabled
        self.interval_s = default_interval() if interval_s is None else float(interval_s)
        if tty is None:
            isatty = getattr(self.stream, "isatty", None)
            try:
                tty = bool(isatty()) if callable(isatty) else False
            except (OSError, ValueError):
                tty = False
        self.tty = tty

    @property
    def stream(self) -> IO[str]:
        """The stream written to (``sys.stderr`` at the time of writing by default)."""
        return self._stream if self._stream is not None else sys.stderr

    @contextmanager
    def task(self, label: str, total: int, *, unit: str | None = None) -> Iterator[Step]:
        """``with progress.task(label, n) as step: ...`` (module docstring: items or
        quantities). A task whose block raises ends without its "done" line (its bar is
        closed first), so the error is a line of its own."""
        if not self.enabled or total <= 0:
            yield _noop
            return
        t0 = time.monotonic()
        tail = "" if unit is None else f" {unit}"
        if self.tty:
            try:
                from tqdm import tqdm
            except ImportError:       # tqdm is optional (the campaign extra): lines then
                tqdm = None
            if tqdm is not None:
                yield from self._bar(tqdm, label, total, unit, t0, tail)
                return
        # off a terminal a task says nothing until it has run interval_s (then a line every
        # interval_s and one when it ends): a command that finishes within interval_s prints
        # only its own output and, on bad input, its one-line error (interval 0: every step)
        last = [t0 if self.interval_s > 0 else -math.inf]
        said = [False]
        interval = self.interval_s
        clock = time.monotonic
        line = self._line

        def say(text: str) -> None:
            said[0] = True
            line(text)

        if unit is None:
            def step(k: int, item: str) -> None:
                now = clock()
                if now - last[0] >= interval:
                    last[0] = now
                    say(f"{label}: {item} ({k + 1} of {total}), {now - t0:.1f} s elapsed"
                        + _eta(now - t0, k, total))
        else:
            anchor: list[float] = []    # (time, amount) of the first step past 0: the ETA's
            #                              rate leaves out a slow start (building a pipeline)

            def step(k: int, item: str) -> None:
                now = clock()
                if now - last[0] >= interval:
                    last[0] = now
                    if not anchor and k > 0:
                        anchor[:] = (now, k)
                    eta = "" if not anchor or k <= anchor[1] else _eta(
                        now - anchor[0], k - int(anchor[1]), total - int(anchor[1]))
                    say(f"{label}: {k} of {total}{tail}"
                        + (f" ({item})" if item else "") + f", {now - t0:.1f} s elapsed"
                        + eta)
            step(0, "")                # the line when the task starts (interval 0)
        yield step
        if said[0]:
            line(f"{label}: {total} of {total}{tail} done in {time.monotonic() - t0:.1f} s")

    def _bar(self, tqdm: Any, label: str, total: int, unit: str | None, t0: float,
             tail: str) -> Iterator[Step]:
        word = (unit or "it").split()[0]           # "runs" -> "run/s", "s simulated" -> "s/s"
        bar = tqdm(total=total, desc=label, file=self.stream, leave=False, dynamic_ncols=True,
                   unit=word[:-1] if len(word) > 1 and word.endswith("s") else word,
                   smoothing=0.05)
        _BARS.append(bar)
        try:
            if unit is None:
                def step(k: int, item: str) -> None:
                    bar.set_postfix_str(item, refresh=False)
                    bar.update(k + 1 - bar.n)
            else:
                def step(k: int, item: str) -> None:
                    if item:
                        bar.set_postfix_str(item, refresh=False)
                    bar.update(min(k, total) - bar.n)
            yield step
        finally:
            _BARS.remove(bar)
            bar.close()
        self._line(f"{label}: {total} of {total}{tail} done in {time.monotonic() - t0:.1f} s")

    def _line(self, text: str) -> None:
        out = self.stream
        out.write(text + "\n")
        out.flush()


def _eta(elapsed: float, done: int, total: int) -> str:
    """``", ETA 12 s"`` from the rate so far (empty before anything is done)."""
    if done <= 0 or done >= total or elapsed <= 0:
        return ""
    return f", ETA {elapsed * (total - done) / done:.0f} s"


@contextmanager
def using(progress: Progress) -> Iterator[Progress]:
    """Make ``progress`` the one :func:`task` reports to inside the block."""
    _ACTIVE.append(progress)
    try:
        yield progress
    finally:
        _ACTIVE.remove(progress)


def current() -> Progress | None:
    """The innermost :func:`using` progress, or None."""
    return _ACTIVE[-1] if _ACTIVE else None


@contextmanager
def task(label: str, total: int, *, unit: str | None = None) -> Iterator[Step]:
    """A task of the current progress (:func:`using`); a no-op without one."""
    p = current()
    if p is None:
        yield _noop
        return
    with p.task(label, total, unit=unit) as step:
        yield step


def echo(text: str, stream: IO[str] | None = None) -> None:
    """Write the line ``text`` to ``stream`` (stderr) without breaking an open bar."""
    out = stream if stream is not None else sys.stderr
    if _BARS:
        _BARS[-1].write(text, file=out)
    else:
        out.write(text + "\n")
        out.flush()


def add_quiet_option(p: Any, *aliases: str) -> None:
    """Add ``--quiet`` (and ``aliases``, e.g. ``--no-progress``) to an argparse parser."""
    p.add_argument("--quiet", *aliases, dest="quiet", action="store_true",
                   help="no progress on stderr (a bar on a terminal, else a line every "
                   f"{DEFAULT_INTERVAL_S:g} s; {INTERVAL_ENV} sets the interval)")


def from_args(args: Any) -> Progress:
    """The :class:`Progress` of a command's ``--quiet``."""
    return Progress(enabled=not getattr(args, "quiet", False))


__all__ = ["DEFAULT_INTERVAL_S", "INTERVAL_ENV", "Progress", "add_quiet_option", "current",
           "default_interval", "echo", "from_args", "task", "using"]
