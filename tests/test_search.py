"""The search engine: reference optima, general formulas, automatic horizon, infeasibility explained."""

from __future__ import annotations

import numpy as np
import pytest

import opaqueplan
from opaqueplan.api import pick_engine
from opaqueplan.engines.search import RobotDP, Solver, combine, compile_problem, estimate_states
from opaqueplan.errors import InfeasibleError
from opaqueplan.examples import REFERENCE, paper_problem
from opaqueplan.explain import arrival, explain
from opaqueplan.observation import ObservationModel
from opaqueplan.problem import Problem
from opaqueplan.spec import parse
from opaqueplan.workspace import Workspace


# -- reference values -------------------------------------------------------------------------
@pytest.mark.parametrize("ref", REFERENCE, ids=lambda r: r.name)
def test_reference_optima(ref):
    problem = ref.problem()
    if ref.optimum is None:
        with pytest.raises(InfeasibleError, match="no plan within horizon"):
            opaqueplan.solve(problem, engine="search")
        return
    plan = opaqueplan.solve(problem, engine="search")
    assert plan.cost == ref.optimum
    assert plan.status == "optimal" and plan.report.ok and plan.horizon == ref.horizon
    for r in plan.robots:
        assert len(r.path) == 2 * ref.horizon + 1
        if r.secret:
            assert r.twin is not None and len(r.intruder_estimate) >= 2
            if ref.hide == "final":
                assert r.twin.start == r.start and r.twin.final != r.final
            else:
                assert r.twin.final == r.final and r.twin.start != r.start


def test_paper_plan_hides_r1_among_two_final_cells():
    plan = opaqueplan.solve(paper_problem(secret=("r1",)), engine="search")
    r1 = plan.robot("r1")
    assert r1.final == "s6" and r1.twin.final in r1.intruder_estimate and "s6" in r1.intruder_estimate
    assert plan.robot("r2").final == "s11"


def test_auto_engine_is_search_on_the_paper_example():
    assert pick_engine(paper_problem(), "auto") == "search"
    assert pick_engine(paper_problem(), "paper-ilp") == "paper-ilp"
    assert estimate_states(paper_problem(secret=())) == 8 * 2 * 16  # 3 visit atoms (P5 is avoided), 2 starts, 16 cells


# -- general formulas -------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("task", "optimum"),
    [
        ("final(P4) -> visit(P3)", 0),  # nobody ends in P4: true at no cost
        ("!final(P4) & visit(P1)", 1),  # r1: s1 -> s5 and stay there
        ("(visit(P1) & final(P6)) | final(P4)", 2),  # r1: s1 -> s5 -> s6
        ("visit(P3) | final(P6)", 2),  # r2: s16 -> s15 -> s11
        ("!visit(P5) | final(P4)", 0),  # not a forbidden region: the disjunction is already true
        ("(final(P4) | visit(P6)) & !(visit(P1) | visit(P2))", 2),  # r1 via s2 to s6, avoiding s5
        ("true", 0),
    ],
)
def test_general_formulas(task, optimum):
    base = paper_problem(secret=())
    problem = base.replace(task=parse(task, base.regions))
    plan = opaqueplan.solve(problem, engine="search")
    assert plan.cost == optimum and plan.report.ok


def test_general_formula_with_a_secret_robot_matches_brute_force():
    # 2x3 grid, column labels, s5 silent; r1 secret must end in G or visit A, not both
    ws = Workspace.grid(2, 3)
    obs = ObservationModel("column", frozenset({ws.index["s5"]}))
    p = Problem.create(ws, {"r1": "s1"}, {"A": ["s3"], "G": ["s4"]},
                       "(visit(A) | final(G)) & !(visit(A) & final(G))", observation=obs, secret=("r1",), horizon=3)
    assert opaqueplan.solve(p, engine="search").cost == brute_force(p)


def brute_force(problem: Problem) -> float | None:
    """Least cost of one robot by enumerating its timed paths (and twins via the verifier's estimate)."""
    from opaqueplan.spec import evaluate
    from opaqueplan.verify import observations, timed_estimate

    net, h = problem.net, problem.horizon
    paths = [(problem.starts[0],)]
    for k in range(1, 2 * h + 1):
        paths = [p + (b,) for p in paths for b in [p[-1]] + [
            int(net.dst[t]) for t in range(net.n_transitions)
            if net.src[t] == p[-1] and bool(net.observable[t]) == (k % 2 == 0)]]
    best = None
    for p in paths:
        known = p[0] if problem.hide == "final" else p[-1]
        if problem.secret and len(timed_estimate(net, observations(net, p), known, problem.hide)) < 2:
            continue
        vis = {r for r, c in problem.regions.items() if any(x in c for x in p[1:])}
        fin = {r for r, c in problem.regions.items() if p[-1] in c}
        if evaluate(problem.task, vis, fin):
            cost = sum(problem.weights[net.move[(a, b)]] for a, b in zip(p, p[1:]) if a != b)
            best = cost if best is None else min(best, cost)
    return best


def test_forbidden_start_must_be_left_by_a_silent_move():
    # r1 starts inside the forbidden region; s2 is silent so it can leave at sub-step 1
    ws = Workspace.grid(1, 3)
    p = Problem.create(ws, {"r1": "s1"}, {"X": ["s1"], "G": ["s3"]}, "!visit(X) & final(G)",
                       observation=ObservationModel("column", frozenset({ws.index["s2"]})), horizon=2)
    plan = opaqueplan.solve(p, engine="search")
    assert plan.cost == 2 and plan.robot("r1").path[1] == "s2"
    with pytest.raises(InfeasibleError):  # without the silent cell it cannot leave in time
        opaqueplan.solve(p.replace(observation=ObservationModel("column"),
                                   net=type(p.net).build(ws, ObservationModel("column"))), engine="search")


def test_float_weights_are_exact():
    base = paper_problem(secret=("r1",))
    w = np.array(base.weights, dtype=float)
    w[:] = 0.5
    w.setflags(write=False)
    plan = opaqueplan.solve(base.replace(weights=w), engine="search")
    assert plan.cost == pytest.approx(3.0) and plan.report.ok


# -- building blocks --------------------------------------------------------------------------
def test_combine_picks_the_cheapest_union():
    inf = np.inf
    a = np.array([0.0, 2.0, inf, 5.0])  # robot 1: nothing (0), atom 0 (2), both atoms (5)
    b = np.array([0.0, inf, 1.0, inf])  # robot 2: nothing (0), atom 1 (1)
    truth = np.array([False, False, False, True])
    assert combine([a, b], truth, inf) == (3.0, [1, 2])
    assert combine([a, b], np.zeros(4, dtype=bool), inf)[0] == inf


def test_state_costs_never_rise_and_reach_a_fixed_point():
    model = compile_problem(paper_problem(secret=("r1",)))
    dp = RobotDP(model, 0, True)
    last = None
    while not dp.stationary:
        dp.step()
        if dp.layer >= 2 and dp.layer % 2 == 0:
            cost, _ = dp.table()
            if last is not None:
                assert np.all(cost <= last)
            last = cost
    frozen = dp.table()[0]
    for _ in range(6):
        dp.step()
    assert np.array_equal(dp.table()[0], frozen)


def test_arrival_counts_sub_steps_with_parity():
    model = compile_problem(paper_problem())
    arr = arrival(model, 0)
    assert arr[0] == 1  # waiting at the start counts from sub-step 1
    assert arr[1] == 2 and arr[4] == 2  # s2, s5: one observable move, at sub-step 2


def test_solver_answers_every_horizon_in_order():
    solver = Solver(paper_problem(secret=("r1",)))
    assert [solver.optimum(h)[0] for h in (1, 2, 3, 4, 5)] == [np.inf, np.inf, np.inf, 6.0, 6.0]


# -- automatic horizon ---------------------------------------------------------------------------
def test_auto_horizon_on_the_paper_example():
    plan = opaqueplan.solve(paper_problem(secret=("r1",)).replace(horizon=None), engine="search")
    assert (plan.horizon, plan.cost) == (4, 6.0) and plan.report.ok
    assert any("horizon auto: h = 4" in note for note in plan.stats.notes)


def test_auto_horizon_stops_at_the_lower_bound_without_secrecy():
    plan = opaqueplan.solve(paper_problem(secret=()).replace(horizon=None), engine="search")
    assert (plan.horizon, plan.cost) == (2, 4.0)
    assert any("lower bound" in note for note in plan.stats.notes)


def test_auto_horizon_for_an_ilp_engine_uses_the_proven_horizon():
    plan = opaqueplan.solve(paper_problem(secret=("r1", "r2")).replace(horizon=None), engine="paper-ilp")
    assert (plan.horizon, plan.cost, plan.engine) == (4, 8.0, "paper-ilp")


def test_auto_horizon_can_need_more_steps_for_a_cheaper_plan():
    # 2x3 grid: s1 -> s2 costs 5, so s1 s2 s3 (h = 2) costs 6 and the detour below (h = 4) costs 4
    p = Problem.create(Workspace.grid(2, 3), {"r1": "s1"}, {"G": ["s3"]}, "final(G)",
                       observation=ObservationModel("cell"), horizon=None, weights={"t1": 5})
    plan = opaqueplan.solve(p, engine="search")
    assert (plan.horizon, plan.cost) == (4, 4.0)
    costs = [opaqueplan.solve(p.replace(horizon=h), engine="search").cost for h in (2, 3, 4, 5)]
    assert costs == [6.0, 6.0, 4.0, 4.0]


# -- infeasibility explained ---------------------------------------------------------------------
def _why(problem: Problem) -> str:
    with pytest.raises(InfeasibleError) as info:
        opaqueplan.solve(problem, engine="search")
    assert "\n" not in str(info.value)
    return str(info.value)


def test_region_out_of_reach_names_the_horizon_that_would_do():
    p = paper_problem(secret=())
    msg = _why(p.replace(task=parse("visit(P3)", p.regions), horizon=1))
    assert msg == ("no plan within horizon 1: "
                   "no robot can reach region P3 within horizon 1 (the nearest needs horizon 3)")


def test_final_region_cut_off_by_forbidden_cells():
    p = Problem.create(Workspace.grid(1, 3), {"r1": "s1"}, {"X": ["s2"], "G": ["s3"]}, "!visit(X) & final(G)",
                       horizon=4)
    assert _why(p).endswith("final region G is cut off from every robot by forbidden cells (X)")


def test_region_not_connected_to_any_start():
    ws = Workspace.graph(["a", "b", "c"], [("a", "b")])
    p = Problem.create(ws, {"r1": "a"}, {"G": ["c"]}, "visit(G)", observation=ObservationModel("cell"), horizon=3)
    assert _why(p).endswith("region G is not connected to any robot's start")


def test_secret_robot_that_can_never_be_hidden():
    # every move shows its destination cell: the intruder always knows where r1 is
    p = Problem.create(Workspace.grid(1, 2), {"r1": "s1"}, {}, "true",
                       observation=ObservationModel("cell"), secret=("r1",), horizon=3)
    assert "secret robot r1 cannot be hidden on any path at any horizon" in _why(p)


def test_secret_robot_hidden_only_from_a_larger_horizon():
    ws = Workspace.grid(1, 3)
    p = Problem.create(ws, {"r1": "s1"}, {}, "true", observation=ObservationModel("column", frozenset({2})),
                       secret=("r1",), horizon=1)
    assert _why(p).endswith("secret robot r1 cannot be hidden within horizon 1 on any path (from horizon 2 it can)")
    plan = opaqueplan.solve(p.replace(horizon=2), engine="search")
    assert plan.cost == 1 and plan.robot("r1").twin.final == "s3"  # the twin slips silently into s3


def test_only_the_combination_fails():
    msg = _why(paper_problem(secret=("r1",), horizon=3))
    assert msg.endswith("but not all at once; horizon 4 works (cost 6)")


def test_task_false_whatever_the_robots_do():
    p = paper_problem(secret=())
    assert _why(p.replace(task=parse("final(P1) & !final(P1)", p.regions))).endswith("is false whatever the robots do")
    regions = {**p.regions, "Q": frozenset({p.workspace.index["s3"]})}  # Q lies inside the forbidden P5
    q = p.replace(regions=regions, task=parse("!visit(P5) & visit(Q)", regions))
    assert _why(q).endswith("can only hold if a robot visits Q, which lies in the forbidden region P5")


def test_infeasible_at_every_horizon_with_auto():
    p = Problem.create(Workspace.grid(1, 2), {"r1": "s1"}, {}, "true",
                       observation=ObservationModel("cell"), secret=("r1",), horizon=None)
    with pytest.raises(InfeasibleError, match="no plan at any horizon up to .*at any horizon"):
        opaqueplan.solve(p, engine="search")


def test_ilp_engines_get_the_same_explanation():
    with pytest.raises(InfeasibleError, match="horizon 4 works"):
        opaqueplan.solve(paper_problem(secret=("r1",), horizon=3), engine="paper-ilp")
    assert explain(paper_problem(secret=("r1",), horizon=3)) == (
        "each region can be reached and each secret robot hidden within horizon 3, but not all at once; "
        "horizon 4 works (cost 6)",
    )


def test_cli_prints_the_reason_and_exits_1(cli, write):
    path = write(
        "workspace: {grid: {rows: 1, cols: 3}}\n"
        "robots: {r1: s1}\n"
        "regions: {X: [s2], G: [s3]}\n"
        "task: '!visit(X) & final(G)'\n"
        "horizon: 3\n"
    )
    r = cli("solve", path, "--engine", "search")
    assert r.code == 1
    assert "error: no plan within horizon 3: final region G is cut off from every robot by forbidden cells (X)" in r.err
    r = cli("solve", path)
    assert r.code == 1 and "engine auto: using search" in r.out and "cut off" in r.err


def test_too_many_atoms_is_a_clear_error():
    from opaqueplan.errors import EngineError

    ws = Workspace.grid(4, 4)
    regions = {f"R{i}": [ws.cells[i]] for i in range(15)}
    task = " & ".join(f"visit(R{i})" for i in range(15))
    p = Problem.create(ws, {"r1": "s1"}, regions, task, horizon=2)
    with pytest.raises(EngineError, match="15 relevant atoms; at most 14"):
        opaqueplan.solve(p, engine="search")
    assert pick_engine(p, "auto") != "search"


def test_cli_horizon_auto_reports_the_horizon_used(cli):
    r = cli("example", "paper", "--horizon", "auto")
    assert r.code == 0
    assert "engine auto: using search" in r.out
    assert "status optimal, cost 6 (secrecy adds 2), horizon 4, engine search" in r.out
