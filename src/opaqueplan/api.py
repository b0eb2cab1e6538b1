"""The Python API: solve a problem with an engine, verify every plan.

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> plan = solve(paper_problem(secret=("r1",)), engine="paper-ilp")
>>> plan.cost, plan.robot("r1").intruder_estimate
(6.0, ('s6', 's14'))
"""

from __future__ import annotations

from .engines import SolveOptions, check_support, get_engine
from .engines.base import report_phase
from .errors import EngineError, InfeasibleError, LimitError, VerificationError
from .plan import Plan
from .problem import Problem
from .secrecy import STRONG_ENGINES, is_plain, require_engine
from .verify import VerificationReport, verify


def pick_engine(problem: Problem, engine: str) -> str:
    """The engine ``auto`` stands for on this problem.

    ``search`` when its state space is small enough (see
    :func:`opaqueplan.engines.search.estimate_states`), else the compact ILP.
    """
    if engine != "auto":
        return engine
    if not is_plain(problem) and STRONG_ENGINES:
        return "search" if "search" in STRONG_ENGINES else STRONG_ENGINES[0]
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
    price: bool = True,
    **option_values,
) -> Plan:
    """Find a plan of least total cost; it has passed the verifier.

    With secret robots and ``price`` the plan also gives the least cost of
    the same task without secrecy (``plan.plain_cost``, one more solve by
    ``search`` when the problem fits it, else a note in ``plan.plain_note``).

    With no horizon (``horizon: auto``) the engine finds the least cost over
    all horizons (see :mod:`opaqueplan.engines.search.horizon`).

    Raises :class:`InfeasibleError` when there is provably no plan,
    :class:`LimitError` when a limit stopped the search without one, and
    :class:`VerificationError` if an engine's plan fails the verifier.
    """
    options = options or SolveOptions(**option_values)
    if horizon is not None:
        problem = problem.replace(horizon=horizon)
    name = pick_engine(problem, engine)
    require_engine(problem, name)
    eng = get_engine(name)
    check_support(problem, eng)
    plan = _run(problem, eng, options)
    return with_price(problem, plan, options) if price and problem.secret else plan


def with_price(problem: Problem, plan: Plan, options: SolveOptions) -> Plan:
    """``plan`` with the least cost of the same task without secrecy, the price of the guarantee."""
    from dataclasses import replace

    from .engines.search import fits

    open_problem = problem.replace(secret=())
    if not fits(open_problem):
        return replace(plan, plain_note="cost without secrecy: not computed (too large for the search engine)")
    try:
        # the same horizon as the plan's (a fixed one, or the one horizon: auto chose)
        best = solve(open_problem.replace(horizon=plan.horizon), "search", options=options, price=False)
    except (InfeasibleError, LimitError, EngineError) as exc:
        return replace(plan, plain_note=f"cost without secrecy: not computed ({exc})")
    return replace(plan, plain_cost=best.cost)


def _run(problem: Problem, eng, options: SolveOptions) -> Plan:
    try:
        res = eng.solve(problem, options)
        if res.paths is not None:
            report_phase(options, "verifying the plan")
            plan = Plan.from_paths(
                problem, res.horizon, res.paths, res.twins, status=res.status, engine=eng.name, stats=res.stats
            )
            report = verify(problem, plan)
    finally:
        report_phase(options, None)  # the run is over: no phase left to announce
    if res.paths is None:
        if res.status == "infeasible":
            from .engines.search.explain import explain_infeasible

            reasons = tuple(res.reasons) or explain_infeasible(problem, res.horizon)
            fixed = problem.horizon is not None
            where = f"within horizon {res.horizon}" if fixed else f"at any horizon up to {res.horizon}"
            raise InfeasibleError(f"no plan {where}" + (f": {'; '.join(reasons)}" if reasons else ""), reasons)
        raise LimitError(f"engine {eng.name} stopped ({res.stats.raw_status or res.status}) without a plan")
    if not report.ok:
        raise VerificationError(f"engine {eng.name} produced a plan the verifier rejects: {report.errors[0]}")
    return plan.with_report(report)


__all__ = ["Plan", "VerificationReport", "pick_engine", "solve", "verify"]
