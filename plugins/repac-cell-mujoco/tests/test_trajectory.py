"""Paths and time scalings: the vectorised forms the motions tabulate agree with the scalar ones."""

from __future__ import annotations

import numpy as np
import pytest

from repac_cell_mujoco import MujocoCell
from repac_cell_mujoco.trajectory import JointPath, SampledPath, Trapezoid


@pytest.mark.parametrize("s0, vmax, amax", [(0.0, 1.7, 5.0), (0.4, 0.8, 30.0), (0.0, 50.0, 2.0), (0.999, 1.0, 1.0)])
def test_trapezoid_at_many_is_at_for_every_time(s0: float, vmax: float, amax: float) -> None:
    profile = Trapezoid(s0, vmax, amax)
    t_acc, t_flat, _ = profile._shape
    times = np.sort(np.concatenate([
        np.linspace(-0.1, profile.duration + 0.1, 501),
        [0.0, t_acc, t_acc + t_flat, profile.duration],  # every branch boundary, exactly
    ]))
    s, sdot = profile.at_many(times)
    expected = np.array([profile.at(float(t)) for t in times])
    assert np.array_equal(s, expected[:, 0]) and np.array_equal(sdot, expected[:, 1])


def test_paths_evaluate_the_same_one_by_one_and_all_at_once() -> None:
    rng = np.random.default_rng(3)
    spline = SampledPath(np.cumsum(rng.normal(scale=0.05, size=(9, 6)), axis=0))
    line = JointPath(np.zeros(6), rng.normal(size=6))
    s = np.concatenate([rng.uniform(0.0, 1.0, 200), [0.0, 0.5, 1.0]])
    for path in (spline, line):
        q, dq = path.eval_many(s)
        one_by_one = [path.eval(float(x)) for x in s]
        assert np.array_equal(q, [row[0] for row in one_by_one])
        assert np.array_equal(dq, [row[1] for row in one_by_one])
    assert np.allclose(spline.eval_many(np.array([0.0, 1.0]))[0], spline.knots[[0, -1]])


class SetpointLog(MujocoCell):
    def __init__(self, config) -> None:
        self.commands: list[tuple[np.ndarray, np.ndarray]] = []
        super().__init__(config)

    def _step_physics(self, nstep: int) -> None:
        self.commands.append((self._ctrl[self._act_pos].copy(), self._ctrl[self._act_vel].copy()))
        super()._step_physics(nstep)


def test_arm_motion_commands_the_mid_cycle_value_of_its_profile(data_dir) -> None:
    cell = SetpointLog({"data_dir": str(data_dir)})
    pose = cell.tcp_pose()
    motion = cell.move_linear((pose[0] + 0.06, pose[1] - 0.04, pose[2] - 0.05, *pose[3:]), 0.2)
    profile = Trapezoid(0.0, motion.sdot_max, motion.sddot_max)
    period, clock, expected = cell.control_period, 0.0, []
    s = 0.0
    while s < 1.0:  # the definition, cycle by cycle
        s_mid, sdot_mid = profile.at(clock + 0.5 * period)
        clock += period
        s = profile.at(clock)[0]
        q, dq = motion.path.eval(s_mid)
        expected.append((q, dq * sdot_mid))
    cell.run(motion)
    following = cell.commands[:len(expected)]
    assert all(np.array_equal(q, eq) and np.array_equal(v, ev) for (q, v), (eq, ev) in zip(following, expected, strict=True))
    assert all(np.array_equal(q, motion.path.q1) and not v.any() for q, v in cell.commands[len(expected):])
