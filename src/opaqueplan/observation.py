"""Observation models: which label the intruder sees for each move.

A move's label depends on its destination cell (``column``, ``row``,
``cell``, ``zones``, ``per_cell``), on the move itself (``per_transition``),
or is nothing at all (``none``). Every move *into* an ``unobservable`` cell
is silent (the paper's ε). Under ``zones`` and ``per_cell``, moves into a
cell that no zone or entry names are silent too.

Examples
--------
>>> from opaqueplan.workspace import Workspace
>>> ws = Workspace.grid(4, 4)
>>> m = ObservationModel("column", unobservable=frozenset({ws.resolve("s8")}))
>>> m.label(ws, ws.resolve("s1"), ws.resolve("s2")), m.label(ws, ws.resolve("s4"), ws.resolve("s8"))
('e2', None)
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

from .errors import ScenarioError
from .files import shorten
from .workspace import Workspace

KINDS = ("column", "row", "cell", "none", "zones", "per_cell", "per_transition")


def natural_key(text: str) -> list:
    """Sort key that puts ``e2`` before ``e10``."""
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", text)]


@dataclass(frozen=True)
class ObservationModel:
    """How moves are labelled.

    ``zones`` maps a label to the cells whose entry shows it; ``per_cell``
    maps a cell to its label; ``per_transition`` maps ``(a, b)`` to a label
    (``None`` for silent). ``unobservable`` cells silence every move into them.
    """

    kind: str = "column"
    unobservable: frozenset[int] = frozenset()
    zones: Mapping[str, frozenset[int]] = field(default_factory=dict)
    per_cell: Mapping[int, str] = field(default_factory=dict)
    per_transition: Mapping[tuple[int, int], str | None] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ScenarioError(
                f"observation.labels: unknown label model {shorten(self.kind)} (use one of {', '.join(KINDS)})"
            )

    def label(self, ws: Workspace, a: int, b: int) -> str | None:
        """Label of the move ``a -> b``, or None when the intruder sees nothing."""
        if b in self.unobservable:
            return None
        kind = self.kind
        if kind in ("column", "row"):
            xy = ws.xy(b)
            if xy is None:
                raise ScenarioError(
                    f"observation.labels: {shorten(kind)} labels need cell coordinates, "
                    "and this graph workspace has none"
                )
            return f"e{(xy[0] if kind == 'column' else xy[1]) + 1}"
        if kind == "cell":
            return ws.cells[b]
        if kind == "none":
            return None
        if kind == "zones":
            for name, cells in self.zones.items():
                if b in cells:
                    return name
            return None
        if kind == "per_cell":
            return self.per_cell.get(b)
        return self.per_transition.get((a, b))
