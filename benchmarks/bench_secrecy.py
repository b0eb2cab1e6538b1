"""Stronger secrecy with the search engine: whole CLI processes, the two programs, and the baselines.

Three tables, every row a fresh process stopped after ``--timeout`` seconds
(peak memory is that child's maximum resident set size):

1. ``opaqueplan solve SCENARIO --engine search`` as a user runs it
   (start-up, loading, the programs, the verifier, the extra solve for the
   price of secrecy) on ``data/scenarios/``: random-32-32-10 (10 robots, 3
   secret, h = 30) with the paper's notion, k = 3, k = 3 with spread 5 and
   k = 3 with ``knows_task``; empty-16-16 (6 robots, 2 secret, h = 16, k =
   3); warehouse-10-20-10-2-1 (20 robots, 5 secret, h = 60, k = 3, spread
   8). The last two were written from ``instances.movingai_problem(...,
   seed=1)``.
2. The engine's solve alone (no price, in one process), with each program
   for the robots under stronger secrecy -- twin tuples or the intruder's
   estimate -- with and without the cost bounds.
3. The pure-Python baselines of ``baseline_dp.py`` over the same states
   (``--strong tuple`` and ``--strong estimate``) against the CLI process,
   side by side, with the ratio (a baseline that does not finish within the
   time or 4 GiB of address space gives a lower bound of the ratio).

Usage::

    python benchmarks/bench_secrecy.py [--timeout 300] [--engine-timeout 60] [--skip-baseline]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).parent
SCEN = HERE / "data" / "scenarios"
CLI_CASES = [
    ("random-32-32-10, k = 2 (the paper's)", "movingai-random-32-32-10-s1.yaml"),
    ("random-32-32-10, k = 3", "secrecy-random-32-32-10-k3.yaml"),
    ("random-32-32-10, k = 3, spread 5", "secrecy-random-32-32-10-spread5.yaml"),
    ("random-32-32-10, k = 3, knows_task", "secrecy-random-32-32-10-knows.yaml"),
    ("empty-16-16, k = 3", "secrecy-empty-16-16-k3.yaml"),
    ("warehouse, k = 3, spread 8, h = 60", "secrecy-warehouse-k3-spread8.yaml"),
]
ENGINE_CASES = CLI_CASES[1:]
BASELINE_CASES = [CLI_CASES[4], CLI_CASES[1]]

ONE = """
import sys, time, resource
from opaqueplan.scenario import load
import opaqueplan.engines.search.solver as S
from opaqueplan.engines.search.observer import ObserverDP
from opaqueplan.engines.search.tuples import TupleDP
from opaqueplan.api import solve
program, bounds = sys.argv[2], sys.argv[3] == "on"
S.strong_program = TupleDP if program == "tuple" else ObserverDP
if not bounds:
    S.Solver.bounded_optimum = S.Solver.optimum
p = load(sys.argv[1])
t = time.perf_counter()
plan = solve(p, engine="search", price=False)
print(f"{time.perf_counter() - t:.2f} {plan.stats.states} {plan.cost:g}")
"""


#: The baselines' address space is capped (they keep every layer's dict): a MemoryError rather than swapping.
BASELINE_MEMORY = 4 * 2**30


def _cap_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (BASELINE_MEMORY, BASELINE_MEMORY))


def run(cmd: list[str], timeout: float, capped: bool = False) -> tuple[str, float, float]:
    """(stdout or what stopped it, wall seconds, peak MiB) of one child process (its own rusage, by wait4)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, env=os.environ, preexec_fn=_cap_memory if capped else None)
        stopped = False
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - t0 > timeout:
                proc.kill()
                pid, status, usage = os.wait4(proc.pid, 0)
                stopped = True
                break
            time.sleep(0.02)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)  # already reaped: keep Popen from waiting again
        out.seek(0)
        err.seek(0)
        if stopped:
            text = f"stopped after {timeout:g} s"
        elif proc.returncode:
            text = f"exit {proc.returncode}: {' '.join(err.read().strip().splitlines()[-1:])}"
        else:
            text = out.read()
    return text, wall, usage.ru_maxrss / 1024


def mib(peak: float) -> str:
    return f"{peak:.0f}"


def cli(name: str, timeout: float) -> tuple[str, float, float]:
    cmd = [sys.executable, "-m", "opaqueplan.cli", "solve", str(SCEN / name), "--engine", "search"]
    out, wall, peak = run(cmd, timeout)
    first = next((ln for ln in out.splitlines() if ln.startswith("status")), out.strip())
    return first, wall, peak


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--engine-timeout", type=float, default=60.0, help="for the table of programs")
    ap.add_argument("--skip-baseline", action="store_true")
    args = ap.parse_args()
    print("| instance | CLI s | peak MiB | outcome |")
    print("|---|---:|---:|---|")
    cli_wall = {}
    for what, name in CLI_CASES:
        outcome, wall, peak = cli(name, args.timeout)
        cli_wall[name] = (wall, outcome)
        print(f"| {what} | {wall:.1f} | {mib(peak)} | {outcome} |", flush=True)
    print()
    print("| instance | program | cost bounds | solve s | states | peak MiB | cost |")
    print("|---|---|---|---:|---:|---:|---:|")
    for what, name in ENGINE_CASES:
        for program in ("tuple", "estimate"):
            for bounds in ("on", "off"):
                cmd = [sys.executable, "-c", ONE, str(SCEN / name), program, bounds]
                out, _, peak = run(cmd, args.engine_timeout)
                parts = out.split()
                if len(parts) == 3:
                    secs, states, cost = parts
                    print(f"| {what} | {program} | {bounds} | {secs} | {int(states):,} | {mib(peak)} | {cost} |",
                          flush=True)
                else:
                    print(f"| {what} | {program} | {bounds} | {out.strip()} | | {mib(peak)} | |", flush=True)
    if args.skip_baseline:
        return
    print()
    print("| instance | baseline | baseline s | baseline MiB | CLI s | ratio | cost (baseline / CLI) |")
    print("|---|---|---:|---:|---:|---:|---|")
    for what, name in BASELINE_CASES:
        for kind in ("tuple", "estimate"):
            outcome, wall, peak = cli(name, args.timeout)  # again, next to the baseline
            cmd = [sys.executable, str(HERE / "baseline_dp.py"), str(SCEN / name), "--strong", kind]
            out, bwall, bpeak = run(cmd, args.timeout, capped=True)
            done = out.startswith("cost")
            cost = out.split()[1] if done else out.strip()
            ratio = f"{bwall / wall:.0f}x" if done else f"> {bwall / wall:.0f}x"
            mine = outcome.split("cost ")[1].split(" ")[0] if "cost " in outcome else outcome
            print(f"| {what} | {kind} | {bwall:.1f} | {mib(bpeak)} | {wall:.1f} | {ratio} | {cost} / {mine} |",
                  flush=True)


if __name__ == "__main__":
    main()
