"""Object-centred skills on the blackboard: read at STARTING, written back at COMPLETING."""

from __future__ import annotations

import pytest
from support import Counter, manager_with

from repac_core import ObjectSpec, Param, PrimitiveSkill, SkillDescription, SkillFailed
from repac_core.app import Application
from repac_core.blackboard import Blackboard
from repac_core.config import parse_config
from repac_core.object_binding import ObjectBinding
from repac_core.task import TaskStatus


class MoveBrick(PrimitiveSkill):
    """Moves a brick onto a location (on the blackboard only: no robot needed)."""

    description = SkillDescription(
        "move_brick", "move the brick to the location",
        objects=(ObjectSpec("brick", "brick", parameters=("pose", "colour"), results=("pose", "at")),
                 ObjectSpec("location", "location", parameters=("pose",))),
        results=(Param("colour", "str"),))

    def on_execute(self):
        assert self.objects["brick"]["pose"] is not None
        self.object_results["brick"] = {"pose": self.objects["location"]["pose"], "at": self.parameters["location"]}

    def on_completing(self):
        self.results["colour"] = self.objects["brick"]["colour"]


class Sloppy(MoveBrick):
    description = SkillDescription(
        "sloppy", "writes a result it never declared",
        objects=(ObjectSpec("brick", "brick", results=("pose",)),
                 ObjectSpec("location", "location", parameters=("pose",))))

    def on_execute(self):
        self.object_results["brick"] = {"pose": [0, 0, 0, 1, 0, 0, 0], "weight": 3}

    def on_completing(self):
        pass


@pytest.fixture
def board():
    board = Blackboard()
    board.add("brick1", "brick", pose=[0.1, 0.0, 0.0, 1, 0, 0, 0], colour="red")
    board.add("loc4", "location", pose=[0.4, 0.1, 0.0, 1, 0, 0, 0])
    board.add("tool", "gripper")
    return board


def _app(board, **binding) -> Application:
    config = parse_config({"application": {"stage": 2}, "components": {"blackboard": {}}})
    return Application(config, manager=manager_with(MoveBrick, Sloppy, Counter),
                       services={"blackboard": ObjectBinding(board, **binding)})


def _run(app, step):
    task = app.run(app.parse_plan({"steps": [step]}), timeout=10)
    return task


def test_object_parameters_come_from_the_board_and_results_go_back(board):
    app = _app(board)
    task = _run(app, {"id": "move", "skill": "move_brick", "parameters": {"brick": "brick1", "location": "loc4"}})
    assert task.status is TaskStatus.DONE, task.failure
    assert task.results["move"] == {"colour": "red"}
    assert board.get("brick1").parameters == {"pose": (0.4, 0.1, 0.0, 1, 0, 0, 0), "colour": "red", "at": "loc4"}


def test_an_alias_table_lets_skills_with_other_names_share_the_board(board):
    with board.transaction() as tx:
        tx.add("brick2", "brick", position=[0.2, 0, 0, 1, 0, 0, 0], colour="blue")
        tx.add("loc5", "location", position=[0.5, 0, 0, 1, 0, 0, 0])
    app = _app(board, aliases={"move_brick": {"pose": "position"}})
    task = _run(app, {"skill": "move_brick", "parameters": {"brick": "brick2", "location": "loc5"}})
    assert task.status is TaskStatus.DONE, task.failure
    assert board.get("brick2")["position"] == (0.5, 0, 0, 1, 0, 0, 0) and "pose" not in board.get("brick2").parameters


@pytest.mark.parametrize("parameters, expected", [
    ({"brick": "brick9", "location": "loc4"}, "unknown object 'brick9' (on the blackboard: brick1)"),
    ({"brick": "tool", "location": "loc4"}, "skill 'move_brick': object 'brick' must be a brick, but 'tool' is a gripper"),
    ({"brick": "brick1", "location": "tool"}, "object 'location' must be a location, but 'tool' is a gripper"),
])
def test_wrong_objects_fail_before_anything_runs_and_leave_the_board_unchanged(board, parameters, expected):
    before = board.to_json()
    task = _run(_app(board), {"skill": "move_brick", "parameters": parameters})
    assert task.status is TaskStatus.FAILED and expected in task.failure.error
    assert board.to_json() == before


def test_an_object_lacking_a_parameter_is_named_with_the_parameter(board):
    board.add("bare", "brick", pose=[0, 0, 0, 1, 0, 0, 0])
    task = _run(_app(board), {"skill": "move_brick", "parameters": {"brick": "bare", "location": "loc4"}})
    assert "skill 'move_brick' needs parameter 'colour' of object 'bare' (brick), which it lacks (it has: pose)" \
        in task.failure.error


def test_object_results_are_written_all_or_none(board):
    before = board.to_json()
    task = _run(_app(board), {"skill": "sloppy", "parameters": {"brick": "brick1", "location": "loc4"}})
    assert task.status is TaskStatus.FAILED
    assert "object 'brick' has no declared result 'weight'" in task.failure.error
    assert board.to_json() == before


def test_a_stage_1_skill_runs_unchanged_with_a_blackboard(board):
    task = _run(_app(board), {"skill": "counter", "parameters": {"n": 2}})
    assert task.status is TaskStatus.DONE


def test_an_object_centred_skill_without_a_blackboard_says_what_it_needs():
    manager = manager_with(MoveBrick)
    with pytest.raises(SkillFailed, match="acts on objects \\(brick, location\\) and needs a blackboard"):
        manager.create("move_brick").run(brick="brick1", location="loc4")


def test_the_builtin_blackboard_component_keeps_its_file(tmp_path):
    path = tmp_path / "state.sqlite"
    config = parse_config({"application": {"stage": 2}, "components": {"blackboard": {"path": str(path)}}})
    app = Application(config, manager=manager_with(MoveBrick))
    board = app.context.services["blackboard"].board
    board.add("brick1", "brick", pose=[0, 0, 0, 1, 0, 0, 0], colour="green")
    board.add("loc1", "location", pose=[0.3, 0, 0, 1, 0, 0, 0])
    task = _run(app, {"skill": "move_brick", "parameters": {"brick": "brick1", "location": "loc1"}})
    app.close()
    assert task.status is TaskStatus.DONE, task.failure
    assert Blackboard.load(path).get("brick1")["at"] == "loc1"


def test_skills_reach_the_blackboard_or_hear_what_to_configure(board):
    app = _app(board)
    assert app.manager.create("counter", app.context).blackboard is board
    with pytest.raises(Exception, match="needs a blackboard: configure expansion stage 2"):
        _ = Counter().blackboard
