"""Seeded random instances for the benchmarks (and the ILP tests).

A random instance is a rows x cols grid with about 10 % obstacle cells,
the paper's ``column`` observation model with a few unobservable cells,
robots at random free cells (the first ``secret`` of them secret) and a
task shaped like the paper's: ``(visit(A) | visit(B)) & visit(C) &
!visit(D) & final(E) & final(F)`` over small random regions.
"""

from __future__ import annotations

import numpy as np

from opaqueplan.observation import ObservationModel
from opaqueplan.problem import Problem
from opaqueplan.workspace import Workspace

TASK = "(visit(A) | visit(B)) & visit(C) & !visit(D) & final(E) & final(F)"


def random_problem(
    rows: int, cols: int, robots: int, secret: int, horizon: int, seed: int, hide: str = "final",
    obstacle_ratio: float = 0.1,
) -> Problem:
    """A seeded random instance (the same arguments always give the same problem)."""
    rng = np.random.default_rng(seed)
    cells = [(x, y) for y in range(rows) for x in range(cols)]
    n_obst = int(obstacle_ratio * len(cells))
    obstacles = [cells[i] for i in rng.choice(len(cells), size=n_obst, replace=False)]
    ws = Workspace.grid(rows, cols, obstacles)
    ws = _largest_component(ws, rows, cols, obstacles)
    name = f"random-{rows}x{cols}-k{robots}-s{secret}-h{horizon}-{seed}"
    return _populate(ws, rng, robots, secret, horizon, hide, name=name)


def _largest_component(ws: Workspace, rows: int, cols: int, obstacles: list[tuple[int, int]]) -> Workspace:
    """Block the cells outside the largest connected component, so every robot can reach every region."""
    seen = [-1] * ws.n_cells
    comps: list[list[int]] = []
    for c in range(ws.n_cells):
        if seen[c] >= 0:
            continue
        stack, comp = [c], []
        seen[c] = len(comps)
        while stack:
            v = stack.pop()
            comp.append(v)
            for w in ws.neighbours[v]:
                if seen[w] < 0:
                    seen[w] = len(comps)
                    stack.append(w)
        comps.append(comp)
    big = set(max(comps, key=len))
    extra = [ws.xy(c) for c in range(ws.n_cells) if c not in big]
    return ws if not extra else Workspace.grid(rows, cols, [*obstacles, *extra])


def _populate(ws: Workspace, rng: np.random.Generator, robots: int, secret: int, horizon: int, hide: str,
              name: str) -> Problem:
    n = ws.n_cells
    order = rng.permutation(n)
    starts = order[:robots]
    rest = list(order[robots:])
    unobservable = frozenset(int(c) for c in rest[: max(1, n // 25)])
    rest = rest[max(1, n // 25):]
    regions: dict[str, list[int]] = {}
    pos = 0
    for r, size in zip("ABCDEF", (2, 2, 2, 2, 1, 1)):
        regions[r] = [int(c) for c in rest[pos : pos + size]]
        pos += size
    names = [f"r{i + 1}" for i in range(robots)]
    return Problem.create(
        ws,
        robots={nm: ws.cells[int(c)] for nm, c in zip(names, starts)},
        regions={r: [ws.cells[c] for c in cells] for r, cells in regions.items()},
        task=TASK,
        observation=ObservationModel("column", unobservable),
        secret=names[:secret],
        hide=hide,
        horizon=horizon,
        name=name,
    )


def movingai_problem(path: str, robots: int, secret: int, horizon: int, seed: int, hide: str = "final") -> Problem:
    """A MovingAI map with seeded random robots, regions and task."""
    from opaqueplan.maps import read_movingai_map

    ws = read_movingai_map(path)
    rng = np.random.default_rng(seed)
    stem = path.rsplit("/", 1)[-1].removesuffix(".map")
    return _populate(ws, rng, robots, secret, horizon, hide, name=f"{stem}-k{robots}-s{secret}-h{horizon}-{seed}")
