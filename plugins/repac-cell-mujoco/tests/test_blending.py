"""Blend zones: a move with a zone hands over to the next without stopping, within the zone.

Deterministic: the tests step the motions themselves, one control cycle at a time.
"""

from __future__ import annotations

import numpy as np
import pytest

from repac_cell_mujoco import MujocoCell, RobotError

DOWN = (0.0, 1.0, 0.0, 0.0)


class Log(MujocoCell):
    """The real cell, keeping the path setpoint and the commanded velocity of every cycle."""

    def __init__(self, config) -> None:
        self.refs: list[np.ndarray] = []
        self.vels: list[np.ndarray] = []
        super().__init__(config)

    def _step_physics(self, nstep: int) -> None:
        super()._step_physics(nstep)
        self.refs.append(np.array(self._q_ref))
        self.vels.append(self._ctrl[self._act_vel].copy())


@pytest.fixture
def cell(data_dir) -> Log:
    cell = Log({"data_dir": str(data_dir)})
    z = cell.data.table_top + 0.10
    cell.run(cell.move_to_pose((0.42, -0.15, z, *DOWN), 1.0))
    cell.refs.clear()
    cell.vels.clear()
    return cell


def corner(cell: Log) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = np.array(cell.tcp_pose()[:3])
    return a, a + [0.0, 0.0, 0.04], a + [0.0, 0.2, 0.04]


def distance_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def limits_kept(cell: Log) -> None:
    refs = np.array(cell.refs)
    dt = cell.control_period
    vel = np.diff(refs, axis=0) / dt
    acc = np.diff(vel, axis=0) / dt
    assert np.all(np.abs(vel).max(axis=0) <= cell.speed_limits * 1.001)
    assert np.all(np.abs(acc).max(axis=0) <= cell.accel_limits * 1.06)


@pytest.mark.parametrize("zone", [0.005, 0.02])
def test_blended_corner_does_not_stop_and_stays_within_the_zone(cell: Log, zone: float) -> None:
    a, via, b = corner(cell)
    first = cell.move_linear((*via, *DOWN), 1.0, zone=zone)
    cycles = 0
    while not first.step():
        cycles += 1
    assert first.done and first.progress < 1.0 and cell._tail is not None  # handed over, still moving
    second = cell.move_linear((*b, *DOWN), 1.0)
    cell.run(second)
    assert second.error is None
    assert np.linalg.norm(np.array(cell.tcp_pose()[:3]) - b) < 5e-5
    tcp = np.array([cell.forward_kinematics(q)[:3] for q in cell.refs])
    moving = np.abs(np.array(cell.vels)).max(axis=1) > 1e-6
    start, end = int(moving.argmax()), len(moving) - int(moving[::-1].argmax())
    assert moving[start:end].all()  # no stop anywhere between the start and the end
    for p in tcp:
        off_lines = min(distance_to_segment(p, a, via), distance_to_segment(p, via, b))
        near_corner = np.linalg.norm(p - via) <= zone * 1.5
        assert near_corner or off_lines <= 1e-4, (p, off_lines)  # outside the zone: on the lines
    closest = min(np.linalg.norm(p - via) for p in tcp)
    assert closest > 0.1 * zone  # it did cut the corner
    limits_kept(cell)


def test_blending_is_faster_than_stopping(cell: Log) -> None:
    a, via, b = corner(cell)
    t0 = cell.time
    cell.run(cell.move_linear((*via, *DOWN), 1.0))
    cell.run(cell.move_linear((*b, *DOWN), 1.0))
    stopped = cell.time - t0
    cell.run(cell.move_linear((*a, *DOWN), 1.0))
    t0 = cell.time
    first = cell.move_linear((*via, *DOWN), 1.0, zone=0.02)
    cell.run(first)
    cell.run(cell.move_linear((*b, *DOWN), 1.0))
    assert cell.time - t0 < stopped - 0.05


def test_hold_in_the_blend_brakes_and_the_motion_continues(cell: Log) -> None:
    a, via, b = corner(cell)
    cell.run(cell.move_linear((*via, *DOWN), 1.0, zone=0.02))
    second = cell.move_linear((*b, *DOWN), 1.0)
    for _ in range(2):
        second.step()
    assert second._tail.left > 0  # the first move's tail is still running
    while not second.decelerate():
        pass
    assert np.abs(cell.mjdata.qvel[cell._dadr]).max() < 1e-2
    held = np.array(cell.tcp_pose()[:3])
    assert np.linalg.norm(held - via) < 0.03  # it stopped near the corner
    cell.run(second)
    assert np.linalg.norm(np.array(cell.tcp_pose()[:3]) - b) < 5e-5
    limits_kept(cell)


def test_a_grip_after_a_blended_move_lets_the_arm_stop_first(cell: Log) -> None:
    a, via, b = corner(cell)
    cell.run(cell.move_linear((*via, *DOWN), 1.0, zone=0.02))
    grip = cell.grip(0.05, 20.0, speed=0.15)
    cell.run(grip)
    assert grip.error is None
    assert np.linalg.norm(np.array(cell.tcp_pose()[:3]) - via) < 5e-5  # the arm went on to its target
    assert abs(cell.gripper_width() - 0.05) < 1e-3


def test_zones_larger_than_half_a_move_are_refused_before_moving(cell: Log) -> None:
    a, via, b = corner(cell)
    q, t = cell.joint_positions(), cell.time
    with pytest.raises(RobotError, match=r"blend radius 0.03 m is more than half of this move \(40.0 mm"):
        cell.move_linear((*via, *DOWN), 1.0, zone=0.03)
    with pytest.raises(RobotError, match="blend radius must be a distance >= 0"):
        cell.move_linear((*via, *DOWN), 1.0, zone=-0.01)
    assert cell.joint_positions() == q and cell.time == t
    cell.run(cell.move_linear((*via, *DOWN), 1.0, zone=0.02))
    with pytest.raises(RobotError, match="blend radius of the move before 0.02 m is more than half of this move"):
        cell.move_linear((*(via + [0.0, 0.03, 0.0]), *DOWN), 1.0)  # 30 mm: at most 15 mm


def test_speeds_and_accelerations_above_the_limits_are_refused(cell: Log) -> None:
    pose = (*corner(cell)[1], *DOWN)
    with pytest.raises(RobotError, match=r"TCP speed must be in \(0, 2.5\] m/s, got 3.0"):
        cell.move_linear(pose, 3.0)
    with pytest.raises(RobotError, match=r"acceleration must be a fraction in \(0, 1\] .* got 1.5"):
        cell.move_linear(pose, 1.0, acceleration=1.5)
    with pytest.raises(RobotError, match=r"finger speed must be within \[0.02, 0.15\] m/s \(2F-85 data sheet\), got 0.3"):
        cell.grip(0.05, 20.0, speed=0.3)


def test_settle_after_a_blended_move_runs_its_tail_out(cell: Log) -> None:
    """A plan that stops right after a blended step: time passing brings the arm to rest on
    that step's target, not abruptly where it handed over."""
    a, via, b = corner(cell)
    cell.run(cell.move_linear((*via, *DOWN), 1.0, zone=0.02))
    assert np.linalg.norm(np.array(cell.tcp_pose()[:3]) - via) > 1e-3  # still short of the via point
    cell.settle(0.5)
    assert np.linalg.norm(np.array(cell.tcp_pose()[:3]) - via) < 5e-5
    assert np.abs(cell.mjdata.qvel[cell._dadr]).max() < 1e-3
    limits_kept(cell)


def test_a_profile_ruckig_cannot_make_is_refused_before_moving(cell: Log) -> None:
    pose = (*corner(cell)[1], *DOWN)
    q, t = cell.joint_positions(), cell.time
    with pytest.raises(RobotError, match=r"no time scaling for this move: the profile would take .* s \(at most 120 s\)"):
        cell.move_linear(pose, 1.0, acceleration=1e-9)
    assert cell.joint_positions() == q and cell.time == t
