"""Shared fixtures: run the CLI in-process and write scenario files."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from opaqueplan.cli import app
from opaqueplan.examples import PAPER_YAML

DATA = Path(__file__).parent / "data"


class Result:
    def __init__(self, code: int, out: str, err: str) -> None:
        self.code, self.out, self.err = code, out, err


@pytest.fixture
def cli():
    """``cli("solve", path)`` -> Result(code, out, err)."""
    runner = CliRunner()

    def run(*args: str) -> Result:
        r = runner.invoke(app, [str(a) for a in args], catch_exceptions=False)
        return Result(r.exit_code, r.stdout, r.stderr)

    return run


@pytest.fixture
def paper_yaml() -> str:
    return PAPER_YAML


@pytest.fixture
def write(tmp_path: Path):
    """``write(text, name="s.yaml")`` -> path of a new file holding ``text``."""

    def _write(text: str, name: str = "scenario.yaml") -> Path:
        p = tmp_path / name
        p.write_text(text, encoding="utf-8")
        return p

    return _write
