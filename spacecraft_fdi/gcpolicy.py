# SPDX-License-Identifier: Apache-2.0
"""The cyclic garbage collector's setting in the processes the package owns.

CPython frees most objects by reference counting the moment they die; its *cyclic* collector
runs on top of that, a pass over the young generation every ``threshold0`` (700) net
container allocations, a pass over the older ones every 10 passes of the one below (and a
full pass once a quarter of the old heap is new). A process that holds a large long-lived
heap (sympy's caches, compiled programs, simulated runs, loaded modules) while its loops
allocate containers by the hundred thousand (per-tick lists and outputs, sympy trees) has the
collector walk objects that never die. Measured with ``gc.callbacks`` (bench/RESULTS.md,
"Test suite"): the test suite's workers, such processes, spent 18-20 s of about 90 s of CPU
in the collector on four of the heaviest files; with the young threshold at
:data:`YOUNG_THRESHOLD`, 6-8 s, and the whole suite 21 % less CPU (841 -> 661 s, one commit
under both settings). A fresh command holds a small heap and gains little: ``replay`` of
2000 s 3.72 -> 3.68 s, ``campaign smoke --serial`` and ``residuals --mode structural`` within
their noise, fdi_node over a 140 s HIL case 3.9 -> 3.7 s (two runs each).

:func:`apply` raises the young generation's threshold to :data:`YOUNG_THRESHOLD` (the older
generations' keep the interpreter's) in the processes the package starts and owns: the
command line (:func:`spacecraft_fdi.cli.dispatch`), fdi_node, sim_node and the demo; the test
suite applies it to its workers (``test/conftest.py``). *Importing* the package changes
nothing, and neither does a campaign task on a dask worker (the cluster's, or dask's own
setting: its worker command already triples the thresholds): a library does not retune its
host's collector (call :func:`apply` yourself to get the same). Garbage is still collected.
What reference counting cannot free, a cycle, waits for the pass of its generation: at most
:data:`YOUNG_THRESHOLD` further allocations (about a megabyte of containers) while it is
young; a cycle that outlived a young pass waits for the middle and old passes, which now come
every 100 000 and 1 000 000 net allocations instead of every 7 000 and 70 000. A host that
set a higher threshold, or threshold 0 (collection off), keeps its choice; a collector turned
off with ``gc.disable()`` stays off (only its threshold is set, for when it is turned on: the
check does not race with a library thread that turns it off for a moment, as dask does).

:data:`ENV_VAR` (``SPACECRAFT_FDI_GC``): ``tuned`` (the default) or ``default`` (leave the
interpreter's setting: to compare, or to rule the collector out when chasing memory); any
other value is an :class:`~spacecraft_fdi.errors.OptionError` naming the variable.

Example:
    >>> import gc, os
    >>> before, env = gc.get_threshold(), os.environ.pop(ENV_VAR, None)
    >>> gc.set_threshold(700, 10, 10)
    >>> apply()
    >>> gc.get_threshold()
    (10000, 10, 10)
    >>> gc.set_threshold(*before)
    >>> if env is not None:
    ...     os.environ[ENV_VAR] = env
"""

from __future__ import annotations

import gc
import os

from spacecraft_fdi.errors import OptionError

YOUNG_THRESHOLD = 10_000
"""Net container allocations between two young-generation passes (CPython's default: 700)."""

ENV_VAR = "SPACECRAFT_FDI_GC"
"""Environment variable choosing the policy: ``tuned`` (default) or ``default``."""

MODES = ("tuned", "default")
"""The values :data:`ENV_VAR` may take (empty or unset: ``tuned``)."""


def mode() -> str:
    """The policy :data:`ENV_VAR` asks for (``tuned`` when unset or empty).

    Raises:
        OptionError: the variable is set to something else than :data:`MODES`.
    """
    text = os.environ.get(ENV_VAR, "").strip().lower() or "tuned"
    if text not in MODES:
        raise OptionError(f"{ENV_VAR} must be one of {', '.join(MODES)}, "
                          f"got {os.environ[ENV_VAR]!r}")
    return text


def apply() -> None:
    """Raise the young generation's threshold to :data:`YOUNG_THRESHOLD` (module
    docstring); nothing for ``SPACECRAFT_FDI_GC=default``, a higher threshold or threshold 0.
    Never turns the collector on. Idempotent and cheap: every entry point calls it.

    Raises:
        OptionError: :data:`ENV_VAR` has a value not in :data:`MODES`.
    """
    if mode() == "default":
        return
    young, middle, old = gc.get_threshold()
    if 0 < young < YOUNG_THRESHOLD:
        gc.set_threshold(YOUNG_THRESHOLD, middle, old)
