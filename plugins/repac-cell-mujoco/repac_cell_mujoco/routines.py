"""Pick-and-place built from the cell's motions, as a skill would do it."""

from __future__ import annotations

import math

import numpy as np

from repac_cell_mujoco import MujocoCell
from repac_cell_mujoco.grasp import above, grasp_pose, place_pose
from repac_cell_mujoco.poses import Pose, angle_between, split

APPROACH = 0.05  # m above grasp and place poses
CARRY_SPEED = 0.5  # m/s for the joint-interpolated transfer


def run_ok(cell: MujocoCell, motion) -> None:
    cell.run(motion)
    assert motion.error is None, motion.error


def pick(cell: MujocoCell, name: str, force: float = 20.0) -> Pose:
    """Grasp brick ``name`` at its true pose and lift it; returns the grasp pose."""
    half = cell.data.brick_types[cell.bricks[name].brick_type].half_size
    pad = cell.data.cell["gripper"]["pad"]["half_height"]
    grasp = grasp_pose(cell.brick_pose(name), half, pad, cell.tcp_pose())
    run_ok(cell, cell.grip(2 * half[1] + 0.016, force))
    run_ok(cell, cell.move_to_pose(above(grasp, APPROACH), CARRY_SPEED))
    run_ok(cell, cell.move_linear(grasp, 0.1))
    run_ok(cell, cell.grip(0.0, force))
    assert cell.held_object() == name
    run_ok(cell, cell.move_linear(above(grasp, APPROACH), 0.2))
    return grasp


def place(cell: MujocoCell, name: str, target: Pose, force: float = 20.0) -> None:
    """Carry the held brick to ``target`` (its centre pose), release and retreat."""
    half = cell.data.brick_types[cell.bricks[name].brick_type].half_size
    pad = cell.data.cell["gripper"]["pad"]["half_height"]
    tcp = place_pose(target, half, pad, cell.tcp_pose())
    run_ok(cell, cell.move_to_pose(above(tcp, APPROACH), CARRY_SPEED))
    run_ok(cell, cell.move_linear(tcp, 0.1))
    run_ok(cell, cell.grip(2 * half[1] + 0.016, force))
    run_ok(cell, cell.move_linear(above(tcp, APPROACH), 0.2))


def placement_error(cell: MujocoCell, name: str, target: Pose) -> tuple[float, float]:
    """Position error (m) and rotation error (deg) of a brick against ``target``."""
    pos, quat = split(cell.brick_pose(name))
    tpos, tquat = split(target)
    return float(np.linalg.norm(pos - tpos)), math.degrees(angle_between(quat, tquat))
