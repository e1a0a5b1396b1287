"""The meshcat scene in a Jupyter widget: meshcat's commands over the kernel's own connection.

A meshcat ``Visualizer`` sends its commands (set_object, set_transform, ...) to a
*window*. Its own window sends them to a meshcat server over ZeroMQ, and the
browser fetches them from that server's port: on a remote kernel (JupyterHub,
VS Code remote, a container) the page cannot reach 127.0.0.1 there and the view
stays blank. :class:`WidgetWindow` sends them instead as binary messages of a
:class:`MeshcatWidget` (anywidget), through the comm channel every Jupyter
front-end already has; the widget's JavaScript feeds them to meshcat's own
viewer (``meshcat/viewer/dist/main.min.js`` from the installed meshcat package,
sent with the widget: no CDN, nothing downloaded at run time).

The window keeps the scene (like meshcat's server does) and replays it to every
view that (re)connects, so a reloaded page or a second view of the widget shows
the whole cell. Commands from the robot's thread are coalesced (the latest
transform of a body wins) and sent by one pump thread at most every
``interval`` seconds, so the view moves while a cell blocks the kernel and the
comm is never flooded.
"""

from __future__ import annotations

import base64
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any

import anywidget
import traitlets

_ESM = Path(__file__).with_name("meshcat_widget.js")


def viewer_js() -> str:
    """meshcat's viewer bundle, from the installed meshcat package."""
    import meshcat

    return (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")


class MeshcatWidget(anywidget.AnyWidget):
    """A meshcat viewer in the page, fed with packed meshcat commands (``msg:custom`` buffers)."""

    _esm = _ESM
    _viewer_js = traitlets.Unicode("").tag(sync=True)
    height = traitlets.Int(420).tag(sync=True)
    #: views that said they are ready (each got the scene replayed)
    views = traitlets.Int(0)

    def __init__(self, height: int = 420, **kwargs: Any) -> None:
        import ipywidgets

        # the width of its box, not of its canvas (the layout owns the element's inline style)
        kwargs.setdefault("layout", ipywidgets.Layout(width="100%", min_width="0", flex="1 1 auto"))
        super().__init__(_viewer_js=viewer_js(), height=height, **kwargs)
        self.window: WidgetWindow | None = None
        self.on_msg(self._message)

    def _message(self, _widget: Any, content: Any, _buffers: Any) -> None:
        if isinstance(content, dict) and content.get("kind") == "ready" and self.window is not None:
            self.views += 1
            self.window.replay()

    def send_commands(self, packed: list[bytes]) -> None:
        if packed:
            self.send({"kind": "commands"}, buffers=packed)


def _key(data: dict[str, Any]) -> tuple[str, ...]:
    kind, path = data["type"], data.get("path", "")
    return (kind, path, data["property"]) if kind == "set_property" else (kind, path)


class WidgetWindow:
    """What a ``meshcat.Visualizer`` sends to: the widget, instead of a ZeroMQ socket to a server."""

    web_url = zmq_url = ""

    def __init__(self, widget: MeshcatWidget, interval: float = 1 / 30) -> None:
        from meshcat.servers.tree import SceneTree

        self.widget, self.interval = widget, interval
        self._tree = SceneTree()
        self._pending: OrderedDict[tuple[str, ...], bytes] = OrderedDict()
        self._lock = threading.Condition()
        self._sending = threading.Lock()  # one send at a time: a replay never overtakes a newer batch
        self._closed = False
        self.commands = 0
        widget.window = self
        self._pump_thread = threading.Thread(target=self._pump, name="meshcat-widget", daemon=True)
        self._pump_thread.start()

    # -- what meshcat.Visualizer calls -------------------------------------------------------------
    def send(self, command: Any) -> None:
        import umsgpack

        data = command.lower()
        packed = umsgpack.packb(data)
        with self._lock:
            self._record(data, packed)
            if data["type"] == "delete":
                prefix = data["path"]
                for key in [k for k in self._pending if k[1] == prefix or k[1].startswith(prefix + "/")]:
                    del self._pending[key]
            key = _key(data)
            self._pending.pop(key, None)
            self._pending[key] = packed
            self.commands += 1
            self._lock.notify()

    def get_scene(self) -> str:
        """The scene as a self-contained HTML page (``Visualizer.static_html``), as meshcat's server makes it."""
        calls = "".join(f'viewer.handle_command_bytearray(Uint8Array.from(atob("{base64.b64encode(p).decode()}"),'
                        " c => c.charCodeAt(0)));\n" for p in self.scene())
        return ("<!DOCTYPE html><html><head><meta charset=utf-8><title>MeshCat</title></head><body>"
                "<div id='meshcat-pane'></div><script>" + viewer_js() + "</script><script>"
                "var viewer = new MeshCat.Viewer(document.getElementById('meshcat-pane'));\n" + calls +
                "</script><style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}"
                "</style></body></html>")

    def close(self) -> None:
        with self._lock:
            self._closed = True
            self._lock.notify()
        self._pump_thread.join(timeout=5)

    # -- the scene and the pump --------------------------------------------------------------------
    def _record(self, data: dict[str, Any], packed: bytes) -> None:
        from meshcat.servers.tree import SceneTree, find_node

        kind, path = data["type"], [p for p in data.get("path", "").split("/") if p]
        if kind == "delete":
            if not path:
                self._tree = SceneTree()
            else:
                find_node(self._tree, path[:-1]).pop(path[-1], None)
            return
        node = find_node(self._tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties = [p for p in node.properties if p[0] != data["property"]] + [(data["property"], packed)]
        elif kind == "set_animation":
            node.animation = packed

    def scene(self) -> list[bytes]:
        """The commands that draw the current scene, in tree order."""
        from meshcat.servers.tree import walk

        with self._lock:
            out: list[bytes] = []
            for node in walk(self._tree):
                out += [node.object] if node.object is not None else []
                out += [packed for _, packed in node.properties]
                out += [node.transform] if node.transform is not None else []
                out += [node.animation] if node.animation is not None else []
            return out

    def replay(self) -> None:
        """Send the whole scene (a view has just connected)."""
        with self._sending:
            self.widget.send_commands(self.scene())

    def _pump(self) -> None:
        while True:
            with self._lock:
                while not self._pending and not self._closed:
                    self._lock.wait()
                if self._closed:
                    return
            with self._sending:
                with self._lock:
                    batch = list(self._pending.values())
                    self._pending.clear()
                try:
                    self.widget.send_commands(batch)
                except Exception:  # noqa: BLE001 - a closed comm (kernel shutting down) ends the view, not the run
                    return
            with self._lock:
                self._lock.wait_for(lambda: self._closed, timeout=self.interval)
