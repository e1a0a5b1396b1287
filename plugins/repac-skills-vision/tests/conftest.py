"""Fixtures: the real simulated cell (MuJoCo, rendered with MUJOCO_GL=egl) and the skills manager."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import re  # noqa: E402
import shutil  # noqa: E402
from collections.abc import Iterator  # noqa: E402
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


@pytest.fixture(scope="session")
def cell(manager: SkillsManager) -> Iterator:
    """The cell as shipped (``domains/lego/cell.yaml``: 640 x 480 overhead camera).

    No thread pinning: each Application drives its skills on a worker thread of
    its own, and the cell makes its GL context current per capture.
    """
    cell = manager.make_robot("mujoco_cell", {"data_dir": str(DATA)})
    assert tuple(cell.data.cell["camera"]["resolution"]) == (640, 480)
    yield cell
    cell.cameras.close()


@pytest.fixture(scope="session")
def cell_320(manager: SkillsManager, tmp_path_factory: pytest.TempPathFactory) -> Iterator:
    """A copy of the cell data with the camera the cell had before, 320 x 240, nothing else changed
    (for the record of why the cell now has 640 x 480)."""
    data = tmp_path_factory.mktemp("lego320")
    for path in DATA.glob("*.yaml"):
        shutil.copy(path, data / path.name)
    text = (data / "cell.yaml").read_text()
    changed = re.sub(r"resolution: \[640, 480\]", "resolution: [320, 240]", text)
    assert changed != text, "cell.yaml has no 640 x 480 camera any more: update this fixture"
    (data / "cell.yaml").write_text(changed)
    cell = manager.make_robot("mujoco_cell", {"data_dir": str(data)})
    yield cell
    cell.cameras.close()
