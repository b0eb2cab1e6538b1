"""HiGHS through highspy: the default backend, always installed."""

from __future__ import annotations

import os
import re
import sys
import threading
import time
from collections.abc import Sequence

import numpy as np

from .. import limits
from ..errors import SolverError
from ..milp import MILP
from .base import ERROR, INFEASIBLE, OPTIMAL, TIME_LIMIT, SolverBackend, SolverOptions, SolverResult, relative_gap

# HighsModelStatus name -> project status; "time_limit" becomes "feasible"
# below when an incumbent exists (a time limit with a solution is a result).
STATUS = {
    "kOptimal": OPTIMAL,
    "kInfeasible": INFEASIBLE,
    "kUnboundedOrInfeasible": INFEASIBLE,
    "kTimeLimit": TIME_LIMIT,
    "kIterationLimit": TIME_LIMIT,
    "kSolutionLimit": TIME_LIMIT,
    "kInterrupt": TIME_LIMIT,
    "kHighsInterrupt": TIME_LIMIT,
    "kObjectiveBound": TIME_LIMIT,
    "kObjectiveTarget": TIME_LIMIT,
    "kMemoryLimit": ERROR,
    "kUnbounded": ERROR,
    "kModelEmpty": OPTIMAL,
}


def new_highs():
    """A ``highspy.Highs`` without the banner its constructor prints to stdout."""
    import highspy

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return h


def _report_progress(h, report) -> None:
    """Call ``report`` on every new incumbent and whenever the dual bound moves."""
    last: dict[str, float] = {}

    def emit(event) -> None:
        out = event.data_out
        incumbent = float(out.mip_primal_bound) if np.isfinite(out.mip_primal_bound) else None
        bound = float(out.mip_dual_bound) if np.isfinite(out.mip_dual_bound) else None
        if last.get("incumbent") == incumbent and last.get("bound") == bound:
            return
        last.update(incumbent=incumbent, bound=bound)
        gap = float(out.mip_gap) if incumbent is not None and np.isfinite(out.mip_gap) else None
        report({"incumbent": incumbent, "bound": bound, "gap": gap, "time": float(out.running_time),
                "nodes": int(out.mip_node_count)})

    h.cbMipImprovingSolution.subscribe(emit)
    h.cbMipInterrupt.subscribe(emit)  # polled often during the search: bound changes show here


def _stop_when_told(event) -> None:
    """HiGHS's interrupt callbacks: stop at once when the run's clock says so (Ctrl-C, SIGTERM, time limit)."""
    if limits.expired():
        event.data_in.user_interrupt = True


#: Seconds HiGHS gets to answer a signal before the run stops without it (presolve has no callbacks).
ANSWER_WAIT = 0.5


def run(h) -> None:
    """``h.run()`` polled by the run's clock: HiGHS stops within one callback of a signal or the time limit.

    In the main thread HiGHS runs in a worker thread (it releases the GIL),
    so that signals are seen at once; if HiGHS does not answer them within
    :data:`ANSWER_WAIT` s (its presolve polls nothing), the run raises
    :class:`~opaqueplan.limits.Interrupted` (or :class:`~opaqueplan.limits.TimeUp`
    after the grace period) and leaves the worker to the process's exit.
    """
    clock = limits.current()
    if clock is None:
        h.run()
        return
    for cb in (h.cbMipInterrupt, h.cbSimplexInterrupt, h.cbIpmInterrupt):
        cb.subscribe(_stop_when_told)
    if threading.current_thread() is not threading.main_thread():
        with limits.polled():
            h.run()
        return
    done = threading.Event()
    failed: list[BaseException] = []

    def work() -> None:
        try:
            h.run()
        except BaseException as exc:  # handed to the caller below
            failed.append(exc)
        finally:
            done.set()

    with limits.polled():
        threading.Thread(target=work, name="highs", daemon=True).start()
        told = None
        while not done.wait(0.05):
            if not clock.expired():
                continue
            told = told or time.monotonic()
            wait = ANSWER_WAIT if clock.interrupted else 0.5 * limits.grace_period(clock.time_limit or 0.0)
            if time.monotonic() - told > wait:
                limits.abandon("highs")
                if clock.interrupted:
                    raise limits.Interrupted(clock.signal_name)
                raise limits.TimeUp()
    if failed:
        raise failed[0]


class HighsBackend(SolverBackend):
    name = "highs"
    module = "highspy"
    statuses = STATUS
    option_names = {"verbose": "output_flag", "time_limit": "time_limit", "threads": "threads",
                    "mip_gap": "mip_rel_gap", "seed": "random_seed"}

    def make(self, milp: MILP, options: SolverOptions):
        """A ``highspy.Highs`` object with the model and options passed in."""
        import highspy

        h = new_highs()
        for key, value in self.parameters(options).items():
            if h.setOptionValue(key, value) != highspy.HighsStatus.kOk:
                raise SolverError(f"highs: cannot set option {key!r} to {value!r}")
        A = milp.A.tocsc()
        # The flat passModel overload is far faster than building highspy expressions.
        status = h.passModel(
            milp.n_cols,
            milp.n_rows,
            int(A.nnz),
            1,  # MatrixFormat::kColwise
            1,  # ObjSense::kMinimize
            float(milp.offset),
            np.ascontiguousarray(milp.c, dtype=np.float64),
            np.ascontiguousarray(milp.col_lower, dtype=np.float64),
            np.ascontiguousarray(milp.col_upper, dtype=np.float64),
            np.ascontiguousarray(milp.row_lower, dtype=np.float64),
            np.ascontiguousarray(milp.row_upper, dtype=np.float64),
            A.indptr.astype(np.int32),
            A.indices.astype(np.int32),
            A.data.astype(np.float64),
            milp.integrality.astype(np.int32),
        )
        if status != highspy.HighsStatus.kOk:
            raise SolverError(f"highs: the model was refused ({status.name})")
        if options.mip_start is not None:
            # A sparse start: HiGHS completes and checks it, so only the nonzeros are passed.
            start = np.asarray(options.mip_start, dtype=float)
            nz = np.flatnonzero(start).astype(np.int32)
            h.setSolution(len(nz), nz, start[nz])
        if options.progress is not None:
            _report_progress(h, options.progress)
        return h

    def solve(self, milp: MILP, options: SolverOptions) -> SolverResult:
        t0 = time.perf_counter()
        h = self.make(milp, options)
        run(h)
        elapsed = time.perf_counter() - t0
        raw = h.getModelStatus().name
        info = h.getInfo()
        has_x = info.primal_solution_status == 2  # kSolutionStatusFeasible
        x = np.asarray(h.getSolution().col_value, dtype=float) if has_x else None
        status = self.status(raw, x is not None)
        if status == OPTIMAL and x is None and milp.n_cols:
            status = ERROR
        mip = bool(milp.integrality.any())
        gap = float(info.mip_gap) if mip and x is not None else (0.0 if x is not None else None)
        bound = float(info.mip_dual_bound) if mip else (float(info.objective_function_value) if x is not None else None)
        objective = float(milp.c @ x + milp.offset) if x is not None else None
        if objective is not None and bound is not None and abs(objective - info.objective_function_value) > 1e-6 * max(
            1.0, abs(objective)
        ):
            # Given a MIP start, HiGHS 1.16 can drop a constant of its presolved objective (seen with the
            # aggregator and parallel-column reductions): its objective and bound are then off by the same
            # constant. The solution itself is right, so the objective is recomputed and the bound shifted.
            bound += objective - float(info.objective_function_value)
            gap = relative_gap(objective, bound)
        return SolverResult(
            status=status,
            raw_status=raw,
            x=x,
            objective=objective,
            bound=bound,
            gap=gap,
            time=elapsed,
            nodes=int(info.mip_node_count) if mip else None,
        )

    def write(self, milp: MILP, path: str, name: str = "") -> None:
        """Write the model as MPS or LP (by the file's extension), named ``name`` (MPS's NAME field).

        Row and column names are made plain (letters, digits, ``_ . - [ ]``) and unique, so any
        MPS reader takes them.
        """
        h = self.make(milp, SolverOptions())
        if name:
            lp = h.getLp()
            lp.model_name_ = clean_names([name])[0]
            h.passModel(lp)
        # Names make the file readable; HiGHS would write c0, r0, ... otherwise.
        for j, col in enumerate(clean_names(milp.col_names)):
            h.passColName(j, col)
        for i, row in enumerate(clean_names(milp.row_names)):
            h.passRowName(i, row)
        h.writeModel(path)


def clean_names(names: Sequence[str]) -> list[str]:
    """Names fit for MPS and LP files: other characters become ``_``; repeats get ``_2``, ``_3``, ...

    >>> clean_names(["start_('merged',)_15", "task_visit(P1)_or_visit(P3)", "x", "x"])
    ['start_merged_15', 'task_visit_P1_or_visit_P3', 'x', 'x_2']
    """
    out: list[str] = []
    seen: dict[str, int] = {}
    for raw in names:
        name = re.sub(r"[^A-Za-z0-9_.\[\]-]+", "_", raw).strip("_") or "n"
        name = re.sub(r"_{2,}", "_", name)
        if name in seen:
            seen[name] += 1
            while f"{name}_{seen[name]}" in seen:
                seen[name] += 1
            name = f"{name}_{seen[name]}"
        seen.setdefault(name, 1)
        out.append(name)
    return out


def relax(milp: MILP, time_limit: float | None = None, params: dict | None = None
          ) -> tuple[str, float | None, np.ndarray | None]:
    """The LP relaxation of ``milp``: (raw status, lower bound, reduced costs ``c - A^T y``), or Nones.

    The bound is the dual objective of HiGHS's row duals ``y`` after
    dropping any of the wrong sign (within tolerances they may occur): by
    weak duality it bounds every solution whatever the solver's tolerances,
    and ``c @ x - bound`` splits into one term >= 0 per row and per column
    (``|rc_j|`` times the column's distance from the bound ``rc_j`` points
    to), which is what reduced-cost arguments need.

    >>> from opaqueplan.engines.ilp import build
    >>> from opaqueplan.examples import paper_problem
    >>> milp = build(paper_problem(secret=("r1",)))
    >>> status, value, rc = relax(milp)
    >>> status, round(value, 6), len(rc) == milp.n_cols
    ('kOptimal', 6.0, True)
    """
    import dataclasses

    relaxed = dataclasses.replace(milp, integrality=np.zeros_like(milp.integrality))
    h = HighsBackend().make(relaxed, SolverOptions(time_limit=time_limit, params={"highs": params or {}}))
    run(h)
    raw = h.getModelStatus().name
    if raw != "kOptimal":
        return raw, None, None
    lo, hi = milp.row_lower, milp.row_upper
    y = np.asarray(h.getSolution().row_dual, dtype=float)
    y = np.where(np.isfinite(lo), y, np.minimum(y, 0.0))  # y > 0 needs a finite lower side, y < 0 an upper
    y = np.where(np.isfinite(hi), y, np.maximum(y, 0.0))
    rc = milp.c - milp.A.T @ y
    rows = np.where(y > 0, y * np.where(np.isfinite(lo), lo, 0.0), y * np.where(np.isfinite(hi), hi, 0.0))
    cl, cu = milp.col_lower, milp.col_upper
    if np.any((rc > 0) & ~np.isfinite(cl)) or np.any((rc < 0) & ~np.isfinite(cu)):
        return raw, None, None  # no finite bound from these duals
    cols = np.where(rc > 0, rc * np.where(np.isfinite(cl), cl, 0.0), rc * np.where(np.isfinite(cu), cu, 0.0))
    return raw, float(rows.sum() + cols.sum() + milp.offset), rc
