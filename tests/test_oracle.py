"""Every engine against an exhaustive oracle on tiny random instances.

The oracle enumerates every timed path of every robot (wait, ε-move on odd
sub-steps, observable move on even ones), keeps a secret robot's paths
whose intruder estimate has two cells or more, and tries every combination
of paths across robots. It shares nothing with the engines, so a
disagreement is a bug in one of them.
"""

from __future__ import annotations

import itertools
import random

import pytest

import opaqueplan
from opaqueplan.engines import ENGINES
from opaqueplan.errors import InfeasibleError
from opaqueplan.observation import ObservationModel
from opaqueplan.problem import Problem
from opaqueplan.spec import evaluate, paper_fragment, parse
from opaqueplan.verify import observations, timed_estimate
from opaqueplan.workspace import Workspace


def timed_paths(problem: Problem, start: int, h: int) -> list[tuple[int, ...]]:
    net = problem.net
    out_moves: dict[int, list[tuple[int, bool]]] = {}
    for t in range(net.n_transitions):
        out_moves.setdefault(int(net.src[t]), []).append((int(net.dst[t]), bool(net.observable[t])))
    paths = [(start,)]
    for k in range(1, 2 * h + 1):
        want_observable = k % 2 == 0
        paths = [
            p + (nxt,)
            for p in paths
            for nxt in [p[-1]] + [b for b, o in out_moves.get(p[-1], []) if o == want_observable]
        ]
    return paths


def oracle(problem: Problem) -> float | None:
    """Least total cost over all joint plans, or None if there is none."""
    h = problem.horizon
    net = problem.net
    per_robot = []
    for j, start in enumerate(problem.starts):
        options: dict[tuple, float] = {}
        for path in timed_paths(problem, start, h):
            if problem.robots[j] in problem.secret:
                known = path[0] if problem.hide == "final" else path[-1]
                if len(timed_estimate(net, observations(net, path), known, problem.hide)) < 2:
                    continue
            visited = frozenset(r for r, cells in problem.regions.items() if any(c in cells for c in path[1:]))
            final = frozenset(r for r, cells in problem.regions.items() if path[-1] in cells)
            cost = sum(problem.weights[net.move[(a, b)]] for a, b in zip(path, path[1:]) if a != b)
            key = (visited, final)
            options[key] = min(cost, options.get(key, float("inf")))
        per_robot.append(list(options.items()))
    best = None
    for combo in itertools.product(*per_robot):
        visited = frozenset().union(*(k[0] for k, _ in combo))
        final = frozenset().union(*(k[1] for k, _ in combo))
        if evaluate(problem.task, visited, final):
            cost = sum(c for _, c in combo)
            best = cost if best is None or cost < best else best
    return best


ATOM_KINDS = ("visit", "final")


def random_formula(rng: random.Random, regions: list[str], depth: int = 2) -> str:
    if depth == 0 or rng.random() < 0.3:
        return f"{rng.choice(ATOM_KINDS)}({rng.choice(regions)})"
    op = rng.choice(["&", "|", "->", "!"])
    if op == "!":
        return f"!({random_formula(rng, regions, depth - 1)})"
    return f"({random_formula(rng, regions, depth - 1)} {op} {random_formula(rng, regions, depth - 1)})"


def random_fragment(rng: random.Random, regions: list[str]) -> str:
    clauses = []
    for _ in range(rng.randint(1, 3)):
        kind = rng.choice(["visit", "final", "avoid"])
        if kind == "avoid":
            clauses.append(f"!visit({rng.choice(regions)})")
        else:
            group = rng.sample(regions, rng.randint(1, min(2, len(regions))))
            clauses.append("(" + " | ".join(f"{kind}({r})" for r in group) + ")")
    return " & ".join(clauses)


def random_problem(seed: int) -> Problem:
    rng = random.Random(seed)
    rows, cols = rng.choice([(1, 3), (2, 2), (2, 3), (3, 2)])
    blocked = {(rng.randrange(cols), rng.randrange(rows))} if rng.random() < 0.3 else set()
    ws = Workspace.grid(rows, cols, blocked)
    if ws.n_cells < 2:
        ws = Workspace.grid(rows, cols)
    cells = list(ws.cells)
    k = rng.choice([1, 1, 2])
    robots = {f"r{i + 1}": rng.choice(cells) for i in range(k)}
    regions = {f"R{i + 1}": rng.sample(cells, rng.randint(1, min(2, len(cells)))) for i in range(rng.randint(1, 3))}
    names = list(regions)
    task = random_fragment(rng, names) if rng.random() < 0.6 else random_formula(rng, names)
    kind = rng.choice(["column", "row", "cell", "none"])
    unobs = frozenset(ws.index[c] for c in rng.sample(cells, rng.randint(0, 2)))
    secret = tuple(r for r in robots if rng.random() < 0.6)
    return Problem.create(
        ws,
        robots=robots,
        regions=regions,
        task=task,
        observation=ObservationModel(kind, unobs),
        secret=secret,
        hide=rng.choice(["final", "initial"]),
        horizon=rng.choice([1, 2, 2]),
        name=f"tiny-{seed}",
    )


def engine_cost(problem: Problem, engine: str) -> float | None:
    try:
        plan = opaqueplan.solve(problem, engine=engine)  # verified inside solve
    except InfeasibleError:
        return None
    assert plan.status == "optimal" and plan.report.ok
    return plan.cost


SEEDS = range(300)


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_engines_match_the_oracle(engine):
    checked = 0
    for seed in SEEDS:
        problem = random_problem(seed)
        if engine == "paper-ilp" and paper_fragment(problem.task) is None:
            continue
        expected = oracle(problem)
        got = engine_cost(problem, engine)
        assert got == expected, f"seed {seed}: {engine} gives {got}, the oracle {expected} ({problem.task})"
        checked += 1
    assert checked >= 150


def test_oracle_reproduces_the_paper():
    from opaqueplan.examples import paper_problem

    # Example 1 is too large to enumerate jointly at h = 4; a smaller task on the same map is not.
    p = paper_problem(secret=("r1",), horizon=2)
    p = p.replace(task=parse("visit(P1) & final(P2)", p.regions))
    assert oracle(p) == engine_cost(p, "paper-ilp")


def test_oracle_generator_covers_both_outcomes():
    results = [oracle(random_problem(s)) for s in SEEDS]
    assert sum(r is None for r in results) >= 25 and sum(r is not None for r in results) >= 100
