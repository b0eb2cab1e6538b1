"""PNML: the labeled net written as a standard P/T net, read back, and real PNML files read."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from opaqueplan import ScenarioError, loads
from opaqueplan.examples import paper_problem
from opaqueplan.pnml import PNML_NS, PTNET, read_pnml, to_pnml

DATA = Path(__file__).parent / "data"
NS = {"p": PNML_NS}


def test_document_is_standard_ptnet():
    p = paper_problem()
    root = ET.fromstring(to_pnml(p.net, p))
    net = root.find("p:net", NS)
    assert root.tag == f"{{{PNML_NS}}}pnml" and net.get("type") == PTNET
    places = net.findall("p:page/p:place", NS)
    assert len(places) == 16 and len(net.findall("p:page/p:transition", NS)) == 48
    assert len(net.findall("p:page/p:arc", NS)) == 96
    marked = {pl.get("id"): pl.find("p:initialMarking/p:text", NS).text for pl in places
              if pl.find("p:initialMarking", NS) is not None}
    assert marked == {"s1": "1", "s16": "1"}  # the robots' starts
    t3 = net.find("p:page/p:transition[@id='t3']", NS)
    assert t3.find("p:toolspecific[@tool='opaqueplan']/p:label", NS).text == "e1"
    t13 = net.find("p:page/p:transition[@id='t13']", NS)
    assert t13.find("p:toolspecific/p:unobservable", NS) is not None  # s4 -> s8 is silent
    arc = net.find("p:page/p:arc[@id='t3_in']", NS)
    assert (arc.get("source"), arc.get("target"), arc.find("p:inscription/p:text", NS).text) == ("s1", "t3", "1")


def test_round_trip_keeps_the_labeled_net():
    p = paper_problem(secret=("r1", "r2"))
    back = read_pnml(to_pnml(p.net, p))
    net = back.to_labeled_net()
    assert net.places == p.net.places and net.transitions == p.net.transitions
    assert np.array_equal(net.src, p.net.src) and np.array_equal(net.dst, p.net.dst)
    assert net.labels == p.net.labels and net.alphabet == p.net.alphabet
    assert (net.C != p.net.C).nnz == 0 and (net.L != p.net.L).nnz == 0
    assert back.initial_marking().tolist() == [1] + [0] * 14 + [1]
    assert back.robots == [("r1", "s1", True), ("r2", "s16", True)]
    assert back.positions["s6"] == (80.0, 80.0)  # cell (1, 1), 40 pixels a cell, from 40


def test_round_trip_weights_shared_starts_and_odd_cell_names():
    p = loads(
        "workspace:\n  graph: {cells: [dock A, b, c], edges: [[dock A, b], [b, c]]}\n"
        "observation: {labels: cell}\nrobots: {r1: dock A, r2: dock A}\nweights: {t3: 2.5}\nhorizon: 1\n"
        "collisions: ignore\n"
    )
    text = to_pnml(p.net, p)
    back = read_pnml(text)
    assert back.places == ["p1", "b", "c"]  # 'dock A' is no XML id, so it gets one
    assert back.to_labeled_net().places == ("dock A", "b", "c")
    assert back.marking == {"p1": 2}
    assert back.weights == {"t3": 2.5}
    q = loads("workspace:\n  graph: {cells: [t1, x], edges: [[t1, x]]}\nobservation: {labels: cell}\n"
              "robots: {r1: t1}\nhorizon: 1\n")
    assert read_pnml(to_pnml(q.net, q)).places == ["p1", "p2"]  # a cell named t1 would clash with transition t1


@pytest.mark.parametrize(
    ("name", "places", "transitions", "arcs", "tokens"),
    [
        ("RobotManipulation-PT-00001.model.pnml", 15, 11, 34, 7),
        ("SatelliteMemory-PT-X00100Y0003.model.pnml", 13, 10, 40, 298),
    ],
)
def test_model_checking_contest_nets_load(name, places, transitions, arcs, tokens):
    net = read_pnml(DATA / name)
    assert (len(net.places), len(net.transitions), len(net.arcs)) == (places, transitions, arcs)
    assert int(net.initial_marking().sum()) == tokens
    pre, post = net.matrices()
    assert pre.shape == (places, transitions) and pre.sum() > 0 and post.sum() > 0
    assert all(lab is None for lab in net.labels.values())
    with pytest.raises(ScenarioError, match=r"pnml: transition .* does not move one token from one place"):
        net.to_labeled_net()


def test_weighted_arcs_are_read():
    net = read_pnml(DATA / "SatelliteMemory-PT-X00100Y0003.model.pnml")
    assert max(w for _, _, w in net.arcs) == 100


def test_without_namespace_and_with_nested_pages():
    doc = (
        "<pnml><net id='n' type='x'><page id='a'><page id='b'>"
        "<place id='p'><initialMarking><text>3</text></initialMarking></place>"
        "<transition id='t'/><place id='q'/></page>"
        "<arc id='a1' source='p' target='t'/><arc id='a2' source='t' target='q'>"
        "<inscription><text>1</text></inscription></arc></page></net></pnml>"
    )
    net = read_pnml(doc)
    assert net.places == ["p", "q"] and net.marking == {"p": 3}
    assert net.to_labeled_net().src.tolist() == [0]


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ("<!DOCTYPE x [<!ENTITY a 'aaaa'>]><pnml/>", r"has a DOCTYPE or ENTITY declaration"),
        ("<pnml><net>", r"is not well-formed XML"),
        ("<petri/>", r"is not PNML \(root element <petri>\)"),
        ("<pnml/>", r"has no <net>"),
        ("<pnml><net><place/></net></pnml>", r"a <place> in 'document' has no id"),
        ("<pnml><net><place id='p'/><place id='p'/></net></pnml>", r"id 'p' is used twice"),
        ("<pnml><net><place id='p'/><place id='q'/><arc id='a' source='p' target='q'/></net></pnml>",
         r"arc 'a' must join a place and a transition, got 'p' -> 'q'"),
        ("<pnml><net><place id='p'><initialMarking><text>two</text></initialMarking></place></net></pnml>",
         r"initialMarking of place 'p' must be a whole number, got 'two'"),
        ("<pnml><net><place id='p'/><transition id='t'/><arc id='a' source='p' target='t'>"
         "<inscription><text>-1</text></inscription></arc></net></pnml>",
         r"inscription of arc 'a' must not be negative, got '-1'"),
    ],
)
def test_reader_errors(doc, message):
    with pytest.raises(ScenarioError, match=message):
        read_pnml(doc)


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"pnml: file not found: .*none.pnml"):
        read_pnml(tmp_path / "none.pnml")


def test_cli_export_pnml(tmp_path, cli, paper_yaml):
    sc = tmp_path / "paper.yaml"
    sc.write_text(paper_yaml)
    out = tmp_path / "net.pnml"
    r = cli("export", sc, "--pnml", out)
    assert r.code == 0 and "net written to" in r.out
    assert read_pnml(out).to_labeled_net().n_transitions == 48
    r = cli("export", sc, "--pnml", out)
    assert r.code == 2 and "exists (use --force to replace it)" in r.err


def test_security_options_round_trip():
    from opaqueplan.examples import PAPER_YAML

    p = loads(PAPER_YAML.replace("security: {secret: [r1], hide: final}",
                                 "security: {secret: {r1: {k: 3, spread: 2.5}, r2: {sensitive: [P5]}}, hide: initial, "
                                 "sensitive: [P2, P3], intruder: {knows_task: true}}"))
    back = read_pnml(to_pnml(p.net, p)).security
    assert back == {
        "hide": "initial",
        "knows_task": True,
        "secret": {"r1": {"k": 3, "spread": 2.5, "sensitive": ["P2", "P3"]}, "r2": {"k": 2, "sensitive": ["P5"]}},
    }
    # the keys are the scenario's: the problem they describe is the one written
    from opaqueplan.problem import Problem

    rebuilt = Problem.create(p.workspace, robots={"r1": "s1", "r2": "s16"},
                             regions={r: [p.net.places[c] for c in cells] for r, cells in p.regions.items()},
                             task=p.task, secret=back["secret"], hide=back["hide"], knows_task=back["knows_task"],
                             horizon=p.horizon)
    assert dict(rebuilt.secrecy) == dict(p.secrecy) and rebuilt.hide == p.hide and rebuilt.knows_task
    plain = paper_problem(secret=("r1",))
    assert read_pnml(to_pnml(plain.net, plain)).security == {
        "hide": "final", "knows_task": False, "secret": {"r1": {"k": 2, "sensitive": []}}}


def test_a_bad_security_value_names_the_robot():
    text = to_pnml(paper_problem().net, paper_problem(secret=("r1",))).replace('k="2"', 'k="two"')
    with pytest.raises(ScenarioError, match="pnml: security k of robot 'r1' must be a whole number"):
        read_pnml(text)
