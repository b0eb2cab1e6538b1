"""Builder: the task's rows over the real flows.

Top-level clauses that are disjunctions of atoms become covering rows (a
``visit`` counted once per unit of flow through the visit states, or else
by the arcs *entering* the region); ``!final(R)`` removes final nodes and
``!visit(R)`` forbidden cells, both before any flow is built; anything
else is encoded with one binary indicator per atom and a Tseitin encoding
of the formula, linked only in the direction the atom's polarity needs.

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> covers, no_final, rest, false = split_clauses(paper_problem())
>>> [[a.region for a in c] for c in covers], no_final, rest, false
([['P1', 'P3'], ['P2'], ['P4'], ['P6']], [], [], False)
"""

from __future__ import annotations

import numpy as np

from ...milp import AUX, MILPBuilder
from ...problem import Problem
from ...spec import And as AndF
from ...spec import Atom, Const, Formula, Implies, Not, Or, atoms, conjuncts, positive_disjunction
from .model import Assembly

MAX_TRACKED = 3  # visit states: at most this many covering groups tracked (2**3 states per node)


def final_cells(problem: Problem, regions: list[str]) -> set[int]:
    return set().union(*(problem.regions[r] for r in regions)) if regions else set()


def split_clauses(problem: Problem) -> tuple[list[list[Atom]], list[str], list[Formula], bool]:
    """Top-level clauses: disjunctions of positive atoms, ``!final(R)`` regions, the rest; and 'trivially false'."""
    covers: list[list[Atom]] = []
    no_final: list[str] = []
    rest: list[Formula] = []
    false = False
    for c in conjuncts(problem.task):
        if isinstance(c, Const):
            false |= not c.value
            continue
        if isinstance(c, Not) and isinstance(c.arg, Atom):
            if c.arg.kind == "final":
                no_final.append(c.arg.region)
            # top-level !visit(R): problem.forbidden, removed from the network
            continue
        disj = positive_disjunction(c)
        if disj is not None:
            covers.append(disj)
        else:
            rest.append(c)
    return covers, no_final, rest, false


def _polarity(f: Formula, sign: int, out: dict[Atom, set[int]]) -> None:
    """Collect the signs (+1, -1) under which each atom occurs."""
    if isinstance(f, Atom):
        out.setdefault(f, set()).add(sign)
    elif isinstance(f, Not):
        _polarity(f.arg, -sign, out)
    elif isinstance(f, (AndF, Or)):
        for a in f.args:
            _polarity(a, sign, out)
    elif isinstance(f, Implies):
        _polarity(f.left, -sign, out)
        _polarity(f.right, sign, out)


def visit_groups(problem: Problem, covers: list[list[Atom]], visit_states: int) -> list[frozenset[int]]:
    """The covering groups whose visits the real flows track as states (at most ``visit_states``).

    A group is the union of the ``visit`` regions of one covering clause.
    """
    tracked: list[frozenset[int]] = []
    for group in covers:
        cells = frozenset().union(*(problem.regions[a.region] for a in group if a.kind == "visit"))
        if cells and cells not in tracked and len(tracked) < visit_states:
            tracked.append(cells)
    return tracked


class _Occupancy:
    """The arcs of the real flows, by column: sub-step, source and destination cell, flow, visit state set."""

    def __init__(self, asm: Assembly) -> None:
        self.asm = asm
        occ_cols, occ_step, occ_cell, occ_src, occ_flow, occ_new, caps = [], [], [], [], [], [], []
        for fi, fl in enumerate(asm.flows):
            if fl.real and fl.cols:
                occ_cols.append(fl.cat("cols"))
                occ_step.append(fl.cat("substep"))
                occ_cell.append(fl.cat("dst"))
                occ_src.append(fl.cat("src"))
                occ_flow.append(np.full(len(occ_cols[-1]), fi))
                occ_new.append(fl.cat("mdst") & ~fl.cat("msrc") if fl.msrc else np.full(len(occ_cols[-1]), -1))
            caps.append(float(len(asm.merged)) if fl.key == ("merged",) else 1.0)
        cat = lambda p: np.concatenate(p) if p else np.zeros(0, dtype=np.int64)  # noqa: E731
        self.cols, self.step, self.cell, self.src, self.flow = (
            cat(occ_cols), cat(occ_step), cat(occ_cell), cat(occ_src), cat(occ_flow))
        self.new = cat(occ_new)  # per column: the tracked groups it visits first (-1: not a visit-state flow)
        self.caps = caps
        robot_of = np.array([fl.robot for fl in asm.flows], dtype=np.int64)
        self.robot = robot_of[self.flow] if len(self.flow) else np.zeros(0, dtype=np.int64)

    def _mine(self, robot: str | None) -> np.ndarray | bool:
        """The columns a robot-specific atom of ``robot`` may count (all for a team-level atom)."""
        return True if robot is None else self.robot == self.asm.problem.robots.index(robot)

    def atom_arcs(self, a: Atom, entries: bool = True) -> np.ndarray:
        """Arcs that make ``a`` true: into R at the last layer (final), or *entering* R (visit).

        Counting entries rather than every sub-step spent in R matters for the
        LP bound: otherwise a tenth of a robot waiting ten sub-steps in R
        would cover ``visit(R)``. Every trajectory that visits R enters it
        (M_0 is not counted, so a robot starting in R enters at sub-step 1).
        """
        cells = list(self.asm.problem.regions[a.region])
        inside = np.isin(self.cell, cells) & self._mine(a.robot)
        if a.kind == "final":
            return inside & (self.step == self.asm.h2)
        if not entries:
            return inside
        return inside & ((self.step == 1) | ~np.isin(self.src, cells))

    def visit_terms(self, cells: set[int], robot: str | None = None) -> np.ndarray:
        """Columns whose sum is the number of real robots (or is 1 if ``robot``) that visit ``cells``."""
        mask = np.isin(self.cell, list(cells)) & ((self.step == 1) | ~np.isin(self.src, list(cells)))
        tracked = self.asm.tracked
        if cells in tracked:  # visit-state flows: the arcs into the state "cells visited", once per unit
            bit = 1 << tracked.index(cells)
            mask = np.where(self.new >= 0, (self.new & bit) > 0, mask)
        return self.cols[mask & self._mine(robot)]


def add_task_rows(asm: Assembly, covers: list[list[Atom]], rest: list[Formula]) -> None:
    """Covering rows for the top-level disjunctions, indicators and a Tseitin encoding for the rest."""
    b, problem = asm.b, asm.problem
    occ = _Occupancy(asm)
    oc, os_, ofl = occ.cols, occ.step, occ.flow
    for group in covers:
        mask = np.zeros(len(oc), dtype=bool)
        for a in group:
            if a.kind == "final":
                mask |= occ.atom_arcs(a)
        terms = [oc[mask]]
        visit_cells = set().union(*(problem.regions[a.region] for a in group if a.kind == "visit" and not a.robot))
        if visit_cells:
            terms.append(occ.visit_terms(visit_cells))
        for a in group:
            if a.kind == "visit" and a.robot:
                terms.append(occ.visit_terms(set(problem.regions[a.region]), a.robot))
        cols = np.concatenate(terms)
        b.add_row((cols, np.ones(len(cols))), lower=1, name=f"task_{'_or_'.join(map(str, group))}")

    if not rest:
        return
    indicators = asm.indicators
    polarity: dict[Atom, set[int]] = {}
    for c in rest:
        _polarity(c, +1, polarity)
    atom_var: dict[Atom, int] = {}
    for a in atoms(AndF(tuple(rest))):
        who = f"_{a.robot}" if a.robot else ""
        y = int(b.add_cols(1, upper=1, integer=True, kind=AUX, names=[f"y_{a.kind}_{a.region}{who}"])[0])
        atom_var[a] = y
        indicators.append((y, a))
        mask = occ.atom_arcs(a)
        if +1 in polarity[a]:  # y = 1 only if some real robot is there
            there = oc[mask] if a.kind == "final" else occ.visit_terms(set(problem.regions[a.region]), a.robot)
            b.add_row((np.concatenate([[y], there]), np.concatenate([[1.0], -np.ones(len(there))])),
                      upper=0, name=f"link_{a.kind}_{a.region}_up")
        if -1 in polarity[a]:  # y = 0 forces every real flow out of the region, layer by layer
            mask = occ.atom_arcs(a, entries=False)
            for fi in np.unique(ofl[mask]):
                for s in np.unique(os_[mask & (ofl == fi)]):
                    sel = mask & (ofl == fi) & (os_ == s)
                    coefs = np.concatenate([np.ones(int(sel.sum())), [-occ.caps[fi]]])
                    b.add_row((np.concatenate([oc[sel], [y]]), coefs), upper=0,
                              name=f"link_{a.kind}_{a.region}_f{fi}_s{s}")
    for c in rest:
        z = _tseitin(b, c, atom_var, indicators)
        b.add_row({z: 1.0}, lower=1, name="task_clause")


def _tseitin(b: MILPBuilder, f: Formula, atom_var: dict[Atom, int], out: list[tuple[int, Formula]]) -> int:
    """A binary column equal to the truth of ``f`` over the atom indicators."""
    if isinstance(f, Atom):
        return atom_var[f]
    z = int(b.add_cols(1, upper=1, integer=True, kind=AUX, names=[f"z{len(out)}"])[0])
    out.append((z, f))
    if isinstance(f, Const):
        b.add_row({z: 1.0}, lower=float(f.value), upper=float(f.value))
    elif isinstance(f, Not):
        a = _tseitin(b, f.arg, atom_var, out)
        b.add_row({z: 1.0, a: 1.0}, lower=1, upper=1)
    else:
        if isinstance(f, Implies):
            left = _tseitin(b, Not(f.left), atom_var, out)
            args, conj = [left, _tseitin(b, f.right, atom_var, out)], False
        else:
            args, conj = [_tseitin(b, a, atom_var, out) for a in f.args], isinstance(f, AndF)
        k = len(args)
        if conj:  # z <= a_i, z >= sum a_i - (k - 1)
            for a in args:
                b.add_row({z: 1.0, a: -1.0}, upper=0)
            b.add_row(([z, *args], [1.0] + [-1.0] * k), lower=-(k - 1))
        else:  # z >= a_i, z <= sum a_i
            for a in args:
                b.add_row({z: 1.0, a: -1.0}, lower=0)
            b.add_row(([z, *args], [1.0] + [-1.0] * k), upper=0)
    return z
