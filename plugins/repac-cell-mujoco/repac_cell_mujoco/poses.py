"""Small pose helpers. A pose is ``(x, y, z, qw, qx, qy, qz)`` in the world frame."""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

Pose = tuple[float, float, float, float, float, float, float]


def norm(v: np.ndarray) -> float:
    """``np.linalg.norm`` of a float vector (the same sqrt(v . v)), without its Python-level dispatch:
    the planner calls it cold, between physics steps, where that dispatch costs more than the maths."""
    return math.sqrt(float(v.dot(v)))


def make_pose(position: Sequence[float], quat: Sequence[float]) -> Pose:
    """Pose from a position and a (w, x, y, z) quaternion, normalised."""
    q = np.asarray(quat, dtype=float)
    q = q / norm(q)
    # tolist: the same Python floats as float() of each element, in one call per array
    return (*np.asarray(position, dtype=float).tolist(), *q.tolist())  # type: ignore[return-value]


def split(pose: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Position and normalised quaternion of ``pose`` as arrays."""
    arr = np.asarray(pose, dtype=float)
    if arr.shape != (7,) or not np.isfinite(arr).all():
        raise ValueError(f"a pose is 7 finite numbers (x, y, z, qw, qx, qy, qz), got {pose!r}")
    length = norm(arr[3:])
    if length < 1e-9:
        raise ValueError(f"pose quaternion is zero: {pose!r}")
    return arr[:3].copy(), arr[3:] / length


def quat_from_mat(mat: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(mat, dtype=float).reshape(9))
    return q


def mat_from_quat(quat: Sequence[float]) -> np.ndarray:
    m = np.empty(9)
    mujoco.mju_quat2Mat(m, np.asarray(quat, dtype=float))
    return m.reshape(3, 3)


def quat_mul(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mulQuat(q, np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return q


def quat_from_axis_angle(axis: Sequence[float], angle: float) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_axisAngle2Quat(q, np.asarray(axis, dtype=float), angle)
    return q


def yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def rotation_error(target: Sequence[float], current: Sequence[float]) -> np.ndarray:
    """World-frame rotation vector taking ``current`` to ``target`` (both quaternions)."""
    local = np.empty(3)
    mujoco.mju_subQuat(local, np.asarray(target, dtype=float), np.asarray(current, dtype=float))
    return mat_from_quat(current) @ local


def angle_between(a: Sequence[float], b: Sequence[float]) -> float:
    """Smallest rotation angle (rad) between two orientations."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    dot = abs(float(np.dot(a / norm(a), b / norm(b))))
    return 2.0 * math.acos(min(1.0, dot))


def slerp(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """Spherical interpolation from quaternion ``a`` (t=0) to ``b`` (t=1), short way."""
    if np.dot(a, b) < 0.0:
        b = -b
    dot = min(1.0, float(np.dot(a, b)))
    theta = math.acos(dot)
    if theta < 1e-9:
        return a.copy()
    q = (math.sin((1 - t) * theta) * a + math.sin(t * theta) * b) / math.sin(theta)
    return q / norm(q)


def yaw_of(quat: Sequence[float]) -> float:
    """Heading (rad) of the frame's x axis projected on the world xy plane."""
    m = mat_from_quat(quat)
    return math.atan2(m[1, 0], m[0, 0])
