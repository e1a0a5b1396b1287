"""assign_item on a real blackboard (SQLite file), through the task controller: no robot needed."""

from __future__ import annotations

from repac_core.app import Application
from repac_core.config import parse_config
from repac_core.task import TaskStatus


def _app(tmp_path):
    config = parse_config({"application": {"name": "t", "stage": 2},
                           "components": {"blackboard": {"path": str(tmp_path / "bb.sqlite")}}})
    app = Application(config)
    board = app.services["blackboard"].board
    with board.transaction() as tx:
        tx.add("table", "area", holds=None)
        tx.add("detected_2", "brick", brick_type="brick_2x2", colour="red", location="table")
        tx.add("detected_1", "brick", brick_type="brick_2x2", colour="red", location="table")
        tx.add("detected_3", "brick", brick_type="brick_2x4", colour="red", location="tray_1_0")
    return app, board


def test_assign_item_chooses_the_first_matching_brick_in_the_area(tmp_path) -> None:
    app, board = _app(tmp_path)
    plan = app.parse_plan({"name": "one", "steps": [
        {"id": "a", "skill": "assign_item", "parameters": {"brick_type": "brick_2x2", "colour": "red"}}]})
    before = board.to_json()
    task = app.run(plan, timeout=30)
    app.close()
    assert task.status is TaskStatus.DONE
    assert task.results["a"] == {"brick": "detected_1", "location": "table"}
    assert board.to_json() == before  # it only reads


def test_assign_item_names_what_the_area_holds_when_nothing_matches(tmp_path) -> None:
    app, _ = _app(tmp_path)
    plan = app.parse_plan({"name": "none", "steps": [
        {"id": "a", "skill": "assign_item", "parameters": {"brick_type": "brick_2x4", "colour": "red"}}]})
    task = app.run(plan, timeout=30)
    app.close()
    assert task.status is TaskStatus.FAILED
    assert "no red brick_2x4 lies in table (it holds: 2 red brick_2x2)" in str(task.failure)
