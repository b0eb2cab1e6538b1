"""Scenario files: YAML validated at one boundary into a :class:`Problem`.

Only ``yaml.safe_load`` is used, so a tag such as ``!!python/object`` is
refused, never run. Structure is checked by pydantic models; meaning
(cells on the map, regions in the task, secret robots that exist) by
:meth:`Problem.create`. Every error is one line naming the key and value.

Examples
--------
>>> p = loads('''
... workspace: {grid: {rows: 2, cols: 2}}
... robots: {r1: s1}
... regions: {G: [s4]}
... task: final(G)
... horizon: 2
... ''')
>>> p.robots, p.horizon
(('r1',), 2)
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, StrictInt, ValidationError, field_validator

from .errors import ScenarioError
from .observation import KINDS, ObservationModel
from .problem import Problem
from .workspace import Workspace

CellRef = Union[str, list[int]]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class GridSpec(_Strict):
    rows: Annotated[StrictInt, Field(ge=1)]
    cols: Annotated[StrictInt, Field(ge=1)]


class GraphSpec(_Strict):
    cells: list[str]
    edges: list[tuple[str, str]]
    coords: dict[str, tuple[int, int]] | None = None


class WorkspaceSpec(_Strict):
    grid: GridSpec | None = None
    graph: GraphSpec | None = None
    map: str | None = None
    obstacles: list[CellRef] = []


class ObservationSpec(_Strict):
    labels: str | dict[str, Any] = "column"
    zones: dict[str, list[CellRef]] | None = None
    per_cell: dict[str, str] | None = None
    per_transition: dict[str, str | None] | None = None
    unobservable: list[CellRef] = []


class ScenRobots(_Strict):
    from_scen: str
    count: Annotated[StrictInt, Field(ge=1)]
    prefix: str = "r"


class SecuritySpec(_Strict):
    secret: list[str] = []
    hide: str = "final"


class ScenarioSpec(_Strict):
    name: str = "scenario"
    workspace: WorkspaceSpec
    observation: ObservationSpec = ObservationSpec()
    robots: dict[str, CellRef] | ScenRobots
    regions: dict[str, list[CellRef]] = {}
    task: str = "true"
    security: SecuritySpec = SecuritySpec()
    horizon: StrictInt | Literal["auto"] = "auto"
    max_horizon: Annotated[StrictInt, Field(ge=1)] | None = None
    weights: dict[str, float] | None = None

    @field_validator("robots")
    @classmethod
    def _some_robots(cls, v: object) -> object:
        if isinstance(v, dict) and not v:
            raise ValueError("at least one robot is needed")
        return v


def _format_validation(exc: ValidationError, data: object) -> str:
    err = exc.errors()[0]
    loc = [str(p) for p in err["loc"]]
    # pydantic reports union branches as extra loc parts ("dict[str,...]", "ScenRobots"); drop them.
    loc = [p for p in loc if not any(ch in p for ch in "[]") and p[:1].islower() or p.isdigit()]
    key = ".".join(loc) or "scenario"
    if err["type"] == "missing":
        return f"{key}: missing (required key)"
    if err["type"] == "extra_forbidden":
        return f"{key}: unknown key"
    value = err.get("input")
    msg = err["msg"].removeprefix("Value error, ")
    return f"{key}: {msg}, got {value!r}"


def loads(text: str, base: Path | None = None, source: str = "scenario") -> Problem:
    """Parse scenario YAML text; relative file names are taken from ``base``."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(f"{source}: not valid plain YAML{where}: {problem}") from None
    if data is None:
        raise ScenarioError(f"{source}: the file is empty")
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: expected a mapping of keys (workspace, robots, ...), got {type(data).__name__}")
    try:
        spec = ScenarioSpec.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_format_validation(exc, data)) from None
    return build(spec, base or Path.cwd())


def load(path: str | Path) -> Problem:
    """Load and validate a scenario file.

    Raises :class:`~opaqueplan.errors.ScenarioError` with a one-line message
    naming the offending key and value.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{str(path)!r}: no such scenario file") from None
    except IsADirectoryError:
        raise ScenarioError(f"{str(path)!r}: is a folder, not a scenario file") from None
    except (OSError, UnicodeDecodeError) as exc:
        why = getattr(exc, "strerror", None) or "not UTF-8 text"
        raise ScenarioError(f"{str(path)!r}: cannot read the scenario file ({why})") from None
    return loads(text, base=path.parent, source=str(path))


def _workspace(spec: WorkspaceSpec, base: Path) -> Workspace:
    kinds = [k for k in ("grid", "graph", "map") if getattr(spec, k) is not None]
    if len(kinds) != 1:
        raise ScenarioError(
            "workspace: give exactly one of grid, graph, map"
            + (f" (got {', '.join(kinds)})" if kinds else "")
        )
    if spec.map is not None:
        from .maps import read_movingai_map

        ws = read_movingai_map(base / spec.map)
    elif spec.graph is not None:
        g = spec.graph
        coords = None
        if g.coords is not None:
            missing = [c for c in g.cells if c not in g.coords]
            if missing:
                raise ScenarioError(f"workspace.graph.coords: no coordinates for cell {missing[0]!r}")
            coords = [tuple(g.coords[c]) for c in g.cells]
        ws = Workspace.graph(g.cells, g.edges, coords)
    else:
        assert spec.grid is not None
        ws = Workspace.grid(spec.grid.rows, spec.grid.cols)
    if spec.obstacles:
        blocked = {ws.coords[ws.resolve(c, key="workspace.obstacles")] for c in spec.obstacles}  # type: ignore[index]
        if ws.rows is None:
            raise ScenarioError("workspace.obstacles: only grids and maps have obstacles")
        free = [[(x, y) in ws.coord_index and (x, y) not in blocked for x in range(ws.cols)] for y in range(ws.rows)]
        ws = Workspace.from_free_mask(free)
    return ws


def _observation(spec: ObservationSpec, ws: Workspace) -> ObservationModel:
    labels = spec.labels
    extra: dict[str, Any] = {k: getattr(spec, k) for k in ("zones", "per_cell", "per_transition") if getattr(spec, k)}
    if isinstance(labels, dict):
        if len(labels) != 1:
            raise ScenarioError(f"observation.labels: give one model, got {sorted(labels)!r}")
        (kind, value), = labels.items()
        extra[kind] = value
    else:
        kind = labels
    if kind not in KINDS:
        raise ScenarioError(
            f"observation.labels: unknown label model {kind!r} (use one of {', '.join(KINDS)})"
        )
    unobs = frozenset(ws.resolve(c, key="observation.unobservable") for c in spec.unobservable)
    key = f"observation.{kind}"
    if kind in ("zones", "per_cell", "per_transition") and not isinstance(extra.get(kind), dict):
        raise ScenarioError(f"{key}: the {kind!r} model needs a mapping, got {extra.get(kind)!r}")
    zones: dict[str, frozenset[int]] = {}
    per_cell: dict[int, str] = {}
    per_transition: dict[tuple[int, int], str | None] = {}
    if kind == "zones":
        for lab, cells in extra[kind].items():
            if not isinstance(cells, list):
                raise ScenarioError(f"{key}.{lab}: expected a list of cells, got {cells!r}")
            zones[str(lab)] = frozenset(ws.resolve(c, key=f"{key}.{lab}") for c in cells)
    elif kind == "per_cell":
        for cell, lab in extra[kind].items():
            per_cell[ws.resolve(cell, key=key)] = str(lab)
    elif kind == "per_transition":
        for move, lab in extra[kind].items():
            parts = [p.strip() for p in str(move).split("->")]
            if len(parts) != 2:
                raise ScenarioError(f"{key}: write moves as 'a -> b', got {move!r}")
            a, b = (ws.resolve(p, key=key) for p in parts)
            per_transition[(a, b)] = None if lab is None else str(lab)
    return ObservationModel(kind, unobs, zones, per_cell, per_transition)


def _robots(spec: dict[str, CellRef] | ScenRobots, base: Path) -> dict[str, object]:
    if isinstance(spec, ScenRobots):
        from .maps import read_movingai_scen

        starts = read_movingai_scen(base / spec.from_scen, spec.count)
        return {f"{spec.prefix}{i + 1}": list(xy) for i, xy in enumerate(starts)}
    return dict(spec)


def build(spec: ScenarioSpec, base: Path) -> Problem:
    """Turn a validated :class:`ScenarioSpec` into a :class:`Problem`."""
    ws = _workspace(spec.workspace, base)
    obs = _observation(spec.observation, ws)
    return Problem.create(
        ws,
        robots=_robots(spec.robots, base),
        regions=spec.regions,
        task=spec.task,
        observation=obs,
        secret=spec.security.secret,
        hide=spec.security.hide,
        horizon=None if spec.horizon == "auto" else spec.horizon,
        weights=spec.weights,
        name=spec.name,
        max_horizon=spec.max_horizon,
    )
