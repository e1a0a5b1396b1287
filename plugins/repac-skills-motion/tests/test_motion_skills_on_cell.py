"""The motion skills on the real simulated cell, run by the installed skills manager
and the application's task controller (no mocks: MuJoCo physics throughout).

What "keeps position while HELD" means here: the cell's time advances only while
somebody steps it, and nobody steps a HELD skill, so the world is frozen while
HELD. What is meaningful to check is (a) the braking stayed within the joint
limits, (b) frozen means frozen (no simulated time passes), and (c) letting time
pass on purpose (``cell.settle``) leaves the TCP where the hold stopped it: the
servos hold the last setpoint.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import math  # noqa: E402
import threading  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from repac_core import SkillsManager, State  # noqa: E402
from repac_core.app import Application  # noqa: E402
from repac_core.task import Task, TaskStatus  # noqa: E402

cell_mod = pytest.importorskip("repac_cell_mujoco.cell")
from repac_cell_mujoco.grasp import above, grasp_pose  # noqa: E402
from repac_cell_mujoco.poses import angle_between  # noqa: E402

DATA = Path(__file__).resolve().parents[3] / "domains" / "lego"
DOWN = (0.0, 1.0, 0.0, 0.0)  # tool pointing down, closing along world x


class RecordingCell(cell_mod.MujocoCell):
    """The real cell, keeping the arm's servo setpoint and joints after every control cycle."""

    def __init__(self, config: dict[str, Any]) -> None:
        self.setpoints: list[np.ndarray] = []
        self.joints: list[np.ndarray] = []
        super().__init__(config)

    def _step_physics(self, nstep: int) -> None:  # once per control cycle
        super()._step_physics(nstep)
        self.setpoints.append(self._q_ref.copy())
        self.joints.append(self._arm_q())


@pytest.fixture(scope="module")
def manager() -> SkillsManager:
    manager = SkillsManager()
    manager.load()
    missing = {"move_to_pose", "move_linear", "move_joints", "grip"} - set(manager.skills)
    if missing or "mujoco_cell" not in manager.robots:
        pytest.skip("repac-skills-motion and repac-cell-mujoco must be installed")
    return manager


@pytest.fixture
def cell(manager: SkillsManager):
    return manager.make_robot("mujoco_cell", {"data_dir": str(DATA)})


@pytest.fixture
def app(manager: SkillsManager, cell):
    app = Application(manager=manager, robot=cell)
    yield app
    app.close()


def run(app: Application, *steps: dict[str, Any]) -> Task:
    # reach=False: these tests drive the skills' own run-time refusals (a pose known only at run
    # time, from a reference, meets them there); plan validation's reach check is test_reach_check's
    plan = app.parse_plan({"name": "test", "steps": list(steps)}, reach=False)
    return app.run(plan, timeout=60)


def step(skill: str, id: str | None = None, **parameters: Any) -> dict[str, Any]:
    return {"skill": skill, "parameters": parameters, **({"id": id} if id else {})}


def pick_steps(cell, brick: str = "brick2") -> list[dict[str, Any]]:
    half = cell.data.brick_types[cell.bricks[brick].brick_type].half_size
    grasp = grasp_pose(cell.brick_pose(brick), half, 0.007, cell.tcp_pose())
    return [step("grip", action="open", width=0.032),
            step("move_to_pose", pose=list(above(grasp, 0.05)), velocity=0.5),
            step("move_linear", pose=list(grasp), velocity=0.1),
            step("grip", id="grasp", action="close"),
            step("move_linear", offset=[0, 0, 0.05], velocity=0.2)]


def moving(app: Application, step_index: int, progress: float) -> bool:
    """True while the running task's step ``step_index`` is a motion past ``progress`` (0..1)."""
    task = app.controller.current
    skill = task.skill if task is not None and task.current_step == step_index else None
    motion = getattr(skill, "motion", None)
    return motion is not None and motion.progress > progress


def command_when(app: Application, cell, when, command, look=None) -> dict[str, Any]:
    """Issue ``command`` (a controller method) from another thread at the first control
    cycle where ``when()`` is true, while the cell waits for it: the command lands at a
    chosen point of the simulated motion however fast or slow the machine runs (the robot
    is paced by the test, not raced). Returns what was seen then: the motion's ``progress``,
    the ``tcp`` position and what ``look()`` returned (``look``)."""
    seen: dict[str, Any] = {}

    def cycle() -> None:
        if seen or not when():
            return
        task = app.controller.current
        seen["progress"] = task.skill.motion.progress
        seen["tcp"] = np.array(cell.tcp_pose()[:3])
        seen["look"] = look() if look is not None else None
        sender = threading.Thread(target=command)  # a command from another thread
        sender.start()
        sender.join()  # the next cycle comes after the command was posted

    cell.on_cycle = cycle
    return seen


# -- the skills reach their targets ------------------------------------------------------
def test_move_to_pose_reaches_the_pose(app: Application, cell) -> None:
    target = (0.45, 0.1, 0.85, *DOWN)
    task = run(app, step("move_to_pose", id="go", pose=list(target), velocity=0.5))
    assert task.status is TaskStatus.DONE, task.failure
    reached = cell.tcp_pose()
    assert np.allclose(reached[:3], target[:3], atol=5e-5)
    assert math.degrees(angle_between(reached[3:], target[3:])) < 0.01
    assert np.allclose(task.results["go"]["pose"], reached, atol=1e-9)


def test_move_linear_by_offset_and_move_joints(app: Application, cell) -> None:
    start = cell.tcp_pose()
    joints = [0.3, 0.2, -0.1, 0.0, 1.4, 0.3]
    task = run(app, step("move_linear", id="down", offset=[0.02, -0.03, -0.05], velocity=0.2),
               step("move_joints", id="joints", joints=joints, velocity=1.0))
    assert task.status is TaskStatus.DONE, task.failure
    down = task.results["down"]["pose"]
    assert np.allclose(down[:3], np.array(start[:3]) + [0.02, -0.03, -0.05], atol=5e-5)
    assert math.degrees(angle_between(down[3:], start[3:])) < 0.01  # orientation kept
    assert np.allclose(task.results["joints"]["joints"], joints, atol=1e-4)
    assert np.allclose(cell.joint_positions(), joints, atol=1e-4)


def test_grip_close_holds_the_brick_and_open_releases_it(app: Application, cell) -> None:
    task = run(app, *pick_steps(cell), step("grip", id="release", action="open"))
    assert task.status is TaskStatus.DONE, task.failure
    assert task.results["grasp"]["holding"] is True
    assert task.results["grasp"]["width"] == pytest.approx(0.0158, abs=1e-3)  # the 2x2 brick's width
    # Opening without a width: 16 mm wider than the held brick, not the 85 mm stroke.
    assert task.results["release"]["holding"] is False
    assert task.results["release"]["width"] == pytest.approx(0.0158 + 0.016, abs=1e-3)
    assert cell.held_object() is None


def test_a_missed_grasp_fails_the_grip_skill(app: Application, cell) -> None:
    task = run(app, step("grip", action="close"))
    assert task.status is TaskStatus.FAILED
    assert task.failure.skill == "grip"
    assert "grasp missed" in task.failure.error and "holding nothing" in task.failure.error


# -- hold, unhold, stop, abort through the task controller -------------------------------------------
def test_hold_mid_motion_brakes_within_limits_stays_and_continues(manager: SkillsManager) -> None:
    cell = RecordingCell({"data_dir": str(DATA)})
    app = Application(manager=manager, robot=cell)
    try:
        start = np.array(cell.tcp_pose()[:3])
        goal = (*(start + [0.0, -0.3, -0.1]), *cell.tcp_pose()[3:])
        seen = command_when(app, cell, lambda: moving(app, 0, 0.2), app.controller.hold)
        held_cycles: list[float] = []  # control cycles run by the task's thread while the task is HELD
        watch = cell.on_cycle

        def cycle() -> None:
            watch()
            if app.controller.current is not None and app.controller.current.status is TaskStatus.HELD \
                    and threading.current_thread() is not threading.main_thread():
                held_cycles.append(cell.time)

        cell.on_cycle = cycle
        task = app.submit(app.parse_plan({"steps": [step("move_linear", pose=list(goal), velocity=0.1)]}))
        assert task.wait_until(TaskStatus.HELD, timeout=30) is TaskStatus.HELD, task.failure
        skill = task.skill
        assert skill.state is State.HELD
        assert 0.2 < seen["progress"] < skill.motion.progress < 0.9  # braked after the command, short of the end
        held_time, held_q, held_tcp = cell.time, cell.joint_positions(), np.array(cell.tcp_pose()[:3])
        cell.settle(0.5)  # let time pass on purpose: the servos hold the position
        assert np.linalg.norm(np.array(cell.tcp_pose()[:3]) - held_tcp) < 2e-5
        assert cell.time > held_time and skill.state is State.HELD
        cycles_when_held = len(cell.setpoints)
        app.controller.unhold()
        assert task.wait(30) is TaskStatus.DONE, task.failure
    finally:
        app.close()
    assert held_cycles == []  # frozen means frozen: nobody stepped the cell while HELD
    assert held_q != cell.joint_positions()
    assert len(cell.setpoints) > cycles_when_held  # it did continue
    assert np.allclose(cell.tcp_pose()[:3], goal[:3], atol=5e-5)  # ... to the same target
    refs = np.array(cell.setpoints)
    dt = cell.control_period
    vel = np.diff(refs, axis=0) / dt
    acc = np.diff(vel, axis=0) / dt
    assert np.all(np.max(np.abs(vel), axis=0) <= cell.speed_limits * 1.001)
    assert np.all(np.max(np.abs(acc), axis=0) <= cell.accel_limits * 1.01)  # braking included
    # ... and on the same straight line, before and after the hold.
    axis = (np.array(goal[:3]) - start) / np.linalg.norm(np.array(goal[:3]) - start)
    worst = max(np.linalg.norm((d := np.array(cell.forward_kinematics(q)[:3]) - start) - axis * (d @ axis))
                for q in cell.joints[::5])
    assert worst < 5e-4


def test_blended_steps_round_the_corner_and_hold_brakes_on_the_next_line(manager: SkillsManager) -> None:
    """Two plan steps blended (zone 20 mm): no stop at the via point; a hold in the second
    brakes on its line and unhold continues it to its target."""
    cell = RecordingCell({"data_dir": str(DATA)})
    app = Application(manager=manager, robot=cell)
    try:
        start = np.array(cell.tcp_pose()[:3])
        via, goal = start + [0.0, 0.0, -0.05], start + [0.0, -0.25, -0.05]
        down = list(cell.tcp_pose()[3:])
        seen = command_when(app, cell, lambda: moving(app, 1, 0.3), app.controller.hold)
        task = app.submit(app.parse_plan({"steps": [
            step("move_linear", id="down", pose=[*via, *down], velocity=0.5, zone=0.02),
            step("move_linear", id="across", pose=[*goal, *down], velocity=0.1)]}))
        assert task.wait_until(TaskStatus.HELD, timeout=30) is TaskStatus.HELD, task.failure
        assert 0.3 < seen["progress"] < task.skill.motion.progress < 0.95
        held = np.array(cell.tcp_pose()[:3])
        app.controller.unhold()
        assert task.wait(30) is TaskStatus.DONE, task.failure
    finally:
        app.close()
    handed_over = np.array(task.results["down"]["pose"][:3])
    assert 1e-4 < np.linalg.norm(handed_over - via) < 0.02  # completed inside the zone, still moving
    assert np.allclose(cell.tcp_pose()[:3], goal, atol=5e-5)
    assert abs(held[2] - via[2]) < 1e-4 and abs(held[0] - via[0]) < 1e-4  # braked on the second line
    refs = np.array(cell.setpoints)
    vel = np.diff(refs, axis=0) / cell.control_period
    assert np.all(np.abs(vel).max(axis=0) <= cell.speed_limits * 1.001)
    joint_speed = np.abs(vel).max(axis=1)
    i_via = int(np.argmin([np.linalg.norm(np.array(cell.forward_kinematics(q)[:3]) - via) for q in refs]))
    assert joint_speed[max(0, i_via - 3):i_via + 3].min() > 1e-3  # no stop at the corner


@pytest.mark.parametrize("command", ["stop", "abort"])
def test_stop_and_abort_leave_the_arm_still_and_the_brick_held(app: Application, cell, command: str) -> None:
    far = (0.45, -0.2, 0.9, *DOWN)
    plan = app.parse_plan({"steps": [*pick_steps(cell), step("move_to_pose", pose=list(far), velocity=0.05)]})
    seen = command_when(app, cell, lambda: moving(app, 5, 0.1), getattr(app.controller, command),
                        look=lambda: np.array(cell.brick_pose("brick2")[:3]))
    task = app.submit(plan)
    status = task.wait(30)
    assert "progress" in seen, "the command was never sent"
    offset = seen["look"] - seen["tcp"]
    assert status is (TaskStatus.STOPPED if command == "stop" else TaskStatus.FAILED)
    assert task.failure.step == "step6"
    cell.settle(1.0)
    assert np.max(np.abs(cell.mjdata.qvel[cell._dadr])) < 1e-3  # still
    assert cell.held_object() == "brick2" and cell.gripper_state().holding  # not dropped
    after = np.array(cell.brick_pose("brick2")[:3]) - np.array(cell.tcp_pose()[:3])
    assert np.linalg.norm(after - offset) < 1e-3


# -- bad input: a clear error before the arm moves ---------------------------------------------------------
@pytest.mark.parametrize("bad, skill, message", [
    (step("move_to_pose", pose=[1.5, 0.0, 1.0, *DOWN], velocity=0.2), "move_to_pose", "unreachable"),
    # within reach, but the tool would point up from below the shoulder: outside the joint limits
    (step("move_to_pose", pose=[0.05, 0.0, 0.78, 1, 0, 0, 0], velocity=0.2), "move_to_pose",
     "no solution within the joint limits"),
    (step("move_linear", pose=[1.5, 0.0, 1.0, *DOWN], velocity=0.2), "move_linear", "unreachable"),
    (step("move_joints", joints=[0, 2.1, 0, 0, 1.5, 0]), "move_joints", "j2 120.3 deg not in [-90, 110]"),
    (step("move_to_pose", pose=[0.45, 0.1, 0.85, *DOWN], velocity=5.0), "move_to_pose",
     "move_to_pose: velocity 5.0 m/s is outside (0, 2.5] m/s"),
    (step("move_linear", offset=[0, 0, -0.05], velocity=3.0), "move_linear", "move_linear: velocity 3.0 m/s"),
    (step("move_joints", joints=[0, 0, 0, 0, 1.5, 0], velocity=1.5), "move_joints",
     "move_joints: velocity 1.5 is outside (0, 1]"),
    (step("grip", action="close", force=500.0), "grip", "grip force must be within [1.0, 100.0] N"),
    (step("grip", action="squeeze"), "grip", "grip: action must be 'open' or 'close'"),
    (step("move_linear", offset=[0, 0, -0.05], velocity=0.2, zone=0.03), "move_linear",
     "move_linear: blend radius 0.03 m is more than half of this move (50.0 mm of TCP path)"),
    (step("move_linear", offset=[0, 0, -0.05], velocity=0.2, acceleration=1.5), "move_linear",
     "move_linear: acceleration 1.5 is outside (0, 1]"),
    (step("grip", action="open", width=0.05, speed=0.3), "grip",
     "grip: finger speed must be within [0.02, 0.15] m/s (2F-85 data sheet), got 0.3"),
])
def test_bad_input_fails_before_the_arm_moves(app: Application, cell, bad, skill, message) -> None:
    q, t = cell.joint_positions(), cell.time
    task = run(app, bad)
    assert task.status is TaskStatus.FAILED
    assert task.failure.skill == skill
    assert message in task.failure.error, task.failure.error
    assert cell.time == t and cell.joint_positions() == q  # no physics step ran at all
