"""Forward and inverse kinematics of the arm on the compiled MuJoCo model.

IK is damped least squares (Levenberg-Marquardt style) on MuJoCo's site
Jacobian, run on a private ``MjData`` so the simulation is never touched. Why not
mink: mink solves a velocity-level QP per step and needs a QP solver package; for
a 6-axis arm reaching one exact pose, a Newton iteration on the very model that is
simulated converges to micrometres in a few iterations, has no extra dependency
and keeps the solution continuous when seeded from the previous joint vector.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from .poses import quat_from_mat

try:  # the gufunc np.linalg.solve calls for a vector right-hand side, without its Python checks
    from numpy.linalg._umath_linalg import solve1 as _solve1
except ImportError:  # pragma: no cover - another numpy layout
    _solve1 = None


_clip = getattr(np, "_core", np).umath.clip  # the ufunc np.clip calls, without its Python wrapper


def _solve(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``np.linalg.solve(a, b)`` for a float64 square ``a`` and vector ``b`` (a well-conditioned,
    damped system here), the same LAPACK call at a fraction of the overhead; into ``out`` if given."""
    if _solve1 is None:
        x = np.linalg.solve(a, b)
        if out is None:
            return x
        out[:] = x
        return out
    return _solve1(a, b, signature="dd->d") if out is None else _solve1(a, b, out=out, signature="dd->d")


@dataclass(frozen=True)
class IKResult:
    """Joint vector found, whether it meets the tolerances, and the residuals."""

    q: np.ndarray
    converged: bool
    position_error: float
    rotation_error: float
    iterations: int


class Kinematics:
    """FK/IK for the arm's joints and the TCP site of a compiled model."""

    def __init__(
        self,
        model: mujoco.MjModel,
        joint_names: Sequence[str],
        site_name: str,
        position_tolerance: float = 1e-6,
        rotation_tolerance: float = 1e-5,
    ) -> None:
        self._model = model
        self._data = mujoco.MjData(model)
        ids = [model.joint(n).id for n in joint_names]
        self._qadr = as_slice([model.jnt_qposadr[i] for i in ids])
        self._dadr = as_slice([model.jnt_dofadr[i] for i in ids])
        self._site = model.site(site_name).id
        self.lower = np.array([model.jnt_range[i][0] for i in ids])
        self.upper = np.array([model.jnt_range[i][1] for i in ids])
        self.position_tolerance = position_tolerance
        self.rotation_tolerance = rotation_tolerance
        # Preallocated buffers and views into the private MjData (fixed for its lifetime):
        # mj_jacSite writes the two halves of ``_jac_all``; ``_jac`` is its arm columns.
        self._jac_all = np.zeros((6, model.nv))
        self._jacp, self._jacr = self._jac_all[:3], self._jac_all[3:]
        self._jac = self._jac_all[:, self._dadr] if isinstance(self._dadr, slice) else None
        self._qpos = self._data.qpos
        self._tcp_pos = self._data.site_xpos[self._site]
        self._tcp_mat = self._data.site_xmat[self._site]
        self._cur, self._local, self._err = np.empty(4), np.empty(3), np.empty(6)
        self._system, self._x, self._dq = np.empty((6, 6)), np.empty(6), np.empty(len(ids))
        self._diagonal = self._system.reshape(36)[::7]  # a view of the damped system's diagonal
        self._full_inertia = np.empty((model.nv, model.nv))

    def within_limits(self, q: Sequence[float], slack: float = 1e-9) -> bool:
        q = np.asarray(q)
        return bool((q >= self.lower - slack).all() and (q <= self.upper + slack).all())

    def _set(self, q: np.ndarray) -> None:
        self._qpos[self._qadr] = q
        mujoco.mj_kinematics(self._model, self._data)

    def positions(self, qs: np.ndarray) -> np.ndarray:
        """TCP positions for the joint vectors in the rows of ``qs``."""
        out = np.empty((len(qs), 3))
        model, data, qpos, qadr, tcp = self._model, self._data, self._qpos, self._qadr, self._tcp_pos
        for i, q in enumerate(qs):  # ``_set`` inlined: the planner samples 33 of these per joint-space move
            qpos[qadr] = q
            mujoco.mj_kinematics(model, data)
            out[i] = tcp
        return out

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """The arm's joint-space inertia matrix at ``q`` (armature included), for torque feed-forward."""
        self._set(q)
        m, d, full, dadr = self._model, self._data, self._full_inertia, self._dadr
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_fullM(m, d, full)  # into a buffer made once: the whole model's nv x nv
        return full[dadr, dadr].copy() if isinstance(dadr, slice) else full[dadr][:, dadr]

    def fk(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """TCP position and (w, x, y, z) quaternion for joint vector ``q``."""
        self._set(np.asarray(q, dtype=float))
        return self._tcp_pos.copy(), quat_from_mat(self._tcp_mat)

    def joint_rates(self, q: np.ndarray, twist: np.ndarray, damping: float = 1e-6) -> np.ndarray:
        """Joint velocity giving the TCP ``twist`` (linear, then angular; world frame) at ``q``.

        Damped least squares, so that it stays finite at a singularity.
        """
        self._set(q)
        jac = self._jacobian_here()
        system = jac @ jac.T
        system.ravel()[::7] += damping * damping
        return jac.T @ _solve(system, twist)

    def _jacobian_here(self) -> np.ndarray:
        """The Jacobian at the joint vector last set (kinematics already computed).

        Written into a preallocated buffer: valid until the next call.
        """
        mujoco.mj_comPos(self._model, self._data)
        mujoco.mj_jacSite(self._model, self._data, self._jacp, self._jacr, self._site)
        return self._jac if self._jac is not None else self._jac_all[:, self._dadr]

    def solve(
        self,
        position: np.ndarray,
        quat: np.ndarray,
        seed: Sequence[float],
        max_iterations: int = 100,
        damping: float = 1e-3,
        max_step: float = 0.3,
    ) -> IKResult:
        """Damped least squares from ``seed``, clamped to the joint limits each step."""
        # Lean on purpose (it is the planner's inner loop, run cold between physics steps):
        # buffers and views fetched once, the kinematics and Jacobian calls inlined, slices
        # instead of fancy indexing, math.sqrt instead of linalg.norm, the damping added to
        # the diagonal in place, MuJoCo's quaternion helpers for the rotation error.
        lower, upper = self.lower, self.upper
        q = np.minimum(np.maximum(np.asarray(seed, dtype=float), lower), upper)
        position = np.asarray(position, dtype=float)
        quat = np.asarray(quat, dtype=float)
        ptol, rtol = self.position_tolerance, self.rotation_tolerance
        model, data, qpos, qadr, site = self._model, self._data, self._qpos, self._qadr, self._site
        tcp_pos, tcp_mat, cur, local, err = self._tcp_pos, self._tcp_mat, self._cur, self._local, self._err
        jacp, jacr = self._jacp, self._jacr
        ep, er = err[:3], err[3:]  # the residual is written straight into its halves
        system, diagonal, x, dq = self._system, self._diagonal, self._x, self._dq
        clip, subtract, matmul = _clip, np.subtract, np.matmul
        perr = rerr = math.inf
        for it in range(max_iterations):
            qpos[qadr] = q
            mujoco.mj_kinematics(model, data)
            subtract(position, tcp_pos, out=ep)
            # rotation_error(quat, cur): world-frame rotation vector from the current orientation to quat
            mujoco.mju_mat2Quat(cur, tcp_mat)
            mujoco.mju_subQuat(local, quat, cur)
            mujoco.mju_rotVecQuat(er, local, cur)
            perr, rerr = math.sqrt(float(ep.dot(ep))), math.sqrt(float(er.dot(er)))
            if perr < ptol and rerr < rtol:
                return IKResult(q, True, perr, rerr, it)
            mujoco.mj_comPos(model, data)  # the Jacobian at q (its kinematics were just computed)
            mujoco.mj_jacSite(model, data, jacp, jacr, site)
            jac = self._jac if self._jac is not None else self._jac_all[:, self._dadr]
            # Damping grows with the error: big steps far away, Gauss-Newton close.
            matmul(jac, jac.T, out=system)
            diagonal += damping**2 * (1.0 + 100.0 * float(err @ err))
            matmul(jac.T, _solve(system, err, x), out=dq)
            biggest = max(map(abs, dq.tolist()))
            if biggest > max_step:
                dq *= max_step / biggest
            q = q + dq
            clip(q, lower, upper, out=q)
        return IKResult(q, False, perr, rerr, max_iterations)


def as_slice(indices: Sequence[int]) -> slice | np.ndarray:
    """Evenly spaced indices as a slice (a view: cheaper than fancy indexing every cycle)."""
    idx = [int(i) for i in indices]
    step = idx[1] - idx[0] if len(idx) > 1 else 1
    if step > 0 and idx == list(range(idx[0], idx[-1] + 1, step)):
        return slice(idx[0], idx[-1] + 1, step)
    return np.array(idx)
