"""The simulated cell in the notebook: the live meshcat view, and camera frames.

:class:`CellView` mirrors the cell in meshcat (the cell plugin's ``MeshcatMirror``)
and moves the mirrored bodies from the cell's control cycles (``cell.on_cycle``),
at ``fps`` frames per simulated second, paced to ``pace`` times real time (0: as
fast as the cell runs). A ``cell.reset()`` (simulated time back to 0) restarts
the frame clock and the pacing.

How the scene reaches the browser (``transport``):

- ``"widget"`` (the default): meshcat's commands travel over the Jupyter
  connection itself, to meshcat's viewer inside a widget
  (:mod:`repac_dashboard.meshcat_widget`). No server, no port: it works on a
  remote kernel (JupyterHub, VS Code remote, a container) as on a local one.
- ``"iframe"``: a meshcat server bound to 127.0.0.1 and an IFrame of its page;
  only a browser on the kernel's own machine can show it. The server ends with
  ``close()`` or when the kernel exits.
"""

from __future__ import annotations

import atexit
import html
import threading
from typing import Any

import ipywidgets as W
from repac_core.errors import RepacError

TRANSPORTS = ("widget", "iframe")


class CellView:
    def __init__(self, cell: Any, fps: float = 25.0, pace: float = 1.0, height: int = 420,
                 transport: str = "widget") -> None:
        from repac_cell_mujoco.viewer import FrameClock, MeshcatMirror  # the cell plugin's mirror

        if transport not in TRANSPORTS:
            raise RepacError(f"CellView transport {transport!r}: use one of {', '.join(TRANSPORTS)}")
        self.cell, self.fps, self.transport = cell, fps, transport
        self.window: Any = None
        visualizer = self._widget_visualizer(height) if transport == "widget" else None
        self.mirror = MeshcatMirror(cell.model, cell.mjdata, visualizer=visualizer)
        self._lock = threading.Lock()
        self._clock = FrameClock(fps, pace, cell.time)
        self._previous = getattr(cell, "on_cycle", None)
        cell.on_cycle = self._cycle
        self.frames = 0
        self._aim()
        if transport == "iframe":
            self.widget = W.HTML(self.iframe(height))
        self.widget.add_class("repac-cell-view")
        atexit.register(self.close)

    def _widget_visualizer(self, height: int) -> Any:
        import meshcat

        from .meshcat_widget import MeshcatWidget, WidgetWindow

        self.widget = MeshcatWidget(height=height)
        self.window = WidgetWindow(self.widget)
        return meshcat.Visualizer(window=self.window)

    def _aim(self) -> None:
        """Look at the bricks from above and in front (meshcat's default camera sees the cell from afar)."""
        try:
            import meshcat.transformations as tf
            import numpy as np

            names = self.cell.brick_names()
            target = np.mean([self.cell.brick_pose(n)[:3] for n in names], axis=0) if names else np.zeros(3)
            self.mirror.vis["/Cameras/default"].set_transform(tf.translation_matrix(target))
            # in the camera's own frame y is up: 0.75 m in front (+x), 0.55 m to the side, 0.7 m up
            self.mirror.vis["/Cameras/default/rotated/<object>"].set_property("position", [0.75, 0.7, 0.55])
            self.mirror.vis["/Grid"].set_property("visible", False)
        except Exception:  # noqa: BLE001 - a viewing nicety, never a reason to fail
            pass

    @property
    def url(self) -> str:
        """The meshcat page (``http://127.0.0.1:PORT/static/``); empty with the widget transport."""
        server = self.mirror.server
        return server.web_url if server else ""

    def iframe(self, height: int = 420) -> str:
        return (f"<iframe class='repac-meshcat' src='{html.escape(self.url)}' "
                f"style='width:100%;height:{height}px;border:1px solid #ccc'></iframe>")

    def update(self) -> None:
        """Move the mirror to the cell's current state (after changing the scene by hand)."""
        with self._lock:
            self.mirror.update()
            self.frames += 1

    def show_poses(self, poses: dict[str, Any]) -> list[str]:
        """Draw bodies at given poses (x, y, z, qw, qx, qy, qz; None: where the cell has them), for a
        replay; returns the names moved to a given pose. The next control cycle's frame draws the cell again."""
        with self._lock:
            names = set(self.mirror.body_names())
            moved = []
            for name, pose in poses.items():
                if name in names:
                    self.mirror.show_body(name, pose)
                    moved += [name] if pose is not None else []
            return moved

    @property
    def pace(self) -> float:
        """Multiple of real time the view holds the run to (0: as fast as the cell runs)."""
        return self._clock.pace

    @pace.setter
    def pace(self, value: float) -> None:
        self._clock.pace = value

    def _cycle(self) -> None:
        if self._previous is not None:
            self._previous()
        now = self.cell.time
        if self._clock.due(now):
            self.update()
            self._clock.keep_pace(now)

    def static_html(self) -> str:
        """The scene as a self-contained HTML page (no network)."""
        with self._lock:
            return self.mirror.static_html()

    def close(self) -> None:
        if getattr(self.cell, "on_cycle", None) == self._cycle:
            self.cell.on_cycle = self._previous
        with self._lock:
            if self.mirror.server is not None:
                self.mirror.close()
            if self.window is not None:
                self.window.close()


def show_frame(cell: Any, camera: str = "overhead", ax: Any = None, title: str | None = None) -> Any:
    """Capture a frame and draw its RGB image with matplotlib; returns the frame."""
    import matplotlib.pyplot as plt

    frame = cell.capture(camera)
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    ax.imshow(frame.rgb)
    ax.set_title(title or f"{camera} camera, t = {frame.time:.2f} s simulated")
    ax.axis("off")
    return frame
