"""The time-expanded network: per-parity moves, and the nodes and pairs a trajectory can use.

Layer ``s = 0..2h`` holds the cells a trajectory can be in at sub-step s;
an arc ``(s-1, a) -> (s, b)`` is a wait (``a == b``) or a move of the right
parity (unobservable on odd sub-steps, observable on even ones). The sweeps
keep the nodes (and, for a secret robot and its twin, the cell pairs)
reachable from the start and able to reach an admissible final cell.

Examples
--------
>>> import numpy as np
>>> from opaqueplan.examples import paper_problem
>>> p = paper_problem()
>>> moves = Moves.of(p)
>>> start = np.zeros(moves.n, dtype=bool)
>>> start[p.starts[0]] = True
>>> ok = np.ones(moves.n, dtype=bool)
>>> [int(layer.sum()) for layer in sweep(moves, start, ok, ok, 4)]
[1, 1, 3, 3, 6]
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ... import limits
from ...problem import Problem


@dataclass(frozen=True, eq=False)
class Moves:
    """Per-parity move tables of the net (plus waits), as arrays and sparse matrices."""

    n: int
    src: np.ndarray
    dst: np.ndarray
    label: np.ndarray
    unobs: sp.csr_matrix  # n x n, 1 where an unobservable move a -> b exists
    by_label: list[sp.csr_matrix]  # per label e, n x n adjacency of the moves labelled e
    odd: sp.csr_matrix  # I + unobs
    even: sp.csr_matrix  # I + every observable move

    @classmethod
    def of(cls, problem: Problem) -> Moves:
        net = problem.net
        n = net.n_places

        def adj(mask: np.ndarray) -> sp.csr_matrix:
            return sp.csr_matrix((np.ones(int(mask.sum())), (net.src[mask], net.dst[mask])), shape=(n, n))

        eye = sp.identity(n, format="csr")
        unobs = adj(net.label_id < 0)
        return cls(
            n=n,
            src=net.src,
            dst=net.dst,
            label=net.label_id,
            unobs=unobs,
            by_label=[adj(net.label_id == e) for e in range(len(net.alphabet))],
            odd=(eye + unobs).tocsr(),
            even=(eye + adj(net.label_id >= 0)).tocsr(),
        )

    def parity(self, s: int) -> np.ndarray:
        """Transitions allowed at sub-step s: unobservable if odd, observable if even."""
        return np.flatnonzero((self.label < 0) if s % 2 == 1 else (self.label >= 0))

    def step_matrix(self, s: int) -> sp.csr_matrix:
        """``I + A_s``: where a single trajectory can go in sub-step s, waits included."""
        return self.odd if s % 2 == 1 else self.even


def sweep(moves: Moves, start: np.ndarray, allowed: np.ndarray, final_ok: np.ndarray, h2: int) -> list[np.ndarray]:
    """Boolean node masks per layer: forward-reachable and able to reach an admissible final cell."""
    fwd = [start.astype(bool)]
    for s in range(1, h2 + 1):
        limits.check()
        nxt = (moves.step_matrix(s).T @ fwd[-1].astype(float)) > 0
        fwd.append(nxt & allowed)
    keep = [None] * (h2 + 1)
    keep[h2] = fwd[h2] & final_ok
    for s in range(h2, 0, -1):
        limits.check()
        keep[s - 1] = fwd[s - 1] & ((moves.step_matrix(s) @ keep[s].astype(float)) > 0)
    return keep  # type: ignore[return-value]


def cost_sweep(
    moves: Moves, weights: np.ndarray, start_cost: np.ndarray, allowed: np.ndarray, final_ok: np.ndarray, h2: int,
    backward: bool = True,
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Least costs per layer: from the starts to each node (``start_cost``: inf where no start), and from
    each node to an admissible final cell (empty lists with ``backward=False``).

    ``fwd[s] + bwd[s]`` is the cheapest trajectory through (s, cell); both are
    inf where :func:`sweep` drops the node. Waits cost nothing.
    """
    fwd = [np.asarray(start_cost, dtype=float)]
    for s in range(1, h2 + 1):
        limits.check()
        ts = moves.parity(s)
        nxt = fwd[-1].copy()
        np.minimum.at(nxt, moves.dst[ts], fwd[-1][moves.src[ts]] + weights[ts])
        nxt[~allowed] = np.inf
        fwd.append(nxt)
    if not backward:
        return fwd, []
    bwd = [np.where(final_ok & allowed, 0.0, np.inf)]
    for s in range(h2, 0, -1):
        limits.check()
        ts = moves.parity(s)
        prev = bwd[0].copy()
        np.minimum.at(prev, moves.src[ts], bwd[0][moves.dst[ts]] + weights[ts])
        if s > 1:
            prev[~allowed] = np.inf
        bwd.insert(0, prev)
    return fwd, bwd


def pad(values: np.ndarray, fill: float) -> np.ndarray:
    """``values`` with ``fill`` appended, so that index -1 ("no transition") reads ``fill``."""
    return np.append(values, fill)


def as_bool(m: sp.spmatrix) -> sp.csr_matrix:
    m = sp.csr_matrix(m)
    m.data = np.ones_like(m.data)
    m.eliminate_zeros()
    return m


def _pair_image(P: sp.csr_matrix, mats: list[sp.csr_matrix]) -> sp.csr_matrix:
    """``sum_e M_e^T P M_e``: pairs reached when both members move with the same label e."""
    out = sp.csr_matrix(P.shape)
    for M in mats:
        out = out + M.T @ P @ M
    return out.tocsr()


def pair_sweep(
    moves: Moves, P0: sp.csr_matrix, allowed: np.ndarray, final_ok: np.ndarray, same_final: bool, h2: int,
    twin_ok: np.ndarray | None = None, final_pairs: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    robot_layers: list[np.ndarray] | None = None,
) -> tuple[list[sp.csr_matrix], list[float]]:
    """Useful (robot cell, twin cell) pairs per layer, and the number of pair arcs per layer.

    Odd sub-steps move robot and twin independently (nothing is observed);
    even ones move both with the same label, or neither. ``twin_ok`` keeps
    the twin in those cells from layer 1 on (an alternative's restricted
    net); ``final_pairs(robot cells, twin cells)`` keeps some final pairs only;
    ``robot_layers`` (a mask per layer, from a cost cap) keeps the robot in those cells.
    """
    row_ok = sp.diags(allowed.astype(float))
    col_ok = None if twin_ok is None else sp.diags(twin_ok.astype(float))
    fwd = [as_bool(P0)]
    for s in range(1, h2 + 1):
        limits.check()
        P = fwd[-1]
        if s % 2 == 1:
            U = moves.step_matrix(s)
            nxt = U.T @ P @ U
        else:
            nxt = P + _pair_image(P, moves.by_label)
        rows = row_ok if robot_layers is None else sp.diags((allowed & robot_layers[s]).astype(float))
        nxt = rows @ nxt
        fwd.append(as_bool(nxt if col_ok is None else nxt @ col_ok))
    keep: list[sp.csr_matrix] = [sp.csr_matrix((moves.n, moves.n))] * (h2 + 1)
    last = as_bool(sp.diags(final_ok.astype(float)) @ fwd[h2])
    diagonal = last.multiply(sp.identity(moves.n, format="csr"))
    last = as_bool(diagonal if same_final else last - diagonal).tocoo()
    if final_pairs is not None:
        sel = final_pairs(last.row.astype(np.int64), last.col.astype(np.int64))
        last = sp.coo_matrix((last.data[sel], (last.row[sel], last.col[sel])), shape=last.shape)
    keep[h2] = last.tocsr()
    arcs = [0.0] * (h2 + 1)
    for s in range(h2, 0, -1):
        limits.check()
        Q = keep[s]
        if s % 2 == 1:
            U = moves.step_matrix(s)
            back = U @ Q @ U.T
        else:
            back = Q + _pair_image(Q, [M.T.tocsr() for M in moves.by_label])
        counted = fwd[s - 1].multiply(back)  # entries count the successor pairs
        arcs[s] = float(counted.sum())
        keep[s - 1] = as_bool(counted)
    return keep, arcs


def layer_arcs(moves: Moves, s: int, before: np.ndarray, after: np.ndarray) -> tuple[np.ndarray, ...]:
    """Arcs of one flow into layer s: (source cell, destination cell, transition or -1)."""
    ts = moves.parity(s)
    ts = ts[before[moves.src[ts]] & after[moves.dst[ts]]]
    waits = np.flatnonzero(before & after)
    return (
        np.concatenate([waits, moves.src[ts]]),
        np.concatenate([waits, moves.dst[ts]]),
        np.concatenate([np.full(len(waits), -1), ts]),
    )


def pair_layer_arcs(moves: Moves, before: sp.csr_matrix, after: sp.csr_matrix, s: int) -> tuple[np.ndarray, ...]:
    """Pair arcs into layer s between useful pairs: (robot src, twin src, robot dst, twin dst, robot t, twin t).

    Each is a compatible (robot option, twin option) out of a pair of ``before``:
    any two options on odd sub-steps, the same label or two waits on even ones.
    The order is deterministic, so a boolean mask over it selects arcs.
    """
    n = moves.n
    before = before.tocoo()
    ts = moves.parity(s)
    # options out of each cell for this parity: (cell, destination, transition, label)
    opt_src = np.concatenate([np.arange(n), moves.src[ts]])
    opt_dst = np.concatenate([np.arange(n), moves.dst[ts]])
    opt_t = np.concatenate([np.full(n, -1), ts])
    opt_lab = np.concatenate([np.full(n, -1), moves.label[ts]])
    order = np.argsort(opt_src, kind="stable")
    opt_src, opt_dst, opt_t, opt_lab = opt_src[order], opt_dst[order], opt_t[order], opt_lab[order]
    ptr = np.searchsorted(opt_src, np.arange(n + 1))
    pa, pb = before.row.astype(np.int64), before.col.astype(np.int64)
    # robot options per pair
    deg_a = ptr[pa + 1] - ptr[pa]
    i1 = np.repeat(np.arange(len(pa)), deg_a)
    oa = ranges(ptr[pa], deg_a)
    # twin options per (pair, robot option)
    bb = pb[i1]
    deg_b = ptr[bb + 1] - ptr[bb]
    i2 = np.repeat(np.arange(len(i1)), deg_b)
    ob = ranges(ptr[bb], deg_b)
    oa = oa[i2]
    pair_i = i1[i2]
    ok = np.ones(len(oa), dtype=bool)
    if s % 2 == 0:  # the same label, or both stay
        ok &= opt_lab[oa] == opt_lab[ob]
    na, nb = opt_dst[oa], opt_dst[ob]
    after_coo = after.tocoo()
    ok &= np.isin(na * n + nb, after_coo.row.astype(np.int64) * n + after_coo.col)
    oa, ob, pair_i = oa[ok], ob[ok], pair_i[ok]
    return pa[pair_i], pb[pair_i], na[ok], nb[ok], opt_t[oa], opt_t[ob]


def ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Concatenation of ``range(starts[i], starts[i] + counts[i])``."""
    if len(counts) == 0:
        return np.zeros(0, dtype=np.int64)
    total = int(counts.sum())
    offs = np.repeat(starts - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    return np.arange(total) + offs
