"""Off-screen RGB-D rendering of the cell's cameras (``MUJOCO_GL=egl`` headless)."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from repac_core.robot import CameraFrame

from .poses import make_pose, quat_from_mat

# Optical frame (x right, y down, z forward) from MuJoCo's camera frame (x right,
# y up, looking along -z).
_OPTICAL = np.diag([1.0, -1.0, -1.0])


class Cameras:
    """One renderer shared by the model's cameras; created on first use."""

    def __init__(self, model: mujoco.MjModel, spec: dict[str, Any]) -> None:
        self._model = model
        self.width, self.height = spec["resolution"]
        self.names = tuple(model.camera(i).name for i in range(model.ncam))
        self._renderer: Any = None

    def _ensure(self) -> Any:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self._model, self.height, self.width)
            flags = self._renderer.scene.flags
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                         mujoco.mjtRndFlag.mjRND_SKYBOX):
                flags[flag] = False
        return self._renderer

    def intrinsics(self, name: str) -> tuple[float, float, float, float]:
        fovy = math.radians(float(self._model.cam_fovy[self._model.camera(name).id]))
        f = (self.height / 2) / math.tan(fovy / 2)
        return f, f, (self.width - 1) / 2, (self.height - 1) / 2

    def capture(self, name: str, data: mujoco.MjData) -> CameraFrame:
        renderer = self._ensure()
        renderer.update_scene(data, camera=name)
        renderer.disable_depth_rendering()
        rgb = renderer.render().copy()
        renderer.enable_depth_rendering()
        depth = renderer.render().astype(np.float32)
        renderer.disable_depth_rendering()
        cam = self._model.camera(name).id
        rot = data.cam_xmat[cam].reshape(3, 3) @ _OPTICAL
        pose = make_pose(data.cam_xpos[cam], quat_from_mat(rot))
        return CameraFrame(rgb=rgb, depth=depth, intrinsics=self.intrinsics(name),
                           camera_pose=pose, time=float(data.time))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
