"""Wall time of whole ``opaqueplan solve`` processes against ``--time-limit``, and Ctrl-C latency.

```
python benchmarks/time_limits.py overshoot            # ilp and paper-ilp at 5, 20, 60 s on the instances
python benchmarks/time_limits.py overshoot --limits 5 # one limit only
python benchmarks/time_limits.py ctrl-c               # SIGINT latency in each phase
```

``overshoot`` runs each instance (the suite's seeded instances, written as
scenario files under ``results/scenarios/``, and the scenarios of
``data/scenarios/``) as a fresh process, so reading, building, solving,
verifying and printing all count, and reports the wall time, the overshoot
``wall - limit`` and whether it is within the target ``max(2 s, 10 %)``.
``ctrl-c`` starts a real process, sends SIGINT after a delay chosen to land
in one phase, and reports how long the process takes to exit.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))

from instances import movingai_problem, random_problem  # noqa: E402
from opaqueplan.problem import Problem  # noqa: E402

OUT = HERE / "results" / "scenarios"


def problem_yaml(p: Problem) -> str:
    """A scenario file for a grid problem of the benchmark generators."""
    ws = p.workspace
    free = set(ws.coords or ())
    blocked = [[x, y] for y in range(ws.rows or 0) for x in range(ws.cols or 0) if (x, y) not in free]
    name = p.net.places
    unobs = sorted(name[c] for c in p.observation.unobservable)
    lines = [
        f"name: {p.name}",
        f"workspace: {{grid: {{rows: {ws.rows}, cols: {ws.cols}}}, obstacles: {blocked}}}",
        f"observation: {{labels: column, unobservable: [{', '.join(unobs)}]}}",
        "robots: {" + ", ".join(f"{r}: {name[s]}" for r, s in zip(p.robots, p.starts)) + "}",
        "regions: {" + ", ".join(f"{r}: [{', '.join(sorted(name[c] for c in cs))}]" for r, cs in p.regions.items())
        + "}",
        f'task: "{p.task}"',
        f"security: {{secret: [{', '.join(p.secret)}], hide: {p.hide}}}",
        f"horizon: {p.horizon}",
        "collisions: ignore",
    ]
    return "\n".join(lines) + "\n"


def scenarios() -> list[Path]:
    OUT.mkdir(parents=True, exist_ok=True)
    made = [
        random_problem(10, 10, 4, 2, 10, 0),
        *(random_problem(20, 20, 6, 2, 20, s) for s in (0, 1, 2)),
        movingai_problem(str(HERE / "data/empty-16-16.map"), 4, 2, 12, 0),
    ]
    out = []
    for p in made:
        path = OUT / f"{p.name}.yaml"
        path.write_text(problem_yaml(p))
        out.append(path)
    return out + sorted((HERE / "data" / "scenarios").glob("grid-32x32-s*.yaml"))


def cli() -> list[str]:
    return [sys.executable, "-m", "opaqueplan.cli"]


def overshoot(limits: list[float], only: list[str] | None = None) -> None:
    print("| instance | engine | limit s | wall s | overshoot s | within max(2 s, 10 %) | exit | status |")
    print("|---|---|---:|---:|---:|---|---:|---|")
    for path in scenarios():
        if only and not any(o in path.stem for o in only):
            continue
        for engine in ("ilp", "paper-ilp"):
            for limit in limits:
                out = OUT / "plan.json"
                out.unlink(missing_ok=True)
                t0 = time.monotonic()
                r = subprocess.run([*cli(), "solve", str(path), "-e", engine, "-t", str(limit), "-q",
                                    "--json", str(out)], capture_output=True, text=True)
                wall = time.monotonic() - t0
                over = wall - limit
                status = "-"
                if r.returncode in (0, 130):
                    import json

                    status = json.loads(out.read_text())["status"]
                elif r.stderr:
                    status = r.stderr.strip().splitlines()[-1][:60]
                ok = "yes" if over <= max(2.0, 0.1 * limit) else "NO"
                print(f"| {path.stem} | {engine} | {limit:g} | {wall:.1f} | {over:+.1f} | {ok} | {r.returncode} | "
                      f"{status} |", flush=True)


def _interrupt(cmd: list[str], delay: float) -> tuple[float, int, str]:
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate()
    return time.monotonic() - sent, p.returncode, (err.strip().splitlines() or [""])[-1][:90]


def ctrl_c() -> None:
    paths = {p.stem: p for p in scenarios()}
    big = OUT / "big-scenario.yaml"  # a long parse: a 4000-cell zone list repeated in many regions
    cells = ", ".join(f"s{i}" for i in range(1, 4001))
    regions = "\n".join(f"  R{i}: [{cells}]" for i in range(1000))
    big.write_text(f"workspace: {{grid: {{rows: 80, cols: 50}}}}\nrobots: {{r1: s1}}\nregions:\n{regions}\n"
                   "task: final(R1)\nhorizon: 2\n")
    g = str(paths["grid-32x32-s1"])
    cases = [
        ("parse (10 MB scenario)", [*cli(), "solve", str(big), "-e", "search"], 3.0),
        ("build (paper-ilp model)", [*cli(), "solve", g, "-e", "paper-ilp"], 3.0),
        ("search (warm start of ilp)", [*cli(), "solve", g, "-e", "search", "-H", "200"], 3.0),
        ("LP guidance / MIP (ilp)", [*cli(), "solve", str(paths["random-20x20-k6-s2-h20-2"]), "-e", "ilp"], 6.0),
        ("MIP solve (ilp, no guidance)", [*cli(), "solve", str(paths["random-20x20-k6-s2-h20-1"]), "-e",
                                          "paper-ilp"], 8.0),
    ]
    print("| phase | SIGINT after s | exit latency s | exit | last line |")
    print("|---|---:|---:|---:|---|")
    for phase, cmd, delay in cases:
        lat, rc, last = _interrupt(cmd, delay)
        print(f"| {phase} | {delay:g} | {lat:.2f} | {rc} | {last} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("overshoot", "ctrl-c"))
    ap.add_argument("--limits", type=float, nargs="+", default=[5.0, 20.0, 60.0])
    ap.add_argument("--only", nargs="*", default=None, help="instances whose name contains one of these")
    args = ap.parse_args()
    if args.what == "overshoot":
        overshoot(args.limits, args.only)
    else:
        ctrl_c()


if __name__ == "__main__":
    main()
