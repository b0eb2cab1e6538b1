"""Engine ``ilp``: a compact, tight flow formulation of the planning problem.

The paper's ILP (10) carries a marking and an m-dimensional firing vector
per robot, twin and sub-step, plus a big-M final difference. Here every
trajectory is a unit of flow on a *time-expanded network* instead: layer
``s = 0..2h`` holds the cells a trajectory can be in at sub-step s, and an
arc ``(s-1, a) -> (s, b)`` is a wait (``a == b``) or a move of the right
parity (unobservable on odd sub-steps, observable on even ones).

* Only useful nodes are kept: reachable forward from the starts and able to
  reach an admissible final cell; forbidden cells (top-level ``!visit(R)``)
  are removed from the real robots' network, never from the twins'.
* Non-secret robots are identical and interact only through the task, so
  they share one integer flow with supply at their starts; the solution is
  split back into one path per robot (a flow decomposition on a DAG).
* A secret robot and its twin are either two binary flows synchronised per
  label at every even sub-step (``split``), or one binary flow over the
  observation-equivalent pairs (robot cell, twin cell) (``pair``), whichever
  has fewer arcs. Pairs are computed once by a forward/backward sweep with
  sparse matrices, and their projections prune the split model as well.
* Final cells are kept apart without big-M: ``x_final(c) + x'_final(c) <= 1``
  (``hide: final``), or ``x_final(c) = x'_final(c)`` with the twin starting
  anywhere but the robot's start (``hide: initial``). In the pair model the
  diagonal (or off-diagonal) final pairs simply do not exist.
* Visit states: the real flows run on (cell, covering groups visited so
  far) nodes (pair flows on (pair, groups the robot visited)), so that a covering row counts each unit of
  flow once; counting entries let the LP cover a region with a fraction of
  a robot that enters it again and again.
* The task: top-level clauses that are disjunctions of atoms become covering
  rows, ``!final(R)`` removes final nodes; anything else is encoded with
  atom indicator variables and a Tseitin encoding of the formula.
* LP guidance: with an incumbent (the warm start), the LP relaxation's
  reduced costs bound the optimum from below, move split robots that the LP
  hides only in aggregate to the pair model on the few pair arcs that can
  still pay, and fix the columns that cannot (:func:`pair_arc_bounds`).

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> model = formulate(paper_problem(secret=("r1",)))
>>> model.milp.n_cols < 2052, model.twin_models
(True, {0: 'pair'})
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ...errors import EngineError
from ...milp import AUX, FIRE, MILP, WAIT, MILPBuilder
from ...plan import SolveStats
from ...problem import Problem
from ...solvers import SolverOptions, get_backend
from ...solvers.base import FEASIBLE, OPTIMAL, TIME_LIMIT, SolverResult, relative_gap
from ...spec import And as AndF
from ...spec import Atom, Const, Formula, Implies, Not, Or, atoms, conjuncts
from ..base import EngineResult, SolveOptions
from ..search.horizon import scan_horizons

MERGED = -1  # ColumnMap.robot of the merged flow of the non-secret robots


# -- the time-expanded network -------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Moves:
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
    def of(cls, problem: Problem) -> _Moves:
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


def _sweep(moves: _Moves, start: np.ndarray, allowed: np.ndarray, final_ok: np.ndarray, h2: int) -> list[np.ndarray]:
    """Boolean node masks per layer: forward-reachable and able to reach an admissible final cell."""
    fwd = [start.astype(bool)]
    for s in range(1, h2 + 1):
        nxt = (moves.step_matrix(s).T @ fwd[-1].astype(float)) > 0
        fwd.append(nxt & allowed)
    keep = [None] * (h2 + 1)
    keep[h2] = fwd[h2] & final_ok
    for s in range(h2, 0, -1):
        keep[s - 1] = fwd[s - 1] & ((moves.step_matrix(s) @ keep[s].astype(float)) > 0)
    return keep  # type: ignore[return-value]


def _band(problem: Problem, cells: set[int], radius: int) -> np.ndarray:
    """Cells within ``radius`` moves of ``cells`` (a breadth-first search on the workspace)."""
    nbrs = problem.workspace.neighbours
    mask = np.zeros(problem.net.n_places, dtype=bool)
    frontier = list(cells)
    mask[frontier] = True
    for _ in range(radius):
        frontier = [w for v in frontier for w in nbrs[v] if not mask[w]]
        mask[frontier] = True
    return mask


def _pad(values: np.ndarray, fill: float) -> np.ndarray:
    """``values`` with ``fill`` appended, so that index -1 ("no transition") reads ``fill``."""
    return np.append(values, fill)


def _bool(m: sp.spmatrix) -> sp.csr_matrix:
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


def _pair_sweep(
    moves: _Moves, P0: sp.csr_matrix, allowed: np.ndarray, final_ok: np.ndarray, same_final: bool, h2: int
) -> tuple[list[sp.csr_matrix], list[float]]:
    """Useful (robot cell, twin cell) pairs per layer, and the number of pair arcs per layer.

    Odd sub-steps move robot and twin independently (nothing is observed);
    even ones move both with the same label, or neither.
    """
    row_ok = sp.diags(allowed.astype(float))
    fwd = [_bool(P0)]
    for s in range(1, h2 + 1):
        P = fwd[-1]
        if s % 2 == 1:
            U = moves.step_matrix(s)
            nxt = U.T @ P @ U
        else:
            nxt = P + _pair_image(P, moves.by_label)
        fwd.append(_bool(row_ok @ nxt))
    keep: list[sp.csr_matrix] = [sp.csr_matrix((moves.n, moves.n))] * (h2 + 1)
    last = _bool(sp.diags(final_ok.astype(float)) @ fwd[h2])
    diagonal = last.multiply(sp.identity(moves.n, format="csr"))
    keep[h2] = _bool(diagonal if same_final else last - diagonal)
    arcs = [0.0] * (h2 + 1)
    for s in range(h2, 0, -1):
        Q = keep[s]
        if s % 2 == 1:
            U = moves.step_matrix(s)
            back = U @ Q @ U.T
        else:
            back = Q + _pair_image(Q, [M.T.tocsr() for M in moves.by_label])
        counted = fwd[s - 1].multiply(back)  # entries count the successor pairs
        arcs[s] = float(counted.sum())
        keep[s - 1] = _bool(counted)
    return keep, arcs


def _layer_arcs(moves: _Moves, s: int, before: np.ndarray, after: np.ndarray) -> tuple[np.ndarray, ...]:
    """Arcs of one flow into layer s: (source cell, destination cell, transition or -1)."""
    ts = moves.parity(s)
    ts = ts[before[moves.src[ts]] & after[moves.dst[ts]]]
    waits = np.flatnonzero(before & after)
    return (
        np.concatenate([waits, moves.src[ts]]),
        np.concatenate([waits, moves.dst[ts]]),
        np.concatenate([np.full(len(waits), -1), ts]),
    )


# -- the model -------------------------------------------------------------------
@dataclass
class _Flow:
    """One flow's columns: ``robot`` (index or MERGED), ``twin``, and per column its arc."""

    key: tuple
    robot: int
    twin: bool
    real: bool  # its arcs carry real robots (costed, counted by the task)
    cols: list[np.ndarray] = field(default_factory=list)
    substep: list[np.ndarray] = field(default_factory=list)
    src: list[np.ndarray] = field(default_factory=list)
    dst: list[np.ndarray] = field(default_factory=list)
    trans: list[np.ndarray] = field(default_factory=list)
    # pair flows only: the twin's side of each arc
    tsrc: list[np.ndarray] = field(default_factory=list)
    tdst: list[np.ndarray] = field(default_factory=list)
    ttrans: list[np.ndarray] = field(default_factory=list)
    # visit-state flows only: the set of tracked regions visited before / after each arc (a bit mask)
    msrc: list[np.ndarray] = field(default_factory=list)
    mdst: list[np.ndarray] = field(default_factory=list)
    n_masks: int = 1

    def cat(self, name: str) -> np.ndarray:
        parts = getattr(self, name)
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)

    def add_layer(self, cols: np.ndarray, s: int, src: np.ndarray, dst: np.ndarray, trans: np.ndarray,
                  **sides: np.ndarray) -> None:
        """Record the arcs of sub-step ``s`` (``sides``: tsrc/tdst/ttrans of a pair flow, msrc/mdst of states)."""
        self.cols.append(cols)
        self.substep.append(np.full(len(cols), s))
        self.src.append(src)
        self.dst.append(dst)
        self.trans.append(trans)
        for name, values in sides.items():
            getattr(self, name).append(values)


@dataclass(frozen=True, eq=False)
class ILPModel:
    """The MILP plus what decoding and warm starts need beyond the column map.

    ``twin_cell`` / ``twin_transition`` give, for the columns of a pair flow,
    the twin's destination cell and transition (-1 elsewhere): a pair arc
    moves a robot and its twin at once, which one ColumnMap row cannot say.
    """

    milp: MILP
    twin_cell: np.ndarray
    twin_transition: np.ndarray
    twin_models: dict[int, str]
    merged: tuple[int, ...]
    arc_index: dict[tuple, int]
    indicators: list[tuple[int, Formula]]
    infeasible_reason: str | None = None
    # (flow key, region cells, flow column -> its "not yet visited" column, band), for warm starts
    before: tuple[tuple[tuple, frozenset[int], dict[int, int], np.ndarray | None], ...] = ()
    # visit states: per cell the bit mask of the tracked groups it belongs to (None: no visit states)
    visit_bits: np.ndarray | None = None
    # per secret robot, its useful (robot cell, twin cell) pairs per layer, and how many pair arcs join them
    pairs: dict[int, list[sp.csr_matrix]] = field(default_factory=dict)
    pair_arcs: dict[int, int] = field(default_factory=dict)
    # the formulate() arguments that built it (twin_model, first_entries, visit_states)
    options: dict = field(default_factory=dict)


def _final_cells(problem: Problem, regions: list[str]) -> set[int]:
    return set().union(*(problem.regions[r] for r in regions)) if regions else set()


def _split_clauses(problem: Problem) -> tuple[list[list[Atom]], list[str], list[Formula], bool]:
    """Top-level clauses: disjunctions of positive atoms, ``!final(R)`` regions, the rest; and 'trivially false'."""
    covers: list[list[Atom]] = []
    no_final: list[str] = []
    rest: list[Formula] = []
    false = False
    for c in conjuncts(problem.task):
        if isinstance(c, Const):
            false |= not c.value
            continue
        if isinstance(c, Not) and isinstance(c.arg, Atom):
            if c.arg.kind == "final":
                no_final.append(c.arg.region)
            # top-level !visit(R): problem.forbidden, removed from the network
            continue
        disj = _positive_disjunction(c)
        if disj is not None:
            covers.append(disj)
        else:
            rest.append(c)
    return covers, no_final, rest, false


def _positive_disjunction(f: Formula) -> list[Atom] | None:
    if isinstance(f, Atom):
        return [f]
    if isinstance(f, Or):
        out: list[Atom] = []
        for a in f.args:
            sub = _positive_disjunction(a)
            if sub is None:
                return None
            out += sub
        return out
    return None


def _polarity(f: Formula, sign: int, out: dict[Atom, set[int]]) -> None:
    """Collect the signs (+1, -1) under which each atom occurs."""
    if isinstance(f, Atom):
        out.setdefault(f, set()).add(sign)
    elif isinstance(f, Not):
        _polarity(f.arg, -sign, out)
    elif isinstance(f, (AndF, Or)):
        for a in f.args:
            _polarity(a, sign, out)
    elif isinstance(f, Implies):
        _polarity(f.left, -sign, out)
        _polarity(f.right, sign, out)


TWIN_MODELS = ("auto", "pair", "split")
PAIR_FACTOR = 4.0  # auto: pair model if it has at most this many times the split model's arcs ...
PAIR_MAX_ARCS = 200_000  # ... and at most this many arcs
# HiGHS's presolve probing can take most of the solve time on these flow models
# and buys little: switch only that rule off (bit 15 of presolve_rule_off).
HIGHS_PARAMS = {"presolve_rule_off": 32768}
# With an optimal MIP start (from the exact search engine) primal heuristics cannot improve the
# incumbent; HiGHS's sub-MIPs took half of the root time on the 20x20 benchmarks. Only the bound is left.
HIGHS_PROVE_ONLY = {
    "mip_heuristic_effort": 0.0, "mip_heuristic_run_rens": False, "mip_heuristic_run_rins": False,
    "mip_heuristic_run_root_reduced_cost": False, "mip_heuristic_run_feasibility_jump": False,
}
PAIR_SWEEP_MAX = 3_000_000  # LP guidance: pair networks up to this many arcs are swept (about 0.3 s per 300,000)
MAX_TRACKED = 3  # visit states: at most this many covering groups tracked (2**3 states per node)


def formulate(
    problem: Problem, twin_model: str = "auto", first_entries: bool | int = False, visit_states: int = MAX_TRACKED,
    pair_keep: dict[int, list[np.ndarray]] | None = None, same: ILPModel | None = None,
) -> ILPModel:
    """Build the compact flow MILP of ``problem`` at ``problem.horizon``.

    ``twin_model`` chooses how each secret robot is tied to its twin:
    ``pair`` (one flow over observation-equivalent cell pairs), ``split``
    (two flows synchronised per label) or ``auto`` (the one with fewer arcs).
    ``first_entries`` counts a visit once per robot (an extra "not yet
    visited" flow per region and flow): a tighter LP, since otherwise a
    fraction of a robot may step in and out of a region to cover it, but
    about 2.5 times the columns, and on the benchmark instances slower
    overall (the LP solves dominate), so it is off by default.
    ``visit_states`` (default 3) runs every real flow on (cell, covering
    groups visited so far) nodes (a pair flow on (pair, groups the robot
    visited) nodes), for up to that many
    covering groups with visit atoms: a covering row then counts each unit
    of flow once, which closes most of the LP gap of the visit atoms at
    up to ``2**visit_states`` times the columns (fewer: only reachable
    states are kept). 0 counts entries into the regions instead. It is
    ignored with ``first_entries``.
    ``pair_keep`` gives secret robots (by index) the pair model restricted to
    the arcs of a mask per layer (see :func:`pair_arc_bounds`); ``same``, a
    model of the same problem, lends its pair sweeps (most of the build time).
    """
    if isinstance(visit_states, bool) or not isinstance(visit_states, int) or visit_states < 0:
        raise EngineError(f"engine ilp: visit_states must be an integer >= 0, got {visit_states!r}")
    if not isinstance(first_entries, bool) and (not isinstance(first_entries, int) or first_entries < 1):
        raise EngineError(f"engine ilp: first_entries must be True, False or a band radius >= 1, got {first_entries!r}")
    if twin_model not in TWIN_MODELS:
        raise EngineError(f"engine ilp: twin_model must be one of {', '.join(TWIN_MODELS)}, got {twin_model!r}")
    h = problem.horizon
    if h is None:
        raise EngineError("engine ilp: needs a fixed horizon")
    h2 = 2 * h
    net = problem.net
    n = net.n_places
    moves = _Moves.of(problem)
    secret = list(problem.secret_index)
    merged = tuple(j for j in range(problem.n_robots) if j not in set(secret))
    initial_mode = problem.hide == "initial"
    covers, no_final, rest, trivially_false = _split_clauses(problem)

    allowed = np.ones(n, dtype=bool)
    allowed[list(problem.forbidden)] = False
    final_ok = allowed.copy()
    final_ok[list(_final_cells(problem, no_final))] = False

    b = MILPBuilder()
    flows: list[_Flow] = []
    twin_models: dict[int, str] = {}
    all_pairs: dict[int, list[sp.csr_matrix]] = {}
    all_pair_arcs: dict[int, int] = {}
    pair_keep = pair_keep or {}
    reason: str | None = "the task is the constant false" if trivially_false else None

    # Visit states: the real flows (pair flows included) run on the product of the time-expanded network with
    # the set of covering groups already visited, so that a covering row counts each unit of flow
    # once (the LP can no longer cover a region with a fraction of a robot that enters it again
    # and again). Each robot's own LP is then a shortest path in the product graph.
    tracked: list[frozenset[int]] = []
    if not first_entries:
        for group in covers:
            cells = frozenset().union(*(problem.regions[a.region] for a in group if a.kind == "visit"))
            if cells and cells not in tracked and len(tracked) < visit_states:
                tracked.append(cells)
    bits = np.zeros(n, dtype=np.int64)
    for g, cells in enumerate(tracked):
        bits[list(cells)] |= 1 << g

    def add_flow(fl: _Flow, layers: list[np.ndarray], supply: np.ndarray, upper: float, integer_name: str) -> None:
        """Columns and conservation rows of a single (non-pair) flow over the layer masks."""
        if fl.real and tracked:
            _add_state_flow(b, fl, moves, layers, problem, bits, len(tracked), upper, integer_name)
            flows.append(fl)
            _conservation(b, fl, supply, h2, n)
            return
        for s in range(1, h2 + 1):
            a, c, t = _layer_arcs(moves, s, layers[s - 1], layers[s])
            cost = _pad(problem.weights, 0.0)[t] if fl.real else 0.0
            cols = b.add_cols(
                len(a), cost=cost, upper=upper, integer=True, kind=np.where(t >= 0, FIRE, WAIT), robot=fl.robot,
                twin=fl.twin, substep=s, transition=t, cell=c,
                names=[f"{integer_name}_{s}_{net.places[x]}_{net.places[y]}" for x, y in zip(a, c)],
            )
            fl.add_layer(cols, s, a, c, t)
        flows.append(fl)
        _conservation(b, fl, supply, h2, n)

    # The non-secret robots: one integer flow.
    if merged:
        start = np.zeros(n)
        for j in merged:
            start[problem.starts[j]] += 1
        layers = _sweep(moves, start > 0, allowed, final_ok, h2)
        if not layers[0][start > 0].all():
            reason = reason or "a non-secret robot cannot reach an admissible final cell within the horizon"
        add_flow(_Flow(("merged",), MERGED, False, True), layers, start, float(len(merged)), "x")

    # Each secret robot with its twin.
    for j in secret:
        name = problem.robots[j]
        s0 = problem.starts[j]
        if same is not None:
            pairs, n_pair = same.pairs[j], same.pair_arcs[j]
        else:
            if initial_mode:
                P0 = sp.csr_matrix((np.ones(n - 1), (np.full(n - 1, s0), np.delete(np.arange(n), s0))), shape=(n, n))
            else:
                P0 = sp.csr_matrix(([1.0], ([s0], [s0])), shape=(n, n))
            pairs, pair_arcs = _pair_sweep(moves, P0, allowed, final_ok, initial_mode, h2)
            n_pair = int(sum(pair_arcs))
        all_pairs[j] = pairs
        all_pair_arcs[j] = n_pair
        if pairs[0].nnz == 0:
            reason = reason or f"no twin trajectory can hide robot {name} within the horizon"
        robot_layers = [np.asarray(P.sum(axis=1)).ravel() > 0 for P in pairs]
        twin_layers = [np.asarray(P.sum(axis=0)).ravel() > 0 for P in pairs]
        split_arcs = sum(
            len(_layer_arcs(moves, s, L[s - 1], L[s])[0]) for L in (robot_layers, twin_layers) for s in range(1, h2 + 1)
        )
        # The pair flow is exact per trajectory pair and its LP bound far tighter, so it is worth
        # a few times more columns than the two synchronised flows, up to a size HiGHS handles well.
        auto_pair = n_pair <= PAIR_FACTOR * split_arcs and n_pair <= PAIR_MAX_ARCS
        use_pair = twin_model == "pair" or (twin_model == "auto" and auto_pair) or j in pair_keep
        twin_models[j] = "pair" if use_pair else "split"
        if use_pair:
            fl = _Flow(("pair", j), j, False, True)
            _add_pair_flow(b, fl, moves, pairs, problem, name, pair_keep.get(j), bits if tracked else None,
                           len(tracked))
            flows.append(fl)
            _pair_conservation(b, fl, pairs, h2, n)
        else:
            real = _Flow(("real", j), j, False, True)
            supply = np.zeros(n)
            supply[s0] = 1
            add_flow(real, robot_layers, supply, 1.0, f"x_{name}")
            twin = _Flow(("twin", j), j, True, False)
            add_flow(twin, twin_layers, None if initial_mode else supply, 1.0, f"x_{name}_twin")  # type: ignore[arg-type]
            _synchronise(b, real, twin, moves, h2, name)
            _separate_finals(b, real, twin, h2, n, initial_mode, name)

    # The task over the real flows.
    occ_cols, occ_step, occ_cell, occ_src, occ_flow, occ_new, caps = [], [], [], [], [], [], []
    for fi, fl in enumerate(flows):
        if fl.real and fl.cols:
            occ_cols.append(fl.cat("cols"))
            occ_step.append(fl.cat("substep"))
            occ_cell.append(fl.cat("dst"))
            occ_src.append(fl.cat("src"))
            occ_flow.append(np.full(len(occ_cols[-1]), fi))
            occ_new.append(fl.cat("mdst") & ~fl.cat("msrc") if fl.msrc else np.full(len(occ_cols[-1]), -1))
        caps.append(float(len(merged)) if fl.key == ("merged",) else 1.0)
    cat = lambda p: np.concatenate(p) if p else np.zeros(0, dtype=np.int64)  # noqa: E731
    oc, os_, ocell, osrc, ofl = cat(occ_cols), cat(occ_step), cat(occ_cell), cat(occ_src), cat(occ_flow)
    onew = cat(occ_new)  # per column: the tracked groups it visits first (-1: not a visit-state flow)

    def atom_cols(a: Atom, entries: bool = True) -> np.ndarray:
        """Arcs that make ``a`` true: into R at the last layer (final), or *entering* R (visit).

        Counting entries rather than every sub-step spent in R matters for the
        LP bound: otherwise a tenth of a robot waiting ten sub-steps in R
        would cover ``visit(R)``. Every trajectory that visits R enters it
        (M_0 is not counted, so a robot starting in R enters at sub-step 1).
        """
        cells = list(problem.regions[a.region])
        inside = np.isin(ocell, cells)
        if a.kind == "final":
            return inside & (os_ == h2)
        if not entries:
            return inside
        return inside & ((os_ == 1) | ~np.isin(osrc, cells))

    real_flows = [(fl, caps[fi]) for fi, fl in enumerate(flows) if fl.real and fl.cols]
    before: list[tuple[tuple, frozenset[int], dict[int, int], np.ndarray | None]] = []

    def visit_terms(cells: set[int], tag: str) -> np.ndarray:
        """Columns whose sum is the number of real robots that visit ``cells`` (first entries)."""
        if first_entries:
            band = None if first_entries is True else _band(problem, cells, int(first_entries))
            parts = [_first_entries(b, fl, cells, band, n, h2, cap, tag, before) for fl, cap in real_flows]
            return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
        mask = np.isin(ocell, list(cells)) & ((os_ == 1) | ~np.isin(osrc, list(cells)))
        if cells in tracked:  # visit-state flows: the arcs into the state "cells visited", once per unit
            bit = 1 << tracked.index(cells)
            mask = np.where(onew >= 0, (onew & bit) > 0, mask)
        return oc[mask]

    for group in covers:
        mask = np.zeros(len(oc), dtype=bool)
        for a in group:
            if a.kind == "final":
                mask |= atom_cols(a)
        terms = [oc[mask]]
        visit_cells = set().union(*(problem.regions[a.region] for a in group if a.kind == "visit"))
        if visit_cells:
            terms.append(visit_terms(visit_cells, "_or_".join(a.region for a in group if a.kind == "visit")))
        cols = np.concatenate(terms)
        b.add_row((cols, np.ones(len(cols))), lower=1, name=f"task_{'_or_'.join(map(str, group))}")

    indicators: list[tuple[int, Formula]] = []
    if rest:
        polarity: dict[Atom, set[int]] = {}
        for c in rest:
            _polarity(c, +1, polarity)
        atom_var: dict[Atom, int] = {}
        for a in atoms(AndF(tuple(rest))):
            y = int(b.add_cols(1, upper=1, integer=True, kind=AUX, names=[f"y_{a.kind}_{a.region}"])[0])
            atom_var[a] = y
            indicators.append((y, a))
            mask = atom_cols(a)
            if +1 in polarity[a]:  # y = 1 only if some real robot is there
                there = oc[mask] if a.kind == "final" else visit_terms(set(problem.regions[a.region]), a.region)
                b.add_row((np.concatenate([[y], there]), np.concatenate([[1.0], -np.ones(len(there))])),
                          upper=0, name=f"link_{a.kind}_{a.region}_up")
            if -1 in polarity[a]:  # y = 0 forces every real flow out of the region, layer by layer
                mask = atom_cols(a, entries=False)
                for fi in np.unique(ofl[mask]):
                    for s in np.unique(os_[mask & (ofl == fi)]):
                        sel = mask & (ofl == fi) & (os_ == s)
                        coefs = np.concatenate([np.ones(int(sel.sum())), [-caps[fi]]])
                        b.add_row((np.concatenate([oc[sel], [y]]), coefs), upper=0,
                                  name=f"link_{a.kind}_{a.region}_f{fi}_s{s}")
        for c in rest:
            z = _tseitin(b, c, atom_var, indicators)
            b.add_row({z: 1.0}, lower=1, name="task_clause")

    arc_index: dict[tuple, int] = {}
    for fl in flows:
        cols, st, src, dst = fl.cat("cols"), fl.cat("substep"), fl.cat("src"), fl.cat("dst")
        if fl.key[0] == "pair":
            tsrc, tdst = fl.cat("tsrc"), fl.cat("tdst")
            states = fl.cat("msrc") if fl.msrc else None
            for i, (col, s, a, c, ta, tc) in enumerate(zip(cols, st, src, dst, tsrc, tdst)):
                key = (fl.key, int(s), int(a), int(c), int(ta), int(tc))
                arc_index[key if states is None else (*key, int(states[i]))] = int(col)
        elif fl.msrc:
            for col, s, a, c, v in zip(cols, st, src, dst, fl.cat("msrc")):
                arc_index[(fl.key, int(s), int(a), int(c), int(v))] = int(col)
        else:
            for col, s, a, c in zip(cols, st, src, dst):
                arc_index[(fl.key, int(s), int(a), int(c))] = int(col)

    milp = b.build()
    twin_cell = np.full(milp.n_cols, -1)
    twin_trans = np.full(milp.n_cols, -1)
    for fl in flows:
        if fl.tsrc:  # a pair flow: each column also moves the twin
            twin_cell[fl.cat("cols")] = fl.cat("tdst")
            twin_trans[fl.cat("cols")] = fl.cat("ttrans")
    return ILPModel(
        milp=milp,
        twin_cell=twin_cell,
        twin_transition=twin_trans,
        twin_models=twin_models,
        merged=merged,
        arc_index=arc_index,
        indicators=indicators,
        infeasible_reason=reason,
        before=tuple(before),
        visit_bits=bits if tracked else None,
        pairs=all_pairs,
        pair_arcs=all_pair_arcs,
        options={"twin_model": twin_model, "first_entries": first_entries, "visit_states": visit_states},
    )


def _first_entries(
    b: MILPBuilder, fl: _Flow, cells: set[int], band: np.ndarray | None, n: int, h2: int, cap: float, tag: str,
    registry: list,
) -> np.ndarray:
    """Columns of the flow's *first* entries into ``cells``; their sum bounds the number of robots that visit.

    A copy of the flow, the part that has not yet been in ``cells``, runs
    below the flow (``xb <= x``), starts as all of it and stops where it
    enters. Counting every entry instead lets the LP cover a region with an
    eighth of a robot that steps in and out eight times.

    With ``band`` (a cell mask around the region) the copy is kept only on
    arcs leaving band cells, and flow arriving from outside the band counts
    as not yet visited: a smaller model, still exact for integer flows
    (every counted entry is a real one, every visit has a counted first
    entry), whose LP pays at least a trip out of the band for a re-entry.
    """
    cols, st, src, dst = fl.cat("cols"), fl.cat("substep"), fl.cat("src"), fl.cat("dst")
    pair = bool(fl.tsrc)
    tsrc = fl.cat("tsrc") if pair else np.zeros_like(src)
    tdst = fl.cat("tdst") if pair else np.zeros_like(dst)
    in_r = np.zeros(n, dtype=bool)
    in_r[list(cells)] = True
    in_band = np.ones(n, dtype=bool) if band is None else band | in_r
    # tracked: arcs out of band cells, except out of R after sub-step 0 (already visited)
    tracked = in_band[src] & ~(in_r[src] & (st > 1))
    # fresh: arcs from outside the band into it, their flow has not been in R since
    fresh = ~in_band[src] & in_band[dst] & ~in_r[dst] & (st < h2)
    in_node = (st * n + dst) * n + tdst
    out_node = ((st - 1) * n + src) * n + tsrc
    t_cols, t_st = cols[tracked], st[tracked]
    m = len(t_cols)
    xb = b.add_cols(m, upper=cap, integer=False, kind=AUX, names=[f"xb_{tag}_{c}" for c in t_cols])
    registry.append((fl.key, frozenset(cells), dict(zip(t_cols.tolist(), xb.tolist())), band))
    eye = sp.identity(m, format="csr")
    first = t_st == 1
    b.add_block([(xb[first], eye[first][:, first]), (t_cols[first], -eye[first][:, first])], 0, 0)
    b.add_block([(xb[~first], eye[~first][:, ~first]), (t_cols[~first], -eye[~first][:, ~first])], upper=0)
    t_in, t_out, t_dst = in_node[tracked], out_node[tracked], dst[tracked]
    t_inner = in_band[t_dst] & ~in_r[t_dst] & (t_st < h2)
    # every band node outside R that before-flow can reach or leave gets a conservation row
    nodes = np.unique(np.concatenate([t_in[t_inner], in_node[fresh], t_out[t_st > 1]]))
    if len(nodes):
        r_in = np.searchsorted(nodes, t_in[t_inner])
        r_out_all = np.searchsorted(nodes, t_out)
        ok_out = (t_st > 1) & (r_out_all < len(nodes))
        ok_out[ok_out] = nodes[r_out_all[ok_out]] == t_out[ok_out]
        mat = sp.csr_matrix(
            (np.concatenate([np.ones(len(r_in)), -np.ones(int(ok_out.sum()))]),
             (np.concatenate([r_in, r_out_all[ok_out]]),
              np.concatenate([np.flatnonzero(t_inner), np.flatnonzero(ok_out)]))),
            shape=(len(nodes), m),
        )
        f_rows = np.searchsorted(nodes, in_node[fresh])
        fmat = sp.csr_matrix((np.ones(len(f_rows)), (f_rows, np.arange(len(f_rows)))),
                             shape=(len(nodes), len(f_rows)))
        b.add_block([(xb, mat), (cols[fresh], fmat)], 0, 0, names=[f"before_{tag}_{v}" for v in nodes])
    return xb[in_r[t_dst]]


def _add_state_flow(
    b: MILPBuilder, fl: _Flow, moves: _Moves, layers: list[np.ndarray], problem: Problem, bits: np.ndarray,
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
    weights = _pad(problem.weights, 0.0)
    for s in range(1, len(layers)):
        a, c, t = _layer_arcs(moves, s, layers[s - 1], layers[s])
        arc_i, m = np.nonzero(reach[a])  # every reachable state at each arc's source
        a, c, t = a[arc_i], c[arc_i], t[arc_i]
        md = m | bits[c]
        cols = b.add_cols(
            len(a), cost=weights[t], upper=upper, integer=True, kind=np.where(t >= 0, FIRE, WAIT), robot=fl.robot,
            twin=fl.twin, substep=s, transition=t, cell=c,
            names=[f"{name}_{s}_{net.places[x]}_{net.places[y]}_v{v}" for x, y, v in zip(a, c, m)],
        )
        fl.add_layer(cols, s, a, c, t, msrc=m, mdst=md)
        reach = np.zeros((n, k), dtype=bool)
        reach[c, md] = True


def _conservation(b: MILPBuilder, fl: _Flow, supply: np.ndarray | None, h2: int, n: int) -> None:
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
    _add_conservation(b, cols, st, in_node, out_node, h2, f"flow_{'_'.join(map(str, fl.key))}")


def _add_conservation(b, cols: np.ndarray, st: np.ndarray, in_node: np.ndarray, out_node: np.ndarray,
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
    b.add_block([(cols, mat)], 0, 0, names=[f"{prefix}_{v}" for v in nodes])


def _pair_layer_arcs(moves: _Moves, before: sp.csr_matrix, after: sp.csr_matrix, s: int) -> tuple[np.ndarray, ...]:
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
    oa = _ranges(ptr[pa], deg_a)
    # twin options per (pair, robot option)
    bb = pb[i1]
    deg_b = ptr[bb + 1] - ptr[bb]
    i2 = np.repeat(np.arange(len(i1)), deg_b)
    ob = _ranges(ptr[bb], deg_b)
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


def _add_pair_flow(
    b, fl: _Flow, moves: _Moves, pairs, problem: Problem, name: str,
    keep: list[np.ndarray] | None = None, bits: np.ndarray | None = None, n_tracked: int = 0,
) -> None:
    """Columns of the pair flow: one per compatible (robot move, twin move) between useful pairs.

    ``keep`` (per layer s, a mask over :func:`_pair_layer_arcs`, index s - 1) drops arcs.
    With ``bits`` the flow runs on (pair, covering groups the robot visited) nodes, as the
    other real flows do (:func:`_add_state_flow`); the twin's cells visit nothing.
    """
    net = problem.net
    n = moves.n
    k = 1 << n_tracked if bits is not None else 1
    fl.n_masks = k
    first = pairs[0].tocoo()
    reach = np.unique(first.row.astype(np.int64) * n + first.col) * k  # (pair, state) keys: nothing visited yet
    for s in range(1, len(pairs)):
        pa, pb, na, nb, t_r, t_t = _pair_layer_arcs(moves, pairs[s - 1], pairs[s], s)
        if keep is not None:
            sel = keep[s - 1]
            pa, pb, na, nb, t_r, t_t = pa[sel], pb[sel], na[sel], nb[sel], t_r[sel], t_t[sel]
        states: dict[str, np.ndarray] = {}
        if bits is not None:  # one arc per reachable state at its source pair
            lo = np.searchsorted(reach, (pa * n + pb) * k)
            count = np.searchsorted(reach, (pa * n + pb) * k + k) - lo
            arc_i = np.repeat(np.arange(len(pa)), count)
            m = reach[_ranges(lo, count)] % k
            pa, pb, na, nb, t_r, t_t = pa[arc_i], pb[arc_i], na[arc_i], nb[arc_i], t_r[arc_i], t_t[arc_i]
            states = {"msrc": m, "mdst": m | bits[na]}
            reach = np.unique((na * n + nb) * k + states["mdst"])
        cost = _pad(problem.weights, 0.0)[t_r]
        visited = states.get("msrc", np.zeros(len(pa), dtype=np.int64))
        cols = b.add_cols(
            len(pa), cost=cost, upper=1, integer=True, kind=np.where(t_r >= 0, FIRE, WAIT), robot=fl.robot,
            twin=False, substep=s, transition=t_r, cell=na,
            names=[f"p_{name}_{s}_{net.places[x]}_{net.places[y]}_{net.places[u]}_{net.places[v]}"
                   + (f"_v{m}" if bits is not None else "") for x, y, u, v, m in zip(pa, na, pb, nb, visited)],
        )
        fl.add_layer(cols, s, pa, na, t_r, tsrc=pb, tdst=nb, ttrans=t_t, **states)


def _ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Concatenation of ``range(starts[i], starts[i] + counts[i])``."""
    if len(counts) == 0:
        return np.zeros(0, dtype=np.int64)
    total = int(counts.sum())
    offs = np.repeat(starts - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    return np.arange(total) + offs


def _pair_conservation(b: MILPBuilder, fl: _Flow, pairs, h2: int, n: int) -> None:
    """One unit leaves layer 0 and is conserved at every inner pair node."""
    cols, st = fl.cat("cols"), fl.cat("substep")
    src, dst, tsrc, tdst = fl.cat("src"), fl.cat("dst"), fl.cat("tsrc"), fl.cat("tdst")
    first = st == 1
    b.add_row((cols[first], np.ones(int(first.sum()))), lower=1, upper=1, name=f"start_{fl.key}")
    nn = n * n
    k = fl.n_masks
    msrc = fl.cat("msrc") if fl.msrc else np.zeros_like(src)
    mdst = fl.cat("mdst") if fl.mdst else np.zeros_like(dst)
    in_node = (st * nn + dst * n + tdst) * k + mdst
    out_node = ((st - 1) * nn + src * n + tsrc) * k + msrc
    _add_conservation(b, cols, st, in_node, out_node, h2, f"pflow_{fl.robot}")


def _synchronise(b: MILPBuilder, real: _Flow, twin: _Flow, moves: _Moves, h2: int, name: str) -> None:
    """At every even sub-step, the robot and its twin fire the same label (waits follow: one unit each)."""
    rc, rs, rt = real.cat("cols"), real.cat("substep"), real.cat("trans")
    tc, ts_, tt = twin.cat("cols"), twin.cat("substep"), twin.cat("trans")
    rl = _pad(moves.label, -1)[rt]
    tl = _pad(moves.label, -1)[tt]
    for s in range(2, h2 + 1, 2):
        for e in np.union1d(rl[(rs == s) & (rl >= 0)], tl[(ts_ == s) & (tl >= 0)]):
            r_sel = (rs == s) & (rl == e)
            t_sel = (ts_ == s) & (tl == e)
            b.add_row((np.concatenate([rc[r_sel], tc[t_sel]]),
                       np.concatenate([np.ones(int(r_sel.sum())), -np.ones(int(t_sel.sum()))])),
                      lower=0, upper=0, name=f"sync_{name}_{s}_e{e}")


def _separate_finals(b: MILPBuilder, real: _Flow, twin: _Flow, h2: int, n: int, initial_mode: bool, name: str) -> None:
    """Different final cells (``x + x' <= 1``), or equal ones in mode initial."""
    rc, rs, rd = real.cat("cols"), real.cat("substep"), real.cat("dst")
    tc, ts_, td = twin.cat("cols"), twin.cat("substep"), twin.cat("dst")
    rf, tf = rs == h2, ts_ == h2
    for c in np.union1d(rd[rf], td[tf]):
        r_sel, t_sel = rf & (rd == c), tf & (td == c)
        sign = -1.0 if initial_mode else 1.0
        coefs = (np.concatenate([rc[r_sel], tc[t_sel]]),
                 np.concatenate([np.ones(int(r_sel.sum())), sign * np.ones(int(t_sel.sum()))]))
        if initial_mode:
            b.add_row(coefs, lower=0, upper=0, name=f"same_final_{name}_{c}")
        elif r_sel.any() and t_sel.any():
            b.add_row(coefs, upper=1, name=f"apart_{name}_{c}")


def _min_plus(keys: np.ndarray, vals: np.ndarray, src: np.ndarray, w: np.ndarray, dst: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """One relaxation step over arcs ``src -> dst`` of weight ``w``: per destination key the least value."""
    through = _lookup(keys, vals, src) + w
    out_keys, inv = np.unique(dst, return_inverse=True)
    out = np.full(len(out_keys), np.inf)
    np.minimum.at(out, inv, through)
    return out_keys, out


def _lookup(keys: np.ndarray, vals: np.ndarray, query: np.ndarray) -> np.ndarray:
    """``vals`` at ``query`` for sorted ``keys``, +inf where a key is missing."""
    if len(keys) == 0:
        return np.full(len(query), np.inf)
    i = np.minimum(np.searchsorted(keys, query), len(keys) - 1)
    return np.where(keys[i] == query, vals[i], np.inf)


@dataclass(frozen=True)
class PairBound:
    """What the LP relaxation says about one split robot: its share of the bound and its useful pair arcs."""

    beta: float  # every plan pays at least this much above the LP value for this robot's pair
    keep: list[np.ndarray] | None  # per layer, the pair arcs on some plan of cost <= upper (None: no upper bound)
    n_arcs: int  # how many arcs ``keep`` selects


def pair_arc_bounds(
    problem: Problem, model: ILPModel, reduced_costs: np.ndarray, lp_value: float, upper: float | None = None
) -> tuple[float, dict[int, PairBound]]:
    """A Lagrangian bound from the LP relaxation, and per split robot the pair arcs a plan of cost <= upper can use.

    With row duals ``y`` of the right signs, ``rc = c - A^T y`` and
    ``lp_value`` their dual objective (see ``solvers.highs.relax``), every
    integer solution costs at least ``lp_value`` plus, per column, ``|rc|``
    times its distance from the bound ``rc`` points to (each term >= 0). A split
    robot's plan and its twin's are one trajectory of its pair network, and
    their columns' terms add up to at least ``beta`` = the least
    reduced cost of a pair trajectory (a min-plus sweep over the pair arcs,
    an arc's reduced cost being its robot column's plus its twin column's)
    plus ``|rc|`` of the robot's columns with ``rc < 0`` (at their upper
    bound 1). So ``lp_value + sum(beta)`` is a lower bound, and with an
    upper bound U a pair arc whose cheapest trajectory exceeds
    ``U - lp_value - (the other robots' beta)`` lies on no plan worth having.
    This is reduced-cost fixing lifted from the split model to the pair
    model, whose LP is tight on security.
    """
    net = problem.net
    n = net.n_places
    h2 = 2 * problem.horizon
    cm = model.milp.columns
    moves = _Moves.of(problem)
    rc = np.asarray(reduced_costs, dtype=float)
    source = np.where(cm.transition >= 0, _pad(net.src, 0)[cm.transition], cm.cell)
    key = (cm.substep.astype(np.int64) * n + source) * n + cm.cell
    sweeps: dict[int, tuple] = {}
    for j, kind in model.twin_models.items():
        if kind != "split" or model.pair_arcs.get(j, 0) > PAIR_SWEEP_MAX:  # too many to sweep: no share
            continue
        mine = (cm.robot == j) & (cm.kind != AUX)
        tables = []
        for twin in (False, True):
            sel = mine & (cm.twin == twin)
            # the robot's flow has one column per arc and visit state: the least reduced cost bounds them all
            k, inv = np.unique(key[sel], return_inverse=True)
            v = np.full(len(k), np.inf)
            np.minimum.at(v, inv, rc[sel])
            tables.append((k, v))
        kneg = float(-rc[mine][rc[mine] < 0].sum())
        pairs = model.pairs[j]
        arcs, weights = [], []
        for s in range(1, h2 + 1):
            pa, pb, na, nb, _, _ = _pair_layer_arcs(moves, pairs[s - 1], pairs[s], s)
            w = (_lookup(*tables[0], (s * n + pa) * n + na) + _lookup(*tables[1], (s * n + pb) * n + nb))
            arcs.append((pa * n + pb, na * n + nb))
            weights.append(w)
        first = pairs[0].tocoo()
        nodes0 = np.unique(first.row.astype(np.int64) * n + first.col)
        fwd = [(nodes0, np.zeros(len(nodes0)))]
        for (src, dst), w in zip(arcs, weights):
            fwd.append(_min_plus(*fwd[-1], src, w, dst))
        bwd = [None] * (h2 + 1)
        bwd[h2] = (fwd[h2][0], np.zeros(len(fwd[h2][0])))
        for s in range(h2, 0, -1):
            src, dst = arcs[s - 1]
            bwd[s - 1] = _min_plus(*bwd[s], dst, weights[s - 1], src)
        best = float(bwd[0][1].min()) if len(bwd[0][1]) else np.inf
        sweeps[j] = (max(best + kneg, 0.0), kneg, arcs, weights, fwd, bwd)
    total = sum(v[0] for v in sweeps.values())
    out: dict[int, PairBound] = {}
    for j, (beta, kneg, arcs, weights, fwd, bwd) in sweeps.items():
        if upper is None or not np.isfinite(beta):
            out[j] = PairBound(beta, None, 0)
            continue
        budget = upper - lp_value - (total - beta) + 1e-6 * max(1.0, abs(upper))
        keep = []
        for s in range(1, h2 + 1):
            src, dst = arcs[s - 1]
            through = _lookup(*fwd[s - 1], src) + weights[s - 1] + _lookup(*bwd[s], dst) + kneg
            keep.append(through <= budget)
        out[j] = PairBound(beta, keep, int(sum(int(k.sum()) for k in keep)))
    return lp_value + total, out


def _tseitin(b: MILPBuilder, f: Formula, atom_var: dict[Atom, int], out: list[tuple[int, Formula]]) -> int:
    """A binary column equal to the truth of ``f`` over the atom indicators."""
    if isinstance(f, Atom):
        return atom_var[f]
    z = int(b.add_cols(1, upper=1, integer=True, kind=AUX, names=[f"z{len(out)}"])[0])
    out.append((z, f))
    if isinstance(f, Const):
        b.add_row({z: 1.0}, lower=float(f.value), upper=float(f.value))
    elif isinstance(f, Not):
        a = _tseitin(b, f.arg, atom_var, out)
        b.add_row({z: 1.0, a: 1.0}, lower=1, upper=1)
    else:
        if isinstance(f, Implies):
            left = _tseitin(b, Not(f.left), atom_var, out)
            args, conj = [left, _tseitin(b, f.right, atom_var, out)], False
        else:
            args, conj = [_tseitin(b, a, atom_var, out) for a in f.args], isinstance(f, AndF)
        k = len(args)
        if conj:  # z <= a_i, z >= sum a_i - (k - 1)
            for a in args:
                b.add_row({z: 1.0, a: -1.0}, upper=0)
            b.add_row(([z, *args], [1.0] + [-1.0] * k), lower=-(k - 1))
        else:  # z >= a_i, z <= sum a_i
            for a in args:
                b.add_row({z: 1.0, a: -1.0}, lower=0)
            b.add_row(([z, *args], [1.0] + [-1.0] * k), upper=0)
    return z


def build(problem: Problem) -> MILP:
    """The compact MILP of ``problem`` (for ``opaqueplan export``)."""
    return formulate(problem).milp


# -- decoding and warm starts ----------------------------------------------------
Paths = list[tuple[int, ...]]


def decode(problem: Problem, model: ILPModel, x: np.ndarray) -> tuple[Paths, dict[int, tuple[int, ...]]]:
    """Per-robot paths and twins, read through the column map (and the pair flows' twin columns)."""
    h2 = 2 * problem.horizon
    cm = model.milp.columns
    net = problem.net
    counts = np.rint(np.asarray(x)).astype(np.int64)
    active = np.flatnonzero((counts > 0) & (cm.kind != AUX))
    source = np.where(cm.transition >= 0, _pad(net.src, 0)[cm.transition], cm.cell)
    tsource = np.where(model.twin_transition >= 0, _pad(net.src, 0)[model.twin_transition], model.twin_cell)
    # (robot, twin) -> per sub-step a list of [source, destination, remaining count, twin source, twin destination]
    arcs: dict[tuple[int, bool], list[list[list[int]]]] = {}
    for col in active:
        key = (int(cm.robot[col]), bool(cm.twin[col]))
        per = arcs.setdefault(key, [[] for _ in range(h2 + 1)])
        per[int(cm.substep[col])].append(
            [int(source[col]), int(cm.cell[col]), int(counts[col]), int(tsource[col]), int(model.twin_cell[col])]
        )

    def trace(key: tuple[int, bool], start: int) -> list[int]:
        path = [start]
        for s in range(1, h2 + 1):
            for arc in arcs.get(key, [[]] * (h2 + 1))[s]:
                if arc[0] == path[-1] and arc[2] > 0:
                    arc[2] -= 1
                    path.append(arc[1])
                    break
            else:
                raise EngineError(f"engine ilp: the solution has no arc out of {net.places[path[-1]]} at sub-step {s}")
        return path

    paths: dict[int, tuple[int, ...]] = {}
    for j in model.merged:
        paths[j] = tuple(trace((MERGED, False), problem.starts[j]))
    twins: dict[int, tuple[int, ...]] = {}
    for j, kind in model.twin_models.items():
        if kind == "split":
            paths[j] = tuple(trace((j, False), problem.starts[j]))
            first = arcs.get((j, True), [[]] * 2)[1]
            t0 = first[0][0] if first else problem.starts[j]
            twins[j] = tuple(trace((j, True), t0))
        else:
            per = arcs.get((j, False), [[] for _ in range(h2 + 1)])
            robot, twin = [problem.starts[j]], [per[1][0][3] if per[1] else problem.starts[j]]
            for s in range(1, h2 + 1):
                arc = next(a for a in per[s] if a[0] == robot[-1] and a[3] == twin[-1])
                robot.append(arc[1])
                twin.append(arc[4])
            paths[j], twins[j] = tuple(robot), tuple(twin)
    return [paths[j] for j in range(problem.n_robots)], twins


def encode(problem: Problem, model: ILPModel, paths, twins: dict[int, tuple[int, ...]]) -> np.ndarray | None:
    """The column vector of a known plan (a MIP start), or None if the plan does not fit the model."""
    from ...spec import evaluate

    x = np.zeros(model.milp.n_cols)
    h2 = 2 * problem.horizon
    arc_col: dict[tuple[int, int], int] = {}  # (robot, sub-step) -> the column of its arc
    vb = model.visit_bits

    def key(flow: tuple, p, s: int) -> tuple:
        if vb is None:
            return (flow, s, p[s - 1], p[s])
        seen = 0
        for c in p[1:s]:
            seen |= int(vb[c])
        return (flow, s, p[s - 1], p[s], seen)

    try:
        for j in model.merged:
            p = paths[j]
            for s in range(1, h2 + 1):
                arc_col[(j, s)] = model.arc_index[key(("merged",), p, s)]
                x[arc_col[(j, s)]] += 1
        for j, kind in model.twin_models.items():
            p, q = paths[j], twins[j]
            for s in range(1, h2 + 1):
                if kind == "pair":
                    pair_key = key(("pair", j), p, s)  # (flow, s, a, c[, visited]) -> the twin's move goes in too
                    arc_col[(j, s)] = model.arc_index[(*pair_key[:4], q[s - 1], q[s], *pair_key[4:])]
                else:
                    arc_col[(j, s)] = model.arc_index[key(("real", j), p, s)]
                    x[model.arc_index[(("twin", j), s, q[s - 1], q[s])]] = 1
                x[arc_col[(j, s)]] = 1
    except KeyError:
        return None
    for key, cells, xb_of, band in model.before:
        who = {"merged": model.merged}.get(key[0], (key[1],) if len(key) > 1 else ())
        for j in who:
            p = paths[j]
            fresh = True  # not in the region since the path last came into the band (or started)
            for s in range(1, h2 + 1):
                a = p[s - 1]
                if s > 1 and a in cells:
                    fresh = False
                elif band is not None and not band[a] and a not in cells:
                    fresh = True
                col = xb_of.get(arc_col[(j, s)])
                if fresh and col is not None:
                    x[col] += 1
    visited = {r for r, cells in problem.regions.items() if any(c in cells for p in paths for c in p[1:])}
    final = {r for r, cells in problem.regions.items() if any(p[-1] in cells for p in paths)}
    for col, f in model.indicators:
        x[col] = float(evaluate(f, visited, final))
    m = model.milp
    ax = m.A @ x
    if np.any(ax < m.row_lower - 1e-6) or np.any(ax > m.row_upper + 1e-6):
        return None
    if np.any(x < m.col_lower - 1e-6) or np.any(x > m.col_upper + 1e-6):
        return None
    return x


def _warm_start(problem: Problem, model: ILPModel, options: SolveOptions) -> tuple[np.ndarray | None, str, bool]:
    """A MIP start from the ``search`` engine when it is available (it is exact and usually quick).

    The flag says whether the start is a proven optimum (search finished within its limit).
    """
    from .. import ENGINES, get_engine

    if "search" not in ENGINES:
        return None, "no warm start (engine search not available)", False
    try:
        limit = options.time_limit / 4 if options.time_limit else None
        res = get_engine("search").solve(problem, SolveOptions(time_limit=limit, seed=options.seed))
    except Exception as exc:  # a failed heuristic must never stop the exact solve
        return None, f"no warm start (search: {type(exc).__name__})", False
    if res.paths is None:
        return None, f"no warm start (search: {res.status})", False
    x = encode(problem, model, list(res.paths), res.twins)
    if x is None:
        return None, "no warm start (search plan does not fit the model)", False
    return x, "warm start from search", res.status == "optimal"


class CompactILP:
    """The compact flow ILP solved by a MILP backend (HiGHS by default)."""

    name = "ilp"
    warm_start: bool = True
    lp_guided: bool = True  # with an incumbent, bound by the LP first, then prune (see _lp_guided)

    def solve(self, problem: Problem, options: SolveOptions) -> EngineResult:
        if problem.horizon is None:  # horizon: auto
            return scan_horizons(self, problem, options)
        t0 = time.perf_counter()

        def remaining() -> float:  # of the time limit, for the next step (the whole solve keeps to it)
            return max(options.time_limit - (time.perf_counter() - t0), 0.1)

        model = formulate(problem)
        build_time = time.perf_counter() - t0
        notes = [f"twin model {problem.robots[j]}: {k}" for j, k in model.twin_models.items()]
        backend = get_backend(options.solver)
        if model.infeasible_reason is not None:  # the reachability sweeps already prove it
            milp = model.milp
            stats = SolveStats(engine=self.name, solver=None, raw_status="pruned", build_time=build_time,
                               n_vars=milp.n_cols, n_rows=milp.n_rows, n_nonzeros=milp.n_nonzeros,
                               notes=tuple(notes))
            return EngineResult("infeasible", problem.horizon, None, {}, None, stats, (model.infeasible_reason,))
        start, proven = None, False
        if self.warm_start:
            start, note, proven = _warm_start(problem, model, options)
            notes.append(note)
        lp_time, lp_bound = 0.0, None
        # The guidance reads HiGHS's LP duals; another backend gets the model as built, so that
        # --solver NAME always means that NAME solves it.
        if self.lp_guided and start is not None and backend.name == "highs":
            t1 = time.perf_counter()
            # This LP is the root LP the solver would solve anyway (and when it is slow, so is the solver):
            # it may take most of the time limit. If the solver then stops early, the start is the plan.
            lp_limit = 0.8 * remaining() if options.time_limit is not None else None
            model, start, lp_bound, note = _lp_guided(problem, model, start, lp_limit)
            lp_time = time.perf_counter() - t1
            notes.append(note)
        milp = model.milp
        incumbent = float(milp.c @ start + milp.offset) if start is not None else None
        if options.progress is not None and lp_bound is not None:
            options.progress({"incumbent": incumbent, "bound": lp_bound, "gap": relative_gap(incumbent, lp_bound),
                              "time": lp_time, "nodes": 0})
        if lp_bound is not None and incumbent is not None and lp_bound >= incumbent - 1e-9:
            # the LP bound meets the incumbent: it is optimal, no branch and bound needed
            res = SolverResult(OPTIMAL, "lp bound", start, incumbent, lp_bound, 0.0, 0.0, nodes=0)
        else:
            highs = {**HIGHS_PARAMS, **(HIGHS_PROVE_ONLY if proven else {})}
            res = backend.solve(
                milp,
                SolverOptions(None if options.time_limit is None else remaining(), options.threads,
                              options.mip_gap, options.seed, options.verbose, mip_start=start,
                              progress=options.progress, params={"highs": highs}),
            )
        x, status, objective, bound, gap = res.x, res.status, res.objective, res.bound, res.gap
        if lp_bound is not None and (bound is None or lp_bound > bound):
            bound = lp_bound
        if x is None and start is not None and status == TIME_LIMIT:
            # stopped before it even took the start: the start is still a checked plan
            x, status, objective = start, FEASIBLE, incumbent
        if x is not None and bound is not None and status != OPTIMAL:
            gap = relative_gap(objective, bound)
        stats = SolveStats(
            engine=self.name, solver=backend.name, raw_status=res.raw_status, build_time=build_time,
            solve_time=res.time + lp_time, gap=gap, bound=bound, n_vars=milp.n_cols, n_rows=milp.n_rows,
            n_nonzeros=milp.n_nonzeros, nodes=res.nodes, notes=tuple(notes),
        )
        if x is None:
            return EngineResult(status, problem.horizon, None, {}, None, stats)
        paths, twins = decode(problem, model, x)
        return EngineResult(status, problem.horizon, tuple(paths), twins, objective, stats)


def _integral_objective(milp: MILP) -> bool:
    """Whether every solution's cost is an integer (integer costs on integer columns only)."""
    on = milp.c != 0
    return bool(np.all(milp.integrality[on] > 0) and np.all(milp.c[on] == np.round(milp.c[on]))
                and float(milp.offset).is_integer())


def _lp_guided(
    problem: Problem, model: ILPModel, start: np.ndarray, time_limit: float | None
) -> tuple[ILPModel, np.ndarray, float | None, str]:
    """Use the LP relaxation and the incumbent to bound the optimum and shrink the model.

    The split model's LP can hide a robot with a twin that exists only in
    aggregate (one move spread over several sub-steps). Its reduced costs
    give a bound above the LP value (:func:`pair_arc_bounds`) and, with the
    incumbent's cost, the few pair arcs on which such a robot can still be
    part of a plan as good: those robots get the (tight) pair model on these
    arcs. Every other column whose reduced cost alone exceeds the remaining
    gap is fixed at the bound the LP left it at (reduced-cost fixing), which
    keeps the new model's LP quick. Returns the model to solve, its start, a
    proven lower bound (rounded up when costs are integers) and a note.
    """
    from ...solvers.highs import relax

    milp = model.milp
    upper = float(milp.c @ start + milp.offset)
    raw, value, rc = relax(milp, time_limit, HIGHS_PARAMS)
    if value is None:
        return model, start, None, f"no LP guidance (LP relaxation: {raw})"
    lower, per_robot = pair_arc_bounds(problem, model, rc, value, upper)
    bound = float(np.ceil(lower - 1e-6)) if _integral_objective(milp) else lower
    if bound >= upper - 1e-9:
        return model, start, bound, f"LP bound {bound:g} meets the incumbent"
    columns = {j: int(np.sum(milp.columns.robot == j)) for j in per_robot}
    # Every split robot whose useful pair arcs are few gets them: even with beta = 0 (these duals price
    # some pair trajectory at 0) the re-solved LP is tighter, since the pair model is exact on security.
    keep = {j: pb.keep for j, pb in per_robot.items()
            if pb.keep is not None and pb.n_arcs <= min(PAIR_MAX_ARCS, PAIR_FACTOR * columns[j])}
    tighter = formulate(problem, **model.options, pair_keep=keep, same=model) if keep else model
    # A column of split robot r can take up r's whole share of the gap (beta_r included), any other the rest.
    slack = upper - lower + 1e-6 * max(1.0, abs(upper))
    share = np.full(milp.n_cols, slack)
    for j, pb in per_robot.items():
        share[milp.columns.robot == j] += pb.beta
    old_cols, new_cols = _common_columns(model, tighter)
    m = tighter.milp
    col_lower, col_upper = m.col_lower.copy(), m.col_upper.copy()
    integer = m.integrality[new_cols] > 0  # a continuous column could move by less than 1
    old_cols, new_cols = old_cols[integer], new_cols[integer]
    r, room = rc[old_cols], share[old_cols]
    col_upper[new_cols[r > room]] = col_lower[new_cols[r > room]]
    col_lower[new_cols[r < -room]] = col_upper[new_cols[r < -room]]
    fixed = int(np.sum(m.col_lower != m.col_upper) - np.sum(col_lower != col_upper))
    tighter = dataclasses.replace(tighter, milp=dataclasses.replace(m, col_lower=col_lower, col_upper=col_upper))
    x = encode(problem, tighter, *decode(problem, model, start))
    if x is None:  # cannot happen for a feasible start of cost <= upper; stay with the model that has it
        return model, start, bound, f"LP bound {bound:g}"
    note = f"LP bound {bound:g}; {fixed} columns fixed by reduced cost"
    if keep:
        names = ", ".join(problem.robots[j] for j in keep)
        note += f"; pair model on {sum(per_robot[j].n_arcs for j in keep)} arcs for {names}"
    return tighter, x, bound, note


def _common_columns(old: ILPModel, new: ILPModel) -> tuple[np.ndarray, np.ndarray]:
    """Columns of the same arc in both models (the flows that ``new`` did not rebuild): old and new indices."""
    pairs = [(col, new.arc_index[k]) for k, col in old.arc_index.items() if k in new.arc_index]
    if not pairs:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    both = np.asarray(pairs, dtype=np.int64)
    return both[:, 0], both[:, 1]
