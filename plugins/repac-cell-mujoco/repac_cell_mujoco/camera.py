"""Off-screen RGB-D rendering of the cell's cameras (``MUJOCO_GL=egl`` headless)."""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np
from repac_core.robot import CameraFrame

from .poses import make_pose, quat_from_mat

# Optical frame (x right, y down, z forward) from MuJoCo's camera frame (x right,
# y up, looking along -z).
_OPTICAL = np.diag([1.0, -1.0, -1.0])


class Cameras:
    """One renderer shared by the model's cameras; created on first use.

    Any thread may capture: the renderer's GL context is made current on the
    capturing thread for the capture only and released afterwards (an EGL
    context can be current on one thread at a time, so leaving it bound to the
    first thread that rendered made every other thread fail with ``EGLError``).
    Captures are serialised by a lock.
    """

    def __init__(self, model: mujoco.MjModel, spec: dict[str, Any]) -> None:
        self._model = model
        self.width, self.height = spec["resolution"]
        self.names = tuple(model.camera(i).name for i in range(model.ncam))
        self._renderer: Any = None
        self._lock = threading.Lock()

    def _ensure(self) -> Any:
        if self._renderer is None:
            renderer = mujoco.Renderer(self._model, self.height, self.width)
            _release_current(renderer)  # the constructor left its context current on this thread
            flags = renderer.scene.flags
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                         mujoco.mjtRndFlag.mjRND_SKYBOX):
                flags[flag] = False
            self._renderer = renderer
        return self._renderer

    def intrinsics(self, name: str) -> tuple[float, float, float, float]:
        fovy = math.radians(float(self._model.cam_fovy[self._model.camera(name).id]))
        f = (self.height / 2) / math.tan(fovy / 2)
        return f, f, (self.width - 1) / 2, (self.height - 1) / 2

    def capture(self, name: str, data: mujoco.MjData) -> CameraFrame:
        with self._lock:
            renderer = self._ensure()
            with _current(renderer):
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
        with self._lock:
            if self._renderer is not None:
                self._renderer.close()  # makes the context current on this thread to free it
                self._renderer = None


@contextlib.contextmanager
def _current(renderer: Any) -> Iterator[None]:
    """The renderer's GL context current on this thread while inside, released after."""
    context = getattr(renderer, "_gl_context", None)  # mujoco.Renderer keeps it there (mujoco 3 and 4)
    as_current = getattr(context, "as_current", None)
    if as_current is None:  # no GL context object (or a backend without as_current): nothing to do
        yield
        return
    with as_current():
        yield


def _release_current(renderer: Any) -> None:
    """Unbind whatever context this thread has current (EGL only; other backends are left as they are)."""
    context = getattr(renderer, "_gl_context", None)
    if context is None or not any(c.__module__ == "mujoco.egl" for c in type(context).__mro__):
        return
    from mujoco import egl

    egl.EGL.eglMakeCurrent(egl.EGL_DISPLAY, egl.EGL.EGL_NO_SURFACE, egl.EGL.EGL_NO_SURFACE, egl.EGL.EGL_NO_CONTEXT)
