"""Turning motion requests into checked joint paths and their speed bounds.

Everything here runs before the arm moves: a request that cannot be carried out
raises :class:`RobotError` and leaves the cell untouched.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from repac_core.robot import RobotInfo

from .errors import RobotError
from .kinematics import IKResult, Kinematics
from .poses import Pose, angle_between, norm, rotation_error, slerp, split
from .trajectory import JointPath, Limits, Profile, ProfileError, SampledPath, scaling_limits

# Straight-line motions: knots solved by IK every 50 mm / 15 deg at first, joined by a
# cubic Hermite spline whose tangents are the line's own joint rates (from the Jacobian),
# so between knots the TCP leaves the line by a few micrometres at most. Every segment's
# midpoint is checked against the line; where one misses, or a knot cannot be solved from
# its predicted seed or jumps, the knots are doubled, down to 10 mm / 5 deg (the density
# the planner always used). There a line that still misses the tolerance (near the wrist
# singularity, where the exact rates blow up) falls back to central-difference tangents,
# and a knot that still cannot be solved or jumps refuses the line.
_LINEAR_STEP = 0.05  # m
_LINEAR_ANGLE_STEP = math.radians(15.0)
_FINEST_STEP = 0.010  # m
_FINEST_ANGLE_STEP = math.radians(5.0)
_LINE_TOLERANCE = 5e-6  # m, at segment midpoints
_LINE_ANGLE_TOLERANCE = 1e-4  # rad, at segment midpoints
_RATE_SAMPLES = np.linspace(0.0, 1.0, 33)  # s at which a joint-space line's TCP speed is sampled
_MAX_KNOT_JUMP = 0.4  # rad between neighbouring knots: more means a singularity or flip

Plan = tuple[JointPath | SampledPath, Limits, float, float, Profile]
"""A path q(s), the limits of its time scaling, the s at which its blend zone begins (1 without
a zone), the zone (m) and its time scaling from rest."""


def _rounded(position: np.ndarray) -> tuple[float, ...]:
    """A position for a message: plain floats to 0.1 mm (numpy scalars print as np.float64(...))."""
    return tuple(round(float(v), 4) for v in position)


class _Line:
    """A straight TCP motion: position linear in t, orientation slerp, t in [0, 1]."""

    def __init__(self, p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray) -> None:
        self.p0, self.r0, self.p1, self.r1 = p0, r0, p1, r1
        #: d(pose)/dt, constant along the line: linear velocity, world angular velocity.
        self.twist = np.empty(6)
        self.twist[:3], self.twist[3:] = p1 - p0, rotation_error(r1, r0)
        self.turns = bool(self.twist[3:].any())

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.p0 + t * (self.p1 - self.p0), slerp(self.r0, self.r1, t) if self.turns else self.r0


@dataclass(frozen=True)
class Blend:
    """How a move joins its neighbours: its own blend radius (``zone``, m of TCP path; 0 stops
    on the target), the radius of the move before it whose tail it takes over, and the
    fraction of the declared joint accelerations (and jerks) it may use."""

    zone: float = 0.0
    previous_zone: float = 0.0
    acceleration: float = 1.0


class Planner:
    """Plans the arm's three kinds of motion from a start joint vector."""

    def __init__(self, kinematics: Kinematics, info: RobotInfo, speed_limits: np.ndarray,
                 accel_limits: np.ndarray, shoulder_and_reach: tuple[np.ndarray, float],
                 jerk_limits: np.ndarray | None = None) -> None:
        self.kinematics = kinematics
        self.info = info
        self.speed_limits, self.accel_limits = speed_limits, accel_limits
        self.jerk_limits = accel_limits / 0.05 if jerk_limits is None else jerk_limits
        self.shoulder, self.reach = shoulder_and_reach

    def joint_line(self, q0: np.ndarray, target: Sequence[float], fraction: float,
                   blend: Blend | None = None) -> Plan:
        """Straight line in joint space at ``fraction`` of every joint's speed limit."""
        q1 = self.check_joints(target)
        if not (isinstance(fraction, (int, float)) and 0.0 < fraction <= 1.0):
            raise RobotError(f"joint velocity must be a fraction in (0, 1] of the limits, got {fraction!r}")
        path = JointPath(q0.copy(), q1)
        blend = blend or Blend()
        limits = self._limits(path, self.speed_limits * fraction, blend.acceleration)
        blended = blend.zone or blend.previous_zone  # the TCP path length matters only for zones
        samples, lengths = self._tcp_lengths(path) if blended else (np.array([0.0, 1.0]), np.array([0.0, 0.0]))
        return self._finish(path, limits, blend, samples, lengths)

    def to_pose(self, q0: np.ndarray, pose: Pose, speed: float, blend: Blend | None = None) -> Plan:
        """Joint-space line to the IK solution of ``pose``, TCP speed at most ``speed``."""
        self.check_tcp_speed(speed)
        blend = blend or Blend()
        path = JointPath(q0.copy(), self.solve(pose, q0))
        samples, lengths = self._tcp_lengths(path)
        # np.diff's subtraction and the largest step, without np.diff's and np.max's Python wrappers
        rate = max(max((lengths[1:] - lengths[:-1]).tolist()) * 32 * 1.05, 1e-9) if len(lengths) > 1 else 1e-9
        limits = self._limits(path, self.speed_limits, blend.acceleration, speed / rate)
        return self._finish(path, limits, blend, samples, lengths)

    def linear(self, q0: np.ndarray, pose: Pose, speed: float, blend: Blend | None = None) -> Plan:
        """Straight TCP line (position linear, orientation slerp), within 5 um of the line
        away from singularities (see the module's notes on straight lines)."""
        self.check_tcp_speed(speed)
        blend = blend or Blend()
        position, quat = self.check_pose(pose)
        p0, r0 = self.kinematics.fk(q0)
        length, angle = norm(position - p0), angle_between(r0, quat)
        segments = max(1, math.ceil(length / _LINEAR_STEP), math.ceil(angle / _LINEAR_ANGLE_STEP))
        finest = max(2, math.ceil(length / _FINEST_STEP), math.ceil(angle / _FINEST_ANGLE_STEP))
        path = self._line_path(q0, _Line(p0, r0, position, quat), segments, finest)
        cap = speed / length if length > 1e-9 else math.inf
        limits = self._limits(path, self.speed_limits, blend.acceleration, cap)
        return self._finish(path, limits, blend, np.array([0.0, 1.0]), np.array([0.0, length]))

    def _limits(self, path: JointPath | SampledPath, speed: np.ndarray, acceleration: float,
                cap: float = math.inf) -> Limits:
        if not (isinstance(acceleration, (int, float)) and 0.0 < acceleration <= 1.0):
            raise RobotError(f"acceleration must be a fraction in (0, 1] of the declared joint accelerations, "
                             f"got {acceleration!r}")
        return scaling_limits(path, speed, self.accel_limits * acceleration, self.jerk_limits * acceleration, cap)

    def _finish(self, path: JointPath | SampledPath, limits: Limits, blend: Blend,
                samples: np.ndarray, lengths: np.ndarray) -> Plan:
        """Checks the blend zones against this move's TCP path length and the profile against ruckig;
        returns the plan with the s at which this move's zone begins."""
        length = float(lengths[-1])
        for zone, whose in ((blend.zone, "blend radius"), (blend.previous_zone, "blend radius of the move before")):
            if not (isinstance(zone, (int, float)) and math.isfinite(zone) and zone >= 0.0):
                raise RobotError(f"{whose} must be a distance >= 0 m, got {zone!r}")
            if zone > 0.0 and zone > 0.5 * length + 1e-5:  # 10 um: IK residuals of the ends
                raise RobotError(f"{whose} {zone:.4g} m is more than half of this move "
                                 f"({length * 1e3:.1f} mm of TCP path): at most {0.5 * length:.4g} m")
        try:
            profile = Profile.to_end(0.0, 0.0, 0.0, limits)
        except ProfileError as e:
            raise RobotError(f"no time scaling for this move: {e}") from e
        blend_s = 1.0
        if blend.zone > 0.0:
            blend_s = float(np.interp(length - blend.zone, lengths, samples))
        return path, limits, blend_s, float(blend.zone), profile

    def _line_path(self, q0: np.ndarray, line: _Line, segments: int, finest: int) -> SampledPath:
        """The spline of ``line``, with as few segments from ``segments`` up to ``finest`` as do."""
        while True:
            at_finest = segments >= finest
            solved = self._line_knots(q0, line, segments, refuse=at_finest)
            if solved is not None:
                knots, rates = solved
                if self._follows(knots, rates, line):
                    return SampledPath(knots, rates)
                if at_finest:  # near a singularity: tangents from the knots, as dense as ever
                    return SampledPath(knots)
            segments = min(2 * segments, finest)

    def _line_knots(self, q0: np.ndarray, line: _Line, segments: int,
                    refuse: bool) -> tuple[np.ndarray, np.ndarray] | None:
        """Joint vectors at t = i / segments along the line, and their rates dq/dt.

        None when a knot has no solution near its neighbour (unless ``refuse``: then the
        line is refused with the reason).
        """
        rates_at = self.kinematics.joint_rates
        knots, rates = [q0.copy()], [rates_at(q0, line.twist)]
        for i in range(1, segments + 1):
            t = i / segments
            result = self._knot(line, t, knots, rates[-1] / segments)
            if not result.converged or np.abs(result.q - knots[-1]).max() > _MAX_KNOT_JUMP:
                if not refuse:
                    return None
                if not result.converged:
                    raise RobotError(self._unreachable_message(line.p1, result, f"at {t:.0%} of the line"))
                raise RobotError(f"the straight line to {_rounded(line.p1)} passes a singularity "
                                 f"or needs a configuration change at {t:.0%}")
            knots.append(result.q)
            rates.append(rates_at(result.q, line.twist))
        return np.array(knots), np.array(rates)

    def _knot(self, line: _Line, t: float, knots: list[np.ndarray], step: np.ndarray) -> IKResult:
        """IK of the line at ``t`` from predicted seeds: the last knot moved on by its joint rates
        (``step``), then the straight extrapolation of the last two knots, then the last knot.
        The first solution near the last knot wins, else the result from the last knot. A seed
        equal to one tried already is not solved again (the first knot has no extrapolation)."""
        last = knots[-1]
        position, quat = line.at(t)
        seeds = (last + step, 2 * last - knots[-2], last) if len(knots) > 1 else (last + step, last)
        tried: dict[bytes, IKResult] = {}
        for seed in seeds:
            key = seed.tobytes()
            result = tried.get(key)
            if result is None:
                result = tried[key] = self.kinematics.solve(position, quat, seed)
                if result.converged and np.abs(result.q - last).max() <= _MAX_KNOT_JUMP:
                    return result
        return result

    def _follows(self, knots: np.ndarray, rates: np.ndarray, line: _Line) -> bool:
        """Whether the spline's TCP is on the line at every segment's midpoint, within the tolerances."""
        segments = len(knots) - 1
        # The cubic Hermite segment at u = 1/2: mean of the ends plus (m0 - m1) / 8.
        middles = 0.5 * (knots[:-1] + knots[1:]) + (rates[:-1] - rates[1:]) * (0.125 / segments)
        cos_half = math.cos(0.5 * _LINE_ANGLE_TOLERANCE)
        for i, q in enumerate(middles):
            position, quat = self.kinematics.fk(q)
            want_position, want_quat = line.at((i + 0.5) / segments)
            miss = position - want_position
            if float(miss @ miss) > _LINE_TOLERANCE**2 or abs(float(quat @ want_quat)) < cos_half:
                return False
        return True

    def solve(self, pose: Pose, seed: np.ndarray) -> np.ndarray:
        """IK nearest to ``seed``: try the seed first, then a few standard postures."""
        position, quat = self.check_pose(pose)
        first = self.kinematics.solve(position, quat, seed)
        if first.converged:
            return first.q
        heading = math.atan2(position[1], position[0])
        candidates = []
        for j3 in (0.0, -0.8, 0.6):
            for j5 in (math.pi / 2, -math.pi / 2, 0.5):
                for j4, j6 in ((0.0, 0.0), (math.pi, 0.0), (0.0, math.pi)):
                    guess = np.array([heading, 0.3, j3, j4, j5, j6])
                    result = self.kinematics.solve(position, quat, guess)
                    if result.converged:
                        candidates.append(result.q)
            if candidates:
                break
        if not candidates:
            raise RobotError(self._unreachable_message(position, first, ""))
        return min(candidates, key=lambda q: float(np.sum((q - seed) ** 2)))

    # -- checks ------------------------------------------------------------------
    def reach_problem(self, pose: Pose, seed: np.ndarray) -> str | None:
        """Why the TCP cannot reach ``pose`` (IK from ``seed``, then the standard postures), or None.

        The question of :meth:`repac_core.robot.ReachQuery.reachable`: the same IK a
        motion to ``pose`` uses, on the kinematics' private data (nothing moves).
        """
        try:
            self.solve(pose, seed)
        except RobotError as e:
            return str(e)
        return None

    def check_joints(self, target: Sequence[float]) -> np.ndarray:
        try:
            q = np.asarray(target, dtype=float)
        except (TypeError, ValueError) as e:
            raise RobotError(f"joint target must be {len(self.info.joint_names)} numbers, got {target!r}") from e
        if q.shape != (len(self.info.joint_names),) or not np.isfinite(q).all():
            raise RobotError(f"joint target must be {len(self.info.joint_names)} finite numbers, got {target!r}")
        if not self.kinematics.within_limits(q):
            bad = [
                f"{name} {math.degrees(v):.1f} deg not in [{math.degrees(lo):.0f}, {math.degrees(hi):.0f}]"
                for name, v, (lo, hi) in zip(self.info.joint_names, q, self.info.joint_limits, strict=True)
                if not lo <= v <= hi
            ]
            raise RobotError("joint target outside the limits: " + "; ".join(bad))
        return q

    def check_pose(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        try:
            return split(pose)
        except (TypeError, ValueError) as e:
            raise RobotError(f"invalid pose: {e}") from e

    def check_tcp_speed(self, velocity: float) -> None:
        limit = self.info.max_tcp_speed
        if not (isinstance(velocity, (int, float)) and 0.0 < velocity <= limit):
            raise RobotError(f"TCP speed must be in (0, {limit}] m/s, got {velocity!r}")

    def _unreachable_message(self, position: np.ndarray, result: Any, where: str) -> str:
        distance = float(np.linalg.norm(position - self.shoulder))
        reach = self.reach
        why = f"{distance:.3f} m from the shoulder, reach {reach:.3f} m" if distance > reach else \
            f"no solution within the joint limits (residual {result.position_error * 1e3:.2f} mm, " \
            f"{math.degrees(result.rotation_error):.2f} deg)"
        place = f" {where}" if where else ""
        return f"pose {_rounded(position)} unreachable{place}: {why}"

    def _tcp_lengths(self, path: JointPath) -> tuple[np.ndarray, np.ndarray]:
        """s samples along a joint-space line and the TCP path length up to each (chords)."""
        qs = path.eval_many(_RATE_SAMPLES)[0]
        points = self.kinematics.positions(qs)
        chords = points[1:] - points[:-1]
        steps = np.sqrt((chords * chords).sum(axis=1))
        return _RATE_SAMPLES, np.concatenate([[0.0], np.cumsum(steps)])
