"""The small protocol every solver backend implements."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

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
