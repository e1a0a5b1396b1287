"""A real browser: JupyterLab on 127.0.0.1 with a token, Debian's Chromium driven by Playwright.

Opens the stage-1 notebook, runs all its cells, presses the dashboard's Hold and
Unhold buttons while the robot works, checks what the page shows, and takes a
screenshot of the embedded meshcat view, which must show the cell (not a blank
canvas). A second test shows the cell's 3D view with no meshcat server at all
(as on a remote kernel, whose 127.0.0.1 the page cannot reach): the scene comes
over the Jupyter connection, the viewer's scene tree gets the cell's bodies and
a pose update arrives when the robot moves; then the Timeline's player, pressed in
the page, replays a recorded stage-2 task into that view. Skipped, saying why, when
/usr/bin/chromium is missing.
"""

from __future__ import annotations

import os
import secrets
import socket
import subprocess
import sys
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
NOTEBOOKS = ROOT / "notebooks"
CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--enable-unsafe-swiftshader", "--disable-background-networking",
        "--disable-component-update", "--no-first-run", "--disable-sync"]
SHOTS = Path(os.environ.get("REPAC_SCREENSHOTS", str(ROOT / "build" / "screenshots")))

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian's Chromium at /usr/bin/chromium "
                                "(apt-get install -y chromium); no downloaded browser is used")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def jupyterlab(root: Path, tmp_path: Path):
    """JupyterLab serving ``root`` on a free 127.0.0.1 port with a token; yields (base URL, token)."""
    pytest.importorskip("jupyterlab")
    port, token = _free_port(), secrets.token_hex(16)
    env = dict(os.environ, REPAC_VIEW_PACE="0", MUJOCO_GL="egl", JUPYTER_CONFIG_DIR=str(tmp_path / "cfg"),
               JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"), JUPYTERLAB_WORKSPACES_DIR=str(tmp_path / "ws"))
    log = open(tmp_path / "lab.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "jupyterlab", "--no-browser", "--ip=127.0.0.1",
                             f"--port={port}", f"--IdentityProvider.token={token}",
                             f"--ServerApp.root_dir={root}", "--ServerApp.open_browser=False",
                             "--ServerApp.terminals_enabled=False", "--LabApp.extension_manager=readonly",
                             "--LabApp.news_url=", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
                             *(["--allow-root"] if os.geteuid() == 0 else [])],
                            env=env, stdout=log, stderr=subprocess.STDOUT, cwd=root)
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(120):
            try:
                urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=1)
                break
            except OSError:
                if proc.poll() is not None:
                    raise RuntimeError((tmp_path / "lab.log").read_text()) from None
                time.sleep(0.5)
        else:
            raise RuntimeError("JupyterLab did not start")
        yield base, token
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()


@pytest.fixture
def lab(tmp_path):
    """JupyterLab on a copy of the stage-1 notebook, ``domains`` linked beside it as in the checkout:
    the lab autosaves the notebooks it runs, and must never write into the checkout."""
    import shutil

    repo = tmp_path / "repo"
    (repo / "notebooks").mkdir(parents=True)
    (repo / "domains").symlink_to(ROOT / "domains", target_is_directory=True)
    shutil.copy2(NOTEBOOKS / "01_stage1_predefined_products.ipynb", repo / "notebooks")
    with jupyterlab(repo / "notebooks", tmp_path) as served:
        yield served


def _canvas_variance(png: bytes) -> float:
    import io

    import numpy as np
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)
    return float(image.reshape(-1, 3).std(axis=0).mean())


def test_stage1_in_jupyterlab(lab) -> None:
    sync_api = pytest.importorskip("playwright.sync_api")
    base, token = lab
    SHOTS.mkdir(parents=True, exist_ok=True)
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            page.goto(f"{base}/lab/tree/01_stage1_predefined_products.ipynb?token={token}")
            page.wait_for_selector(".jp-Notebook", timeout=60_000)
            page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle'], "
                                   ".jp-KernelStatus", timeout=60_000)
            time.sleep(2)
            page.click("text=Run", timeout=10_000)                   # the menu
            page.click("text=Run All Cells", timeout=10_000)
            # the three products (pace 0), then the last cell starts the tower again, at real time
            page.wait_for_function("() => [...document.querySelectorAll('.jp-OutputArea-output')]"  # the output,
                                   ".some(e => e.textContent.includes('the kernel is free'))",  # not the source
                                   timeout=600_000)  # a bound, not a pace: 90 s on a quiet machine
            hold = page.locator(".repac-hold button, button.repac-hold").first
            status = page.locator(".repac-task-status").first
            try:
                page.wait_for_function("() => [...document.querySelectorAll('.repac-task-status')]"
                                       ".some(e => e.textContent.includes('running'))", timeout=60_000)
            except sync_api.TimeoutError:
                page.screenshot(path=str(SHOTS / "stage1_not_running.png"))
                raise AssertionError("the started tower never showed as running: status {!r}, message {!r}".format(
                    [e.text_content() for e in page.locator(".repac-task-status").all()],
                    page.locator(".repac-message").first.text_content())) from None
            hold.scroll_into_view_if_needed()
            hold.click()
            # the kernel acknowledges the click in the panel's message line, then the robot holds:
            # held inside a motion (the skill shows HELD) or between two steps (the task waits)
            try:
                page.wait_for_function("() => [...document.querySelectorAll('.repac-message')]"
                                       ".some(e => e.textContent.includes('hold: the robot brakes'))", timeout=60_000)
            except sync_api.TimeoutError:
                page.screenshot(path=str(SHOTS / "stage1_hold_failed.png"))
                raise AssertionError("the Hold click never reached the kernel: status {!r}, message {!r}, button "
                                     "disabled {}".format(status.text_content(),
                                                          page.locator(".repac-message").first.text_content(),
                                                          hold.is_disabled())) from None
            try:
                page.wait_for_function("() => [...document.querySelectorAll('.repac-task-status')]"
                                       ".some(e => e.textContent.includes('held'))", timeout=60_000)
            except sync_api.TimeoutError:
                page.screenshot(path=str(SHOTS / "stage1_hold_failed.png"))
                raise AssertionError("the kernel took the hold but the robot did not hold: status {!r}, message {!r}"
                                     .format(status.text_content(),
                                             page.locator(".repac-message").first.text_content())) from None
            assert "held" in status.text_content()
            progress_held = page.locator(".repac-progress-text").first.text_content()
            time.sleep(2)
            assert page.locator(".repac-progress-text").first.text_content() == progress_held  # nothing moves on
            page.locator(".repac-dashboard").first.scroll_into_view_if_needed()
            time.sleep(1)
            page.screenshot(path=str(SHOTS / "stage1_dashboard_held.png"))
            view = page.locator(".repac-meshcat-pane").last  # the widget: no iframe, no server
            view.locator("canvas").first.wait_for(timeout=30_000)
            page.wait_for_function("() => [...document.querySelectorAll('.repac-meshcat-pane')]"
                                   ".some(e => Number(e.dataset.commands || 0) > 100)", timeout=30_000)
            time.sleep(1)  # meshcat draws the scene it has received at its next animation frame
            shot = view.screenshot(path=str(SHOTS / "stage1_meshcat.png"))
            variance = _canvas_variance(shot)
            assert variance > 8.0, f"the meshcat view looks blank (colour std {variance:.1f})"
            page.locator(".repac-unhold button, button.repac-unhold").first.click()
            page.wait_for_function("() => [...document.querySelectorAll('.repac-task-status')]"
                                   ".some(e => e.textContent.includes('done'))", timeout=120_000)
            assert "done" in status.text_content()
            progress = page.locator(".repac-progress-text").first.text_content()
            assert progress.split("/")[0] == progress.split("/")[1], progress
            page.screenshot(path=str(SHOTS / "stage1_dashboard_done.png"))
        finally:
            browser.close()


VIEW_CELLS = [
    '''import json, os
os.environ.setdefault("MUJOCO_GL", "egl")
from repac_core import SkillsManager
from repac_dashboard import CellView
manager = SkillsManager(); manager.load()
cell = manager.make_robot("mujoco_cell", {"data_dir": DATA})
view = CellView(cell, pace=0)                  # the default transport: the widget
assert view.transport == "widget" and view.mirror.server is None and view.url == ""
bodies = [view.mirror._body_path(b) for b in view.mirror._moving]
print("BODIES " + json.dumps(bodies))
import ipywidgets as W                         # laid out as the Dashboard does: 45 % of a row
W.HBox([W.Box([view.widget], layout=W.Layout(width="45%")), W.HTML("<p>the task panel's place</p>")])''',
    '''import asyncio
ready = asyncio.Event()
view.widget.observe(lambda change: ready.set(), "views")
if not view.widget.views:
    await asyncio.wait_for(ready.wait(), 120)  # the page's viewer has the scene
names = [cell.model.body(b).name for b in view.mirror._moving]
before = {n: cell.mjdata.body(n).xpos.copy() for n in names}
cell.run(cell.move_joints(cell.camera_clear, 1.0))
moved = max(names, key=lambda n: float(((cell.mjdata.body(n).xpos - before[n]) ** 2).sum()))
print("MOVED " + json.dumps({"body": moved, "from": before[moved].tolist(),
                             "to": cell.mjdata.body(moved).xpos.tolist()}))''',
]

REPLAY_CELL = '''import subprocess, sys, tempfile
from pathlib import Path
from repac_dashboard import TimelineView
state = Path(tempfile.mkdtemp(prefix="repac-replay-")) / "stage2.sqlite"   # a stage-2 run in a process of its own
subprocess.run([sys.executable, "-m", "repac_core.cli", "demo", "--stage", "2", "--fresh", "--state", str(state),
                "--product", "stairs"], check=True, capture_output=True, env={**os.environ, "MUJOCO_GL": "egl"})
timeline = TimelineView(state, view)
tl = timeline.select(1)
timeline.play.interval = 20                    # the page's player steps through the moments quickly
brick = tl.steps[0].results["brick"]
print("REPLAY " + json.dumps({"brick": brick, "moments": len(tl.times), "end": list(tl.poses_at(tl.end)[brick][:3])}))
timeline.widget'''

NODE = "(name) => document.querySelector('.repac-meshcat-pane').meshcatViewer.scene_tree.find(['meshcat', 'cell', name])"


def _printed(page, prefix: str, timeout: float) -> str:
    page.wait_for_function(f"() => [...document.querySelectorAll('.jp-OutputArea-output')]"
                           f".some(e => e.textContent.includes({prefix!r}))", timeout=timeout)
    text = next(t for t in page.locator(".jp-OutputArea-output").all_text_contents() if prefix in t)
    return text.split(prefix, 1)[1].strip().splitlines()[0]


def test_the_3d_view_comes_over_the_kernel_connection_without_any_meshcat_server(tmp_path) -> None:
    """As on a remote kernel: no meshcat server, no port, no iframe; the scene still shows and moves."""
    import json

    sync_api = pytest.importorskip("playwright.sync_api")
    nbformat = pytest.importorskip("nbformat")
    root = tmp_path / "nb"
    root.mkdir()
    cells = [nbformat.v4.new_code_cell(f"DATA = {str(ROOT / 'domains' / 'lego')!r}")]
    cells += [nbformat.v4.new_code_cell(source) for source in [*VIEW_CELLS, REPLAY_CELL]]
    book = nbformat.v4.new_notebook(cells=cells)
    book.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(book, root / "view.ipynb")
    SHOTS.mkdir(parents=True, exist_ok=True)
    with jupyterlab(root, tmp_path) as (base, token), sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(f"{base}/lab/tree/view.ipynb?token={token}")
            page.wait_for_selector(".jp-Notebook", timeout=60_000)
            page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle'], "
                                   ".jp-KernelStatus", timeout=60_000)
            time.sleep(2)
            page.click("text=Run", timeout=10_000)
            page.click("text=Run All Cells", timeout=10_000)
            bodies = json.loads(_printed(page, "BODIES ", 180_000))
            page.wait_for_selector(".repac-meshcat-pane canvas", timeout=60_000)
            assert page.locator("iframe").count() == 0
            box = page.locator(".repac-meshcat-pane").first.bounding_box()
            assert box["width"] > 300 and box["height"] > 300, box  # 45 % of the row, as in the dashboard
            moved = json.loads(_printed(page, "MOVED ", 180_000))
            # the viewer's scene tree holds every moving body of the cell, with its geometry
            present = page.evaluate(f"""(names) => {{ const node = {NODE};
                return names.filter(n => node(n).children && Object.keys(node(n).children).length > 0); }}""",
                                    bodies)
            assert sorted(present) == sorted(bodies) and len(bodies) > 10
            # and the moved body's pose in the page is where the kernel's robot put it, not where it was
            to, start = moved["to"], moved["from"]
            assert max(abs(a - b) for a, b in zip(to, start, strict=True)) > 0.01
            page.wait_for_function(f"""([name, to]) => {{ const m = ({NODE})(name).object.matrix.elements;
                return [12, 13, 14].every((i, k) => Math.abs(m[i] - to[k]) < 1e-4); }}""",
                                   arg=[moved["body"], to], timeout=30_000)
            time.sleep(1)  # drawn at the viewer's next animation frame
            shot = page.locator(".repac-meshcat-pane").first.screenshot(path=str(SHOTS / "remote_view.png"))
            variance = _canvas_variance(shot)
            assert variance > 8.0, f"the widget's meshcat view looks blank (colour std {variance:.1f})"
            # the Timeline's player, pressed in the page, replays a recorded stage-2 task: the kernel answers
            # each moment, and the brick ends where the record says in the page's 3D view
            replay = json.loads(_printed(page, "REPLAY ", 180_000))
            page.locator(".repac-timeline .widget-play button").first.click()
            last = f"moment {replay['moments']} of {replay['moments']}"
            try:
                page.wait_for_function(f"() => [...document.querySelectorAll('.repac-replay-moment')]"
                                       f".some(e => e.textContent.includes({last!r}))", timeout=60_000)
            except sync_api.TimeoutError:
                raise AssertionError("the player never reached the last moment: the page shows {!r}".format(
                    page.locator(".repac-replay-moment").first.text_content())) from None
            page.wait_for_function(f"""([name, to]) => {{ const m = ({NODE})(name).object.matrix.elements;
                return [12, 13, 14].every((i, k) => Math.abs(m[i] - to[k]) < 1e-4); }}""",
                                   arg=[replay["brick"], replay["end"]], timeout=30_000)
            page.locator(".repac-timeline").first.screenshot(path=str(SHOTS / "timeline.png"))
        finally:
            browser.close()
