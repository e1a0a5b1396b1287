"""The cell's checkpoints (issue 15.2): the whole state saved and put back, another model refused."""

from __future__ import annotations

import numpy as np
import pytest
from repac_core.errors import CheckpointError
from repac_core.robot import checkpointer

from repac_cell_mujoco import MujocoCell


def _over(cell: MujocoCell, dx: float, dy: float) -> tuple[float, ...]:
    x, y, z, *quat = cell.tcp_pose()
    return (x + dx, y + dy, z, *quat)


def test_a_restored_cell_goes_on_as_the_original_would_held_brick_and_blend_included(cell, data_dir):
    """Pick a loose brick, leave a blended move's tail pending, checkpoint; a fresh cell restored
    from it and the original then make the same moves and end in the same state."""
    from repac_cell_mujoco.routines import pick

    assert checkpointer(cell) is cell
    brick = cell.loose_brick_names()[0]
    pick(cell, brick)
    assert cell.held_object() == brick
    cell.run(cell.move_linear(_over(cell, 0.03, 0.0), 0.2, zone=0.01))
    assert cell._tail is not None  # the rest of the blend is Python-side state the physics does not hold
    saved = cell.checkpoint()
    copy = MujocoCell({"data_dir": str(data_dir)})
    copy.restore_checkpoint(saved)
    assert copy.held_object() == brick and copy.time == cell.time
    for each in (cell, copy):
        each.run(each.move_linear(_over(each, 0.0, 0.04), 0.2))
        each.settle(0.3)
    assert copy.held_object() == brick
    assert np.abs(copy.mjdata.qpos - cell.mjdata.qpos).max() < 1e-4  # m / rad: the same world


def test_a_checkpoint_of_another_model_is_refused_naming_both_and_changes_nothing(cell, data_dir):
    other = MujocoCell({"data_dir": str(data_dir), "seed": 7})  # another scatter: another model
    before = (cell.mjdata.qpos.copy(), cell.time, cell._q_ref.copy())
    with pytest.raises(CheckpointError) as error:
        cell.restore_checkpoint(other.checkpoint())
    message = str(error.value)
    assert "seed 7" in message and "seed 0" in message and "nothing was restored" in message
    assert other.identity["sha256"][:12] in message and cell.identity["sha256"][:12] in message
    assert np.array_equal(cell.mjdata.qpos, before[0]) and cell.time == before[1]
    assert np.array_equal(cell._q_ref, before[2])


def test_bytes_that_are_no_checkpoint_are_refused(cell):
    with pytest.raises(CheckpointError, match="not a checkpoint of the MuJoCo cell"):
        cell.restore_checkpoint(b"SQLite format 3\x00 or anything else")


def test_the_record_saves_the_cell_with_each_step_and_checkpoints_false_saves_none(cell, tmp_path):
    """The record (in its own file) holds the cell's checkpoint of the task's end; with
    ``[record] checkpoints = false`` it holds none."""
    from repac_core import SkillsManager
    from repac_core.app import Application
    from repac_core.config import parse_config
    from repac_core.record import read_checkpoint, read_tasks

    manager = SkillsManager()
    manager.load()
    if "move_joints" not in manager.skills:
        pytest.skip("repac-skills-motion is not installed")
    plan = {"steps": [{"skill": "move_joints", "parameters": {"joints": [0.1, 0, 0, 0, 0.5, 0]}}]}
    for checkpoints in (True, False):
        path = tmp_path / f"record-{checkpoints}.sqlite"
        config = parse_config({"record": {"path": str(path), "checkpoints": checkpoints}})
        app = Application(config, manager=manager, robot=MujocoCell({"data_dir": str(cell.data.folder)}))
        try:
            assert app.run(app.parse_plan(plan)).status.value == "done"
            robot = app.robot
            saved = read_checkpoint(path, [t.id for t in read_tasks(path)])
        finally:
            app.close()
        if not checkpoints:
            assert saved is None
            continue
        assert saved is not None and saved.step == "end"
        fresh = MujocoCell({"data_dir": str(cell.data.folder)})
        fresh.restore_checkpoint(saved.state)
        assert fresh.time == robot.time and fresh.joint_positions() == robot.joint_positions()
