"""Through the Application: a skill whose results the blackboard refuses fails that task
alone; the next task runs on a board that is usable and unchanged (issue 11's probe: the
next task hung in COMPLETING)."""

from __future__ import annotations

import numpy as np
import pytest
from support import manager_with
from test_object_skills import MoveBrick

from repac_core import ObjectSpec, SkillDescription
from repac_core.app import Application
from repac_core.blackboard import Blackboard
from repac_core.config import parse_config
from repac_core.object_binding import ObjectBinding
from repac_core.task import TaskStatus

pytestmark = pytest.mark.timeout(60)


class NumpyPose(MoveBrick):
    """Writes a numpy array back as the brick's pose: not JSON data, so the board refuses it."""

    description = SkillDescription(
        "numpy_pose", "writes a pose the blackboard cannot store",
        objects=(ObjectSpec("brick", "brick", results=("pose",)),
                 ObjectSpec("location", "location", parameters=("pose",))))

    def on_execute(self):
        self.object_results["brick"] = {"pose": np.asarray(self.objects["location"]["pose"])}

    def on_completing(self):
        pass


@pytest.mark.parametrize("on_file", [False, True], ids=["memory", "file"])
def test_a_refused_write_at_completing_fails_that_task_and_the_next_one_runs(tmp_path, on_file):
    board = Blackboard.open(tmp_path / "state.sqlite") if on_file else Blackboard()
    board.add("brick1", "brick", pose=[0.1, 0.0, 0.0, 1, 0, 0, 0], colour="red")
    board.add("loc4", "location", pose=[0.4, 0.1, 0.0, 1, 0, 0, 0])
    before = board.to_json()
    config = parse_config({"application": {"stage": 2}, "components": {"blackboard": {}}})
    app = Application(config, manager=manager_with(MoveBrick, NumpyPose),
                      services={"blackboard": ObjectBinding(board)})
    try:
        step = {"skill": "numpy_pose", "parameters": {"brick": "brick1", "location": "loc4"}}
        task = app.run(app.parse_plan({"steps": [step]}), timeout=10)
        assert task.status is not TaskStatus.DONE and "JSON data" in str(task.failure)
        assert board.to_json() == before
        step = {"skill": "move_brick", "parameters": {"brick": "brick1", "location": "loc4"}}
        task = app.run(app.parse_plan({"steps": [step]}), timeout=10)
        assert task.status is TaskStatus.DONE, task.failure
        assert board.get("brick1")["at"] == "loc4"
        if on_file:
            assert Blackboard.load(board.path).to_json() == board.to_json()
    finally:
        app.close()
