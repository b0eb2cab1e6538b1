"""Stronger secrecy with the search engine: the paper's notion against k = 3, a spread, knows_task.

Each row is one whole ``opaqueplan solve SCENARIO --engine search`` process
(start-up, loading, the estimate program, the verifier, the extra solve for
the price of secrecy), stopped after ``--timeout`` seconds; peak memory is
the child's maximum resident set size. The scenarios are
``data/scenarios/movingai-random-32-32-10-s1.yaml`` (10 robots, 3 secret,
h = 30) and its ``secrecy-*`` variants.

Usage::

    python benchmarks/bench_secrecy.py [--timeout 120]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).parent / "data" / "scenarios"
CASES = [
    ("k = 2 (the paper's)", "movingai-random-32-32-10-s1.yaml"),
    ("k = 3", "secrecy-random-32-32-10-k3.yaml"),
    ("k = 3, spread 5", "secrecy-random-32-32-10-spread5.yaml"),
    ("k = 3, knows_task", "secrecy-random-32-32-10-knows.yaml"),
]


def run(path: Path, timeout: float) -> tuple[str, float, float]:
    """(outcome, seconds, peak MiB) of one CLI process."""
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "opaqueplan.cli", "solve", str(path), "--engine", "search"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ)
    try:
        out, err = proc.communicate(timeout=timeout)
        first = next((ln for ln in out.splitlines() if ln.startswith("status")), err.strip().splitlines()[-1:])
        outcome = first if isinstance(first, str) else " ".join(first)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        outcome = f"stopped after {timeout:g} s"
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return outcome, time.perf_counter() - t0, peak


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=120.0)
    args = ap.parse_args()
    print("| secrecy | CLI s | peak MiB (max so far) | outcome |")
    print("|---|---:|---:|---|")
    for what, name in CASES:
        outcome, secs, peak = run(HERE / name, args.timeout)
        print(f"| {what} | {secs:.1f} | {peak:.0f} | {outcome} |", flush=True)


if __name__ == "__main__":
    main()
