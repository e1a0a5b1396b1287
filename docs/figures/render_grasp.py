"""Render the figure of the composite-skill tutorial: the gripper at the grasp pose of a brick.

Run from the checkout's root and commit the PNG it writes (the site never renders):

    MUJOCO_GL=egl python docs/figures/render_grasp.py

The cell is the real simulated cell; the grasp pose is the one the tutorial computes
(``repac_cell_mujoco.grasp.grasp_pose``), reached with the robot interface.
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from dm_control.mujoco.engine import MovableCamera  # noqa: E402
from PIL import Image, ImageDraw, ImageFont  # noqa: E402
from repac_cell_mujoco.grasp import above, grasp_pose  # noqa: E402

from repac_core import SkillsManager  # noqa: E402

OUT = Path(__file__).with_name("grasp.png")
BRICK = "brick2"
AZIMUTH = 90.0  # degrees: looking along world +y, across the closing direction of the jaws


def _mark(image: Image.Image, matrix: np.ndarray, point, label: str, colour, up: bool = False) -> None:
    """A dot at a world point and its label, projected with the camera's matrix."""
    u, v, w = matrix @ np.array([*point, 1.0])
    x, y = u / w, v / w
    draw = ImageDraw.Draw(image)
    draw.ellipse((x - 4, y - 4, x + 4, y + 4), fill=colour, outline=(0, 0, 0))
    ty = y - 60 if up else y + 50
    draw.line((x, y, x + 60, ty), fill=colour, width=2)
    draw.text((x + 64, ty - 6), label, fill=colour, font=ImageFont.load_default(16))


def main() -> None:
    manager = SkillsManager()
    manager.load()
    cell = manager.make_robot("mujoco_cell", {})
    half = cell.data.brick_types[cell.bricks[BRICK].brick_type].half_size
    brick = cell.brick_pose(BRICK)
    grasp = grasp_pose(brick, half, 0.007, cell.tcp_pose())
    cell.run(cell.grip(0.032, 20.0))
    cell.run(cell.move_to_pose(above(grasp, 0.05), 0.5))
    cell.run(cell.move_linear(grasp, 0.1))
    camera = MovableCamera(cell.physics, height=420, width=640)
    camera.set_pose(lookat=(brick[0], brick[1], brick[2] + 0.01), distance=0.14, azimuth=AZIMUTH, elevation=-30.0)
    image = Image.fromarray(camera.render())
    _mark(image, camera.matrix, brick[:3], "brick centre (brick pose)", (255, 255, 255))
    _mark(image, camera.matrix, grasp[:3], "TCP (grasp pose)", (230, 40, 40), up=True)
    image.save(OUT, optimize=True)
    print(f"wrote {OUT} (brick {BRICK} centre at z = {brick[2]:.4f} m, TCP at z = {grasp[2]:.4f} m)")


if __name__ == "__main__":
    main()
