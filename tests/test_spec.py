"""Task formulas: grammar, the paper's notation, errors, fragment recognition."""

from __future__ import annotations

import pytest

from opaqueplan.errors import SpecError
from opaqueplan.spec import And, Atom, Implies, Not, Or, evaluate, paper_fragment, parse

REGIONS = ["P1", "P2", "P3", "P4", "P5", "P6"]
PAPER = "(visit(P1) | visit(P3)) & visit(P2) & !visit(P5) & final(P4) & final(P6)"


@pytest.mark.parametrize(
    "text",
    [
        PAPER,
        "(Π1 ∨ Π3) ∧ Π2 ∧ ¬Π5 ∧ π4 ∧ π6",
        "(Pi1 | Pi3) & Pi2 & !Pi5 & pi4 & pi6",
        "(PI1 ∨ PI3) ∧ PI2 ∧ (¬PI5) ∧ pi4 ∧ pi6",
    ],
)
def test_paper_notation_and_grammar_give_the_same_formula(text):
    assert parse(text, REGIONS) == parse(PAPER, REGIONS)


def test_precedence_and_associativity():
    f = parse("visit(P1) | visit(P2) & !final(P3) -> final(P4) -> true", REGIONS)
    assert isinstance(f, Implies) and isinstance(f.right, Implies)
    assert f.left == Or((Atom("visit", "P1"), And((Atom("visit", "P2"), Not(Atom("final", "P3"))))))
    assert parse(str(f), REGIONS) == f  # printing round-trips


def test_fragment_groups_of_the_paper_task():
    frag = paper_fragment(parse(PAPER, REGIONS))
    assert frag.visit_groups == (("P1", "P3"), ("P2",))
    assert frag.avoid == ("P5",)
    assert frag.final_groups == (("P4",), ("P6",))


@pytest.mark.parametrize(
    "text", ["!final(P1)", "visit(P1) | final(P2)", "visit(P1) -> final(P2)", "!(visit(P1) & visit(P2))", "false"]
)
def test_formulas_outside_the_fragment_are_recognised(text):
    assert paper_fragment(parse(text, REGIONS)) is None


def test_evaluation():
    f = parse(PAPER, REGIONS)
    assert evaluate(f, {"P3", "P2"}, {"P4", "P6"})
    assert not evaluate(f, {"P3", "P2", "P5"}, {"P4", "P6"})
    assert not evaluate(f, {"P2"}, {"P4", "P6"})
    assert evaluate(parse("visit(P1) -> final(P2)", REGIONS), set(), set())


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("visit(P1) &", r"position 12 .*found the end"),
        ("(visit(P1) | visit(P2)", r"expected '\)' at position 23"),
        ("visit(P1) visit(P2)", r"expected an operator or the end at position 11"),
        ("visit(P9)", r"unknown region 'P9' at position 7"),
        ("visit(P1) # final(P2)", r"unexpected character '#' at position 11"),
        ("Π9", r"'Π9' at position 1 names no region"),
        ("", r"empty"),
        ("goto(P1)", r"position 1"),
    ],
)
def test_syntax_errors_point_at_the_position(text, pattern):
    with pytest.raises(SpecError, match=pattern):
        parse(text, REGIONS)
