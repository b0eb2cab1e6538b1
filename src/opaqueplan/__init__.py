"""opaqueplan: security-preserving multi-robot path planning with labeled Petri nets.

>>> import opaqueplan
>>> plan = opaqueplan.solve(opaqueplan.paper_problem(), engine="paper-ilp")
>>> plan.cost
6.0
"""

from __future__ import annotations

from .api import solve
from .engines import SolveOptions
from .errors import (
    EngineError,
    InfeasibleError,
    LimitError,
    OpaqueplanError,
    ScenarioError,
    SolverError,
    SpecError,
    VerificationError,
)
from .examples import paper_problem
from .observation import ObservationModel
from .petrinet import LabeledPetriNet
from .plan import Plan, RobotPlan, SolveStats, TwinPlan
from .problem import Problem
from .scenario import load, loads
from .sweeps.run import sweep
from .verify import VerificationReport, verify
from .version import __version__ as __version__
from .workspace import Workspace

__all__ = [
    "EngineError",
    "InfeasibleError",
    "LabeledPetriNet",
    "LimitError",
    "ObservationModel",
    "OpaqueplanError",
    "Plan",
    "Problem",
    "RobotPlan",
    "ScenarioError",
    "SolveOptions",
    "SolveStats",
    "SolverError",
    "SpecError",
    "TwinPlan",
    "VerificationError",
    "VerificationReport",
    "Workspace",
    "load",
    "loads",
    "paper_problem",
    "solve",
    "sweep",
    "verify",
]
