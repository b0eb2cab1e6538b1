"""OR-Tools CP-SAT (optional extra ``opaqueplan[cpsat]``).

CP-SAT needs integer data: the models here have integer coefficients,
bounds are rounded inwards, objectives with at most a few decimals are scaled to integers,
and an unbounded integer column gets a large finite domain. Continuous
columns are refused.
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import SolverError
from ..milp import MILP
from .base import ERROR, INFEASIBLE, OPTIMAL, TIME_LIMIT, SolverBackend, SolverOptions, SolverResult, relative_gap

BIG = 10**9  # stands for an infinite column bound
OBJ_DECIMALS = 6

STATUS = {"OPTIMAL": OPTIMAL, "FEASIBLE": TIME_LIMIT, "INFEASIBLE": INFEASIBLE, "MODEL_INVALID": ERROR,
          "UNKNOWN": TIME_LIMIT}


def _integral(values: np.ndarray, what: str) -> np.ndarray:
    finite = values[np.isfinite(values)]
    if np.any(np.abs(finite - np.round(finite)) > 1e-9):
        raise SolverError(f"cpsat: {what} must be integers for CP-SAT (use --solver highs)")
    return values


class CpSatBackend(SolverBackend):
    name = "cpsat"
    module = "ortools.sat.python.cp_model"
    statuses = STATUS
    option_names = {"time_limit": "max_time_in_seconds", "mip_gap": "relative_gap_limit", "seed": "random_seed",
                    "verbose": "log_search_progress"}

    def parameters(self, options: SolverOptions) -> dict[str, object]:
        # CP-SAT's portfolio wants several workers; the number of cores is a fair default.
        return {"num_workers": int(options.threads) if options.threads else 2, **super().parameters(options)}

    def solve(self, milp: MILP, options: SolverOptions) -> SolverResult:
        from ortools.sat.python import cp_model

        if not milp.integrality.all():
            raise SolverError("cpsat: the model has continuous columns; CP-SAT handles integer models only")
        _integral(milp.A.data, "constraint coefficients")
        # With integer columns and coefficients every row value is an integer,
        # so fractional bounds round inwards without changing the model.
        row_lo, row_hi = np.ceil(milp.row_lower - 1e-9), np.floor(milp.row_upper + 1e-9)
        col_lo, col_hi = np.ceil(milp.col_lower - 1e-9), np.floor(milp.col_upper + 1e-9)
        scale = 1
        while scale < 10**OBJ_DECIMALS and np.any(np.abs(milp.c * scale - np.round(milp.c * scale)) > 1e-9):
            scale *= 10
        t0 = time.perf_counter()
        m = cp_model.CpModel()
        lo = np.where(np.isfinite(col_lo), col_lo, -BIG).astype(np.int64)
        hi = np.where(np.isfinite(col_hi), col_hi, BIG).astype(np.int64)
        xs = [m.new_int_var(int(a), int(b), f"x{j}") for j, (a, b) in enumerate(zip(lo, hi))]
        A = milp.A.tocsr()
        for i in range(milp.n_rows):
            s, e = A.indptr[i], A.indptr[i + 1]
            expr = sum(int(round(v)) * xs[j] for j, v in zip(A.indices[s:e], A.data[s:e]))
            rl, ru = row_lo[i], row_hi[i]
            m.add_linear_constraint(expr, int(rl) if np.isfinite(rl) else -BIG * len(xs),
                                    int(ru) if np.isfinite(ru) else BIG * len(xs))
        coef = np.round(milp.c * scale).astype(np.int64)
        nz = np.flatnonzero(coef)
        m.minimize(sum(int(coef[j]) * xs[j] for j in nz))
        if options.mip_start is not None:
            for j, v in enumerate(np.asarray(options.mip_start, dtype=float)):
                m.add_hint(xs[j], int(round(v)))
        solver = cp_model.CpSolver()
        prm = solver.parameters
        for key, value in self.parameters(options).items():
            setattr(prm, key, value)
        callback = None
        if options.progress is not None:
            report = options.progress
            offset = float(milp.offset)

            class Progress(cp_model.CpSolverSolutionCallback):
                def on_solution_callback(self) -> None:
                    inc = self.objective_value / scale + offset
                    bnd = self.best_objective_bound / scale + offset
                    report({"incumbent": inc, "bound": bnd, "gap": relative_gap(inc, bnd),
                            "time": self.wall_time, "nodes": None})

            callback = Progress()
        code = solver.solve(m, callback)
        raw = solver.status_name(code)
        has_x = code in (cp_model.OPTIMAL, cp_model.FEASIBLE)
        status = self.status(raw, has_x)
        x = np.array([solver.value(v) for v in xs], dtype=float) if has_x else None
        objective = float(solver.objective_value) / scale + float(milp.offset) if has_x else None
        bound = float(solver.best_objective_bound) / scale + float(milp.offset) if has_x or code == 0 else None
        return SolverResult(
            status=status, raw_status=raw, x=x, objective=objective, bound=bound,
            gap=relative_gap(objective, bound) if has_x else None, time=time.perf_counter() - t0,
            nodes=int(solver.num_branches),
        )
