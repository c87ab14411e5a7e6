# SPDX-License-Identifier: Apache-2.0
"""Isolation: compare fired and quiet residuals with the fault-signature matrix.

Single-fault reasoning over an *episode* (from the first residual reaching FAULT until every
residual is back to OK):

1. ``E`` = every residual that reached FAULT during the episode (it only grows, so the candidate
   set is refined monotonically instead of flapping while residuals fire one by one).
2. A fault is *consistent* when every residual of ``E`` is sensitive to it (its signature
   column covers ``E``).
3. Exoneration: a quiet residual (state OK and not in ``E``) rules a consistent fault out only
   if the residual responds to that fault *strongly*, and only once ``E`` has not changed for
   ``settle_s`` seconds (until then the candidates are the consistent faults: a wider, honest
   ambiguity). How a fault moves a residual is read from the generated residual's fault
   response (:func:`spacecraft_fdi.residuals.sensitivity.fault_sensitivity`):

   * ``direct``: the fault enters additively with a constant coefficient (``ARR1: -f_w1``,
     ``ARR7: -f1``): a quiet residual bounds its size, so it exonerates;
   * ``derivative``: only through ``der(f)`` with a constant coefficient (``ARR4: Ix*der(f1)``):
     exonerates abrupt faults (steps, saturation, stuck). A fault that grows slower than the
     residual's threshold over its coefficient is not seen, so a slow gyro drift can be
     reported as the UV fault it mimics; see ``docs/detection.md``;
   * ``modulated``: the coefficient depends on signals (gyroscopic terms ``(Ix-Iz)*g3*f1``):
     the response vanishes when the rates are small, so it never exonerates;
   * ``integral``: only inside an integral (``ARR7: -w0*integral(f3)``), slow and weak: never
     exonerates.

   A fault that moves one of its residuals only weakly therefore stays in the candidate set
   (an ambiguity) instead of being replaced by another fault.
4. Candidates are grouped by identical signature over the evaluated residuals (faults no
   residual can tell apart, e.g. ``[f1, f3]`` with the paper's ARRs); groups sorted.

Example:
    >>> iso = Isolator({"R1": ("a",), "R2": ("a", "b")}, ("a", "b"),
    ...                {("R1", "a"): "direct", ("R2", "a"): "direct", ("R2", "b"): "direct"})
    >>> iso.candidates(fired={"R2"}, quiet={"R1"}, settled=True)[0]
    (('b',),)
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from spacecraft_fdi.residuals.sensitivity import EXONERATING, SENSITIVITY_CLASSES

__all__ = ["EXONERATING", "SENSITIVITY_CLASSES", "Isolator"]

class Isolator:
    """Single-fault isolation against a signature (see the module docstring).

    Args:
        signature: Residual id -> faults it is sensitive to.
        faults: Fault names, in model order.
        sensitivity: ``(residual, fault) -> class`` (:data:`SENSITIVITY_CLASSES`); missing
            pairs of the signature count as ``modulated`` (never exonerate).
    """

    def __init__(self, signature: Mapping[str, Sequence[str]], faults: Sequence[str],
                 sensitivity: Mapping[tuple[str, str], str]) -> None:
        self.signature = {r: frozenset(fs) for r, fs in signature.items()}
        self.faults = tuple(faults)
        self.sensitivity = dict(sensitivity)
        self._cache: dict[tuple[frozenset[str], frozenset[str], bool], tuple[
            tuple[tuple[str, ...], ...], dict[str, tuple[str, ...]], dict[str, tuple[str, ...]]]
        ] = {}
        cols: dict[str, frozenset[str]] = {}
        for f in self.faults:
            cols[f] = frozenset(r for r, fs in self.signature.items() if f in fs)
        self._columns = cols

    def exonerates(self, residual: str, fault: str) -> bool:
        """True if a quiet ``residual`` rules ``fault`` out."""
        return self.sensitivity.get((residual, fault), "modulated") in EXONERATING

    def candidates(self, *, fired: Iterable[str], quiet: Iterable[str], settled: bool
                   ) -> tuple[tuple[tuple[str, ...], ...], dict[str, tuple[str, ...]],
                              dict[str, tuple[str, ...]]]:
        """Return ``(groups, support, exonerated)`` for a fired set and a quiet set.

        ``support``: candidate -> fired residuals it explains; ``exonerated``: fault ruled out
        -> the quiet residuals that did it (only when ``settled``).
        """
        fired_s, quiet_s = frozenset(fired), frozenset(quiet)
        key = (fired_s, quiet_s, settled)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        if not fired_s:
            res: tuple[tuple[tuple[str, ...], ...], dict[str, tuple[str, ...]],
                       dict[str, tuple[str, ...]]] = ((), {}, {})
            self._cache[key] = res
            return res
        consistent = [f for f in self.faults
                      if fired_s <= self._columns[f] and self._columns[f]]
        exonerated: dict[str, tuple[str, ...]] = {}
        keep = []
        for f in consistent:
            by = sorted(r for r in quiet_s if f in self.signature.get(r, ()) and
                        self.exonerates(r, f)) if settled else []
            if by:
                exonerated[f] = tuple(by)
            else:
                keep.append(f)
        groups: dict[frozenset[str], list[str]] = {}
        for f in keep:
            groups.setdefault(self._columns[f], []).append(f)
        out = tuple(sorted(tuple(sorted(g)) for g in groups.values()))
        support = {f: tuple(sorted(fired_s)) for f in keep}
        res = (out, support, exonerated)
        if len(self._cache) < 4096:
            self._cache[key] = res
        return res
