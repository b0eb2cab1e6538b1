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

from .model import Model


def cost_to_go(model: Model, completion: np.ndarray) -> np.ndarray:
    """``H[cell * M + mask]``: the least further cost of a robot in (cell, mask) plus the completion of its end.

    ``completion[e]`` is what the other robots must still pay when the robot ends
    with entry ``e = vmask | fmask << a``; moves avoid forbidden cells, waiting is free.
    """
    # imported here: scipy's graph module pulls in its linear algebra (0.3 s), needed only under stronger secrecy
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
    rows = (d[:, None] * M + (masks[None, :] | model.vbits[d][:, None])).ravel()
    cols = (s[:, None] * M + masks[None, :]).ravel()
    vals = np.repeat(wt, M)
    # the source (node n * M) joins every end (cell, mask) at the cost of completing its entry
    cells = np.repeat(np.arange(n), M)
    ends = np.tile(masks, n)
    entry = ends | (model.fbits[cells] << a)
    tail = completion[entry]
    ok = np.isfinite(tail)
    rows = np.concatenate([rows, np.full(int(ok.sum()), n * M)])
    cols = np.concatenate([cols, (cells * M + ends)[ok]])
    vals = np.concatenate([vals, tail[ok]])
    # one edge per (row, col), the cheapest (a sparse matrix would add duplicates up)
    order = np.lexsort((vals, cols, rows))
    rows, cols, vals = rows[order], cols[order], vals[order]
    first = np.ones(len(rows), dtype=bool)
    first[1:] = (rows[1:] != rows[:-1]) | (cols[1:] != cols[:-1])
    graph = csr_matrix((vals[first], (rows[first], cols[first])), shape=(n * M + 1, n * M + 1))
    return dijkstra(graph, directed=True, indices=n * M)[: n * M]


def state_caps(to_go: np.ndarray, bound: float) -> np.ndarray:
    """The most each (cell, mask) state may cost under the guess ``bound`` (with a rounding margin)."""
    return bound - to_go + 1e-9 * max(1.0, abs(bound))
