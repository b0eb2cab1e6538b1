"""Benchmark: collision-free plans, against an established optimal MAPF planner (pymapf's CBS).

Instances (scenario files written to ``benchmarks/data/scenarios/``):

* MAPF: the first k agents of a MovingAI ``.scen`` file on random-32-32-10
  and warehouse-10-20-10-2-1, ``task: goals``, every cell observable (so
  every move is on an observable sub-step and a step is one move), no
  secrets, ``collisions: avoid``, horizon = the longest shortest path + 8;
* secret: random-32-32-10, 20 robots of which 5 secret, h = 40, the paper-shaped
  task of ``bench_search.py``, ``collisions: avoid``.

Every run is a whole fresh process (imports, loading, the verifier count);
peak memory is the child's max RSS. Each plan is checked by our validator
(``opaqueplan.verify``) and the peer's (``pymapf.find_first_conflict``).
Costs differ by definition: ours counts moves (waiting is free), MAPF's
sum of costs counts each agent's time until it rests at its goal; both are
given for both plans. The peer minimises sum of costs with no horizon; we
minimise moves within the horizon.

Usage::

    python benchmarks/bench_mapf.py            # every instance
    python benchmarks/bench_mapf.py --only secret
    python benchmarks/bench_mapf.py --ilp      # the compact ILP on the same rows too
    python benchmarks/bench_mapf.py --ilp --memory-limit 2G   # ... under a memory limit
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
from collections import deque
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_search import DATA, _write, opaqueplan_cmd, run, scenario_yaml  # noqa: E402

MAPS = {
    "random-32-32-10": ("random-32-32-10.map", "random-32-32-10-random-1.scen"),
    "warehouse": ("warehouse-10-20-10-2-1.map", "warehouse-10-20-10-2-1-random-1.scen"),
    "maze": ("maze-32-32-2.map", "maze-32-32-2-even-10.scen"),  # benchmarks/bench_cbs.py
}
MAPF = [("random-32-32-10", 10), ("random-32-32-10", 20), ("random-32-32-10", 30), ("warehouse", 10), ("warehouse", 20)]


def _mask(map_file: str) -> list[list[bool]]:
    lines = (DATA / map_file).read_text().splitlines()
    h, w = int(lines[1].split()[1]), int(lines[2].split()[1])
    return [[ch in ".G" for ch in row[:w]] for row in lines[4 : 4 + h]]


def _agents(scen_file: str, k: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    out, seen = [], set()
    for line in (DATA / scen_file).read_text().splitlines()[1:]:
        p = line.split("\t")
        s, g = (int(p[4]), int(p[5])), (int(p[6]), int(p[7]))
        if s not in seen:
            seen.add(s)
            out.append((s, g))
        if len(out) == k:
            break
    return out


def _distance(mask: list[list[bool]], a: tuple[int, int], b: tuple[int, int]) -> int:
    seen, todo = {a: 0}, deque([a])
    while todo:
        x, y = todo.popleft()
        if (x, y) == b:
            return seen[b]
        for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if 0 <= n[1] < len(mask) and 0 <= n[0] < len(mask[0]) and mask[n[1]][n[0]] and n not in seen:
                seen[n] = seen[(x, y)] + 1
                todo.append(n)
    raise ValueError(f"no path {a} -> {b}")


def mapf_instance(key: str, k: int):
    map_file, scen_file = MAPS[key]
    mask = _mask(map_file)
    h = max(_distance(mask, s, g) for s, g in _agents(scen_file, k)) + 8
    name = f"mapf-{key}-k{k}"
    text = (
        f"name: {name}\nworkspace: {{map: ../{map_file}}}\nobservation: {{labels: column}}\n"
        f"robots: {{from_scen: ../{scen_file}, count: {k}, goals: true}}\ntask: goals\n"
        f"collisions: avoid\nhorizon: {h}\n"
    )
    return _write(name, text).path, h


def secret_instance():
    mask = _mask("random-32-32-10.map")
    starts = [s for s, _ in _agents("random-32-32-10-random-1.scen", 20)]
    name = "collisions-random-32-32-10-k20-s5-h40"
    text = scenario_yaml(name, "map: ../random-32-32-10.map", mask, starts, 1, robots=20, secret=5, horizon=40)
    return _write(name, text + "collisions: avoid\n").path


def solve_args(path: Path, engine: str, out_json: Path, limit: float, memory: str | None = None) -> list[str]:
    """``opaqueplan solve`` quietly, the plan written to ``out_json``, with a time limit (and a memory limit)."""
    return ["solve", str(path), "--engine", engine, "--quiet", "--force", "--json", str(out_json), "--time-limit",
            str(limit), *(["--memory-limit", memory] if memory else [])]


def ours(path: Path, engine: str, limit: float, memory: str | None = None) -> dict:
    out_json = Path(tempfile.gettempdir()) / f"{path.stem}.{engine}.plan.json"  # outside the repository
    wall, mem, out, code = run([*opaqueplan_cmd(), *solve_args(path, engine, out_json, limit, memory)])
    error = next((line for line in out.splitlines() if line.startswith("error:")), "")
    res = {"wall": wall, "mib": mem, "code": code, "error": error}
    if code == 0:
        plan = json.loads(out_json.read_text())
        res.update(cost=plan["cost"], status=plan["status"], plan=plan)
    return res


def soc(paths: dict[str, list]) -> int:
    """MAPF sum of costs: per agent, the time step after which it never moves again."""
    total = 0
    for p in paths.values():
        last = 0
        for t in range(1, len(p)):
            if p[t] != p[t - 1]:
                last = t
        total += last
    return total


def moves(paths: dict[str, list]) -> int:
    return sum(sum(p[t] != p[t - 1] for t in range(1, len(p))) for p in paths.values())


def check_ours(path: Path, steps: dict[str, list], h: int):
    """Our validator on per-time-step ``[x, y]`` paths: (ok, first error or '')."""
    from opaqueplan.plan import Plan
    from opaqueplan.scenario import load
    from opaqueplan.verify import verify

    problem = load(path)
    robots = {}
    for r, p in steps.items():
        p = p + [p[-1]] * (h + 1 - len(p))
        marks = [p[0]]
        for t in range(1, h + 1):  # every cell observable: a move happens on the observable sub-step 2t
            marks += [p[t - 1], p[t]]
        robots[r] = {"path": marks}
    report = verify(problem, Plan.from_dict({"horizon": h, "robots": robots}, problem))
    return report.ok, (report.errors[0] if report.errors else "")


def check_peer(steps: dict[str, list]) -> str:
    import pymapf

    c = pymapf.find_first_conflict({r: [tuple(x) for x in p] for r, p in steps.items()})
    return "none" if c is None else f"{c.kind} {c.a}/{c.b} t={c.t}"


def _steps(plan: dict) -> dict[str, list]:
    """Our plan's markings at the observable sub-steps: one cell per time step."""
    return {r: [d["xy"][2 * t] for t in range(len(d["xy"]) // 2 + 1)] for r, d in plan["robots"].items()}


def run_peer(key: str, k: int, limit: float) -> tuple[float, float, dict]:
    """(wall s, peak MiB, the peer's JSON) of pymapf's CBS on the first k agents, in a child process."""
    map_file, scen_file = MAPS[key]
    script = str(Path(__file__).parent / "peer_mapf.py")
    files = [str(DATA / map_file), str(DATA / scen_file)]
    wall, mem, out, code = run([sys.executable, script, *files, str(k), str(limit)])
    return wall, mem, json.loads(out.strip().splitlines()[-1]) if code == 0 else {"solved": False}


def _short(error: str) -> str:
    """The memory estimate of a refused run, as ' (estimate 14.6 GB)', else ''."""
    m = re.search(r"about ([0-9.]+ [GM]B) of memory", error)
    return f" (estimate {m.group(1)})" if m else ""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=["mapf", "secret"], default=None)
    ap.add_argument("--ilp", action="store_true", help="also run the compact ILP")
    ap.add_argument("--time-limit", type=float, default=300.0)
    ap.add_argument("--memory-limit", default=None, help="passed to opaqueplan solve (default: its own)")
    args = ap.parse_args()
    engines = ["search", *(["ilp"] if args.ilp else [])]
    if args.only != "secret":
        print(
            "| instance | h | planner | status | moves | sum of costs | conflicts (ours) | conflicts (pymapf) "
            "| wall s | MiB |"
        )
        print("|---|---:|---|---|---:|---:|---|---|---:|---:|")
        for key, k in MAPF:
            path, h = mapf_instance(key, k)
            for eng in engines:
                r = ours(path, eng, args.time_limit, args.memory_limit)
                if r["code"] != 0:
                    why = _short(r["error"])
                    print(
                        f"| {path.stem} | {h} | opaqueplan {eng} | exit {r['code']}{why} | | | | | {r['wall']:.1f} "
                        f"| {r['mib']:.0f} |"
                    )
                    continue
                st = _steps(r["plan"])
                ok, err = check_ours(path, st, h)
                print(
                    f"| {path.stem} | {h} | opaqueplan {eng} | {r['status']} | {moves(st)} | {soc(st)} | "
                    f"{'none' if ok else err} | {check_peer(st)} | {r['wall']:.1f} | {r['mib']:.0f} |"
                )
            wall, mem, peer = run_peer(key, k, args.time_limit)
            if not peer.get("solved"):
                print(f"| {path.stem} | {h} | pymapf cbs | unsolved | | | | | {wall:.1f} | {mem:.0f} |")
                continue
            st = peer["paths"]
            fits = max(len(p) for p in st.values()) - 1 <= h
            ok, err = check_ours(path, st, h) if fits else (False, f"makespan {peer['makespan']} > h")
            print(
                f"| {path.stem} | {h} | pymapf cbs | optimal (SOC) | {moves(st)} | {peer['sum_of_costs']} | "
                f"{'none' if ok else err} | {check_peer(st)} | {wall:.1f} | {mem:.0f} |"
            )
    if args.only != "mapf":
        path = secret_instance()
        print("\n| instance | planner | status | cost (moves) | wall s | MiB |")
        print("|---|---|---|---:|---:|---:|")
        for eng in engines:
            r = ours(path, eng, args.time_limit, args.memory_limit)
            status = r.get("status", f"exit {r['code']}{_short(r['error'])}")
            print(
                f"| {path.stem} | opaqueplan {eng} | {status} | {r.get('cost', '')} | {r['wall']:.1f} | "
                f"{r['mib']:.0f} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
