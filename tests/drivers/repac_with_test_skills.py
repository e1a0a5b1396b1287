"""``repac`` with the installed plugins plus one test skill, for the signal tests' real processes.

``python repac_with_test_skills.py run PLAN`` is ``repac run PLAN`` where ``slow_stop``
exists too: a skill that runs until stopped and whose stop takes until it is aborted.
Every state change is printed, so the test waits on what the process says.
"""

from __future__ import annotations

import sys
import types

from repac_core import PrimitiveSkill, SkillDescription, SkillsManager, hookimpl
from repac_core.cli import main


class SlowStop(PrimitiveSkill):
    description = SkillDescription("slow_stop", "runs until stopped; stopping lasts until it is aborted")
    cycle_time = 0.005

    def on_execute(self):
        return False

    def on_stopping(self):
        return False


plugin = types.ModuleType("signal_test_skills")


@hookimpl
def repac_register_skills(register):
    register(SlowStop)


@hookimpl
def repac_skill_status(event):
    print(f"status {event.skill}: {event.from_state} -> {event.to_state}", flush=True)


plugin.repac_register_skills = repac_register_skills
plugin.repac_skill_status = repac_skill_status

if __name__ == "__main__":
    manager = SkillsManager([plugin])
    manager.load()
    sys.exit(main(sys.argv[1:], manager))
