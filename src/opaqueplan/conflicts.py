"""Conflicts between robots' paths, as a MAPF validator names them.

Paths are the 2h+1 markings ``M_0, M_u1, M_o1, …``; sub-step k moves from
marking k-1 to marking k. Three kinds of conflict (see docs/semantics.md):

- ``vertex``: two robots in one cell at one marking;
- ``swap``: two robots cross one edge in opposite directions in one sub-step;
- ``follow``: a robot enters, in sub-step k, the cell another robot leaves in
  sub-step k (a swap and a rotation of three or more robots are follows too).

Twins are hypothetical and never take part. The verifier uses this module;
the engines keep their own conflict detection, so that a bug in one is
caught by the other.

Examples
--------
>>> c = first_conflict({"r1": [0, 1, 1], "r2": [1, 0, 0]}, {"vertex", "swap"}, ["a", "b"])
>>> c.kind, c.robots, c.substep, str(c)
('swap', ('r1', 'r2'), 1, 'r1 and r2 swap a <-> b in sub-step 1 (M_0 -> M_u1)')
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass


def marking_name(k: int) -> str:
    """``M_0``, ``M_u1``, ``M_o1``, ``M_u2``, … for marking k = 0, 1, 2, 3, …"""
    if k == 0:
        return "M_0"
    return f"M_u{(k + 1) // 2}" if k % 2 else f"M_o{k // 2}"


@dataclass(frozen=True)
class Conflict:
    """One conflict: its kind, the two robots, the cells, and the sub-step (0: the start marking).

    For a vertex conflict ``substep`` is the marking both robots share (0 for
    the starts) and ``cells`` is that one cell; for swap and follow it is the
    sub-step of the moves, and ``cells`` is the first robot's move ``(from, to)``.
    """

    kind: str
    robots: tuple[str, str]
    cells: tuple[str, ...]
    substep: int

    def __str__(self) -> str:
        a, b = self.robots
        k = self.substep
        if self.kind == "vertex":
            return f"{a} and {b} are both in {self.cells[0]} at marking {k} ({marking_name(k)})"
        step = f"in sub-step {k} ({marking_name(k - 1)} -> {marking_name(k)})"
        if self.kind == "swap":
            return f"{a} and {b} swap {self.cells[0]} <-> {self.cells[1]} {step}"
        return f"{a} enters {self.cells[1]} while {b} leaves it {step}"

    def to_dict(self) -> dict[str, object]:
        return {"kind": self.kind, "robots": list(self.robots), "cells": list(self.cells), "substep": self.substep}


def first_conflict(paths: Mapping[str, Sequence[int]], kinds: Collection[str], names: Sequence[str]) -> Conflict | None:
    """The earliest conflict of a kind in ``kinds`` (by marking, then robot order), or None.

    ``paths`` maps a robot to its cell indices; ``names[c]`` is the name of cell c.
    """
    robots = list(paths)
    if not kinds or len(robots) < 2:
        return None
    length = min(len(p) for p in paths.values())
    for k in range(length):
        if "vertex" in kinds:
            where: dict[int, str] = {}
            for r in robots:
                c = paths[r][k]
                if c in where:
                    return Conflict("vertex", (where[c], r), (names[c],), k)
                where[c] = r
        if k == 0:
            continue
        moves = {r: (paths[r][k - 1], paths[r][k]) for r in robots if paths[r][k - 1] != paths[r][k]}
        if "swap" in kinds:
            by_move = {m: r for r, m in moves.items()}
            for r, (a, b) in moves.items():
                other = by_move.get((b, a))
                if other is not None:
                    return Conflict("swap", (r, other), (names[a], names[b]), k)
        if "follow" in kinds:
            leaving = {a: r for r, (a, _) in moves.items()}
            for r, (a, b) in moves.items():
                other = leaving.get(b)
                if other is not None and other != r:  # a swap (and a rotation) is a follow too
                    return Conflict("follow", (r, other), (names[a], names[b]), k)
    return None
