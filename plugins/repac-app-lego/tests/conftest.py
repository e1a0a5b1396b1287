"""Fixtures of the LEGO application's tests: the installed skills manager, the real cell, a real blackboard."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco's GL backends

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from repac_core import SkillsManager  # noqa: E402
from repac_core.blackboard import Blackboard  # noqa: E402

from repac_app_lego.stage2 import Stage2, make_application  # noqa: E402
from repac_app_lego.stage2_products import load_data  # noqa: E402

DATA = Path(__file__).resolve().parents[3] / "domains" / "lego"  # the human-facing files (the wheel carries copies)
LEGO_SKILLS = {"pick_brick", "place_brick", "assemble_brick", "assign_target"}


@pytest.fixture(scope="session")
def manager() -> SkillsManager:
    manager = SkillsManager()
    manager.load()
    missing = (LEGO_SKILLS | {"move_to_pose", "move_linear", "grip"}) - set(manager.skills)
    if missing or "mujoco_cell" not in manager.robots:
        pytest.skip(f"needs repac-skills-lego, repac-skills-motion and repac-cell-mujoco installed "
                    f"(missing: {', '.join(sorted(missing)) or 'mujoco_cell'})")
    return manager


@pytest.fixture
def data_dir() -> Path:
    """The checkout's ``domains/lego``."""
    return DATA


@pytest.fixture(scope="session")
def data():
    return load_data(DATA)


@pytest.fixture
def state(tmp_path: Path) -> Path:
    return tmp_path / "repac-state.sqlite"


@pytest.fixture
def stage(manager, data, state):
    """A stage-2 session on a fresh cell with a new blackboard file, seeded, scene restored."""
    app, cell = make_application(manager, state, data)
    stage = Stage2(app, cell, data, out=lambda text: None)
    stage.prepare([])
    stage.restore_scene()
    yield stage
    if app.controller.current is not None:  # a test that failed mid-plan (held, say): end it, or close waits
        try:
            app.controller.stop()
        except Exception:  # noqa: BLE001 - it may have ended meanwhile
            pass
    app.close()


def _snapshot(stage: Stage2) -> tuple[str, str, tuple[float, ...], float]:
    """The blackboard (in memory and as saved in its file), the arm's joints and the simulated time."""
    on_disk = Blackboard.load(stage.board.path).to_json()
    return stage.board.to_json(), on_disk, tuple(stage.cell.joint_positions()), stage.cell.time


@pytest.fixture
def snapshot():
    """``snapshot(stage)``: the blackboard (in memory and in its file), the joints, the simulated time."""
    return _snapshot
