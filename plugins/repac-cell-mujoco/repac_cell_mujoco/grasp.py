"""Top-down grasp and place poses for bricks (helpers for skills, tests, benchmarks).

The TCP frame: z points out of the gripper (down when grasping), x is the
closing direction of the fingers. A brick is squeezed across its short side
(its y axis); a square brick may be squeezed either way. Of the equivalent
headings the one nearest the reference TCP's heading is chosen, so the wrist
does not spin needlessly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .poses import Pose, make_pose, quat_from_mat, split, yaw_of

PAD_CLEARANCE = 0.002
"""Gap (m) left between the pads' lower edge and the surface the brick rests on."""


def _tool_quat(closing_heading: float) -> np.ndarray:
    x = np.array([math.cos(closing_heading), math.sin(closing_heading), 0.0])
    z = np.array([0.0, 0.0, -1.0])
    y = np.cross(z, x)
    return quat_from_mat(np.column_stack([x, y, z]))


def grasp_pose(
    brick_pose: Sequence[float],
    half_size: Sequence[float],
    pad_half_height: float = 0.007,
    reference: Sequence[float] | None = None,
) -> Pose:
    """TCP pose that grasps a brick resting at ``brick_pose`` from above.

    ``half_size`` is the brick's box half sizes; ``reference`` a TCP pose whose
    heading is kept as far as the brick's symmetry allows.
    """
    position, quat = split(brick_pose)
    brick_yaw = yaw_of(quat)
    square = abs(half_size[0] - half_size[1]) < 1e-6
    options = [brick_yaw + math.pi / 2 + k * (math.pi / 2 if square else math.pi) for k in range(4 if square else 2)]
    ref = yaw_of(split(reference)[1]) if reference is not None else math.pi
    heading = min(options, key=lambda a: abs(math.remainder(a - ref, 2 * math.pi)))
    z = position[2] - half_size[2] + PAD_CLEARANCE + pad_half_height
    return make_pose((position[0], position[1], z), _tool_quat(heading))


def place_pose(
    target_pose: Sequence[float],
    half_size: Sequence[float],
    pad_half_height: float = 0.007,
    reference: Sequence[float] | None = None,
    clearance: float = 0.0003,
) -> Pose:
    """TCP pose that holds a grasped brick ``clearance`` above its target pose."""
    pose = grasp_pose(target_pose, half_size, pad_half_height, reference)
    return (*pose[:2], pose[2] + clearance, *pose[3:])  # type: ignore[return-value]


def above(pose: Sequence[float], height: float) -> Pose:
    """``pose`` lifted by ``height`` (m) along world z."""
    return (pose[0], pose[1], pose[2] + height, *pose[3:])  # type: ignore[return-value]
