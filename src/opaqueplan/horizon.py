"""Automatic horizon: the least cost over all horizons, found at the smallest horizon that reaches it.

The optimal cost ``c(h)`` never rises with h (a robot may wait). The
search engine's per-robot programs are built sub-step by sub-step and do
not depend on h, so every horizon is answered in turn by extending them and
re-running the (cheap) combination. The scan starts at h = 1 and stops at
the first h where one of these holds:

* **lower bound reached**: ``c(h)`` equals the optimum of the relaxation
  without secrecy and without horizon (each robot's shortest paths to
  every atom set), which no horizon can beat;
* **stationary**: no robot's state cost fell in the last two sub-steps.
  The dynamics repeat with period two sub-steps and waiting is free, so the
  costs of every state -- hence every table and ``c(h')`` for all h' >= h --
  stay as they are: no larger horizon can help (and if there is still no
  plan, there is none at any horizon);
* the limit ``max_horizon`` (default 64) is reached; the plan then says so.

The plan reports the smallest h at which the final cost was first reached.

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> from opaqueplan.engines import SolveOptions
>>> res = search_auto_horizon(paper_problem(secret=("r1",)).replace(horizon=None), SolveOptions())
>>> res.horizon, res.cost
(4, 6.0)
"""

from __future__ import annotations

import time

import numpy as np

from .engines.base import EngineResult, SolveOptions
from .explain import DEFAULT_MAX_HORIZON
from .plan import SolveStats
from .problem import Problem


def relaxed_bound(solver) -> float:
    """Optimum without secrecy and without horizon: a lower bound for every horizon."""
    from .engines.search import RobotDP, combine

    model = solver.model
    shared: dict[int, RobotDP] = {}
    tables = []
    for j, s in enumerate(solver.problem.starts):
        if s not in shared:
            dp = RobotDP(model, j, False)
            while not dp.stationary:
                dp.step()
            shared[s] = dp
        tables.append(shared[s].table()[0])
    cost, _ = combine(tables, model.truth, model.inf)
    return cost


def search_auto_horizon(problem: Problem, options: SolveOptions, name: str = "search") -> EngineResult:
    """Solve ``problem`` (horizon None) with the search engine over all horizons; see the module doc."""
    from .engines.search import Solver
    from .explain import explain

    t0 = time.perf_counter()
    solver = Solver(problem)
    build = time.perf_counter() - t0
    limit = problem.max_horizon or DEFAULT_MAX_HORIZON
    bound = relaxed_bound(solver)
    best: tuple[float, int, list[int], list] | None = None
    why = ""
    h = 0
    while h < limit:
        h += 1
        cost, entries, tabs = solver.optimum(h)
        if np.isfinite(cost) and (best is None or cost < best[0] - 1e-9):
            best = (cost, h, entries, tabs)
        if best is not None and best[0] <= bound + 1e-9:
            why = f"cost {best[0]:g} equals the lower bound without secrecy and horizon"
            break
        if solver.stationary:
            why = f"no state cost can fall after horizon {h}"
            break
    else:
        why = f"stopped at max_horizon {limit}; a larger horizon might cost less"
    elapsed = time.perf_counter() - t0 - build
    if best is None:
        h_used = h
        reasons = explain(problem, h, solver=solver, max_horizon=limit)
        if solver.stationary:
            reasons = tuple(r for r in reasons) or ("no horizon gives a plan",)
        stats = SolveStats(engine=name, build_time=build, solve_time=elapsed, states=solver.n_states(),
                           notes=(f"horizon auto: scanned 1..{h}; {why}",))
        return EngineResult("infeasible", h_used, None, {}, None, stats, reasons)
    cost, hb, entries, tabs = best
    paths, twins = solver.plan(hb, entries, tabs)
    stats = SolveStats(
        engine=name, build_time=build, solve_time=time.perf_counter() - t0 - build, bound=max(bound, 0.0),
        states=solver.n_states(), notes=(f"horizon auto: h = {hb} (scanned 1..{h}; {why})",),
    )
    return EngineResult("optimal", hb, paths, twins, cost, stats)
