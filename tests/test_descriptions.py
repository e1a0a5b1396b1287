"""Skill descriptions: data readable without running the skill, validated on registration."""

from __future__ import annotations

import dataclasses

import pytest
from support import MOVE_TO_POSE, PICK_BRICK

from repac_core import DescriptionError, ObjectSpec, Param, ParameterError, SkillDescription
from repac_core.showing import format_description


def test_table_1_move_to_pose_is_shown_like_the_paper():
    text = format_description(MOVE_TO_POSE.validate())
    lines = text.splitlines()
    assert lines[0] == "Description of a primitive skill"
    assert lines[1].split() == ["Name", "move_to_pose"]
    assert lines[2].startswith("General description  move the tool center point (TCP) of the robot")
    assert "Skill parameters     pose, velocity" in text
    assert "Skill results        -" in text
    assert "velocity  float  m/s            0.1      no" in text


def test_table_2_pick_brick_is_shown_with_one_column_per_object():
    text = format_description(PICK_BRICK.validate())
    rows = {line.split("  ")[0]: line for line in text.splitlines()}
    assert text.splitlines()[0] == "Description of a composite skill"
    assert rows["Skill parameters"].endswith("brick, location, gripper")
    assert rows["Objects"].split()[1:] == ["brick", "location", "gripper"]
    assert rows["Object parameters"].split()[2:] == ["pose,", "type", "-", "-"]
    assert rows["Object results"].split()[2:] == ["pose", "-", "-"]
    columns = [line for line in text.splitlines() if line.startswith(("Preconditions", "Effects"))]
    assert "(brick-at ?brick ?location)" in columns[0] and "(gripper-free ?gripper)" in columns[0]
    effects_block = text[text.index("Effects"):text.index("Parameters:")]
    for literal in PICK_BRICK.effects:
        assert literal in effects_block
    # each literal sits under the column of the first object it names
    header = rows["Objects"]
    gripper_column = header.index("gripper")
    assert columns[0].index("(gripper-free ?gripper)") == gripper_column


def test_descriptions_round_trip_through_plain_data():
    for description in (MOVE_TO_POSE, PICK_BRICK):
        assert SkillDescription.from_dict(description.to_dict()) == description


def test_objects_are_parameters_too():
    assert [p.name for p in PICK_BRICK.all_parameters] == ["brick", "location", "gripper"]
    assert PICK_BRICK.bind({"brick": "brick2", "location": "loc3", "gripper": "g"})["brick"] == "brick2"


@pytest.mark.parametrize("change, field, problem", [
    ({"parameters": (Param("pose", "pose"), Param("pose", "float"))}, "parameters.pose", "duplicate"),
    ({"parameters": (Param("pose", "matrix"),)}, "parameters.pose.type", "unknown type 'matrix'"),
    ({"results": (Param("ok", "flaot"),)}, "results.ok.type", "unknown type 'flaot'"),
    ({"parameters": (Param("velocity", "float", default="fast"),)}, "parameters.velocity.default",
     "expected a finite number"),
    ({"name": "move to pose"}, "name", "identifier"),
    ({"description": " "}, "description", "non-empty"),
])
def test_invalid_primitive_descriptions_name_the_skill_and_field(change, field, problem):
    broken = dataclasses.replace(MOVE_TO_POSE, **change)
    with pytest.raises(DescriptionError) as caught:
        broken.validate()
    assert caught.value.field == field and problem in caught.value.problem
    assert str(caught.value).startswith(f"skill {broken.name!r}: {field}:")


@pytest.mark.parametrize("change, field, problem", [
    ({"preconditions": ("(brick-at ?brick ?shelf)",)}, "preconditions[0]", "'?shelf' is not one of the skill's objects"),
    ({"effects": ("(not gripper-free ?gripper)",)}, "effects[0]", "malformed literal"),
    ({"effects": ("brick-in-gripper",)}, "effects[0]", "malformed literal"),
    ({"preconditions": ("(brick-at ?brick (?location))",)}, "preconditions[0]", "malformed literal"),
    ({"objects": (ObjectSpec("brick", "brick"), ObjectSpec("brick", "location"))}, "objects.brick", "duplicate"),
    ({"objects": (ObjectSpec("brick", "brick type"),)}, "objects.brick.type", "not a type name"),
    ({"parameters": (Param("brick", "str"),)}, "parameters.brick", "duplicate"),
])
def test_invalid_object_centred_descriptions_name_the_skill_and_field(change, field, problem):
    broken = dataclasses.replace(PICK_BRICK, **change)
    with pytest.raises(DescriptionError) as caught:
        broken.validate()
    assert caught.value.skill == "pick_brick"
    assert caught.value.field == field and problem in caught.value.problem


def test_bind_lists_every_problem_at_once():
    with pytest.raises(ParameterError) as caught:
        MOVE_TO_POSE.bind({"velocity": "fast", "speed": 1})
    problems = caught.value.problems
    assert any("unknown parameter 'speed'" in p for p in problems)
    assert any("missing required parameter 'pose'" in p for p in problems)
    assert any("parameter 'velocity': expected a finite number" in p for p in problems)


def test_bind_normalises_poses_and_fills_defaults():
    bound = MOVE_TO_POSE.bind({"pose": {"position": [0.4, 0, 0.2], "orientation": [0, 1, 0, 0]}})
    assert bound == {"pose": (0.4, 0.0, 0.2, 0.0, 1.0, 0.0, 0.0), "velocity": 0.1}
    with pytest.raises(ParameterError, match="unit length"):
        MOVE_TO_POSE.bind({"pose": [0.4, 0, 0.2, 1, 1, 0, 0]})
    with pytest.raises(ParameterError, match="expected 7 numbers"):
        MOVE_TO_POSE.bind({"pose": [0.4, 0, 0.2]})
    with pytest.raises(ParameterError, match="expected a finite number, got bool"):
        MOVE_TO_POSE.bind({"pose": [0.4, 0, 0.2, 1, 0, 0, 0], "velocity": True})
