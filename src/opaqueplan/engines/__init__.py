"""Engines: one module each, found by name in ``ENGINES``."""

from __future__ import annotations

from importlib import import_module

from ..errors import EngineError
from .base import Engine, EngineResult, SolveOptions

# name -> "module:class", imported on demand so the CLI starts fast.
ENGINES: dict[str, str] = {
    "paper-ilp": "opaqueplan.engines.paper_ilp:PaperILP",
    "ilp": "opaqueplan.engines.ilp:CompactILP",
    "search": "opaqueplan.engines.search:SearchEngine",
}


def get_engine(name: str) -> Engine:
    spec = ENGINES.get(name)
    if spec is None:
        raise EngineError(f"engine: unknown engine {name!r} (known: {', '.join([*ENGINES, 'auto'])})")
    module, cls = spec.split(":")
    return getattr(import_module(module), cls)()


__all__ = ["ENGINES", "Engine", "EngineResult", "SolveOptions", "get_engine"]
