"""Watching a demo run: the live meshcat mirror (``--view``), the HTML replay (``--replay``), pacing (``--pace``).

Every stage of ``repac demo`` builds its cell and then calls :func:`watch` with its
options: the mirror follows the cell's control cycles, at :data:`VIEW_FPS` frames
per simulated second; the replay records those frames into a meshcat animation
and :meth:`Viewing.save` writes it as one self-contained HTML page (meshcat's
viewer inlined, no network URL: the page opens offline).
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

VIEW_FPS = 25  # frames per simulated second, live and in the replay
_URLS = (re.compile(r"""(?:src|href)\s*=\s*["']?(?:https?:)?//[^"'\s>]+"""), re.compile(r"https://[^\s\"'<>)]+"))


class Viewing:
    """The meshcat mirror, updated from the cell's control cycles (live: paced to real time)."""

    def __init__(self, cell: Any, live: bool, replay: bool, pace: float | None = None) -> None:
        from repac_cell_mujoco.viewer import FrameClock, MeshcatMirror

        self.cell, self.live, self.replay = cell, live, replay
        self.mirror = MeshcatMirror(cell.model, cell.mjdata)
        self.clock = FrameClock(VIEW_FPS, (1.0 if live else 0.0) if pace is None else pace, cell.time)
        cell.on_cycle = self._cycle

    @property
    def url(self) -> str:
        return self.mirror.server.web_url if self.mirror.server else ""

    def _cycle(self) -> None:
        now = self.cell.time
        if not self.clock.due(now):
            return
        if self.replay:
            self.mirror.record(VIEW_FPS)
        if self.live:
            self.mirror.update()
        self.clock.keep_pace(now)

    def save(self, path: Path) -> list[str]:
        """Write the replay; returns any network URLs found in it (there should be none)."""
        html = self.mirror.static_html()
        path.write_text(html, encoding="utf-8")
        return external_urls(html)

    def close(self) -> None:
        self.cell.on_cycle = None
        self.mirror.close()


def external_urls(html: str) -> list[str]:
    """The network URLs a page would fetch or link to (a self-contained replay has none)."""
    return sorted({url for pattern in _URLS for url in pattern.findall(html)})


def pace(cell: Any, factor: float) -> None:
    """Run ``cell`` at ``factor`` x real time from now on (no view): for watching, and for tests
    that must land a command while the robot moves."""
    from repac_cell_mujoco.viewer import FrameClock

    clock = FrameClock(VIEW_FPS, factor, cell.time)

    def cycle() -> None:
        now = cell.time
        if clock.due(now):
            clock.keep_pace(now)

    cell.on_cycle = cycle


def add_watch_options(parser: Any, several: bool = False) -> None:
    """``--view``, ``--replay PATH.html`` and ``--pace FACTOR`` (``several``: the command may run
    the three stages in a row, each writing its own replay)."""
    parser.add_argument("--view", action="store_true",
                        help="mirror the run live in meshcat (server on 127.0.0.1; paced to real time)")
    per_stage = (" (one stage: PATH.html; all three in a row: PATH-stage1.html, PATH-stage2.html, "
                 "PATH-stage3.html)") if several else ""
    parser.add_argument("--replay", metavar="PATH.html",
                        help=f"save a self-contained HTML replay of the run{per_stage}")
    parser.add_argument("--pace", type=float, metavar="FACTOR", default=None,
                        help="run at FACTOR x real time (default: as fast as the simulation runs, "
                             "or real time with --view)")


def replay_problem(path: str | Path) -> str | None:
    """Why the replay cannot be written to ``path`` (checked before anything moves), or None."""
    target = Path(path)
    folder = target.parent
    if target.is_dir():
        return f"--replay {path}: is a folder; give the HTML file to write"
    if not folder.is_dir():
        return f"--replay {path}: folder {folder} does not exist"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"--replay {path}: folder {folder} is not writable"
    if target.exists() and not os.access(target, os.W_OK):
        return f"--replay {path}: the file is not writable"
    return None


def watch(cell: Any, args: Any, out: Any = print) -> Viewing | None:
    """What ``args`` asks for (``view``, ``replay``, ``pace``; any may be missing) on ``cell``:
    a :class:`Viewing` to :func:`finish` after the run, or None (unwatched, perhaps paced)."""
    view, replay, factor = (getattr(args, key, None) for key in ("view", "replay", "pace"))
    if view or replay:
        viewing = Viewing(cell, live=bool(view), replay=bool(replay), pace=factor)
        if view:
            out(f"meshcat: open {viewing.url} (bound to 127.0.0.1)")
        return viewing
    if factor:
        pace(cell, factor)
    return None


def finish(viewing: Viewing | None, args: Any, out: Any = print, save: bool = True) -> None:
    """Save the replay ``args.replay`` asks for (``save``: the run got that far) and close the mirror."""
    if viewing is None:
        return
    try:
        replay = getattr(args, "replay", None)
        if replay and save:
            urls = viewing.save(Path(replay))
            out(f"replay saved to {replay} ({viewing.mirror.frames} frames)" +
                (f" (WARNING: it references {urls})" if urls else " (self-contained: no network URLs)"))
    finally:
        viewing.close()
