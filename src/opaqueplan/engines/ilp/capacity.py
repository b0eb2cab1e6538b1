"""Builder: capacity rows that keep the real robots from colliding (``collisions``).

Over the arcs of every real flow (the merged flow of the non-secret
robots, each secret or named robot's pair or real flow; twins take no part):

* vertex: the occupancy of each cell at each marking is at most 1, the sum
  of the arcs into (cell, marking) (waits included).

A swap on edge {a, b} in sub-step s needs a move a -> b and a move b -> a;
a follow at cell c, a move into c and a move out of c (one robot makes one
move per sub-step, so these are two robots). Each is a pair of arc sets
that must not both carry flow:

* with vertex rows, no cell holds two robots, so each side carries 0 or 1:
  the two sides sum to at most 1;
* without them, several robots may share a cell and move together, so one
  binary switch ``y`` per edge (or cell) and sub-step decides which side
  may be used: per flow, its arcs on the first side sum to at most
  ``cap * y`` and those on the second to at most ``cap * (1 - y)``, with
  ``cap`` the flow's units (1, or the number of merged robots). This is the
  flow's own capacity, not a big-M: for a one-unit flow the rows are as
  tight as per-arc bounds.

Follow rows make swap rows redundant (a swap is a follow), so they replace
them. A pair of sides that only one single-robot flow can use gets no row
(its conservation rows already keep it to one move), so rows exist only
where two robots could meet. The merged flow's decomposition into paths
does not change how many robots use each arc, so a solution meeting these
rows decodes into conflict-free paths.

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> from opaqueplan.engines.ilp.formulate import formulate
>>> from opaqueplan.problem import AVOID
>>> p = paper_problem(secret=())
>>> formulate(p.replace(collisions=AVOID)).milp.n_rows > formulate(p.replace(collisions=frozenset())).milp.n_rows
True
>>> alone = formulate(p.replace(collisions=frozenset({"swap"})))  # swaps only: switches, no vertex rows
>>> len(alone.switch_cols) > 0
True
"""

from __future__ import annotations

from functools import partial

import numpy as np
import scipy.sparse as sp

from ...milp import AUX, numbered
from .model import Assembly


def add_capacity_rows(asm: Assembly) -> None:
    """The rows of the scenario's ``collisions`` (none under ``ignore``)."""
    kinds = asm.problem.collisions
    if not kinds:
        return
    parts = [
        (fl.cat("cols"), fl.cat("substep"), fl.cat("src"), fl.cat("dst"), fi)
        for fi, fl in enumerate(asm.flows)
        if fl.real and fl.cols
    ]
    if not parts:
        return
    cols = np.concatenate([p[0] for p in parts])
    step = np.concatenate([p[1] for p in parts])
    src = np.concatenate([p[2] for p in parts])
    dst = np.concatenate([p[3] for p in parts])
    owner = np.concatenate([np.full(len(p[0]), p[4]) for p in parts])
    merged = [fl.key == ("merged",) for fl in asm.flows]
    cap = np.array([float(len(asm.merged)) if m else 1.0 for m in merged])
    many = cap > 1
    n = np.int64(asm.n)
    if "vertex" in kinds:
        _rows(asm, step * n + dst, cols, owner, many, "vertex")
    moving = src != dst
    s, a, c, o, k = step[moving], src[moving], dst[moving], owner[moving], cols[moving]
    if "follow" in kinds:  # a move enters the cell c and leaves the cell a: never both at one cell
        into, out_of = s * n + c, s * n + a
        if "vertex" in kinds:
            _rows(asm, np.concatenate([into, out_of]), np.concatenate([k, k]), np.concatenate([o, o]), many, "follow")
        else:
            _switched(asm, (into, k, o), (out_of, k, o), cap, "follow")
    elif "swap" in kinds:
        edge = (s * n + np.minimum(a, c)) * n + np.maximum(a, c)
        if "vertex" in kinds:
            _rows(asm, edge, k, o, many, "swap")
        else:
            up = a < c
            _switched(asm, (edge[up], k[up], o[up]), (edge[~up], k[~up], o[~up]), cap, "swap")


def _rows(asm: Assembly, keys: np.ndarray, cols: np.ndarray, owner: np.ndarray, many: np.ndarray, kind: str) -> None:
    """One row ``sum <= 1`` per key shared by two flows, or by the merged flow of several robots."""
    if not len(keys):
        return
    order = np.argsort(keys, kind="stable")
    keys, cols, owner = keys[order], cols[order], owner[order]
    first = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    group = np.cumsum(np.r_[True, keys[1:] != keys[:-1]]) - 1
    lo = np.minimum.reduceat(owner, first)
    hi = np.maximum.reduceat(owner, first)
    need = (lo != hi) | many[lo]
    sel = need[group]
    if not sel.any():
        return
    rows = np.cumsum(need) - 1
    mat = sp.csr_matrix(
        (np.ones(int(sel.sum())), (rows[group[sel]], np.arange(int(sel.sum())))),
        shape=(int(need.sum()), int(sel.sum())),
    )
    asm.b.add_block([(cols[sel], mat)], upper=1.0, names=partial(numbered, f"{kind}_", 0, int(need.sum())))


def _switched(asm: Assembly, first: tuple, second: tuple, cap: np.ndarray, kind: str) -> None:
    """Two arc sets per key (``(keys, cols, owner)`` each) that never both carry flow, with one switch per key.

    A key needs a switch when its two sides have arcs of two different
    flows, or both have arcs of the merged flow of several robots.
    """
    k1, c1, o1 = first
    k2, c2, o2 = second
    if not len(k1) or not len(k2):
        return
    n_flows = np.int64(len(cap))
    # the (key, flow) groups of each side, and the keys whose two sides may hold two robots
    g1, inv1 = np.unique(k1 * n_flows + o1, return_inverse=True)
    g2, inv2 = np.unique(k2 * n_flows + o2, return_inverse=True)
    key1, fl1 = g1 // n_flows, g1 % n_flows
    key2, fl2 = g2 // n_flows, g2 % n_flows
    both = np.intersect1d(key1, key2)
    if not len(both):
        return
    only1 = _single_flow(key1, fl1, both)
    only2 = _single_flow(key2, fl2, both)
    alone = (only1 >= 0) & (only1 == only2) & (cap[np.maximum(only1, 0)] <= 1)
    keys = both[~alone]
    if not len(keys):
        return
    y = asm.b.add_cols(len(keys), upper=1, integer=True, kind=AUX,
                       names=partial(numbered, f"{kind}_switch_", 0, len(keys)))
    for side, (g_key, g_fl, inv, cols) in enumerate(((key1, fl1, inv1, c1), (key2, fl2, inv2, c2))):
        use = np.isin(g_key, keys)
        row_of = np.cumsum(use) - 1  # group -> row of this side
        arc = use[inv]
        n_rows = int(use.sum())
        sw = np.searchsorted(keys, g_key[use])
        caps = cap[g_fl[use]]
        mat = sp.csr_matrix(
            (np.ones(int(arc.sum())), (row_of[inv[arc]], np.arange(int(arc.sum())))), shape=(n_rows, int(arc.sum()))
        )
        ymat = sp.csr_matrix((caps if side else -caps, (np.arange(n_rows), sw)), shape=(n_rows, len(keys)))
        # side 0: sum - cap * y <= 0; side 1: sum + cap * y <= cap
        asm.b.add_block([(cols[arc], mat), (y, ymat)], upper=caps if side else 0.0,
                        names=partial(numbered, f"{kind}_{'ab'[side]}_", 0, n_rows))
        if side == 0:  # the switch is on exactly when the first side carries flow (for warm starts)
            asm.switches.append((y, cols[arc], np.searchsorted(keys, g_key[inv[arc]])))


def _single_flow(keys: np.ndarray, flows: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Per wanted key, the one flow with arcs there, or -1 when several are."""
    pos = np.searchsorted(keys, wanted)  # keys sorted (from np.unique over key * n + flow)
    end = np.searchsorted(keys, wanted, side="right")
    return np.where(end - pos == 1, flows[np.minimum(pos, len(flows) - 1)], -1)


def switch_map(switches: list[tuple[np.ndarray, np.ndarray, np.ndarray]], n_cols: int):
    """The switch columns and a (switch x column) matrix of the arcs that turn each on (see :class:`ILPModel`)."""
    if not switches:
        return np.zeros(0, dtype=np.int64), None
    ys = [y for y, _, _ in switches]
    offsets = np.cumsum([0] + [len(y) for y in ys])
    rows = np.concatenate([off + sw for off, (_, _, sw) in zip(offsets, switches)])
    arcs = np.concatenate([a for _, a, _ in switches])
    on = sp.csr_matrix((np.ones(len(arcs)), (rows, arcs)), shape=(int(offsets[-1]), n_cols))
    return np.concatenate(ys), on
