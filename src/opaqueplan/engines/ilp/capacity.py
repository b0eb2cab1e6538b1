"""Builder: capacity rows that keep the real robots from colliding (``collisions``).

Over the arcs of every real flow (the merged flow of the non-secret
robots, each secret robot's pair or real flow; twins take no part):

* vertex: the occupancy of each cell at each marking is at most 1, the sum
  of the arcs into (cell, marking) (waits included);
* swap: for each edge and sub-step, the moves along it in both directions sum to at most 1;
* follow: for each cell and sub-step, the moves into it and the moves out of it sum to at most 1.

A group of arcs that only one single-robot flow can use needs no row (its
conservation rows already keep it to one unit), so rows exist only where
two robots could meet. The merged flow's decomposition into paths does not
change which arcs carry a robot, so a solution meeting these rows decodes
into conflict-free paths.

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> from opaqueplan.engines.ilp.formulate import formulate
>>> from opaqueplan.problem import AVOID
>>> p = paper_problem(secret=())
>>> formulate(p.replace(collisions=AVOID)).milp.n_rows > formulate(p.replace(collisions=frozenset())).milp.n_rows
True
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...errors import EngineError
from .model import Assembly


def add_capacity_rows(asm: Assembly) -> None:
    """The rows of the scenario's ``collisions`` (none under ``ignore``)."""
    kinds = asm.problem.collisions
    if not kinds:
        return
    if "vertex" not in kinds:
        # the rows below count a robot once per arc: exact only while no two robots share a cell
        raise EngineError("engine ilp: swap or follow conflicts without vertex conflicts need engine search")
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
    many = np.array([fl.key == ("merged",) and len(asm.merged) > 1 for fl in asm.flows])
    n = np.int64(asm.n)
    if "vertex" in kinds:
        _rows(asm, step * n + dst, cols, owner, many, "vertex")
    moving = src != dst
    s, a, c, o, k = step[moving], src[moving], dst[moving], owner[moving], cols[moving]
    if "swap" in kinds:
        edge = (s * n + np.minimum(a, c)) * n + np.maximum(a, c)
        _rows(asm, edge, k, o, many, "swap")
    if "follow" in kinds:  # each move counts at the cell it enters and at the cell it leaves
        _rows(
            asm, np.concatenate([s * n + c, s * n + a]), np.concatenate([k, k]), np.concatenate([o, o]), many, "follow"
        )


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
    asm.b.add_block([(cols[sel], mat)], upper=1.0, names=[f"{kind}_{i}" for i in range(int(need.sum()))])
