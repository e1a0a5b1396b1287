"""``repac`` with the installed plugins plus ``transfer``, for the resume tests' real processes.

``transfer`` moves a brick from the tray into an empty slot, on the blackboard: it
refuses (at STARTING, before anything moves) a brick that is not on the tray or a
slot that is not empty, so a brick placed twice or a slot filled twice cannot go
unnoticed. Its EXECUTE lasts ``cycles`` paced cycles of 5 ms, so that a kill lands
inside a step; with ``hang`` its RESETTING never ends, after its changes were written
(the process prints ``status transfer: COMPLETE -> RESETTING`` then). ``python repac_resume_skills.py seed CONFIG N`` puts N bricks on the
tray and N empty slots on the configuration's blackboard; other arguments are ``repac``'s.
"""

from __future__ import annotations

import sys
import types

from repac_core import ObjectSpec, Param, PrimitiveSkill, SkillDescription, SkillsManager, hookimpl
from repac_core.cli import main


class Transfer(PrimitiveSkill):
    description = SkillDescription(
        "transfer", "move a brick from the tray into an empty slot",
        parameters=(Param("cycles", "int", default=20),
                    Param("hang", "bool", default=False, description="never end RESETTING (a kill lands there)")),
        objects=(ObjectSpec("brick", "brick", parameters=("at",), results=("at",)),
                 ObjectSpec("slot", "slot", parameters=("holds",), results=("holds",))))
    cycle_time = 0.005

    def on_starting(self):
        brick, slot = self.parameters["brick"], self.parameters["slot"]
        if self.objects["brick"]["at"] != "tray":
            raise ValueError(f"brick {brick} is not on the tray (it is at {self.objects['brick']['at']!r})")
        if self.objects["slot"]["holds"]:
            raise ValueError(f"slot {slot} is not empty (it holds {self.objects['slot']['holds']!r})")
        self.left = self.parameters["cycles"]
        return True

    def on_execute(self):
        self.left -= 1
        return self.left <= 0

    def on_completing(self):
        self.object_results["brick"] = {"at": self.parameters["slot"]}
        self.object_results["slot"] = {"holds": self.parameters["brick"]}
        return True

    def on_resetting(self):
        return not self.parameters["hang"]


plugin = types.ModuleType("resume_test_skills")


@hookimpl
def repac_register_skills(register):
    register(Transfer)


@hookimpl
def repac_skill_status(event):
    if event.to_state.value == "RESETTING":
        print(f"status {event.skill}: {event.from_state} -> {event.to_state}", flush=True)


plugin.repac_register_skills = repac_register_skills
plugin.repac_skill_status = repac_skill_status


def seed(config: str, count: int) -> None:
    from repac_core.app import Application

    app = Application.from_file(config, manager=_manager())
    board = app.services["blackboard"].board
    with board.transaction() as tx:
        for i in range(1, count + 1):
            tx.add(f"brick{i}", "brick", at="tray")
            tx.add(f"slot{i}", "slot", holds="")
    app.close()


def _manager() -> SkillsManager:
    manager = SkillsManager([plugin])
    manager.load()
    return manager


if __name__ == "__main__":
    if sys.argv[1] == "seed":
        seed(sys.argv[2], int(sys.argv[3]))
    else:
        sys.exit(main(sys.argv[1:], _manager()))
