"""The verifier: the paper's plan passes, an exposed secret robot fails, tampering is caught."""

from __future__ import annotations

import json

import pytest

import opaqueplan
from opaqueplan.examples import paper_problem
from opaqueplan.plan import Plan
from opaqueplan.verify import timed_estimate, untimed_estimate, verify

PAPER_PLAN = {
    "horizon": 4,
    "robots": {"r1": {"firings": ["t3", "t17", "t18", "t15"]}, "r2": {"firings": ["t48", "t40"]}},
}
STRAIGHT = {"horizon": 4, "robots": {"r1": {"firings": ["t3", "t15"]}, "r2": {"firings": ["t48", "t40"]}}}


def test_papers_plan_is_feasible_with_estimate_s6_s14():
    p = paper_problem()
    plan = Plan.from_dict(PAPER_PLAN, p)
    assert plan.robot("r1").path == ("s1", "s1", "s5", "s5", "s9", "s9", "s5", "s5", "s6")
    r = verify(p, plan)
    assert r.ok, r.errors
    assert r.cost == 6 and r.task_satisfied
    assert r.estimates == {"r1": ("s6", "s14")}
    assert set(r.estimates["r1"]) <= set(r.untimed_estimates["r1"])


def test_straight_path_exposes_r1():
    p = paper_problem()
    r = verify(p, Plan.from_dict(STRAIGHT, p))
    assert not r.ok and r.task_satisfied and r.cost == 4
    assert r.estimates["r1"] == ("s6",)
    assert any("the intruder knows r1's final cell" in e for e in r.errors)


def test_the_same_plan_is_fine_without_secret_robots():
    p = paper_problem(secret=())
    assert verify(p, Plan.from_dict(STRAIGHT, p)).ok


def _plan_dict(**changes):
    plan = opaqueplan.solve(paper_problem(), engine="paper-ilp")
    d = json.loads(plan.to_json())
    for key, value in changes.items():
        d["robots"]["r1"][key] = value
    return d


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        ({"path": ["s1", "s2", "s2", "s3", "s3", "s7", "s7", "s6", "s6"]}, r"the task .* is not fulfilled"),
        ({"path": ["s1", "s5", "s5", "s9", "s9", "s5", "s5", "s6", "s6"]}, r"sub-step 1 is unobservable-only"),
        ({"path": ["s1", "s1", "s6", "s6", "s6", "s6", "s6", "s6", "s6"]}, r"no transition moves s1 -> s6"),
        ({"path": ["s1", "s1", "s5", "s5", "s6"]}, r"the path has 5 markings, horizon 4 needs 9"),
        ({"twin": {"path": ["s1", "s1", "s5", "s5", "s9", "s9", "s5", "s5", "s6"]}}, r"twin: ends in s6, the same"),
        (
            {"twin": {"path": ["s1", "s1", "s2", "s2", "s3", "s3", "s4", "s4", "s4"]}},
            r"twin: at sub-step 2 the intruder sees e2",
        ),
    ],
)
def test_tampered_plans_are_rejected(change, pattern):
    p = paper_problem()
    d = _plan_dict(**change)
    r = verify(p, Plan.from_dict(d, p))
    assert not r.ok
    assert any(__import__("re").search(pattern, e) for e in r.errors), r.errors


def test_claimed_cost_is_checked():
    p = paper_problem()
    plan = Plan.from_dict(PAPER_PLAN, p)
    from dataclasses import replace

    r = verify(p, replace(plan, cost=5.0))
    assert any("claims cost 5" in e for e in r.errors)


def test_initial_mode_estimate_runs_backwards():
    p = paper_problem(hide="initial")
    net = p.net
    ix = p.workspace.index
    # One e2 move at sub-step 2 ending in s6: every neighbour of s6 could have been the start,
    # and no unobservable move (only those into s8 are) can precede it.
    obs = [None, net.alphabet.index("e2")]
    est = timed_estimate(net, obs, ix["s6"], "initial")
    assert {net.places[c] for c in est} == {"s2", "s5", "s7", "s10"}
    assert {net.places[c] for c in untimed_estimate(net, [net.alphabet.index("e2")], ix["s6"], "initial")} >= {
        "s5",
        "s2",
    }
