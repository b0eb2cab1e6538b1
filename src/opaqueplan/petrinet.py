"""The labeled Petri net (LPN) of a workspace: the paper's Section II model.

One place per cell and one transition per directed move. Transitions are
numbered in the workspace's edge order, each edge giving the forward move
``a -> b`` then the backward move ``b -> a``; on grids this is the paper's
Fig. 2 numbering (``t3 = s1 -> s5``, ``t13 = s4 -> s8``).

Examples
--------
>>> from opaqueplan.workspace import Workspace
>>> from opaqueplan.observation import ObservationModel
>>> ws = Workspace.grid(4, 4)
>>> net = LabeledPetriNet.build(ws, ObservationModel("column", frozenset({ws.resolve("s8")})))
>>> net.n_places, net.n_transitions, net.alphabet
(16, 48, ('e1', 'e2', 'e3', 'e4'))
>>> [net.transitions[t] for t in net.T_u]
['t13', 't23', 't28']
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import scipy.sparse as sp

from .observation import ObservationModel, natural_key
from .workspace import Workspace


@dataclass(frozen=True, eq=False)
class LabeledPetriNet:
    """A state-machine LPN: every transition has one input and one output place.

    ``src[t]`` / ``dst[t]`` are the input and output place of transition t;
    ``label_id[t]`` indexes ``alphabet`` or is -1 for ε.
    """

    places: tuple[str, ...]
    transitions: tuple[str, ...]
    src: np.ndarray
    dst: np.ndarray
    labels: tuple[str | None, ...]
    alphabet: tuple[str, ...]
    label_id: np.ndarray

    @classmethod
    def build(cls, ws: Workspace, observation: ObservationModel) -> LabeledPetriNet:
        src: list[int] = []
        dst: list[int] = []
        for a, b in ws.edges:
            src += [a, b]
            dst += [b, a]
        labels = tuple(observation.label(ws, a, b) for a, b in zip(src, dst))
        alphabet = tuple(sorted({lab for lab in labels if lab is not None}, key=natural_key))
        pos = {e: i for i, e in enumerate(alphabet)}
        label_id = np.array([pos[lab] if lab is not None else -1 for lab in labels], dtype=np.int64)
        return cls(
            places=ws.cells,
            transitions=tuple(f"t{i + 1}" for i in range(len(src))),
            src=np.asarray(src, dtype=np.int64),
            dst=np.asarray(dst, dtype=np.int64),
            labels=labels,
            alphabet=alphabet,
            label_id=label_id,
        )

    @property
    def n_places(self) -> int:
        return len(self.places)

    @property
    def n_transitions(self) -> int:
        return len(self.transitions)

    def _incidence(self, rows: np.ndarray) -> sp.csr_matrix:
        import scipy.sparse as sp  # only the ILP engines need matrices; keeps the CLI start fast

        m = self.n_transitions
        data = np.ones(m, dtype=np.int64)
        return sp.csr_matrix((data, (rows, np.arange(m))), shape=(self.n_places, m))

    @cached_property
    def Pre(self) -> sp.csr_matrix:  # noqa: N802 - the paper's name
        """n x m pre-incidence matrix."""
        return self._incidence(self.src)

    @cached_property
    def Post(self) -> sp.csr_matrix:  # noqa: N802
        """n x m post-incidence matrix."""
        return self._incidence(self.dst)

    @cached_property
    def C(self) -> sp.csr_matrix:  # noqa: N802
        """Incidence matrix ``Post - Pre``."""
        return (self.Post - self.Pre).tocsr()

    @cached_property
    def L(self) -> sp.csr_matrix:  # noqa: N802
        """|T| x |E| labeling incidence matrix: ``L[t, e] = 1`` iff λ(t) = e."""
        import scipy.sparse as sp

        obs = np.flatnonzero(self.label_id >= 0)
        data = np.ones(len(obs), dtype=np.int64)
        return sp.csr_matrix((data, (obs, self.label_id[obs])), shape=(self.n_transitions, len(self.alphabet)))

    @cached_property
    def T_o(self) -> np.ndarray:  # noqa: N802
        """Indices of observable transitions."""
        return np.flatnonzero(self.label_id >= 0)

    @cached_property
    def T_u(self) -> np.ndarray:  # noqa: N802
        """Indices of unobservable transitions."""
        return np.flatnonzero(self.label_id < 0)

    @cached_property
    def observable(self) -> np.ndarray:
        """Boolean mask of observable transitions."""
        return self.label_id >= 0

    def T(self, label: str) -> np.ndarray:  # noqa: N802
        """``T(e)``: indices of the transitions labelled ``label``."""
        return np.flatnonzero(self.label_id == self.alphabet.index(label))

    @cached_property
    def move(self) -> dict[tuple[int, int], int]:
        """``(a, b)`` -> the transition that moves a token from place a to place b."""
        return {(int(a), int(b)): t for t, (a, b) in enumerate(zip(self.src, self.dst))}

    @cached_property
    def transition_index(self) -> dict[str, int]:
        return {t: i for i, t in enumerate(self.transitions)}

    def describe(self, t: int) -> str:
        """``'t3 = s1 -> s5 [e1]'``."""
        lab = self.labels[t] or "ε"
        return f"{self.transitions[t]} = {self.places[self.src[t]]} -> {self.places[self.dst[t]]} [{lab}]"
