# SPDX-License-Identifier: Apache-2.0
"""The cyclic garbage collector's setting in the processes the package owns.

CPython frees most objects by reference counting the moment they die; its *cyclic* collector
runs on top of that, a pass over the young generation every ``threshold0`` (700) net
container allocations, a pass over the older ones every 10 passes of the one below (and a
full pass once a quarter of the old heap is new). The package's loops allocate containers
by the hundred thousand (a replay's per-tick lists and outputs, a derivation's sympy trees,
a node's messages) over a large long-lived heap (sympy's cache, the compiled programs, the
loaded modules), so the collector kept walking objects that never die. Measured with
``gc.callbacks`` on four of the test suite's heaviest files in one process (the paper cases,
the residual cache, the report, the campaign engine): 18-20 s of about 90 s of CPU in the
collector; with the young threshold at :data:`YOUNG_THRESHOLD`, 6-8 s, and the process's CPU
12-18 % lower (bench/RESULTS.md, "Test suite").

:func:`apply` raises the young generation's threshold to :data:`YOUNG_THRESHOLD` (the older
generations' keep the interpreter's) in the package's own processes: the command line
(:func:`spacecraft_fdi.cli.dispatch`), fdi_node, sim_node, the demo and a campaign task
(a dask or pool worker). *Importing* the package changes nothing: a library does not retune
its host's collector (call :func:`apply` yourself to get the same). Garbage is still
collected: what reference counting cannot free, a cycle, waits at most
:data:`YOUNG_THRESHOLD` further allocations (about a megabyte) instead of 700. A host that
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
