"""Hostile files (tests/data/hostile/): every one ends in a clean result or one line naming what is wrong."""

from __future__ import annotations

import os
import re
import shutil

import pytest

from .conftest import DATA

HOSTILE = DATA / "hostile"


def _one_line(r, code: int, pattern: str) -> None:
    lines = r.err.strip().splitlines()
    assert r.code == code, (r.code, r.err, r.out)
    assert len(lines) == 1 and len(lines[0]) < 1100, r.err[:2000]
    assert re.search(pattern, lines[0]), lines[0]


@pytest.mark.parametrize(
    ("name", "pattern"),
    [
        ("duplicate-robot.yaml", r"line 2: duplicate key 'r1' in robots"),
        ("duplicate-top-key.yaml", r"line 6: duplicate key 'horizon'"),
        ("alias-bomb.yaml", r"aliases expand it to more than 10,000,000 values"),
        ("alias-cycle.yaml", r"alias refers to the list or mapping that contains it"),
        ("huge-integer.yaml", r"line 5: an integer of 5000 digits is out of range"),
        ("long-integer.yaml", r"the integer 123456789012345678901234567890 is out of range"),
        ("huge-horizon.yaml", r"horizon: 1000000000 is over the largest horizon, 10000"),
        ("nan-weight.yaml", r"weights.t1: Input should be a finite number"),
        ("inf-weight.yaml", r"weights.t1: Input should be a finite number"),
        ("nan-box.yaml", r"regions.G.0.rect.2: Input should be a finite number"),
        ("deep-yaml.yaml", r"the YAML is nested too deeply"),
        ("deep-negation.yaml", r"task: the formula nests operators more than 200 deep"),
        ("deep-implication.yaml", r"task: the formula nests operators more than 200 deep"),
        ("bad-move.yaml", r"observation.per_transition: 's1 -> s4' is not a move of the workspace"),
        ("map-body-longer.yaml", r"body-longer.map' says height 2, but its body has 3 rows"),
        ("map-row-wider.yaml", r"row-wider.map' says width 3, but row 1 of its body has 4 characters"),
        ("long-key.yaml", r"robots.r1: unknown cell 'kkkkk.*\.\.\.' \(100000 characters\)"),
        ("python-tag.yaml", r"could not determine a constructor for the tag"),
    ],
)
def test_hostile_scenarios_exit_2_with_one_line(cli, name, pattern):
    _one_line(cli("solve", HOSTILE / name), 2, pattern)


@pytest.mark.parametrize(("name", "cost"), [("paren-140.yaml", 2), ("huge-box.yaml", 2)])
def test_wild_but_valid_scenarios_solve(cli, name, cost):
    r = cli("solve", HOSTILE / name, "-e", "search")
    assert r.code == 0, r.err
    assert f"status optimal, cost {cost}," in r.out


def test_fifos_devices_and_folders_are_refused_at_once(cli, tmp_path):
    fifo = tmp_path / "scenario.yaml"
    os.mkfifo(fifo)  # nobody writes: reading it would wait for ever
    _one_line(cli("solve", fifo), 2, r"scenario.yaml' is a FIFO, not a regular file")
    _one_line(cli("solve", "/dev/zero"), 2, r"'/dev/zero' is a device, not a regular file")
    _one_line(cli("verify", HOSTILE / "paper.yaml", "/dev/zero"), 2, r"plan: '/dev/zero' is a device")
    sc = tmp_path / "map.yaml"
    sc.write_text("workspace: {map: pipe.map}\nrobots: {r1: [0, 0]}\nhorizon: 1\n")
    os.mkfifo(tmp_path / "pipe.map")
    _one_line(cli("solve", sc), 2, r"workspace.map: .*pipe.map' is a FIFO")
    _one_line(cli("solve", tmp_path), 2, r"is a folder")


def test_the_size_limit_is_documented_and_can_be_raised(cli, monkeypatch):
    size = (HOSTILE / "paper.yaml").stat().st_size
    monkeypatch.setenv("OPAQUEPLAN_MAX_FILE_SIZE", "100")
    _one_line(
        cli("solve", HOSTILE / "paper.yaml"),
        2,
        rf"paper.yaml' is {size} bytes, over the 100 bytes input limit \(raise OPAQUEPLAN_MAX_FILE_SIZE",
    )
    monkeypatch.setenv("OPAQUEPLAN_MAX_FILE_SIZE", "1M")
    assert cli("solve", HOSTILE / "paper.yaml", "-e", "search").code == 0
    monkeypatch.setenv("OPAQUEPLAN_MAX_FILE_SIZE", "lots")
    _one_line(cli("solve", HOSTILE / "paper.yaml"), 2, r"OPAQUEPLAN_MAX_FILE_SIZE: must be a positive size")


@pytest.mark.parametrize(
    ("name", "pattern"),
    [
        ("deep-plan.json", r"the JSON is nested too deeply"),
        ("huge-int-plan.json", r"an integer of 5000 digits is out of range"),
        ("unknown-status.json", r"status: unknown status 'proven'"),
    ],
)
def test_hostile_plan_files_exit_2(cli, name, pattern):
    _one_line(cli("verify", HOSTILE / "paper.yaml", HOSTILE / name), 2, pattern)


@pytest.mark.parametrize(
    ("scenario", "name", "pattern"),
    [
        ("paper.yaml", "false-cost-4.json", r"the plan claims cost 4, its firings cost 6"),
        ("paper.yaml", "false-cost-huge-negative.json", r"the plan claims cost -1e\+308, its firings cost 6"),
        ("paper.yaml", "false-cost-nan.json", r"the plan claims cost nan, its firings cost 6"),
        ("paper-h3.yaml", "false-horizon.json", r"the plan has horizon 4, the scenario's horizon is 3"),
        ("paper.yaml", "false-firings.json", r"robots.r2.firings: the plan says \['t48'\], the verifier finds"),
        ("paper.yaml", "false-twin-firings.json", r"robots.r1.twin.firings: the plan says \[\]"),
        ("paper.yaml", "false-estimate.json", r"robots.r1.intruder_estimate: the plan says \['s6', 's14', 's2'\]"),
        ("paper.yaml", "false-verification.json", r"verification.visited_regions: the plan says \['P1'\]"),
        ("paper.yaml", "false-status-infeasible.json", r"status: the plan says infeasible, but it holds a plan"),
        ("paper.yaml", "false-bound.json", r"stats.bound: the plan claims a lower bound 7 above its own cost 6"),
        ("paper.yaml", "false-optimal.json", r"says optimal at cost 8, but cost 6 is possible at horizon 4"),
    ],
)
def test_every_false_claim_is_rejected_and_named(cli, scenario, name, pattern):
    r = cli("verify", HOSTILE / scenario, HOSTILE / name)
    assert r.code == 1, (r.out, r.err)
    assert any(re.search(pattern, line) for line in r.err.splitlines()), r.err
    assert "verified" not in r.out


def test_a_true_plan_is_certified_with_its_optimality_checked(cli):
    r = cli("verify", HOSTILE / "paper.yaml", HOSTILE / "paper-plan.json")
    assert r.code == 0, r.err
    assert "verified: the plan is feasible, cost 6" in r.out
    assert "status optimal: checked, the search engine's least cost at horizon 4 is 6" in r.out


def test_optimal_is_not_checked_when_the_search_engine_does_not_fit(cli, monkeypatch, tmp_path):
    import opaqueplan.engines.search as search

    monkeypatch.setattr(search, "fits", lambda problem, *a, **k: False)
    shutil.copy(HOSTILE / "paper-plan.json", tmp_path / "plan.json")
    r = cli("verify", HOSTILE / "paper.yaml", tmp_path / "plan.json")
    assert r.code == 0 and "status optimal: not checked (too large for the search engine)" in r.out
