"""The small protocol every solver backend implements."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import import_module
from typing import Protocol

import numpy as np
import scipy.sparse as sp

from ..milp import MILP

# Project statuses a backend maps its own status to.
OPTIMAL, FEASIBLE, INFEASIBLE, TIME_LIMIT, ERROR = "optimal", "feasible", "infeasible", "time_limit", "error"


@dataclass(frozen=True)
class SolverOptions:
    """Options every backend understands (each maps them to its own names)."""

    time_limit: float | None = None
    threads: int | None = None
    mip_gap: float | None = None
    seed: int = 0
    verbose: bool = False
    mip_start: np.ndarray | None = field(default=None, compare=False)
    # Called with {"incumbent", "bound", "gap", "time", "nodes"} when the solver's
    # incumbent or bound changes (backends that cannot report simply never call it).
    progress: Callable[[dict], None] | None = field(default=None, compare=False)
    # Raw solver parameters per backend name, e.g. {"highs": {"presolve_rule_off": 32768}};
    # a backend applies only its own entry.
    params: Mapping[str, Mapping[str, object]] = field(default_factory=dict, compare=False)


@dataclass(frozen=True, eq=False)
class SolverResult:
    """What a backend returns: project status, the raw one, a solution if any."""

    status: str
    raw_status: str
    x: np.ndarray | None
    objective: float | None
    bound: float | None
    gap: float | None
    time: float
    nodes: int | None = None


class Backend(Protocol):
    """A MILP solver. ``available()`` says whether its package can be imported."""

    name: str

    def available(self) -> bool: ...

    def solve(self, milp: MILP, options: SolverOptions) -> SolverResult: ...


def importable(module: str) -> bool:
    """Whether ``module`` can be imported here (an optional solver's package, say)."""
    try:
        import_module(module)
    except ImportError:
        return False
    return True


def split_rows(milp: MILP) -> dict[str, tuple[sp.csr_matrix, np.ndarray]]:
    """The rows as ``A x = b``, ``A x <= b`` and ``A x >= b`` blocks (a ranged row goes into both)."""
    lo, hi = milp.row_lower, milp.row_upper
    eq = np.flatnonzero(lo == hi)
    le = np.flatnonzero((lo != hi) & np.isfinite(hi))
    ge = np.flatnonzero((lo != hi) & np.isfinite(lo))
    A = milp.A.tocsr()
    return {"=": (A[eq], hi[eq]), "<": (A[le], hi[le]), ">": (A[ge], lo[ge])}


def relative_gap(objective: float | None, bound: float | None) -> float | None:
    """``|objective - bound| / |objective|`` (0 when both are 0), HiGHS's definition."""
    if objective is None or bound is None or not np.isfinite(bound):
        return None
    if objective == bound:
        return 0.0
    return abs(objective - bound) / max(abs(objective), 1e-9)
