"""Stronger secrecy: k, spread, sensitive regions, knows_task in files, plans, the verifier, messages."""

from __future__ import annotations

import json

import pytest

import opaqueplan
from opaqueplan.errors import EngineError, InfeasibleError, ScenarioError
from opaqueplan.examples import PAPER_YAML
from opaqueplan.plan import Plan
from opaqueplan.verify import verify
from opaqueplan.workspace import Workspace

PAPER_PLAN = {
    "horizon": 4,
    "robots": {"r1": {"firings": ["t3", "t17", "t18", "t15"]}, "r2": {"firings": ["t48", "t40"]}},
}


def paper(security: str) -> opaqueplan.Problem:
    return opaqueplan.loads(PAPER_YAML.replace("security: {secret: [r1], hide: final}", security))


def test_scenario_keys_reach_the_problem():
    p = paper("security: {secret: {r1: {k: 3, spread: 2}, r2: null}, sensitive: [P5], intruder: {knows_task: true}}")
    assert p.secret == ("r1", "r2") and p.knows_task
    assert p.secrecy_of("r1").k == 3 and p.secrecy_of("r1").spread == 2.0 and p.secrecy_of("r1").sensitive == ("P5",)
    assert p.secrecy_of("r2").k == 2 and p.secrecy_of("r2").spread is None and p.secrecy_of("r2").sensitive == ("P5",)


def test_papers_plan_hides_r1_among_two_cells_two_cells_apart():
    p = paper("security: {secret: [r1], spread: 2}")
    report = verify(p, Plan.from_dict(PAPER_PLAN, p))
    assert report.ok, report.errors
    s = report.secrecy["r1"]
    assert s.cells == ("s6", "s14") and s.others == 1 and s.max_distance == 2.0
    assert s.line() == "r1: hidden among 2 cells, up to 2.0 cells away"
    assert report.to_dict()["secrecy"]["r1"]["estimate"] == ["s6", "s14"]
    away = verify(paper("security: {secret: [r1], sensitive: [P2]}"), Plan.from_dict(PAPER_PLAN, p))
    assert away.secrecy["r1"].line() == "r1: hidden among 2 cells, up to 2.0 cells away; no sign it entered P2"


@pytest.mark.parametrize(
    ("security", "message"),
    [
        (
            "{secret: [r1], k: 3}",
            r"r1: the intruder's estimate of r1's final cell is \{s6, s14\}: 1 other cell, "
            r"k = 3 needs 2",
        ),
        (
            "{secret: [r1], spread: 2.5}",
            r"r1: every cell of r1's estimate lies within 2.0 cells of its final cell; "
            r"spread 2.5 needs one at least 2.5 cells away",
        ),
        (
            "{secret: [r1], sensitive: [P3]}",
            r"estimate of r1's final cell is \{s6\} \(its alternatives avoid P3\): "
            r"0 other cells, k = 2 needs 1",
        ),
    ],
)
def test_the_verifier_rejects_what_the_stronger_notions_forbid(security, message):
    p = paper(f"security: {security}")
    report = verify(p, Plan.from_dict(PAPER_PLAN, p))
    assert not report.ok
    assert any(__import__("re").search(message, e) for e in report.errors), report.errors


def test_a_sensitive_start_cannot_be_hidden():
    p = opaqueplan.loads(
        PAPER_YAML.replace("P6: [s11]", "P6: [s11], S: [s1]").replace(
            "security: {secret: [r1], hide: final}", "security: {secret: [r1], sensitive: [S]}"
        )
    )
    report = verify(p, Plan.from_dict(PAPER_PLAN, p))
    assert report.secrecy["r1"].cells == ()
    assert "r1: starts in sensitive region S, so no innocent explanation exists" in report.errors


def test_paper_ilp_refuses_the_new_options_with_exit_2(write, cli):
    path = write(PAPER_YAML.replace("hide: final}", "hide: final, k: 3}"))
    with pytest.raises(EngineError, match=r"engine paper-ilp: security\.k goes beyond the paper's model; "
                                          r"use engine search or ilp"):
        opaqueplan.solve(opaqueplan.load(path), engine="paper-ilp")
    r = cli("solve", path, "--engine", "paper-ilp")
    assert r.code == 2 and r.err.count("\n") == 1 and "engine paper-ilp: security.k" in r.err
    assert "use engine search or ilp" in r.err


def test_knows_task_without_forbidden_cells_is_the_papers_notion():
    p = opaqueplan.loads(
        PAPER_YAML.replace(" & !visit(P5)", "").replace("hide: final}", "intruder: {knows_task: true}}")
    )
    assert opaqueplan.solve(p, engine="paper-ilp").cost == 6


def test_k_minus_1_twins_are_written_and_read_back():
    p = paper("security: {secret: [r1], k: 2}")
    plan = Plan.from_dict(PAPER_PLAN, p)
    r1 = plan.robot("r1").path
    twin = ["s1", "s1", "s5", "s5", "s9", "s9", "s13", "s13", "s14"]
    data = json.loads(plan.to_json())
    data["robots"]["r1"]["twins"] = [{"path": twin}, {"path": twin}]
    back = Plan.from_dict(data, p)
    assert [t.final for t in back.robot("r1").twins] == ["s14", "s14"] and back.robot("r1").path == r1
    assert "r1's twins 1 and 2 have the same final cell s14" in verify(p, back).errors
    data["robots"]["r1"]["twin"] = {"path": twin}
    with pytest.raises(ScenarioError, match=r"robots\.r1: give 'twin' \(one\) or 'twins' \(a list\), not both"):
        Plan.from_dict(data, p)
    del data["robots"]["r1"]["twins"]
    assert Plan.from_dict(data, p).robot("r1").twin.final == "s14"  # plans with one twin still read


def test_a_spread_needs_coordinates():
    ws = Workspace.graph(["a", "b", "c"], [("a", "b"), ("b", "c")])
    with pytest.raises(ScenarioError, match=r"security\.spread: the workspace is a graph without coords"):
        opaqueplan.Problem.create(
            ws,
            robots={"r1": "a"},
            secret=["r1"],
            spread=1.0,
            horizon=2,
            observation=opaqueplan.ObservationModel("cell"),
        )


def test_long_estimates_are_shortened_in_the_summary_only():
    from opaqueplan.secrecy import shorten_cells

    cells = [f"s{i}" for i in range(1, 21)]
    assert shorten_cells(cells) == "{s1, s2, s3, s4, s5, s6, s7, s8, ...} (20 cells)"
    assert shorten_cells(cells[:3]) == "{s1, s2, s3}"


@pytest.mark.parametrize(
    ("security", "h", "reason"),
    [
        (
            "{secret: [r1], k: 9}",
            2,
            "secret robot r1 needs 9 cells in the intruder's estimate, but its alternatives "
            "reach only 6 cells within horizon 2 (from horizon 3 they reach 9)",
        ),
        (
            "{secret: [r1], spread: 4.5}",
            3,
            "secret robot r1 cannot be hidden 4.5 cells away within horizon 3: no cell "
            "it can end in lies that far from one its alternatives can end in at any "
            "horizon",
        ),
        (
            "{secret: [r1], sensitive: [S]}",
            4,
            "secret robot r1 starts in sensitive region S: every trajectory from "
            "there enters it, so no innocent explanation exists at any horizon",
        ),
    ],
)
@pytest.mark.parametrize("engine", ["search", "ilp"])
def test_infeasible_plans_name_the_stronger_cause(security, h, reason, engine):
    text = PAPER_YAML.replace("P6: [s11]", "P6: [s11], S: [s1]").replace("horizon: 4", f"horizon: {h}")
    p = opaqueplan.loads(text.replace("security: {secret: [r1], hide: final}", f"security: {security}"))
    with pytest.raises(InfeasibleError) as info:
        opaqueplan.solve(p, engine=engine)
    assert reason in info.value.reasons


@pytest.mark.parametrize("engine", ["search", "ilp"])
def test_k3_plans_carry_two_twins_with_different_finals(engine):
    plan = opaqueplan.solve(paper("security: {secret: [r1], k: 3}"), engine=engine)
    r1 = plan.robot("r1")
    assert plan.cost == 8 and len(r1.twins) == 2
    assert len({t.final for t in r1.twins} | {r1.final}) == 3
    assert plan.report.secrecy["r1"].line().startswith("r1: hidden among 3 cells")
    back = Plan.from_dict(json.loads(plan.to_json()), plan_problem := paper("security: {secret: [r1], k: 3}"))
    assert [t.final for t in back.robot("r1").twins] == [t.final for t in r1.twins]
    assert verify(plan_problem, back).ok


def test_every_twin_is_drawn_dashed():
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    from opaqueplan.plot import plot_plan

    p = paper("security: {secret: [r1], k: 3}")
    plan = opaqueplan.solve(p, engine="search", price=False)
    fig = plot_plan(p, plan)
    ax = fig.axes[0]
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() not in ("-", "None", "") and len(ln.get_xdata()) > 1]
    assert len(dashed) >= 2  # one dashed line per twin
    assert "r1 twins (2)" in [t.get_text() for t in ax.get_legend().get_texts()]
    import matplotlib.pyplot as plt

    plt.close(fig)


@pytest.mark.parametrize("engine", ["search", "ilp"])
def test_a_k_that_no_path_meets_is_named_not_the_papers_reason(engine):
    """In one column every move shows e1: the alternatives end on the robot's row parity, 2 cells of 4.

    k = 2 hides the robot; k = 3 cannot, although the alternatives reach every cell.
    """
    text = "workspace: {grid: {rows: 4, cols: 1}}\nobservation: {labels: column}\nrobots: {r1: s1}\nhorizon: 4\n"
    assert opaqueplan.solve(opaqueplan.loads(text + "security: {secret: [r1]}\n"), engine=engine).cost == 2
    with pytest.raises(InfeasibleError) as info:
        opaqueplan.solve(opaqueplan.loads(text + "security: {secret: [r1], k: 3}\n"), engine=engine)
    assert info.value.reasons == (
        "secret robot r1 cannot be hidden as asked (k = 3) on any path at any horizon: no trajectory "
        "leaves the intruder an estimate of its final cell that meets it",
    )


def test_the_summary_lists_several_sensitive_regions_in_words():
    from opaqueplan.verify import SecrecyReport

    report = SecrecyReport("r1", ("s1", "s2"), "s1", 1, 1.0, "cells", sensitive=("vault", "dock"))
    assert report.line() == "r1: hidden among 2 cells, up to 1.0 cells away; no sign it entered vault or dock"
    bare = SecrecyReport("r1", (), "s1", 0, None, "cells", sensitive=("vault", "dock"), failures=("none",))
    assert bare.line().endswith("; no innocent explanation avoids vault and dock")
