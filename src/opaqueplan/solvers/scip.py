"""SCIP through PySCIPOpt (optional extra ``opaqueplan[scip]``)."""

from __future__ import annotations

import time

import numpy as np

from ..errors import SolverError
from ..milp import MILP
from .base import (
    ERROR,
    FEASIBLE,
    INFEASIBLE,
    OPTIMAL,
    TIME_LIMIT,
    SolverBackend,
    SolverOptions,
    SolverResult,
    relative_gap,
)

STATUS = {
    "optimal": OPTIMAL,
    "infeasible": INFEASIBLE,
    "inforunbd": INFEASIBLE,
    "unbounded": ERROR,
    "timelimit": TIME_LIMIT,
    "nodelimit": TIME_LIMIT,
    "totalnodelimit": TIME_LIMIT,
    "stallnodelimit": TIME_LIMIT,
    "gaplimit": FEASIBLE,
    "sollimit": TIME_LIMIT,
    "bestsollimit": TIME_LIMIT,
    "userinterrupt": TIME_LIMIT,
    "memlimit": ERROR,
}


class ScipBackend(SolverBackend):
    name = "scip"
    module = "pyscipopt"
    statuses = STATUS
    option_names = {"time_limit": "limits/time", "mip_gap": "limits/gap", "seed": "randomization/randomseedshift"}

    def solve(self, milp: MILP, options: SolverOptions) -> SolverResult:
        import pyscipopt as ps

        t0 = time.perf_counter()
        m = ps.Model()
        if not options.verbose:
            m.hideOutput()
        for key, value in self.parameters(options).items():
            m.setParam(key, value)
        inf = m.infinity()
        bound = lambda v: v if np.isfinite(v) else (inf if v > 0 else -inf)  # noqa: E731
        xs = [
            m.addVar(lb=bound(lo) if np.isfinite(lo) else None, ub=bound(hi) if np.isfinite(hi) else None,
                     obj=float(c), vtype="I" if integer else "C")
            for lo, hi, c, integer in zip(milp.col_lower, milp.col_upper, milp.c, milp.integrality)
        ]
        A = milp.A.tocsr()
        for i in range(milp.n_rows):
            cols, vals = A.indices[A.indptr[i]:A.indptr[i + 1]], A.data[A.indptr[i]:A.indptr[i + 1]]
            expr = ps.quicksum(float(v) * xs[j] for j, v in zip(cols, vals))
            lo, hi = milp.row_lower[i], milp.row_upper[i]
            m.addCons(_ranged(expr, lo, hi))
        if milp.offset:
            m.addObjoffset(float(milp.offset))
        if options.mip_start is not None:
            sol = m.createSol()
            for j, v in enumerate(np.asarray(options.mip_start, dtype=float)):
                m.setSolVal(sol, xs[j], float(v))
            m.addSol(sol, free=True)
        if options.progress is not None:
            m.includeEventhdlr(_Progress(options.progress), "opaqueplan-progress", "reports new incumbents")
        try:
            m.optimize()
        except Exception as exc:  # PySCIPOpt raises plain exceptions
            raise SolverError(f"scip: {exc}") from None
        raw = m.getStatus()
        has_x = m.getNSols() > 0
        status = self.status(raw, has_x)
        x = None
        objective = None
        if has_x:
            best = m.getBestSol()
            x = np.array([m.getSolVal(best, v) for v in xs], dtype=float)
            objective = float(m.getSolObjVal(best))
        dual = float(m.getDualbound()) if status != INFEASIBLE else None
        return SolverResult(
            status=status, raw_status=raw, x=x, objective=objective, bound=dual,
            gap=relative_gap(objective, dual) if has_x else None, time=time.perf_counter() - t0,
            nodes=int(m.getNNodes()),
        )


def _ranged(expr, lo: float, hi: float):
    if lo == hi:
        return expr == float(lo)
    if np.isfinite(lo) and np.isfinite(hi):
        return (float(lo) <= expr) <= float(hi)
    if np.isfinite(hi):
        return expr <= float(hi)
    return expr >= float(lo)


def _progress_handler():
    import pyscipopt as ps

    class Progress(ps.Eventhdlr):
        """Reports each new best solution."""

        def __init__(self, report) -> None:
            self.report = report

        def eventinit(self) -> None:
            self.model.catchEvent(ps.SCIP_EVENTTYPE.BESTSOLFOUND, self)

        def eventexec(self, event) -> None:
            inc = float(self.model.getSolObjVal(self.model.getBestSol()))
            bnd = float(self.model.getDualbound())
            self.report({"incumbent": inc, "bound": bnd, "gap": relative_gap(inc, bnd),
                         "time": float(self.model.getSolvingTime()), "nodes": int(self.model.getNNodes())})

    return Progress


def _Progress(report):  # noqa: N802 - builds the handler class lazily (pyscipopt is optional)
    return _progress_handler()(report)
