"""Top-down grasp geometry for bricks, in plain Python (no simulator, no numpy).

The same geometry as the cell's ``grasp`` module, computed from data the skills
get from the blackboard: the brick's pose and its type's half sizes, the
gripper's pad height. A pose is ``(x, y, z, qw, qx, qy, qz)`` in the world frame.

The TCP frame: z points out of the gripper (down when grasping), x is the
closing direction of the fingers. A brick is squeezed across its short side
(its y axis); a square brick may be squeezed either way. Of the equivalent
headings the one nearest the current TCP heading is chosen, so the wrist does
not turn needlessly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Pose = tuple[float, float, float, float, float, float, float]

PAD_CLEARANCE = 0.002
"""Gap (m) between the pads' lower edge and the surface the brick rests on."""
PLACE_CLEARANCE = 0.0003
"""Height (m) above its target at which a brick is let go."""


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def yaw_of(pose: Sequence[float]) -> float:
    """Heading (rad) of the pose frame's x axis projected on the world xy plane."""
    w, x, y, z = pose[3:7]
    return math.atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))


def tool_pose(position: Sequence[float], heading: float) -> Pose:
    """TCP pointing down (z = -world z) whose closing axis x has ``heading``.

    That frame is a half turn about the horizontal axis at ``heading / 2``.
    """
    return (float(position[0]), float(position[1]), float(position[2]),
            0.0, math.cos(heading / 2), math.sin(heading / 2), 0.0)


def is_square(half_size: Sequence[float]) -> bool:
    return abs(half_size[0] - half_size[1]) < 1e-6


def grasp_heading(brick_yaw: float, half_size: Sequence[float], reference_heading: float) -> float:
    """Closing heading across the brick's short side nearest ``reference_heading``."""
    turn = math.pi / 2 if is_square(half_size) else math.pi
    options = [brick_yaw + math.pi / 2 + k * turn for k in range(4 if is_square(half_size) else 2)]
    return min(options, key=lambda a: abs(math.remainder(a - reference_heading, 2 * math.pi)))


def grasp_pose(brick_pose: Sequence[float], half_size: Sequence[float], pad_half_height: float,
               reference: Sequence[float]) -> Pose:
    """TCP pose that grasps a brick resting at ``brick_pose`` (its centre) from above."""
    heading = grasp_heading(yaw_of(brick_pose), half_size, yaw_of(reference))
    z = brick_pose[2] - half_size[2] + PAD_CLEARANCE + pad_half_height
    return tool_pose((brick_pose[0], brick_pose[1], z), heading)


def place_pose(target_pose: Sequence[float], half_size: Sequence[float], pad_half_height: float,
               reference: Sequence[float]) -> Pose:
    """TCP pose that holds a grasped brick :data:`PLACE_CLEARANCE` above ``target_pose``."""
    pose = grasp_pose(target_pose, half_size, pad_half_height, reference)
    return (*pose[:2], pose[2] + PLACE_CLEARANCE, *pose[3:])  # type: ignore[return-value]


def above(pose: Sequence[float], height: float) -> Pose:
    """``pose`` lifted by ``height`` (m) along world z."""
    return (pose[0], pose[1], pose[2] + height, *pose[3:7])  # type: ignore[return-value]


def centre_on(support: Sequence[float], half_size: Sequence[float]) -> Pose:
    """Pose of the centre of a brick resting on ``support`` (bottom centre and heading)."""
    return (support[0], support[1], support[2] + half_size[2], *support[3:7])  # type: ignore[return-value]


def carried(brick_pose: Sequence[float], tcp_from: Sequence[float], tcp_to: Sequence[float]) -> Pose:
    """Where a held brick is once the TCP moved from ``tcp_from`` to ``tcp_to`` (rigid grasp)."""
    turn = math.remainder(yaw_of(tcp_to) - yaw_of(tcp_from), 2 * math.pi)
    dx, dy = brick_pose[0] - tcp_from[0], brick_pose[1] - tcp_from[1]
    c, s = math.cos(turn), math.sin(turn)
    x = tcp_to[0] + c * dx - s * dy
    y = tcp_to[1] + s * dx + c * dy
    z = brick_pose[2] + tcp_to[2] - tcp_from[2]
    return (x, y, z, *yaw_quat(yaw_of(brick_pose) + turn))
