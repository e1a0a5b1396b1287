"""repac-cell-mujoco: the example LEGO cell simulated in MuJoCo, as a repac robot.

``MujocoCell`` implements :class:`repac_core.robot.Robot`; the plugin module
registers it as the robot ``mujoco_cell``.
"""

from __future__ import annotations

from .cell import MujocoCell, create
from .data import CellData, load_cell_data
from .errors import RobotError
from .grasp import grasp_pose, place_pose

__all__ = ["MujocoCell", "create", "CellData", "load_cell_data", "RobotError", "grasp_pose", "place_pose"]
