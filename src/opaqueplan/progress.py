"""Progress of long solves: incumbent, bound and gap as they change, on stderr.

The ILP engines pass ``SolveOptions.progress`` on to the solver backend,
which calls it with a dict ``{"incumbent", "bound", "gap", "time", "nodes"}``
(values may be None). :class:`ProgressPrinter` is such a callable that
prints one line per change with rich, throttled so that a flood of bound
updates does not flood the terminal.

Examples
--------
>>> import io
>>> from rich.console import Console
>>> out = io.StringIO()
>>> p = ProgressPrinter(Console(file=out, width=100), min_interval=0, after=0)
>>> p({"incumbent": 12.0, "bound": 9.5, "gap": 0.2083, "time": 1.5, "nodes": 3})
>>> print(out.getvalue().strip())
  1.5 s  incumbent 12  bound 9.5  gap 20.83%  nodes 3
"""

from __future__ import annotations

import time
from typing import Any


class ProgressPrinter:
    """Prints incumbent, bound and gap when the incumbent changes (or every ``min_interval`` s).

    Nothing is printed during the first ``after`` seconds of a solve.
    """

    def __init__(self, console: Any = None, min_interval: float = 1.0, after: float = 1.0) -> None:
        if console is None:
            from rich.console import Console

            console = Console(stderr=True, highlight=False)
        self.console = console
        self.min_interval = min_interval
        self.after = after  # quick solves stay silent: progress matters only on long ones
        self._last_time = -float("inf")
        self._last_incumbent: float | None = None

    def __call__(self, event: dict) -> None:
        inc, bnd, gap = event.get("incumbent"), event.get("bound"), event.get("gap")
        now = time.monotonic()
        if (event.get("time") or 0.0) < self.after:
            return
        if inc == self._last_incumbent and now - self._last_time < self.min_interval:
            return
        self._last_time, self._last_incumbent = now, inc
        parts = [f"{event.get('time') or 0.0:5.1f} s"]
        parts.append(f"incumbent {inc:g}" if inc is not None else "no incumbent yet")
        if bnd is not None:
            parts.append(f"bound {bnd:g}")
        if gap is not None:
            parts.append(f"gap {100 * gap:.2f}%")
        if event.get("nodes") is not None:
            parts.append(f"nodes {event['nodes']}")
        self.console.print("  ".join(parts), markup=False, highlight=False)
