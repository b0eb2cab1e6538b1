"""Why there is no plan: :func:`explain`, whose home is :mod:`opaqueplan.engines.search.explain`.

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> explain(paper_problem(secret=("r1",), horizon=3))[0].endswith("horizon 4 works (cost 6)")
True
"""

from __future__ import annotations

from .engines.search.explain import arrival, explain

__all__ = ["arrival", "explain"]
