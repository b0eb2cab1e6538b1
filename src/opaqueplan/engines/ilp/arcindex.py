"""The column of each arc, looked up by its key without a Python object per column.

A key is ``(flow key, sub-step, source, destination[, twin source, twin
destination][, visit state])``, as :func:`~.codec.index_arcs` names arcs.
Per flow the integer fields are packed into one int64 (mixed radix, the
radices from the flow's own largest values) and sorted, so a lookup is a
binary search and two models' common arcs are one sorted intersection.
A dict of tuples took about 190 bytes per column (400 MB on a 2.2 million
column model); this takes 16.

Examples
--------
>>> import numpy as np
>>> from opaqueplan.engines.ilp.model import Flow
>>> fl = Flow(("merged",), -1, False, True)
>>> fl.add_layer(np.array([7, 8]), 1, np.array([0, 0]), np.array([0, 1]), np.array([-1, 3]))
>>> index = ArcIndex([fl])
>>> index[(("merged",), 1, 0, 1)], (("merged",), 1, 1, 0) in index, len(index)
(8, False, 2)
>>> sorted(index.items())
[((('merged',), 1, 0, 0), 7), ((('merged',), 1, 0, 1), 8)]
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

import numpy as np

from .model import Flow

_FIELDS = 2**62  # packed keys stay below this


def arc_fields(fl: Flow) -> list[np.ndarray]:
    """The integer fields of a flow's arc keys, in key order."""
    fields = [fl.cat("substep"), fl.cat("src"), fl.cat("dst")]
    if fl.key[0] == "pair":
        fields += [fl.cat("tsrc"), fl.cat("tdst")]
    if fl.rsrc:  # a shadow pair flow (twins 2 .. k-1 of a pair robot): the robot's side of the arc
        fields += [fl.cat("rsrc"), fl.cat("rdst")]
    if fl.msrc:
        fields.append(fl.cat("msrc"))
    return [np.asarray(f, dtype=np.int64) for f in fields]


class _FlowIndex:
    """One flow's packed, sorted keys and their columns (or a dict when the fields do not pack)."""

    def __init__(self, fields: list[np.ndarray], cols: np.ndarray) -> None:
        self.width = len(fields)
        self.radix = [int(f.max()) + 1 if len(f) else 1 for f in fields]
        self.table: dict[tuple, int] | None = None
        if int(np.prod([float(r) for r in self.radix])) >= _FIELDS:
            self.table = {tuple(int(v) for v in row): int(c) for row, c in zip(zip(*fields), cols)}
            return
        packed = self._pack(fields)
        order = np.argsort(packed, kind="stable")
        self.keys, self.cols = packed[order], np.asarray(cols, dtype=np.int64)[order]

    def _pack(self, fields) -> np.ndarray:
        out = np.zeros(len(fields[0]), dtype=np.int64)
        for f, r in zip(fields, self.radix):
            out = out * r + f
        return out

    def find(self, values: tuple) -> int | None:
        if len(values) != self.width:
            return None
        if self.table is not None:
            return self.table.get(tuple(int(v) for v in values))
        if any(not 0 <= int(v) < r for v, r in zip(values, self.radix)):
            return None
        key = self._pack([np.array([int(v)]) for v in values])[0]
        i = int(np.searchsorted(self.keys, key))
        return int(self.cols[i]) if i < len(self.keys) and self.keys[i] == key else None

    def fields(self) -> list[np.ndarray]:
        """The keys unpacked into their fields (packed indexes only)."""
        rest, out = self.keys, []
        for r in reversed(self.radix):
            out.append(rest % r)
            rest = rest // r
        return out[::-1]

    def rows(self) -> Iterator[tuple[tuple, int]]:
        if self.table is not None:
            yield from self.table.items()
            return
        for values, col in zip(zip(*self.fields()), self.cols):
            yield tuple(int(v) for v in values), int(col)

    def repacked(self, radix: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """These keys packed with another index's radices (keys out of its range dropped), and their columns."""
        fields = self.fields()
        ok = np.ones(len(self.keys), dtype=bool)
        for f, r in zip(fields, radix):
            ok &= f < r
        out = np.zeros(int(ok.sum()), dtype=np.int64)
        for f, r in zip(fields, radix):
            out = out * r + f[ok]
        return out, self.cols[ok]


class ArcIndex(Mapping):
    """``index[(flow key, s, a, c, ...)]`` -> column, for every arc of ``flows``."""

    def __init__(self, flows: list[Flow]) -> None:
        self._flows = {fl.key: _FlowIndex(arc_fields(fl), fl.cat("cols")) for fl in flows if fl.cols}
        self._len = sum(len(fl.cat("cols")) for fl in flows if fl.cols)

    def __getitem__(self, key: tuple) -> int:
        entry = self._flows.get(key[0]) if isinstance(key, tuple) and key else None
        col = entry.find(key[1:]) if entry is not None else None
        if col is None:
            raise KeyError(key)
        return col

    def __iter__(self) -> Iterator[tuple]:
        for fk, entry in self._flows.items():
            for values, _ in entry.rows():
                yield (fk, *values)

    def __len__(self) -> int:
        return self._len

    def items(self):  # type: ignore[override]
        """``(key, column)`` pairs, without a lookup per key."""
        return [((fk, *values), col) for fk, entry in self._flows.items() for values, col in entry.rows()]

    def common(self, other: ArcIndex) -> tuple[np.ndarray, np.ndarray]:
        """The columns of the arcs both indexes hold: (columns here, columns in ``other``)."""
        mine, theirs = [], []
        for fk, a in self._flows.items():
            b = other._flows.get(fk)
            if b is None:
                continue
            if a.table is None and b.table is None and a.width == b.width:
                keys, cols = (b.keys, b.cols) if a.radix == b.radix else b.repacked(a.radix)
                order = np.argsort(keys, kind="stable")
                _, i, j = np.intersect1d(a.keys, keys[order], assume_unique=True, return_indices=True)
                mine.append(a.cols[i])
                theirs.append(cols[order][j])
                continue
            pairs = [(col, b.find(values)) for values, col in a.rows()]
            pairs = [(x, y) for x, y in pairs if y is not None]
            mine.append(np.array([x for x, _ in pairs], dtype=np.int64))
            theirs.append(np.array([y for _, y in pairs], dtype=np.int64))
        if not mine:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        return np.concatenate(mine), np.concatenate(theirs)
