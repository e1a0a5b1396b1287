"""Wheels carry their data: the cell and the two applications, published to a marketplace and
installed from it into a fresh virtual environment, work from an empty folder with no checkout
of this repository in sight (no REPAC_LEGO_DATA, no domains/ above the working directory).

Real parts: ``repac market publish`` builds the wheels with pip, ``repac market install``
installs them (third-party dependencies from pip's usual indexes) into a new venv, and the
installed ``repac demo`` builds a product on the simulated cell.
"""

from __future__ import annotations

import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
DOMAIN = ROOT / "domains" / "lego"
PUBLISHED = ("repac-skills-motion", "repac-skills-lego", "repac-skills-vision", "repac-skills-sorting",
             "repac-planners", "repac-cell-mujoco", "repac-app-lego", "repac-app-sorting")
pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]  # pip installs the cell's dependencies


def _run(command: list[str], cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "REPAC_INDEX", "REPAC_LEGO_DATA", "REPAC_SORTING_DATA")}
    env["MUJOCO_GL"] = "egl"
    result = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, f"{' '.join(command)} exited {result.returncode}:\n{result.stdout}\n{result.stderr}"
    return result


@pytest.fixture(scope="module")
def robot_env(tmp_path_factory) -> Path:
    """A fresh venv with the core, then the LEGO application installed from a new marketplace."""
    work = tmp_path_factory.mktemp("market-install")
    index = work / "skill-repo"
    repac = str(Path(sys.executable).parent / "repac")
    _run([repac, "market", "publish", "--allow-no-skills", "--no-build-isolation", "--index", str(index),
          *(str(ROOT / "plugins" / name) for name in PUBLISHED)], cwd=work)
    env = work / "robot-env"
    venv.create(env, with_pip=True)
    python = str(env / "bin" / "python")
    _run([python, "-m", "pip", "install", "-q", str(ROOT)], cwd=work)
    _run([str(env / "bin" / "repac"), "market", "install", "repac-app-lego", "repac-app-sorting", "--index",
          str(index)], cwd=work)
    return env


@pytest.fixture
def empty(tmp_path: Path) -> Path:
    folder = tmp_path / "empty"
    folder.mkdir()
    assert not any((p / "domains").exists() for p in (folder, *folder.parents))  # no checkout around
    return folder


def test_the_installed_wheels_carry_the_domain_files_unchanged(robot_env, empty) -> None:
    script = ("import repac_app_lego.data as a, repac_cell_mujoco.data as c; "
              "print(a.DOMAIN); print(c.PACKAGE_DATA)")
    out = _run([str(robot_env / "bin" / "python"), "-c", script], cwd=empty).stdout.split()
    app, cell = Path(out[0]), Path(out[1])
    assert ROOT not in app.parents and ROOT not in cell.parents  # the installed copies, not the checkout
    expected = sorted(p.relative_to(DOMAIN) for p in DOMAIN.rglob("*") if p.is_file())
    assert sorted(p.relative_to(app) for p in app.rglob("*") if p.is_file()) == expected
    for relative in expected:
        assert not (app / relative).is_symlink()
        assert (app / relative).read_bytes() == (DOMAIN / relative).read_bytes(), relative
    for name in ("cell.yaml", "layout.yaml", "bricks.yaml", "products.yaml"):
        assert (cell / name).read_bytes() == (DOMAIN / name).read_bytes(), name


def test_the_cell_alone_builds_from_its_own_data(robot_env, empty) -> None:
    script = ("from repac_core import SkillsManager; m = SkillsManager(); m.load(); "
              "cell = m.make_robot('mujoco_cell', {}); print(len(cell.brick_names()), cell.data.folder)")
    count, folder = _run([str(robot_env / "bin" / "python"), "-c", script], cwd=empty).stdout.split()
    assert int(count) > 0 and ROOT not in Path(folder).parents


def test_the_application_runs_its_demo_from_an_empty_folder(robot_env, empty) -> None:
    listing = _run([str(robot_env / "bin" / "repac"), "skills", "list", "--strict"], cwd=empty).stdout
    assert "mujoco_cell" in listing and "pick_brick" in listing and "detect_bricks" in listing
    out = _run([str(robot_env / "bin" / "repac"), "demo", "--stage", "1", "--product", "tower"], cwd=empty).stdout
    assert "3/3 bricks within 1.5 mm and 3 deg" in out and out.count("PASS") == 3
    assert list(empty.iterdir()) == []  # stage 1 writes nothing into the working directory


def test_the_second_application_runs_its_demo_from_an_empty_folder(robot_env, empty) -> None:
    out = _run([str(robot_env / "bin" / "repac"), "demo", "--app", "sorting", "--stage", "2"], cwd=empty).stdout
    assert "5/5 ordered bricks in their compartments; no other brick moved" in out and "PASS" in out
