"""A second application domain, not LEGO: a kitting cell planned and run through the
blackboard -> knowledge base -> mission path with both real backends (Fast Downward and
pyperplan), hyphenated actions bound to skills of other names, a 0-ary (hand-empty)."""

from __future__ import annotations

import sys

import pytest
from support import ROOT

from repac_core.app import Application
from repac_core.config import parse_config
from repac_core.errors import ConfigError, MissionError, NoPlanError, RequirementError
from repac_core.task import TaskStatus

sys.path.insert(0, str(ROOT / "tests" / "data" / "kitting"))
import kitting_cell as cell  # noqa: E402

BACKENDS = ["fast_downward", "pyperplan"]


def _app(tmp_path, parts=6, *, backend="fast_downward", **seed):
    app = Application(parse_config(cell.config(tmp_path, backend=backend)), manager=cell.manager())
    board = app.services["blackboard"].board
    cell.seed(board, parts, **seed)
    return app, board


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_kitting_mission_is_planned_and_run_by_the_bound_skills(tmp_path, backend):
    app, board = _app(tmp_path, backend=backend)
    kb = app.services["knowledge_base"]
    assert ("hand-empty",) in kb.atoms and ("tool-mounted", "tool_vacuum") in kb.atoms
    report = app.run_mission(app.planner.parse_mission({"name": "kit", "goal": cell.GOAL}))
    app.close()
    assert report.achieved, report.summary()
    steps = report.attempts[0].plan.plan.steps
    assert {s.skill for s in steps} == {"pick_part", "place_part", "swap_tool"}  # a tool change was needed
    assert [s.skill for s in steps].count("place_part") == 6
    assert all(s.parameters["press"] == 5.0 for s in steps if s.skill == "place_part")  # the table's values
    assert all("t" not in s.parameters and "c" not in s.parameters for s in steps)  # mapped, or left out
    task = report.attempts[0].task
    assert task.status is TaskStatus.DONE
    for slot in board.query("location", kind="kit"):
        (part,) = board.query("part", location=slot.id)
        assert part["part_kind"] == slot["part_kind"]
    assert not board.query("part", location="hand") and ("hand-empty",) in kb.atoms
    mounted = board.get("robot")["tool"]
    assert board.get(mounted)["location"] == "flange"
    assert [t.id for t in board.query("tool", location="rack")] == sorted({"tool_vacuum", "tool_fingers"} - {mounted})


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_unsolvable_kitting_mission_names_the_slot_no_part_can_fill(tmp_path, backend):
    app, board = _app(tmp_path, parts=4, backend=backend, slot_kinds=["bolt", "nut", "gear"])
    (gear,) = board.query("location", part_kind="gear")
    with pytest.raises(NoPlanError) as caught:
        app.planner.plan(app.planner.parse_mission({"name": "kit", "goal": cell.GOAL}, source="kit.yaml"))
    app.close()
    assert caught.value.unreachable == [f"(slot-filled {gear.id})"], str(caught.value)
    assert (f"kit.yaml: mission 'kit' cannot be achieved: no sequence of actions can make (slot-filled {gear.id}) "
            "true") in str(caught.value)
    assert "brick" not in str(caught.value)


def test_a_tool_missing_from_the_rack_makes_its_parts_unreachable(tmp_path):
    app, board = _app(tmp_path, parts=4, rack=())  # only the vacuum tool: bolts and brackets need fingers
    with pytest.raises(NoPlanError) as caught:
        app.planner.plan(app.planner.parse_mission({"name": "kit", "goal": cell.GOAL}))
    app.close()
    needing_fingers = sorted(f"(slot-filled {s.id})" for s in board.query("location", kind="kit")
                             if cell.GRIPS[s["part_kind"]] == "fingers")
    assert sorted(caught.value.unreachable) == needing_fingers


@pytest.mark.parametrize("backend", BACKENDS)
def test_each_slot_reachable_alone_but_not_all_together(tmp_path, backend):
    app, _ = _app(tmp_path, parts=2, backend=backend, kinds=("nut", "washer"), slot_kinds=["nut", "nut"])
    with pytest.raises(NoPlanError, match="each goal literal can be reached on its own, but not all together"):
        app.planner.plan(app.planner.parse_mission({"name": "kit", "goal": cell.GOAL}))
    app.close()


def test_negated_disjunctive_and_quantified_goals_with_fast_downward(tmp_path):
    app, board = _app(tmp_path, parts=4)
    planner = app.planner
    goal = ("(and (exists (?s - kit-slot) (part-at part_0 ?s)) (not (part-at part_1 conveyor_1))"
            " (or (holding part_2) (slot-filled slot_3)) (forall (?k - kit-tray) (exists (?s - kit-slot)"
            " (and (slot-in ?s ?k) (not (= ?s slot_0)) (slot-filled ?s)))))")
    mission = planner.parse_mission({"name": "mixed", "goal": goal})
    assert "(not (part-at part_1 conveyor_1))" in map(str, mission.goal)
    report = app.run_mission(mission, "fast_downward")
    app.close()
    assert report.achieved, report.summary()
    assert board.get("part_0")["location"].startswith("slot_") and board.get("part_1")["location"] != "conveyor_1"


def test_pyperplan_is_refused_a_negated_or_disjunctive_goal_naming_the_construct(tmp_path):
    app, _ = _app(tmp_path, parts=4, backend="pyperplan")
    planner = app.planner
    for goal, construct in [("(not (part-at part_1 conveyor_1))", r"\(not \(part-at part_1 conveyor_1\)\) in the goal of m.yaml"),
                            ("(or (holding part_2) (slot-filled slot_3))", r"\(or \(holding part_2\) \(slot-filled slot_3\)\)")]:
        mission = planner.parse_mission({"goal": goal}, source="m.yaml")
        with pytest.raises(RequirementError, match=rf"planner 'pyperplan' does not support :\S+ \(needed by {construct}"):
            planner.plan(mission)
    app.close()


def test_goals_naming_unknown_things_are_refused(tmp_path):
    app, _ = _app(tmp_path, parts=2)
    for goal, message in [("(hand-full)", "unknown predicate 'hand-full'"),
                          ("(hand-empty part_0)", r"hand-empty takes 0 argument\(s\) \(\), got 1"),
                          ("(slot-filled slot_9)", "unknown object 'slot_9'"),
                          ("(slot-filled part_0)", "'part_0' is a part, but slot-filled needs a kit-slot"),
                          ("(forall (?s - shelf) (slot-filled ?s))", "unknown type 'shelf'"),
                          ("(slot-filled ?s)", r"variable \?s is not bound")]:
        with pytest.raises(MissionError, match=message):
            app.planner.parse_mission({"goal": goal}, source="m.yaml")
    app.close()


@pytest.mark.parametrize(("actions", "message"), [
    ({}, "action change-tool: no installed skill is named 'change-tool'; bind it to one under "
         r"\[components.planner.actions.change-tool\]"),
    ({**cell.ACTIONS, "put-in-kit": {"skill": "glue_part"}}, r"actions.put-in-kit: skill 'glue_part' is not installed"),
    ({**cell.ACTIONS, "take-from-conveyor": {"skill": "pick_part", "parameters": {"p": "part", "c": "source"}}},
     r"components.planner: actions.take-from-conveyor: \?t: skill 'pick_part' has no parameter 't' for \?t"),
    ({**cell.ACTIONS, "take-from-conveyor": {"skill": "pick_part", "parameters": {"p": "source", "c": "part", "t": ""}}},
     r"actions.take-from-conveyor.parameters.p: \?p is a part in the domain, but skill 'pick_part' takes a location"),
    ({**cell.ACTIONS, "put-in-kit": {"skill": "place_part", "parameters": {"p": "part", "s": "slot", "q": "x"}}},
     r"actions.put-in-kit.parameters.q: action put-in-kit has no parameter \?q"),
    ({**cell.ACTIONS, "put-in-kit": {"skill": "place_part", "parameters": {"p": "part", "s": "press"}}},
     r"parameter 'press' is a float, which cannot take the object \?s"),
    ({**cell.ACTIONS, "change-tool": {"skill": "swap_tool", "parameters": {"old": "current", "new": ""}}},
     r"actions.change-tool: skill 'swap_tool' needs 'tool', which action change-tool does not give"),
    ({**cell.ACTIONS, "fly": {"skill": "pick_part"}}, r"actions.fly: the domain .* has no action 'fly'"),
    ({**cell.ACTIONS, "put-in-kit": {**cell.ACTIONS["put-in-kit"], "types": {"s": "location"}}},
     r"actions.put-in-kit.types.s: \?s is a kit-slot in the domain .*, but the table's types say location"),
    ({**cell.ACTIONS, "put-in-kit": {**cell.ACTIONS["put-in-kit"], "types": {"x": "kit-slot"}}},
     r"actions.put-in-kit.types.x: action put-in-kit has no parameter \?x"),
    ({**cell.ACTIONS, "put-in-kit": {**cell.ACTIONS["put-in-kit"], "types": ["kit-slot"]}},
     r"actions.put-in-kit.types: expected a table of action parameter -> PDDL type"),
])
def test_the_action_table_is_checked_when_the_application_starts(tmp_path, actions, message):
    with pytest.raises(ConfigError, match=message):
        Application(parse_config(cell.config(tmp_path, actions=actions)), manager=cell.manager())


def test_quantifiers_range_over_a_type_and_its_subtypes(tmp_path):
    app, board = _app(tmp_path, parts=4)
    planner = app.planner
    anywhere = planner.parse_mission({"goal": "(exists (?l - location) (part-at part_0 ?l))"})
    (disjunction,) = anywhere.formulas
    locations = {o.id for o in board.query("location")}  # the conveyor and every kit slot: both locations
    assert {c.literal.arguments[1] for c in disjunction.children} == locations
    nowhere = planner.parse_mission({"goal": "(forall (?l - location) (not (part-at part_0 ?l)))"})
    assert {lit.arguments[1] for lit in nowhere.goal} == locations and all(lit.negated for lit in nowhere.goal)
    app.close()


def test_the_action_table_generates_the_hyphenated_actions_from_the_skills():
    """``domain generate`` through the table: each action under its name, its parameters renamed and
    narrowed; what the hand-written domain adds for the application (the mounted tool ?t that must
    grasp the part, the trays) is all ``domain diff`` names."""
    from repac_core.action_table import read_entries
    from repac_core.domain_diff import diff_domains
    from repac_core.domain_tools import generate_domain
    from repac_core.pddl import parse_domain, read_domain

    manager = cell.manager()
    table = {**cell.ACTIONS, "take-from-conveyor": {**cell.ACTIONS["take-from-conveyor"], "types": {"c": "conveyor"}},
             "put-in-kit": {**cell.ACTIONS["put-in-kit"], "types": {"s": "kit-slot"}}}
    text = generate_domain([manager.describe(n) for n in manager.skills], "kitting", actions=read_entries(table),
                           subtypes={"conveyor": "location", "kit-slot": "location"})
    assert "(:action take-from-conveyor\n    :parameters (?p - part ?c - conveyor)" in text
    assert diff_domains(parse_domain(text, "generated"), read_domain(cell.DOMAIN)) == [
        "type kit-tray: only in B (kit-tray - object)",
        "predicate grasps: only in B ((grasps ?1 - tool ?2 - part))",
        "predicate slot-in: only in B ((slot-in ?1 - kit-slot ?2 - kit-tray))",
        "action take-from-conveyor: 2 parameter(s) in A (?p - part ?c - conveyor), "
        "3 in B (?p - part ?c - conveyor ?t - tool)"]
