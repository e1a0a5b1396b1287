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
    with pytest.raises(PlanningError, match="broken.pddl:1: malformed PDDL"):
        Domain.read(broken)
    with pytest.raises(PlanningError, match="missing.pddl: cannot read the PDDL domain"):
        Domain.read(tmp_path / "missing.pddl")


def test_undeclared_parent_types_are_found():
    assert undeclared_parent_types("(:types slot area - location brick)") == ["location"]
    assert undeclared_parent_types("(:types brick location - object slot - location)") == []


BLOCKS = """(define (domain blocks)
  (:requirements :strips :typing)
  (:types block station - object robot - station)
  (:constants home - station)
  (:predicates (on ?x - block ?y - block) (yes ?x - block) (at ?x - block ?s - station ?z - block)
               (handempty) (clear ?x - block) (mounted ?b - block) (busy) (waiting) (idle))
  (:action noop :parameters (?x - block) :precondition (handempty) :effect (yes ?x)))"""


@pytest.fixture
def blocks():
    return Domain.parse(BLOCKS, "blocks.pddl")


def test_every_word_of_a_symbol_map_stays_a_name_and_errors_name_the_line(tmp_path, blocks):
    path = tmp_path / "symbols.yaml"
    path.write_text("objects:\n  block: block\npredicates:\n  on: {link: on}\n  yes: {flag: no}\n"
                    "  clear: {unlinked: on}\n")
    symbols = SymbolMap.read(path, blocks)
    assert set(symbols.rules) == {"on", "yes", "clear"}  # not True: YAML 1.1 would have read on/yes as booleans
    assert symbols.rules["on"].parameter == "on" and symbols.rules["yes"].parameter == "no"
    path.write_text("objects:\n  block: block\npredicates:\n  on: {link: on}\n\n  yes: {link: on}\n")
    with pytest.raises(PlanningError, match=r"symbols.yaml, line 6: predicates.yes: a 'link' rule needs a "
                                            r"predicate of 2 argument\(s\), yes has 1 \(block\)"):
        SymbolMap.read(path, blocks)
    path.write_text("objects:\n  block: blok\n")
    with pytest.raises(PlanningError, match=r"symbols.yaml, line 2: objects.block: type 'blok' is not in the domain"):
        SymbolMap.read(path, blocks)
    path.write_text("predicates:\n  on: {link: on}\n  on: {link: under}\n")
    with pytest.raises(PlanningError, match=r"symbols.yaml: line 3: key 'on' given twice"):
        SymbolMap.read(path, blocks)
    path.write_text("predicates:\n  on: {link: [on\n")
    with pytest.raises(PlanningError, match=r"symbols.yaml: line \d+: not valid YAML"):
        SymbolMap.read(path, blocks)


def test_0_ary_and_n_ary_facts_constants_and_static_facts(blocks):
    data = {"objects": {"block": "block", "robot": "robot"}, "constants": {"dock": "station"},
            "facts": ["(on b1 b2)"],
            "predicates": {"at": {"link": ["station", "beside"]},        # 3-ary: (at ?x ?s ?z)
                           "handempty": {"object": "hand", "unlinked": "held_by"},  # 0-ary from a link
                           "busy": {"object": "arm", "flag": "busy"},        # 0-ary from a parameter
                           "waiting": {"some": {"type": "block", "state": "waiting"}},  # 0-ary query
                           "idle": {"none": {"state": "working"}},
                           "mounted": {"object": "arm", "link": "tool"},     # 1-ary from a named object
                           "clear": {"is": {"state": "clear"}}}}
    symbols = SymbolMap.parse(data, blocks, "symbols.yaml")
    board = Blackboard()
    with board.transaction() as tx:
        tx.add("arm", "machine", busy=False, tool="b1")
        tx.add("r1", "robot")
        tx.add("b1", "block", station="r1", beside="b2", state="clear")
        tx.add("b2", "block", station="home", beside="b1", state="waiting")
    kb = KnowledgeBase(blocks, symbols, board, facts=[parse_literal("(yes b2)")])
    assert kb.objects == {"dock": "station", "r1": "robot", "b1": "block", "b2": "block"}
    assert kb.known_objects()["home"] == "station"  # the domain's constant
    expected = {("at", "b1", "r1", "b2"), ("at", "b2", "home", "b1"), ("handempty",), ("waiting",), ("idle",),
                ("mounted", "b1"), ("clear", "b1"), ("on", "b1", "b2"), ("yes", "b2")}
    assert kb.atoms == expected
    board.update("b1", held_by="hand", state="working")
    board.update("arm", busy=True, tool=None)
    board.update("b2", state="done")
    assert kb.atoms == expected - {("handempty",), ("waiting",), ("idle",), ("mounted", "b1"), ("clear", "b1")} \
        | {("busy",)}
    fresh = KnowledgeBase(blocks, symbols, board, facts=[parse_literal("(yes b2)")])
    assert fresh.atoms == kb.atoms
    kb.apply([parse_literal(t) for t in ("(not (busy))", "(mounted b2)", "(clear b2)", "(at b1 home b2)")])
    assert board.get("arm")["busy"] is False and board.get("arm")["tool"] == "b2"
    assert board.get("b2")["state"] == "clear" and board.get("b1")["station"] == "home"
    kb.apply([parse_literal("(not (clear b2))")])
    assert board.get("b2")["state"] is None
    with pytest.raises(PlanningError, match=r"effect\(s\) \(handempty\) did not follow"):
        kb.apply([parse_literal("(handempty)")])


def test_static_facts_and_constants_are_checked(blocks):
    board = Blackboard()
    board.add("b1", "block")
    for data, message in [
        ({"facts": ["(on b1)"]}, r"symbols.yaml: facts.0: on takes 2 argument\(s\), got 1"),
        ({"facts": ["(onn b1 b1)"]}, "facts.0: unknown predicate 'onn'"),
        ({"facts": ["(not (on b1 b1))"]}, "expected a ground atom"),
        ({"constants": {"dock": "pier"}}, "constants.dock: type 'pier' is not in the domain"),
        ({"predicates": {"busy": {"object": "arm", "same": "x"}}}, "predicates.busy.object: a 'same' rule takes no object"),
        ({"predicates": {"handempty": {"flag": "x"}}}, r"a 'flag' rule needs a predicate of 1 argument\(s\), handempty has 0"),
        ({"predicates": {"on": {"link": "x"}}, "facts": ["(on b1 b1)"]}, "follows from the blackboard"),
    ]:
        with pytest.raises(PlanningError, match=message):
            SymbolMap.parse({"objects": {"block": "block"}, **data}, blocks, "symbols.yaml")
    symbols = SymbolMap.parse({"objects": {"block": "block"}, "facts": ["(on b1 b9)"]}, blocks, "symbols.yaml")
    kb = KnowledgeBase(blocks, symbols, board)  # the board may be filled later: checked per problem
    with pytest.raises(PlanningError, match=r"static fact \(on b1 b9\): unknown object 'b9'"):
        kb.problem([parse_literal("(handempty)")])
    symbols = SymbolMap.parse({"objects": {"block": "block"}, "predicates": {"busy": {"object": "amr", "flag": "busy"}}},
                              blocks, "symbols.yaml")
    with pytest.raises(PlanningError, match="symbols.yaml: predicates.busy.object: no object 'amr' is on the blackboard"):
        KnowledgeBase(blocks, symbols, board).problem([parse_literal("(handempty)")])


def test_the_kitting_map_stays_equal_to_a_fresh_derivation_after_random_changes():
    import sys

    sys.path.insert(0, str(ROOT / "tests" / "data" / "kitting"))
    import kitting_cell as cell

    domain = Domain.read(cell.DOMAIN)
    symbols = SymbolMap.read(cell.SYMBOLS, domain)
    rng = random.Random(3)
    board = Blackboard()
    cell.seed(board, 8)
    kb = KnowledgeBase(domain, symbols, board)
    places = ["conveyor_1", "hand", "slot_0", "slot_3", None, "rack", "flange"]
    for _ in range(300):
        target = rng.choice([f"part_{rng.randrange(10)}", "tool_vacuum", "tool_fingers", "robot", "slot_1"])
        if target not in board:
            board.add(target, "part", part_kind=rng.choice(cell.KINDS), grip="vacuum", location="conveyor_1")
        elif rng.random() < 0.1 and target.startswith("part"):
            board.remove(target)
        elif target == "robot":
            board.update("robot", tool=rng.choice(["tool_vacuum", "tool_fingers", None, "part_1"]))
        else:
            board.update(target, location=rng.choice(places), grip=rng.choice(["vacuum", "fingers"]))
        fresh = KnowledgeBase(domain, symbols, board)
        assert kb.atoms == fresh.atoms and kb.objects == fresh.objects
        fresh.close()
