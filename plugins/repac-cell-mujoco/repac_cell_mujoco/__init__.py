"""repac-cell-mujoco: the example LEGO cell simulated in MuJoCo, as a repac robot.

``MujocoCell`` implements :class:`repac_core.robot.Robot`; the plugin module
registers it as the robot ``mujoco_cell``.

MuJoCo and dm_control are imported on first use of ``MujocoCell``, ``create`` or the grasp
helpers, and the cell data reader (YAML) on first use of ``CellData`` or ``load_cell_data``, so
that registering the plugin at every ``repac`` start stays cheap.
"""

from __future__ import annotations

from typing import Any

from .errors import RobotError

__all__ = ["MujocoCell", "create", "CellData", "load_cell_data", "RobotError", "grasp_pose", "place_pose"]


def __getattr__(name: str) -> Any:
    if name in ("MujocoCell", "create"):
        from . import cell

        return getattr(cell, name)
    if name in ("CellData", "load_cell_data"):
        from . import data

        return getattr(data, name)
    if name in ("grasp_pose", "place_pose"):
        from . import grasp

        return getattr(grasp, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
