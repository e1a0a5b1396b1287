"""detect_bricks on the real simulated cell: MuJoCo scene, off-screen rendering, the
installed skills manager and the application's task controller; the simulator's
ground truth is read here only, to score the skill."""

from __future__ import annotations

import math
from typing import Any

import pytest
from repac_core.app import Application
from repac_core.blackboard import Blackboard
from repac_core.object_binding import ObjectBinding
from repac_core.task import TaskStatus

from repac_skills_vision.evaluation import Truth, match, scatter_scene, unoccluded

MM, DEG = 0.001, math.radians(1.0)


def detect(app: Application, **parameters: Any) -> Any:
    plan = app.parse_plan({"name": "look", "steps": [
        {"id": "look", "skill": "detect_bricks", "parameters": parameters}]})
    return app.run(plan, timeout=60)


def region_of(cell) -> dict[str, list[float]]:
    return dict(cell.data.layout["loose"]["region"])


def looking_region(cell, margin: float = 0.02) -> dict[str, list[float]]:
    r = region_of(cell)
    return {"x": [r["x"][0] - margin, r["x"][1] + margin], "y": [r["y"][0] - margin, r["y"][1] + margin]}


def scored(cell, manager, seed: int, count: int = 8):
    truths = scatter_scene(cell, seed, count)
    app = Application(manager=manager, robot=cell)
    task = detect(app, region=looking_region(cell))
    app.close()
    assert task.status is TaskStatus.DONE, task.failure
    results = task.results["look"]
    assert all(unoccluded(truths, cell.data.table_top, gap=0.004))  # scattered 40 mm apart
    return truths, results, match(truths, results["bricks"])


def assert_found(truths: list[Truth], results: dict, matches, yaw_limit_2x2: float) -> None:
    assert results["count"] == len(truths) and results["unresolved"] == 0, results
    for m in matches:
        assert m.found is not None, f"{m.truth} not found"
        assert m.position_error <= 3 * MM, (m.truth, m.found)
        limit = yaw_limit_2x2 if m.truth.brick_type == "brick_2x2" else 5 * DEG
        assert m.yaw_error <= limit, (m.truth, m.found, math.degrees(m.yaw_error))
        assert m.type_ok and m.colour_ok, (m.truth, m.found)
        assert m.found["id"] is None  # stage 1: no blackboard, nothing written


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_brick_found_with_the_cell_camera(cell, manager, seed: int) -> None:
    """640 x 480 (the cell as shipped): every target of issue 5 met."""
    truths, results, matches = scored(cell, manager, seed)
    assert_found(truths, results, matches, yaw_limit_2x2=5 * DEG)


def test_at_320x240_positions_types_and_colours_are_fine(cell_320, manager) -> None:
    """The camera the cell had before: everything but the 2x2 yaw meets the targets."""
    truths, results, matches = scored(cell_320, manager, 0)
    assert_found(truths, results, matches, yaw_limit_2x2=20 * DEG)


@pytest.mark.xfail(strict=True, reason="a 2x2 brick covers 4 x 4 pixels at 320 x 240: yaw is not "
                                       "determined to 5 degrees (why the cell has 640 x 480)")
def test_2x2_yaw_within_5_degrees_needs_more_than_320x240(cell_320, manager) -> None:
    errors = []
    for seed in range(3):
        _, _, matches = scored(cell_320, manager, seed)
        errors += [m.yaw_error for m in matches if m.truth.brick_type == "brick_2x2"]
    assert max(errors) <= 5 * DEG


def test_the_skill_reads_only_the_camera_frame(cell, manager) -> None:
    """Ground truth moved behind the skill's back changes nothing until it is rendered."""
    truths = scatter_scene(cell, 5, 6)
    frames = []

    class OnlyCapture:  # the robot as the skill may see it: a camera and nothing else
        info = cell.info

        def capture(self, camera: str):
            frames.append(camera)
            return cell.capture(camera)

    app = Application(manager=manager, robot=OnlyCapture())
    task = detect(app, region=looking_region(cell))
    app.close()
    assert task.status is TaskStatus.DONE, task.failure
    assert frames == ["overhead"]
    assert all(m.found is not None for m in match(truths, task.results["look"]["bricks"]))


def test_detections_replace_earlier_ones_on_the_blackboard_in_one_transaction(cell, manager) -> None:
    truths = scatter_scene(cell, 3, 6)
    board = Blackboard()
    with board.transaction() as tx:
        tx.add("detected_1", "brick", pose=[0.37, 0.0, 0.7548, 1, 0, 0, 0], brick_type="brick_2x2",
               colour="red", location="table", detected=True)  # stale: in the area
        tx.add("detected_2", "brick", pose=[0.60, 0.3, 0.7548, 1, 0, 0, 0], brick_type="brick_2x2",
               colour="red", location="table", detected=True)  # outside the area: stays
        tx.add("brick1", "brick", pose=[0.37, 0.01, 0.7548, 1, 0, 0, 0], brick_type="brick_2x4",
               colour="red", location="table")  # known, not detected: stays
        tx.add("table", "area", holds=None)
    commits = []
    board.subscribe(commits.append)
    app = Application(manager=manager, robot=cell, services={"blackboard": ObjectBinding(board)})
    task = detect(app, region=looking_region(cell))
    app.close()
    assert task.status is TaskStatus.DONE, task.failure
    assert len(commits) == 1
    changed = {c.id for c in commits[0]}  # the stale detected_1 is replaced (removed, or re-used)
    assert "detected_1" in changed and "detected_2" not in changed and "brick1" not in changed
    assert list(board.get("detected_1")["pose"])[:2] != [0.37, 0.0] or "detected_1" not in board
    detected = board.query("brick", detected=True, location="table")
    results = task.results["look"]
    new_ids = [b["id"] for b in results["bricks"]]
    assert len(new_ids) == len(truths) == results["count"]
    assert "detected_2" not in new_ids and set(new_ids) <= {o.id for o in detected}
    assert {o.id for o in detected} == {*new_ids, "detected_2"}
    assert "brick1" in board
    for b in results["bricks"]:
        obj = board.get(b["id"])
        assert list(obj["pose"]) == pytest.approx(b["pose"]) and len(obj["pose"]) == 7
        assert (obj["brick_type"], obj["colour"], obj["location"], obj["detected"]) == (
            b["brick_type"], b["colour"], "table", True)
    for m in match(truths, [board.get(i).to_dict()["parameters"] for i in new_ids]):
        assert m.found is not None and m.position_error <= 3 * MM and m.type_ok and m.colour_ok


def test_touching_bricks_are_reported_unresolved_not_as_a_wrong_brick(cell, manager) -> None:
    truths = scatter_scene(cell, 4, 4)
    a, b = truths[0], truths[2]  # a 2x2 and a 2x4, put side by side, touching
    cell.set_brick_pose(a.name, (0.36, 0.05, a.pose[2], 1, 0, 0, 0))
    cell.set_brick_pose(b.name, (0.36 + 0.0079 + 0.0159, 0.05, b.pose[2], 1, 0, 0, 0))
    for other, y in ((truths[1], -0.10), (truths[3], -0.04)):
        cell.set_brick_pose(other.name, (0.37, y, *other.pose[2:]))
    app = Application(manager=manager, robot=cell)
    task = detect(app, region=looking_region(cell))
    app.close()
    results = task.results["look"]
    assert results["unresolved"] == 1
    assert results["count"] == 2  # the other two
    assert all(abs(x["pose"][1] - 0.05) > 0.02 for x in results["bricks"])


@pytest.mark.parametrize("region, message", [
    ({"x": [0.4, 0.3], "y": [-0.1, 0.1]}, "min < max"),
    ({"x": [0.3, 0.4]}, "region must be"),
])
def test_a_bad_region_fails_before_the_camera_is_used(cell, manager, region, message: str) -> None:
    app = Application(manager=manager, robot=cell)
    task = detect(app, region=region)
    app.close()
    assert task.status is TaskStatus.FAILED
    assert message in str(task.failure)


def test_an_unknown_camera_is_the_robot_s_error(cell, manager) -> None:
    app = Application(manager=manager, robot=cell)
    task = detect(app, camera="wrist")
    app.close()
    assert task.status is TaskStatus.FAILED and "unknown camera 'wrist'" in str(task.failure)
