"""The paper's Fig. 3: Example 1 with R_s = {r1}, {r2} and {r1, r2}, side by side.

Run from the repository root: python examples/fig3.py docs/img/paper-fig3.png
"""

from __future__ import annotations

import sys

from opaqueplan import paper_problem, solve
from opaqueplan.plot import save_panels

panels = []
for tag, secret in (("(a) R_s = {r1}", ("r1",)), ("(b) R_s = {r2}", ("r2",)), ("(c) R_s = {r1, r2}", ("r1", "r2"))):
    problem = paper_problem(secret=secret)
    plan = solve(problem, engine="paper-ilp")
    panels.append((problem, plan, f"{tag}: cost {plan.cost:g}"))
save_panels(panels, sys.argv[1] if len(sys.argv) > 1 else "paper-fig3.png")
