"""The opaqueplan command line: examples, solve, verify, exit statuses, files."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from opaqueplan.errors import ScenarioError
from opaqueplan.examples import PAPER_YAML, paper_problem

PAPER_PLAN = {
    "horizon": 4,
    "robots": {"r1": {"firings": ["t3", "t17", "t18", "t15"]}, "r2": {"firings": ["t48", "t40"]}},
}
STRAIGHT = {"horizon": 4, "robots": {"r1": {"firings": ["t3", "t15"]}, "r2": {"firings": ["t48", "t40"]}}}


def test_example_paper_prints_cost_twin_and_estimate(cli):
    r = cli("example", "paper", "--engine", "paper-ilp")
    assert r.code == 0, r.err
    assert "cost 6" in r.out
    assert "twin (final s14)" in r.out
    assert "intruder's estimate of its final cell: {s6, s14}" in r.out


def test_example_paper_default_engine(cli):
    r = cli("example", "paper")
    assert r.code == 0 and "cost 6" in r.out and "engine auto: using" in r.out


def test_unknown_example(cli):
    r = cli("example", "nope")
    assert r.code == 2 and "unknown example 'nope'" in r.err


def test_no_plan_exits_1(cli):
    r = cli("example", "paper", "--engine", "paper-ilp", "--horizon", "3")
    assert r.code == 1
    assert r.err.startswith("error: no plan within horizon 3")


def test_bad_horizon_option(cli):
    r = cli("example", "paper", "--horizon", "-2")
    assert r.code == 2 and "--horizon: must be a positive integer or 'auto', got '-2'" in r.err
    # a horizon past the largest is refused before any model is built, as in a scenario file
    r = cli("example", "paper", "--engine", "ilp", "--horizon", "100000")
    assert r.code == 2
    assert r.err.strip() == (
        "error: --horizon: 100000 is over the largest horizon, 10000 (2h + 1 markings per robot are kept)"
    )


def test_a_problem_copy_keeps_to_the_largest_horizon():
    with pytest.raises(ScenarioError, match="horizon: 10001 is over the largest horizon"):
        paper_problem().replace(horizon=10_001)


def test_solve_writes_json_and_never_overwrites(cli, write, tmp_path):
    scen = write(PAPER_YAML)
    out = tmp_path / "plan.json"
    r = cli("solve", scen, "--engine", "paper-ilp", "--json", out)
    assert r.code == 0, r.err
    d = json.loads(out.read_text())
    assert d["status"] == "optimal" and d["cost"] == 6 and d["horizon"] == 4 and d["engine"] == "paper-ilp"
    r1 = d["robots"]["r1"]
    assert r1["start"] == "s1" and r1["final"] == "s6" and len(r1["path"]) == 9
    assert r1["intruder_estimate"] == ["s6", "s14"] and r1["twin"]["final"] == "s14"
    assert d["stats"]["n_vars"] == 2052 and d["verification"]["ok"] is True
    # an existing file is kept unless --force
    out.write_text("mine")
    r = cli("solve", scen, "--engine", "paper-ilp", "--json", out)
    assert r.code == 2 and "exists (use --force" in r.err and out.read_text() == "mine"
    r = cli("solve", scen, "--engine", "paper-ilp", "--json", scen, "--force")
    assert r.code == 2 and "is an input file" in r.err and scen.read_text() == PAPER_YAML
    assert cli("solve", scen, "--engine", "paper-ilp", "--json", out, "--force").code == 0
    assert json.loads(out.read_text())["cost"] == 6
    # the written plan verifies
    r = cli("verify", scen, out)
    assert r.code == 0 and "verified" in r.out


def test_verify_the_papers_plan(cli, write):
    scen = write(PAPER_YAML)
    plan = write(json.dumps(PAPER_PLAN), "plan.json")
    r = cli("verify", scen, plan)
    assert r.code == 0, r.err
    assert "intruder's estimate of its final cell: {s6, s14}" in r.out and "verified" in r.out


def test_verify_rejects_a_plan_that_exposes_r1(cli, write):
    scen = write(PAPER_YAML)
    plan = write(json.dumps(STRAIGHT), "plan.json")
    r = cli("verify", scen, plan)
    assert r.code == 1
    assert "rejected: r1: the intruder knows r1's final cell: its estimate is {s6}" in r.err


def test_verify_bad_plan_files(cli, write):
    scen = write(PAPER_YAML)
    for text, pattern in [
        ("{", "not valid JSON"),
        ('{"robots": {"r9": {"firings": []}}}', "robots.r9: no such robot"),
        ('{"robots": {"r1": {"firings": ["t99"]}, "r2": {"firings": []}}}', "unknown transition 't99'"),
        ('{"robots": {"r1": {"firings": ["t15"]}, "r2": {"firings": []}}}', "t15 .* is not enabled"),
        ('{"robots": {"r1": {"firings": []}}}', "no entry for robot 'r2'"),
    ]:
        r = cli("verify", scen, write(text, "plan.json"))
        assert r.code == 2, (text, r.err)
        import re

        assert re.search(pattern, r.err), (pattern, r.err)
        assert len(r.err.strip().splitlines()) == 1


def test_example_show_prints_yaml_that_loads(cli, write):
    r = cli("example", "paper-both", "--show")
    assert r.code == 0 and "secret: [r1, r2]" in r.out
    import opaqueplan

    assert opaqueplan.load(write(r.out)).secret == ("r1", "r2")


def test_export_lp(cli, write, tmp_path):
    scen = write(PAPER_YAML)
    out = tmp_path / "m.lp"
    r = cli("export", scen, "--engine", "paper-ilp", "--model", out)
    assert r.code == 0, r.err
    text = out.read_text()
    assert text.count("\n") > 100 and "su_r1_1_t3" in text and "2052 variables" in r.out


def test_console_script_runs_as_a_process(tmp_path):
    """The real process: exit code and streams as a shell user sees them."""
    r = subprocess.run(
        [sys.executable, "-m", "opaqueplan.cli", "example", "paper", "-e", "paper-ilp"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0 and "{s6, s14}" in r.stdout and "Running HiGHS" not in r.stdout
    r = subprocess.run(
        [sys.executable, "-m", "opaqueplan.cli", "solve", "missing.yaml"], capture_output=True, text=True, cwd=tmp_path
    )
    assert r.returncode == 2 and r.stderr == "error: scenario: file not found: 'missing.yaml'\n"


def test_net_prints_the_papers_label_sets(cli, write):
    r = cli("net", write(PAPER_YAML))
    assert r.code == 0
    lines = r.out.splitlines()
    assert lines[0] == "16 places, 48 transitions, labels {e1, e2, e3, e4}"
    assert "T(e1) = {t2, t3, t4, t16, t17, t18, t30, t31, t32, t44}" in lines
    assert "T(e4) = {t9, t14, t27, t37, t41, t42, t47}" in lines
    assert lines[-1] == "T_u = {t13, t23, t28}"


def test_outputs_never_replace_the_files_a_scenario_reads(cli, tmp_path):
    """The map's YAML and image are inputs too, though the command line names only the scenario."""
    import numpy as np
    from PIL import Image

    Image.fromarray(np.full((2, 3), 254, dtype=np.uint8)).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text(
        "image: m.png\nresolution: 1.0\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    scen = tmp_path / "s.yaml"
    scen.write_text("workspace: {ros_map: m.yaml}\nrobots: {r1: s1}\nregions: {G: [s3]}\ntask: final(G)\nhorizon: 3\n")
    plan = tmp_path / "p.json"
    assert cli("solve", scen, "-q", "--json", plan).code == 0
    before = {p: p.read_bytes() for p in (tmp_path / "m.png", tmp_path / "m.yaml")}
    for args in (
        ("solve", scen, "--json", tmp_path / "m.yaml"),
        ("plot", scen, plan, "-o", tmp_path / "m.png"),
        ("export", scen, "--plan", plan, "--waypoints", tmp_path / "m.yaml"),
    ):
        r = cli(*args, "--force")
        assert r.code == 2 and r.err.count("\n") == 1 and "is an input file; choose another output" in r.err, r.err
    assert {p: p.read_bytes() for p in before} == before
    assert cli("plot", scen, plan, "-o", tmp_path / "other.png").code == 0  # any other file is written


def test_an_option_that_is_not_a_number_quotes_the_value(cli, tmp_path):
    scen = tmp_path / "paper.yaml"
    scen.write_text(PAPER_YAML)
    r = cli("solve", scen, "--time-limit", "soon")
    assert r.code == 2 and r.err.count("\n") == 1
    assert r.err.startswith("error: Invalid value for '--time-limit'") and r.err.endswith(", got 'soon'\n")
    r = cli("export", scen, "--waypoints", tmp_path / "w.csv", "--step-seconds", "1s")
    assert r.code == 2 and r.err.startswith("error: Invalid value for '--step-seconds'")
    assert r.err.endswith(", got '1s'\n") and not (tmp_path / "w.csv").exists()
