"""Plans: JSON round trip, summary text."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

import opaqueplan
from opaqueplan.errors import ScenarioError
from opaqueplan.examples import paper_problem
from opaqueplan.plan import Plan


def test_json_round_trip_keeps_paths_twins_and_cost():
    p = paper_problem()
    plan = opaqueplan.solve(p, engine="paper-ilp")
    back = Plan.from_dict(json.loads(plan.to_json()), p)
    assert [r.path for r in back.robots] == [r.path for r in plan.robots]
    assert back.robot("r1").twin == plan.robot("r1").twin
    assert back.cost == plan.cost == 6 and back.horizon == 4
    assert opaqueplan.verify(p, back).ok


def test_summary_of_a_plan_stopped_by_a_limit_shows_the_gap():
    p = paper_problem()
    plan = opaqueplan.solve(p, engine="paper-ilp", price=False)
    stopped = replace(plan, status="feasible", stats=replace(plan.stats, gap=0.25, bound=4.5))
    assert stopped.summary().splitlines()[0] == (
        "status feasible, cost 6 (gap 25.0%, lower bound 4.5), horizon 4, engine paper-ilp"
    )
    assert plan.summary().splitlines()[0] == "status optimal, cost 6, horizon 4, engine paper-ilp"
    # the price of secrecy: the same task without secret robots costs 4 (the paper's Table)
    priced = opaqueplan.solve(p, engine="paper-ilp")
    assert priced.plain_cost == 4 and json.loads(priced.to_json())["cost_without_secrecy"] == 4
    assert priced.summary().splitlines()[0] == "status optimal, cost 6 (secrecy adds 2), horizon 4, engine paper-ilp"
    assert replace(stopped, plain_cost=4.0).summary().startswith("status feasible, cost 6 (secrecy adds 0.5 to 2) (gap")
    unbounded = replace(stopped, stats=replace(plan.stats, gap=float("inf"), bound=float("-inf")))
    assert unbounded.summary().startswith("status feasible, cost 6 (no lower bound yet), horizon 4")
    d = json.loads(unbounded.to_json())  # strict JSON: no Infinity
    assert d["stats"]["gap"] is None and d["stats"]["bound"] is None


def test_summary_lists_firings_paths_twin_and_estimate():
    p = paper_problem()
    plan = Plan.from_dict(
        {"horizon": 4, "robots": {"r1": {"firings": ["t3", "t17", "t18", "t15"]}, "r2": {"firings": ["t48", "t40"]}}},
        p,
    )
    text = plan.with_report(opaqueplan.verify(p, plan)).summary()
    assert "r1 (secret): s1 -> s6, firings: t3 t17 t18 t15" in text
    assert "  path: s1 s5 s9 s5 s6" in text
    assert "intruder's estimate of its final cell: {s6, s14}" in text
    assert "r2: s16 -> s11, firings: t48 t40" in text


def test_a_plan_file_horizon_over_the_largest_is_refused_before_any_path_is_built():
    data = {"horizon": 2**42, "robots": {"r1": {"firings": ["t3"]}, "r2": {"firings": []}}}
    with pytest.raises(ScenarioError, match=r"plan: horizon: 4398046511104 is over the largest horizon, 10000"):
        Plan.from_dict(data, paper_problem())
