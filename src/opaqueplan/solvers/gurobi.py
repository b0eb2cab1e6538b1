"""Gurobi through gurobipy (optional extra ``opaqueplan[gurobi]``).

The pip build of gurobipy carries a size-limited licence (2,000 variables
and 2,000 linear constraints); a bigger model is refused up front with a
message saying so, instead of failing deep inside the solver.
"""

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
    split_rows,
)

# The restricted licence that ships with the pip package.
SIZE_LIMIT_VARS = 2000
SIZE_LIMIT_ROWS = 2000

STATUS = {  # GRB.Status code -> (name, project status)
    2: ("OPTIMAL", OPTIMAL),
    3: ("INFEASIBLE", INFEASIBLE),
    4: ("INF_OR_UNBD", INFEASIBLE),
    5: ("UNBOUNDED", ERROR),
    7: ("ITERATION_LIMIT", TIME_LIMIT),
    8: ("NODE_LIMIT", TIME_LIMIT),
    9: ("TIME_LIMIT", TIME_LIMIT),
    10: ("SOLUTION_LIMIT", TIME_LIMIT),
    11: ("INTERRUPTED", TIME_LIMIT),
    13: ("SUBOPTIMAL", FEASIBLE),
}


class GurobiBackend(SolverBackend):
    name = "gurobi"
    module = "gurobipy"
    statuses = dict(STATUS.values())
    # the output flag goes to the environment, before it starts
    option_names = {"time_limit": "TimeLimit", "threads": "Threads", "mip_gap": "MIPGap", "seed": "Seed"}

    def solve(self, milp: MILP, options: SolverOptions) -> SolverResult:
        import gurobipy as gp
        from gurobipy import GRB

        rows = split_rows(milp)
        n_rows = sum(A.shape[0] for A, _ in rows.values())
        too_big = SolverError(
            f"gurobi: the model has {milp.n_cols} variables and {n_rows} constraints; the size-limited "
            f"licence of the pip package allows {SIZE_LIMIT_VARS} and {SIZE_LIMIT_ROWS} "
            "(use --solver highs, or install a full Gurobi licence)"
        )
        t0 = time.perf_counter()
        try:
            env = gp.Env(empty=True)
            env.setParam("OutputFlag", int(bool(options.verbose)))
            env.start()
            m = gp.Model(env=env)
            for key, value in self.parameters(options).items():
                m.setParam(key, value)
            vtype = np.where(milp.integrality, GRB.INTEGER, GRB.CONTINUOUS)
            x = m.addMVar(milp.n_cols, lb=milp.col_lower, ub=milp.col_upper, obj=milp.c, vtype=vtype)
            m.ObjCon = float(milp.offset)
            for sense, (A, rhs) in rows.items():
                if A.shape[0]:
                    m.addMConstr(A, x, {"=": GRB.EQUAL, "<": GRB.LESS_EQUAL, ">": GRB.GREATER_EQUAL}[sense], rhs)
            if options.mip_start is not None:
                x.Start = np.asarray(options.mip_start, dtype=float)
            callback = None
            if options.progress is not None:
                report = options.progress

                def callback(model, where):  # noqa: ANN001 - gurobipy's signature
                    if where == GRB.Callback.MIPSOL:
                        inc = model.cbGet(GRB.Callback.MIPSOL_OBJBST)
                        bnd = model.cbGet(GRB.Callback.MIPSOL_OBJBND)
                        gap = abs(inc - bnd) / max(abs(inc), 1e-9)
                        report({"incumbent": inc, "bound": bnd, "gap": gap, "time": model.cbGet(GRB.Callback.RUNTIME),
                                "nodes": int(model.cbGet(GRB.Callback.MIPSOL_NODCNT))})

            m.optimize(callback)
        except gp.GurobiError as exc:
            # 10010: "Model too large for size-limited license"
            if getattr(exc, "errno", None) == 10010 or "size-limited" in str(exc):
                raise too_big from None
            raise SolverError(f"gurobi: {exc}") from None
        raw = STATUS[m.Status][0] if m.Status in STATUS else f"status {m.Status}"
        has_x = m.SolCount > 0
        status = self.status(raw, has_x)
        sol = np.asarray(x.X, dtype=float) if has_x else None
        mip = bool(milp.integrality.any())
        bound = float(m.ObjBound) if mip and m.Status != 3 else None
        gap = float(m.MIPGap) if has_x and mip else (0.0 if has_x else None)
        result = SolverResult(
            status=status, raw_status=raw, x=sol, objective=float(m.ObjVal) if has_x else None, bound=bound,
            gap=gap, time=time.perf_counter() - t0, nodes=int(m.NodeCount) if mip else None,
        )
        m.dispose()
        env.dispose()
        return result
