"""Missions and task planning with the real Fast Downward and pyperplan (repac-planners plugin)."""

from __future__ import annotations

import pytest
from support import ROOT, manager_with

from repac_core import ObjectSpec, Param, PrimitiveSkill, SkillDescription
from repac_core.app import Application
from repac_core.config import parse_config
from repac_core.domain_tools import check_domain, generate_domain
from repac_core.errors import (
    ConfigError,
    MissionError,
    NoPlanError,
    PlannerTimeout,
    PlanningError,
    RequirementError,
)
from repac_core.pddl import Domain
from repac_core.task import TaskStatus

PLANNING = ROOT / "tests" / "data" / "planning"  # the test skills' own refill domain (the LEGO one: domains/lego/planning)


class PickBrick(PrimitiveSkill):
    """Moves nothing: the knowledge base applies the effects (this test is about planning)."""

    description = SkillDescription(
        "pick_brick", "pick the given brick from its location with the gripper",
        objects=(ObjectSpec("brick", "brick", parameters=("brick_type",)), ObjectSpec("location", "location"),
                 ObjectSpec("gripper", "gripper")),
        preconditions=("(brick-at ?brick ?location)", "(gripper-free ?gripper)"),
        effects=("(brick-in-gripper ?brick ?gripper)", "(not (brick-at ?brick ?location))",
                 "(not (gripper-free ?gripper))"))

    def on_execute(self):
        board = self.context.services["blackboard"].board
        if board.get(self.parameters["brick"]).get("slippery"):
            raise RuntimeError(f"grasp missed {self.parameters['brick']}")


class PlaceBrick(PrimitiveSkill):
    description = SkillDescription(
        "place_brick", "put the held brick into a storage slot",
        objects=(ObjectSpec("brick", "brick"), ObjectSpec("location", "location"), ObjectSpec("gripper", "gripper")),
        preconditions=("(brick-in-gripper ?brick ?gripper)", "(slot-free ?location)", "(fits ?brick ?location)"),
        effects=("(brick-at ?brick ?location)", "(gripper-free ?gripper)", "(slot-filled ?location)",
                 "(not (brick-in-gripper ?brick ?gripper))", "(not (slot-free ?location))"))


class Look(PrimitiveSkill):
    """Stands in for perception: it finds that no brick is slippery any more."""

    description = SkillDescription("look", "look at the bricks again", results=(Param("seen", "int"),))

    def on_execute(self):
        board = self.context.services["blackboard"].board
        with board.transaction() as tx:
            for brick in board.query("brick", slippery=True):
                tx.update(brick.id, slippery=False)
        self.results["seen"] = len(board.query("brick"))


REFILL = {"name": "refill", "goal": "(forall (?s - slot) (slot-filled ?s))"}


def _app(tmp_path, bricks=("2x2", "2x4", "2x2"), slots=("2x2", "2x4", "2x2"), **planner):
    if "refresh" in planner:
        refresh = tmp_path / "refresh.yaml"
        refresh.write_text("steps:\n  - skill: look\n")
        planner["refresh"] = str(refresh)
    config = parse_config({"application": {"stage": 3}, "components": {
        "blackboard": {"path": ":memory:"},
        "knowledge_base": {"domain": str(PLANNING / "domain.pddl"), "symbols": str(PLANNING / "symbols.yaml")},
        "planner": {"workdir": str(tmp_path / "plans"), "timeout": 20, **planner}}})
    app = Application(config, manager=manager_with(PickBrick, PlaceBrick, Look,
                                                   repac_register_planners=_real_backends))
    board = app.services["blackboard"].board
    with board.transaction() as tx:
        tx.add("gripper", "gripper")
        tx.add("table", "location", kind="table")
        for i, brick_type in enumerate(slots):
            tx.add(f"slot_{i}", "location", kind="storage", brick_type=brick_type)
        for i, brick_type in enumerate(bricks):
            tx.add(f"brick_{i}", "brick", brick_type=brick_type, location="table")
    return app, board


def _real_backends(register):
    from repac_planners.plugin import repac_register_planners  # the installed plugin's own hook

    repac_register_planners(register)


@pytest.mark.parametrize("backend", ["fast_downward", "pyperplan"])
def test_a_refill_mission_is_planned_and_run_until_every_slot_is_filled(tmp_path, backend):
    app, board = _app(tmp_path)
    report = app.run_mission(app.planner.parse_mission({**REFILL, "backend": backend}))
    app.close()
    assert report.achieved, report.summary()
    attempt = report.attempts[0]
    assert attempt.plan.backend == backend and len(attempt.plan.plan.steps) == 6
    assert [s.skill for s in attempt.plan.plan.steps] == ["pick_brick", "place_brick"] * 3
    for slot in board.query("location", kind="storage"):
        assert [b.get("brick_type") for b in board.query("brick", location=slot.id)] == [slot["brick_type"]]
    assert attempt.plan.problem_file.read_text() == attempt.plan.problem
    assert "(:goal (and" in attempt.plan.problem and "(slot-filled slot_2)" in attempt.plan.problem


def test_the_world_disagreeing_with_the_plan_leads_to_a_refresh_and_a_new_plan(tmp_path):
    app, board = _app(tmp_path, refresh=True)
    board.update("brick_1", slippery=True)
    events = []
    report = app.run_mission(app.planner.parse_mission(REFILL), on_event=events.append)
    app.close()
    assert report.achieved and len(report.attempts) == 2, report.summary()
    assert "grasp missed brick_1" in report.attempts[0].outcome
    assert "refreshing the world before planning again" in events


def test_missions_are_checked_against_the_domain_first(tmp_path):
    app, _ = _app(tmp_path)
    planner = app.planner
    for goal, message in [
        (["(slot-filed slot_0)"], "unknown predicate 'slot-filed'"),
        (["(slot-filled slot_9)"], "unknown object 'slot_9'"),
        (["(slot-filled brick_0)"], "'brick_0' is a brick, but slot-filled needs a slot"),
        (["(brick-at brick_0)"], "brick-at takes 2 argument(s) (brick location), got 1"),
        ("(forall (?s - shelf) (slot-filled ?s))", "unknown type 'shelf'"),
        ("(and (slot-filled slot_0)", "unbalanced parentheses"),
    ]:
        with pytest.raises(MissionError, match=message.replace("(", r"\(").replace(")", r"\)")):
            planner.parse_mission({"goal": goal}, source="m.yaml")
    app.close()


def test_an_unsolvable_mission_names_the_unreachable_goal_literals(tmp_path):
    app, _ = _app(tmp_path, slots=("2x2", "2x4", "1x1"))
    with pytest.raises(NoPlanError) as caught:
        app.planner.plan(app.planner.parse_mission(REFILL, source="refill.yaml"))
    app.close()
    assert caught.value.unreachable == ["(slot-filled slot_2)"]
    assert "refill.yaml: mission 'refill' cannot be achieved" in str(caught.value)


def test_a_planner_timeout_has_its_own_message(tmp_path):
    bricks = ("2x2",) * 7
    app, _ = _app(tmp_path, bricks=bricks, slots=("2x2",) * 8, timeout=1)
    with pytest.raises(PlannerTimeout, match="found no plan within 1 s") as caught:
        app.planner.plan(app.planner.parse_mission(REFILL))
    app.close()
    # what the time left allowed: the diagnosis (each slot reachable alone), or saying it was too short
    assert ("unreachable as a whole" in str(caught.value)) != ("time left was too short" in str(caught.value))
    assert not _planner_processes(tmp_path), "a timed-out planner leaves no process behind"


def _planner_processes(folder) -> list[str]:
    """Fast Downward processes of a test's own planner (its files are in ``folder``: other test
    runs and benchmarks may plan at the same time)."""
    from pathlib import Path

    ours = str(folder)
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            text = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if "repac-fd-" in text and ours in text:
            found.append(text)
    return found


def test_a_missing_backend_and_unsupported_requirements_are_named(tmp_path):
    app, _ = _app(tmp_path)
    with pytest.raises(PlanningError, match="planner backend 'madagascar' is not installed \\(installed: fast_downward, pyperplan"):
        app.planner.plan(app.planner.parse_mission(REFILL), "madagascar")
    negative = Domain.parse((PLANNING / "domain.pddl").read_text().replace(":strips :typing",
                                                                           ":strips :typing :negative-preconditions"),
                            "negative.pddl")
    with pytest.raises(RequirementError, match=r"negative.pddl: planner 'pyperplan' does not support "
                                               r":negative-preconditions \(declared in \(:requirements"):
        app.planner.check_backend(app.planner.backend("pyperplan"), negative)
    with pytest.raises(PlanningError, match=r"types.pddl:\d+: parent type\(s\) location used in \(:types ...\) but not declared"):
        Domain.parse((PLANNING / "domain.pddl").read_text().replace("brick gripper location - object",
                                                                    "brick gripper - object"), "types.pddl")
    app.close()


def test_a_precondition_that_does_not_hold_refuses_the_skill_naming_the_literal(tmp_path):
    app, board = _app(tmp_path)
    board.update("brick_0", location="slot_0")
    task = app.run(app.parse_plan({"steps": [{"skill": "pick_brick", "parameters": {
        "brick": "brick_0", "location": "table", "gripper": "gripper"}}]}), timeout=10)
    app.close()
    assert task.status is TaskStatus.FAILED
    assert ("skill 'pick_brick': precondition (brick-at ?brick ?location) is false: (brick-at brick_0 table) "
            "does not hold (brick_0.location is slot_0)") in task.failure.error  # what is the case instead
    assert board.get("brick_0")["location"] == "slot_0" and board.get("brick_0").get("held_by") is None


def test_a_domain_generated_from_the_skills_agrees_with_them(tmp_path):
    descriptions = [PickBrick.description, PlaceBrick.description, Look.description]
    text = generate_domain(descriptions, "generated")
    domain = Domain.parse(text, "generated.pddl")
    assert set(domain.actions) == {"pick_brick", "place_brick"}
    assert check_domain(domain, descriptions) == []

def test_the_hand_written_domain_is_checked_against_the_skills():
    import dataclasses

    hand_written = Domain.read(PLANNING / "domain.pddl")
    assert check_domain(hand_written, [PickBrick.description, PlaceBrick.description]) == []
    sloppy = dataclasses.replace(PickBrick.description, preconditions=("(brick-at ?brick ?location)",),
                                 objects=PickBrick.description.objects[:2] + (ObjectSpec("hand", "gripper"),))
    assert check_domain(hand_written, [sloppy]) == [
        "action pick_brick: skill object 'hand' is not a parameter of the action",
        "action pick_brick: parameter ?gripper is not an object of skill 'pick_brick'",
        "action pick_brick: precondition (gripper-free ?gripper) is in the domain but not in skill 'pick_brick'",
        "action place_brick: no installed skill of that name",
    ]


def test_an_optimal_search_on_request(tmp_path):
    app, _ = _app(tmp_path, fast_downward={"search": "seq-opt-lmcut"})
    result = app.planner.plan(app.planner.parse_mission(REFILL))
    app.close()
    assert len(result.plan.steps) == 6  # the shortest plan: one pick and one place per slot
    with pytest.raises(ConfigError, match="components.planner: fast_downward: unknown search 'fastest'"):
        _app(tmp_path, fast_downward={"search": "fastest"})  # refused when the application starts


ADL = """(define (domain cell)
  (:requirements :adl :typing)
  (:types thing place - object bin - place)
  (:constants dock - place)
  (:predicates (at ?t - thing ?p - place) (open ?p - place) (sealed) (heavy ?t - thing))
  (:action move
    :parameters (?t - thing ?from - place ?to - place)
    :precondition (and (at ?t ?from) (not (= ?from ?to)) (or (open ?to) (= ?to dock))
                       (forall (?b - bin) (not (sealed))) (exists (?p - place) (open ?p)))
    :effect (and (at ?t ?to) (not (at ?t ?from))
                 (when (heavy ?t) (sealed))
                 (forall (?b - bin) (when (at ?t ?b) (open ?b))))))"""


def test_the_reader_keeps_every_construct_and_says_what_each_needs():
    domain = Domain.parse(ADL, "cell.pddl")
    move = domain.actions["move"]
    assert domain.constants == {"dock": "place"} and not move.is_strips
    assert str(move.precondition).startswith("(and (at ?t ?from) (not (= ?from ?to)) (or (open ?to) (= ?to dock))")
    assert [str(e) for e in move.conditional] == ["(when (heavy ?t) (sealed))",
                                                  "(forall (?b - bin) (when (at ?t ?b) (open ?b)))"]
    assert [str(e) for e in move.effects] == ["(at ?t ?to)", "(not (at ?t ?from))"]
    assert set(domain.features) == {":equality", ":disjunctive-preconditions", ":universal-preconditions",
                                    ":existential-preconditions", ":conditional-effects", ":negative-preconditions"}
    assert domain.features[":conditional-effects"] == "(when (heavy ?t) (sealed)) in action move (cell.pddl, line 6)"


@pytest.mark.parametrize(("text", "message"), [
    (ADL.replace("(:predicates", "(:functions (weight ?t - thing))\n  (:predicates"),
     r"cell.pddl:5: numeric fluents \(\(:functions ...\)\) are not supported \(at ':functions'\)"),
    (ADL.replace("(:action move", "(:derived (sealed) (open dock))\n  (:action move"),
     r"cell.pddl:6: derived predicates \(\(:derived ...\)\) are not supported \(at ':derived'\)"),
    (ADL.replace("(sealed))\n", "(seald))\n"), r"cell.pddl:11: unknown predicate 'seald' \(at 'seald'\)"),
    (ADL.replace("(open ?to)", "(open ?to ?to)"), r"cell.pddl:8: open takes 1 argument\(s\) \(at 'open'\)"),
    (ADL.replace("(:action move", "(action move"), r"cell.pddl:6: malformed PDDL, column \d+"),
])
def test_a_domain_repac_cannot_represent_is_refused_naming_line_and_token(text, message):
    with pytest.raises(PlanningError, match=message):
        Domain.parse(text, "cell.pddl")


def test_what_a_backend_lacks_is_refused_naming_the_construct(tmp_path):
    app, _ = _app(tmp_path)
    domain = Domain.parse(ADL.replace(":adl :typing", ":strips :typing"), "cell.pddl")
    with pytest.raises(RequirementError, match=r"cell.pddl: planner 'pyperplan' does not support "
                                               r":conditional-effects \(needed by \(when \(heavy \?t\) \(sealed\)\) "
                                               r"in action move \(cell.pddl, line 6\)\)"):
        app.planner.check_backend(app.planner.backend("pyperplan"), domain)
    app.planner.check_backend(app.planner.backend("fast_downward"), domain)  # Fast Downward reads it all
    app.close()


def test_a_crash_of_the_planner_process_has_its_own_error(tmp_path):
    from repac_planners.backends import Pyperplan

    from repac_core.backend import PlannerCrash

    domain, problem = tmp_path / "d.pddl", tmp_path / "p.pddl"
    domain.write_text("(define (domain d) (:requirements :strips) (:predicates (p) (q))\n"
                      " (:action a :parameters () :precondition (not (p)) :effect (q)))")
    problem.write_text("(define (problem x) (:domain d) (:init) (:goal (q)))")
    with pytest.raises(PlannerCrash, match=r"planner 'pyperplan' crashed \(exit 1\); its last output:"):
        Pyperplan().solve(domain, problem, 30)  # unchecked: pyperplan itself fails on (not (p))


def _simulate(domain: Domain, atoms, lines: list[str]) -> set:
    """A STRIPS plan applied to ``atoms``, every precondition checked (the test's own validator)."""
    state = set(atoms)
    for line in lines:
        name, *arguments = line.strip("()").split()
        action = domain.actions[name]
        binding = {f"?{v}": a for (v, _), a in zip(action.parameters, arguments, strict=True)}
        for literal in action.preconditions:
            atom = (literal.predicate, *(binding.get(a, a) for a in literal.arguments))
            assert (atom in state) != literal.negated, f"{line}: {literal} does not hold"
        for literal in sorted(action.effects, key=lambda e: not e.negated):
            atom = (literal.predicate, *(binding.get(a, a) for a in literal.arguments))
            (state.discard if literal.negated else state.add)(atom)
    return state


@pytest.mark.parametrize("search", ["lama", "seq-sat-fdss-2023", "lama-first"])
def test_every_fast_downward_alias_honours_the_time_limit_and_anytime_ones_return_their_best_plan(tmp_path, search):
    app, _ = _app(tmp_path, bricks=("2x2", "2x4") * 6, slots=("2x4", "2x2") * 6, timeout=4,
                  fast_downward={"search": search})
    mission = app.planner.parse_mission(REFILL)
    result = app.planner.plan(mission)  # lama and the portfolio improve their plan until the limit, then answer
    kb = app.planner.kb
    state = _simulate(kb.domain, kb.atoms, [f"({n} {' '.join(a)})" for n, a in result.actions])
    assert all((g.predicate, *g.arguments) in state for g in mission.goal)
    assert len(result.plan.steps) == 24
    app.close()
    assert not _planner_processes(tmp_path), "the time limit leaves no planner process behind"


def test_fast_downward_exit_codes_read_as_the_driver_documents_them():
    from repac_planners.backends import FastDownward, Finished

    from repac_core.backend import PlannerCrash

    backend = FastDownward()
    plan = ["(a)"]
    for code in (0, 1, 2, 3):  # a plan was found (and then memory or time ran out)
        assert backend._read(Finished(code, "", False), plan, 1) == plan
    assert backend._read(Finished(-15, "", True), plan, 1) == plan  # ended at the limit with a plan so far
    for code, error, message in [(10, NoPlanError, "unsolvable"), (11, NoPlanError, "unsolvable"),
                                 (12, NoPlanError, "incomplete"), (23, PlannerTimeout, "within 1 s"),
                                 (21, PlannerTimeout, "within 1 s"), (232, PlannerTimeout, "within 1 s"),
                                 (22, PlannerCrash, "out of memory"), (31, PlanningError, "refused its input"),
                                 (35, PlannerCrash, "crashed"), (-11, PlannerCrash, "killed by signal 11"),
                                 (0, PlannerCrash, "reported a plan but wrote none")]:
        with pytest.raises(error, match=message):
            backend._read(Finished(code, "last line", False), None, 1)


def test_a_half_second_limit_ends_the_mission_planner_and_diagnosis_included(tmp_path):
    app, _ = _app(tmp_path, bricks=("2x2",) * 60, slots=("2x2",) * 61, timeout=0.5)
    with pytest.raises(PlanningError) as caught:  # a timeout, or the planner proving it first: both end it
        app.planner.plan(app.planner.parse_mission(REFILL))
    app.close()
    assert isinstance(caught.value, NoPlanError | PlannerTimeout), caught.value
    assert not _planner_processes(tmp_path)


def test_the_diagnosis_handles_negated_goal_literals(tmp_path):
    app, _ = _app(tmp_path)
    planner = app.planner
    reachable = planner.parse_mission({"goal": ["(not (brick-at brick_0 table))", "(slot-filled slot_0)"]})
    assert planner.diagnose(reachable) == []
    static = planner.parse_mission({"goal": ["(not (fits brick_0 slot_0))", "(not (gripper-free gripper))"]},
                                   source="m.yaml")
    assert [str(u) for u in planner.diagnose(static)] == ["(not (fits brick_0 slot_0))"]
    with pytest.raises(NoPlanError, match=r"m.yaml: mission 'mission' cannot be achieved: no sequence of actions "
                                          r"can make \(not \(fits brick_0 slot_0\)\) true"):
        planner.plan(static, "fast_downward")
    app.close()


def test_the_temp_work_folder_the_planner_made_is_removed_when_the_application_closes(tmp_path, monkeypatch):
    import tempfile

    temp = tmp_path / "tmp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    app, _ = _app(tmp_path, workdir="")  # no workdir configured: a temp folder
    result = app.planner.plan(app.planner.parse_mission(REFILL))
    assert result.problem_file.parent.parent == temp and result.problem_file.is_file()
    app.close()
    assert list(temp.iterdir()) == []
