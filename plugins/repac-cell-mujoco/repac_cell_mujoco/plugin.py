"""repac hook implementations of the cell plugin (entry point ``cell_mujoco``): the robot, nothing else.

MuJoCo is imported only when a cell is built, so loading the plugin stays cheap.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from repac_core import hookimpl

ROBOT_NAME = "mujoco_cell"

#: What the cell can do (its ``RobotInfo.capabilities``), known before it is built: the
#: marketplace checks skills against the factory's copy.
CAPABILITIES = frozenset({"joint_motion", "cartesian_motion", "gripper", "rgbd_camera"})


def _factory(config: dict[str, Any]) -> Any:
    from .cell import MujocoCell

    return MujocoCell(config)


_factory.capabilities = CAPABILITIES
#: The keys of ``[robot]`` besides ``name`` (``repac.toml``); the core refuses any other.
_factory.keys = ("data_dir", "layout", "seed")


@hookimpl
def repac_register_robots(register: Callable[[str, Callable[[dict[str, Any]], Any]], None]) -> None:
    """Register the simulated LEGO cell as the robot ``mujoco_cell``."""
    register(ROBOT_NAME, _factory)

