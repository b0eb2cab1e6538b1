"""Engine ``search``: exact optimal secure plans by dynamic programming, no ILP.

Robots interact only through the task: the cost is a sum over robots and an
atom ``visit(R)`` / ``final(R)`` holds when *some* robot makes it hold. So

1. per robot, a forward dynamic program over its reachable states
   ``(cell, visit atoms met)`` -- for a secret robot ``(cell, twin cell,
   visit atoms met)``, where the twin is any trajectory with the same
   observation at every sub-step -- gives the least cost of every pair
   (visit atoms met, final atoms held by its final cell) at horizon h;
2. a second dynamic program over (visit atoms met, final atoms met) by the
   robots so far picks one pair per robot whose union satisfies the formula.

The first part is polynomial in the map, the second exponential only in the
number of atoms. The per-robot program is a *frontier* Bellman-Ford over
time layers: a robot may always wait, so the least cost of a state never
rises from one sub-step to the next, and only states whose cost fell in the
last two sub-steps (the dynamics alternate between unobservable and
observable sub-steps) can lower anything. Work is therefore proportional to
the number of cost improvements, not to ``states x layers``, and the same
program answers every horizon at once; the frontier's least costs bound
what any larger horizon can still gain (the stopping rule of ``horizon:
auto``, see :mod:`opaqueplan.horizon`).
States are numpy arrays (flat ``pair * M + mask`` indices), relaxations are
vectorised scatter-minima, and paths (and twins) are rebuilt from an undo
log of the cost changes.

Examples
--------
>>> from opaqueplan.examples import paper_problem
>>> from opaqueplan.engines import SolveOptions
>>> res = SearchEngine().solve(paper_problem(secret=("r1",)), SolveOptions())
>>> res.status, res.cost
('optimal', 6.0)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import EngineError
from ..plan import SolveStats
from ..problem import Problem
from ..spec import And, Atom, Const, Formula, Implies, Not, Or
from .base import EngineResult, SolveOptions

#: Above this many codes (slots x cells x twin cells) a pair index uses sorted arrays, not a dense map.
DENSE_PAIR_LIMIT = 1 << 24
#: Most atoms the combination step accepts (its tables have 2**atoms entries per robot, and
#: combining two tables costs up to 4**atoms).
MAX_ATOMS = 14
#: Most atoms for which ``engine: auto`` picks search.
AUTO_MAX_ATOMS = 12


# -- the problem, compiled once for every horizon --------------------------------------------
@dataclass(eq=False)
class Model:
    """Everything the dynamic programs need, independent of the horizon.

    ``vbits[c]`` / ``fbits[c]``: the visit / final atoms cell c makes true;
    ``truth[v | f << a]``: the task's truth when exactly visit atoms ``v`` and
    final atoms ``f`` hold (atoms the task cannot depend on are dropped).
    """

    problem: Problem
    n: int
    visit_atoms: tuple[Atom, ...]
    final_atoms: tuple[Atom, ...]
    vbits: np.ndarray
    fbits: np.ndarray
    truth: np.ndarray
    forbidden: np.ndarray
    integral: bool
    dtype: type
    inf: float
    # moves by kind: 'u' (unobservable) and 'o' (observable); real ones avoid forbidden cells
    moves: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    real_moves: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = field(
        default_factory=dict
    )
    by_label: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    n_labels: int = 0
    label_range: tuple[np.ndarray, np.ndarray] | None = None  # dense (first, count) per source * L + label
    into: dict[int, list[tuple[int, float, int]]] = field(default_factory=dict)  # moves into a cell, for paths

    @property
    def a(self) -> int:
        return len(self.visit_atoms)

    @property
    def b(self) -> int:
        return len(self.final_atoms)

    @property
    def M(self) -> int:  # noqa: N802 - number of visit masks
        return 1 << self.a


def _csr(src: np.ndarray, n: int, *cols: np.ndarray) -> tuple[np.ndarray, ...]:
    """Group arrays by ``src``: returns ``ptr`` (n+1) and the columns sorted by source."""
    order = np.argsort(src, kind="stable")
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(ptr, src + 1, 1)
    np.cumsum(ptr, out=ptr)
    return (ptr, *(c[order] for c in cols))


def compile_problem(problem: Problem) -> Model:
    """Atoms, truth table, cell bits and move tables of ``problem`` (any horizon)."""
    net = problem.net
    n = net.n_places
    forbidden = np.zeros(n, dtype=bool)
    forbidden[list(problem.forbidden)] = True
    all_atoms = atoms_of(problem)
    # A visit atom whose region lies in forbidden cells is false in every plan (real robots never
    # enter those cells); atoms the formula does not depend on are dropped too.
    vis = [a for a in all_atoms if a.kind == "visit" and not forbidden[list(problem.regions[a.region])].all()]
    fin = [a for a in all_atoms if a.kind == "final"]
    dead = [a for a in all_atoms if a.kind == "visit" and a not in vis]
    order = (*vis, *fin, *dead)
    if len(order) > MAX_ATOMS + 4:
        raise EngineError(f"engine search: the task has {len(order)} atoms; at most {MAX_ATOMS} are supported")
    full = truth_vector(problem.task, order)
    live = full[: 1 << (len(vis) + len(fin))]  # dead atoms false
    vis, fin, live = _drop_irrelevant(vis, fin, live)
    if len(vis) + len(fin) > MAX_ATOMS:
        raise EngineError(
            f"engine search: the task has {len(vis) + len(fin)} relevant atoms; at most {MAX_ATOMS} are supported"
        )
    vbits = np.zeros(n, dtype=np.int64)
    fbits = np.zeros(n, dtype=np.int64)
    for i, at in enumerate(vis):
        vbits[list(problem.regions[at.region])] |= 1 << i
    for i, at in enumerate(fin):
        fbits[list(problem.regions[at.region])] |= 1 << i
    w = np.asarray(problem.weights, dtype=float)
    # int32 costs are exact and fast while no path cost can reach the sentinel 2**30
    hmax = max(problem.horizon or 0, problem.max_horizon or 0, 64)  # explain and auto may scan to 64
    integral = bool(np.all(w == np.round(w))) and float(w.max(initial=0)) * 2 * hmax < 1 << 29
    dtype = np.int32 if integral else np.float64
    inf = float(1 << 30) if integral else np.inf
    model = Model(problem, n, tuple(vis), tuple(fin), vbits, fbits, live, forbidden, integral, dtype, inf)
    src, dst, lab = net.src.astype(np.int64), net.dst.astype(np.int64), net.label_id.astype(np.int64)
    wt = w.astype(dtype)
    for kind, sel in (("u", lab < 0), ("o", lab >= 0)):
        model.moves[kind] = _csr(src[sel], n, dst[sel], wt[sel], lab[sel], np.flatnonzero(sel))
        real = sel & ~forbidden[dst]
        model.real_moves[kind] = _csr(src[real], n, dst[real], wt[real], lab[real], np.flatnonzero(real))
    # twin moves grouped by (source cell, label) for label matching at observable sub-steps
    obs = lab >= 0
    L = int(lab.max(initial=-1)) + 1
    model.n_labels = L
    key = src[obs] * max(L, 1) + lab[obs]
    korder = np.argsort(key, kind="stable")
    model.by_label = (key[korder], dst[obs][korder], np.flatnonzero(obs)[korder])
    if n * max(L, 1) <= 1 << 23:  # a dense table beats a binary search per query
        skeys = key[korder]
        first = np.searchsorted(skeys, np.arange(n * max(L, 1)), "left")
        count = np.searchsorted(skeys, np.arange(n * max(L, 1)), "right") - first
        model.label_range = (first, count)
    return model


def truth_vector(f: Formula, order: tuple[Atom, ...]) -> np.ndarray:
    """``table[mask]``: truth of ``f`` when exactly the atoms with their bit set in mask hold.

    The same table as :func:`opaqueplan.spec.truth_table`, computed on bit vectors.

    >>> from opaqueplan.spec import parse
    >>> f = parse("visit(A) -> final(B)")
    >>> truth_vector(f, (Atom("visit", "A"), Atom("final", "B"))).tolist()
    [True, False, True, True]
    """
    masks = np.arange(1 << len(order), dtype=np.int64)
    pos = {a: i for i, a in enumerate(order)}

    def ev(g: Formula) -> np.ndarray:
        if isinstance(g, Const):
            return np.full(len(masks), g.value)
        if isinstance(g, Atom):
            return (masks >> pos[g]) & 1 == 1
        if isinstance(g, Not):
            return ~ev(g.arg)
        if isinstance(g, And):
            return np.logical_and.reduce([ev(a) for a in g.args])
        if isinstance(g, Or):
            return np.logical_or.reduce([ev(a) for a in g.args])
        assert isinstance(g, Implies)
        return ~ev(g.left) | ev(g.right)

    return ev(f)


def atoms_of(problem: Problem) -> tuple[Atom, ...]:
    from ..spec import atoms

    return atoms(problem.task)


def _drop_irrelevant(
    vis: list[Atom], fin: list[Atom], table: np.ndarray
) -> tuple[list[Atom], list[Atom], np.ndarray]:
    """Remove atoms the truth table does not depend on (fewer masks, same optima)."""
    bits = len(vis) + len(fin)
    keep = []
    idx = np.arange(1 << bits)
    for i in range(bits):
        if not np.array_equal(table[idx & ~(1 << i)], table[idx | (1 << i)]):
            keep.append(i)
    if len(keep) == bits:
        return vis, fin, table
    sub = np.zeros(1 << len(keep), dtype=np.int64)
    for j, i in enumerate(keep):
        sub |= ((np.arange(1 << len(keep)) >> j) & 1) << i
    atoms_all = [*vis, *fin]
    kept = [atoms_all[i] for i in keep]
    return [a for a in kept if a.kind == "visit"], [a for a in kept if a.kind == "final"], table[sub]


# -- index of pairs (real cell, twin cell) ---------------------------------------------------
class _PairIndex:
    """Global index of the pairs met so far: code -> 0, 1, 2, ...

    Several robots of the same kind share one program, each in its own *slot*:
    the code is ``slot * n * n + real * n + twin`` for secret robots and
    ``slot * n + real`` for the others.
    """

    def __init__(self, n: int, paired: bool, slots: int) -> None:
        self.n = n
        self.paired = paired
        self.stride = n * n if paired else n
        size = self.stride * slots
        self.dense = size <= DENSE_PAIR_LIMIT
        if self.dense:
            self.pos = np.full(size, -1, dtype=np.int32)
        else:
            self.keys = np.zeros(0, dtype=np.int64)
            self.vals = np.zeros(0, dtype=np.int64)
        self.codes = np.zeros(0, dtype=np.int64)
        self.slot = np.zeros(0, dtype=np.int64)  # robot slot of each pair
        self.real = np.zeros(0, dtype=np.int64)  # real cell of each pair
        self.twin = np.zeros(0, dtype=np.int64)  # twin cell of each pair (the real one if not paired)

    def _added(self, new: np.ndarray) -> None:
        # buffers grow by doubling; codes/slot/real/twin are views of their used part
        old, count = len(self.codes), len(self.codes) + len(new)
        if not hasattr(self, "_buf") or count > len(self._buf[0]):
            cap = max(count, 2 * old, 256)
            buf = [np.empty(cap, dtype=np.int64) for _ in range(4)]
            if hasattr(self, "_buf"):
                for b, o in zip(buf, self._buf):
                    b[:old] = o[:old]
            self._buf = buf
        sl, rest = np.divmod(new, self.stride)
        r, t = np.divmod(rest, self.n) if self.paired else (rest, rest)
        for b, part in zip(self._buf, (new, sl, r, t)):
            b[old:count] = part
        self.codes, self.slot, self.real, self.twin = (b[:count] for b in self._buf)

    def __len__(self) -> int:
        return len(self.codes)

    def get_or_add(self, codes: np.ndarray) -> np.ndarray:
        if self.dense:
            idx = self.pos[codes]
            miss = idx < 0
            if miss.any():
                new = _sorted_unique(codes[miss])
                self.pos[new] = np.arange(len(self.codes), len(self.codes) + len(new))
                self._added(new)
                idx = self.pos[codes]
            return idx
        u = _sorted_unique(codes)
        at = np.searchsorted(self.keys, u)
        found = at < len(self.keys)
        found[found] = self.keys[at[found]] == u[found]
        new = u[~found]
        if len(new):
            ids = np.arange(len(self.codes), len(self.codes) + len(new))
            self._added(new)
            keys = np.concatenate([self.keys, new])
            vals = np.concatenate([self.vals, ids])
            o = np.argsort(keys, kind="stable")
            self.keys, self.vals = keys[o], vals[o]
        return self.vals[np.searchsorted(self.keys, codes)]

    def find(self, code: int) -> int:
        if self.dense:
            return int(self.pos[code])
        at = int(np.searchsorted(self.keys, code))
        return int(self.vals[at]) if at < len(self.keys) and self.keys[at] == code else -1


def _sorted_unique(a: np.ndarray) -> np.ndarray:
    """``np.unique`` for integer arrays, by sorting (faster than hashing on small arrays)."""
    if len(a) < 2:
        return a.copy()
    s = np.sort(a)
    keep = np.empty(len(s), dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]


def _expand(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For element i repeated counts[i] times: (element index, rank 0..counts[i]-1)."""
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(counts)), counts)
    start = np.cumsum(counts) - counts
    return owner, np.arange(total) - start[owner]


# -- the per-robot dynamic program -----------------------------------------------------------
class RobotDP:
    """Least cost of every state of some robots (with twins if secret), sub-step by sub-step.

    ``robots`` are robot indices, all secret or all not; each gets a slot and
    they advance together (one set of numpy calls per sub-step for all). A
    state is ``pair * M + mask``. ``V`` holds the costs at the current layer;
    ``log`` keeps, per sub-step, the states whose cost fell and their former
    cost, so any earlier layer can be restored to rebuild a path.
    """

    def __init__(
        self, model: Model, robots: list[int] | int, secret: bool, starts: list[int] | None = None
    ) -> None:
        self.m = model
        self.robots = [robots] if isinstance(robots, int) else list(robots)
        self.paired = secret
        self.initial_mode = secret and model.problem.hide == "initial"
        n, M = model.n, model.M
        self.M = M
        S = len(self.robots)
        self.index = _PairIndex(n, secret, S)
        self.V = np.zeros(0, dtype=model.dtype)
        self.layer = 0
        self.log: list[tuple[np.ndarray, np.ndarray]] = []  # per sub-step k>=1: (states, old costs)
        self.changed: list[np.ndarray] = []  # per sub-step: states whose cost fell
        codes = []
        for slot, j in enumerate(self.robots):
            s = model.problem.starts[j] if starts is None else starts[slot]
            base = slot * self.index.stride
            if not secret:
                codes.append(np.array([base + s], dtype=np.int64))
            elif self.initial_mode:
                codes.append(base + s * n + np.delete(np.arange(n, dtype=np.int64), s))
            else:
                codes.append(np.array([base + s * n + s], dtype=np.int64))
        starts_codes = np.concatenate(codes)
        self.start_states = self.index.get_or_add(starts_codes) * M  # mask 0: M_0 is not counted
        self._grow(len(self.index))
        self.V[self.start_states] = 0
        self.states_seen = len(starts_codes)
        self.size = 1 << (model.a + model.b)
        # running tables at the current layer (from sub-step 1 on), one row per slot
        self.T = np.full(S * self.size, model.inf)
        self.T_state = np.full(S * self.size, -1, dtype=np.int64)

    def slot_of(self, robot: int) -> int:
        return self.robots.index(robot)

    def _grow(self, pairs: int) -> None:
        need = pairs * self.M
        if need > len(self.V):
            cap = max(need, 2 * len(self.V), 1024)
            V = np.full(cap, self.m.inf, dtype=self.m.dtype)
            V[: len(self.V)] = self.V
            self.V = V
            self._mark = np.zeros(cap, dtype=bool)
            self._scratch = np.zeros(cap, dtype=self.m.dtype)

    def _unique(self, idx: np.ndarray) -> np.ndarray:
        """Sorted distinct state indices: a sort for few, a scan of a marker array for many."""
        limit = len(self.index) * self.M
        if len(idx) * 32 < limit:
            return _sorted_unique(idx)
        mark = self._mark
        mark[idx] = True
        out = np.flatnonzero(mark[:limit])
        mark[out] = False
        return out

    def _end_ok(self, pairs: np.ndarray) -> np.ndarray:
        """The secrecy condition at the end: twin final cell different (final) or equal (initial)."""
        r, t = self.index.real[pairs], self.index.twin[pairs]
        if not self.paired:
            return np.ones(len(pairs), dtype=bool)
        return (r == t) if self.initial_mode else (r != t)

    def _entries(self, states: np.ndarray) -> np.ndarray:
        """Flat table index ``slot * size + (mask | final bits << a)`` of each state."""
        pairs = states // self.M
        r = self.index.real[pairs]
        return self.index.slot[pairs] * self.size + ((states % self.M) | (self.m.fbits[r] << self.m.a))

    def _record(self, states: np.ndarray) -> None:
        """Fold states whose cost fell into the running tables (costs never rise after sub-step 1)."""
        states = states[self._end_ok(states // self.M)]
        ent = self._entries(states)
        vals = self.V[states].astype(float)
        np.minimum.at(self.T, ent, vals)
        hit = vals == self.T[ent]
        self.T_state[ent[hit]] = states[hit]

    def future_bound(self, slot: int) -> np.ndarray:
        """A lower bound on a slot's table at every later layer.

        Costs set after this layer descend from states in the frontier, so they are at
        least the frontier's least cost among states whose mask is a subset of the entry's.
        """
        model, M, size = self.m, self.M, self.size
        if self.layer < 2:
            return np.zeros(size)
        front = np.concatenate([self.changed[-1], self.changed[-2]])
        front = front[self.index.slot[front // M] == slot]
        G = np.full(M, np.inf)
        np.minimum.at(G, front % M, self.V[front].astype(float))
        for i in range(model.a):  # least over submasks
            bit = 1 << i
            withbit = np.flatnonzero(np.arange(M) & bit)
            G[withbit] = np.minimum(G[withbit], G[withbit ^ bit])
        now = self.T[slot * size:(slot + 1) * size].copy()
        now[now >= model.inf] = np.inf
        return np.minimum(now, G[np.arange(size) & (M - 1)])

    # -- one sub-step --------------------------------------------------------------------
    def _edges(self, states: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(source, target code, real move cost, real target cell) of the moves of sub-step k.

        Sources index ``states``. Waiting is implicit (a layer starts as a copy of the last
        one) except at sub-step 1, where it sets the mask and is banned on a forbidden cell.
        """
        model = self.m
        kind = "u" if k % 2 == 1 else "o"
        pairs = states // self.M
        r, t = self.index.real[pairs], self.index.twin[pairs]
        base = self.index.slot[pairs] * self.index.stride
        rptr, rdst, rw, rlab, _ = model.real_moves[kind]
        srcs, codes, costs, cells = [], [], [], []
        n = model.n
        if k == 1:
            ok = ~model.forbidden[r]
            srcs.append(np.flatnonzero(ok))
            codes.append(self.index.codes[pairs[ok]])
            costs.append(np.zeros(int(ok.sum()), dtype=model.dtype))
            cells.append(r[ok])
        # real moves
        cnt = rptr[r + 1] - rptr[r]
        own, rank = _expand(cnt)
        e = rptr[r[own]] + rank
        if not self.paired:
            srcs.append(own)
            codes.append(base[own] + rdst[e])
            costs.append(rw[e])
            cells.append(rdst[e])
        elif kind == "u":
            tptr, tdst = model.moves["u"][0], model.moves["u"][1]
            # real moves, twin waits
            srcs.append(own)
            codes.append(base[own] + rdst[e] * n + t[own])
            costs.append(rw[e])
            cells.append(rdst[e])
            # twin moves, real waits (not on a forbidden start at sub-step 1)
            tc = tptr[t + 1] - tptr[t]
            if k == 1:
                tc = np.where(model.forbidden[r], 0, tc)
            town, trank = _expand(tc)
            te = tptr[t[town]] + trank
            srcs.append(town)
            codes.append(base[town] + r[town] * n + tdst[te])
            costs.append(np.zeros(len(town), dtype=model.dtype))
            cells.append(r[town])
            # both move
            tc2 = tptr[t[own] + 1] - tptr[t[own]]
            o2, rank2 = _expand(tc2)
            te2 = tptr[t[own][o2]] + rank2
            srcs.append(own[o2])
            codes.append(base[own[o2]] + rdst[e[o2]] * n + tdst[te2])
            costs.append(rw[e[o2]])
            cells.append(rdst[e[o2]])
        else:  # observable sub-step: both move, with the same label
            keys, kdst, _ = model.by_label
            L = max(model.n_labels, 1)
            q = t[own] * L + rlab[e]
            if model.label_range is not None:
                lo, cnt2 = model.label_range[0][q], model.label_range[1][q]
            else:
                lo = np.searchsorted(keys, q, "left")
                cnt2 = np.searchsorted(keys, q, "right") - lo
            o2, rank2 = _expand(cnt2)
            srcs.append(own[o2])
            codes.append(base[own[o2]] + rdst[e[o2]] * n + kdst[lo[o2] + rank2])
            costs.append(rw[e[o2]])
            cells.append(rdst[e[o2]])
        return np.concatenate(srcs), np.concatenate(codes), np.concatenate(costs), np.concatenate(cells)

    def step(self) -> int:
        """Advance one sub-step; returns how many states got cheaper."""
        k = self.layer + 1
        M = self.M
        if k == 1:
            frontier = self.start_states
        elif k == 2:
            frontier = self.changed[0]
        else:
            frontier = self._unique(np.concatenate([self.changed[-1], self.changed[-2]]))
        ct = np.zeros(0, dtype=np.int64)
        co = np.zeros(0, dtype=self.m.dtype)
        if len(frontier):
            fmask = frontier % M
            vals0 = self.V[frontier]
            src, codes, cost, cells = self._edges(frontier, k)
            tp = self.index.get_or_add(codes)
            self._grow(len(self.index))
            V = self.V
            if k == 1:  # layer 0 lives in V too: take it out before writing layer 1
                V[self.start_states] = self.m.inf
            tgt = tp * M + (fmask[src] | self.m.vbits[cells])
            vals = vals0[src] + cost
            old = V[tgt]
            np.minimum.at(V, tgt, vals)
            fell = V[tgt] < old
            ct, co = tgt[fell], old[fell]
            # duplicates of a target share the value gathered before the scatter: any one will do
            self._scratch[ct] = co
            ct = self._unique(ct)
            co = self._scratch[ct]
        if k == 1:
            # Undoing sub-step 1 must clear what it reached and restore the start states (cost 0),
            # also those reached again at sub-step 1 (their start value wins).
            keep = ~np.isin(ct, self.start_states)
            self.log.append((np.concatenate([ct[keep], self.start_states]),
                             np.concatenate([np.full(int(keep.sum()), self.m.inf, dtype=self.m.dtype),
                                             np.zeros(len(self.start_states), dtype=self.m.dtype)])))
        else:
            self.log.append((ct, co))
        self.changed.append(ct)
        self.layer = k
        if len(ct):
            self._record(ct)
        self.states_seen += len(ct)
        return len(ct)

    def advance(self, layers: int) -> None:
        while self.layer < layers:
            self.step()

    @property
    def stationary(self) -> bool:
        """True when no cost fell in the last two sub-steps: every later layer equals this one."""
        return self.layer >= 3 and len(self.changed[-1]) == 0 and len(self.changed[-2]) == 0

    # -- tables and paths ----------------------------------------------------------------
    def costs_at(self, layer: int) -> np.ndarray:
        """The cost array at an earlier ``layer`` (a copy)."""
        V = self.V.copy()
        for k in range(self.layer, layer, -1):
            ct, co = self.log[k - 1]
            V[ct] = co
        return V

    def table(self, slot: int = 0, layer: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(cost, state) per entry ``vmask | fmask << a`` of a slot at ``layer`` (default: now).

        Only end states that meet the secrecy condition count.
        """
        size = self.size
        if layer is None or layer == self.layer:
            part = slice(slot * size, (slot + 1) * size)
            return self.T[part].copy(), self.T_state[part].copy()
        V = self.costs_at(layer)
        live = np.flatnonzero(V[: len(self.index) * self.M] < self.m.inf)
        live = live[(self.index.slot[live // self.M] == slot) & self._end_ok(live // self.M)]
        ent = self._entries(live) - slot * size
        cost = np.full(size, self.m.inf)
        vals = V[live].astype(float)
        np.minimum.at(cost, ent, vals)
        state = np.full(size, -1, dtype=np.int64)
        hit = vals == cost[ent]
        state[ent[hit]] = live[hit]
        return cost, state

    def path(self, layer: int, state: int) -> tuple[list[int], list[int] | None]:
        """Real path (and twin path, if secret) of ``layer + 1`` cells ending in ``state``."""
        return self.paths(layer, [state])[0]

    def paths(self, layer: int, states: list[int]) -> list[tuple[list[int], list[int] | None]]:
        """:meth:`path` for several end states at once: one backward pass over the undo log."""
        M = self.M
        V = self.costs_at(layer)
        xs = [int(x) for x in states]
        cells: list[list[tuple[int, int]]] = [[] for _ in xs]
        for k in range(layer, 0, -1):
            now = []
            for i, x in enumerate(xs):
                pair, mask = divmod(x, M)
                r, t = int(self.index.real[pair]), int(self.index.twin[pair])
                cells[i].append((r, t))
                now.append((V[x], int(self.index.slot[pair]), r, t, mask))
            ct, co = self.log[k - 1]
            V[ct] = co
            xs = [self._predecessor(V, k, slot, r, t, mask, v) for v, slot, r, t, mask in now]
        out = []
        for i, x in enumerate(xs):
            pair = x // M
            cells[i].append((int(self.index.real[pair]), int(self.index.twin[pair])))
            cells[i].reverse()
            real = [c for c, _ in cells[i]]
            out.append((real, [t for _, t in cells[i]] if self.paired else None))
        return out

    def _predecessor(self, V: np.ndarray, k: int, slot: int, r: int, t: int, mask: int, v: float) -> int:
        """A state at layer k-1 from which sub-step k reaches (r, t, mask) at cost exactly v."""
        model, M, n = self.m, self.M, self.m.n
        kind = "u" if k % 2 == 1 else "o"
        net = model.problem.net
        vb = int(model.vbits[r])
        # masks before the step: those that give `mask` once r's atoms are added
        pre_masks = [0] if k == 1 else [(mask & ~vb) | s for s in range(vb + 1) if s & vb == s]

        into = model.into

        def moves_into(c: int) -> list[tuple[int, float, int]]:
            if c not in into:
                into[c] = [(int(net.src[tt]), float(model.problem.weights[tt]), int(net.label_id[tt]))
                           for tt in np.flatnonzero(net.dst == c)]
            return [(c, 0.0, -2)] + [mv for mv in into[c] if (mv[2] < 0) == (kind == "u")]  # wait first

        base = slot * self.index.stride
        rpre = moves_into(r)
        tpre = moves_into(t) if self.paired else [(t, 0.0, -2)]
        for rc, w, rl in rpre:
            if k == 1 and rl == -2 and model.forbidden[rc]:
                continue  # no waiting on a forbidden start
            for tc, _, tl in tpre:
                if self.paired and kind == "o" and rl != tl:
                    continue
                p = self.index.find(base + (rc * n + tc if self.paired else rc))
                if p < 0:
                    continue
                for pm in pre_masks:
                    y = p * M + pm
                    if V[y] >= model.inf:
                        continue
                    if (V[y] == v) if rl == -2 else (model.dtype(V[y] + model.dtype(w)) == v):
                        return y
        raise AssertionError(f"search: no predecessor at sub-step {k}")  # a bug, never expected


# -- combining robots ---------------------------------------------------------------------
def combine(tables: list[np.ndarray], truth: np.ndarray, inf: float) -> tuple[float, list[int]]:
    """Cheapest choice of one table entry per robot whose union satisfies ``truth``.

    ``tables[j][e]`` is robot j's least cost for entry (atom set) e. Returns
    (cost, entries); cost is ``inf`` when no choice satisfies the task.

    >>> t = [np.array([0.0, 3.0, np.inf, 5.0]), np.array([0.0, np.inf, 1.0, np.inf])]
    >>> combine(t, np.array([False, False, False, True]), np.inf)
    (4.0, [1, 2])
    """
    size = len(truth)
    D = np.full(size, np.inf)
    D[0] = 0.0
    x = np.arange(size)
    choices = []
    for T in tables:
        T = np.where(np.asarray(T) < inf, T, np.inf)
        ent = np.flatnonzero(np.isfinite(T))
        reach = np.flatnonzero(np.isfinite(D))
        best = np.full(size, np.inf)
        for e in ent:
            np.minimum.at(best, reach | e, D[reach] + T[e])
        choice = np.full(size, -1, dtype=np.int64)
        for e in ent:
            y = reach | e
            eq = D[reach] + T[e] == best[y]
            choice[y[eq]] = reach[eq] * size + e
        choices.append(choice)
        D = best
    del x
    good = np.flatnonzero(truth & np.isfinite(D))
    if not len(good):
        return np.inf, []
    y = int(good[np.argmin(D[good])])
    cost = float(D[y])
    entries = []
    for choice in reversed(choices):
        c = int(choice[y])
        y, e = divmod(c, size)
        entries.append(e)
    entries.reverse()
    return cost, entries


# -- size estimate for engine auto -------------------------------------------------------
#: ``engine: auto`` uses search up to this many estimated states.
AUTO_STATE_LIMIT = 30_000_000


def estimate_states(problem: Problem) -> int:
    """A rough upper estimate of the states the search engine would touch.

    A secret robot and its twin must be in cells entered with the same label
    after every observable move, so its pairs are about the sum over labels
    of (cells entered with that label) squared, plus the pairs in which one
    of the two is in an unobservable cell. Each pair carries up to 2**a visit
    masks.

    >>> from opaqueplan.examples import paper_problem
    >>> estimate_states(paper_problem(secret=("r1",)))
    968
    """
    from ..spec import atoms

    net = problem.net
    n = net.n_places
    # visit atoms over forbidden cells never hold and take no mask bit
    banned = problem.forbidden
    a = len({x for x in atoms(problem.task) if x.kind == "visit" and not problem.regions[x.region] <= banned})
    M = 1 << min(a, 40)
    into = np.full(n, -1, dtype=np.int64)
    into[net.dst] = net.label_id
    consistent = bool(np.all(net.label_id == into[net.dst]))
    if consistent:
        labels = into[into >= 0]
        pairs = int((np.bincount(labels) ** 2).sum()) if len(labels) else 0
        pairs += 2 * int((into < 0).sum()) * n + n
        pairs = min(pairs, n * n)
    else:
        pairs = n * n
    plain = len({s for j, s in enumerate(problem.starts) if j not in problem.secret_index})
    return M * (plain * n + len(problem.secret) * pairs)


def fits(problem: Problem) -> bool:
    """True when the search engine suits ``problem`` (few atoms, a state space that fits in memory)."""
    from ..spec import atoms

    if len(atoms(problem.task)) > AUTO_MAX_ATOMS:
        return False
    return estimate_states(problem) <= AUTO_STATE_LIMIT


# -- the engine ---------------------------------------------------------------------------
class Solver:
    """The programs of a problem, advanced on demand (any horizon, in increasing order).

    One program holds all secret robots (a slot each), another the other
    robots (a slot per distinct start: identical robots on the same cell
    share it), so each sub-step costs a handful of numpy calls for the team.
    """

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.model = compile_problem(problem)
        secret = list(problem.secret_index)
        plain = [j for j in range(problem.n_robots) if j not in secret]
        self.programs: list[RobotDP] = []
        self.where: list[tuple[RobotDP, int]] = [None] * problem.n_robots  # type: ignore[list-item]
        # as many secret robots per program as keep its pair index dense
        per = max(1, DENSE_PAIR_LIMIT // max(1, self.model.n ** 2))
        for g in range(0, len(secret), per):
            group = secret[g:g + per]
            dp = RobotDP(self.model, group, True)
            self.programs.append(dp)
            for slot, j in enumerate(group):
                self.where[j] = (dp, slot)
        if plain:
            firsts: dict[int, int] = {}
            for j in plain:
                firsts.setdefault(problem.starts[j], j)
            dp = RobotDP(self.model, list(firsts.values()), False)
            self.programs.append(dp)
            order = list(firsts)
            for j in plain:
                self.where[j] = (dp, order.index(problem.starts[j]))

    def advance(self, h: int) -> None:
        for d in self.programs:
            d.advance(2 * h)

    @property
    def stationary(self) -> bool:
        return all(d.stationary for d in self.programs)

    def robot_table(self, j: int, h: int) -> tuple[np.ndarray, np.ndarray]:
        """Robot j's (cost, end state) per entry at horizon h."""
        dp, slot = self.where[j]
        dp.advance(2 * h)
        return dp.table(slot, 2 * h)

    def tables(self, h: int) -> list[tuple[np.ndarray, np.ndarray]]:
        self.advance(h)
        return [self.robot_table(j, h) for j in range(self.problem.n_robots)]

    def future_bounds(self) -> list[np.ndarray]:
        """Per robot, a lower bound on its table at every horizon after the current one."""
        return [dp.future_bound(slot) for dp, slot in self.where]

    def optimum(self, h: int) -> tuple[float, list[int], list[tuple[np.ndarray, np.ndarray]]]:
        tabs = self.tables(h)
        cost, entries = combine([t[0] for t in tabs], self.model.truth, self.model.inf)
        return cost, entries, tabs

    def plan(
        self, h: int, entries: list[int], tabs: list[tuple[np.ndarray, np.ndarray]]
    ) -> tuple[tuple[tuple[int, ...], ...], dict[int, tuple[int, ...]]]:
        """Paths (and twins of secret robots) of the chosen table entries at horizon h."""
        found: dict[int, tuple[list[int], list[int] | None]] = {}
        for dp in self.programs:  # one backward pass per program for all its robots
            mine = [j for j in range(len(entries)) if self.where[j][0] is dp]
            for j, pt in zip(mine, dp.paths(2 * h, [int(tabs[j][1][entries[j]]) for j in mine])):
                found[j] = pt
        paths = tuple(tuple(found[j][0]) for j in range(len(entries)))
        twins = {j: tuple(found[j][1]) for j in range(len(entries)) if found[j][1] is not None}
        return paths, twins

    def n_states(self) -> int:
        return sum(d.states_seen for d in self.programs)


class SearchEngine:
    """Exact dynamic programming over reachable (cell, twin cell, visit atoms) states."""

    name = "search"

    def solve(self, problem: Problem, options: SolveOptions) -> EngineResult:
        if problem.horizon is None:
            return self.solve_auto(problem, options)
        t0 = time.perf_counter()
        solver = Solver(problem)
        build = time.perf_counter() - t0
        h = problem.horizon
        cost, entries, tabs = solver.optimum(h)
        if not np.isfinite(cost):
            from ..explain import explain

            solve_time = time.perf_counter() - t0 - build
            reasons = explain(problem, h, solver=solver)
            stats = SolveStats(engine=self.name, build_time=build, solve_time=solve_time, states=solver.n_states())
            return EngineResult("infeasible", h, None, {}, None, stats, reasons)
        paths, twins = solver.plan(h, entries, tabs)
        stats = SolveStats(
            engine=self.name, build_time=build, solve_time=time.perf_counter() - t0 - build,
            bound=cost, gap=0.0, states=solver.n_states(),
        )
        return EngineResult("optimal", h, paths, twins, cost, stats)

    def solve_auto(self, problem: Problem, options: SolveOptions) -> EngineResult:
        from ..horizon import search_auto_horizon

        return search_auto_horizon(problem, options, self.name)
