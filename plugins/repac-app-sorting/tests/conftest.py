"""Fixtures of the order-picking tests: the installed plugins, the application's files."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco's GL backends

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from repac_core import SkillsManager  # noqa: E402

from repac_app_sorting.data import Files  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
DOMAIN = ROOT / "domains" / "sorting"  # the human-facing files (the wheel carries copies)
NEEDED = {"assign_item", "pick_brick", "place_brick", "detect_bricks", "move_linear", "move_joints", "grip"}


@pytest.fixture(scope="session")
def manager() -> SkillsManager:
    manager = SkillsManager()
    manager.load()
    missing = NEEDED - set(manager.skills)
    if missing or "mujoco_cell" not in manager.robots or "fast_downward" not in manager.planners:
        pytest.skip(f"needs the cell, the motion, LEGO, vision and sorting skills and the planners "
                    f"(missing: {', '.join(sorted(missing)) or 'mujoco_cell or fast_downward'})")
    return manager


@pytest.fixture
def files() -> Files:
    return Files(DOMAIN)


@pytest.fixture
def state(tmp_path: Path) -> Path:
    return tmp_path / "repac-sorting.sqlite"

