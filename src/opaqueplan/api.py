"""The Python API: solve a problem with an engine, verify every plan.

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> plan = solve(paper_problem(secret=("r1",)), engine="paper-ilp")
>>> plan.cost, plan.robot("r1").intruder_estimate
(6.0, ('s6', 's14'))
"""

from __future__ import annotations

from .engines import SolveOptions, get_engine
from .errors import InfeasibleError, LimitError, VerificationError
from .plan import Plan
from .problem import Problem
from .verify import VerificationReport, verify

DEFAULT_MAX_HORIZON = 64


def pick_engine(problem: Problem, engine: str) -> str:
    """The engine ``auto`` stands for on this problem.

    ``search`` when its state space is small enough (see
    :func:`opaqueplan.engines.search.estimate_states`), else the compact ILP.
    """
    if engine != "auto":
        return engine
    from .engines import ENGINES
    from .engines.search import fits

    if fits(problem):
        return "search"
    return "ilp" if "ilp" in ENGINES else "paper-ilp"


def solve(
    problem: Problem,
    engine: str = "auto",
    *,
    horizon: int | None = None,
    options: SolveOptions | None = None,
    **option_values,
) -> Plan:
    """Find a plan of least total cost; it has passed the verifier.

    Raises :class:`InfeasibleError` when there is provably no plan,
    :class:`LimitError` when a limit stopped the search without one, and
    :class:`VerificationError` if an engine's plan fails the verifier.
    """
    options = options or SolveOptions(**option_values)
    if horizon is not None:
        problem = problem.replace(horizon=horizon)
    name = pick_engine(problem, engine)
    eng = get_engine(name)
    if problem.horizon is None:
        return _solve_auto_horizon(problem, eng, options)
    return _run(problem, eng, options)


def _run(problem: Problem, eng, options: SolveOptions) -> Plan:
    res = eng.solve(problem, options)
    return _finish(problem, eng, res)


def _finish(problem: Problem, eng, res) -> Plan:
    """Turn an engine result into a verified plan, or raise the matching error."""
    if res.paths is None:
        if res.status == "infeasible":
            reasons = tuple(res.reasons) or _explain(problem, res.horizon)
            fixed = problem.horizon is not None
            where = f"within horizon {res.horizon}" if fixed else f"at any horizon up to {res.horizon}"
            raise InfeasibleError(f"no plan {where}" + (f": {'; '.join(reasons)}" if reasons else ""), reasons)
        raise LimitError(f"engine {eng.name} stopped ({res.stats.raw_status or res.status}) without a plan")
    plan = Plan.from_paths(
        problem, res.horizon, res.paths, res.twins, status=res.status, engine=eng.name, stats=res.stats
    )
    report = verify(problem, plan)
    if not report.ok:
        raise VerificationError(f"engine {eng.name} produced a plan the verifier rejects: {report.errors[0]}")
    return plan.with_report(report)


def _explain(problem: Problem, h: int) -> tuple[str, ...]:
    """Reasons for an infeasible result of an engine that gives none (empty if too large to tell)."""
    from .engines.search import fits
    from .explain import explain

    return explain(problem, h) if fits(problem) else ()


def _solve_auto_horizon(problem: Problem, eng, options: SolveOptions) -> Plan:
    """Least cost over all horizons, at the smallest horizon reaching it (see :mod:`opaqueplan.horizon`).

    The search engine scans the horizons itself. For another engine the
    horizon is the one the search engine proves best, when the problem fits
    it; otherwise the horizons are scanned from 1 and the scan stops once a
    plan exists and the cost stayed the same for two more horizons (a
    heuristic, said in the plan's notes).
    """
    from dataclasses import replace as dc_replace

    from .engines.search import fits

    if hasattr(eng, "solve_auto"):
        return _finish(problem, eng, eng.solve_auto(problem, options))
    if fits(problem):
        from .horizon import search_auto_horizon

        probe = search_auto_horizon(problem, options)
        if probe.paths is None:
            return _finish(problem, eng, probe)
        plan = _run(problem.replace(horizon=probe.horizon), eng, options)
        note = f"horizon auto: h = {probe.horizon} chosen by the search engine"
        return dc_replace(plan, stats=dc_replace(plan.stats, notes=(*plan.stats.notes, note))) if plan.stats else plan
    limit = problem.max_horizon or DEFAULT_MAX_HORIZON
    best: Plan | None = None
    same = 0
    last: InfeasibleError | None = None
    for h in range(1, limit + 1):
        try:
            plan = _run(problem.replace(horizon=h), eng, options)
        except InfeasibleError as exc:
            last = exc
            if best is None:
                continue
            raise
        if best is None or plan.cost < best.cost - 1e-9:
            best, same = plan, 0
        else:
            same += 1
            if same >= 2:
                break
    if best is None:
        raise InfeasibleError(f"no plan at any horizon up to {limit}", last.reasons if last else ())
    note = f"horizon auto: h = {best.horizon}; the scan stopped when the cost stayed the same for two horizons"
    return dc_replace(best, stats=dc_replace(best.stats, notes=(*best.stats.notes, note))) if best.stats else best


__all__ = ["Plan", "VerificationReport", "pick_engine", "solve", "verify"]
