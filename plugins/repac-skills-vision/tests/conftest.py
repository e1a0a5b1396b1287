"""Fixtures: the real simulated cell (MuJoCo, rendered with MUJOCO_GL=egl) and the skills manager."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import re  # noqa: E402
import shutil  # noqa: E402
from collections.abc import Iterator  # noqa: E402
from concurrent.futures import ThreadPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from repac_core import SkillsManager  # noqa: E402

DATA = Path(__file__).resolve().parents[3] / "domains" / "lego"


@pytest.fixture(scope="session")
def manager() -> SkillsManager:
    manager = SkillsManager()
    manager.load()
    missing = {"detect_bricks", "find_missing_parts"} - set(manager.skills)
    if missing or "mujoco_cell" not in manager.robots:
        pytest.skip("repac-skills-vision and repac-cell-mujoco must be installed")
    return manager


def rendering_on_one_thread(cell) -> Iterator:
    """The cell, with every ``capture`` run on one thread of its own.

    The cell's renderer holds an EGL context current on the thread that first
    rendered; each Application drives its skills on a worker thread of its own,
    so a second Application on the same cell would render on a foreign thread
    (EGLError). Until the cell makes its context current per capture, the tests
    keep rendering, and closing the renderer, on one thread.
    """
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="render")
    capture = cell.capture
    cell.capture = lambda camera: pool.submit(capture, camera).result()
    yield cell
    pool.submit(cell.cameras.close).result()
    pool.shutdown()


@pytest.fixture(scope="session")
def cell(manager: SkillsManager) -> Iterator:
    """The cell as it is (320 x 240 overhead camera)."""
    yield from rendering_on_one_thread(manager.make_robot("mujoco_cell", {"data_dir": str(DATA)}))


@pytest.fixture(scope="session")
def cell_640(manager: SkillsManager, tmp_path_factory: pytest.TempPathFactory) -> Iterator:
    """The cell with the camera change this plugin proposes: 640 x 480, nothing else changed."""
    data = tmp_path_factory.mktemp("lego640")
    for path in DATA.glob("*.yaml"):
        shutil.copy(path, data / path.name)
    text = (data / "cell.yaml").read_text()
    changed = re.sub(r"resolution: \[320, 240\]", "resolution: [640, 480]", text)
    assert changed != text, "cell.yaml has no 320 x 240 camera any more: update this fixture"
    (data / "cell.yaml").write_text(changed)
    yield from rendering_on_one_thread(manager.make_robot("mujoco_cell", {"data_dir": str(data)}))
