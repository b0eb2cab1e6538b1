"""Built-in scenarios and the library of reference instances.

The reference values are those of the paper's Example 1 (DESIGN section 1);
tests, docs and benchmarks all read them from here.

Examples
--------
>>> [e.name for e in REFERENCE][:2]
['paper-none', 'paper-r1']
>>> paper_problem(secret=("r1", "r2")).secret
('r1', 'r2')
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.resources import files

from .problem import Problem
from .scenario import loads

PAPER_YAML = files("opaqueplan").joinpath("data/paper.yaml").read_text(encoding="utf-8")


def paper_problem(secret: tuple[str, ...] = ("r1",), hide: str = "final", horizon: int = 4) -> Problem:
    """The paper's Example 1 with the given secret robots, mode and horizon."""
    base = loads(PAPER_YAML, source="paper example")
    return base.replace(secret=tuple(secret), hide=hide, horizon=horizon, name=f"paper-{'-'.join(secret) or 'none'}")


# name -> (description, secret robots) for `opaqueplan example NAME`
EXAMPLES: dict[str, tuple[str, tuple[str, ...]]] = {
    "paper": ("Example 1 of the paper, R_s = {r1}", ("r1",)),
    "paper-r2": ("Example 1 with R_s = {r2}", ("r2",)),
    "paper-both": ("Example 1 with R_s = {r1, r2}", ("r1", "r2")),
    "paper-none": ("Example 1 with no secret robot", ()),
}


def example_yaml(name: str) -> str:
    """The scenario YAML of a built-in example (for `opaqueplan example NAME --yaml`)."""
    secret = EXAMPLES[name][1]
    return PAPER_YAML.replace("secret: [r1]", f"secret: [{', '.join(secret)}]").replace(
        "name: paper-example-1", f"name: {name}"
    )


@dataclass(frozen=True)
class Reference:
    """A reference instance: how to build it and its known optimum (None: no plan)."""

    name: str
    secret: tuple[str, ...]
    hide: str
    horizon: int
    optimum: float | None

    def problem(self) -> Problem:
        return paper_problem(self.secret, self.hide, self.horizon)


REFERENCE: tuple[Reference, ...] = (
    Reference("paper-none", (), "final", 4, 4),
    Reference("paper-r1", ("r1",), "final", 4, 6),
    Reference("paper-r2", ("r2",), "final", 4, 6),
    Reference("paper-both", ("r1", "r2"), "final", 4, 8),
    Reference("paper-r1-h3", ("r1",), "final", 3, None),
    Reference("paper-initial-none", (), "initial", 4, 4),
    Reference("paper-initial-r1", ("r1",), "initial", 4, 4),
    Reference("paper-initial-r2", ("r2",), "initial", 4, 4),
    Reference("paper-initial-both", ("r1", "r2"), "initial", 4, 4),
)
