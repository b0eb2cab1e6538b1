"""Automatic horizon: the least cost over all horizons, found at the smallest horizon that reaches it.

The optimal cost ``c(h)`` never rises with h (a robot may wait). The
search engine's per-robot programs are built sub-step by sub-step and do
not depend on h, so every horizon is answered in turn by extending them and
re-running the (cheap) combination. The scan starts at h = 1 and stops at
the first h where one of these holds:

* **lower bound reached**: ``c(h)`` equals the optimum of the relaxation
  without secrecy and without horizon (each robot's shortest paths to
  every atom set), which no horizon can beat;
* **no later improvement possible**: a state's cost can only fall through
  edges out of the *frontier* (the states whose cost fell in the last two
  sub-steps; the dynamics repeat every two sub-steps and waiting is free),
  so every cost set later is at least the frontier's least cost -- and its
  visit atoms contain the frontier state's. Each robot's table at any
  later horizon is therefore bounded below by ``min(table now, least
  frontier cost over states with a sub-mask)``; when the combination of
  these bounds is not below ``c(h)``, no larger horizon costs less (and if
  it is infinite, there is no plan at any horizon). An empty frontier
  (every cost stationary) is the special case where the bound is the
  table itself;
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

    problem = solver.problem
    starts = list(dict.fromkeys(problem.starts))
    dp = RobotDP(solver.model, list(range(len(starts))), False, starts=starts)
    while not dp.stationary:
        dp.step()
    tables = [dp.table(starts.index(s))[0] for s in problem.starts]
    cost, _ = combine(tables, solver.model.truth, solver.model.inf)
    return cost


def search_auto_horizon(problem: Problem, options: SolveOptions, name: str = "search") -> EngineResult:
    """Solve ``problem`` (horizon None) with the search engine over all horizons; see the module doc."""
    from .engines.search import Solver, combine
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
        later, _ = combine(solver.future_bounds(), solver.model.truth, np.inf)
        if best is None and not np.isfinite(later):
            why = f"no plan can appear after horizon {h}"
            break
        if best is not None and later >= best[0] - 1e-9:
            why = f"no larger horizon can cost less than {later:g}"
            break
    else:
        why = f"stopped at max_horizon {limit}; a larger horizon might cost less"
    elapsed = time.perf_counter() - t0 - build
    if best is None:
        h_used = h
        reasons = explain(problem, h, solver=solver, max_horizon=limit)
        reasons = reasons or ("no horizon gives a plan",)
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
