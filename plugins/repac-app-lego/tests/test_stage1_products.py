"""Stage 1: the product plans (generated, committed, loadable) and ``repac demo``."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from repac_cell_mujoco import MujocoCell
from repac_cell_mujoco.data import load_cell_data
from repac_cell_mujoco.poses import make_pose, quat_mul, split, yaw_quat
from repac_cell_mujoco.routines import placement_error
from repac_core import PrimitiveSkill, SkillsManager
from repac_core.app import Application
from repac_core.cli import main as repac_main
from repac_core.task import TaskStatus

from repac_app_lego import products
from repac_app_lego.demo import prepare


@pytest.fixture(scope="module")
def manager() -> SkillsManager:
    manager = SkillsManager()
    manager.load()
    if "grip" not in manager.skills or "mujoco_cell" not in manager.robots:
        pytest.skip("repac-skills-motion and repac-cell-mujoco must be installed")
    return manager


def test_at_least_three_products_each_with_a_tray(data_dir: Path) -> None:
    data = load_cell_data(data_dir)
    names = products.product_names(data)
    assert len(names) >= 3 and {"tower", "bridge", "pyramid"} <= set(names)
    trays = {t["name"] for t in data.layout["trays"]}
    assert {data.products["products"][n]["tray"] for n in names} <= trays


@pytest.mark.parametrize("product", ["tower", "bridge", "pyramid"])
def test_committed_plan_is_what_the_generator_makes(data_dir: Path, product: str) -> None:
    data = load_cell_data(data_dir)
    committed = products.plan_path(data, product).read_text(encoding="utf-8")
    assert committed == products.plan_text(data, product), \
        "regenerate with: python -m repac_app_lego.products"


def test_every_plan_loads_against_the_installed_skills_and_is_primitive(manager, data_dir: Path) -> None:
    app = Application(manager=manager)
    data = load_cell_data(data_dir)
    for product in products.product_names(data):
        plan = app.load_plan(products.plan_path(data, product))
        assert plan.name == product
        assert all(issubclass(manager.skill_class(s), PrimitiveSkill) for s in plan.skills)
        moves = [s for s in plan.steps if s.skill in ("move_to_pose", "move_linear")]
        assert moves and all("pose" in s.parameters for s in moves)  # stage 1: every pose is in the plan


def _broken_copy(tmp_path: Path, data_dir: Path, edit) -> Path:
    folder = tmp_path / "lego"
    shutil.copytree(data_dir, folder)
    path = folder / "products.yaml"
    raw = yaml.safe_load(path.read_text())
    edit(raw)
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return folder


@pytest.mark.parametrize("edit, field, problem", [
    (lambda raw: raw["products"]["tower"]["bricks"][1].update(type="brick_2x3"),
     "products.tower.bricks[1].type", "unknown brick type 'brick_2x3'"),
    (lambda raw: raw["products"]["bridge"].update(tray="tray_z"),
     "products.bridge.tray", "unknown tray 'tray_z'"),
    (lambda raw: raw["sets"]["pyramid_set"]["bricks"][0].update(type="brick_1x1"),
     "sets.pyramid_set.bricks[0].type", "unknown brick type 'brick_1x1'"),
])
def test_bad_product_data_names_file_and_field_before_anything_moves(
        tmp_path, data_dir, manager, capsys, edit, field, problem) -> None:
    folder = _broken_copy(tmp_path, data_dir, edit)
    with pytest.raises(products.ProductError) as caught:
        prepare(manager, None, folder)
    message = str(caught.value)
    assert f"{folder / 'products.yaml'}: {field}: {problem}" in message
    capsys.readouterr()
    assert repac_main(["demo", "--stage", "1", "--data-dir", str(folder)]) == 2  # the CLI's error exit
    captured = capsys.readouterr()
    assert field in captured.err and problem in captured.err
    assert "stage 1 on the simulated LEGO cell" not in captured.out  # stage 1 never started: no cell, no plan ran
    assert "brick 1/" not in captured.out


def test_bad_stage1_data_does_not_keep_stages_2_and_3_from_running(
        tmp_path, data_dir, capsys, monkeypatch) -> None:
    """The README: with no --stage the three stages run in a row, a stage that cannot start
    (bad data) does not keep the others from running, and the exit code is the highest."""
    folder = _broken_copy(tmp_path, data_dir,
                          lambda raw: raw["products"]["tower"]["bricks"][1].update(type="brick_2x3"))
    monkeypatch.chdir(tmp_path)  # stages 2 and 3 make their blackboards in the working directory
    assert repac_main(["demo", "--data-dir", str(folder)]) == 2
    captured = capsys.readouterr()
    assert "repac demo: stage 1: invalid product data" in captured.err
    assert "products.tower.bricks[1].type: unknown brick type 'brick_2x3'" in captured.err
    out = captured.out
    assert "stage 1 on the simulated LEGO cell" not in out
    assert "stage 2 on the simulated LEGO cell" in out and "=== stage 3 ===" in out
    assert out.rstrip().endswith("stage 1: FAIL (exit 2); stage 2: PASS; stage 3: PASS")


def test_demo_rejects_unknown_stages_and_options_of_another_stage(capsys) -> None:
    with pytest.raises(SystemExit) as caught:
        repac_main(["demo", "--stage", "4"])
    assert caught.value.code == 2 and "invalid choice: 4" in capsys.readouterr().err
    assert repac_main(["demo", "--product", "tower"]) == 2  # all stages: whose product?
    assert "--product needs --stage 1 or --stage 2" in capsys.readouterr().err
    assert repac_main(["demo", "--stage", "3", "--pace", "0"]) == 2  # every stage watches, at a real pace
    assert "--pace must be a positive factor of real time, got 0" in capsys.readouterr().err


def test_demo_assembles_a_product_and_saves_a_self_contained_replay(tmp_path, capsys) -> None:
    pytest.importorskip("meshcat")
    replay = tmp_path / "tower.html"
    assert repac_main(["demo", "--stage", "1", "--product", "tower", "--replay", str(replay)]) == 0
    out = capsys.readouterr().out
    assert "tower: brick 1/3 (red brick_2x4, tray_a_0) ... placed" in out
    assert "3/3 bricks within 1.5 mm and 3 deg" in out and out.count("PASS") == 3
    assert "simulated" in out and "wall" in out
    html = replay.read_text()
    assert "https://" not in html and "<html" in html[:1000].lower()


def test_plan_centres_bricks_lying_off_the_expected_pose(manager, data_dir) -> None:
    """A brick 5 mm off along both axes and turned 10 deg is still placed within tolerance by the
    plans for uncertain poses (two squeezes, 90 deg apart)."""
    cell = MujocoCell({"data_dir": str(data_dir)})
    data = cell.data
    app = Application(manager=manager, robot=cell)
    try:
        parts = products.parts(data, "bridge")
        for part, (dx, dy, yaw) in zip(parts, [(5, -5, 10), (-5, 5, -10), (5, 5, -10)], strict=True):
            position, quat = split(part.expected)
            cell.set_brick_pose(part.brick, make_pose(position + [dx * 1e-3, dy * 1e-3, 0],
                                                      quat_mul(quat, yaw_quat(math.radians(yaw)))))
        task = app.run(app.parse_plan(products.plan_data(data, "bridge", centring=True)), timeout=60)
    finally:
        app.close()
    assert task.status is TaskStatus.DONE, task.failure
    cell.settle(0.2)
    errors = np.array([placement_error(cell, p.brick, p.target) for p in parts])
    assert np.all(errors[:, 0] < 1.5e-3) and np.all(errors[:, 1] < 3.0), errors


def test_committed_plans_squeeze_once_and_stop_where_they_grip_or_place(data_dir) -> None:
    """Bricks in their compartments are where the plans expect them: one aimed squeeze each;
    the moves that end at a grasp or a place stop (zone 0), the others blend."""
    data = load_cell_data(data_dir)
    for name in products.product_names(data):
        steps = products.plan_data(data, name)["steps"]
        closes = [s for s in steps if s["skill"] == "grip" and s["parameters"]["action"] == "close"]
        assert len(closes) == len(products.parts(data, name))
        for before, after in zip(steps, steps[1:], strict=False):
            zone = before["parameters"].get("zone", 0.0)
            if after["skill"] == "grip" or before["id"].endswith(("_down", "_lower")):
                assert zone == 0.0, before["id"]
        assert any(s["parameters"].get("zone") for s in steps)
