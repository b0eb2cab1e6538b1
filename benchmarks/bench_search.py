"""Benchmark: the whole ``opaqueplan solve --engine search`` process against a pure-Python baseline.

Instances (written as scenario files to ``benchmarks/data/scenarios/``):
the MovingAI map random-32-32-10 (robots at the first starts of its
``random-1`` scenario) and seeded random 32x32 grids with 10 % obstacles;
10 robots of which 3 secret (``hide: final``, and once ``hide: initial``),
h = 30, ``column`` labels, about 8 % unobservable cells, a task shaped like
the paper's over small random regions.
Each instance is solved by ``opaqueplan solve`` (a fresh process each time,
so imports count) and by ``benchmarks/baseline_dp.py`` (the same states in
plain dicts); both costs must agree. Peak memory is the child's max RSS.

Usage::

    python benchmarks/bench_search.py            # all instances, table on stdout
    python benchmarks/bench_search.py --quick    # search only, no baseline
"""

from __future__ import annotations

import argparse
import os
import random
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
SCEN = DATA / "scenarios"
TASK = "(visit(A) | visit(B)) & visit(C) & !visit(D) & final(E) & final(F) & final(G)"


@dataclass(frozen=True)
class Instance:
    name: str
    path: Path


def _free_cells(mask: list[list[bool]]) -> list[tuple[int, int]]:
    return [(x, y) for y, row in enumerate(mask) for x, ok in enumerate(row) if ok]


def _component(mask: list[list[bool]], start: tuple[int, int]) -> set[tuple[int, int]]:
    seen, todo = {start}, [start]
    while todo:
        x, y = todo.pop()
        for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if 0 <= ny < len(mask) and 0 <= nx < len(mask[0]) and mask[ny][nx] and (nx, ny) not in seen:
                seen.add((nx, ny))
                todo.append((nx, ny))
    return seen


def _cells(xys) -> str:
    return "[" + ", ".join(f"[{x}, {y}]" for x, y in xys) + "]"


def scenario_yaml(name: str, workspace: str, mask: list[list[bool]], starts: list[tuple[int, int]] | None,
                  seed: int, robots: int = 10, secret: int = 3, horizon: int = 30,
                  unobservable: float = 0.08, hide: str = "final") -> str:
    """A scenario over the free cells ``mask`` (the largest component), seeded."""
    rng = random.Random(seed)
    free = _free_cells(mask)
    big = max((_component(mask, c) for c in free[:: max(1, len(free) // 8)]), key=len)
    pool = sorted(big)
    rng.shuffle(pool)
    if starts is None:
        starts = pool[:robots]
    pool = [c for c in pool if c not in set(starts)]
    unobs, pool = pool[: int(unobservable * len(free))], pool[int(unobservable * len(free)):]
    sizes = {"A": 2, "B": 2, "C": 2, "D": 4, "E": 1, "F": 1, "G": 1}
    regions, at = {}, 0
    for r, k in sizes.items():
        regions[r] = pool[at: at + k]
        at += k
    lines = [
        f"name: {name}",
        "workspace:",
        *[f"  {line}" for line in workspace.splitlines()],
        "observation:",
        "  labels: column",
        f"  unobservable: {_cells(unobs)}",
        "robots: {" + ", ".join(f"r{i + 1}: [{x}, {y}]" for i, (x, y) in enumerate(starts[:robots])) + "}",
        "regions:",
        *[f"  {r}: {_cells(c)}" for r, c in regions.items()],
        f'task: "{TASK}"',
        "security: {secret: [" + ", ".join(f"r{i + 1}" for i in range(secret)) + f"], hide: {hide}}}",
        f"horizon: {horizon}",
    ]
    return "\n".join(lines) + "\n"


def movingai_instance(seed: int = 1, hide: str = "final") -> Instance:
    text = (DATA / "random-32-32-10.map").read_text().splitlines()
    body = text[4:36]
    mask = [[ch in ".G" for ch in row[:32]] for row in body]
    starts = []
    for line in (DATA / "random-32-32-10-random-1.scen").read_text().splitlines()[1:]:
        parts = line.split("\t")
        xy = (int(parts[4]), int(parts[5]))
        if xy not in starts:
            starts.append(xy)
    name = f"movingai-random-32-32-10-s{seed}" + ("" if hide == "final" else f"-{hide}")
    yaml = scenario_yaml(name, "map: ../random-32-32-10.map", mask, starts[:10], seed, hide=hide)
    return _write(name, yaml)


def random_grid_instance(seed: int) -> Instance:
    rng = random.Random(1000 + seed)
    cells = [(x, y) for y in range(32) for x in range(32)]
    blocked = set(rng.sample(cells, int(0.1 * len(cells))))
    mask = [[(x, y) not in blocked for x in range(32)] for y in range(32)]
    free = _free_cells(mask)
    big = max((_component(mask, c) for c in free[:: 64]), key=len)
    blocked |= {c for c in free if c not in big}  # keep one connected component
    mask = [[(x, y) not in blocked for x in range(32)] for y in range(32)]
    ws = "grid: {rows: 32, cols: 32}\nobstacles: " + _cells(sorted(blocked))
    name = f"grid-32x32-s{seed}"
    return _write(name, scenario_yaml(name, ws, mask, None, seed))


def _write(name: str, text: str) -> Instance:
    SCEN.mkdir(parents=True, exist_ok=True)
    path = SCEN / f"{name}.yaml"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return Instance(name, path)


def instances() -> list[Instance]:
    return [movingai_instance(1), movingai_instance(2), movingai_instance(1, hide="initial"),
            random_grid_instance(1), random_grid_instance(2)]


# -- timing -------------------------------------------------------------------------------------
def run(cmd: list[str]) -> tuple[float, float, str, int]:
    """(wall seconds, peak RSS MiB, stdout, exit status) of a child process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = proc.stdout.read() if proc.stdout else ""
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_maxrss / 1024, out, proc.returncode


def opaqueplan_cmd() -> list[str]:
    exe = shutil.which("opaqueplan", path=str(Path(sys.executable).parent)) or shutil.which("opaqueplan")
    return [exe] if exe else [sys.executable, "-m", "opaqueplan.cli"]


def _search_run(inst: Instance) -> tuple[float, float, float, float]:
    """(wall s, peak MiB, engine s, cost) of one ``opaqueplan solve --engine search`` process."""
    wall, mem, out, code = run([*opaqueplan_cmd(), "solve", str(inst.path), "--engine", "search"])
    if code != 0:
        raise SystemExit(f"{inst.name}: opaqueplan solve failed ({code}):\n{out}")
    times = re.search(r"time: build ([0-9.]+) s, solve ([0-9.]+) s", out)
    engine = float(times.group(1)) + float(times.group(2)) if times else float("nan")
    return wall, mem, engine, float(re.search(r"cost ([0-9.]+)", out).group(1))


def _baseline_run(inst: Instance) -> tuple[float, float, float]:
    """(wall s, peak MiB, cost) of one baseline process."""
    wall, mem, out, code = run([sys.executable, str(HERE / "baseline_dp.py"), str(inst.path)])
    if code != 0:
        raise SystemExit(f"{inst.name}: baseline failed ({code}):\n{out}")
    return wall, mem, float(re.search(r"cost ([0-9.]+)", out).group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="search only, skip the baseline")
    ap.add_argument("--repeat", type=int, default=5, help="search processes per instance (fastest kept)")
    ap.add_argument("--baseline-repeat", type=int, default=2, help="baseline processes per instance (fastest kept)")
    args = ap.parse_args()
    print(f"{'instance':36} {'baseline s':>10} {'search s':>9} {'ratio':>7} {'engine s':>9} {'search MiB':>10} "
          f"{'baseline MiB':>12} {'cost':>6}")
    for inst in instances():
        # interleave the runs, so that both programs see the same load on a shared machine
        search, base = [], []
        for r in range(max(args.repeat, 0 if args.quick else args.baseline_repeat)):
            if r < args.repeat:
                search.append(_search_run(inst))
            if not args.quick and r < args.baseline_repeat:
                base.append(_baseline_run(inst))
        wall, mem, engine, cost = min(search)
        b_wall, b_mem, b_cost = min(base) if base else (float("nan"), float("nan"), cost)
        if b_cost != cost:
            print(f"{inst.name}: search cost {cost:g} but baseline {b_cost:g}")
            return 1
        print(f"{inst.name:36} {b_wall:10.2f} {wall:9.2f} {b_wall / wall:6.1f}x {engine:9.3f} {mem:10.0f} "
              f"{b_mem:12.0f} {cost:6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
