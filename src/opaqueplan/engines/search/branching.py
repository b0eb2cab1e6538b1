"""Conflicts between real paths and the two ways conflict-based search splits on one.

A *conflict* is found here apart from the verifier's (:mod:`opaqueplan.conflicts`),
all markings at once with numpy. A *split* turns a conflict into two sets
of constraints whose plans together are every conflict-free plan:

* the standard split bans each of the two robots from its part of the
  conflict (one child each);
* the *disjoint* split (Li et al., 2019) picks one robot x and branches on
  whether x does its part (a *positive* constraint, with the constraints it
  implies for every other robot) or not. The children's plans are disjoint.

Constraint items, per robot: ``("cell", c, k)`` not in cell c at marking k;
``("move", a, b, k)`` not a -> b in sub-step k; ``("at", c, k)`` in cell c at
marking k (a positive constraint). The items bind a robot by its index, that
is by its start, never by the role the combination step gives it: a node's
cost is the least over every assignment of roles under its constraints, so
both splits keep every conflict-free plan.

Examples
--------
>>> [c.kind for c in conflicts([(0, 1, 2), (2, 1, 0)], frozenset({"vertex", "swap"}))]
['vertex']
>>> [(c.kind, c.a, c.b, c.k) for c in conflicts([(0, 0, 1), (1, 1, 0)], frozenset({"swap"}))]
[('swap', 0, 1, 2)]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...problem import Problem

Items = frozenset


@dataclass(frozen=True)
class Conflict:
    kind: str
    a: int
    b: int
    k: int  # marking (vertex) or sub-step (swap, follow)
    cell: int  # the shared cell (vertex), a's target (swap: a's source is `other`), the entered cell (follow)
    other: int = -1


_RANK = {"vertex": 0, "swap": 1, "follow": 1}


def conflicts(paths: Sequence[Sequence[int]], kinds: frozenset[str], first_only: bool = False) -> list[Conflict]:
    """Conflicts between real paths, earliest marking first (then vertex before moves, then robot order)."""
    if not kinds or len(paths) < 2:
        return []
    P = np.asarray(paths, dtype=np.int64)
    R, L = P.shape
    n = int(P.max()) + 1
    rows: list[tuple[int, int, int, str, int, int, int]] = []  # (k, rank, a, kind, b, cell, other)
    if "vertex" in kinds:
        key = (np.arange(L)[None, :] * n + P).ravel() * R + np.repeat(np.arange(R), L)
        s = np.sort(key)
        cell_k = s // R
        for i in np.flatnonzero(cell_k[1:] == cell_k[:-1]):
            k, c = divmod(int(cell_k[i]), n)
            rows.append((k, 0, int(s[i] % R), "vertex", int(s[i + 1] % R), c, -1))
    if L > 1 and ("swap" in kinds or "follow" in kinds):
        src, dst = P[:, :-1], P[:, 1:]
        r, t = np.nonzero(src != dst)  # movers: robot r in sub-step t + 1
        if len(r) > 1:
            k = t + 1
            leave = k * n + src[r, t]
            order = np.argsort(leave, kind="stable")
            lk = leave[order]
            want = k * n + dst[r, t]
            at = np.searchsorted(lk, want, side="right") - 1  # the last robot leaving the entered cell
            hit = np.flatnonzero((at >= 0) & (lk[np.clip(at, 0, None)] == want))
            a, ti = r[hit], t[hit]
            b = r[order[at[hit]]]
            swap = dst[b, ti] == src[a, ti]
            keep = (swap & (a < b)) if "swap" in kinds else np.zeros(len(hit), dtype=bool)
            if "follow" in kinds:
                keep |= ~swap if "swap" in kinds else np.ones(len(hit), dtype=bool)
            for i in np.flatnonzero(keep):
                kind = "swap" if swap[i] and "swap" in kinds else "follow"
                x, y, tt = int(a[i]), int(b[i]), int(ti[i])
                rows.append((tt + 1, 1, x, kind, y, int(dst[x, tt]), int(src[x, tt])))
    rows.sort()
    out = [Conflict(kind, a, b, k, c, o) for k, _, a, kind, b, c, o in rows]
    return out[:1] if first_only else out


def _enter(problem: Problem, c: int, k: int) -> Items:
    return frozenset(("move", x, c, k) for x in problem.workspace.neighbours[c])


def _leave(problem: Problem, c: int, k: int) -> Items:
    return frozenset(("move", c, y, k) for y in problem.workspace.neighbours[c])


def branches(c: Conflict, problem: Problem) -> tuple[tuple[int, Items], tuple[int, Items]]:
    """The standard split: (robot, constraint items) of each child, each child banning one robot."""
    if c.kind == "vertex":
        return (c.a, frozenset({("cell", c.cell, c.k)})), (c.b, frozenset({("cell", c.cell, c.k)}))
    if c.kind == "swap":
        return (c.a, frozenset({("move", c.other, c.cell, c.k)})), (c.b, frozenset({("move", c.cell, c.other, c.k)}))
    return (c.a, _enter(problem, c.cell, c.k)), (c.b, _leave(problem, c.cell, c.k))


def disjoint(c: Conflict, problem: Problem) -> tuple[int, Items, Items, Items]:
    """The disjoint split on robot ``c.a``: (robot, what it must do, what the others then must not, its ban).

    The first child gives the robot the positive items and every other robot
    the implied bans; the second gives the robot the ban of the standard
    split. A positive item ``("at", c, 0)`` would be the robot's start, so it
    is left out.
    """
    kinds = problem.collisions
    x, k = c.a, c.k
    if c.kind == "vertex":
        return x, frozenset({("at", c.cell, k)}), frozenset({("cell", c.cell, k)}), frozenset({("cell", c.cell, k)})
    if c.kind == "swap":  # x: other -> cell in sub-step k, i.e. in `other` at k - 1 and in `cell` at k
        must = {("at", c.cell, k)} | ({("at", c.other, k - 1)} if k > 1 else set())
        others = {("move", c.cell, c.other, k)}
        if "vertex" in kinds:
            others |= {("cell", c.cell, k), ("cell", c.other, k - 1)}
        if "follow" in kinds:
            others |= _enter(problem, c.other, k) | _leave(problem, c.cell, k)
        return x, frozenset(must), frozenset(others), frozenset({("move", c.other, c.cell, k)})
    # follow: x enters `cell` in sub-step k, i.e. it is there at k and was not at k - 1
    must = frozenset({("at", c.cell, k)} | ({("cell", c.cell, k - 1)} if k > 1 else set()))
    others = set(_leave(problem, c.cell, k))
    if "vertex" in kinds:
        others.add(("cell", c.cell, k))
    return x, must, frozenset(others), _enter(problem, c.cell, k)


def satisfies(path: Sequence[int] | np.ndarray, items: Items) -> bool:
    """Whether a real path meets constraint items."""
    for it in items:
        if it[0] == "cell":
            if path[it[2]] == it[1]:
                return False
        elif it[0] == "at":
            if path[it[2]] != it[1]:
                return False
        elif path[it[3] - 1] == it[1] and path[it[3]] == it[2]:
            return False
    return True


def kept_out(path: Sequence[int], kinds: frozenset[str], problem: Problem) -> set[tuple]:
    """Constraint items that keep another robot out of conflict with ``path``."""
    out: set[tuple] = set()
    nbrs = problem.workspace.neighbours
    for k in range(1, len(path)):
        u, v = int(path[k - 1]), int(path[k])
        if "vertex" in kinds:
            out.add(("cell", v, k))
        if u != v and "swap" in kinds:
            out.add(("move", v, u, k))
        if u != v and "follow" in kinds:  # nobody enters the cell it leaves, nor leaves the one it enters
            out.update(("move", x, u, k) for x in nbrs[u])
            out.update(("move", v, y, k) for y in nbrs[v])
    return out
