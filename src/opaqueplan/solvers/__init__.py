"""Solver backends: one module each, found by name in ``BACKENDS``."""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from ..errors import SolverError

if TYPE_CHECKING:
    from .base import Backend

# name -> "module:class"; imported only when asked for, so optional extras stay optional.
BACKENDS: dict[str, str] = {
    "highs": "opaqueplan.solvers.highs:HighsBackend",
    "cpsat": "opaqueplan.solvers.cpsat:CpSatBackend",
    "scip": "opaqueplan.solvers.scip:ScipBackend",
    "gurobi": "opaqueplan.solvers.gurobi:GurobiBackend",
}


class SolverChoiceError(SolverError):
    """``--solver`` names a backend that is unknown or not installed: invalid input (exit status 2)."""

    exit_code = 2


def get_backend(name: str) -> Backend:
    """The backend called ``name``; a clear error if unknown or not installed."""
    spec = BACKENDS.get(name)
    if spec is None:
        raise SolverChoiceError(f"solver: unknown solver {name!r} (known: {', '.join(BACKENDS)})")
    module, cls = spec.split(":")
    backend = getattr(import_module(module), cls)()
    if not backend.available():
        raise SolverChoiceError(f"solver: {name!r} is not installed (pip install 'opaqueplan[{name}]')")
    return backend


def __getattr__(name: str):
    # the backend types load the MILP module (and scipy) only when asked for, not at CLI start-up
    if name in ("Backend", "SolverOptions", "SolverResult"):
        from . import base

        return getattr(base, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def installed_backends() -> list[str]:
    """Names of the backends whose packages can be imported here."""
    out = []
    for name in BACKENDS:
        try:
            get_backend(name)
        except SolverError:
            continue
        out.append(name)
    return out


__all__ = [
    "BACKENDS",
    "Backend",
    "SolverChoiceError",
    "SolverOptions",
    "SolverResult",
    "get_backend",
    "installed_backends",
]
