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
from .trajectory import JointPath, Limits, Profile, SampledPath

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


class Tail:
    """The rest of a blended motion after it handed over at its zone: setpoint offsets from its
    target and velocities, one row per control cycle, which the next motion adds to its own."""

    def __init__(self, target: np.ndarray, offsets: np.ndarray, velocities: np.ndarray, zone: float) -> None:
        self.target, self.offsets, self.velocities, self.zone = target, offsets, velocities, zone
        self.next = 0  # index of the next row to command

    @property
    def left(self) -> int:
        return max(0, len(self.offsets) - self.next)

    def take(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The next row's offset and velocity (and move on), or None once the tail is over."""
        k = self.next
        if k >= len(self.offsets):
            return None
        self.next = k + 1
        return self.offsets[k], self.velocities[k]


class ArmMotion(_CellMotion):
    """The arm following ``path`` under a jerk-limited, time-optimal time scaling of s (ruckig).

    ``step`` runs the profile from the current s to 1, then waits for the joints
    to settle on the target. ``decelerate`` replaces the profile by a jerk-limited
    brake on the same path; the next ``step`` plans a fresh profile from the state
    the brake left (at rest, or still moving if it was cut short), so the motion
    continues to the same target.

    Blending: with a ``zone`` (blend radius, m of TCP path) the motion finishes
    without stopping once it is within the zone of its target and decelerating
    (s >= ``blend_s``); the rest of its profile becomes the cell's pending
    :class:`Tail`, which the next arm motion (planned from this one's target) adds
    to its own setpoints: the two superpose, so the arm rounds the corner within
    about the zone and is back on the next path once the tail has run out. A grip
    started instead runs the tail out and lets the arm settle first.
    """

    def __init__(self, cell: MujocoCell, path: JointPath | SampledPath, limits: Limits,
                 blend_s: float = 1.0, zone: float = 0.0, profile: Profile | None = None) -> None:
        tail = cell._take_tail()
        super().__init__(cell)
        self.path = path
        self.limits = limits
        self.blend_s, self.zone = blend_s, zone
        self._tail = tail
        self._s, self._sdot, self._sddot = 0.0, 0.0, 0.0
        self._profile: Profile | None = None
        self._first = profile  # from rest at s = 0, as the planner checked it
        self._braking = False
        self._clock = 0.0
        self._settle_time = 0.0
        self._table: _Setpoints | None = None

    @property
    def sdot_max(self) -> float:
        return self.limits.velocity

    @property
    def sddot_max(self) -> float:
        return self.limits.acceleration

    @property
    def target(self) -> np.ndarray:
        return self.path.q1

    @property
    def progress(self) -> float:
        """Path parameter s in [0, 1] of the current setpoint."""
        return self._s

    def step(self) -> bool:
        """Advance one control cycle towards the target; True once settled there (or, with a
        zone, once it handed over inside the zone)."""
        if self._done:
            return True
        if self._cell._active is not self:
            self._check_active()  # raises
        table = self._table
        if table is None:
            profile, self._first = self._first, None
            if profile is None or self._s != 0.0 or self._sdot != 0.0 or self._sddot != 0.0:
                profile = Profile.to_end(self._s, self._sdot, self._sddot, self.limits)
            self._profile = profile
            self._braking = False
            self._table = table = _Setpoints(profile, self.path, self._cell, self._tail,
                                             self.blend_s if self.zone > 0.0 else 2.0)
        k = table.cycle
        if k < table.count:  # one cycle along the tabulated profile
            table.cycle = k + 1
            self._s, self._sdot, self._sddot = table.s[k], table.sdot[k], table.sddot[k]
            if self._tail is not None:
                self._tail.next += 1
            self._cell._cycle_arm(table.q[k], table.rows[k])
            if k >= table.blend:
                self._hand_over(table, k + 1)
                return True
            return False
        self._cell._cycle_arm(self.path.q1, table.rest)
        self._settle_time += self._cell.control_period
        if self._settled():
            self._done = True
        return self._done

    def _hand_over(self, table: _Setpoints, k: int) -> None:
        """Finish inside the zone: the rest of the table is the next motion's tail."""
        q1 = self.path.q1
        offsets = table.q_rows[k:] - q1 if k < table.count else np.zeros((0, len(q1)))
        velocities = table.qdot[k:] if k < table.count else np.zeros((0, len(q1)))
        self._cell._tail = Tail(q1, offsets, velocities, self.zone)
        self._done = True

    def decelerate(self) -> bool:
        """Brake along the path for one control cycle; True once the arm is still."""
        if self._done:
            return True
        self._check_active()
        if not self._braking and (self._sdot > 0.0 or self._sddot != 0.0):
            self._profile = Profile.brake(self._s, self._sdot, self._sddot, self.limits)
            self._braking = True
            self._clock = 0.0
            self._table = None  # the next step plans a fresh profile from where the brake leaves it
        if self._braking and self._clock < self._profile.duration:  # type: ignore[union-attr]
            self._follow()
        else:
            self._sdot = self._sddot = 0.0
            self._hold()
        tail_over = self._tail is None or self._tail.left == 0
        return self._sdot <= 0.0 and tail_over and self._cell._arm_settled_on_setpoint()

    def _interrupt(self) -> None:
        # The servos stopped the arm on the last setpoint: resume from rest there. A tail not
        # run out yet continues from where it was (its offset is in that setpoint).
        self._sdot = self._sddot = 0.0
        self._profile = None
        self._braking = False
        self._table = None

    def _follow(self) -> None:
        """One braking cycle: command the mid-cycle setpoint, advance s to the cycle's end."""
        profile = self._profile
        assert profile is not None
        cell = self._cell
        period = cell.control_period
        s_mid, sdot_mid, _ = profile.at(self._clock + 0.5 * period)
        self._clock += period
        self._s, self._sdot, self._sddot = profile.at(self._clock)
        if self._clock >= profile.duration:
            self._sdot = self._sddot = 0.0
        q, dq = self.path.eval(s_mid)  # fresh arrays: the cell keeps q without a copy
        self._command(q, dq * sdot_mid)

    def _hold(self) -> None:
        q, _ = self.path.eval(self._s)
        self._command(q, np.zeros_like(q))

    def _command(self, q: np.ndarray, qdot: np.ndarray) -> None:
        """One cycle at ``q``, ``qdot`` plus the next row of a tail still running."""
        row = self._tail.take() if self._tail is not None else None
        if row is not None:
            q, qdot = q + row[0], qdot + row[1]
        cell = self._cell
        cell._cycle_arm(q, cell._arm_rows(q[None, :], qdot[None, :])[0])

    def _settled(self) -> bool:
        cell = self._cell
        if cell._arm_settled_on_setpoint():
            return True
        if self._settle_time >= cell.settle_timeout:
            error = np.max(np.abs(cell._arm_q() - self.path.q1))
            self._error = f"the arm did not settle on the target: {error:.2e} rad off after {self._settle_time:.2f} s"
            return True
        return False


_DELAYS = (0, 1, 2, 4, 8, 16, 32, 64)  # cycles a blended start may wait for the tail to slow down


class _Setpoints:
    """A profile's control cycles worked out at once: the setpoint and velocity feed-forward
    each cycle commands (mid-cycle values) and s, ds/dt, d2s/dt2 at each cycle's end, the
    scheme :meth:`ArmMotion._follow` runs one cycle at a time on a braking ramp.

    With a tail (the rest of a blended motion before this one) its rows are added to the
    first cycles. Where the sum would exceed a joint's speed or acceleration limit, this
    motion starts a few cycles later (it waits at its start while the tail slows down): the
    blend never asks more of a joint than the cell declares.

    Tabulating is vectorised numpy at the first step of a profile; each control cycle then
    only looks its row up, which is most of what the cell's Python costs per cycle.
    """

    def __init__(self, profile: Profile, path: JointPath | SampledPath, cell: MujocoCell,
                 tail: Tail | None, blend_s: float) -> None:
        period = cell.control_period
        cycles = max(1, math.ceil(profile.duration / period)) + 1
        ends = np.empty(cycles)
        ends.fill(period)
        ends.cumsum(out=ends)  # the clock as += period advances it
        times = np.empty(2 * cycles)  # mid-cycle and end of every cycle: one evaluation
        times[:cycles], times[cycles:] = ends - 0.5 * period, ends
        s_all, sdot_all, sddot_all = profile.at_many(times)
        s_mid, sdot_mid = s_all[:cycles], sdot_all[:cycles]
        s_end, sdot_end, sddot_end = s_all[cycles:], sdot_all[cycles:], sddot_all[cycles:]
        count = int((s_end >= 1.0).argmax()) + 1 if s_end[-1] >= 1.0 else cycles
        q, dq = path.eval_many(s_mid[:count])
        qdot = dq * sdot_mid[:count, None]
        s, sdot, sddot = s_end[:count], sdot_end[:count], sddot_end[:count]
        if tail is not None and tail.left > 0:
            start = profile.at(0.0)[0]
            q, qdot, s, sdot, sddot = _superpose(cell, (start, path.eval(start)[0], path.q1), q, qdot,
                                                 (s, sdot, sddot), tail)
            count = len(q)
        # One row view per cycle (the cell keeps them, nobody writes them): the setpoint, and
        # the ctrl row of setpoint and velocity feed-forward.
        self.count = count
        self.q: list[np.ndarray] = list(q)
        self.q_rows: np.ndarray = q  # the same setpoints as one array (for a hand-over's tail)
        self.qdot: np.ndarray = qdot
        self.rows: list[np.ndarray] = list(cell._arm_rows(q + _feed_forward(cell, q, qdot), qdot))
        #: s, ds/dt and d2s/dt2 at the end of each cycle.
        self.s: list[float] = s.tolist()
        self.sdot: list[float] = sdot.tolist()
        self.sddot: list[float] = sddot.tolist()
        #: The ctrl row that holds the target once the profile has ended.
        self.rest: np.ndarray = cell._arm_rows(path.q1[None, :], np.zeros((1, q.shape[1])))[0]
        #: Index of the next cycle to command.
        self.cycle = 0
        #: First cycle after which a blended motion hands over: inside its zone and slowing down.
        self.blend = count
        if blend_s <= 1.0:
            inside = (s >= blend_s) & ((sddot < 0.0) | (s >= 1.0))
            if inside.any():
                self.blend = int(inside.argmax())


def _feed_forward(cell: MujocoCell, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """Position setpoint offsets that make the servos apply the torque the accelerations need.

    The servos are PD on the position error: without this the arm lags its setpoint by
    about M qddot / kp while it accelerates and overshoots when it brakes, and every stop
    waits for that to die out. The accelerations are the finite differences of the
    commanded velocities; M is the arm's inertia matrix at the start of the motion for
    its first half and at its end for the second (one evaluation each).
    """
    count = len(q)
    if count < 2:
        return np.zeros_like(q)
    rate = 1.0 / cell.control_period
    acc = np.empty_like(qdot)  # central differences inside, one-sided at the ends (np.gradient's, for less)
    acc[1:-1] = (qdot[2:] - qdot[:-2]) * (0.5 * rate)
    acc[0], acc[-1] = (qdot[1] - qdot[0]) * rate, (qdot[-1] - qdot[-2]) * rate
    half = count // 2
    torque = np.empty_like(q)
    torque[:half] = acc[:half] @ cell.kinematics.inertia(q[0]).T
    torque[half:] = acc[half:] @ cell.kinematics.inertia(q[-1]).T
    return torque / cell.arm_kp


def _superpose(cell: MujocoCell, ends: tuple[float, np.ndarray, np.ndarray], q: np.ndarray, qdot: np.ndarray,
               scaling: tuple[np.ndarray, np.ndarray, np.ndarray],
               tail: Tail) -> tuple[np.ndarray, ...]:
    """This motion's rows plus the tail's, started as early as the joints' limits allow.

    ``ends``: s where this profile starts, the setpoint there and the target.
    """
    s0, q_start, q_end = ends
    offsets, velocities = tail.offsets[tail.next:], tail.velocities[tail.next:]
    m, n = len(offsets), len(q)
    speed, accel = cell.speed_limits * (1.0 + 1e-6), cell.accel_limits * 1.05
    period = cell.control_period
    s, sdot, sddot = scaling
    # Only the velocities decide the delay: the setpoints are summed once it is chosen.
    for delay in (*(d for d in _DELAYS if d < m), m):
        total = max(n + delay, m)
        sum_v = np.zeros((total, q.shape[1]))
        sum_v[delay:delay + n] = qdot
        sum_v[:m] += velocities
        if delay == m or ((np.abs(sum_v) <= speed).all()
                          and (np.abs(sum_v[1:] - sum_v[:-1]) / period <= accel).all()):  # np.diff's
            break
    sum_q = np.empty((total, q.shape[1]))
    sum_q[:delay], sum_q[delay:delay + n], sum_q[delay + n:] = q_start, q, q_end
    sum_q[:m] += offsets
    pad = total - delay - n
    if delay == 0 and pad == 0:  # the usual case: this motion's own scaling, unshifted
        return sum_q, sum_v, s, sdot, sddot
    s_all = np.concatenate([np.full(delay, s0), s, np.ones(pad)])
    sdot_all = np.concatenate([np.zeros(delay), sdot, np.zeros(pad)])
    sddot_all = np.concatenate([np.zeros(delay), sddot, np.zeros(pad)])
    return sum_q, sum_v, s_all, sdot_all, sddot_all


class GripMotion(_CellMotion):
    """Fingers ramping towards a width, force-limited.

    The fingers travel at ``speed`` (per finger); closing with a ``contact_width``
    (the width of the object expected between the pads) they slow down to the
    cell's contact speed ``margin`` before the pads reach it (both pads together:
    the opening is then ``contact_width + 2 margin``), so the squeeze itself
    is as gentle as ever. Without a contact width a close runs at the contact
    speed all the way.

    Finished when the fingers reach the width, or close on an object with the
    requested force, or stall. Closing on nothing is not an error of the motion:
    only the caller knows whether an object was expected, so it checks
    ``gripper_state().holding``. Stalling on something other than a held object
    (a tray rim, a neighbour brick) and timeouts are errors.

    An arm still running the tail of a blended motion finishes it and settles
    before the fingers move: a grip is always a stop.
    """

    def __init__(self, cell: MujocoCell, width: float, force: float, speed: float | None = None,
                 contact_width: float | None = None) -> None:
        tail = cell._take_tail()
        super().__init__(cell)
        self.width, self.force = width, force
        start = cell._width_ref
        self._closing = width < start
        contact = cell.gripper_close_speed
        if speed is None:
            speed = contact if self._closing else cell.gripper_open_speed
        self._rate = 2 * (contact if self._closing and contact_width is None else speed)
        self._slow_from = (contact_width + 2 * cell.gripper_contact_margin
                           if self._closing and contact_width is not None else -1.0)
        self._slow_rate = 2 * min(contact, speed)
        self._braking = False
        self._stall_time = 0.0
        self._elapsed = 0.0
        travel_fast = max(0.0, start - max(width, self._slow_from)) if self._closing else abs(width - start)
        travel_slow = max(0.0, min(start, self._slow_from) - width) if self._closing and self._slow_from > 0 else 0.0
        self._timeout = travel_fast / self._rate + travel_slow / self._slow_rate + 1.0
        self._period = cell.control_period
        self._started = False
        self._tail = tail
        self._arm_wait = 0.0

    def _arm_busy(self) -> bool:
        """Run out a blended motion's tail and let the arm settle: one cycle; True while busy."""
        cell, tail = self._cell, self._tail
        if tail is None:
            return False
        row = tail.take()
        if row is not None:
            q = tail.target + row[0]
            cell._cycle_arm(q, cell._arm_rows(q[None, :], row[1][None, :])[0])
            return True
        if self._arm_wait == 0.0:
            cell._command_arm(tail.target, None)
        if cell._arm_settled_on_setpoint() or self._arm_wait >= cell.settle_timeout:
            self._tail = None
            return False
        cell._cycle()
        self._arm_wait += cell.control_period
        return True

    def step(self) -> bool:
        """Advance one control cycle; True once the grip is complete."""
        if self._done:
            return True
        cell = self._cell
        if cell._active is not self:
            self._check_active()  # raises
        if self._arm_busy():
            return False
        self._braking = False
        if not self._started:  # the force and the arm's setpoint stay as set while this motion is active
            self._started = True
            cell._set_grip_force(self.force)
            cell._command_arm(None, None)  # an arm motion aborted mid-way may have left a feed-forward
        ref, width = cell._width_ref, self.width
        if ref != width:
            if ref > self._slow_from:  # travelling: fast, but no further than where the slow part begins
                ramp = self._rate * self._period
                goal = max(width, self._slow_from) if self._closing else width
            else:
                ramp, goal = self._slow_rate * self._period, width
            cell._command_gripper(ref + min(ramp, max(-ramp, goal - ref)))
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
        if self._tail is not None:  # the arm first: its tail is a brake already
            self._arm_busy()
            return False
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
