# SPDX-License-Identifier: Apache-2.0
"""Extension points of detection: residual tests and channel checks, registered by name.

Two per-tick algorithms of detection are open to additions without editing the core. Each is
a small class with a documented protocol (the diagnostic_updater style: a task that updates
on a sample and says whether it fails), found by its registered name in the files (the
navigation2 style), and resolved **when the pipeline is built**: the per-tick code runs a
flat list of the resolved objects, with no registry lookup.

Residual tests (:class:`ResidualTest`)
    Run every tick over all residuals beside the threshold test, after it; a residual any test
    alarms on is in FAULT, and ``FdiOutput.evidence`` names the tests (their ``labels``). The
    thresholds file selects them, ``tests: [threshold, cusum, window, {name: mine, k: 2}]``
    (absent: ``threshold, cusum, window``, today's behaviour); a test's options are the other
    keys of its entry. Built in (their implementations register themselves):
    ``threshold`` (threshold + persistence, ``persistence.py``: the Detector's states; left
    out, the thresholds are infinite), ``cusum`` and ``window`` (``sequential.py``; calibrated
    per residual by ``spacecraft-fdi calibrate``; leaving one out switches that test off).

Channel checks (:class:`ChannelCheck`)
    Run on every finite raw sample of a monitored channel (one the thresholds file's
    ``monitors:`` section calibrated), beside the channel's PUS-12 monitor
    (``monitors.py``); a failing check's ``verdict`` (an upper-case word, ``SPIKE``) is the
    channel's alarm when the monitor reports none, evidence ``monitor:<signal>:<VERDICT>``
    for the diagnosis. The interface file selects them per channel, in its ``monitor:``
    mapping: ``monitor: {checks: [spike, {name: step, limit: 0.2}]}``. Built in (always on,
    inside the monitor, named here so that a file may list them): ``range``, ``rail``,
    ``frozen``, ``noise``.

Example (a toy test; docs/ARCHITECTURE.md, "Extension points", shows each step):
    >>> class Sign:
    ...     labels = ("sign",)
    ...     def step(self, tick, values, valid):
    ...         return [1 if ok and v < 0 else 0 for v, ok in zip(values, valid)]
    >>> register_residual_test("sign", lambda ctx, opts: Sign())
    >>> make_residual_test("sign", ResidualTestContext(ids=("R1",)), {}).step(0, [-1.0], [True])
    [1]
    >>> RESIDUAL_TESTS.unregister("sign")
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.registry import Registry

if TYPE_CHECKING:
    from spacecraft_fdi.detection.monitors import ChannelSettings
    from spacecraft_fdi.detection.sequential import SequentialParams
    from spacecraft_fdi.detection.thresholds import ThresholdEntry

DEFAULT_TESTS: tuple[str, ...] = ("threshold", "cusum", "window")
"""The residual tests run when the thresholds file names none."""
BUILTIN_CHECKS: tuple[str, ...] = ("range", "rail", "frozen", "noise")
"""The PUS-12 checks inside every channel monitor (``monitors.py``), always on."""


@runtime_checkable
class ResidualTest(Protocol):
    """A per-tick test over all ``R`` residuals.

    ``labels[k]`` is the evidence name of bit ``k`` of a residual's result (one label: the
    result is 0 or 1). ``step(tick, values, valid)`` gets the absolute tick number
    (``round(stamp_s * eval_rate_hz)``: the live node, the replay and the batch engine see the
    same numbers), the ``R`` residual values and whether each is valid this tick (an invalid
    value must be ignored); it returns ``R`` ints, nonzero where the test alarms. It may
    return the same list each tick (the caller only reads it). Bounded memory, no I/O: it
    runs every tick. A fresh instance is made per detector (a detection reset makes new ones).
    """

    labels: tuple[str, ...]

    def step(self, tick: int, values: Sequence[float], valid: Sequence[bool]
             ) -> Sequence[int]: ...


@dataclass(frozen=True)
class ResidualTestContext:
    """What a residual-test factory may read, per residual in the pipeline's order.

    Attributes:
        ids: Residual ids.
        equations: Each residual's equation set.
        thresholds: Each residual's threshold (residual units; ``inf`` uncalibrated).
        entries: Each residual's thresholds-file entry (``None``: none).
        eval_rate_hz: Tick rate (Hz).
        sequential: Each residual's calibrated CUSUM/window parameters (``None``: none).
        selected: Every test name the file selected (a test may depend on another's
            presence: ``cusum`` and ``window`` share one accumulator).
        source: The file the selection came from, for messages.
        engine: The native switch (``FdiConfig.native``; ``spacecraft_fdi/native``) for a
            test with a C kernel.
    """

    ids: tuple[str, ...]
    equations: tuple[tuple[str, ...], ...] = ()
    thresholds: tuple[float, ...] = ()
    entries: tuple[ThresholdEntry | None, ...] = ()
    eval_rate_hz: float = 10.0
    sequential: tuple[SequentialParams | None, ...] = ()
    selected: frozenset[str] = field(default_factory=frozenset)
    source: str = "thresholds file"
    engine: str | None = None


ResidualTestFactory = Callable[[ResidualTestContext, Mapping[str, Any]], "ResidualTest | None"]
"""``(context, options) -> test`` (``None``: nothing to run, e.g. nothing calibrated)."""


@runtime_checkable
class ChannelCheck(Protocol):
    """A check of one channel's raw samples.

    ``update(value)`` gets each finite raw sample in stamp order (non-finite ones are never
    given) and returns whether the check fails after it (its own repetition rule, if any,
    applied); ``reset()`` forgets the history (after a data outage, as the monitor).
    ``verdict`` is the alarm it reports (an upper-case word other than the monitor's
    verdicts, ``monitors.VERDICTS``).
    """

    verdict: str

    def update(self, value: float) -> bool: ...

    def reset(self) -> None: ...


ChannelCheckFactory = Callable[["ChannelSettings", Mapping[str, Any]], "ChannelCheck | None"]
"""``(the channel's resolved monitor settings, options) -> check`` (``None``: nothing)."""

RESIDUAL_TESTS: Registry[ResidualTestFactory] = Registry("residual test")
"""Residual tests by name (thresholds file ``tests:``)."""
CHANNEL_CHECKS: Registry[ChannelCheckFactory | None] = Registry("channel check")
"""Channel checks by name (interface ``monitor: {checks: ...}``); ``None``: built in."""


def register_residual_test(name: str, factory: ResidualTestFactory, *,
                           replace: bool = False) -> None:
    """Register a residual test's factory under ``name`` (:class:`ResidualTest`).

    Raises:
        OptionError: a bad name, or one taken (without ``replace``).
    """
    RESIDUAL_TESTS.register(name, factory, replace=replace)


def register_channel_check(name: str, factory: ChannelCheckFactory, *,
                           replace: bool = False) -> None:
    """Register a channel check's factory under ``name`` (:class:`ChannelCheck`).

    Raises:
        OptionError: a bad name, one taken (without ``replace``), or a built-in's name.
    """
    if name in BUILTIN_CHECKS:
        from spacecraft_fdi.errors import OptionError

        raise OptionError(f"channel check '{name}' is built into the monitor")
    CHANNEL_CHECKS.register(name, factory, replace=replace)


for _name in BUILTIN_CHECKS:
    CHANNEL_CHECKS.register(_name, None)


def make_residual_test(name: str, context: ResidualTestContext, options: Mapping[str, Any], *,
                       where: str = "") -> ResidualTest | None:
    """Build the registered test ``name`` (``None``: the factory has nothing to run).

    Raises:
        UnknownNameError: ``name`` is not registered.
        ConfigError: the factory refuses the options, or builds something that is not a
            :class:`ResidualTest` (named by ``where``).
    """
    factory = RESIDUAL_TESTS.lookup(name, where=where)
    test = factory(context, options)
    if test is not None and not isinstance(test, ResidualTest):
        raise ConfigError(f"{where or name}: residual test '{name}' built a "
                          f"{type(test).__name__}, which has no labels/step")
    return test


def make_channel_check(name: str, settings: ChannelSettings, options: Mapping[str, Any], *,
                       where: str = "") -> ChannelCheck | None:
    """Build the registered check ``name`` for a channel (``None``: a built-in check, or the
    factory has nothing to run).

    Raises:
        UnknownNameError: ``name`` is not registered.
        ConfigError: the factory builds something that is not a :class:`ChannelCheck`.
    """
    factory = CHANNEL_CHECKS.lookup(name, where=where)
    if factory is None:
        return None
    check = factory(settings, options)
    if check is not None and not isinstance(check, ChannelCheck):
        raise ConfigError(f"{where or name}: channel check '{name}' built a "
                          f"{type(check).__name__}, which has no verdict/update/reset")
    return check


def parse_entries(raw: Any, *, where: str) -> tuple[tuple[str, Mapping[str, Any]], ...]:
    """A file's list of names: each entry a name or a mapping with ``name`` and options.

    Raises:
        ConfigError: not a list of such entries (named by ``where``).

    Example:
        >>> parse_entries(["threshold", {"name": "mine", "k": 2}], where="t.yaml: tests")
        (('threshold', {}), ('mine', {'k': 2}))
    """
    if not isinstance(raw, (list, tuple)):
        raise ConfigError(f"{where}: must be a list of names (or {{name: ..., options}})")
    out: list[tuple[str, Mapping[str, Any]]] = []
    for i, item in enumerate(raw):
        if isinstance(item, str) and item:
            out.append((item, {}))
        elif isinstance(item, Mapping) and isinstance(item.get("name"), str) and item["name"]:
            out.append((item["name"], {str(k): v for k, v in item.items() if k != "name"}))
        else:
            raise ConfigError(f"{where}[{i}]: must be a name or a mapping with 'name', got "
                              f"{item!r}")
    names = [n for n, _o in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"{where}: {', '.join(dup)} given twice")
    return tuple(out)
