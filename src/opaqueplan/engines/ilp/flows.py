"""Builder: single flows (the merged non-secret robots, a split robot and its twin) and their conservation rows.

Every trajectory is a unit of flow on the time-expanded network
(:mod:`.network`), one column per arc. The non-secret robots are identical
and interact only through the task, so they share one integer flow with
supply at their starts. A real flow runs on (cell, covering groups visited
so far) nodes when the task has tracked groups (:func:`add_state_flow`), so
that a covering row counts each unit of flow once.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import scipy.sparse as sp

from ... import limits
from ...milp import FIRE, WAIT, MILPBuilder, numbered
from ...problem import Problem
from .caps import capped_layers, own_final_cells
from .model import MERGED, Assembly, Flow
from .network import Moves, layer_arcs, pad, sweep


def add_merged_flow(asm: Assembly) -> None:
    """The non-secret robots: one integer flow with supply at their starts."""
    if not asm.merged:
        return
    problem, n = asm.problem, asm.n
    start = np.zeros(n)
    for j in asm.merged:
        start[problem.starts[j]] += 1
    layers = flow_layers(asm, start > 0, asm.final_ok, asm.merged)
    if not layers[0][start > 0].all():
        asm.fail("a non-secret robot cannot reach an admissible final cell within the horizon")
    add_flow(asm, Flow(("merged",), MERGED, False, True), layers, start, float(len(asm.merged)), "x")


def flow_layers(asm: Assembly, start: np.ndarray, final_ok: np.ndarray, robots: tuple[int, ...]) -> list[np.ndarray]:
    """The node masks of a flow of ``robots`` from ``start``: reachable, able to end in ``final_ok``, and,
    under a cost cap (``asm.cost_cap``, the cost of a known plan), on a trajectory cheap enough
    (:func:`~.caps.capped_layers`, from each robot's own start: every plan of cost <= U keeps its
    nodes, so the optimum stays).
    """
    if asm.cost_cap is None:
        return sweep(asm.moves, start, asm.allowed, final_ok, asm.h2)
    return capped_layers(asm, robots, final_ok)


def add_named_flows(asm: Assembly) -> None:
    """A binary flow for each non-secret robot that a robot-specific atom names (``final(R, r1)``)."""
    problem, n = asm.problem, asm.n
    for j in asm.named:
        start = np.zeros(n)
        start[problem.starts[j]] = 1
        layers = flow_layers(asm, start > 0, own_final_cells(asm, j), (j,))
        if not layers[0][problem.starts[j]]:
            from ..search.explain import stuck_robot

            asm.fail(stuck_robot(problem, j, problem.horizon, own_final_cells(asm, j)))
        add_flow(asm, Flow(("own", j), j, False, True), layers, start, 1.0, f"x_{problem.robots[j]}")


def add_flow(
    asm: Assembly, fl: Flow, layers: list[np.ndarray], supply: np.ndarray | None, upper: float, integer_name: str
) -> None:
    """Columns and conservation rows of a single (non-pair) flow over the layer masks."""
    b, problem, moves, net = asm.b, asm.problem, asm.moves, asm.problem.net
    if fl.real and asm.tracked:
        add_state_flow(b, fl, moves, layers, problem, asm.bits, len(asm.tracked), upper, integer_name)
    else:
        for s in range(1, asm.h2 + 1):
            limits.check()
            a, c, t = layer_arcs(moves, s, layers[s - 1], layers[s])
            cost = pad(problem.weights, 0.0)[t] if fl.real else 0.0
            cols = b.add_cols(
                len(a), cost=cost, upper=upper, integer=True, kind=np.where(t >= 0, FIRE, WAIT), robot=fl.robot,
                twin=fl.twin, substep=s, transition=t, cell=c,
                names=partial(arc_names, f"{integer_name}_{s}", net.places, a, c),
            )
            fl.add_layer(cols, s, a, c, t)
    asm.flows.append(fl)
    conservation(b, fl, supply, asm.h2, asm.n)


def add_state_flow(
    b: MILPBuilder, fl: Flow, moves: Moves, layers: list[np.ndarray], problem: Problem, bits: np.ndarray,
    n_tracked: int, upper: float, name: str,
) -> None:
    """Columns of a flow on (cell, visited groups) nodes: an arc into cell c sets the groups of c.

    Only the states reachable from the start (nothing visited at layer 0) are
    kept; every state can finish, since the layer masks already can.
    """
    n = moves.n
    k = 1 << n_tracked
    net = problem.net
    fl.n_masks = k
    reach = np.zeros((n, k), dtype=bool)
    reach[layers[0], 0] = True
    weights = pad(problem.weights, 0.0)
    for s in range(1, len(layers)):
        a, c, t = layer_arcs(moves, s, layers[s - 1], layers[s])
        arc_i, m = np.nonzero(reach[a])  # every reachable state at each arc's source
        a, c, t = a[arc_i], c[arc_i], t[arc_i]
        md = m | bits[c]
        cols = b.add_cols(
            len(a), cost=weights[t], upper=upper, integer=True, kind=np.where(t >= 0, FIRE, WAIT), robot=fl.robot,
            twin=fl.twin, substep=s, transition=t, cell=c,
            names=partial(arc_names, f"{name}_{s}", net.places, a, c, m),
        )
        fl.add_layer(cols, s, a, c, t, msrc=m, mdst=md)
        reach = np.zeros((n, k), dtype=bool)
        reach[c, md] = True


def arc_names(prefix: str, places, a: np.ndarray, c: np.ndarray, states: np.ndarray | None = None) -> list[str]:
    """``prefix_source_destination[_vSTATE]`` per arc (made only when the model is exported)."""
    if states is None:
        return [f"{prefix}_{places[x]}_{places[y]}" for x, y in zip(a, c)]
    return [f"{prefix}_{places[x]}_{places[y]}_v{v}" for x, y, v in zip(a, c, states)]


def pair_names(prefix: str, places, pa: np.ndarray, na: np.ndarray, pb: np.ndarray, nb: np.ndarray,
               states: np.ndarray | None = None) -> list[str]:
    """``prefix_robotsource_robotdestination_twinsource_twindestination[_vSTATE]`` per pair arc (on export)."""
    out = [f"{prefix}_{places[x]}_{places[y]}_{places[u]}_{places[v]}" for x, y, u, v in zip(pa, na, pb, nb)]
    return out if states is None else [f"{o}_v{m}" for o, m in zip(out, states)]


def conservation(b: MILPBuilder, fl: Flow, supply: np.ndarray | None, h2: int, n: int) -> None:
    """Flow conservation at every node; supply at layer 0 (or one unit anywhere if None)."""
    cols, st, src, dst = fl.cat("cols"), fl.cat("substep"), fl.cat("src"), fl.cat("dst")
    # node id = (layer * n + cell) * masks + visit state; outflow of layer s-1 nodes, inflow of layer s nodes
    k = fl.n_masks
    msrc = fl.cat("msrc") if fl.msrc else np.zeros_like(src)
    mdst = fl.cat("mdst") if fl.mdst else np.zeros_like(dst)
    out_node = ((st - 1) * n + src) * k + msrc
    in_node = (st * n + dst) * k + mdst
    if supply is None:  # hide: initial, the twin starts at any admissible cell: one unit leaves layer 0
        first = st == 1
        b.add_row((cols[first], np.ones(int(first.sum()))), lower=1, upper=1, name=f"start_{fl.key}")
    else:
        for c in np.flatnonzero(supply):
            sel = out_node == c * k  # layer 0, nothing visited yet
            b.add_row((cols[sel], np.ones(int(sel.sum()))), lower=supply[c], upper=supply[c],
                      name=f"start_{fl.key}_{c}")
    add_conservation(b, cols, st, in_node, out_node, h2, f"flow_{'_'.join(map(str, fl.key))}")


def add_conservation(b, cols: np.ndarray, st: np.ndarray, in_node: np.ndarray, out_node: np.ndarray,
                      h2: int, prefix: str) -> None:
    """One row per inner node (layers 1..2h-1): inflow - outflow = 0, as one sparse block.

    Arc ``i`` (column ``cols[i]``, ending at sub-step ``st[i]``) enters node ``in_node[i]``
    and leaves node ``out_node[i]``.
    """
    nodes = np.unique(in_node[st < h2])
    if len(nodes) == 0:
        return
    rows_in = np.searchsorted(nodes, in_node)
    ok_in = (st < h2) & (rows_in < len(nodes))
    ok_in[ok_in] = nodes[rows_in[ok_in]] == in_node[ok_in]
    rows_out = np.searchsorted(nodes, out_node)
    ok_out = (st > 1) & (rows_out < len(nodes))
    ok_out[ok_out] = nodes[rows_out[ok_out]] == out_node[ok_out]
    mat = sp.csr_matrix(
        (np.concatenate([np.ones(int(ok_in.sum())), -np.ones(int(ok_out.sum()))]),
         (np.concatenate([rows_in[ok_in], rows_out[ok_out]]),
          np.concatenate([np.flatnonzero(ok_in), np.flatnonzero(ok_out)]))),
        shape=(len(nodes), len(cols)),
    )
    b.add_block([(cols, mat)], 0, 0, names=partial(numbered, f"{prefix}_", nodes))


def synchronise(b: MILPBuilder, real: Flow, twin: Flow, moves: Moves, h2: int, name: str) -> None:
    """At every even sub-step, the robot and its twin fire the same label (waits follow: one unit each)."""
    rc, rs, rt = real.cat("cols"), real.cat("substep"), real.cat("trans")
    tc, ts_, tt = twin.cat("cols"), twin.cat("substep"), twin.cat("trans")
    rl = pad(moves.label, -1)[rt]
    tl = pad(moves.label, -1)[tt]
    for s in range(2, h2 + 1, 2):
        for e in np.union1d(rl[(rs == s) & (rl >= 0)], tl[(ts_ == s) & (tl >= 0)]):
            r_sel = (rs == s) & (rl == e)
            t_sel = (ts_ == s) & (tl == e)
            b.add_row((np.concatenate([rc[r_sel], tc[t_sel]]),
                       np.concatenate([np.ones(int(r_sel.sum())), -np.ones(int(t_sel.sum()))])),
                      lower=0, upper=0, name=f"sync_{name}_{s}_e{e}")
