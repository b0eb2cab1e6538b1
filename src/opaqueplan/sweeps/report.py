"""The report of a results file: a markdown table and plots.

- the price of secrecy (cost minus the cost without secrecy) against the
  number of secret robots and against every other numeric ``security.*``
  axis (``security.k``, ``security.spread``, ...);
- the success rate (a plan within the time limit) against the number of
  robots, per engine, the way MAPF papers show it;
- the distribution of the run times per engine.

Examples
--------
>>> rows = [{"scenario": "a.yaml", "param.security.secret": s, "status": "optimal", "cost": 4.0 + 2 * s,
...          "cost_open": 4.0, "price": 2.0 * s, "total_s": 0.1, "engine": "search", "secret": s, "robots": 2}
...         for s in (0, 1)]
>>> table = markdown(rows).splitlines()
>>> table[0]
'2 optimal (2 cases)'
>>> table[2].split(" | ")[:4], table[-1].split(" | ")[:3], table[-1].split(" | ")[8:11]
(['| scenario', 'security.secret', 'cases', 'solved'], ['| a.yaml', '1', '1'], ['2', '50', '0.1'])
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from .results import read_results

SOLVED = ("optimal", "feasible")
MAX_LINES = 8


def write_report(results: str | Path, out_dir: str | Path) -> list[Path]:
    """Write ``report.md`` and the plots that the results have axes for; return the files written."""
    from ..plot import _pyplot

    results, out_dir = Path(results), Path(out_dir)
    if not results.exists():
        raise ScenarioError(f"results: no such file {str(results)!r}")
    records = sort_records(read_results(results))
    if not records:
        raise ScenarioError(f"results: {str(results)!r} holds no records")
    if not out_dir.parent.exists():
        raise ScenarioError(f"--output: folder {str(out_dir.parent)!r} does not exist")
    out_dir.mkdir(exist_ok=True)
    plt = _pyplot()
    written: list[Path] = []
    figures = []
    for column, label in price_axes(records):
        path = out_dir / f"price-vs-{label.replace('.', '-').replace(' ', '-')}.png"
        _save(plt, _price_plot(plt, records, column, label), path, written)
        figures.append(path)
    if len({r.get("robots") for r in records if r.get("robots") is not None}) > 1:
        _save(plt, _success_plot(plt, records), out_dir / "success-vs-robots.png", written)
    if any(isinstance(r.get("total_s"), int | float) for r in records):
        _save(plt, _runtime_plot(plt, records), out_dir / "runtime-per-engine.png", written)
    text = f"# Sweep report: {results.name}\n\n{markdown(records)}\n"
    text += "".join(f"\n![{p.stem}]({p.name})\n" for p in written)
    md = out_dir / "report.md"
    md.write_text(text, encoding="utf-8")
    return [md, *written]


def sort_records(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """By scenario, then by each axis (numbers by value), so tables and legends keep the axes' order."""
    columns = ["scenario", *_param_columns(records)]

    def key(r: dict[str, Any]) -> tuple:
        return tuple((0, r[c], "") if _num(r.get(c)) else (1, 0, str(r.get(c))) for c in columns)

    return sorted(records, key=key)


def _save(plt, fig, path: Path, written: list[Path]) -> None:
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    written.append(path)


def price_axes(records: list[dict[str, Any]]) -> list[tuple[str, str]]:
    """(column, label) of each axis the price of secrecy is drawn against: those with several values."""
    axes = []
    if len({r.get("secret") for r in records if r.get("secret") is not None}) > 1:
        axes.append(("secret", "secret robots"))
    for c in _param_columns(records):
        name = c.removeprefix("param.")
        if name.startswith("security.") and name != "security.secret" and len(_numbers(records, c)) > 1:
            axes.append((c, name))
    return axes


def _param_columns(records: list[dict[str, Any]]) -> list[str]:
    seen: dict[str, None] = {}
    for r in records:
        seen.update(dict.fromkeys(k for k in r if k.startswith("param.")))
    return list(seen)


def _numbers(records: list[dict[str, Any]], column: str) -> set[float]:
    return {r[column] for r in records if isinstance(r.get(column), int | float) and not isinstance(r[column], bool)}


def _lines(records: list[dict[str, Any]], skip: tuple[str, ...]) -> dict[str, list[dict[str, Any]]]:
    """Records by line of a plot: scenario and engine, and the other axes if that stays readable
    (else one other axis, the others pooled; else none)."""
    varying = [
        c
        for c in _param_columns(records)
        if c not in skip and c != "param.seed" and len({str(r.get(c)) for r in records}) > 1
    ]
    keys = ["scenario", "engine", *varying]
    tries = [keys, *(["scenario", "engine", c] for c in varying), ["scenario", "engine"], ["scenario"]]
    for use in tries:
        groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for r in records:
            shown = [
                f"{k.rsplit('.', 1)[-1]}={r.get(k)}" if k.startswith("param.") else _short(k, r.get(k))
                for k in use
                if len({str(x.get(k)) for x in records}) > 1 or k == "scenario"
            ]
            groups[", ".join(shown)].append(r)
        if len(groups) <= MAX_LINES:
            return dict(groups)
    return dict(groups)


def _short(key: str, value: object) -> str:
    """A scenario by its file's stem (``random-32-32-10``), anything else as it is."""
    return Path(str(value)).stem if key == "scenario" else str(value)


def _price_plot(plt, records: list[dict[str, Any]], column: str, label: str):
    fig, ax = plt.subplots(figsize=(6, 4))
    skip = (column, "param.security.secret", "param.robots.count") if column == "secret" else (column,)
    for name, rows in _lines(records, skip).items():
        points = defaultdict(list)
        for r in rows:
            if isinstance(r.get(column), int | float) and isinstance(r.get("price"), int | float):
                points[r[column]].append(r["price"])
        if points:
            xs = sorted(points)
            spread = [statistics.stdev(points[x]) if len(points[x]) > 1 else 0.0 for x in xs]
            mean = [statistics.fmean(points[x]) for x in xs]
            ax.errorbar(xs, mean, yerr=spread, marker="o", capsize=3, label=name)
    _integer_ticks(ax, records, column)
    ax.set_xlabel(f"number of {label}" if column == "secret" else label)
    ax.set_ylabel("price of secrecy (extra cost; mean, std)")
    ax.set_title("Price of secrecy (no point where no case had a plan)", fontsize=11)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _integer_ticks(ax, records: list[dict[str, Any]], column: str) -> None:
    """Whole-number ticks on an axis of counts (robots, k)."""
    if all(isinstance(v, int) for v in _numbers(records, column)):
        from matplotlib.ticker import MaxNLocator

        ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def _success_plot(plt, records: list[dict[str, Any]]):
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, rows in _lines(records, ("param.robots.count", "param.security.secret")).items():
        tally: dict[int, list[bool]] = defaultdict(list)
        for r in rows:
            if r.get("robots") is not None:
                tally[r["robots"]].append(r.get("status") in SOLVED)
        xs = sorted(tally)
        ax.plot(xs, [100 * sum(tally[x]) / len(tally[x]) for x in xs], marker="o", label=name)
    _integer_ticks(ax, records, "robots")
    limits = sorted({r["time_limit"] for r in records if isinstance(r.get("time_limit"), int | float)})
    ax.set_title("Success rate" + (f" (time limit {', '.join(f'{t:g}' for t in limits)} s)" if limits else ""))
    ax.set_xlabel("number of robots")
    ax.set_ylabel("cases with a plan (%)")
    ax.set_ylim(-5, 105)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _runtime_plot(plt, records: list[dict[str, Any]]):
    fig, ax = plt.subplots(figsize=(6, 4))
    per: dict[str, list[float]] = defaultdict(list)
    for r in records:
        if isinstance(r.get("total_s"), int | float):
            per[str(r.get("engine") or r.get("param.engine") or "?")].append(max(r["total_s"], 1e-3))
    names = sorted(per)
    ax.boxplot([per[n] for n in names], tick_labels=names)
    ax.set_yscale("log")
    ax.set_ylabel("seconds per case (load and solve)")
    ax.set_title("Run time per engine")
    ax.grid(alpha=0.3, axis="y")
    return fig


def markdown(records: list[dict[str, Any]]) -> str:
    """One row per scenario and setting of the axes (seeds pooled): counts, mean costs, price, times."""
    params = [c for c in _param_columns(records) if c != "param.seed"]
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        groups[(r.get("scenario"), *(str(r.get(c)) for c in params))].append(r)
    head = ["scenario", *(c.removeprefix("param.") for c in params), "cases", "solved", "infeasible", "failed"]
    head += ["cost", "cost without secrecy", "price", "price %", "median s", "peak MB"]
    statuses = defaultdict(int)
    for r in records:
        statuses[str(r.get("status"))] += 1
    lines = [", ".join(f"{n} {s}" for s, n in sorted(statuses.items())) + f" ({len(records)} cases)", ""]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, rows in groups.items():
        solved = [r for r in rows if r.get("status") in SOLVED]
        failed = sum(r.get("status") in ("error", "time_limit") for r in rows)
        infeasible = sum(r.get("status") == "infeasible" for r in rows)
        cost, open_, price = (_mean(solved, k) for k in ("cost", "cost_open", "price"))
        rel = [r["price"] / r["cost_open"] for r in solved if _num(r.get("price")) and _nonzero(r.get("cost_open"))]
        cells = [*map(str, key), str(len(rows)), str(len(solved)), str(infeasible), str(failed)]
        cells += [_fmt(cost), _fmt(open_), _fmt(price), _fmt(100 * statistics.fmean(rel)) if rel else "-"]
        times = [r["total_s"] for r in rows if _num(r.get("total_s"))]
        mem = [r["peak_mem_mb"] for r in rows if _num(r.get("peak_mem_mb"))]
        cells += [f"{statistics.median(times):.3g}" if times else "-", f"{max(mem):.0f}" if mem else "-"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _num(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and v == v  # NaN is no number


def _nonzero(v: object) -> bool:
    return _num(v) and v != 0


def _mean(rows: list[dict[str, Any]], key: str) -> float | None:
    values = [r[key] for r in rows if _num(r.get(key))]
    return statistics.fmean(values) if values else None


def _fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.4g}"
