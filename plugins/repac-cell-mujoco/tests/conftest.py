"""Fixtures for the cell tests: the real MuJoCo physics, rendered off-screen."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco's GL backends

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from repac_cell_mujoco import MujocoCell  # noqa: E402

DATA_DIR = Path(__file__).resolve().parents[3] / "domains" / "lego"


@pytest.fixture
def data_dir() -> Path:
    """The checkout's ``domains/lego``."""
    return DATA_DIR


@pytest.fixture
def cell(data_dir: Path) -> MujocoCell:
    """A freshly built cell (about 0.1 s), arm at home, gripper open."""
    return MujocoCell({"data_dir": str(data_dir)})
