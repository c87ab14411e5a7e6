# SPDX-License-Identifier: Apache-2.0
"""Time budgets for symbolic work, and progress on stderr (issue 22: "nothing symbolic without
a bound"; design note in ``docs/residuals.md``, section "Time budgets").

**Settings, one place.** :class:`TimeBudget` holds every limit with its default and unit
(seconds of CPU time of the deriving thread, :func:`now`; not wall time, so that the results
do not depend on the machine's load): ``total_s`` for a whole command's symbolic work
(``--time-budget S`` on ``residuals`` and ``select``), ``residual_s`` for one ARR's
derivation, ``candidate_s`` for one (residual equation, matching) candidate,
``sensitivity_s`` for the symbolic classification of one fault in one residual (then the
numeric fallback, ``numeric_s`` at most), ``symbolic_share`` the part of the total the
symbolic steps may use and ``fast_s`` for one ARR's fast form, the derivation's numeric
fallback once that share (or ``residual_s``) is spent (``residuals/generate.py``, "Fast
form"). A command that derives a whole structural ARR set first covers it with fast forms,
then upgrades them to symbolic ones with the time left (``residuals/cover.py``).

**Mechanism: an asynchronous exception, delivered by a watchdog thread.** sympy cannot be
stopped cooperatively, and its long calls (the heuristic polynomial GCD under
``solve -> simplify -> cancel`` that ran for 42 minutes on a power-subsystem model) are
pure-Python loops: with sympy's default ``python`` ground types (no gmpy2/flint here) every
step returns to the interpreter loop within microseconds. A :class:`Deadline` registers the
calling thread with one watchdog thread; when the deadline passes, the watchdog calls CPython's
``PyThreadState_SetAsyncExc`` to raise :class:`_Interrupt` in that thread at its next bytecode.
``_Interrupt`` derives from ``BaseException``, so sympy's ``except Exception`` blocks never
swallow it (sympy 1.14 has no bare ``except:`` in core/polys/solvers/simplify); the deadline
turns it into :class:`~spacecraft_fdi.errors.BudgetExceeded` on the way out of its ``with``.
If something swallowed it anyway, the watchdog raises it again every ``_REFIRE_S`` until the
block ends. sympy objects are immutable and its caches memoise only completed calls, so an
interrupted call leaves nothing half-built (as with Ctrl-C). Why not the alternatives: SIGALRM
works in the main thread only and takes over a process-wide signal that a ROS executor or the
caller may own; the watchdog never interrupts a thread inside an import (it waits for the
import to finish: an interrupted import leaves a half-initialised module behind); a forked
child per step costs a fork of a ~150 MB process (thousands of
candidates on a 30-equation model) and is unsafe in a process with threads (rclpy); the
asynchronous exception works in any thread at no cost per step. Its limit: a single C call is
not interrupted until it returns (none of sympy's calls on these models is long in C). Without
CPython's C API (another interpreter) deadlines are checked only between steps.

Deadlines nest (a candidate inside a residual); the exception names the scope that ran out
(``BudgetExceeded.scope``), so a loop over candidates catches its own and lets an outer one
through (:func:`attempt`).

**Progress** (:class:`~spacecraft_fdi.progress.Progress`, defined in
:mod:`spacecraft_fdi.progress` and imported here for this module's users): a ``tqdm`` bar on a
TTY, otherwise a line when a task starts, every ``interval_s`` (default 5 s), and when it ends;
silent with ``--quiet``.

Example:
    >>> def spin():
    ...     n = 0
    ...     while True:
    ...         n += 1
    >>> ok, value = attempt(0.05, "spin", spin)
    >>> ok, type(value).__name__
    (False, 'BudgetExceeded')
    >>> attempt(1.0, "quick", lambda: 42)
    (True, 42)
"""

from __future__ import annotations

import ctypes
import math
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, TypeVar

from spacecraft_fdi.errors import BudgetExceeded, OptionError
from spacecraft_fdi.progress import Progress, Step

T = TypeVar("T")

_REFIRE_S = 0.1
"""s: after a deadline, the interrupt is raised again this often until its block ends."""


@dataclass(frozen=True)
class TimeBudget:
    """Time limits (s) of the symbolic steps.

    Two sets, by purpose. The **defaults** (no session open: what ``build_pipeline`` derives
    for fdi_node, replay, calibrate and campaigns) are generous bounds that never hang a
    command yet are far above what the packaged models' steps take (each well under 2 s), so
    that which candidate is chosen, and so the residuals, their thresholds and the residual
    cache, do not depend on the machine; a step that still runs out is an error naming the
    ARR (residual) or a numeric classification with a note (sensitivity).
    :meth:`interactive` is the command-line set (``residuals``, ``select``), chosen so that
    ``select --criterion strong`` finishes within 60 s on models of up to 30 equations
    (bench/bench_budgets.py), at the price of skipping slow candidates with a note.

    Attributes:
        total_s: The whole command's symbolic work (every residual and sensitivity); what is
            left when it runs out is skipped with a reason (residuals) or classified
            numerically (sensitivities). ``inf``: no total (library default).
        residual_s: One ARR's derivation (all its candidates), s.
        candidate_s: One (residual equation, matching) candidate, s; a candidate that runs
            out is skipped with a recorded reason and the next one is tried.
        sensitivity_s: The symbolic classification of one fault in one residual, s; then the
            numeric classification (partial derivatives at sampled points).
        numeric_s: The numeric classification of one fault, s; when it runs out too, the
            fault counts as ``modulated`` (it never exonerates: the safe side).
        fast_s: One ARR's fast-form derivation (``residuals/generate.py``, "Fast form"), s:
            what an ARR gets once its ``residual_s`` or the symbolic share of the total is
            spent (the derivation's numeric fallback), only with a finite ``total_s`` (a
            command; the library's derivation never makes one). When it runs out too, or
            the derivation share is spent, the ARR is skipped with the reason.
        symbolic_share: The fraction of ``total_s`` (0 < share <= 1) the symbolic
            derivations and sensitivities may use; then come the fast forms.
        fast_share: The fraction of ``total_s`` (``symbolic_share <= share <= 1``) after
            which no more ARRs are derived (fast forms included); the rest of the total is
            for the numeric sensitivities of what was derived. After the whole total, a
            sensitivity is left unclassified and counts as ``modulated`` (never exonerates).
    """

    total_s: float = math.inf
    residual_s: float = 600.0
    candidate_s: float = 120.0
    sensitivity_s: float = 60.0
    numeric_s: float = 60.0
    fast_s: float = 60.0
    symbolic_share: float = 1.0
    fast_share: float = 1.0

    @classmethod
    def interactive(cls, total_s: float, *, fast_share: float | None = None) -> TimeBudget:
        """The command-line budget (``residuals``, ``select``): ``total_s`` for everything,
        half of it for symbolic derivations of ARRs asked for on their own (then the fast
        forms; a whole structural ARR set is covered with fast forms first and upgraded
        after: ``residuals/cover.py``), and the tight per-step
        limits that let a 30-equation model finish within 60 s (10 s per residual, 2 s per
        candidate and per symbolic sensitivity, 1 s per fast form, 5 s numeric).
        ``fast_share``: ``select`` derives and classifies ARR by ARR, so it takes 1 (fast
        forms until the end; what is classified after it is ``unclassified``); ``residuals``
        derives everything first and keeps the last quarter for the sensitivities."""
        return cls(total_s=total_s, residual_s=10.0, candidate_s=2.0, sensitivity_s=2.0,
                   numeric_s=5.0, fast_s=1.0, symbolic_share=INTERACTIVE_SYMBOLIC_SHARE,
                   fast_share=INTERACTIVE_FAST_SHARE if fast_share is None else fast_share)

    def __post_init__(self) -> None:
        for name in ("total_s", "residual_s", "candidate_s", "sensitivity_s", "numeric_s",
                     "fast_s"):
            check_seconds(getattr(self, name), name)
        share = self.symbolic_share
        if isinstance(share, bool) or not isinstance(share, (int, float)) \
                or not 0 < share <= 1:
            raise OptionError(f"symbolic_share must be a fraction in (0, 1], got {share!r}")
        share = self.fast_share
        if isinstance(share, bool) or not isinstance(share, (int, float)) \
                or not self.symbolic_share <= share <= 1:
            raise OptionError(f"fast_share must be a fraction in [symbolic_share = "
                              f"{self.symbolic_share:g}, 1], got {share!r}")


INTERACTIVE_SYMBOLIC_SHARE = 0.5
"""The command-line budget's symbolic share: half of ``--time-budget`` for symbolic
derivations and sensitivities (bench/bench_budgets.py)."""
INTERACTIVE_FAST_SHARE = 0.75
"""The command-line budget's derivation share (``residuals``): fast forms and symbolic
upgrades (``residuals/cover.py``) until three quarters of ``--time-budget``; the last quarter
classifies what was derived numerically (``select``, which classifies as it derives, uses
1)."""


DEFAULT_TOTAL_S = 40.0
"""s: ``--time-budget`` default of ``residuals`` and ``select`` (leaves the 60 s goal room for
the analysis, the ILP's 10 s and printing)."""


def check_seconds(value: Any, name: str) -> float:
    """``value`` as a positive number of seconds (``inf`` allowed), else :class:`OptionError`.

    Example:
        >>> check_seconds(2, "--time-budget")
        2.0
        >>> try:
        ...     check_seconds(-1, "--time-budget")
        ... except OptionError as exc:
        ...     print(exc)
        --time-budget must be a positive number of seconds, got -1
    """
    try:
        s = float(value)
    except (TypeError, ValueError):
        raise OptionError(f"{name} must be a positive number of seconds, got {value!r}"
                          ) from None
    if isinstance(value, bool) or math.isnan(s) or s <= 0:
        raise OptionError(f"{name} must be a positive number of seconds, got {value!r}")
    return s


def parse_seconds(text: str) -> float:
    """argparse ``type=`` for ``--time-budget S``: a one-line error for a bad value."""
    import argparse

    try:
        return check_seconds(text, "time budget")
    except OptionError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


# -- the clock: CPU time of the deriving thread -------------------------------------------------
def _clock_of(tid: int) -> Callable[[], float]:
    """The CPU-time clock (s) of thread ``tid`` (wall time where the OS has none)."""
    try:
        cid = time.pthread_getcpuclockid(tid)
        time.clock_gettime(cid)
    except (AttributeError, OSError):
        return time.monotonic
    return lambda: time.clock_gettime(cid)


def now() -> float:
    """CPU time of the calling thread, s: what every budget counts. CPU time, not wall time,
    so that what is derived symbolically (and so the results) does not depend on how loaded
    the machine is; on an idle machine the two agree."""
    return time.thread_time()


# -- the interrupt -----------------------------------------------------------------------------
class _Interrupt(BaseException):
    """Raised asynchronously in a thread whose deadline passed (never escapes a Deadline)."""


try:
    # private prototypes of CPython's function (PYFUNCTYPE keeps the GIL): setting argtypes on
    # the shared ``ctypes.pythonapi`` attribute would change it for every other caller (the
    # campaign's run timeout passed None to clear and got "exception None is not a
    # BaseException subclass")
    _SET_ASYNC = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_ulong, ctypes.py_object)(
        ("PyThreadState_SetAsyncExc", ctypes.pythonapi))
    # the same function called with NULL: clears a pending one
    _CLEAR_ASYNC = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_ulong, ctypes.c_void_p)(
        ("PyThreadState_SetAsyncExc", ctypes.pythonapi))
    CAN_INTERRUPT = True
except (AttributeError, TypeError):  # not CPython: deadlines are checked between steps only
    CAN_INTERRUPT = False


def raise_in_thread(tid: int, exc: type[BaseException]) -> None:
    """Raise ``exc`` asynchronously in thread ``tid`` at its next bytecode (CPython)."""
    if CAN_INTERRUPT:
        _SET_ASYNC(tid, exc)


def clear_in_thread(tid: int) -> None:
    """Take back an asynchronous exception not yet raised in thread ``tid``."""
    if CAN_INTERRUPT:
        _CLEAR_ASYNC(tid, None)


class _Watchdog:
    """One daemon thread raising :class:`_Interrupt` in threads whose innermost deadline passed."""

    def __init__(self) -> None:
        self.cv = threading.Condition()
        self.top: dict[int, Deadline] = {}   # thread id -> innermost open deadline
        self.thread: threading.Thread | None = None

    def set_top(self, tid: int, d: Deadline | None) -> None:
        """Arm ``d`` for thread ``tid`` (``None``: disarm); call with ``cv`` held."""
        if d is None:
            self.top.pop(tid, None)
        else:
            self.top[tid] = d
        if self.thread is None and CAN_INTERRUPT:
            self.thread = threading.Thread(target=self._run, name="fdi-budget-watchdog",
                                           daemon=True)
            self.thread.start()
        self.cv.notify()

    def _run(self) -> None:
        with self.cv:
            while True:
                wait = math.inf
                for tid, d in self.top.items():
                    t = d.clock()               # the thread's CPU time
                    due = d.effective if d.fired_at is None else d.fired_at + _REFIRE_S
                    if due <= t and _importing(tid):
                        due = t + 0.01           # never interrupt an import: retry soon
                    elif due <= t:
                        d.fired_at = t
                        _SET_ASYNC(tid, _Interrupt)
                        due = t + _REFIRE_S
                    wait = min(wait, due - t)   # CPU time advances at most as fast as wall
                self.cv.wait(None if wait == math.inf else max(wait, 1e-4))


def _importing(tid: int) -> bool:
    """True while thread ``tid`` runs an import: an exception there would leave a
    half-initialised module in ``sys.modules`` (seen with networkx's lazy imports)."""
    frame = sys._current_frames().get(tid)
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


_WATCHDOG = _Watchdog()
_LOCAL = threading.local()


def _stack() -> list[Deadline]:
    st = getattr(_LOCAL, "stack", None)
    if st is None:
        st = _LOCAL.stack = []
    return st


class Deadline:
    """``with Deadline(seconds, what):`` raises :class:`BudgetExceeded` (``scope`` = the
    outermost open deadline that ran out) when the block is not done in time. Nests."""

    def __init__(self, seconds: float, what: str) -> None:
        self.seconds = float(seconds)
        self.what = what
        self.deadline = math.inf
        self.effective = math.inf
        self.fired_at: float | None = None
        self._tid = 0
        self._open = False
        self.clock: Callable[[], float] = now

    def expired(self) -> bool:
        """True once this deadline's own time (CPU time of its thread) has passed."""
        return now() >= self.deadline

    def __enter__(self) -> Deadline:
        st = _stack()
        self._tid = threading.get_ident()
        self.clock = st[-1].clock if st else _clock_of(self._tid)
        self.deadline = now() + self.seconds
        self.effective = min(self.deadline, st[-1].effective if st else math.inf)
        for d in st:                       # an enclosing one already ran out: do not start
            if d.expired():
                raise BudgetExceeded(d.what, d.seconds, scope=d)
        with _WATCHDOG.cv:
            st.append(self)
            self._open = True
            if self.effective < math.inf:
                _WATCHDOG.set_top(self._tid, self)
        return self

    def _close(self) -> None:
        with _WATCHDOG.cv:
            if not self._open:
                return
            st = _stack()
            if st and st[-1] is self:
                st.pop()
            parent = st[-1] if st else None
            _WATCHDOG.set_top(self._tid, parent if parent is not None and
                              parent.effective < math.inf else None)
            if self.fired_at is not None and CAN_INTERRUPT:
                _CLEAR_ASYNC(self._tid, None)   # drop an interrupt not yet delivered
            self._open = False

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None,
                 tb: Any) -> bool:
        interrupted = et is _Interrupt
        while True:                        # an interrupt may land inside _close itself
            try:
                self._close()
                break
            except _Interrupt:
                interrupted = True
        if not interrupted:
            return False                   # done (or another exception: let it through)
        expired = [d for d in (*_stack(), self) if d.expired()]
        scope = expired[0] if expired else self
        raise BudgetExceeded(scope.what, scope.seconds, scope=scope) from None


def check(what: str = "") -> None:
    """Raise :class:`BudgetExceeded` if an open deadline of this thread has run out (the
    cooperative check, for interpreters without asynchronous exceptions)."""
    for d in _stack():
        if d.expired():
            raise BudgetExceeded(d.what, d.seconds, scope=d)


def attempt(seconds: float, what: str, fn: Callable[..., T], *args: Any,
            **kwargs: Any) -> tuple[bool, T | BudgetExceeded]:
    """``(True, fn(*args))``, or ``(False, BudgetExceeded)`` when ``fn`` ran out of its own
    ``seconds``; an enclosing deadline that runs out is raised, not returned."""
    d = Deadline(seconds, what)
    try:
        with d:
            return True, fn(*args, **kwargs)
    except BudgetExceeded as exc:
        if exc.scope is not d:
            raise
        return False, exc


# -- the session: a command's total, its notes and its progress --------------------------------
@dataclass
class Session:
    """What a command set up (:func:`session`): limits, the total's deadline, notes."""

    budget: TimeBudget = field(default_factory=TimeBudget)
    progress: Progress | None = None
    started: float = field(default_factory=now)
    notes: list[str] = field(default_factory=list)
    memo: dict[object, object] = field(default_factory=dict)
    """What this session derived, by the deriver's key (``residuals/generate.py``: its fast
    forms and failures, which depend on the budget and so never enter a process cache)."""

    def remaining(self) -> float:
        """s left of ``budget.total_s`` (``inf`` without a total)."""
        return self.budget.total_s - (now() - self.started)

    def symbolic_remaining(self) -> float:
        """s left of the total's symbolic share (``budget.symbolic_share``); after it,
        residuals are derived in the fast form (``inf`` without a total)."""
        return self.budget.total_s * self.budget.symbolic_share - (now() - self.started)

    def fast_remaining(self) -> float:
        """s left of the total's derivation share (``budget.fast_share``); after it, no
        more ARRs are derived (``inf`` without a total)."""
        return self.budget.total_s * self.budget.fast_share - (now() - self.started)

    def limit(self, seconds: float) -> float:
        """``seconds`` capped by what is left of the total (>= 1 ms)."""
        return max(min(seconds, self.remaining()), 1e-3)

    def note(self, text: str) -> None:
        """Record one note (printed by the CLI, counted in results)."""
        self.notes.append(text)


_SESSIONS: list[Session] = []


def current() -> Session:
    """The innermost open session, or a default one (default limits, no total, no progress)."""
    return _SESSIONS[-1] if _SESSIONS else Session()


@contextmanager
def session(budget: TimeBudget | None = None, *, progress: Progress | None = None
            ) -> Iterator[Session]:
    """Open a session: the symbolic steps inside use ``budget`` and report to ``progress``."""
    s = Session(budget=budget or TimeBudget(), progress=progress)
    _SESSIONS.append(s)
    try:
        yield s
    finally:
        _SESSIONS.remove(s)


@contextmanager
def task(label: str, total: int) -> Iterator[Step]:
    """The current session's progress task (a no-op without one)."""
    p = current().progress
    if p is None:
        yield lambda k, item: None
        return
    with p.task(label, total) as step:
        yield step


__all__ = ["CAN_INTERRUPT", "DEFAULT_TOTAL_S", "INTERACTIVE_FAST_SHARE",
           "INTERACTIVE_SYMBOLIC_SHARE", "Deadline", "Progress", "Session", "TimeBudget",
           "attempt", "check", "check_seconds", "current", "now", "parse_seconds", "session",
           "task"]
