"""A sweep on 1 worker against the same sweep on 2 workers, side by side.

    python benchmarks/sweep_workers.py                       # the 200-case sweep, 1 then 2 workers
    python benchmarks/sweep_workers.py --workers 1 2 4 --repeat 2

Each run starts from an empty results file (Parquet) in a temporary
folder, through the public API with the default local pool; the runs are
interleaved (1, 2, 1, 2, ...) so that each worker count sees the same load
on a shared machine, and the fastest run of each is kept. The records of
every run must agree (host fields aside), else the benchmark stops.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import opaqueplan
from opaqueplan.sweeps.run import HOST_FIELDS

HERE = Path(__file__).parent
SWEEP = HERE / "sweeps" / "random-32-32-10-200.yaml"


def run(workers: int, sweep: Path) -> tuple[float, list[dict]]:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        records = opaqueplan.sweep(sweep, Path(tmp) / "results.parquet", workers=workers)
        return time.perf_counter() - start, records


def same(records: list[dict]) -> list[tuple]:
    return sorted(tuple(sorted((k, str(v)) for k, v in r.items() if k not in HOST_FIELDS)) for r in records)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--sweep", type=Path, default=SWEEP)
    args = ap.parse_args()
    best: dict[int, float] = {}
    reference = None
    load = os.getloadavg()
    for _ in range(args.repeat):
        for w in args.workers:
            took, records = run(w, args.sweep)
            print(f"{w} worker(s): {len(records)} cases in {took:.1f} s", flush=True)
            reference = reference or same(records)
            if same(records) != reference:
                raise SystemExit("the records differ between runs")
            best[w] = min(best.get(w, took), took)
    statuses: dict[str, int] = {}
    for r in records:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    print(
        f"\n{len(records)} cases ({', '.join(f'{n} {s}' for s, n in sorted(statuses.items()))}); "
        f"{os.cpu_count()} cores; load average {load[0]:.1f} before, {os.getloadavg()[0]:.1f} after\n"
    )
    base = best[args.workers[0]]
    print("| workers | wall s | cases/s | speed-up |")
    print("|--------:|-------:|--------:|---------:|")
    for w in args.workers:
        print(f"| {w} | {best[w]:.1f} | {len(records) / best[w]:.2f} | {base / best[w]:.2f}x |")


if __name__ == "__main__":
    main()
