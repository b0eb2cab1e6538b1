"""The combination step: one table entry per robot whose union satisfies the task, at least total cost."""

from __future__ import annotations

import numpy as np


def combine(tables: list[np.ndarray], truth: np.ndarray, inf: float) -> tuple[float, list[int]]:
    """Cheapest choice of one table entry per robot whose union satisfies ``truth``.

    ``tables[j][e]`` is robot j's least cost for entry (atom set) e. Returns
    (cost, entries); cost is ``inf`` when no choice satisfies the task.

    >>> t = [np.array([0.0, 3.0, np.inf, 5.0]), np.array([0.0, np.inf, 1.0, np.inf])]
    >>> combine(t, np.array([False, False, False, True]), np.inf)
    (4.0, [1, 2])
    """
    size = len(truth)
    D = np.full(size, np.inf)
    D[0] = 0.0
    x = np.arange(size)
    choices = []
    for T in tables:
        T = np.where(np.asarray(T) < inf, T, np.inf)
        ent = np.flatnonzero(np.isfinite(T))
        reach = np.flatnonzero(np.isfinite(D))
        best = np.full(size, np.inf)
        for e in ent:
            np.minimum.at(best, reach | e, D[reach] + T[e])
        choice = np.full(size, -1, dtype=np.int64)
        for e in ent:
            y = reach | e
            eq = D[reach] + T[e] == best[y]
            choice[y[eq]] = reach[eq] * size + e
        choices.append(choice)
        D = best
    del x
    good = np.flatnonzero(truth & np.isfinite(D))
    if not len(good):
        return np.inf, []
    y = int(good[np.argmin(D[good])])
    cost = float(D[y])
    entries = []
    for choice in reversed(choices):
        c = int(choice[y])
        y, e = divmod(c, size)
        entries.append(e)
    entries.reverse()
    return cost, entries


def completion_costs(tables: list[np.ndarray], truth: np.ndarray, inf: float) -> np.ndarray:
    """``R[e]``: the least total of ``tables`` (one entry each) that makes the task true together with entry e.

    >>> t = [np.array([0.0, 3.0, np.inf, 5.0])]
    >>> completion_costs(t, np.array([False, False, False, True]), np.inf).tolist()
    [5.0, 5.0, 3.0, 0.0]
    """
    size = len(truth)
    D = np.full(size, np.inf)
    D[0] = 0.0
    for T in tables:
        T = np.where(np.asarray(T) < inf, T, np.inf)
        reach = np.flatnonzero(np.isfinite(D))
        best = np.full(size, np.inf)
        for e in np.flatnonzero(np.isfinite(T)):
            np.minimum.at(best, reach | e, D[reach] + T[e])
        D = best
    y = np.arange(size)
    return np.array([D[truth[y | e]].min(initial=np.inf) for e in range(size)])
