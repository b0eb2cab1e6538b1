"""Every engine against an exhaustive oracle on tiny random instances.

The oracle enumerates every timed path of every robot (wait, ε-move on odd
sub-steps, observable move on even ones), keeps a secret robot's paths
whose intruder estimate has two cells or more, and tries every combination
of paths across robots. Under collisions it tries every combination of
whole paths, with its own conflict check (vertex, swap, follow; twins
exempt). It shares nothing with the engines, so a disagreement is a bug in
one of them.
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


def robot_options(problem: Problem, j: int) -> list[tuple[tuple[int, ...], float, frozenset, frozenset]]:
    """Every allowed path of robot j with its cost and the (robot-specific too) atoms it makes true."""
    net = problem.net
    name = problem.robots[j]
    out = []
    for path in timed_paths(problem, problem.starts[j], problem.horizon):
        if name in problem.secret:
            known = path[0] if problem.hide == "final" else path[-1]
            if len(timed_estimate(net, observations(net, path), known, problem.hide)) < 2:
                continue
        visited = frozenset(r for r, cells in problem.regions.items() if any(c in cells for c in path[1:]))
        final = frozenset(r for r, cells in problem.regions.items() if path[-1] in cells)
        cost = sum(problem.weights[net.move[(a, b)]] for a, b in zip(path, path[1:]) if a != b)
        out.append((path, cost, visited | {(r, name) for r in visited}, final | {(r, name) for r in final}))
    return out


def clash(p: tuple[int, ...], q: tuple[int, ...], kinds: frozenset[str]) -> bool:
    """Whether two robots' paths conflict (written apart from opaqueplan.conflicts)."""
    for k in range(len(p)):
        if "vertex" in kinds and p[k] == q[k]:
            return True
        if k == 0:
            continue
        p_moves, q_moves = p[k - 1] != p[k], q[k - 1] != q[k]
        if "swap" in kinds and p_moves and q_moves and (p[k - 1], p[k]) == (q[k], q[k - 1]):
            return True
        if "follow" in kinds and p_moves and q_moves and (p[k] == q[k - 1] or q[k] == p[k - 1]):
            return True
    return False


def oracle(problem: Problem) -> float | None:
    """Least total cost over all joint plans, or None if there is none."""
    if problem.collisions:
        found = oracle_plan(problem)
        return None if found is None else found[0]
    # without collisions only the atoms a path makes true and its cost matter: keep the cheapest per atom set
    per_robot = [
        list({(v, f): c for _, c, v, f in sorted(robot_options(problem, j), key=lambda o: -o[1])}.items())
        for j in range(problem.n_robots)
    ]
    best = None
    for combo in itertools.product(*per_robot):
        visited = frozenset().union(*(k[0] for k, _ in combo))
        final = frozenset().union(*(k[1] for k, _ in combo))
        if evaluate(problem.task, visited, final):
            cost = sum(c for _, c in combo)
            best = cost if best is None or cost < best else best
    return best


def oracle_plan(problem: Problem) -> tuple[float, list[tuple[int, ...]]] | None:
    """Least cost and the paths of a conflict-free joint plan, by depth-first search over whole paths."""
    options = [sorted(robot_options(problem, j), key=lambda o: o[1]) for j in range(problem.n_robots)]
    rest = [sum(min((o[1] for o in opts), default=float("inf")) for opts in options[j:]) for j in range(len(options))]
    rest.append(0.0)
    best: list = [float("inf"), None]

    def dfs(j: int, chosen: list, cost: float, vis: frozenset, fin: frozenset) -> None:
        if j == len(options):
            if evaluate(problem.task, vis, fin) and cost < best[0]:
                best[0], best[1] = cost, [o[0] for o in chosen]
            return
        for opt in options[j]:
            if cost + opt[1] + rest[j + 1] >= best[0]:
                break  # options are sorted by cost
            if any(clash(opt[0], o[0], problem.collisions) for o in chosen):
                continue
            chosen.append(opt)
            dfs(j + 1, chosen, cost + opt[1], vis | opt[2], fin | opt[3])
            chosen.pop()

    dfs(0, [], 0.0, frozenset(), frozenset())
    return None if best[1] is None else (best[0], best[1])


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


COLLISION_MODES = ("avoid", "ignore", {"follow": True}, {"swap": False}, {"vertex": True, "follow": False})


def random_mapf_problem(seed: int) -> Problem:
    """Dense robots on a tiny map, often with robot-specific goals that permute their starts."""
    rng = random.Random(seed)
    rows, cols = rng.choice([(1, 3), (2, 2), (2, 3), (3, 2), (1, 4)])
    ws = Workspace.grid(rows, cols)
    cells = list(ws.cells)
    k = rng.choice([2, 2, 3]) if len(cells) > 3 else 2
    starts = rng.sample(cells, k)
    robots = {f"r{i + 1}": c for i, c in enumerate(starts)}
    goals = starts[:]
    while len(goals) > 1 and goals == starts:
        rng.shuffle(goals)
    regions = {f"goal_r{i + 1}": [g] for i, g in enumerate(goals)}
    regions["A"] = rng.sample(cells, rng.randint(1, 2))
    names = list(robots)
    parts = ["goals"] if rng.random() < 0.5 else [f"final(goal_{r}, {r})" for r in rng.sample(names, rng.randint(1, k))]
    if rng.random() < 0.4:
        parts.append(f"visit(A, {rng.choice(names)})" if rng.random() < 0.5 else "visit(A)")
    if rng.random() < 0.2:
        parts = [f"(final(A, {rng.choice(names)}) | {' & '.join(parts)})"]
    kind = rng.choice(["column", "row", "cell", "none"])
    unobs = frozenset(ws.index[c] for c in rng.sample(cells, rng.randint(0, 2)))
    return Problem.create(
        ws,
        robots=robots,
        regions=regions,
        task=" & ".join(parts),
        observation=ObservationModel(kind, unobs),
        secret=tuple(r for r in robots if rng.random() < 0.3),
        hide=rng.choice(["final", "initial"]),
        horizon=rng.choice([1, 2, 3]) if k == 2 else rng.choice([2, 3]),
        collisions=rng.choice(COLLISION_MODES),
        name=f"mapf-{seed}",
    )


MAPF_SEEDS = range(120)


def test_the_verifier_and_the_oracle_agree_on_conflicts():
    from opaqueplan.plan import Plan
    from opaqueplan.verify import verify

    differ = 0
    for seed in MAPF_SEEDS:
        problem = random_mapf_problem(seed)
        if not problem.collisions:
            continue
        loose = oracle_plan(problem.replace(collisions=frozenset()))
        strict = oracle_plan(problem)
        if strict is not None:
            plan = Plan.from_paths(problem, problem.horizon, strict[1], {}, status="optimal", engine="oracle")
            assert verify(problem, plan).ok, f"seed {seed}: {verify(problem, plan).errors}"
        if loose is None:
            assert strict is None
            continue
        plan = Plan.from_paths(problem, problem.horizon, loose[1], {}, status="optimal", engine="oracle")
        report = verify(problem, plan)
        clashes = any(clash(p, q, problem.collisions) for p, q in itertools.combinations(loose[1], 2))
        assert (report.conflict is not None) == clashes, f"seed {seed}: {report.errors}"
        assert strict is None or strict[0] >= loose[0]
        differ += strict is None or strict[0] > loose[0]
    assert differ >= 10  # the generator makes collisions matter


def test_the_mapf_generator_covers_both_outcomes():
    results = [oracle(random_mapf_problem(s)) for s in MAPF_SEEDS]
    assert sum(r is None for r in results) >= 10 and sum(r is not None for r in results) >= 40
