"""Mirror the cell in meshcat: live in a browser or notebook, or as a static HTML replay.

The meshcat server is started on 127.0.0.1 only (meshcat 0.3.2 listens on every
address by default). ``static_html`` returns a self-contained page (no network)
with the recorded animation. :class:`FrameClock` says when a control cycle should
draw a frame and keeps a live view at its pace (the demo's ``--view`` and the
dashboard use the same one).
"""

from __future__ import annotations

import subprocess
import sys
import time
from typing import Any

import mujoco
import numpy as np

_LOCAL_SERVER = (
    "import tornado.web as w\n"
    "listen = w.Application.listen\n"
    "w.Application.listen = lambda self, port, address='', **kw: listen(self, port, address='127.0.0.1', **kw)\n"
    "import meshcat.servers.zmqserver as z\n"
    "z.main()\n"
)


class FrameClock:
    """Frames every ``1 / fps`` simulated seconds, paced to ``pace`` x real time (0: unpaced).

    A run that falls behind by more than half a second (a hold, a pause between
    tasks) is paced from there on rather than hurried; simulated time going
    back (``cell.reset()``) starts the clock again.
    """

    def __init__(self, fps: float, pace: float, now: float) -> None:
        self.period, self.pace = 1.0 / fps, pace
        self.restart(now)

    def restart(self, now: float) -> None:
        """Count frames and pace from simulated time ``now`` and this wall-clock instant on."""
        self._next = self._last = now
        self._sim0, self._wall0 = now, time.perf_counter()

    def due(self, now: float) -> bool:
        """Whether a frame is due at simulated time ``now`` (call once per control cycle)."""
        if now < self._last:
            self.restart(now)
        self._last = now
        if now + 1e-9 < self._next:
            return False
        self._next = max(self._next + self.period, now)
        return True

    def keep_pace(self, now: float) -> None:
        """Sleep while the simulation is ahead of ``pace`` x real time."""
        if self.pace <= 0:
            return
        ahead = (now - self._sim0) / self.pace - (time.perf_counter() - self._wall0)
        if ahead > 0:
            time.sleep(ahead)
        elif ahead < -0.5:
            self._sim0, self._wall0 = now, time.perf_counter()


class LocalServer:
    """A meshcat server subprocess bound to 127.0.0.1; ``close()`` ends it."""

    def __init__(self) -> None:
        self.process = subprocess.Popen([sys.executable, "-u", "-c", _LOCAL_SERVER],
                                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.zmq_url = self.web_url = ""
        assert self.process.stdout is not None
        for line in self.process.stdout:
            if line.startswith("zmq_url="):
                self.zmq_url = line.split("=", 1)[1].strip()
            elif line.startswith("web_url="):
                self.web_url = line.split("=", 1)[1].strip()
                break
        if not self.zmq_url:
            self.close()
            raise RuntimeError("the meshcat server did not start")

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            self.process.wait(timeout=5)
        if self.process.stdout is not None:
            self.process.stdout.close()


def _colour(rgba: np.ndarray) -> tuple[int, float]:
    r, g, b = (int(round(255 * float(c))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b, float(rgba[3])


def _transform(pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = np.asarray(mat).reshape(3, 3)
    t[:3, 3] = pos
    return t


class MeshcatMirror:
    """Geometry of every visible geom under ``/cell/<body>``; ``update()`` moves bodies."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, visualizer: Any = None) -> None:
        import meshcat

        self.model, self.data = model, data
        self.server: LocalServer | None = None
        if visualizer is None:
            self.server = LocalServer()
            # Build the window by hand: meshcat's own constructor opens a first
            # socket, asks for the URL and drops that socket unclosed.
            window = meshcat.visualizer.ViewerWindow.__new__(meshcat.visualizer.ViewerWindow)
            window.server_proc, window.zmq_url, window.web_url = None, self.server.zmq_url, self.server.web_url
            window.connect_zmq()
            visualizer = meshcat.Visualizer(window=window)
        self.vis = visualizer
        self._moving: list[int] = []
        self._animation: Any = None
        self._frame = 0
        self._build()
        self.update()

    def _build(self) -> None:
        import meshcat.geometry as mg
        import meshcat.transformations as tf

        m = self.model
        self.vis["cell"].delete()
        for gid in range(m.ngeom):
            rgba = m.geom_rgba[gid]
            if rgba[3] <= 0.0:
                continue
            body = int(m.geom_bodyid[gid])
            colour, opacity = _colour(rgba)
            material = mg.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1.0)
            size, kind = m.geom_size[gid], m.geom_type[gid]
            local = _transform(m.geom_pos[gid], _quat_mat(m.geom_quat[gid]))
            path = self.vis["cell"][self._body_path(body)][f"g{gid}"]
            shapes: list[tuple[Any, np.ndarray]] = []
            along_z = tf.rotation_matrix(np.pi / 2, [1, 0, 0])  # meshcat cylinders run along y
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                shapes.append((mg.Box(2 * size), np.eye(4)))
            elif kind == mujoco.mjtGeom.mjGEOM_PLANE:
                shapes.append((mg.Box([2 * size[0], 2 * size[1], 0.001]), np.eye(4)))
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                shapes.append((mg.Sphere(size[0]), np.eye(4)))
            elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
                shapes.append((mg.Cylinder(2 * size[1], size[0]), along_z))
            elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                shapes.append((mg.Cylinder(2 * size[1], size[0]), along_z))
                for end in (-1, 1):
                    shapes.append((mg.Sphere(size[0]), tf.translation_matrix([0, 0, end * size[1]])))
            else:
                continue
            for i, (shape, offset) in enumerate(shapes):
                path[str(i)].set_object(shape, material)
                path[str(i)].set_transform(local @ offset)
            if body != 0 and body not in self._moving:
                self._moving.append(body)

    def _body_path(self, body: int) -> str:
        return self.model.body(body).name or f"body{body}"

    def update(self) -> None:
        """Move every body to its pose in ``data`` (live view)."""
        for body in self._moving:
            self.vis["cell"][self._body_path(body)].set_transform(
                _transform(self.data.xpos[body], self.data.xmat[body]))

    @property
    def frames(self) -> int:
        """Frames recorded for the replay so far."""
        return self._frame

    def body_names(self) -> list[str]:
        """The names of the bodies that move (each a node ``/cell/<name>`` of the scene)."""
        return [self._body_path(body) for body in self._moving]

    def show_body(self, name: str, pose: Any = None) -> None:
        """Draw body ``name`` at ``pose`` (x, y, z, qw, qx, qy, qz), or where ``data`` has it (None):
        a replay of recorded poses; the next :meth:`update` draws the simulation again."""
        if pose is None:
            body = self.model.body(name).id
            transform = _transform(self.data.xpos[body], self.data.xmat[body])
        else:
            transform = _transform(np.asarray(pose[:3], dtype=float), _quat_mat(np.asarray(pose[3:7], dtype=float)))
        self.vis["cell"][name].set_transform(transform)

    def record(self, fps: int = 25) -> None:
        """Add the current poses as the next frame of the replay animation."""
        import meshcat.animation as ma

        if self._animation is None:
            self._animation = ma.Animation(default_framerate=fps)
        with self._animation.at_frame(self.vis, self._frame) as frame:
            for body in self._moving:
                frame["cell"][self._body_path(body)].set_transform(
                    _transform(self.data.xpos[body], self.data.xmat[body]))
        self._frame += 1

    def static_html(self) -> str:
        """A self-contained HTML page of the scene with the recorded replay."""
        if self._animation is not None:
            self.vis.set_animation(self._animation, play=False)
        return self.vis.static_html()

    def close(self) -> None:
        """Close the connection and end the server this mirror started."""
        socket = getattr(getattr(self.vis, "window", None), "zmq_socket", None)
        if socket is not None:
            socket.close(linger=0)
        if self.server is not None:
            self.server.close()
            self.server = None


def _quat_mat(quat: np.ndarray) -> np.ndarray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out.reshape(3, 3)
