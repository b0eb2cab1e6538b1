"""The labeled Petri net of the paper's Example 1 (Figs. 1-2)."""

from __future__ import annotations

import numpy as np

from opaqueplan.examples import paper_problem

PAPER_LABELS = {
    "e1": {2, 3, 4, 16, 17, 18, 30, 31, 32, 44},
    "e2": {1, 6, 7, 8, 15, 20, 21, 22, 29, 34, 35, 36, 43, 46},
    "e3": {5, 10, 11, 12, 19, 24, 25, 26, 33, 38, 39, 40, 45, 48},
    "e4": {9, 14, 27, 37, 41, 42, 47},
}


def _numbers(net, idx) -> set[int]:
    return {int(net.transitions[t][1:]) for t in idx}


def test_example1_net_has_the_papers_size_and_label_sets():
    net = paper_problem().net
    assert net.n_places == 16 and net.n_transitions == 48
    assert net.alphabet == ("e1", "e2", "e3", "e4")
    for label, expected in PAPER_LABELS.items():
        assert _numbers(net, net.T(label)) == expected, label
    assert _numbers(net, net.T_u) == {13, 23, 28}
    assert len(net.T_o) + len(net.T_u) == 48


def test_transition_numbering_follows_fig2():
    net = paper_problem().net
    for name, a, b in [
        ("t3", "s1", "s5"),
        ("t15", "s5", "s6"),
        ("t13", "s4", "s8"),
        ("t48", "s16", "s15"),
        ("t17", "s5", "s9"),
        ("t40", "s15", "s11"),
    ]:
        t = net.transition_index[name]
        assert (net.places[net.src[t]], net.places[net.dst[t]]) == (a, b), name


def test_incidence_matrices_are_consistent():
    net = paper_problem().net
    pre, post, c, lab = net.Pre.toarray(), net.Post.toarray(), net.C.toarray(), net.L.toarray()
    assert pre.shape == post.shape == c.shape == (16, 48)
    assert (pre.sum(axis=0) == 1).all() and (post.sum(axis=0) == 1).all()  # a state machine
    np.testing.assert_array_equal(c, post - pre)
    assert lab.shape == (48, 4)
    assert (lab.sum(axis=1)[net.T_u] == 0).all() and (lab.sum(axis=1)[net.T_o] == 1).all()
    e3 = net.alphabet.index("e3")
    assert set(np.flatnonzero(lab[:, e3])) == set(net.T("e3"))
