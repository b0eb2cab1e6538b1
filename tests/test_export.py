"""`opaqueplan export` writes the MILP of paper-ilp or ilp, and the file reads back as the same model."""

from __future__ import annotations

import pytest

from opaqueplan.engines import ilp, paper_ilp
from opaqueplan.examples import PAPER_YAML, paper_problem
from opaqueplan.solvers.highs import new_highs


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "paper.yaml"
    path.write_text(PAPER_YAML, encoding="utf-8")
    return path


def read_back(path):
    h = new_highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(path))
    h.run()
    return h


@pytest.mark.parametrize("engine", ["ilp", "paper-ilp"])
@pytest.mark.parametrize("suffix", [".mps", ".lp"])
def test_export_writes_a_model_with_the_reference_optimum(cli, scenario, tmp_path, engine, suffix):
    out = tmp_path / f"model{suffix}"
    r = cli("export", scenario, "--engine", engine, "--model", out)
    assert r.code == 0, r.err
    module = ilp if engine == "ilp" else paper_ilp
    milp = module.build(paper_problem(secret=("r1",)))
    assert f"({milp.n_cols} variables, {milp.n_rows} rows)" in r.out
    h = read_back(out)
    assert h.getNumCol() == milp.n_cols
    assert h.getInfo().objective_function_value == pytest.approx(6.0)


def test_export_names_columns_after_what_they_mean(cli, scenario, tmp_path):
    out = tmp_path / "model.lp"
    assert cli("export", scenario, "--engine", "ilp", "--model", out).code == 0
    text = out.read_text()
    assert "p_r1_1_s1_s1_s1_s1" in text or "x_r1_1_s1_s1" in text
    assert "x_1_s16_s16" in text  # the merged flow of the non-secret robot r2


def test_export_horizon_option_and_refusals(cli, scenario, tmp_path):
    out = tmp_path / "h3.mps"
    r = cli("export", scenario, "--engine", "ilp", "--model", out, "--horizon", "3")
    assert r.code == 0
    assert read_back(out).getModelStatus().name == "kInfeasible"  # no plan at h = 3
    r = cli("export", scenario, "--engine", "search", "--model", tmp_path / "m.mps")
    assert r.code == 2 and r.err.strip().splitlines() == [
        "error: Invalid value for '--engine' / '-e': 'search' is not one of 'auto', 'ilp', 'paper-ilp'."]
    r = cli("export", scenario, "--engine", "ilp", "--model", tmp_path / "m.txt")
    assert r.code == 2 and "must end in .mps or .lp" in r.err
    r = cli("export", scenario, "--engine", "ilp", "--model", out)
    assert r.code == 2 and "exists" in r.err
