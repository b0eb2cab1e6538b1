"""The relative gap between an objective and a bound (no solver needed, so it loads nothing heavy)."""

from __future__ import annotations

import math


def relative_gap(objective: float | None, bound: float | None) -> float | None:
    """``|objective - bound| / |objective|`` (0 when both are 0), HiGHS's definition."""
    if objective is None or bound is None or not math.isfinite(bound):
        return None
    if objective == bound:
        return 0.0
    return abs(objective - bound) / max(abs(objective), 1e-9)
