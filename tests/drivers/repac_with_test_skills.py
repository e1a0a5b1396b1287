"""``repac`` with the installed plugins plus test skills, for the signal tests' real processes.

``python repac_with_test_skills.py run PLAN`` is ``repac run PLAN`` where ``slow_stop``
exists too: a skill that runs until stopped and whose stop takes until it is aborted.
(``$REPAC_TEST_PICK_CYCLES``: ``pick_brick`` is done after that many cycles instead.)
``... seed CONFIG`` puts three bricks and three slots on the blackboard of a stage-3
configuration, for ``... mission MISSION --config CONFIG``, whose ``pick_brick`` (of the
domain in ``tests/data/planning``; run with the LEGO plugin disabled) picks until stopped.
Every state change is printed, so the test waits on what the process says.
"""

from __future__ import annotations

import os
import sys
import types

from repac_core import ObjectSpec, PrimitiveSkill, SkillDescription, SkillsManager, hookimpl
from repac_core.cli import main


class SlowStop(PrimitiveSkill):
    description = SkillDescription("slow_stop", "runs until stopped; stopping lasts until it is aborted")
    cycle_time = 0.005

    def on_execute(self):
        return False

    def on_stopping(self):
        return False


class PickBrick(PrimitiveSkill):
    description = SkillDescription(
        "pick_brick", "picks until stopped",
        objects=(ObjectSpec("brick", "brick"), ObjectSpec("location", "location"), ObjectSpec("gripper", "gripper")),
        preconditions=("(brick-at ?brick ?location)", "(gripper-free ?gripper)"),
        effects=("(brick-in-gripper ?brick ?gripper)", "(not (brick-at ?brick ?location))",
                 "(not (gripper-free ?gripper))"))
    cycle_time = 0.005

    def on_execute(self):  # with $REPAC_TEST_PICK_CYCLES: done after that many cycles (the resume test)
        self.cycles = getattr(self, "cycles", 0) + 1
        limit = os.environ.get("REPAC_TEST_PICK_CYCLES")
        return limit is not None and self.cycles >= int(limit)


class PlaceBrick(PrimitiveSkill):
    description = SkillDescription(
        "place_brick", "put the held brick into a storage slot",
        objects=(ObjectSpec("brick", "brick"), ObjectSpec("location", "location"), ObjectSpec("gripper", "gripper")),
        preconditions=("(brick-in-gripper ?brick ?gripper)", "(slot-free ?location)", "(fits ?brick ?location)"),
        effects=("(brick-at ?brick ?location)", "(gripper-free ?gripper)", "(slot-filled ?location)",
                 "(not (brick-in-gripper ?brick ?gripper))", "(not (slot-free ?location))"))


plugin = types.ModuleType("signal_test_skills")


@hookimpl
def repac_register_skills(register):
    register(SlowStop)
    if "skills_lego" in os.environ.get("REPAC_DISABLE_PLUGINS", ""):
        register(PickBrick)
        register(PlaceBrick)


@hookimpl
def repac_skill_status(event):
    print(f"status {event.skill}: {event.from_state} -> {event.to_state}", flush=True)


plugin.repac_register_skills = repac_register_skills
plugin.repac_skill_status = repac_skill_status

def seed(config: str) -> None:
    from repac_core.app import Application

    app = Application.from_file(config, manager=_manager())
    board = app.services["blackboard"].board
    with board.transaction() as tx:
        tx.add("gripper", "gripper")
        tx.add("table", "location", kind="table")
        for i, brick_type in enumerate(("2x2", "2x4", "2x2")):
            tx.add(f"slot_{i}", "location", kind="storage", brick_type=brick_type)
            tx.add(f"brick_{i}", "brick", brick_type=brick_type, location="table")
    app.close()


def _manager() -> SkillsManager:
    manager = SkillsManager([plugin])
    manager.load()
    return manager


if __name__ == "__main__":
    if sys.argv[1] == "seed":
        seed(sys.argv[2])
    else:
        sys.exit(main(sys.argv[1:], _manager()))
