"""The symbolic knowledge base: tarski-parsed domain, atoms kept in step with the blackboard."""

from __future__ import annotations

import random

import pytest
from support import ROOT

from repac_core.blackboard import Blackboard
from repac_core.description import parse_literal
from repac_core.errors import PlanningError
from repac_core.kb import KnowledgeBase
from repac_core.pddl import Domain, undeclared_parent_types
from repac_core.symbols import SymbolMap

PLANNING = ROOT / "tests" / "data" / "planning"  # the core tests' own refill domain (the LEGO one: domains/lego/planning)


@pytest.fixture(scope="module")
def domain():
    return Domain.read(PLANNING / "domain.pddl")


@pytest.fixture(scope="module")
def symbols(domain):
    return SymbolMap.read(PLANNING / "symbols.yaml", domain)


def _world(board: Blackboard, bricks: int = 2) -> None:
    with board.transaction() as tx:
        tx.add("gripper", "gripper")
        tx.add("table", "location", kind="table")
        tx.add("slot_a", "location", kind="storage", brick_type="2x2")
        tx.add("slot_b", "location", kind="storage", brick_type="2x4")
        for i in range(bricks):
            tx.add(f"brick{i}", "brick", brick_type="2x2" if i % 2 == 0 else "2x4", location="table")


def test_the_domain_is_read_with_its_types_predicates_actions_and_requirements(domain):
    assert domain.requirements == {":strips", ":typing"}
    assert domain.is_a("slot", "location") and not domain.is_a("location", "slot")
    assert domain.predicates["fits"].types == ("brick", "slot")
    pick = domain.actions["pick_brick"]
    assert pick.parameters == (("brick", "brick"), ("location", "area"), ("gripper", "gripper"))
    assert [str(p) for p in pick.preconditions] == ["(brick-at ?brick ?location)", "(gripper-free ?gripper)"]
    assert "(not (gripper-free ?gripper))" in [str(e) for e in pick.effects]


def test_objects_and_facts_follow_the_blackboard(domain, symbols):
    board = Blackboard()
    _world(board)
    kb = KnowledgeBase(domain, symbols, board)
    assert kb.objects == {"gripper": "gripper", "table": "area", "slot_a": "slot", "slot_b": "slot",
                          "brick0": "brick", "brick1": "brick"}
    assert kb.atoms == {("gripper-free", "gripper"), ("slot-free", "slot_a"), ("slot-free", "slot_b"),
                        ("brick-at", "brick0", "table"), ("brick-at", "brick1", "table"),
                        ("fits", "brick0", "slot_a"), ("fits", "brick1", "slot_b")}
    board.update("brick0", location="slot_a")
    assert {("brick-at", "brick0", "slot_a"), ("slot-filled", "slot_a")} <= kb.atoms
    assert ("slot-free", "slot_a") not in kb.atoms
    board.remove("brick1")
    assert "brick1" not in kb.objects and not any("brick1" in atom for atom in kb.atoms)
    board.add("brick9", "brick", brick_type="2x4", location="table")
    assert ("fits", "brick9", "slot_b") in kb.atoms


def test_effects_become_blackboard_writes_and_derived_facts_follow(domain, symbols):
    board = Blackboard()
    _world(board)
    kb = KnowledgeBase(domain, symbols, board)
    pick = [parse_literal(t) for t in ("(brick-in-gripper brick0 gripper)", "(not (brick-at brick0 table))",
                                       "(not (gripper-free gripper))")]
    kb.apply(pick)
    assert board.get("brick0").parameters["held_by"] == "gripper"
    assert board.get("brick0").parameters["location"] is None
    assert ("gripper-free", "gripper") not in kb.atoms
    with pytest.raises(PlanningError, match=r"effect\(s\) \(gripper-free gripper\) did not follow"):
        kb.apply([parse_literal("(gripper-free gripper)")])


def test_incremental_sync_equals_a_fresh_derivation_after_random_changes(domain, symbols):
    rng = random.Random(7)
    board = Blackboard()
    _world(board, bricks=6)
    kb = KnowledgeBase(domain, symbols, board)
    places = ["table", "slot_a", "slot_b", None, "nowhere"]
    for _ in range(300):
        brick = f"brick{rng.randrange(8)}"
        action = rng.random()
        if brick not in board:
            board.add(brick, "brick", brick_type=rng.choice(["2x2", "2x4"]), location=rng.choice(places))
        elif action < 0.1:
            board.remove(brick)
        elif action < 0.2:
            board.update(brick, brick_type=rng.choice(["2x2", "2x4", "1x1"]))
        elif action < 0.3:
            board.update("gripper" if rng.random() < 0.5 else "slot_a", note=rng.random())
        else:
            board.update(brick, location=rng.choice(places), held_by=rng.choice([None, "gripper", None]))
        fresh = KnowledgeBase(domain, symbols, board)
        assert kb.atoms == fresh.atoms and kb.objects == fresh.objects
        fresh.close()


def test_symbol_maps_are_checked_against_the_domain(domain):
    cases = [
        ({"objects": {"brick": "block"}}, "objects.brick: type 'block' is not in the domain"),
        ({"predicates": {"brick-on": {"link": "on"}}}, "predicates.brick-on: the domain has no predicate"),
        ({"predicates": {"fits": {"flag": "x"}}}, "a 'flag' rule needs a predicate of 1 argument(s), fits has 2"),
        ({"predicates": {"fits": {"magic": "x"}}}, "expected one of link, flag, is, linked, unlinked, same, some, none"),
        ({"stuff": {}}, "expected the keys 'objects', 'constants', 'facts', 'predicates'"),
    ]
    for data, message in cases:
        with pytest.raises(PlanningError, match=message.replace("(", r"\(").replace(")", r"\)")):
            SymbolMap.parse(data, domain, "symbols.yaml")


def test_bad_domains_are_refused_naming_the_file(tmp_path):
    broken = tmp_path / "broken.pddl"
    broken.write_text("(define (domain x) (:predicates (p ?a)) (:action a :parameters (?a) :effect (q ?a)))")
    with pytest.raises(PlanningError, match="broken.pddl: not a valid PDDL domain"):
        Domain.read(broken)
    with pytest.raises(PlanningError, match="missing.pddl: cannot read the PDDL domain"):
        Domain.read(tmp_path / "missing.pddl")


def test_undeclared_parent_types_are_found():
    assert undeclared_parent_types("(:types slot area - location brick)") == ["location"]
    assert undeclared_parent_types("(:types brick location - object slot - location)") == []
