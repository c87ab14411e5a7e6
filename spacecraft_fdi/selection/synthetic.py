# SPDX-License-Identifier: Apache-2.0
"""Seeded random ARR sets (random signature matrices) for tests and benchmarks.

Example:
    >>> arrs, faults = random_arrs(n_arrs=5, n_faults=3, density=0.4, seed=1)
    >>> len(arrs), faults
    (5, ('f1', 'f2', 'f3'))
"""

from __future__ import annotations

import numpy as np

from spacecraft_fdi.analysis.result import Arr


def random_arrs(*, n_arrs: int, n_faults: int, density: float = 0.3,
                support: tuple[int, int] | None = None,
                seed: int = 0) -> tuple[list[Arr], tuple[str, ...]]:
    """Return ``n_arrs`` ARRs over faults ``f1..fN``; each entry of H is 1 with ``density``.

    With ``support=(lo, hi)`` each ARR is instead sensitive to ``k`` distinct faults, ``k``
    uniform in ``lo..hi`` (sparse rows, like real ARRs). ARR ``ARRi`` uses the single
    placeholder equation ``Ei`` (the selection only reads faults).
    """
    if n_arrs < 1 or n_faults < 1 or not 0.0 <= density <= 1.0:
        raise ValueError(f"need n_arrs >= 1, n_faults >= 1, 0 <= density <= 1; got {n_arrs}, "
                         f"{n_faults}, {density}")
    if support is not None and not 0 <= support[0] <= support[1] <= n_faults:
        raise ValueError(f"need 0 <= lo <= hi <= n_faults for support, got {support}")
    rng = np.random.default_rng(seed)
    if support is None:
        h = rng.random((n_arrs, n_faults)) < density
    else:
        h = np.zeros((n_arrs, n_faults), dtype=bool)
        for i in range(n_arrs):
            k = int(rng.integers(support[0], support[1] + 1))
            h[i, rng.choice(n_faults, size=k, replace=False)] = True
    faults = tuple(f"f{j + 1}" for j in range(n_faults))
    arrs = [Arr(f"ARR{i + 1}", (f"E{i + 1}",), tuple(f for j, f in enumerate(faults) if h[i, j]),
                ()) for i in range(n_arrs)]
    return arrs, faults
