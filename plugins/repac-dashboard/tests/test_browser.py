"""A real browser: JupyterLab on 127.0.0.1 with a token, Debian's Chromium driven by Playwright.

Opens the stage-1 notebook, runs all its cells, presses the dashboard's Hold and
Unhold buttons while the robot works, checks what the page shows, and takes a
screenshot of the embedded meshcat view, which must show the cell (not a blank
canvas). Skipped, saying why, when /usr/bin/chromium is missing.
"""

from __future__ import annotations

import os
import secrets
import socket
import subprocess
import sys
import time
import urllib.request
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


@pytest.fixture
def lab(tmp_path):
    pytest.importorskip("jupyterlab")
    port, token = _free_port(), secrets.token_hex(16)
    env = dict(os.environ, REPAC_VIEW_PACE="0", MUJOCO_GL="egl", JUPYTER_CONFIG_DIR=str(tmp_path / "cfg"),
               JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"), JUPYTERLAB_WORKSPACES_DIR=str(tmp_path / "ws"))
    log = open(tmp_path / "lab.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "jupyterlab", "--no-browser", "--ip=127.0.0.1",
                             f"--port={port}", f"--IdentityProvider.token={token}",
                             f"--ServerApp.root_dir={NOTEBOOKS}", "--ServerApp.open_browser=False",
                             "--ServerApp.terminals_enabled=False", "--LabApp.extension_manager=readonly",
                             "--LabApp.news_url=", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
                             *(["--allow-root"] if os.geteuid() == 0 else [])],
                            env=env, stdout=log, stderr=subprocess.STDOUT, cwd=NOTEBOOKS)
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
            page.wait_for_selector("text=the kernel is free -- use the buttons above", timeout=240_000)
            hold = page.locator(".repac-hold button, button.repac-hold").first
            status = page.locator(".repac-task-status").first
            page.wait_for_function("() => [...document.querySelectorAll('.repac-task-status')]"
                                   ".some(e => e.textContent.includes('running'))", timeout=30_000)
            time.sleep(3)
            hold.scroll_into_view_if_needed()
            hold.click()
            # held inside a motion (the skill shows HELD) or between two steps (the task waits)
            try:
                page.wait_for_function("() => [...document.querySelectorAll('.repac-task-status')]"
                                       ".some(e => e.textContent.includes('held'))", timeout=30_000)
            except sync_api.TimeoutError:
                page.screenshot(path=str(SHOTS / "stage1_hold_failed.png"))
                raise AssertionError("Hold did not hold: status {!r}, message {!r}, button disabled {}".format(
                    status.text_content(), page.locator(".repac-message").first.text_content(),
                    hold.is_disabled())) from None
            assert "held" in status.text_content()
            progress_held = page.locator(".repac-progress-text").first.text_content()
            time.sleep(2)
            assert page.locator(".repac-progress-text").first.text_content() == progress_held  # nothing moves on
            page.locator(".repac-dashboard").first.scroll_into_view_if_needed()
            time.sleep(1)
            page.screenshot(path=str(SHOTS / "stage1_dashboard_held.png"))
            frame_el = page.locator("iframe.repac-meshcat").last
            frame = frame_el.content_frame
            frame.locator("canvas").first.wait_for(timeout=30_000)
            time.sleep(3)  # meshcat draws the scene it has received
            shot = frame_el.screenshot(path=str(SHOTS / "stage1_meshcat.png"))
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
