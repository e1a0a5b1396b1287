"""A stage-3 cell with no robot, served in its own process: ``python symbolic_cell.py PORT NAME BOARD [BLOCK]``.

Its pick and place skills move nothing (the knowledge base applies their effects to
the blackboard), so a mission is planned by the real Fast Downward and run for real,
and every commit shows on the cell's blackboard publications. With ``BLOCK`` = N, the
N-th pick never ends (until the task is stopped, or the process killed): a cell that is
certainly in the middle of a step when a test kills it.
"""

from __future__ import annotations

import sys
import threading
import types
from pathlib import Path

from repac_zenoh import CellServer, session_config

from repac_core import ObjectSpec, PrimitiveSkill, SkillDescription, SkillsManager, hookimpl
from repac_core.app import Application
from repac_core.config import parse_config

PLANNING = Path(__file__).resolve().parents[3] / "tests" / "data" / "planning"


class PickBrick(PrimitiveSkill):
    description = SkillDescription(
        "pick_brick", "pick the given brick from its location with the gripper",
        objects=(ObjectSpec("brick", "brick"), ObjectSpec("location", "location"), ObjectSpec("gripper", "gripper")),
        preconditions=("(brick-at ?brick ?location)", "(gripper-free ?gripper)"),
        effects=("(brick-in-gripper ?brick ?gripper)", "(not (brick-at ?brick ?location))",
                 "(not (gripper-free ?gripper))"))
    block_at = 0  # the pick (counted from 1) that never ends; 0: none
    picks = 0

    def on_starting(self) -> bool | None:
        type(self).picks += 1
        self.blocked = type(self).picks == self.block_at
        return super().on_starting()

    def on_execute(self) -> bool | None:
        return False if self.blocked else super().on_execute()


class PlaceBrick(PrimitiveSkill):
    description = SkillDescription(
        "place_brick", "put the held brick into a storage slot",
        objects=(ObjectSpec("brick", "brick"), ObjectSpec("location", "location"), ObjectSpec("gripper", "gripper")),
        preconditions=("(brick-in-gripper ?brick ?gripper)", "(slot-free ?location)", "(fits ?brick ?location)"),
        effects=("(brick-at ?brick ?location)", "(gripper-free ?gripper)", "(slot-filled ?location)",
                 "(not (brick-in-gripper ?brick ?gripper))", "(not (slot-free ?location))"))


def plugin() -> types.ModuleType:
    from repac_planners.plugin import repac_register_planners

    module = types.ModuleType("symbolic_cell_skills")
    module.repac_register_skills = hookimpl(lambda register: [register(PickBrick), register(PlaceBrick)])
    module.repac_register_planners = hookimpl(repac_register_planners)
    return module


def main(port: int, name: str, board_path: str, block_at: int = 0) -> None:
    PickBrick.block_at = block_at
    manager = SkillsManager([plugin()], installed=False)
    manager.load()
    config = parse_config({"application": {"name": name, "stage": 3}, "components": {
        "blackboard": {"path": board_path},
        "knowledge_base": {"domain": str(PLANNING / "domain.pddl"), "symbols": str(PLANNING / "symbols.yaml")},
        "planner": {"timeout": 60, "workdir": str(Path(board_path).parent / f"{name}-plans")}}})
    app = Application(config, manager=manager)
    board = app.services["blackboard"].board
    if not len(board):
        with board.transaction() as tx:
            tx.add("gripper", "gripper")
            tx.add("table", "location", kind="table")
            for i, brick_type in enumerate(("2x2", "2x4")):
                tx.add(f"slot_{i}", "location", kind="storage", brick_type=brick_type)
                tx.add(f"brick_{i}", "brick", brick_type=brick_type, location="table")
    server = CellServer(app, name, session_config(listen=[f"tcp/127.0.0.1:{port}"]))
    print(f"cell {name!r} serving on tcp/127.0.0.1:{port}", flush=True)
    stop = threading.Event()
    import signal

    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    stop.wait()
    server.close()
    app.close()


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2], sys.argv[3], int(sys.argv[4]) if len(sys.argv) > 4 else 0)
