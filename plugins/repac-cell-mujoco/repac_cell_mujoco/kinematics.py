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

from .poses import quat_from_mat, rotation_error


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
        self._qadr = np.array([model.jnt_qposadr[i] for i in ids])
        self._dadr = np.array([model.jnt_dofadr[i] for i in ids])
        self._site = model.site(site_name).id
        self.lower = np.array([model.jnt_range[i][0] for i in ids])
        self.upper = np.array([model.jnt_range[i][1] for i in ids])
        self.position_tolerance = position_tolerance
        self.rotation_tolerance = rotation_tolerance
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))

    def within_limits(self, q: Sequence[float], slack: float = 1e-9) -> bool:
        q = np.asarray(q)
        return bool(np.all(q >= self.lower - slack) and np.all(q <= self.upper + slack))

    def _set(self, q: np.ndarray) -> None:
        self._data.qpos[self._qadr] = q
        mujoco.mj_kinematics(self._model, self._data)

    def fk(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """TCP position and (w, x, y, z) quaternion for joint vector ``q``."""
        self._set(np.asarray(q, dtype=float))
        return self._data.site_xpos[self._site].copy(), quat_from_mat(self._data.site_xmat[self._site])

    def jacobian(self, q: Sequence[float]) -> np.ndarray:
        """6 x 6 TCP Jacobian (linear rows, then angular rows) at ``q``."""
        self._set(np.asarray(q, dtype=float))
        return self._jacobian_here()

    def _jacobian_here(self) -> np.ndarray:
        """The Jacobian at the joint vector last set (kinematics already computed)."""
        mujoco.mj_comPos(self._model, self._data)
        mujoco.mj_jacSite(self._model, self._data, self._jacp, self._jacr, self._site)
        return np.vstack([self._jacp[:, self._dadr], self._jacr[:, self._dadr]])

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
        q = np.clip(np.asarray(seed, dtype=float), self.lower, self.upper)
        eye = np.eye(6)
        perr = rerr = math.inf
        for it in range(max_iterations):
            pos, cur = self.fk(q)
            ep = position - pos
            er = rotation_error(quat, cur)
            perr, rerr = float(np.linalg.norm(ep)), float(np.linalg.norm(er))
            if perr < self.position_tolerance and rerr < self.rotation_tolerance:
                return IKResult(q, True, perr, rerr, it)
            jac = self._jacobian_here()  # fk() just computed the kinematics at q
            err = np.concatenate([ep, er])
            # Damping grows with the error: big steps far away, Gauss-Newton close.
            lam2 = damping**2 * (1.0 + 100.0 * float(err @ err))
            dq = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * eye, err)
            biggest = float(np.max(np.abs(dq)))
            if biggest > max_step:
                dq *= max_step / biggest
            q = np.clip(q + dq, self.lower, self.upper)
        return IKResult(q, False, perr, rerr, max_iterations)
