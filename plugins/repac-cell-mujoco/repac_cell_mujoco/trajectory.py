"""Joint paths q(s), s in [0, 1], and jerk-limited time scalings s(t) within the joints' limits.

Every arm motion is a geometric path plus a scalar time scaling. Braking
(decelerate) and resuming only change the time scaling, so the arm never leaves
the path and a resumed motion ends at the very same target.
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from ruckig import ControlInterface, InputParameter, Result, Ruckig, RuckigError, Trajectory


class JointPath:
    """Straight line in joint space from ``q0`` to ``q1``."""

    def __init__(self, q0: np.ndarray, q1: np.ndarray) -> None:
        # Copies: the cell keeps q1 as its setpoint while settling, so no caller may hold it.
        self.q0, self.q1 = np.array(q0, float), np.array(q1, float)
        self._dq = self.q1 - self.q0

    def eval(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """q(s) and dq/ds."""
        return self.q0 + s * self._dq, self._dq

    def eval_many(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q(s) and dq/ds for an array of ``s`` (one row each)."""
        return self.q0 + s[:, None] * self._dq, self._dq[None, :].repeat(len(s), axis=0)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per joint max |dq/ds| and max |d2q/ds2| over the path."""
        return np.abs(self._dq), np.zeros_like(self._dq)


_U = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
_DERIVATIVES = np.vstack([
    np.column_stack([np.ones(5), 2 * _U, 3 * _U * _U]),  # dq/du = c1 + 2 c2 u + 3 c3 u^2
    np.column_stack([np.zeros(5), np.full(5, 2.0), 6 * _U]),  # d2q/du2 = 2 c2 + 6 c3 u
])


class SampledPath:
    """Cubic Hermite spline (C1) through joint vectors at evenly spaced s.

    ``tangents`` are dq/ds at the knots when known (a straight line's, from the
    Jacobian); without them central differences of the knots stand in.
    """

    def __init__(self, knots: np.ndarray, tangents: np.ndarray | None = None) -> None:
        self.knots = np.array(knots, float)  # a copy, as in JointPath
        n = len(self.knots)
        if n < 2:
            raise ValueError("a sampled path needs at least two knots")
        self._n = n - 1
        h = 1.0 / self._n
        k = self.knots
        if tangents is not None:
            m = np.asarray(tangents, float) * h  # tangents per segment length
        else:  # central differences inside, one-sided at the ends (np.gradient's, for less)
            m = np.empty_like(k)
            m[1:-1] = 0.5 * (k[2:] - k[:-2])
            m[0], m[-1] = k[1] - k[0], k[-1] - k[-2]
        p0, p1, m0, m1 = self.knots[:-1], self.knots[1:], m[:-1], m[1:]
        # q(u) = c0 + c1 u + c2 u^2 + c3 u^3 on each segment, u in [0, 1]
        c = self._c = np.empty((self._n, 4, k.shape[1]))
        c[:, 0], c[:, 1], c[:, 2], c[:, 3] = p0, m0, -3 * p0 - 2 * m0 + 3 * p1 - m1, 2 * p0 + m0 - 2 * p1 + m1
        self._h = h
        self.q0, self.q1 = self.knots[0], self.knots[-1]
        self._bounds = self._sample_bounds()

    def eval(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """q(s) and dq/ds."""
        q, dq = self.eval_many(np.array([s], dtype=float))
        return q[0], dq[0]

    def eval_many(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q(s) and dq/ds for an array of ``s`` (one row each)."""
        x = np.minimum(np.maximum(s, 0.0), 1.0) * self._n
        i = np.minimum(x.astype(np.intp), self._n - 1)
        u, h = x - i, self._h
        # One batched product of each s's basis rows [1 u u^2 u^3] and [0 1 2u 3u^2]/h with
        # its segment's coefficients: fewer, larger numpy operations than term by term.
        basis = np.empty((len(u), 2, 4))
        uu = u * u
        basis[:, 0, 0], basis[:, 0, 1], basis[:, 0, 2], basis[:, 0, 3] = 1.0, u, uu, uu * u
        basis[:, 1, 0], basis[:, 1, 1], basis[:, 1, 2], basis[:, 1, 3] = 0.0, 1.0 / h, 2.0 * u / h, 3.0 * uu / h
        out = np.matmul(basis, self._c[i])
        return out[:, 0], out[:, 1]

    def _sample_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        # dq/du and d2q/du2 at u = 0, 1/4, ..., 1 of every segment: one product with the
        # polynomial's derivative basis (rows: samples, columns: c1, c2, c3).
        d = _DERIVATIVES @ self._c[:, 1:]  # (segments, 10, joints)
        h = self._h
        return np.abs(d[:, :5]).max(axis=(0, 1)) / h, np.abs(d[:, 5:]).max(axis=(0, 1)) / (h * h)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._bounds



class ProfileError(ValueError):
    """Ruckig could not compute a time scaling for the given state and limits."""


MAX_DURATION = 120.0
"""s: a move planned to take longer is refused (a tiny acceleration fraction, say), before its
setpoints are tabulated."""


@dataclass(frozen=True)
class Limits:
    """Largest ds/dt, d2s/dt2 and d3s/dt3 a path may be run at."""

    velocity: float
    acceleration: float
    jerk: float


def scaling_limits(
    path: JointPath | SampledPath,
    speed: np.ndarray,
    accel: np.ndarray,
    jerk: np.ndarray,
    sdot_cap: float = math.inf,
) -> Limits:
    """Largest ds/dt, d2s/dt2 and d3s/dt3 that keep every joint within ``speed``, ``accel``, ``jerk``.

    Joint acceleration is q' s'' + q'' s'^2 (primes: d/ds). On a curved path
    (q'' != 0) ds/dt is first kept low enough that the second term takes at most
    half of any joint's budget, and d2s/dt2 gets what the second term leaves at that
    speed (bounds of |q'| and |q''| over the whole path). Joint jerk is bounded by
    its first term, q' s''', with the same share of each joint's budget as the
    acceleration's: its other terms are small on the cell's gently curved paths.
    """
    # Six joints: plain float arithmetic (the same divisions and roots) beats numpy's overhead.
    d1, d2 = (b.tolist() for b in path.bounds())
    speed, accel, jerk = speed.tolist(), accel.tolist(), jerk.tolist()
    sdot = min((v / d for v, d in zip(speed, d1, strict=True) if d > 1e-12), default=math.inf)
    sdot = min(sdot, min((math.sqrt(0.5 * a / d) for a, d in zip(accel, d2, strict=True) if d > 1e-12),
                         default=math.inf))
    sdot = min(sdot, sdot_cap)
    if not math.isfinite(sdot):  # zero-length path
        return Limits(1.0, 1.0, 1.0)
    sddot = sdddot = math.inf
    for a, j, first, second in zip(accel, jerk, d1, d2, strict=True):
        if first > 1e-12:
            share = 1.0 - second * sdot * sdot / a  # what the centripetal term leaves, >= 1/2
            sddot = min(sddot, share * a / first)
            sdddot = min(sdddot, share * j / first)
    return Limits(sdot, min(sddot, 1e6), min(sdddot, 1e8))


class Profile:
    """A jerk-limited, time-optimal time scaling s(t) computed by ruckig.

    :meth:`to_end` runs from any state (s, ds/dt, d2s/dt2) to s = 1 at rest;
    :meth:`brake` from any state to rest as soon as the limits allow (ruckig's
    velocity interface). Ruckig returns the profile as phases of constant jerk;
    they are evaluated here with numpy for many times at once (one ruckig
    ``at_time`` call from Python costs more than a whole tabulation).
    """

    def __init__(self, start: list[float], p: list[float], v: list[float], a: list[float], j: list[float],
                 end: float | None) -> None:
        # Plain lists for :meth:`at` (one time: float arithmetic beats a dozen numpy calls on
        # one-element arrays), one (7, phases) array for :meth:`at_many`.
        self._starts, self._phases = start, list(zip(p, v, a, j, strict=True))
        self._start = np.array(start)
        # p, v, a, j and the factors of the Horner forms below, a / 2, j / 6 and j / 2 (computed per
        # phase instead of per time: the same products), gathered at once for many times.
        self._coefficients = np.array((p, v, a, j, [0.5 * x for x in a], [x / 6.0 for x in j], [0.5 * x for x in j]))
        self._length = self._start[1:] - self._start[:-1]  # each phase's duration (np.diff's subtraction)
        self.duration = float(start[-1])
        self._end = end  # exact final s (to_end: 1.0); None: wherever the brake ends

    @classmethod
    def to_end(cls, s0: float, v0: float, a0: float, limits: Limits) -> Profile:
        return cls._calculate(s0, v0, a0, limits, ControlInterface.Position)

    @classmethod
    def brake(cls, s0: float, v0: float, a0: float, limits: Limits) -> Profile:
        return cls._calculate(s0, v0, a0, limits, ControlInterface.Velocity)

    @classmethod
    def _calculate(cls, s0: float, v0: float, a0: float, limits: Limits, interface: ControlInterface) -> Profile:
        inp = InputParameter(1)
        inp.control_interface = interface
        inp.current_position, inp.current_velocity, inp.current_acceleration = [s0], [v0], [a0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
        inp.max_velocity = [limits.velocity]
        inp.max_acceleration = [limits.acceleration]
        inp.max_jerk = [limits.jerk]
        trajectory = Trajectory(1)
        try:
            result = Ruckig(1).calculate(inp, trajectory)  # offline: no control cycle of its own (3 us to make)
        except (RuckigError, RuntimeError) as e:  # ruckig raises on invalid input
            raise ProfileError(f"ruckig: {str(e).strip()}") from e
        if result not in (Result.Working, Result.Finished):
            raise ProfileError(f"ruckig could not compute the profile ({result.name}) from s = {s0:.4f}, "
                               f"ds/dt = {v0:.4g}, d2s/dt2 = {a0:.4g} within ds/dt <= {limits.velocity:.4g}, "
                               f"d2s/dt2 <= {limits.acceleration:.4g}, d3s/dt3 <= {limits.jerk:.4g}")
        if not trajectory.duration <= MAX_DURATION:
            raise ProfileError(f"the profile would take {trajectory.duration:.4g} s (at most {MAX_DURATION:g} s) "
                               f"within ds/dt <= {limits.velocity:.4g}, d2s/dt2 <= {limits.acceleration:.4g}, "
                               f"d3s/dt3 <= {limits.jerk:.4g}")
        return cls._from_phases(trajectory.profiles[0][0], interface is ControlInterface.Position)

    @classmethod
    def _from_phases(cls, profile: Any, to_end: bool) -> Profile:
        # Every attribute read of a ruckig profile converts a whole array: read each once.
        durations, p, v, a, j = list(profile.t), profile.p, profile.v, profile.a, profile.j
        brake = profile.brake
        if brake.duration > 0.0:  # the state was beyond a limit: ruckig brakes to within it first
            bt = brake.t
            keep = [k for k in range(2) if bt[k] > 0.0]
            bp, bv, ba, bj = brake.p, brake.v, brake.a, brake.j
            durations = [bt[k] for k in keep] + durations
            p, v = [bp[k] for k in keep] + list(p[:7]), [bv[k] for k in keep] + list(v[:7])
            a, j = [ba[k] for k in keep] + list(a[:7]), [bj[k] for k in keep] + list(j)
        else:
            p, v, a, j = list(p[:7]), list(v[:7]), list(a[:7]), list(j)
        start = [0.0, *itertools.accumulate(durations)]  # np.cumsum's sums, in the same order
        end = 1.0 if to_end else float(profile.p[7])
        return cls(start, p, v, a, j, end)

    def at_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """s, ds/dt and d2s/dt2 at the times ``t`` (before 0: the start; after the end: the end, at rest)."""
        # np.minimum/np.maximum rather than np.clip: its Python wrapper costs more than the work here.
        start = self._start
        k = start.searchsorted(t, "right")
        k -= 1
        np.minimum(k, len(self._phases) - 1, out=k)
        np.maximum(k, 0, out=k)
        dt = t - start[k]
        np.maximum(dt, 0.0, out=dt)
        np.minimum(dt, self._length[k], out=dt)
        p, v, a, j, half_a, sixth_j, half_j = self._coefficients[:, k]  # one gather for all
        s = p + dt * (v + dt * (half_a + dt * sixth_j))
        sdot = v + dt * (a + dt * half_j)
        sddot = a + dt * j
        over = t >= self.duration
        if self._end is not None:
            s = np.minimum(s, self._end)
            s[over] = self._end
        sdot[over], sddot[over] = 0.0, 0.0
        return s, sdot, sddot

    def at(self, t: float) -> tuple[float, float, float]:
        """:meth:`at_many` for one time, with the same arithmetic on floats."""
        starts, phases = self._starts, self._phases
        k = min(max(bisect.bisect_right(starts, t) - 1, 0), len(phases) - 1)  # searchsorted "right"
        begin = starts[k]
        dt = min(max(t - begin, 0.0), starts[k + 1] - begin)
        p, v, a, j = phases[k]
        if t >= self.duration:
            return (self._end if self._end is not None else p + dt * (v + dt * (0.5 * a + dt * (j / 6.0))),
                    0.0, 0.0)
        s = p + dt * (v + dt * (0.5 * a + dt * (j / 6.0)))
        if self._end is not None:
            s = min(s, self._end)
        return s, v + dt * (a + dt * (0.5 * j)), a + dt * j
