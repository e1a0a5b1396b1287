"""Reachability before motion (issue 15.3): the cell answers "can you reach this pose?",
the motion skills declare it as a validation-time check, and ``repac run PLAN --check``
names an unreachable pose (step, parameter, reason) before anything moves. Real cell,
real IK, the real CLI."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
import yaml  # noqa: E402

from repac_core import SkillsManager  # noqa: E402
from repac_core.app import Application  # noqa: E402
from repac_core.cli import main as repac_main  # noqa: E402
from repac_core.plan_check import check_plan  # noqa: E402
from repac_core.robot import reach_problem  # noqa: E402

pytest.importorskip("repac_cell_mujoco.cell")

DATA = Path(__file__).resolve().parents[3] / "domains" / "lego"
DOWN = [0.0, 1.0, 0.0, 0.0]
NEAR = [0.45, 0.1, 0.85, *DOWN]  # the pose test_motion_skills_on_cell reaches
FAR = [1.5, 0.0, 1.0, *DOWN]  # beyond the arm's reach
BELOW = [0.05, 0.0, 0.78, 1.0, 0.0, 0.0, 0.0]  # within reach, tool up from below the shoulder: no joint solution


@pytest.fixture(scope="module")
def manager() -> SkillsManager:
    manager = SkillsManager()
    manager.load()
    if "move_to_pose" not in manager.skills or "mujoco_cell" not in manager.robots:
        pytest.skip("repac-skills-motion and repac-cell-mujoco must be installed")
    return manager


def test_the_cell_answers_reachability_without_moving(manager) -> None:
    cell = manager.make_robot("mujoco_cell", {"data_dir": str(DATA)})
    q, t = cell.joint_positions(), cell.time
    assert cell.reachable(tuple(NEAR)) is None
    far = cell.reachable(tuple(FAR))
    assert "unreachable" in far and "from the shoulder, reach" in far
    assert "no solution within the joint limits" in cell.reachable(tuple(BELOW))
    assert reach_problem(cell, tuple(FAR)) == far
    assert reach_problem(object(), tuple(FAR)) is None  # a robot that cannot tell: assume yes
    assert cell.time == t and cell.joint_positions() == q


def _plan(tmp_path: Path, *poses: list[float]) -> Path:
    steps = [{"id": "open", "skill": "grip", "parameters": {"action": "open", "width": 0.03}}]
    for n, pose in enumerate(poses, start=1):
        skill = "move_linear" if n % 2 == 0 else "move_to_pose"
        steps.append({"id": f"go{n}", "skill": skill, "parameters": {"pose": pose, "velocity": 0.2}})
    steps.append({"id": "down", "skill": "move_linear", "parameters": {"offset": [0, 0, -0.02]}})
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump({"name": "reach", "steps": steps}, sort_keys=False))
    return path


def test_check_plan_names_each_unreachable_pose_and_moves_nothing(manager, tmp_path) -> None:
    cell = manager.make_robot("mujoco_cell", {"data_dir": str(DATA)})
    app = Application(manager=manager, robot=cell)
    try:
        plan = app.load_plan(_plan(tmp_path, NEAR, FAR, BELOW), reach=False)  # checked here, below
        q, t = cell.joint_positions(), cell.time
        problems, checked = check_plan(plan, manager.skill_class, cell)
    finally:
        app.close()
    assert cell.time == t and cell.joint_positions() == q
    assert checked == 4  # the three poses and the offset move; grip declares no check
    assert [(p.index, p.step, p.skill, p.parameter) for p in problems] == [
        (3, "go2", "move_linear", "pose"), (4, "go3", "move_to_pose", "pose")]
    assert "from the shoulder, reach" in problems[0].reason
    assert "no solution within the joint limits" in problems[1].reason


def _config(tmp_path: Path) -> Path:
    config = tmp_path / "repac.toml"
    config.write_text(f'[robot]\nname = "mujoco_cell"\ndata_dir = "{DATA}"\n')
    return config


def test_repac_run_check_refuses_an_unreachable_plan_naming_step_parameter_and_reason(tmp_path, capsys) -> None:
    plan = _plan(tmp_path, NEAR, FAR)
    assert repac_main(["run", str(plan), "--check", "--config", str(_config(tmp_path))]) == 1
    captured = capsys.readouterr()
    assert f"{plan}: step 3 ('go2', skill 'move_linear'): parameter 'pose': pose (1.5, 0.0, 1.0) unreachable" \
        in captured.err, captured.err
    assert "plan 'reach': 1 problem(s) in 4 step(s)" in captured.err and "nothing moved" in captured.err
    assert "[1/4]" not in captured.out  # no step ran


def test_repac_run_dry_run_passes_a_reachable_plan_and_runs_no_step(tmp_path, capsys) -> None:
    plan = _plan(tmp_path, NEAR, [0.45, -0.1, 0.85, *DOWN])
    assert repac_main(["run", str(plan), "--dry-run", "--config", str(_config(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "plan 'reach' checked: 4 step(s), 3 step(s) asked of robot" in out and "nothing moved" in out
    assert "[1/4]" not in out


def test_plan_validation_refuses_an_unreachable_pose_before_anything_moves(manager, tmp_path, capsys) -> None:
    """Loading a plan in an application whose robot answers reach queries checks every literal
    pose: ``Application.load_plan`` and a plain ``repac run`` refuse, naming step, skill and pose."""
    from repac_core.errors import PlanError

    cell = manager.make_robot("mujoco_cell", {"data_dir": str(DATA)})
    app = Application(manager=manager, robot=cell)
    try:
        with pytest.raises(PlanError) as error:
            app.load_plan(_plan(tmp_path, NEAR, FAR, BELOW))
        assert app.load_plan(_plan(tmp_path, NEAR, FAR), reach=False).steps  # the skills' checks alone
    finally:
        app.close()
    problems = error.value.problems
    assert len(problems) == 2 and problems[0].startswith("step 3 ('go2', skill 'move_linear'): parameter 'pose': "
                                                         "pose (1.5, 0.0, 1.0) unreachable"), problems
    assert "step 4 ('go3', skill 'move_to_pose')" in problems[1]
    plan = _plan(tmp_path, NEAR, FAR)
    assert repac_main(["run", str(plan), "--config", str(_config(tmp_path))]) == 2
    captured = capsys.readouterr()
    assert "step 3 ('go2', skill 'move_linear'): parameter 'pose': pose (1.5, 0.0, 1.0) unreachable" \
        in captured.err and "nothing moved" in captured.err, captured.err
    assert "[1/4]" not in captured.out  # no step ran


@pytest.mark.parametrize("mode", ["--check", "--dry-run", None])
def test_a_move_linear_with_neither_pose_nor_offset_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch,
                                                                                     mode) -> None:
    """``exactly_one_of`` needs no robot: ``--check``, ``--dry-run`` and a plain run (its load) refuse the step."""
    plan = tmp_path / "plan.yaml"
    plan.write_text(yaml.safe_dump({"name": "line", "steps": [
        {"id": "line", "skill": "move_linear", "parameters": {"velocity": 0.5}}]}))
    monkeypatch.delenv("REPAC_CONFIG", raising=False)
    monkeypatch.chdir(tmp_path)  # no repac.toml: no robot to ask
    assert repac_main(["run", str(plan), *([mode] if mode else [])]) == (2 if mode is None else 1)
    err = capsys.readouterr().err
    assert "step 1 ('line', skill 'move_linear'): parameter 'pose/offset': needs exactly one of 'pose' and " \
           "'offset' (gives neither)" in err, err
