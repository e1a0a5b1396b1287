"""The kitting cell as a test application: its skills, its world on the blackboard, its config.

No robot: the skills act on the blackboard only (what a real cell's skills would
write after moving), so a mission runs through the whole stage-3 path -- blackboard
-> knowledge base -> planner -> action table -> task controller -> skills -> KB
effects -- in a test or a benchmark. Used by tests/test_domains_kitting.py and
bench/bench_planning.py.
"""

from __future__ import annotations

import random
import types
from pathlib import Path
from typing import Any

from repac_core import ObjectSpec, Param, PrimitiveSkill, SkillDescription, SkillsManager, hookimpl

HERE = Path(__file__).resolve().parent
DOMAIN, SYMBOLS = HERE / "domain.pddl", HERE / "symbols.yaml"
GOAL = "(forall (?s - kit-slot) (slot-filled ?s))"
KINDS = ("bolt", "nut", "washer", "bracket")
GRIPS = {"bolt": "fingers", "nut": "vacuum", "washer": "vacuum", "bracket": "fingers"}

#: The planner's action table: hyphenated PDDL actions -> the skills that carry them out.
ACTIONS = {
    "take-from-conveyor": {"skill": "pick_part", "parameters": {"p": "part", "c": "source", "t": ""}},
    "put-in-kit": {"skill": "place_part", "parameters": {"p": "part", "s": "slot"}, "values": {"press": 5.0}},
    "change-tool": {"skill": "swap_tool", "parameters": {"old": "current", "new": "tool"}},
}


class PickPart(PrimitiveSkill):
    """Takes a part off the conveyor (here: reads its kind, as a vision check would)."""

    description = SkillDescription(
        "pick_part", "take a part from where it lies with the mounted tool",
        objects=(ObjectSpec("part", "part", parameters=("part_kind",)), ObjectSpec("source", "location")),
        results=(Param("kind", "str"),),
        preconditions=("(part-at ?part ?source)", "(hand-empty)"),
        effects=("(holding ?part)", "(not (hand-empty))", "(not (part-at ?part ?source))"))

    def on_completing(self) -> None:
        self.results["kind"] = self.objects["part"]["part_kind"]


class PlacePart(PrimitiveSkill):
    """Puts the held part into a kit slot, pressing it in with ``press`` newtons."""

    description = SkillDescription(
        "place_part", "put the held part into a kit-tray slot",
        parameters=(Param("press", "float", unit="N", default=2.0),),
        objects=(ObjectSpec("part", "part"), ObjectSpec("slot", "location", parameters=("part_kind",))),
        results=(Param("pressed", "float", unit="N"),),
        preconditions=("(holding ?part)", "(slot-free ?slot)", "(accepts ?slot ?part)"),
        effects=("(part-at ?part ?slot)", "(hand-empty)", "(slot-filled ?slot)", "(not (holding ?part))",
                 "(not (slot-free ?slot))"))

    def on_completing(self) -> None:
        self.results["pressed"] = self.parameters["press"]


class SwapTool(PrimitiveSkill):
    """Puts the mounted tool into the rack and mounts ``tool``; writes both tools' places."""

    description = SkillDescription(
        "swap_tool", "change the robot's tool",
        objects=(ObjectSpec("current", "tool", results=("location",)), ObjectSpec("tool", "tool", results=("location",))),
        preconditions=("(hand-empty)", "(tool-mounted ?current)", "(tool-in-rack ?tool)"),
        effects=("(tool-mounted ?tool)", "(tool-in-rack ?current)", "(not (tool-mounted ?current))",
                 "(not (tool-in-rack ?tool))"))

    def on_completing(self) -> None:
        self.object_results["current"]["location"] = "rack"
        self.object_results["tool"]["location"] = "flange"


SKILLS = (PickPart, PlacePart, SwapTool)


def plugin(*, backends: bool = True) -> types.ModuleType:
    """A plugin module registering the kitting skills (and the installed repac-planners backends)."""
    module = types.ModuleType("kitting_cell_skills")

    @hookimpl
    def repac_register_skills(register):
        for cls in SKILLS:
            register(cls)

    module.repac_register_skills = repac_register_skills
    if backends:
        from repac_planners.plugin import repac_register_planners as planners

        module.repac_register_planners = hookimpl(lambda register: planners(register))
    return module


def manager() -> SkillsManager:
    loaded = SkillsManager([plugin()], installed=False)
    report = loaded.load()
    if not report.ok:
        raise RuntimeError(report.format())
    return loaded


def config(tmp: Path, *, backend: str = "fast_downward", timeout: float = 30, actions: Any = None,
           domain: Path = DOMAIN, symbols: Path = SYMBOLS, **planner: Any) -> dict[str, Any]:
    """A stage-3 configuration (as parsed from repac.toml) of the kitting cell."""
    return {"application": {"name": "kitting", "stage": 3}, "components": {
        "blackboard": {"path": ":memory:"},
        "knowledge_base": {"domain": str(domain), "symbols": str(symbols)},
        "planner": {"backend": backend, "timeout": timeout, "workdir": str(tmp / "plans"),
                    "actions": ACTIONS if actions is None else actions, **planner}}}


def seed(board: Any, parts: int, slots: int | None = None, *, kinds: tuple[str, ...] = KINDS,
         slot_kinds: list[str] | None = None, mounted: str = "vacuum", rack: tuple[str, ...] = ("fingers",),
         trays: int = 2, rng_seed: int = 0) -> None:
    """A conveyor with ``parts`` parts (kinds cycling, shuffled), ``slots`` kit slots (default as many,
    kinds a shuffled copy of the parts') over ``trays`` trays, a robot with the ``mounted`` tool and
    the ``rack`` tools."""
    rng = random.Random(rng_seed)
    part_kinds = [kinds[i % len(kinds)] for i in range(parts)]
    rng.shuffle(part_kinds)
    wanted = list(slot_kinds) if slot_kinds is not None else sorted(part_kinds[: parts if slots is None else slots])
    rng.shuffle(wanted)
    with board.transaction() as tx:
        tx.add("robot", "robot", tool=f"tool_{mounted}")
        tx.add(f"tool_{mounted}", "tool", grip=mounted, location="flange")
        for grip in rack:
            tx.add(f"tool_{grip}", "tool", grip=grip, location="rack")
        tx.add("conveyor_1", "location", kind="conveyor")
        for t in range(trays):
            tx.add(f"tray_{t}", "tray")
        for i, kind in enumerate(wanted):
            tx.add(f"slot_{i}", "location", kind="kit", part_kind=kind, tray=f"tray_{i % trays}")
        for i, kind in enumerate(part_kinds):
            tx.add(f"part_{i}", "part", part_kind=kind, grip=GRIPS.get(kind, "vacuum"), location="conveyor_1")
