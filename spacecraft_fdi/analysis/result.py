# SPDX-License-Identifier: Apache-2.0
"""Result objects shared by every analysis mode (paper, complete, structural).

:class:`Arr` is one analytical-redundancy relation as a set of model equations; residual
generation, selection and isolation all work from these. :class:`AnalysisResult` carries what
``spacecraft-fdi analyze --json`` writes.

Structural results can hold tens of thousands of records: their ``arrs`` and ``msos`` may be
lazy read-only sequences (``analysis.structure.records.RecordView``, records built on access)
that also stream their own JSON text; :meth:`AnalysisResult.json_chunks` splices that text into
the document, giving the bytes of ``json.dumps(result.to_json(), indent=2)`` without a dict per
record.
"""

from __future__ import annotations

import json
import secrets
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from spacecraft_fdi.errors import UnknownNameError


@dataclass(frozen=True)
class Label:
    """A label S(v) = {F, Y, C}: one way to compute a vertex (paper, Def. 1).

    Attributes:
        faults: F, the faults the derivation depends on.
        known: Y, the known signals (measurements, inputs) it uses.
        equations: C, the equations it goes through.
    """

    faults: frozenset[str]
    known: frozenset[str]
    equations: frozenset[str]

    def union(self, other: Label) -> Label:
        """Return the element-wise union of two labels."""
        return Label(self.faults | other.faults, self.known | other.known,
                     self.equations | other.equations)

    def to_json(self) -> dict[str, list[str]]:
        """Return ``{"faults": [...], "known": [...], "equations": [...]}``, each sorted."""
        return {"faults": sorted(self.faults), "known": sorted(self.known),
                "equations": sorted(self.equations, key=equation_sort_key)}


@dataclass(frozen=True)
class Arr:
    """One analytical-redundancy relation (ARR), as a set of model equations.

    Attributes:
        id: Stable id, e.g. ``"ARR4"`` (paper mode numbers as the paper does).
        equations: Model equation ids it uses (no differential constraints), sorted.
        faults: Faults it is sensitive to (structurally): sorted by name in paper/complete
            mode, in model order in structural mode (the same for the packaged model).
        known: Known signals it uses (ordered as ``faults``).
        node: The AR node (paper/complete modes) or ``None`` (structural).
        labels: The two labels of the AR node it pairs (paper/complete modes).
        causality: For MSOs: whether a residual is computable under ``der``, ``int``, ``mixed``.
    """

    id: str
    equations: tuple[str, ...]
    faults: tuple[str, ...]
    known: tuple[str, ...]
    node: str | None = None
    labels: tuple[Label, Label] | None = None
    causality: Mapping[str, bool] | None = None

    def to_json(self) -> dict[str, Any]:
        """Return the JSON object of ``analyze --json``'s ``arrs`` list."""
        out: dict[str, Any] = {
            "id": self.id,
            "node": self.node,
            "equations": list(self.equations),
            "faults": list(self.faults),
            "known": list(self.known),
        }
        if self.labels is not None:
            out["labels"] = [lab.to_json() for lab in self.labels]
        if self.causality is not None:
            out["causality"] = dict(self.causality)
        return out


@dataclass(frozen=True)
class AnalysisResult:
    """What an analysis of one model at one level finds.

    Attributes:
        model: Model name.
        level: Diagnosis level analysed.
        mode: ``"paper"``, ``"complete"`` or ``"structural"``.
        faults: Faults of the (restricted) model, in model order.
        arrs: The ARRs found (structural: MSOs usable under ``causality``; a lazy sequence).
        detectable: Detectable faults, in model order.
        undetectable: Undetectable faults, in model order.
        non_isolable: Ambiguity groups (each sorted; a fault isolable from all others is in none).
        isolability: Fault -> sorted faults it is NOT isolable from (directional).
        ar_nodes: AR nodes, sorted (paper/complete; empty for structural).
        strongly_derivable: Vertex -> labels (paper/complete).
        fault_derivable: Vertex -> labels (paper/complete).
        causality: Causality assumed (structural) or ``None``.
        msos: Structural mode: every MSO as a JSON-ready dict (a lazy sequence).
        extra: Further mode-specific JSON-ready data (e.g. Step 5 trace, timings).
    """

    model: str
    level: str
    mode: str
    faults: tuple[str, ...]
    arrs: Sequence[Arr]
    detectable: tuple[str, ...]
    undetectable: tuple[str, ...]
    non_isolable: tuple[tuple[str, ...], ...]
    isolability: Mapping[str, tuple[str, ...]]
    ar_nodes: tuple[str, ...] = ()
    strongly_derivable: Mapping[str, tuple[Label, ...]] = field(default_factory=dict)
    fault_derivable: Mapping[str, tuple[Label, ...]] = field(default_factory=dict)
    causality: str | None = None
    msos: Sequence[Mapping[str, Any]] | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    def arr(self, arr_id: str) -> Arr:
        """Return the ARR with this id (KeyError listing the ids if absent)."""
        for a in self.arrs:
            if a.id == arr_id:
                return a
        raise UnknownNameError(f"no ARR '{arr_id}' (ids: {', '.join(a.id for a in self.arrs)})")

    def to_json(self) -> dict[str, Any]:
        """Return the ``analyze --json`` document (keys documented in the README)."""
        return self._doc({})

    def _doc(self, placeholders: Mapping[str, str]) -> dict[str, Any]:
        def records(key: str, seq: Any, fn: Any) -> Any:
            return placeholders[key] if key in placeholders else [fn(x) for x in seq]

        out: dict[str, Any] = {
            "model": self.model,
            "level": self.level,
            "mode": self.mode,
            "causality": self.causality,
            "faults": list(self.faults),
            "detectable": list(self.detectable),
            "undetectable": list(self.undetectable),
            "non_isolable": [list(g) for g in self.non_isolable],
            "isolability": {f: list(v) for f, v in self.isolability.items()},
            "ar_nodes": list(self.ar_nodes),
            "arrs": records("arrs", self.arrs, lambda a: a.to_json()),
            "strongly_derivable": {v: [lab.to_json() for lab in labs]
                                   for v, labs in sorted(self.strongly_derivable.items())},
            "fault_derivable": {v: [lab.to_json() for lab in labs]
                                for v, labs in sorted(self.fault_derivable.items())},
        }
        if self.msos is not None:
            out["msos"] = records("msos", self.msos, dict)
        out.update(self.extra)
        return out

    def json_chunks(self) -> Iterator[str]:
        """The text of ``json.dumps(self.to_json(), indent=2)``, in chunks.

        ``arrs``/``msos`` sequences with a ``json_chunks(level)`` method (the structural
        mode's lazy records) write their own list text; the rest of the document goes through
        ``json.dumps`` with a unique placeholder string where each list goes.
        """
        fast = {k: seq for k, seq in (("arrs", self.arrs), ("msos", self.msos))
                if hasattr(seq, "json_chunks") and k not in self.extra}
        if not fast:
            yield json.dumps(self.to_json(), indent=2)
            return
        token = f"\x00records-{secrets.token_hex(8)}-"
        marks = {k: token + k for k in fast}
        text = json.dumps(self._doc(marks), indent=2)
        spots = []
        for k, mark in marks.items():
            enc = json.dumps(mark)
            if text.count(enc) != 1:  # pragma: no cover - a 64-bit random token
                yield json.dumps(self.to_json(), indent=2)
                return
            spots.append((text.index(enc), len(enc), k))
        pos = 0
        for at, size, k in sorted(spots):
            yield text[pos:at]
            yield from fast[k].json_chunks(1)
            pos = at + size
        yield text[pos:]

def equation_sort_key(eq_id: str) -> tuple[str, int, str]:
    """Sort key that orders ``C2`` before ``C10`` and ``C9`` before ``C9a``."""
    head = eq_id.rstrip("0123456789abcdefghijklmnopqrstuvwxyz_")
    i = len(eq_id.rstrip("abcdefghijklmnopqrstuvwxyz_"))
    digits = eq_id[len(head):i]
    return (head, int(digits) if digits.isdigit() else -1, eq_id[i:])
