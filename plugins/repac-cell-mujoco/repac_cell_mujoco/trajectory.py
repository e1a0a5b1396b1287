"""Joint paths q(s), s in [0, 1], and time scalings s(t) within speed/acceleration limits.

Every arm motion is a geometric path plus a scalar time scaling. Braking
(decelerate) and resuming only change the time scaling, so the arm never leaves
the path and a resumed motion ends at the very same target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np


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


def scaling_limits(
    path: JointPath | SampledPath,
    speed: np.ndarray,
    accel: np.ndarray,
    sdot_cap: float = math.inf,
) -> tuple[float, float]:
    """Largest ds/dt and d2s/dt2 that keep every joint within ``speed`` and ``accel``.

    Joint acceleration is q' s'' + q'' s'^2; when the path is curved (q'' != 0)
    half of each joint's budget goes to each term.
    """
    # Six joints: plain float arithmetic (the same divisions and roots) beats numpy's overhead.
    d1, d2 = (b.tolist() for b in path.bounds())
    speed, accel = speed.tolist(), accel.tolist()
    curved = any(v > 1e-12 for v in d2)
    share = 0.5 if curved else 1.0
    sdot = min((v / d for v, d in zip(speed, d1, strict=True) if d > 1e-12), default=math.inf)
    sddot = min((share * a / d for a, d in zip(accel, d1, strict=True) if d > 1e-12), default=math.inf)
    if curved:
        sdot = min(sdot, min((math.sqrt(share * a / d) for a, d in zip(accel, d2, strict=True) if d > 1e-12),
                             default=math.inf))
    sdot = min(sdot, sdot_cap)
    if not math.isfinite(sdot):  # zero-length path
        sdot = sddot = 1.0
    return sdot, min(sddot, 1e6)


@dataclass(frozen=True)
class Trapezoid:
    """From ``s0`` at rest to s = 1 at rest: accelerate, cruise, brake."""

    s0: float
    vmax: float
    amax: float

    @cached_property
    def _shape(self) -> tuple[float, float, float]:
        d = max(0.0, 1.0 - self.s0)
        t_acc = self.vmax / self.amax
        if self.amax * t_acc * t_acc > d:  # never reaches vmax: triangle
            t_acc = math.sqrt(d / self.amax)
        vpeak = self.amax * t_acc
        t_flat = (d - self.amax * t_acc * t_acc) / vpeak if vpeak > 0 else 0.0
        return t_acc, max(0.0, t_flat), vpeak

    @cached_property
    def duration(self) -> float:
        t_acc, t_flat, _ = self._shape
        return 2 * t_acc + t_flat

    def at(self, t: float) -> tuple[float, float]:
        """s and ds/dt at time ``t`` after the start."""
        t_acc, t_flat, vpeak = self._shape
        a = self.amax
        if t <= 0.0:
            return self.s0, 0.0
        if t < t_acc:
            return self.s0 + 0.5 * a * t * t, a * t
        s_acc = 0.5 * a * t_acc * t_acc
        if t < t_acc + t_flat:
            return self.s0 + s_acc + vpeak * (t - t_acc), vpeak
        tb = t - t_acc - t_flat
        if tb < t_acc:
            return self.s0 + s_acc + vpeak * t_flat + vpeak * tb - 0.5 * a * tb * tb, vpeak - a * tb
        return 1.0, 0.0

    def at_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`at` for ascending times ``t``: the same branches and arithmetic, phase by phase."""
        t_acc, t_flat, vpeak = self._shape
        a, s0 = self.amax, self.s0
        s_acc = 0.5 * a * t_acc * t_acc
        tb = t - t_acc - t_flat
        # Ascending t: each branch of ``at`` covers one contiguous run of the times.
        rest = int(t.searchsorted(0.0, "right"))
        accel = max(rest, int(t.searchsorted(t_acc)))
        cruise = max(accel, int(t.searchsorted(t_acc + t_flat)))
        brake = max(cruise, int(tb.searchsorted(t_acc)))
        s, sdot = np.empty_like(t), np.empty_like(t)
        s[:rest], sdot[:rest] = s0, 0.0
        x = t[rest:accel]
        s[rest:accel], sdot[rest:accel] = s0 + 0.5 * a * x * x, a * x
        x = t[accel:cruise]
        s[accel:cruise], sdot[accel:cruise] = s0 + s_acc + vpeak * (x - t_acc), vpeak
        x = tb[cruise:brake]
        s[cruise:brake] = s0 + s_acc + vpeak * t_flat + vpeak * x - 0.5 * a * x * x
        sdot[cruise:brake] = vpeak - a * x
        s[brake:], sdot[brake:] = 1.0, 0.0
        return s, sdot


@dataclass(frozen=True)
class Brake:
    """From ``s0`` moving at ``v0`` to rest with deceleration ``amax``."""

    s0: float
    v0: float
    amax: float

    @property
    def duration(self) -> float:
        return self.v0 / self.amax

    def at(self, t: float) -> tuple[float, float]:
        t = min(max(t, 0.0), self.duration)
        return min(1.0, self.s0 + self.v0 * t - 0.5 * self.amax * t * t), self.v0 - self.amax * t
