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
    """The engine ``auto`` stands for on this problem."""
    if engine != "auto":
        return engine
    return "paper-ilp"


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
    if res.paths is None:
        if res.status == "infeasible":
            raise InfeasibleError(
                f"no plan within horizon {problem.horizon}" + (f": {res.reasons[0]}" if res.reasons else ""),
                res.reasons,
            )
        raise LimitError(f"engine {eng.name} stopped ({res.stats.raw_status or res.status}) without a plan")
    plan = Plan.from_paths(
        problem, res.horizon, res.paths, res.twins, status=res.status, engine=eng.name, stats=res.stats
    )
    report = verify(problem, plan)
    if not report.ok:
        raise VerificationError(f"engine {eng.name} produced a plan the verifier rejects: {report.errors[0]}")
    return plan.with_report(report)


def _solve_auto_horizon(problem: Problem, eng, options: SolveOptions) -> Plan:
    """Smallest horizon with a plan (engines may offer a better rule)."""
    limit = problem.max_horizon or DEFAULT_MAX_HORIZON
    last: InfeasibleError | None = None
    for h in range(1, limit + 1):
        try:
            return _run(problem.replace(horizon=h), eng, options)
        except InfeasibleError as exc:
            last = exc
    raise InfeasibleError(f"no plan within horizon {limit}", last.reasons if last else ())


__all__ = ["Plan", "VerificationReport", "pick_engine", "solve", "verify"]
