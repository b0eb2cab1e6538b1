"""Run the peer MAPF planner (pymapf's conflict-based search) on the first k agents of a MovingAI .scen file.

Prints one JSON object: the paths (``[x, y]`` per time step, until each
agent rests at its goal), the peer's own validity check, sum of costs,
makespan, and its runtime. Run as a child process so its memory is its own::

    python benchmarks/peer_mapf.py MAP SCEN K [TIME_LIMIT]
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pymapf


def read_instance(map_path: str, scen_path: str, k: int) -> tuple[list[list[int]], list[tuple]]:
    lines = Path(map_path).read_text(encoding="utf-8").splitlines()
    height = int(lines[1].split()[1])
    body = lines[4 : 4 + height]
    grid = [[0 if ch in ".G" else 1 for ch in row] for row in body]
    agents, starts = [], set()
    for line in Path(scen_path).read_text(encoding="utf-8").splitlines()[1:]:
        p = line.split("\t")
        start, goal = (int(p[4]), int(p[5])), (int(p[6]), int(p[7]))
        if start in starts:
            continue  # as opaqueplan's reader: an agent whose start repeats is skipped
        starts.add(start)
        agents.append((start, goal))
        if len(agents) == k:
            break
    return grid, agents


def main() -> int:
    map_path, scen_path, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
    limit = float(sys.argv[4]) if len(sys.argv) > 4 else 300.0
    grid, agents = read_instance(map_path, scen_path, k)
    # pymapf cells are (row, col); MovingAI's are (x, y) = (col, row)
    problem = pymapf.MAPFProblem(
        pymapf.GridMap(grid),
        [pymapf.Agent(f"r{i + 1}", (s[1], s[0]), (g[1], g[0])) for i, (s, g) in enumerate(agents)],
    )
    t0 = time.perf_counter()
    sol = pymapf.solve(problem, "cbs", time_limit=limit, max_expansions=10**6)
    runtime = time.perf_counter() - t0
    if sol is None:
        print(json.dumps({"solved": False, "runtime": runtime}))
        return 0
    out = {
        "solved": True,
        "runtime": runtime,
        "valid": sol.is_valid(),
        "sum_of_costs": sol.sum_of_costs,
        "makespan": sol.makespan,
        "expansions": sol.expansions,
        "paths": {name: [[c, r] for r, c in path] for name, path in sol.paths.items()},
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
