"""Bad input fails before the robot moves, with a clear error and the blackboard unchanged."""

from __future__ import annotations

import argparse

import pytest
from repac_core import PlanError
from repac_core.blackboard import Blackboard
from repac_core.task import TaskStatus

from repac_app_lego.stage2 import Stage2, Stage2Error, make_application, run_stage2


def plan(stage, *steps):
    return stage.app.parse_plan({"name": "bad", "steps": list(steps)})


def assign(brick_type="brick_2x2", colour="red"):
    return {"id": "assign", "skill": "assign_target", "parameters": {"brick_type": brick_type, "colour": colour}}


def pick(brick="$assign.brick", location="$assign.location", id="pick"):
    return {"id": id, "skill": "pick_brick", "parameters": {"brick": brick, "location": location, "gripper": "gripper"}}


def assemble(location, brick="$assign.brick"):
    return {"id": "assemble", "skill": "assemble_brick",
            "parameters": {"brick": brick, "location": location, "gripper": "gripper"}}


def refused(stage, snapshot, bad_plan, *expected: str) -> str:
    """Run ``bad_plan``; check it is refused naming ``expected`` and that nothing changed."""
    before = snapshot(stage)
    with pytest.raises(PlanError) as caught:
        stage.run_plan(bad_plan)
    message = str(caught.value)
    for text in expected:
        assert text in message, message
    assert snapshot(stage) == before  # blackboard (memory and file), joints, simulated time
    return message


def test_a_plan_naming_an_unknown_object(stage, snapshot):
    message = refused(stage, snapshot, plan(stage, pick("brick99", "storage_1_0")),
                      "unknown object 'brick99'", "step 1")
    assert "brick12" in message  # the bricks it could have meant


def test_a_later_step_naming_an_unknown_object_fails_before_the_first_moves(stage, snapshot):
    refused(stage, snapshot, plan(stage, assign(), pick(), assemble("assembly_location_99")),
            "step 3 ('assemble', assemble_brick)", "unknown object 'assembly_location_99'")


def test_an_object_lacking_a_parameter_the_skill_needs(stage, snapshot):
    with stage.board.transaction() as tx:  # a brick someone put on the board without its pose
        tx.add("brick13", "brick", brick_type="brick_2x4", colour="blue", location="storage_9", assembled=False)
    refused(stage, snapshot, plan(stage, pick("brick13", "storage_0_0")), "'brick13'", "lacks parameter(s) 'pose'",
            "pick_brick needs")


def test_an_object_of_the_wrong_type(stage, snapshot):
    refused(stage, snapshot, plan(stage, assign(), pick(), assemble("storage_1_3")),
            "'storage_1_3' is a storage_slot, but assemble_brick needs a assembly_location")


def test_a_brick_of_the_wrong_kind_for_the_assembly_location(stage, snapshot):
    # assembly_location_1 takes the yellow 2x4 of the stairs
    refused(stage, snapshot, plan(stage, assign("brick_2x2", "red"), pick(), assemble("assembly_location_1")),
            "precondition (fits ?brick ?location) is false: (fits brick12 assembly_location_1) does not hold "
            "(brick12.brick_type is brick_2x2, assembly_location_1.brick_type is brick_2x4)",
            "assembly_location_1 takes a brick_2x4, but brick12 is a brick_2x2")


def test_a_precondition_that_does_not_hold(stage, snapshot):
    refused(stage, snapshot, plan(stage, pick("brick12", "storage_1_1")),
            "precondition (brick-at ?brick ?location) is false: (brick-at brick12 storage_1_1) does not hold "
            "(brick12.location is storage_1_0)")
    refused(stage, snapshot, plan(stage, assign(), pick(), pick(id="again")),
            "step 3 ('again', pick_brick)", "(gripper-free ?gripper) is false: (gripper-free gripper) does not "
            "hold (brick12.location is gripper)")


def test_the_skill_itself_refuses_at_starting_without_the_check(stage, snapshot):
    before = snapshot(stage)
    task = stage.app.run(plan(stage, pick("brick99", "storage_1_0")))  # straight to the task controller
    assert task.status is TaskStatus.FAILED and "unknown object 'brick99'" in task.failure.error
    assert snapshot(stage) == before


def test_a_false_precondition_refuses_the_skill_at_starting_without_the_check(stage, snapshot):
    before = snapshot(stage)
    task = stage.app.run(plan(stage, pick("brick12", "storage_1_1")))  # straight to the task controller
    assert task.status is TaskStatus.FAILED
    assert ("skill 'pick_brick': precondition (brick-at ?brick ?location) is false: (brick-at brick12 storage_1_1) "
            "does not hold (brick12.location is storage_1_0)") in task.failure.error
    assert snapshot(stage) == before  # the arm did not move, the blackboard is unchanged


def test_a_storage_that_cannot_supply_the_product(stage, snapshot):
    with stage.board.transaction() as tx:  # the red 2x2 bricks were taken out of the storage
        for brick, slot in (("brick12", "storage_1_0"), ("brick11", "storage_1_1")):
            tx.update(brick, location=None)
            tx.update(slot, holds=None)
    before = snapshot(stage)
    with pytest.raises(Stage2Error, match=r"cannot supply pillar: it needs 2 more red brick_2x2 \(needs 2, "
                                          r"the storage holds 0\)"):
        stage.prepare(stage.load_plans(["pillar"]))
    with pytest.raises(PlanError, match="no red brick_2x2 that is not assembled yet lies in a storage_slot"):
        stage.run_plan(stage.load_plans(["pillar"])[0])  # the plan check says so too
    assert snapshot(stage) == before


def test_the_stage2_run_refuses_a_product_the_storage_cannot_supply(manager, data, state, capsys):
    app, cell = make_application(manager, state, data)
    stage = Stage2(app, cell, data, out=lambda text: None)
    stage.prepare([])  # a new blackboard, seeded
    with stage.board.transaction() as tx:  # the white 2x2 went missing from the storage
        tx.update("brick10", location=None)
        tx.update("storage_1_3", holds=None)
    app.close()
    saved = Blackboard.load(state).to_json()
    args = argparse.Namespace(state=str(state), product=["tee"], fresh=False, data_dir=None, out=lambda text: None)
    assert run_stage2(manager, args) == 1
    err = capsys.readouterr().err
    assert "the storage cannot supply tee: it needs 1 more white brick_2x2" in err and "nothing moved" in err
    assert Blackboard.load(state).to_json() == saved


def test_the_stage2_run_refuses_products_it_cannot_build(manager, state, capsys):
    args = argparse.Namespace(state=str(state), product=["stairs", "cross"], fresh=False, data_dir=None,
                              out=lambda text: None)
    assert run_stage2(manager, args) == 0
    saved = Blackboard.load(state).to_json()
    args.product = ["tee", "stairs"]  # stairs is built, and its yellow bricks are gone from the storage
    assert run_stage2(manager, args) == 1
    err = capsys.readouterr().err
    assert "product 'stairs' is already built" in err and "nothing moved" in err
    assert Blackboard.load(state).to_json() == saved
    args.product = ["tee", "tee"]
    assert run_stage2(manager, args) == 1
    assert "named twice" in capsys.readouterr().err
    args.product = ["gazebo"]
    assert run_stage2(manager, args) == 2  # bad input: refused before the blackboard is opened
    assert "unknown product 'gazebo'" in capsys.readouterr().err
    assert Blackboard.load(state).to_json() == saved


def test_a_file_that_is_not_a_blackboard_is_refused(manager, tmp_path, capsys):
    state = tmp_path / "notes.sqlite"
    state.write_text("not a database", encoding="utf-8")
    args = argparse.Namespace(state=str(state), product=None, fresh=False, data_dir=None, out=lambda text: None)
    assert run_stage2(manager, args) == 2
    assert "not a repac blackboard file" in capsys.readouterr().err
    assert state.read_text(encoding="utf-8") == "not a database"
