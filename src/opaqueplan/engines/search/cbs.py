"""Conflict-based search: exact least-cost plans whose robots never collide.

Robots interact through the task and, under ``collisions``, through the
cells they occupy. The high level is a best-first search over *constraint
trees* (Sharon et al., 2015): a node holds, per robot, cells banned at
markings and moves banned at sub-steps. Its cost is the least cost under
those constraints with conflicts ignored: each constrained robot's
program (:mod:`.constrained`, time-indexed only where constraints are)
gives its table of least costs per atom set, and the combination step
(:mod:`.combine`) is re-run over all tables, so which robot does what may
change from node to node. A node whose plan has no conflict and is the
cheapest open node is optimal. Otherwise the first conflict (earliest
marking) branches into two children, each banning one of the two robots
from its part of it:

* vertex (two robots in cell c at marking k): robot banned from c at k;
* swap (a: u -> v, b: v -> u in sub-step k): a banned from u -> v, b from v -> u, in sub-step k;
* follow (a enters c as b leaves it in sub-step k): a banned from entering c, b from leaving it, in sub-step k.

Every conflict-free plan satisfies one child's constraints, so the
cheapest open node's cost is a lower bound and the first conflict-free
node taken is optimal. Among children two improvements keep optimality:
conflicts are chosen *cardinal first* (both children cost more), and a
child with the parent's cost and fewer conflicts is *bypassed* into the
parent (its plan adopted without branching).

Robot-specific atoms are exact in the combination step: a top-level
clause about one robot only (``final(goal_r1, r1)``) filters that robot's
end states, and the other robot-specific atoms are bits of the table that
only their robot can set. Twins are exempt from conflicts.

Examples
--------
>>> from opaqueplan.scenario import loads
>>> p = loads('''
... workspace: {grid: {rows: 2, cols: 2}}
... observation: {labels: none}
... robots: {r1: s1, r2: s2}
... regions: {A: [s2], B: [s1]}
... task: final(A, r1) & final(B, r2)
... collisions: avoid
... horizon: 3
... ''')
>>> res = solve_cbs(p, SolveOptions())
>>> res.status, res.cost  # r1 and r2 cannot swap across one edge: one goes round
('optimal', 4.0)
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from ...plan import SolveStats
from ...problem import Problem
from ...secrecy import plain_secret
from ...spec import And, Const, Formula, atoms, conjuncts, truth_table
from ..base import EngineResult, SolveOptions, report_phase
from .combine import combine
from .constrained import ConstrainedDP, ConstrainedObserverDP, Constraints
from .model import Model, compile_problem

#: Constraint-tree nodes expanded before the search gives up (with its best plan, if any).
NODE_LIMIT = 200_000
#: Robot programs kept for rebuilding paths; others are recomputed when needed.
PROGRAM_CACHE = 48


# -- the task split: one-robot clauses filter that robot, the rest is combined --------------
def split_task(problem: Problem) -> tuple[Formula, dict[str, list[Formula]]]:
    """The clauses the combination step needs, and per robot the top-level clauses only about its final cell."""
    shared: list[Formula] = []
    local: dict[str, list[Formula]] = {}
    for c in conjuncts(problem.task):
        ats = atoms(c)
        robots = {a.robot for a in ats}
        if ats and len(robots) == 1 and None not in robots and all(a.kind == "final" for a in ats):
            local.setdefault(next(iter(robots)), []).append(c)  # type: ignore[arg-type]
        else:
            shared.append(c)
    task: Formula = Const(True) if not shared else shared[0] if len(shared) == 1 else And(tuple(shared))
    return task, local


def final_cells(problem: Problem, clauses: list[Formula]) -> np.ndarray:
    """Cells in which a robot's final-cell clauses all hold."""
    f = clauses[0] if len(clauses) == 1 else And(tuple(clauses))
    order = atoms(f)
    table = truth_table(f, order)
    ok = np.zeros(problem.net.n_places, dtype=bool)
    for c in range(problem.net.n_places):
        mask = sum(1 << i for i, a in enumerate(order) if c in problem.regions[a.region])
        ok[c] = table[mask]
    return ok


# -- conflicts, found apart from the verifier's ------------------------------------------------
@dataclass(frozen=True)
class _Conflict:
    kind: str
    a: int
    b: int
    k: int  # marking (vertex) or sub-step (swap, follow)
    cell: int  # the shared cell (vertex), a's target (swap: a's source is `other`), the entered cell (follow)
    other: int = -1


def conflicts(paths: list[tuple[int, ...]], kinds: frozenset[str], first_only: bool = False) -> list[_Conflict]:
    """Conflicts between real paths, earliest marking first (then robot order)."""
    out: list[_Conflict] = []
    if not kinds or len(paths) < 2:
        return out
    P = np.asarray(paths, dtype=np.int64)
    R, L = P.shape
    for k in range(L):
        col = P[:, k]
        if "vertex" in kinds:
            order = np.argsort(col, kind="stable")
            s = col[order]
            for i in np.flatnonzero(s[1:] == s[:-1]):
                out.append(_Conflict("vertex", int(order[i]), int(order[i + 1]), k, int(s[i])))
                if first_only:
                    return out
        if k == 0:
            continue
        prev = P[:, k - 1]
        moving = np.flatnonzero(prev != col)
        if len(moving) < 2:
            continue
        if "swap" in kinds or "follow" in kinds:
            leaving = {int(prev[r]): int(r) for r in moving}
            for a in moving:
                b = leaving.get(int(col[a]))
                if b is None or b == a:
                    continue
                swap = int(col[b]) == int(prev[a])
                if swap and "swap" in kinds:
                    if a < b:
                        out.append(_Conflict("swap", int(a), b, k, int(col[a]), int(prev[a])))
                elif "follow" in kinds:
                    out.append(_Conflict("follow", int(a), b, k, int(col[a]), int(prev[a])))
                else:
                    continue
                if first_only:
                    return out
    return out


def branches(c: _Conflict, problem: Problem) -> tuple[tuple[int, frozenset], tuple[int, frozenset]]:
    """The two children of a conflict: (robot, constraint items) each."""
    if c.kind == "vertex":
        return (c.a, frozenset({("cell", c.cell, c.k)})), (c.b, frozenset({("cell", c.cell, c.k)}))
    if c.kind == "swap":
        return (c.a, frozenset({("move", c.other, c.cell, c.k)})), (c.b, frozenset({("move", c.cell, c.other, c.k)}))
    nbrs = problem.workspace.neighbours[c.cell]
    enter = frozenset(("move", x, c.cell, c.k) for x in nbrs)
    leave = frozenset(("move", c.cell, y, c.k) for y in nbrs)
    return (c.a, enter), (c.b, leave)


# -- per-robot tables under constraints --------------------------------------------------------
class Tables:
    """Each robot's least cost per atom set under a set of constraints, and the paths behind them."""

    def __init__(self, problem: Problem, h: int) -> None:
        self.problem = problem
        self.h = h
        shared, local = split_task(problem)
        self.model: Model = compile_problem(problem.replace(task=shared))
        m = self.model
        self.final_ok = [final_cells(problem, local[r]) if r in local else None for r in problem.robots]
        # bits a robot may set: team-level atoms and its own
        order = (*m.visit_atoms, *m.final_atoms)
        self.own = [sum(1 << i for i, a in enumerate(order) if a.robot is None or a.robot == r) for r in problem.robots]
        self.secret = set(problem.secret_index)
        # secret robots asked for more than the paper's notion run over the intruder's estimate
        self.strong = {j for j in self.secret if not plain_secret(problem, problem.robots[j])}
        self.tables: dict[tuple[int, frozenset], tuple[np.ndarray, np.ndarray]] = {}
        self.programs: OrderedDict[tuple[int, frozenset], ConstrainedDP] = OrderedDict()
        self.paths: dict[tuple[int, frozenset, int], tuple[list[int], list[int] | None]] = {}
        self.runs = 0

    def _program(self, j: int, cons: frozenset) -> ConstrainedDP:
        key = (j, cons)
        dp = self.programs.get(key)
        if dp is not None:
            self.programs.move_to_end(key)
            return dp
        cons_ = Constraints.of(cons)
        if j in self.strong:
            dp: ConstrainedDP | ConstrainedObserverDP = ConstrainedObserverDP(self.model, j, cons_)
        else:
            dp = ConstrainedDP(self.model, j, j in self.secret, cons_)
        dp.advance(2 * self.h)
        self.runs += 1
        self.programs[key] = dp
        if len(self.programs) > PROGRAM_CACHE:
            self.programs.popitem(last=False)
        return dp

    def table(self, j: int, cons: frozenset) -> tuple[np.ndarray, np.ndarray]:
        """(cost, end state) per atom set of robot j under ``cons``."""
        key = (j, cons)
        if key in self.tables:
            return self.tables[key]
        dp = self._program(j, cons)
        m, M = self.model, dp.M
        V = dp.V[: len(dp.index) * M]
        live = np.flatnonzero(m.inf > V)
        pairs = live // M
        keep = dp._end_ok(pairs)
        if self.final_ok[j] is not None:
            keep &= self.final_ok[j][dp.index.real[pairs]]
        live = live[keep]
        ent = dp._entries(live) & self.own[j]
        cost = np.full(dp.size, m.inf)
        vals = V[live].astype(float)
        np.minimum.at(cost, ent, vals)
        state = np.full(dp.size, -1, dtype=np.int64)
        hit = vals == cost[ent]
        state[ent[hit]] = live[hit]
        self.tables[key] = (cost, state)
        return cost, state

    def path(self, j: int, cons: frozenset, entry: int) -> tuple[list[int], list[int] | None]:
        key = (j, cons, entry)
        if key not in self.paths:
            state = int(self.table(j, cons)[1][entry])
            self.paths[key] = self._program(j, cons).path(2 * self.h, state)
        return self.paths[key]


# -- the high level ------------------------------------------------------------------------------
@dataclass(order=True)
class _Node:
    cost: float
    n_conflicts: int
    seq: int
    cons: tuple[frozenset, ...] = field(compare=False)
    source: list[tuple[frozenset, int]] = field(compare=False)  # per robot: the constraints and entry of its path
    paths: list[tuple[int, ...]] = field(compare=False)
    found: list[_Conflict] = field(compare=False)


class CBS:
    """Best-first search over constraint trees; see the module docstring."""

    def __init__(self, problem: Problem, h: int, options: SolveOptions) -> None:
        self.problem = problem
        self.h = h
        self.kinds = problem.collisions
        self.tables = Tables(problem, h)
        self.deadline = None if options.time_limit is None else time.perf_counter() + options.time_limit
        self.seq = itertools.count()
        self.expanded = 0

    def _node(self, cons: tuple[frozenset, ...]) -> _Node | None:
        tabs = [self.tables.table(j, c)[0] for j, c in enumerate(cons)]
        cost, entries = combine(tabs, self.tables.model.truth, self.tables.model.inf)
        if not np.isfinite(cost):
            return None
        paths = [tuple(self.tables.path(j, c, e)[0]) for j, (c, e) in enumerate(zip(cons, entries))]
        found = conflicts(paths, self.kinds)
        return _Node(cost, len(found), next(self.seq), cons, list(zip(cons, entries)), paths, found)

    def _choose(self, node: _Node) -> tuple[_Conflict, list[_Node | None]]:
        """The conflict to branch on, cardinal ones first, and its children."""
        best: tuple[int, _Conflict, list[_Node | None]] | None = None
        for c in node.found[:8]:  # the earliest few: a cardinal one among them is usually found
            kids = []
            for j, items in branches(c, self.problem):
                cons = list(node.cons)
                cons[j] = cons[j] | items
                kids.append(self._node(tuple(cons)))
            rises = sum(k is None or k.cost > node.cost + 1e-9 for k in kids)
            if best is None or rises > best[0]:
                best = (rises, c, kids)
            if rises == 2:
                break
        assert best is not None
        return best[1], best[2]

    def run(self) -> tuple[str, _Node | None, float]:
        """(status, conflict-free node or None, lower bound)."""
        root = self._node(tuple(frozenset() for _ in self.problem.robots))
        if root is None:
            return "infeasible", None, np.inf
        heap = [root]
        best: _Node | None = None  # the cheapest conflict-free node met, not yet proved optimal
        while heap:
            node = heapq.heappop(heap)
            if not node.found:
                return "optimal", node, node.cost
            if self.expanded >= NODE_LIMIT or (self.deadline is not None and time.perf_counter() > self.deadline):
                return ("feasible", best, node.cost) if best is not None else ("time_limit", None, node.cost)
            self.expanded += 1
            _, kids = self._choose(node)
            for k in kids:
                if k is not None and not k.found and (best is None or k.cost < best.cost):
                    best = k
            # bypass: a child as cheap as its parent with fewer conflicts lends the parent its plan, which
            # meets the parent's constraints at the parent's (least) cost; the parent is then searched again
            bypass = [
                k for k in kids if k is not None and k.cost <= node.cost + 1e-9 and k.n_conflicts < node.n_conflicts
            ]
            if bypass:
                k = min(bypass, key=lambda k: k.n_conflicts)
                heapq.heappush(
                    heap, _Node(node.cost, k.n_conflicts, next(self.seq), node.cons, k.source, k.paths, k.found)
                )
                continue
            for k in kids:
                if k is not None:
                    heapq.heappush(heap, k)
        return "infeasible", None, np.inf


def solve_cbs(problem: Problem, options: SolveOptions, name: str = "search", plain_first: bool = True) -> EngineResult:
    """Solve ``problem`` at its horizon with conflict-based search.

    Without robot-specific atoms the plain search runs first: when its
    optimal plan (conflicts ignored) happens to be conflict-free, it is
    optimal here too and no constraint tree is needed.
    """
    t0 = time.perf_counter()
    h = problem.horizon
    assert h is not None
    if plain_first and not problem.robot_atoms:
        plain = _plain(problem, name, t0)
        if plain is not None:
            return plain
    report_phase(options, f"search: conflict-based search over {2 * h} sub-steps")
    search = CBS(problem, h, options)
    build = time.perf_counter() - t0
    status, node, bound = search.run()
    elapsed = time.perf_counter() - t0 - build
    notes = (f"conflict-based search: {search.expanded} nodes expanded, {search.tables.runs} robot programs run",)
    gap = None
    if node is not None and status == "feasible" and np.isfinite(bound):
        gap = (node.cost - bound) / max(abs(node.cost), 1e-9)
    stats = SolveStats(
        engine=name,
        build_time=build,
        solve_time=elapsed,
        nodes=search.expanded,
        bound=None if not np.isfinite(bound) else float(bound),
        gap=0.0 if status == "optimal" else gap,
        notes=notes,
    )
    if node is None:
        return EngineResult(status, h, None, {}, None, stats, _reasons(search, status))
    twins = {}
    for j, (c, e) in enumerate(node.source):
        twin = search.tables.path(j, c, e)[1]
        if twin is not None:
            twins[j] = tuple(twin)
    return EngineResult(status, h, tuple(node.paths), twins, node.cost, stats)


def _plain(problem: Problem, name: str, t0: float) -> EngineResult | None:
    """The plain search's optimum when it has no conflict (or no plan at all), else None."""
    from .explain import explain
    from .solver import Solver

    h = problem.horizon
    solver = Solver(problem)
    cost, entries, tabs = solver.optimum(h)
    if not np.isfinite(cost):
        stats = SolveStats(engine=name, solve_time=time.perf_counter() - t0, states=solver.n_states())
        return EngineResult("infeasible", h, None, {}, None, stats, explain(problem, h, solver=solver))
    paths, twins = solver.plan(h, entries, tabs)
    if conflicts([tuple(p) for p in paths], problem.collisions, first_only=True):
        return None
    stats = SolveStats(
        engine=name,
        solve_time=time.perf_counter() - t0,
        bound=cost,
        gap=0.0,
        states=solver.n_states(),
        notes=("the plan without collision rules has no conflict",),
    )
    return EngineResult("optimal", h, paths, twins, cost, stats)


def _reasons(search: CBS, status: str) -> tuple[str, ...]:
    """Why there is no plan, in the user's terms."""
    if status != "infeasible":
        return ()
    problem, h = search.problem, search.h
    empty = frozenset()
    stuck = [
        r
        for j, r in enumerate(problem.robots)
        if search.tables.final_ok[j] is not None
        and not (search.tables.table(j, empty)[0] < search.tables.model.inf).any()
    ]
    if stuck:
        return tuple(f"{r} cannot end where the task asks within horizon {h}" for r in stuck)
    if search.expanded == 0 and not problem.robot_atoms:
        from .explain import explain

        reasons = explain(problem.replace(collisions=frozenset()), h)
        if reasons:
            return reasons
    if search.expanded:
        return (f"every plan within horizon {h} has two robots in conflict ({', '.join(sorted(problem.collisions))})",)
    return ()


def cbs_auto_horizon(problem: Problem, options: SolveOptions, name: str = "search") -> EngineResult:
    """``horizon: auto`` under collisions or robot-specific atoms.

    The least cost over all horizons with conflicts ignored (``c*``, from
    :func:`.horizon.search_auto_horizon`; 0 with robot-specific atoms) bounds
    every horizon from below. The scan runs conflict-based search at
    h = 1, 2, ... and stops at ``c*``, or once the cost stayed the same for
    two more horizons (a heuristic, said in the plan's notes).
    """
    from ...plan import Plan
    from .model import DEFAULT_MAX_HORIZON

    limit = problem.max_horizon or DEFAULT_MAX_HORIZON
    best: EngineResult | None = None
    best_cost = np.inf
    same = 0
    last: EngineResult | None = None
    loose = _loose(problem, options)
    if loose is not None and loose.paths is None:
        return loose  # no plan at any horizon even with conflicts ignored
    if loose is not None and not conflicts([tuple(p) for p in loose.paths], problem.collisions, first_only=True):
        return loose  # the least cost over all horizons, and conflict-free
    bound = 0.0 if loose is None else float(loose.cost)  # type: ignore[arg-type]
    why = f"stopped at max_horizon {limit}"
    for h in range(1, limit + 1):
        res = solve_cbs(problem.replace(horizon=h), options, name)
        if res.paths is None:
            if res.status != "infeasible":
                return res if best is None else best
            last = res
            continue
        cost = Plan.from_paths(problem.replace(horizon=h), h, res.paths, res.twins, status=res.status, engine=name).cost
        if cost < best_cost - 1e-9:
            best, best_cost, same = res, cost, 0
        else:
            same += 1
        if best_cost <= bound + 1e-9:
            why = f"cost {best_cost:g} equals the lower bound without conflicts and horizon"
            break
        if same >= 2:
            why = "the cost stayed the same for two horizons (a heuristic)"
            break
    if best is None:
        assert last is not None
        return last
    import dataclasses

    note = f"horizon auto: h = {best.horizon} ({why})"
    return dataclasses.replace(best, stats=dataclasses.replace(best.stats, notes=(*best.stats.notes, note)))


def _loose(problem: Problem, options: SolveOptions) -> EngineResult | None:
    """The plain search over all horizons with conflicts ignored (None with robot-specific atoms)."""
    if problem.robot_atoms:
        return None
    from .horizon import search_auto_horizon

    return search_auto_horizon(problem.replace(horizon=None, collisions=frozenset()), options)
