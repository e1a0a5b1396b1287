"""The LEGO skills on the real simulated cell, through the skills manager and the task
controller, with a real SQLite blackboard (no mocks)."""

from __future__ import annotations

import math

import pytest
from repac_core import CompositeSkill, StateMachine
from repac_core.task import TaskStatus
from repac_skills_lego.stock import WorldCopy

from repac_app_lego.stage2_products import assembly_steps, plan_text


def run(stage, *steps):
    plan = stage.app.parse_plan({"name": "test", "steps": list(steps)})
    task = stage.run_plan(plan)
    assert task.status is TaskStatus.DONE, task.failure
    return task


def assign(brick_type="brick_2x2", colour="red", id="assign"):
    return {"id": id, "skill": "assign_target", "parameters": {"brick_type": brick_type, "colour": colour}}


def pick(id="pick", ref="assign"):
    return {"id": id, "skill": "pick_brick",
            "parameters": {"brick": f"${ref}.brick", "location": f"${ref}.location", "gripper": "gripper"}}


def distance(a, b) -> float:
    return math.dist(a[:3], b[:3])


def test_pick_brick_describes_itself_as_table_2(manager):
    cls = manager.skill_class("pick_brick")
    d = cls.description
    assert issubclass(cls, CompositeSkill) and isinstance(cls.flow, StateMachine)
    objects = {o.name: o for o in d.objects}
    assert [o.name for o in d.objects] == ["brick", "location", "gripper"]
    assert objects["brick"].parameters[:2] == ("pose", "brick_type") and "pose" in objects["brick"].results
    assert d.preconditions == ("(brick-at ?brick ?location)", "(gripper-free ?gripper)")
    assert d.effects == ("(brick-in-gripper ?brick ?gripper)", "(not (brick-at ?brick ?location))",
                         "(not (gripper-free ?gripper))")
    assert isinstance(manager.skill_class("place_brick").flow, StateMachine)
    assemble = manager.skill_class("assemble_brick")
    assert assemble.flow is None and assemble.script is not CompositeSkill.script  # a script
    assert {o.type for o in assemble.description.objects} == {"brick", "assembly_location", "gripper"}


def test_assign_target_chooses_by_type_and_colour_and_moves_nothing(stage, snapshot):
    before = snapshot(stage)
    task = run(stage, assign("brick_2x2", "red", "red"), assign("brick_2x2", "", "any2x2"),
               assign("brick_2x4", "green", "green"))
    assert task.results["red"] == {"brick": "brick12", "location": "storage_1_0"}
    assert task.results["any2x2"] == {"brick": "brick12", "location": "storage_1_0"}  # first slot first
    assert task.results["green"] == {"brick": "brick9", "location": "storage_0_1"}
    assert snapshot(stage) == before  # no motion, no write


def test_assign_target_skips_assembled_bricks_and_bricks_not_in_the_storage(stage):
    from repac_skills_lego.skills import AssignTarget, LegoSkillError

    board = stage.board
    board.update("brick12", assembled=True)  # as if assembled (it still lies in storage_1_0)
    task = run(stage, assign("brick_2x2", "red"))
    assert task.results["assign"] == {"brick": "brick11", "location": "storage_1_1"}
    with board.transaction() as tx:  # brick11 taken out of its slot
        tx.update("brick11", location=None)
        tx.update("storage_1_1", holds=None)
    with pytest.raises(LegoSkillError, match=r"no red brick_2x2 that is not assembled yet .*1 yellow brick_2x2"):
        AssignTarget.choose(WorldCopy(board), {"brick_type": "brick_2x2", "colour": "red"})


def test_pick_brick_grasps_the_brick_the_blackboard_names_and_updates_it(stage):
    task = run(stage, assign("brick_2x4", "yellow"), pick())
    assert stage.cell.held_object() == "brick8"
    brick = stage.board.get("brick8")
    assert brick["location"] == "gripper" and stage.board.get("gripper")["holds"] == "brick8"
    assert stage.board.get("storage_0_2")["holds"] is None
    assert distance(brick["pose"], stage.cell.brick_pose("brick8")) < 1e-3  # the skill's estimate, checked
    assert task.results["pick"]["width"] == pytest.approx(0.0158, abs=1.5e-3)


def test_place_brick_puts_the_held_brick_into_a_free_slot(stage):
    slot = stage.board.get("storage_1_0")["pose"]
    run(stage, assign("brick_2x2", "red"), pick(),
        {"id": "place", "skill": "place_brick",
         "parameters": {"brick": "brick12", "location": "storage_1_0", "gripper": "gripper"}})
    stage.cell.settle(0.2)
    assert stage.cell.held_object() is None
    true = stage.cell.brick_pose("brick12")
    assert math.dist(true[:2], slot[:2]) < 1.5e-3
    brick = stage.board.get("brick12")
    assert brick["location"] == "storage_1_0" and stage.board.get("storage_1_0")["holds"] == "brick12"
    assert stage.board.get("gripper")["holds"] is None and brick["assembled"] is False
    assert distance(brick["pose"], true) < 1e-3


def test_assemble_brick_sets_it_on_its_assembly_location(stage, data):
    step = assembly_steps(data, "tee")[0]  # white 2x2 on the plate
    run(stage, assign("brick_2x2", "white"), pick(),
        {"id": "assemble", "skill": "assemble_brick",
         "parameters": {"brick": "$assign.brick", "location": step.location, "gripper": "gripper"}})
    stage.cell.settle(0.2)
    true = stage.cell.brick_pose("brick10")
    assert math.dist(true[:2], step.support[:2]) < 1.5e-3
    brick = stage.board.get("brick10")
    assert brick["assembled"] is True and brick["location"] == step.location
    assert stage.board.get(step.location)["holds"] == "brick10"


def test_the_plan_files_are_up_to_date(data):
    for product in data.product_names():
        assert data.plan_path(product).read_text(encoding="utf-8") == plan_text(data, product), (
            f"regenerate with: python -m repac_app_lego.stage2_products ({product})")


def command_when(stage, when, command) -> dict:
    """Send ``command`` from another thread at the first control cycle where ``when()`` is
    true, while the cell waits for it to be posted: the command lands at a chosen point of
    the simulated run however busy the machine is (the test paces the robot, never races it).
    Afterwards the returned dict holds the simulated ``time`` it was sent and, in
    ``held_cycles``, the times of every cycle the task's thread ran while the task was HELD."""
    import threading

    seen: dict = {"held_cycles": []}
    cell, controller = stage.cell, stage.app.controller

    def cycle() -> None:
        task = controller.current
        if threading.current_thread() is threading.main_thread() or task is None:
            return  # the test's own settle(), or nothing running
        if task.status is TaskStatus.HELD:
            seen["held_cycles"].append(cell.time)
        if "time" not in seen and when(task):
            seen["time"] = cell.time
            sender = threading.Thread(target=command)
            sender.start()
            sender.join()

    cell.on_cycle = cycle
    return seen


def test_hold_and_unhold_reach_the_primitive_inside_pick_brick(stage):
    """A command from another thread: the state machine forwards it to the running child."""
    from repac_core import State

    start = stage.cell.time
    seen = command_when(stage, lambda task: task.current_step == 1 and stage.cell.time > start + 0.5,
                        stage.app.controller.hold)
    task = stage.app.submit(stage.app.parse_plan({"steps": [assign("brick_2x4", "green"), pick()]}))
    assert task.wait_until(TaskStatus.HELD, timeout=30) is TaskStatus.HELD, task.failure
    assert "time" in seen, "the hold was never sent"
    assert task.skill.state is State.HELD
    child = task.skill.flow_run.child  # sent mid-motion: the running child was held too
    assert child is not None and child.state is State.HELD, child
    frozen = stage.cell.time
    assert stage.board.get("brick9")["location"] == "storage_0_1"  # nothing written while held
    task.unhold()
    assert task.wait(30) is TaskStatus.DONE, task.failure
    assert seen["held_cycles"] == [], "nothing moves while the pick is HELD"
    assert stage.cell.time > frozen and stage.cell.held_object() == "brick9"
    assert stage.board.get("brick9")["location"] == "gripper"


def test_an_aborted_pick_writes_nothing_to_the_blackboard(stage):
    before = stage.board.to_json()
    start = stage.cell.time
    seen = command_when(stage, lambda task: task.current_step == 1 and stage.cell.time > start + 0.5,
                        stage.app.controller.abort)
    task = stage.app.submit(stage.app.parse_plan({"steps": [assign("brick_2x4", "green"), pick()]}))
    assert task.wait(30) is TaskStatus.FAILED and task.failure.skill == "pick_brick", task.failure
    assert "time" in seen
    assert stage.board.to_json() == before
