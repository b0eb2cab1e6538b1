"""Cost bounds that keep every optimal plan: how much a robot's state may cost, for a guess of the optimum.

For a guess B of the optimal total cost, a state (cell r, visit atoms m) of
robot j at cost c can lie on the path of a plan of cost at most B only if
``c + H_j(r, m) <= B``, where ``H_j(r, m)`` is a lower bound of what the plan
still has to pay: the robot's least further cost to some end (final cell,
visit atoms) e, without secrecy and without the horizon, plus the least cost
at which the other robots complete the task together with e (from lower
bounds of their tables). ``H_j`` is one shortest-path computation backwards
over (cell, visit mask) from a source joined to every end with that
completion cost.

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> from opaqueplan.engines.search.model import compile_problem
>>> m = compile_problem(paper_problem(secret=()))
>>> e = np.arange(1 << (m.a + m.b))
>>> H = cost_to_go(m, np.where(e % m.M == m.M - 1, 0.0, np.inf))  # the others finish once all visits are met
>>> s = m.problem.starts[0]
>>> float(H[s * m.M]), float(H[s * m.M + m.M - 1])  # from r1's start: visit all three regions first, or stop
(5.0, 0.0)
"""

from __future__ import annotations

import numpy as np

from ... import limits
from .combine import completion, join
from .model import Model

#: Cost bounds are made for tasks with up to this many table entries (2**atoms): each robot's completion
#: folds the other robots' tables, at up to this many numpy calls a table.
MAX_ENTRIES = 1 << 10


def completions(tables: list[np.ndarray], truth: np.ndarray, inf: float, robots: list[int]) -> dict[int, np.ndarray]:
    """Per robot j of ``robots``: what the *other* robots (one entry of each table) must pay to make the task
    true together with j's entry e (``completion[e]``; inf where they cannot).

    The others of j are the robots before it and after it: their unions are kept
    as prefixes and suffixes, so all robots together cost about 3 x len(tables) folds.

    >>> t = [np.array([0.0, 3.0, np.inf, 5.0]), np.array([0.0, np.inf, 1.0, np.inf])]
    >>> {j: c.tolist() for j, c in completions(t, np.array([False, False, False, True]), np.inf, [0, 1]).items()}
    {0: [inf, 1.0, inf, 0.0], 1: [5.0, 5.0, 3.0, 0.0]}
    """
    unit = np.full(len(truth), np.inf)  # no robot: only the empty atom set, at no cost
    unit[0] = 0.0
    before = [unit]
    for t in tables[:-1]:
        limits.check()
        before.append(join(before[-1], t, inf))
    after = [unit]
    for t in tables[:0:-1]:
        limits.check()
        after.append(join(after[-1], t, inf))
    after.reverse()
    return {j: completion(join(before[j], after[j], inf), truth) for j in robots}


def cost_to_go(model: Model, completion: np.ndarray) -> np.ndarray:
    """``H[cell * M + mask]``: the least further cost of a robot in (cell, mask) plus the completion of its end.

    ``completion[e]`` is what the other robots must still pay when the robot ends
    with entry ``e = vmask | fmask << a``; moves avoid forbidden cells, waiting is free.
    """
    return costs_to_go(model, [completion])[0]


def costs_to_go(model: Model, completions: list[np.ndarray]) -> np.ndarray:
    """:func:`cost_to_go` for several completions at once: one row each, over one graph and one Dijkstra run."""
    # imported here: scipy's graph module pulls in its linear algebra (0.3 s), needed only under cost bounds
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    n, M, a = model.n, model.M, model.a
    src, dst, w = [], [], []
    for kind in ("u", "o"):
        ptr, mdst, mw = model.real_moves[kind][:3]
        s = np.repeat(np.arange(n), np.diff(ptr))
        src.append(s)
        dst.append(mdst)
        w.append(mw.astype(float))
    s, d, wt = np.concatenate(src), np.concatenate(dst), np.concatenate(w)
    masks = np.arange(M)
    # backwards: (d, m | vbits[d]) -> (s, m), for every mask m
    rows = [(d[:, None] * M + (masks[None, :] | model.vbits[d][:, None])).ravel()]
    cols = [(s[:, None] * M + masks[None, :]).ravel()]
    vals = [np.repeat(wt, M)]
    # source i (node n * M + i) joins every end (cell, mask) at the cost of completing its entry
    cells = np.repeat(np.arange(n), M)
    ends = np.tile(masks, n)
    entry = ends | (model.fbits[cells] << a)
    for i, comp in enumerate(completions):
        tail = comp[entry]
        ok = np.isfinite(tail)
        rows.append(np.full(int(ok.sum()), n * M + i))
        cols.append((cells * M + ends)[ok])
        vals.append(tail[ok])
    r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    # one edge per (row, col), the cheapest (a sparse matrix would add duplicates up)
    order = np.lexsort((v, c, r))
    r, c, v = r[order], c[order], v[order]
    first = np.ones(len(r), dtype=bool)
    first[1:] = (r[1:] != r[:-1]) | (c[1:] != c[:-1])
    size = n * M + len(completions)
    graph = csr_matrix((v[first], (r[first], c[first])), shape=(size, size))
    out = np.empty((len(completions), n * M))
    for i in range(0, len(completions), 4):  # a few sources a run: the clock is looked at in between
        limits.check()
        rows_i = np.arange(n * M + i, min(n * M + i + 4, size))
        out[i : i + len(rows_i)] = np.atleast_2d(dijkstra(graph, directed=True, indices=rows_i))[:, : n * M]
    return out


def state_caps(model: Model, completion: dict[int, np.ndarray], bound: float) -> dict[int, np.ndarray]:
    """Per robot j, the most each of its (cell, mask) states may cost under the guess ``bound``, from its
    ``completion[j]`` (with a rounding margin); one shortest-path run for all of them."""
    robots = list(completion)
    H = costs_to_go(model, [completion[j] for j in robots])
    margin = 1e-9 * max(1.0, abs(bound))
    return {j: bound - H[i] + margin for i, j in enumerate(robots)}
