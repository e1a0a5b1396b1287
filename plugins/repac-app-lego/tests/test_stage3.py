"""Stage 3 end to end on the real cell: MuJoCo physics and rendering, Fast Downward through the
repac-planners plugin, the KB over domains/lego/planning, a real SQLite blackboard file."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest
from repac_core.blackboard import Blackboard
from repac_core.cli import main as repac_main
from repac_core.domain_tools import check_domain
from repac_core.kb import KnowledgeBase
from repac_core.pddl import Domain
from repac_core.symbols import SymbolMap
from repac_core.task import TaskStatus

from repac_app_lego.stage3 import make_application, run_stage3, seed_board, set_up_scene, stage3_files

DATA = Path(__file__).resolve().parents[3] / "domains" / "lego"


@pytest.fixture(scope="module")
def stage3_manager(manager):
    missing = {"detect_bricks", "find_missing_parts", "move_joints"} - set(manager.skills)
    if missing or "fast_downward" not in manager.planners:
        pytest.skip(f"needs repac-skills-vision, repac-skills-motion and repac-planners (missing: "
                    f"{', '.join(sorted(missing)) or 'fast_downward'})")
    return manager


def _args(tmp_path: Path, lines: list[str], **options) -> argparse.Namespace:
    defaults = {"seed": 3, "filled": 6, "extra": 1, "state": str(tmp_path / "stage3.sqlite"),
                "plans": str(tmp_path / "plans"), "attempts": 3, "timeout": 30.0, "backend": "fast_downward",
                "data_dir": str(DATA), "out": lines.append}
    return argparse.Namespace(**{**defaults, **options})


def _board_is_consistent(state: str) -> Blackboard:
    """Both sides of every holding agree on the saved blackboard (the skills' holds, the KB's location)."""
    board = Blackboard.load(state)
    for holder in [*board.query("storage_slot"), *board.query("gripper")]:
        held = [b.id for b in board.query("brick") if b.get("location") == holder.id]
        assert held == ([holder["holds"]] if holder.get("holds") else []), (holder.id, held, holder.get("holds"))
    return board


def test_a_small_refill_mission_fills_every_slot(stage3_manager, tmp_path) -> None:
    lines: list[str] = []
    code = run_stage3(stage3_manager, _args(tmp_path, lines))
    text = "\n".join(lines)
    assert code == 0, text
    assert "3 brick(s) dropped into the working area, 6 of 8 storage slots filled" in text
    assert "missing parts: 2" in text and "detected in the working area: 3 brick(s)" in text
    assert "8/8 slots hold one brick of their type" in text and text.rstrip().endswith("PASS")
    assert "achieved after 1 attempt(s)" in text
    problem = tmp_path / "plans" / "refill.pddl"
    assert f"PDDL problem written to {problem}" in text
    assert "(location-filled storage_0_0)" in problem.read_text()
    assert text.count("pick_brick brick=detected_") == 2 and text.count("place_brick brick=detected_") == 2
    board = _board_is_consistent(str(tmp_path / "stage3.sqlite"))
    domain = Domain.read(DATA / "planning" / "domain.pddl")
    kb = KnowledgeBase(domain, SymbolMap.read(DATA / "planning" / "symbols.yaml", domain), board)
    for slot in board.query("storage_slot"):
        assert ("location-filled", slot.id) in kb.atoms
    assert ("gripper-free", "gripper") in kb.atoms


def test_a_skill_whose_precondition_does_not_hold_is_refused_naming_the_literal(stage3_manager, tmp_path) -> None:
    from repac_app_lego.stage2_products import load_data

    data = load_data(DATA)
    cell = stage3_manager.make_robot("mujoco_cell", {"data_dir": str(DATA)})
    scene = set_up_scene(cell, data, seed=0, filled=1, extra=0)
    app = make_application(stage3_manager, cell, data, tmp_path / "bb.sqlite", workdir=tmp_path / "plans")
    board = app.services["blackboard"].board
    (slot, brick), = scene.prefilled.items()
    seed_board(board, data, scene.stored(cell))
    joints, before = cell.joint_positions(), board.to_json()
    task = app.run(app.parse_plan({"steps": [{"skill": "pick_brick", "parameters": {
        "brick": brick, "location": "table", "gripper": "gripper"}}]}), timeout=30)
    own_type = cell.bricks[brick].brick_type
    other = next(s.id for s in board.query("storage_slot") if s.id != slot and s["brick_type"] != own_type)
    wrong = app.run(app.parse_plan({"steps": [{"skill": "place_brick", "parameters": {
        "brick": brick, "location": other, "gripper": "gripper"}}]}), timeout=30)
    app.close()
    assert task.status is TaskStatus.FAILED
    assert (f"skill 'pick_brick': precondition (brick-at ?brick ?location) is false: (brick-at {brick} table) "
            f"does not hold ({brick}.location is {slot})") in task.failure.error  # what is the case instead
    assert wrong.status is TaskStatus.FAILED
    assert (f"precondition (brick-in-gripper ?brick ?gripper) is false: (brick-in-gripper {brick} gripper) does "
            f"not hold ({brick}.location is {slot})") in wrong.failure.error
    assert board.to_json() == before and cell.joint_positions() == pytest.approx(joints)  # nothing moved


def _free_spot(cell, region, others, clearance=0.045):
    """The point of the region farthest from every other brick (at least ``clearance`` away)."""
    best, distance = None, 0.0
    for x in np.linspace(region["x"][0], region["x"][1], 7):
        for y in np.linspace(region["y"][0], region["y"][1], 29):
            d = min((math.dist((x, y), cell.brick_pose(o)[:2]) for o in others), default=1.0)
            if d > distance:
                best, distance = (float(x), float(y)), d
    assert distance >= clearance, "no free spot to move the brick to"
    return best


def test_a_brick_moved_after_detection_makes_the_grasp_miss_then_the_robot_looks_again_and_replans(
        stage3_manager, tmp_path) -> None:
    moved = {}

    def move_the_first_brick_to_be_picked(app) -> None:
        """The world changes behind the robot's back: the brick it will pick first is pushed away."""
        cell, planner = app.robot, app.planner
        result = planner.plan(planner.load_mission(stage3_files(app_data)["mission"]))
        first = result.plan.steps[0]
        assert first.skill == "pick_brick"
        seen = app.services["blackboard"].board.get(first.parameters["brick"])["pose"]
        name = min(cell.brick_names(), key=lambda n: math.dist(cell.brick_pose(n)[:2], seen[:2]))
        others = [n for n in cell.brick_names() if n != name]
        x, y = _free_spot(cell, cell.data.layout["loose"]["region"], others)
        pose = cell.brick_pose(name)
        cell.set_brick_pose(name, (x, y, *pose[2:]))
        cell.settle(0.1)
        moved.update(detected=first.parameters["brick"], brick=name, to=(x, y), was=tuple(seen[:2]))

    from repac_app_lego.stage2_products import load_data

    app_data = load_data(DATA)
    lines: list[str] = []
    code = run_stage3(stage3_manager, _args(tmp_path, lines, seed=5, filled=5, extra=0),
                      before_mission=move_the_first_brick_to_be_picked)
    text = "\n".join(lines)
    assert code == 0, text
    assert moved and math.dist(moved["to"], moved["was"]) > 0.04
    assert "attempt 1: step failed" in text and "grasp missed" in text, text
    assert "refreshing the world before planning again" in text
    assert "achieved after 2 attempt(s)" in text and "replanned (attempt 2" in text
    assert "8/8 slots hold one brick of their type" in text
    _board_is_consistent(str(tmp_path / "stage3.sqlite"))


def test_the_shipped_domain_matches_the_installed_skills(stage3_manager, capsys) -> None:
    path = DATA / "planning" / "domain.pddl"
    assert repac_main(["domain", "check", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"{path}: 0 mismatch(es) with the installed skills" in out
    descriptions = [stage3_manager.describe(n) for n in stage3_manager.skills]
    assert check_domain(Domain.read(path), descriptions) == []
    domain = Domain.read(path)
    assert dict(domain.actions["pick_brick"].parameters)["location"] == "area"  # the typed refill encoding
    assert dict(domain.actions["place_brick"].parameters)["location"] == "storage_slot"
