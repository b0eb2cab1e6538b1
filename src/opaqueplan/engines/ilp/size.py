"""The compact ILP's size before it is built: its columns, counted on the reachability sweeps alone.

The merged and named flows are counted exactly (the arcs between the
nodes :func:`~.network.sweep` keeps, times the visit states reachable at
each arc's source, as :func:`~.flows.add_state_flow` builds them). A secret
robot is counted as its real flow plus one twin flow per twin, each swept
on its own (the pair sweep the model uses keeps fewer), or the pair model
(twin 1's pair flow and a shadow pair flow per further twin) where
``auto`` could take it. A twin is counted on the cells it can reach
showing only labels its robot can show in each sub-step (a superset of
the pairs' twin cells). Under a cost cap (a known plan's cost) every
robot is counted on its capped layers (:mod:`.caps`).

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> from opaqueplan.engines.ilp.formulate import formulate
>>> p = paper_problem(secret=())
>>> column_count(p) >= formulate(p).milp.n_cols
True
"""

from __future__ import annotations

import numpy as np

from ... import limits
from ...problem import Problem
from .caps import capped_layers, own_final_cells
from .flows import flow_layers
from .formulate import _assembly
from .model import Assembly
from .network import layer_arcs, sweep
from .task import MAX_TRACKED, split_clauses, visit_groups
from .twins import PAIR_FACTOR, PAIR_MAX_ARCS

PAIR_STATES = 2  # visit states multiply a pair flow's arcs by about this much (measured: 1.4-1.8)


def column_count(problem: Problem, cost_cap: float | None = None) -> int:
    """An upper estimate of the columns ``formulate(problem, cost_cap=cost_cap)`` builds (``problem.horizon``
    must be set)."""
    covers, no_final, _, _ = split_clauses(problem)
    asm = _assembly(problem, no_final, visit_groups(problem, covers, MAX_TRACKED))
    asm.cost_cap = cost_cap
    n = asm.n
    total = 0
    if asm.merged:
        start = np.zeros(n, dtype=bool)
        start[[problem.starts[j] for j in asm.merged]] = True
        total += _arcs(asm, flow_layers(asm, start, asm.final_ok, asm.merged), True)
    for j in asm.named:
        total += _arcs(asm, flow_layers(asm, _one(n, problem.starts[j]), own_final_cells(asm, j), (j,)), True)
    for j in problem.secret_index:
        robot = _robot_layers(asm, j)
        real = _arcs(asm, robot, True)
        if problem.hide == "initial":
            twin_start = np.ones(n, dtype=bool)
            twin_start[problem.starts[j]] = False
        else:
            twin_start = _one(n, problem.starts[j])
        twin = _arcs(asm, _twin_layers(asm, robot, twin_start), False)
        n_twins = max(1, problem.secrecy_of(problem.robots[j]).k - 1)
        split = real + n_twins * twin
        # the pair model: twin 1's pair flow, and a shadow pair flow for each further twin (twins.py)
        pair = min(int(PAIR_FACTOR * (real + twin)), PAIR_STATES * PAIR_MAX_ARCS)
        pair += (n_twins - 1) * min(int(PAIR_FACTOR * (real + twin)), PAIR_MAX_ARCS)
        total += max(split, pair)
    return total


def _one(n: int, cell: int) -> np.ndarray:
    out = np.zeros(n, dtype=bool)
    out[cell] = True
    return out


def _robot_layers(asm: Assembly, j: int) -> list[np.ndarray]:
    """A secret robot's nodes: reachable and able to end, and under a cost cap the capped ones (twins.py)."""
    if asm.cost_cap is not None:
        return capped_layers(asm, (j,), own_final_cells(asm, j))
    return sweep(asm.moves, _one(asm.n, asm.problem.starts[j]), asm.allowed, own_final_cells(asm, j), asm.h2)


def _twin_layers(asm: Assembly, robot: list[np.ndarray], start: np.ndarray) -> list[np.ndarray]:
    """Where a twin of a robot on ``robot``'s nodes can be: forward from ``start``, an observable move
    only with a label the robot can show in that sub-step (a superset of the pairs' twin cells)."""
    moves = asm.moves
    layers = [start.copy()]
    for s in range(1, asm.h2 + 1):
        limits.check()
        ts = moves.parity(s)
        if s % 2 == 0:
            shown = np.unique(moves.label[ts[robot[s - 1][moves.src[ts]] & robot[s][moves.dst[ts]]]])
            ts = ts[np.isin(moves.label[ts], shown)]
        prev = layers[-1]
        nxt = prev.copy()
        nxt[moves.dst[ts[prev[moves.src[ts]]]]] = True
        layers.append(nxt)
    return layers


def _arcs(asm: Assembly, layers: list[np.ndarray], real: bool) -> int:
    """The columns of a flow on ``layers``: one per arc, or per arc and visit state on a real flow."""
    total = 0
    states = real and bool(asm.tracked)
    if states:
        reach = np.zeros((asm.n, 1 << len(asm.tracked)), dtype=bool)
        reach[layers[0], 0] = True
    for s in range(1, len(layers)):
        limits.check()
        a, c, _ = layer_arcs(asm.moves, s, layers[s - 1], layers[s])
        if not states:
            total += len(a)
            continue
        arc_i, m = np.nonzero(reach[a])
        total += len(arc_i)
        reach = np.zeros_like(reach)
        reach[c[arc_i], m | asm.bits[c[arc_i]]] = True
    return total
