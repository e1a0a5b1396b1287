"""Pick-and-place from the Robot calls alone, for tests and benchmarks.

This is what a pick and a place skill do, written straight against the cell so
the cell can be measured without the framework. It aims at the brick's true pose
(ground truth); a real application gets that pose from the blackboard or the
camera.
"""

from __future__ import annotations

import math

import numpy as np

from .cell import MujocoCell
from .grasp import above, grasp_pose, place_pose
from .poses import Pose, angle_between, quat_mul, split, yaw_quat

APPROACH = 0.05  # m above grasp and place poses
CARRY_SPEED = 0.5  # m/s for the joint-interpolated transfer


class RoutineError(RuntimeError):
    """A motion of the routine failed; the message says which and why."""


def run_ok(cell: MujocoCell, motion) -> None:
    """Step ``motion`` to its end; raise RoutineError if it reports an error."""
    cell.run(motion)
    if motion.error is not None:
        raise RoutineError(motion.error)


def pick(cell: MujocoCell, name: str, force: float = 20.0, speed: float = CARRY_SPEED) -> Pose:
    """Grasp brick ``name`` at its true pose and lift it; returns the grasp pose."""
    half = cell.data.brick_types[cell.bricks[name].brick_type].half_size
    pad = cell.data.cell["gripper"]["pad"]["half_height"]
    grasp = grasp_pose(cell.brick_pose(name), half, pad, cell.tcp_pose())
    run_ok(cell, cell.grip(cell.data.brick_types[cell.bricks[name].brick_type].grip_opening, force))
    run_ok(cell, cell.move_to_pose(above(grasp, APPROACH), speed))
    run_ok(cell, cell.move_linear(grasp, 0.1))
    run_ok(cell, cell.grip(0.0, force))
    if cell.held_object() != name:
        raise RoutineError(f"grasped {cell.held_object()!r} instead of {name!r}")
    run_ok(cell, cell.move_linear(above(grasp, APPROACH), 0.2))
    return grasp


def place(cell: MujocoCell, name: str, target: Pose, force: float = 20.0, speed: float = CARRY_SPEED) -> None:
    """Carry the held brick to ``target`` (its centre pose), release and retreat."""
    half = cell.data.brick_types[cell.bricks[name].brick_type].half_size
    pad = cell.data.cell["gripper"]["pad"]["half_height"]
    tcp = place_pose(target, half, pad, cell.tcp_pose())
    run_ok(cell, cell.move_to_pose(above(tcp, APPROACH), speed))
    run_ok(cell, cell.move_linear(tcp, 0.1))
    run_ok(cell, cell.grip(cell.data.brick_types[cell.bricks[name].brick_type].grip_opening, force))
    run_ok(cell, cell.move_linear(above(tcp, APPROACH), 0.2))


def placement_error(cell: MujocoCell, name: str, target: Pose) -> tuple[float, float]:
    """Position error (m) and rotation error (deg) of a brick against ``target``.

    Bricks look the same turned by 180 degrees about z (a 2x2 also by 90), so
    the rotation error is the smallest over those turns.
    """
    pos, quat = split(cell.brick_pose(name))
    tpos, tquat = split(target)
    half = cell.data.brick_types[cell.bricks[name].brick_type].half_size
    turns = 4 if abs(half[0] - half[1]) < 1e-6 else 2
    angle = min(
        angle_between(quat, quat_mul(tquat, yaw_quat(2 * math.pi * k / turns))) for k in range(turns)
    )
    return float(np.linalg.norm(pos - tpos)), math.degrees(angle)
