"""Paths and time scalings: the vectorised forms the motions tabulate agree with the scalar ones."""

from __future__ import annotations

import numpy as np
import pytest

from repac_cell_mujoco import MujocoCell
from repac_cell_mujoco.trajectory import JointPath, Limits, Profile, SampledPath


@pytest.mark.parametrize("s0, v0, a0, limits", [
    (0.0, 0.0, 0.0, Limits(1.7, 5.0, 80.0)), (0.4, 0.0, 0.0, Limits(0.8, 30.0, 900.0)),
    (0.0, 0.0, 0.0, Limits(50.0, 2.0, 10.0)), (0.999, 0.0, 0.0, Limits(1.0, 1.0, 1.0)),
    (0.3, 1.5, -2.0, Limits(2.0, 10.0, 200.0)),  # resumed while still moving
])
def test_profile_reaches_the_end_at_rest_within_its_limits(s0: float, v0: float, a0: float, limits: Limits) -> None:
    profile = Profile.to_end(s0, v0, a0, limits)
    t = np.linspace(0.0, profile.duration, 2001)
    s, sdot, sddot = profile.at_many(t)
    assert s[0] == pytest.approx(s0) and sdot[0] == pytest.approx(v0) and sddot[0] == pytest.approx(a0)
    assert s[-1] == 1.0 and sdot[-1] == 0.0 and sddot[-1] == 0.0
    assert (np.abs(sdot) <= limits.velocity * (1 + 1e-9)).all()
    assert (np.abs(sddot) <= limits.acceleration * (1 + 1e-9)).all()
    jerk = np.abs(np.diff(sddot)) / (t[1] - t[0])
    assert (jerk <= limits.jerk * (1 + 1e-6)).all()  # jerk-limited: the acceleration never steps
    assert np.allclose(np.diff(s) / (t[1] - t[0]), 0.5 * (sdot[1:] + sdot[:-1]), atol=1e-3 * limits.velocity)
    one_by_one = np.array([profile.at(float(x)) for x in t[::50]])
    assert np.array_equal(one_by_one[:, 0], s[::50])


def test_brake_stops_as_soon_as_the_limits_allow() -> None:
    limits = Limits(3.0, 10.0, 100.0)
    brake = Profile.brake(0.5, 2.0, 5.0, limits)
    s_end, sdot_end, _ = brake.at(brake.duration)
    assert sdot_end == 0.0 and 0.5 < s_end < 1.0
    s, sdot, sddot = brake.at_many(np.linspace(0.0, brake.duration, 500))
    assert (np.diff(s) >= -1e-12).all() and (np.abs(sddot) <= 10.0 + 1e-9).all()


@pytest.mark.parametrize("make", [
    lambda: Profile.to_end(0.0, 0.0, 0.0, Limits(1.7, 5.0, 80.0)),
    lambda: Profile.to_end(0.3, 2.5, -2.0, Limits(2.0, 10.0, 200.0)),  # beyond the speed limit: ruckig brakes first
    lambda: Profile.brake(0.5, 2.0, 5.0, Limits(3.0, 10.0, 100.0)),  # no fixed end
])
def test_profile_at_one_time_is_at_many_exactly(make) -> None:
    """``at`` (plain floats, braking cycles and blend starts) gives the very numbers ``at_many``
    (numpy, the tabulated cycles) gives, before the start, on phase boundaries and after the end."""
    profile = make()
    t = np.concatenate([[-0.1, 0.0], np.linspace(0.0, profile.duration, 397), profile._start,
                        [profile.duration, profile.duration + 0.3]])
    many = np.array(profile.at_many(t)).T
    one_by_one = np.array([profile.at(float(x)) for x in t])
    assert np.array_equal(one_by_one, many)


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
        # The path's setpoint the cell keeps (the ctrl row adds the torque feed-forward to it).
        self.commands.append((np.array(self._q_ref), self._ctrl[self._act_vel].copy()))
        super()._step_physics(nstep)


def test_arm_motion_commands_the_mid_cycle_value_of_its_profile(data_dir) -> None:
    """The motion's setpoints are its path at the profile's mid-cycle values, then the target."""
    cell = SetpointLog({"data_dir": str(data_dir)})
    pose = cell.tcp_pose()
    motion = cell.move_linear((pose[0] + 0.06, pose[1] - 0.04, pose[2] - 0.05, *pose[3:]), 0.2)
    profile = Profile.to_end(0.0, 0.0, 0.0, motion.limits)
    period, clock, expected = cell.control_period, 0.0, []
    s = 0.0
    while s < 1.0:  # the definition, cycle by cycle
        s_mid, sdot_mid, _ = profile.at(clock + 0.5 * period)
        clock += period
        s = profile.at(clock)[0]
        q, dq = motion.path.eval(s_mid)
        expected.append((q, dq * sdot_mid))
    cell.run(motion)
    following = cell.commands[:len(expected)]
    assert all(np.array_equal(q, eq) and np.array_equal(v, ev) for (q, v), (eq, ev) in zip(following, expected, strict=True))
    assert all(np.array_equal(q, motion.path.q1) and not v.any() for q, v in cell.commands[len(expected):])
