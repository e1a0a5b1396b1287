"""Motions the caller steps one control cycle at a time.

Time in the cell advances only when somebody steps it: a motion's ``step`` or
``decelerate``, or :meth:`MujocoCell.settle`. Between calls the world is frozen,
and the controller keeps its last setpoints, so an arm that nobody steps holds its
position and a closed gripper keeps squeezing whenever time does advance.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .errors import RobotError
from .trajectory import Brake, JointPath, SampledPath, Trapezoid

if TYPE_CHECKING:
    from .cell import MujocoCell


class _CellMotion:
    """Shared bookkeeping: the owning cell, supersession and the error field."""

    def __init__(self, cell: MujocoCell) -> None:
        self._cell = cell
        self._error: str | None = None
        self._done = False
        cell._activate(self)

    @property
    def error(self) -> str | None:
        """Why the motion failed, or None."""
        return self._error

    @property
    def done(self) -> bool:
        return self._done

    def _interrupt(self) -> None:
        """Time passed without this motion being stepped (see ``MujocoCell.settle``)."""

    def _check_active(self) -> None:
        if self._cell._active is not self:
            raise RobotError("this motion was superseded by a newer one; plan it again")


class ArmMotion(_CellMotion):
    """The arm following ``path`` under a trapezoidal time scaling of s.

    ``step`` runs the profile from the current s to 1, then waits for the joints
    to settle on the target. ``decelerate`` replaces the profile by a braking ramp
    on the same path; the next ``step`` plans a fresh profile from where it
    stopped, so the motion continues to the same target.
    """

    def __init__(self, cell: MujocoCell, path: JointPath | SampledPath, sdot_max: float, sddot_max: float) -> None:
        super().__init__(cell)
        self.path = path
        self.sdot_max, self.sddot_max = sdot_max, sddot_max
        self._s, self._sdot = 0.0, 0.0
        self._profile: Trapezoid | Brake | None = None
        self._clock = 0.0
        self._settle_time = 0.0
        self._table: _Setpoints | None = None

    @property
    def target(self) -> np.ndarray:
        return self.path.q1

    @property
    def progress(self) -> float:
        """Path parameter s in [0, 1] of the current setpoint."""
        return self._s

    def step(self) -> bool:
        """Advance one control cycle towards the target; True once settled there."""
        if self._done:
            return True
        if self._cell._active is not self:
            self._check_active()  # raises
        table = self._table
        if table is None:
            self._profile = profile = Trapezoid(self._s, self.sdot_max, self.sddot_max)
            self._table = table = _Setpoints(profile, self.path, self._cell)
        if self._s < 1.0:  # one cycle along the tabulated profile
            k = table.cycle
            table.cycle = k + 1
            self._s, self._sdot = table.s[k], table.sdot[k]
            self._cell._cycle_arm(table.q[k], table.rows[k])
        else:
            self._cell._cycle_arm(self.path.q1, table.rest)
            self._settle_time += self._cell.control_period
        if self._s >= 1.0 and self._settled():
            self._done = True
        return self._done

    def decelerate(self) -> bool:
        """Brake along the path for one control cycle; True once the arm is still."""
        if self._done:
            return True
        self._check_active()
        if isinstance(self._profile, Trapezoid) and self._sdot > 0.0:
            self._profile = Brake(self._s, self._sdot, self.sddot_max)
            self._clock = 0.0
            self._table = None  # the next step plans a fresh profile from where the brake ends
        if self._sdot > 0.0:
            self._follow()
        else:
            self._cell._command_arm(self.path.eval(self._s)[0], None)
            self._cell._cycle()
        return self._sdot <= 0.0 and self._cell._arm_settled_on_setpoint()

    def _interrupt(self) -> None:
        # The servos stopped the arm on the last setpoint: resume from rest there.
        self._sdot = 0.0
        self._profile = None
        self._table = None

    def _follow(self) -> None:
        """One braking cycle: command the mid-cycle setpoint, advance s to the cycle's end."""
        profile = self._profile
        assert profile is not None
        cell = self._cell
        period = cell.control_period
        s_mid, sdot_mid = profile.at(self._clock + 0.5 * period)
        self._clock += period
        self._s, self._sdot = profile.at(self._clock)
        if self._clock >= profile.duration:
            self._sdot = 0.0
        q, dq = self.path.eval(s_mid)  # fresh arrays: the cell keeps q without a copy
        cell._cycle_arm(q, cell._arm_rows(q[None, :], (dq * sdot_mid)[None, :])[0])

    def _settled(self) -> bool:
        cell = self._cell
        if cell._arm_settled_on_setpoint():
            return True
        if self._settle_time >= cell.settle_timeout:
            error = np.max(np.abs(cell._arm_q() - self.path.q1))
            self._error = f"the arm did not settle on the target: {error:.2e} rad off after {self._settle_time:.2f} s"
            return True
        return False


class _Setpoints:
    """A trapezoid's control cycles worked out at once: the setpoint and velocity feed-forward
    each cycle commands (mid-cycle values) and s, ds/dt at each cycle's end, the scheme
    :meth:`ArmMotion._follow` runs one cycle at a time on a braking ramp.

    Tabulating is vectorised numpy at the first step of a profile; each control cycle then
    only looks its row up, which is most of what the cell's Python costs per cycle.
    """

    def __init__(self, profile: Trapezoid, path: JointPath | SampledPath, cell: MujocoCell) -> None:
        period = cell.control_period
        cycles = max(1, math.ceil(profile.duration / period)) + 2
        ends = np.empty(cycles)
        ends.fill(period)
        ends.cumsum(out=ends)  # the clock as += period advances it
        times = np.empty(2 * cycles)  # mid-cycle and end of every cycle, ascending
        times[0] = 0.5 * period
        times[2::2] = ends[:-1] + 0.5 * period
        times[1::2] = ends
        s_all, sdot_all = profile.at_many(times)
        s_end, sdot_end = s_all[1::2], sdot_all[1::2]
        sdot_end[ends >= profile.duration] = 0.0
        count = int((s_end >= 1.0).argmax()) + 1 if s_end[-1] >= 1.0 else cycles
        s_mid, sdot_mid = s_all[0:2 * count:2], sdot_all[0:2 * count:2]
        q, dq = path.eval_many(s_mid)
        # One row view per cycle (the cell keeps them, nobody writes them): the setpoint, and
        # the ctrl row of setpoint and velocity feed-forward.
        self.q: list[np.ndarray] = list(q)
        self.rows: list[np.ndarray] = list(cell._arm_rows(q, dq * sdot_mid[:, None]))
        #: s and ds/dt at the end of each cycle.
        self.s: list[float] = s_end[:count].tolist()
        self.sdot: list[float] = sdot_end[:count].tolist()
        #: The ctrl row that holds the target once the profile has ended.
        self.rest: np.ndarray = cell._arm_rows(path.q1[None, :], np.zeros((1, q.shape[1])))[0]
        #: Index of the next cycle to command.
        self.cycle = 0


class GripMotion(_CellMotion):
    """Fingers ramping towards a width at a slow, fixed speed, force-limited.

    Finished when the fingers reach the width, or close on an object with the
    requested force, or stall. Closing on nothing is not an error of the motion:
    only the caller knows whether an object was expected, so it checks
    ``gripper_state().holding``. Stalling on something other than a held object
    (a tray rim, a neighbour brick) and timeouts are errors.
    """

    def __init__(self, cell: MujocoCell, width: float, force: float) -> None:
        super().__init__(cell)
        self.width, self.force = width, force
        start = cell._width_ref
        self._closing = width < start
        self._rate = 2 * (cell.gripper_close_speed if self._closing else cell.gripper_open_speed)
        self._braking = False
        self._stall_time = 0.0
        self._elapsed = 0.0
        self._timeout = abs(width - start) / self._rate + 1.0
        self._ramp = self._rate * cell.control_period  # width change of the reference per cycle
        self._started = False

    def step(self) -> bool:
        """Advance one control cycle; True once the grip is complete."""
        if self._done:
            return True
        cell = self._cell
        if cell._active is not self:
            self._check_active()  # raises
        self._braking = False
        if not self._started:  # the force and the arm's setpoint stay as set while this motion is active
            self._started = True
            cell._set_grip_force(self.force)
            cell._command_arm(None, None)  # an arm motion aborted mid-way may have left a feed-forward
        ref, ramp = cell._width_ref, self._ramp
        if ref != self.width:
            cell._command_gripper(ref + min(ramp, max(-ramp, self.width - ref)))
        cell._cycle()
        self._elapsed += cell.control_period
        self._check_finished()
        return self._done

    def decelerate(self) -> bool:
        """Stop moving the fingers (an object in them stays squeezed); True once still."""
        if self._done:
            return True
        self._check_active()
        cell = self._cell
        if not self._braking and not cell.gripper_state().holding:
            cell._command_gripper(cell.gripper_width())
        self._braking = True
        cell._command_arm(None, None)
        cell._cycle()
        return cell._finger_speed() < 1e-3

    def _check_finished(self) -> None:
        cell = self._cell
        speed = cell._finger_speed()
        self._stall_time = self._stall_time + cell.control_period if speed < 1e-3 else 0.0
        slow, ramp_done = speed < 5e-3, cell._width_ref == self.width
        if not ramp_done and not slow and self._elapsed <= self._timeout:
            return  # fingers still travelling: no squeeze, no stall, not there yet
        # The contact scan (the costly part) only where its answer decides something, and once.
        state = None
        if self._closing and slow:
            state = cell.gripper_state()
            if state.holding and state.force >= 0.9 * self.force:
                # Squeeze at the full force from here on, whatever the object's width.
                cell._command_gripper(state.width - 2.0 * self.force / cell.gripper_kp)
                self._finish(None)
                return
        width = cell.gripper_width()
        if abs(width - self.width) < 5e-4 and ramp_done:
            self._finish(None)
        elif self._stall_time > 0.25 and ramp_done and not (state or cell.gripper_state()).holding:
            self._finish(f"gripper stalled at {width * 1e3:.1f} mm instead of {self.width * 1e3:.1f} mm")
        elif self._elapsed > self._timeout:
            self._finish(f"gripper did not finish within {self._timeout:.1f} s (width {width * 1e3:.1f} mm)")

    def _finish(self, error: str | None) -> None:
        self._error = error
        self._done = True
