"""Bad input: one message naming the file, field or skill, before the robot moves, the blackboard unchanged."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from repac_core import SkillsManager
from repac_core.blackboard import Blackboard

from repac_app_sorting.data import Files
from repac_app_sorting.orders import OrderError
from repac_app_sorting.run import SortingError, SortingRun, Unsolvable, make_cell, run_sorting, seed_board

DOMAIN = Path(__file__).resolve().parents[3] / "domains" / "sorting"
ONE_ORDER = """orders:
  - id: order_1
    tray: tray_1
    items:
      - {{type: {type}, colour: {colour}, quantity: {quantity}}}
"""


def write_order(folder: Path, text: str) -> Path:
    path = folder / "order.yaml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(("brick_type", "colour", "field", "problem"), [
    ("brick_1x1", "red", "orders[0].items[0].type", "unknown brick type 'brick_1x1'"),
    ("brick_2x2", "purple", "orders[0].items[0].colour", "unknown colour 'purple'"),
])
def test_an_order_naming_an_unknown_type_or_colour_is_refused_before_anything_is_built(
        manager, files, state, tmp_path, capsys, brick_type, colour, field, problem) -> None:
    order = write_order(tmp_path, ONE_ORDER.format(type=brick_type, colour=colour, quantity=1))
    with pytest.raises(OrderError) as caught:
        SortingRun(manager, files, order, 2, state)
    assert f"{order}: {field}: {problem}" in str(caught.value)
    assert run_sorting(manager, files, order, 3, state, out=lambda text: None) == 2
    err = capsys.readouterr().err
    assert err.count(problem) == 1 and "nothing moved" in err
    assert not state.exists()  # no blackboard was made, so none changed


def test_an_order_too_big_for_its_tray_names_the_tray(manager, files, state, tmp_path) -> None:
    order = write_order(tmp_path, ONE_ORDER.format(type="brick_2x2", colour="red", quantity=7))
    with pytest.raises(OrderError, match="7 bricks do not fit tray_1 \\(6 compartments\\)"):
        SortingRun(manager, files, order, 2, state)


def test_an_order_the_camera_cannot_fill_is_named_unsolvable_before_the_robot_moves(
        manager, files, state, tmp_path) -> None:
    # The layout scatters 3 red 2x4: an order of 4 cannot be filled, whatever the plan.
    order = write_order(tmp_path, ONE_ORDER.format(type="brick_2x4", colour="red", quantity=4))
    run = SortingRun(manager, files, order, 3, state, out=lambda text: None)
    cell = make_cell(manager, run.robot_config, 0)
    from repac_core.app import Application

    app = Application(run.config, manager=manager, robot=cell)
    try:
        board = app.services["blackboard"].board
        seed_board(board, run.cell_data, run.orders, run.slots)
        before, joints, time = board.to_json(), cell.joint_positions(), cell.time
        with pytest.raises(Unsolvable) as caught:
            run.survey(app)
        assert board.to_json() == before and Blackboard.load(state).to_json() == before
        assert cell.joint_positions() == joints and cell.time == time  # the survey only looked
    finally:
        app.close()
    message = str(caught.value)
    assert message.startswith("unsolvable: the orders order_1 cannot be filled from what the camera sees")
    assert "1 more red brick_2x4 (the orders need 4, the camera sees 3)" in message


def test_a_configuration_naming_a_skill_that_is_not_installed_is_one_message(manager, state, tmp_path) -> None:
    folder = tmp_path / "sorting"
    shutil.copytree(DOMAIN, folder)
    look = folder / "look.yaml"
    look.write_text(look.read_text().replace("skill: move_linear", "skill: move_sideways"), encoding="utf-8")
    with pytest.raises(SortingError) as caught:
        SortingRun(manager, Files(folder), folder / "orders" / "example.yaml", 3, state)
    message = str(caught.value)
    assert "names skills that are not installed" in message and "unknown skill 'move_sideways'" in message
    assert not state.exists()


def test_without_the_sorting_skills_the_order_plan_says_which_skill_is_missing(files, state, monkeypatch) -> None:
    monkeypatch.setenv("REPAC_DISABLE_PLUGINS", "skills_sorting")
    manager = SkillsManager()
    manager.load()
    assert "assign_item" not in manager.skills
    with pytest.raises(SortingError, match="the order plan needs skill\\(s\\) assign_item, which are not installed"):
        SortingRun(manager, files, files.example_order, 2, state)
    assert not state.exists()
