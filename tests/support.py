"""Skills used as test subjects, and the paper's two example descriptions."""

from __future__ import annotations

import threading
import types
from pathlib import Path

from repac_core import ObjectSpec, Param, PrimitiveSkill, SkillDescription, SkillsManager, State, hookimpl

ROOT = Path(__file__).resolve().parents[1]
#: Entry-point names of the deliberately broken plugins in tests/plugins, to switch them off.
BROKEN_ENTRY_POINTS = "broken_import,broken_hook,broken_description,broken_raises,incompatible,copycat"

#: Table 1 of the REpac paper: the primitive skill "move to pose".
MOVE_TO_POSE = SkillDescription(
    name="move_to_pose",
    description="move the tool center point (TCP) of the robot to the given pose with the specified velocity",
    parameters=(Param("pose", "pose", unit="m, quaternion", description="target pose of the TCP"),
                Param("velocity", "float", unit="m/s", default=0.1, description="TCP speed")),
)

#: Table 2 of the REpac paper: the composite skill "pick brick".
PICK_BRICK = SkillDescription(
    name="pick_brick",
    description="pick the given brick from its location with the gripper",
    objects=(ObjectSpec("brick", "brick", parameters=("pose", "type"), results=("pose",)),
             ObjectSpec("location", "location"),
             ObjectSpec("gripper", "gripper")),
    preconditions=("(brick-at ?brick ?location)", "(gripper-free ?gripper)"),
    effects=("(brick-in-gripper ?brick ?gripper)", "(not (brick-at ?brick ?location))",
             "(not (gripper-free ?gripper))"),
)


class Gate(PrimitiveSkill):
    """Every routine stays in its state until the test lets one cycle pass."""

    description = SkillDescription("gate", "a skill whose routines wait for the test")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.passes = 0
        self.fail_in: State | None = None

    def _routine(self, state: State) -> bool:
        if self.fail_in is state:
            raise RuntimeError(f"boom in {state}")
        if self.passes > 0:
            self.passes -= 1
            return True
        return False

    def on_starting(self): return self._routine(State.STARTING)
    def on_execute(self): return self._routine(State.EXECUTE)
    def on_completing(self): return self._routine(State.COMPLETING)
    def on_resetting(self): return self._routine(State.RESETTING)
    def on_holding(self): return self._routine(State.HOLDING)
    def on_unholding(self): return self._routine(State.UNHOLDING)
    def on_stopping(self): return self._routine(State.STOPPING)
    def on_aborting(self): return self._routine(State.ABORTING)
    def on_clearing(self): return self._routine(State.CLEARING)

    def advance(self) -> State:
        """Let exactly one routine finish."""
        self.passes = 1
        return self.step()


class Counter(PrimitiveSkill):
    """Counts control cycles up to ``n`` in EXECUTE; returns the count."""

    description = SkillDescription(
        "counter", "count control cycles",
        parameters=(Param("n", "int", default=3), Param("label", "str", default="")),
        results=(Param("count", "int"), Param("label", "str")))

    def on_starting(self):
        self.count = 0
        self.cycles_held = 0

    def on_execute(self):
        self.count += 1
        return self.count >= self.parameters["n"]

    def on_completing(self):
        self.results.update(count=self.count, label=self.parameters["label"])


class Blocker(PrimitiveSkill):
    """Stays in EXECUTE until ``release`` is set; records hold/stop routines."""

    description = SkillDescription("blocker", "run until released",
                                   results=(Param("cycles", "int"),))
    cycle_time = 0.001
    release = threading.Event()

    def on_starting(self):
        self.cycles = 0

    def on_execute(self):
        self.cycles += 1
        return type(self).release.is_set()

    def on_completing(self):
        self.results["cycles"] = self.cycles


def plugin_module(name: str, *skill_classes: type, **hooks) -> types.ModuleType:
    """A plugin made on the fly: registers ``skill_classes`` plus any extra hooks."""
    module = types.ModuleType(name)

    @hookimpl
    def repac_register_skills(register):
        for cls in skill_classes:
            register(cls)

    module.repac_register_skills = repac_register_skills
    for hook_name, fn in hooks.items():
        setattr(module, hook_name, hookimpl(fn))
    return module


def manager_with(*skill_classes: type, **hooks) -> SkillsManager:
    """A loaded skills manager holding only the built-ins and ``skill_classes``."""
    manager = SkillsManager([plugin_module("test_skills", *skill_classes, **hooks)], installed=False)
    manager.load()
    return manager


def stage3_config(folder: Path, board: Path, domain: Path, symbols: Path, planner: str = "", **more: str) -> Path:
    """Write ``folder/repac.toml``: a stage-3 application over ``board`` (the blackboard's file),
    ``domain`` and ``symbols``, the planner's work folder ``folder/plans``; ``planner`` adds
    lines to its table (``backend = "pyperplan"``), ``more`` adds whole tables by name."""
    config = folder / "repac.toml"
    tables = "".join(f"[{name}]\n{body.strip()}\n" for name, body in more.items())
    config.write_text(f"""[application]
stage = 3
[components.blackboard]
path = "{board}"
[components.knowledge_base]
domain = "{domain}"
symbols = "{symbols}"
[components.planner]
workdir = "{folder / 'plans'}"
{planner.strip()}
{tables}""", encoding="utf-8")
    return config

