# SPDX-License-Identifier: Apache-2.0
"""Bulk MSO records: thousands of MSO sets as arrays, named and serialised only when asked.

A model with tens of thousands of MSO sets spent most of its analysis in one Python record
per set, built one bit at a time (the names, fault and known-signal sets, the causality, then a
dict per set for ``json.dumps``). :class:`MsoTable` does the same work in bulk:

* **Order**: ``MSO1, MSO2...`` sort by (number of model equations, number of equations, the
  equation indices). For two sets of equal size, comparing the ascending index tuples is
  comparing the lowest bit of their symmetric difference: the set holding it comes first, so
  the third key is the bit-reversed mask, descending. With at most 64 equations the masks are
  a numpy ``uint64`` array and the order is one ``np.lexsort`` on (popcount of the model
  part, popcount, ``~reverse(mask)``); popcounts and the reversal are per-byte table lookups.
* **Faults and known signals**: per 8-equation chunk of the mask, a 256-entry table of the OR
  of the equations' fault (known-signal) masks; a set's mask is the OR of its chunks' entries,
  vectorised over the sets.
* **Causality**: :func:`~spacecraft_fdi.analysis.structure.causality.causality_flags`, one C
  call for every set (``DER``/``INT`` bits per set; the Python twin without the extension).
* **Names and JSON**: a record (:class:`~spacecraft_fdi.analysis.structural.Mso`, an
  :class:`~spacecraft_fdi.analysis.result.Arr`, its JSON dict) is built only when one is looked
  at (:class:`RecordView`, a lazy read-only sequence). ``analyze --json`` writes the lists
  from per-chunk tables of pre-encoded name fragments (``json.dumps`` of every name once),
  streamed in batches: the same bytes as ``json.dumps(result.to_json(), indent=2)``
  (test/analysis/test_analysis_structural_bulk.py holds both to the record-by-record reference).

Structures wider than 64 equations (or with more than 64 faults or known signals) take the
same steps on Python ints (the reference order key), with the same results.

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> from spacecraft_fdi.analysis.structure.graph import structure_of
    >>> from spacecraft_fdi.analysis.structure.mso import find_mso_masks
    >>> s = structure_of(load_model().restrict("system"))
    >>> t = MsoTable.build(s, find_mso_masks(s.incidence))
    >>> len(t), t.equations(0), t.faults(3)
    (55, ('C18',), ('f2', 'f_theta'))
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar, overload

import numpy as np

from spacecraft_fdi import native
from spacecraft_fdi.analysis.structure.causality import DER, INT, causality_flags
from spacecraft_fdi.analysis.structure.graph import Structure, bits

T = TypeVar("T")

_POP8 = np.array([bin(v).count("1") for v in range(256)], dtype=np.int64)
_REV8 = np.array([int(f"{v:08b}"[::-1], 2) for v in range(256)], dtype=np.uint8)
_BATCH = 64
"""Records per streamed JSON chunk (about 64 KB: below the allocator's mmap threshold, so
chunk buffers are reused instead of being mapped and faulted in afresh)."""


def _reference_key(s: Structure, mask: int) -> tuple[int, int, tuple[int, ...]]:
    """The documented MSO order (the record-by-record definition the bulk order equals)."""
    return (bin(mask & s.model_mask).count("1"), bin(mask).count("1"), tuple(bits(mask)))


def _chunk_or_tables(per_equation: Sequence[int], n: int) -> list[list[int]]:
    """Per 8-equation chunk: table[v] = OR of ``per_equation[e]`` over the bits e of v."""
    tables = []
    for lo in range(0, n, 8):
        vals = [per_equation[e] if e < n else 0 for e in range(lo, lo + 8)]
        t = [0] * 256
        for v in range(1, 256):
            low = v & -v
            t[v] = t[v ^ low] | vals[low.bit_length() - 1]
        tables.append(t)
    return tables


def _chunk_text_tables(names: Sequence[str | None], n: int, prefix: str) -> list[list[str]]:
    """Per 8-equation chunk: table[v] = the ``prefix + json(name) + ","`` fragments of v's
    bits, in bit order (``None`` names are left out)."""
    tables = []
    for lo in range(0, n, 8):
        frags = []
        for e in range(lo, lo + 8):
            name = names[e] if e < n else None
            frags.append("" if name is None else f"{prefix}{json.dumps(name)},")
        t = [""] * 256
        for v in range(1, 256):
            low = v & -v
            # fragments in ascending bit order: the lowest bit first
            t[v] = frags[low.bit_length() - 1] + t[v ^ low]
        tables.append(t)
    return tables


def _chunk_name_tables(names: Sequence[str | None], n: int) -> list[list[tuple[str, ...]]]:
    """Per 8-equation chunk: table[v] = the names of v's bits, in bit order."""
    tables = []
    for lo in range(0, n, 8):
        own = [names[e] if e < n else None for e in range(lo, lo + 8)]
        t: list[tuple[str, ...]] = [()] * 256
        for v in range(1, 256):
            low = v & -v
            name = own[low.bit_length() - 1]
            t[v] = ((name,) if name is not None else ()) + t[v ^ low]
        tables.append(t)
    return tables


class MsoTable:
    """Every MSO set of a structure, in id order, as arrays (see the module docstring).

    Attributes:
        structure: The structure the masks are over.
        masks: Equation bitmasks (``Structure.equations``), id order (``MSO1`` first).
        fault_masks: Per set, bitmask over ``structure.faults``.
        known_masks: Per set, bitmask over ``structure.known``.
        flags: Per set, ``DER | INT`` bits (causality usable); every bit set without causality.
    """

    __slots__ = ("_bytes", "_causality", "_eq_names", "_names_cache", "_text", "fault_masks",
                 "flags", "known_masks", "masks", "structure")

    def __init__(self, structure: Structure, masks: list[int], fault_masks: list[int],
                 known_masks: list[int], flags: bytes,
                 byte_columns: list[list[int]] | None = None) -> None:
        self.structure = structure
        self.masks = masks
        self.fault_masks = fault_masks
        self.known_masks = known_masks
        self.flags = flags
        self._bytes = byte_columns
        self._eq_names: list[list[tuple[str, ...]]] | None = None
        self._names_cache: dict[tuple[str, int], tuple[str, ...]] = {}
        self._text: dict[tuple[str, int], Any] = {}
        self._causality = {f: {"der": bool(f & DER), "int": bool(f & INT), "mixed": True}
                           for f in range(4)}

    # -- construction ------------------------------------------------------------------------

    @classmethod
    def build(cls, s: Structure, masks: Sequence[int], *, with_causality: bool = True,
              engine: str | None = None) -> MsoTable:
        """Sort ``masks`` into id order and compute the per-set fault, known and causality data.

        ``engine="python"`` takes the record-by-record reference steps (Python ints, the
        order key of the module docstring, the Python causality tests) whatever the size;
        ``"auto"`` (and ``"native"``) the bulk ones wherever they apply; ``None`` the process
        default (``spacecraft_fdi/native``). Both give the same table.

        Raises:
            UnknownEngine: an unknown ``engine``.
        """
        engine = native.resolve(engine, what="MSO table")
        n = len(s.equations)
        bulk = (engine != "python" and n <= 64 and len(s.faults) <= 64
                and len(s.known) <= 64 and len(masks) > 0)
        if bulk:
            arr = np.array(masks, dtype="<u8")
            by = arr.view(np.uint8).reshape(-1, 8)
            model = (arr & np.uint64(s.model_mask)).view(np.uint8).reshape(-1, 8)
            pop_all = _POP8[by].sum(axis=1)
            pop_model = _POP8[model].sum(axis=1)
            rev = np.ascontiguousarray(_REV8[by[:, ::-1]]).view("<u8").ravel()
            order = np.lexsort((~rev, pop_all, pop_model))
            arr = arr[order]
            by = by[order]
            nchunk = (n + 7) // 8
            fm = np.zeros(len(arr), dtype=np.uint64)
            km = np.zeros(len(arr), dtype=np.uint64)
            ft = _chunk_or_tables(s.fault_mask, n)
            kt = _chunk_or_tables(s.known_mask, n)
            for c in range(nchunk):
                col = by[:, c]
                fm |= np.array(ft[c], dtype=np.uint64)[col]
                km |= np.array(kt[c], dtype=np.uint64)[col]
            sorted_masks = arr.tolist()
            columns = [by[:, c].tolist() for c in range(nchunk)]
            fms, kms = fm.tolist(), km.tolist()
        else:
            sorted_masks = sorted(masks, key=lambda m: _reference_key(s, m))
            columns = None
            fms, kms = [], []
            for m in sorted_masks:
                f = k = 0
                for i in bits(m):
                    f |= s.fault_mask[i]
                    k |= s.known_mask[i]
                fms.append(f)
                kms.append(k)
        if with_causality:
            flags = causality_flags(s.incidence, s.differential, sorted_masks,
                                    engine="python" if engine == "python" else "auto")
        else:
            flags = bytes([DER | INT]) * len(sorted_masks)
        return cls(s, sorted_masks, fms, kms, flags, columns)

    # -- per-set data --------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.masks)

    def usable(self, causality: str) -> list[int]:
        """Indices of the sets usable under ``causality`` (id order)."""
        if causality == "mixed":
            return list(range(len(self.masks)))
        bit = DER if causality == "der" else INT
        return [i for i, f in enumerate(self.flags) if f & bit]

    def count(self, causality: str) -> int:
        """How many sets are usable under ``causality``."""
        if causality == "mixed":
            return len(self.flags)
        bit = DER if causality == "der" else INT
        return sum(self.flags.count(f) for f in range(4) if f & bit)

    def causality(self, i: int) -> dict[str, bool]:
        """``{"der": .., "int": .., "mixed": True}`` of set ``i`` (a fresh dict)."""
        return dict(self._causality[self.flags[i]])

    def _names(self, kind: str, mask: int, names: Sequence[str]) -> tuple[str, ...]:
        key = (kind, mask)
        out = self._names_cache.get(key)
        if out is None:
            out = tuple(names[j] for j in bits(mask))
            self._names_cache[key] = out
        return out

    def faults(self, i: int) -> tuple[str, ...]:
        """Faults of set ``i``, model order."""
        return self._names("f", self.fault_masks[i], self.structure.faults)

    def known(self, i: int) -> tuple[str, ...]:
        """Known signals of set ``i``, model order."""
        return self._names("k", self.known_masks[i], self.structure.known)

    def equations(self, i: int) -> tuple[str, ...]:
        """Model equation ids of set ``i`` (no differential constraints), model order."""
        s = self.structure
        if self._eq_names is None:
            n = len(s.equations)
            model = [e if j < s.n_model else None for j, e in enumerate(s.equations)]
            self._eq_names = _chunk_name_tables(model, n)
        m = self.masks[i] & s.model_mask
        out: tuple[str, ...] = ()
        for t in self._eq_names:
            out += t[m & 0xFF]
            m >>= 8
        return out

    def constraints(self, i: int) -> tuple[str, ...]:
        """The differential constraints ``D_x`` set ``i`` uses."""
        return self.structure.names(self.masks[i] & ~self.structure.model_mask)

    def fault_signatures(self, indices: Sequence[int]) -> list[int]:
        """The distinct fault masks of the sets ``indices`` (any order)."""
        fm = self.fault_masks
        return list({fm[i] for i in indices})

    # -- JSON ---------------------------------------------------------------------------------

    def _columns(self) -> list[list[int]]:
        if self._bytes is None:
            n = len(self.structure.equations)
            self._bytes = [[(m >> lo) & 0xFF for m in self.masks] for lo in range(0, n, 8)]
        return self._bytes

    def _equation_texts(self, level: int) -> list[str]:
        """Per set, the JSON list of its model equations at nesting ``level + 2`` (cached)."""
        key = ("eq", level)
        if key not in self._text:
            s = self.structure
            n = len(s.equations)
            model = [e if j < s.n_model else None for j, e in enumerate(s.equations)]
            tabs = _chunk_text_tables(model, n, "\n" + " " * (2 * (level + 3)))
            close = "\n" + " " * (2 * (level + 2)) + "]"
            # one pass per 8-equation chunk, then one join per set
            parts = [[tab[v] for v in col] for tab, col in zip(tabs, self._columns(),
                                                              strict=True)]
            bodies = map("".join, zip(*parts, strict=True))
            self._text[key] = [f"[{b[:-1]}{close}" if b else "[]" for b in bodies]
        out: list[str] = self._text[key]
        return out

    def _list_text(self, kind: str, mask: int, level: int) -> str:
        """JSON list at nesting ``level + 2`` of the faults (``f``), known signals (``k``) or
        differential constraints (``c``, mask over the equations) of a mask (cached)."""
        cache: dict[int, str] = self._text.setdefault((kind, level), {})
        out = cache.get(mask)
        if out is None:
            s = self.structure
            names = s.faults if kind == "f" else s.known if kind == "k" else s.equations
            i4 = " " * (2 * (level + 3))
            items = [i4 + json.dumps(names[j]) for j in bits(mask)]
            out = ("[\n" + ",\n".join(items) + "\n" + " " * (2 * (level + 2)) + "]"
                   if items else "[]")
            cache[mask] = out
        return out

    def _causality_text(self, flag: int, level: int) -> str:
        cache: dict[int, str] = self._text.setdefault(("caus", level), {})
        out = cache.get(flag)
        if out is None:
            i3, i4 = " " * (2 * (level + 2)), " " * (2 * (level + 3))
            out = ("{\n" + ",\n".join(f"{i4}{json.dumps(c)}: {json.dumps(v)}"
                                       for c, v in self._causality[flag].items())
                   + "\n" + i3 + "}")
            cache[flag] = out
        return out

    def joined(self, kind: str, indices: Sequence[int]) -> list[str]:
        """Per set of ``indices``, its names joined by single spaces: model equations
        (``"eq"``), faults (``"f"``) or known signals (``"k"``) -- the tables of ``analyze``."""
        if kind == "eq":
            key = ("eq-joined", 0)
            if key not in self._text:
                s = self.structure
                n = len(s.equations)
                model = [e if j < s.n_model else None for j, e in enumerate(s.equations)]
                tabs = [[" ".join(t) + " " if t else "" for t in tab]
                        for tab in _chunk_name_tables(model, n)]
                parts = [[tab[v] for v in col] for tab, col in zip(tabs, self._columns(),
                                                                  strict=True)]
                self._text[key] = [b[:-1] for b in map("".join, zip(*parts, strict=True))]
            eqs: list[str] = self._text[key]
            return [eqs[i] for i in indices]
        masks = self.fault_masks if kind == "f" else self.known_masks
        names = self.structure.faults if kind == "f" else self.structure.known
        cache: dict[int, str] = self._text.setdefault(("joined", kind), {})
        out = []
        for i in indices:
            m = masks[i]
            txt = cache.get(m)
            if txt is None:
                txt = cache[m] = " ".join(names[j] for j in bits(m))
            out.append(txt)
        return out

    def json_items(self, indices: Sequence[int], kind: str, level: int) -> Iterator[str]:
        """The JSON text of the records ``indices``, as ``json.dumps(..., indent=2)`` writes a
        list at nesting ``level``: ``[``, the items (``,``-separated, one key per line), ``]``.

        ``kind`` ``"arr"``: :meth:`Arr.to_json` objects; ``"mso"``: :meth:`Mso.to_json`.
        Per set only its equation list is new text (one table lookup per 8-equation chunk);
        the fault, known-signal, constraint and causality parts are shared by every set with
        the same masks, so each distinct one is encoded once.
        """
        if not indices:
            yield "[]"
            return
        i2, i3 = " " * (2 * (level + 1)), " " * (2 * (level + 2))
        eqs = self._equation_texts(level)
        fms, kms, flags, masks = self.fault_masks, self.known_masks, self.flags, self.masks
        nm = self.structure.n_model
        tails: dict[tuple[int, ...], str] = self._text.setdefault(("tail", kind, level), {})
        yield "[\n"
        for lo in range(0, len(indices), _BATCH):
            chunk = indices[lo:lo + _BATCH]
            recs = []
            for i in chunk:
                if kind == "arr":
                    tk: tuple[int, ...] = (fms[i], kms[i], flags[i])
                else:
                    tk = (fms[i], kms[i], flags[i], masks[i] >> nm)
                tail = tails.get(tk)
                if tail is None:
                    f = self._list_text("f", tk[0], level)
                    k = self._list_text("k", tk[1], level)
                    c = self._causality_text(tk[2], level)
                    if kind == "arr":
                        tail = (f',\n{i3}"faults": {f},\n{i3}"known": {k},\n'
                                f'{i3}"causality": {c}\n{i2}}}')
                    else:
                        con = self._list_text("c", tk[3] << nm, level)
                        tail = (f',\n{i3}"faults": {f},\n{i3}"causality": {c},\n'
                                f'{i3}"constraints": {con},\n{i3}"known": {k}\n{i2}}}')
                    tails[tk] = tail
                if kind == "arr":
                    recs.append(f'{i2}{{\n{i3}"id": "MSO{i + 1}",\n{i3}"node": null,\n'
                                f'{i3}"equations": {eqs[i]}{tail}')
                else:
                    recs.append(f'{i2}{{\n{i3}"id": "MSO{i + 1}",\n{i3}"equations": {eqs[i]}'
                                f'{tail}')
            more = lo + _BATCH < len(indices)
            yield ",\n".join(recs) + (",\n" if more else "")
        yield "\n" + " " * (2 * level) + "]"


class RecordView(Sequence[T]):
    """A read-only sequence of records of an :class:`MsoTable`, each built on first access.

    Compares equal to any sequence with the same items (a tuple of the records); pickles as
    that tuple. :meth:`json_chunks` streams the JSON of the list (see
    :meth:`MsoTable.json_items`).
    """

    __slots__ = ("_cache", "_indices", "_kind", "_make", "_table")

    def __init__(self, table: MsoTable, indices: Sequence[int], kind: str,
                 make: Callable[[MsoTable, int], T]) -> None:
        self._table = table
        self._indices = list(indices)
        self._kind = kind
        self._make = make
        self._cache: dict[int, T] = {}

    @property
    def table(self) -> MsoTable:
        """The table the records come from."""
        return self._table

    @property
    def indices(self) -> list[int]:
        """Indices of the records in the table (id order)."""
        return self._indices

    def __len__(self) -> int:
        return len(self._indices)

    @overload
    def __getitem__(self, i: int) -> T: ...

    @overload
    def __getitem__(self, i: slice) -> tuple[T, ...]: ...

    def __getitem__(self, i: int | slice) -> T | tuple[T, ...]:
        if isinstance(i, slice):
            return tuple(self[j] for j in range(*i.indices(len(self._indices))))
        if i < 0:
            i += len(self._indices)
        if not 0 <= i < len(self._indices):
            raise IndexError("record index out of range")
        out = self._cache.get(i)
        if out is None:
            out = self._make(self._table, self._indices[i])
            self._cache[i] = out
        return out

    def __iter__(self) -> Iterator[T]:
        for i in range(len(self._indices)):
            yield self[i]

    def __eq__(self, other: object) -> bool:
        if isinstance(other, RecordView):
            other = tuple(other)
        if not isinstance(other, Sequence) or isinstance(other, (str, bytes)):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other))

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __reduce__(self) -> tuple[Any, ...]:
        return (tuple, (tuple(self),))

    def __repr__(self) -> str:
        return f"<{len(self)} {self._kind} records of {len(self._table)} MSO sets>"

    def json_chunks(self, level: int) -> Iterator[str]:
        """The JSON list of these records at nesting ``level``, in chunks."""
        return self._table.json_items(self._indices, self._kind, level)

