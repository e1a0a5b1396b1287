"""The object-centred LEGO skills of stage 2, composed from the stage-1 primitives.

``pick_brick`` and ``place_brick`` are state machines (a ``Script`` state works
out the poses from the objects read off the blackboard, ``Call`` states run the
primitives with the parameters remapped); ``assemble_brick`` is a script.
``assign_target`` reasons on the blackboard only and never moves the robot.

Each object-centred skill checks its preconditions at STARTING (so a wrong plan
fails before the arm moves) and, at COMPLETING, writes back what its effects make
true (``location``, ``assembled``) together with the brick's new pose, worked out
from the TCP poses the primitives measured. What a predicate means on the
blackboard is the application's symbol map, read by the core's knowledge base
(``[components.knowledge_base]``, at stage 2 too): the skills ask it which
preconditions are false (and what is the case instead) and which parameters their
effects write. The holders' ``holds`` mirrors the bricks' ``location`` (written
alongside it; the symbol map reads ``location`` only). Nothing here looks at the
simulator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from repac_core import (
    DONE,
    Arg,
    Call,
    CompositeSkill,
    ObjectSpec,
    Param,
    PrimitiveSkill,
    RepacError,
    Result,
    Script,
    SkillDescription,
    StateMachine,
)

from . import geometry as geo
from .stock import ObjectView, WorldCopy, choose_brick, supply

APPROACH = 0.05  # m above grasp and place poses
DOWN_SPEED = 0.5  # m/s straight down to grasp or place (a jerk-limited stop on the pose)
UP_SPEED = 1.0  # m/s straight up after grasp or release
ZONE = 0.02  # m: the move over a grasp or place blends into the move down (at most half of APPROACH)
FINGER_SPEED = 0.15  # m/s per finger (2F-85 data sheet: 0.02-0.15): travel before the squeeze, opening

_VELOCITY = Param("velocity", "float", unit="m/s", default=0.5,
                  description="TCP speed of the transfer moves (a held brick creeps along the jaws at "
                              "higher speeds; the straight moves down are slower)")
_FORCE = Param("force", "float", unit="N", default=20.0, description="squeezing force of the grasp")


class LegoSkillError(RepacError):
    """An object-centred LEGO skill refused to start: the world is not as it needs it."""

    def __init__(self, skill: str, problems: list[str]) -> None:
        self.skill, self.problems = skill, problems
        super().__init__(f"skill {skill!r}: " + "; ".join(problems))


@dataclass(frozen=True)
class BrickType:
    """A ``brick_type`` object of the blackboard."""

    id: str
    half_size: tuple[float, float, float]
    grip_opening: float


def _board(skill: Any) -> Any:
    service = skill.context.services.get("blackboard")
    if service is None:
        raise RepacError(f"skill {skill.name!r} needs a blackboard: configure expansion stage 2 or higher")
    return service.board


def _knowledge(skill: Any) -> Any:
    """The knowledge base: the symbol map the preconditions and effects are read through."""
    service = skill.context.services.get("knowledge_base")
    if service is None:
        raise RepacError(f"skill {skill.name!r} checks its preconditions and works out its effects through "
                         "the application's symbol map: configure [components.knowledge_base] (domain and "
                         "symbols; a stage-2 application may have it without a planner)")
    return service


def brick_type_problem(type_id: Any, found: Mapping[str, Any] | None, brick_id: str) -> str | None:
    """Why ``found`` (the ``brick_type`` object named by a brick) is unusable, or None."""
    if found is None:
        return f"brick {brick_id!r} has brick_type {type_id!r}, which is not on the blackboard"
    missing = [p for p in ("half_size", "grip_opening") if p not in found]
    if missing:
        return f"brick type {type_id!r} lacks parameter(s) {', '.join(missing)}"
    return None


def brick_type(skill: Any, brick: Mapping[str, Any], brick_id: str) -> BrickType:
    """The brick's type data, looked up on the blackboard (sizes are data, not code)."""
    type_id = brick["brick_type"]
    found = _board(skill).find(type_id)
    problem = brick_type_problem(type_id, None if found is None else found.parameters, brick_id)
    if problem:
        raise LegoSkillError(skill.name, [problem])
    return BrickType(type_id, tuple(found["half_size"]), float(found["grip_opening"]))


def _reference(skill: Any) -> geo.Pose:
    """The TCP pose now, through the robot interface: the wrist turns as little as it can."""
    if skill.context.robot is None:
        raise RepacError(f"skill {skill.name!r} needs a robot, and none is configured")
    return tuple(skill.context.robot.tcp_pose())  # type: ignore[return-value]


def held_brick_pose(tcp: geo.Pose, half_size: tuple[float, float, float], pad_half_height: float) -> geo.Pose:
    """Where a brick squeezed at ``tcp`` is: centred between the jaws, across them.

    A brick is grasped across its short side, so its heading is the closing
    heading less a quarter turn (the same up to the brick's symmetry).
    """
    z = tcp[2] - pad_half_height - geo.PAD_CLEARANCE + half_size[2]
    return (tcp[0], tcp[1], z, *geo.yaw_quat(math.remainder(geo.yaw_of(tcp) - math.pi / 2, 2 * math.pi)))


class ObjectSkill:
    """Mixin for the object-centred skills: preconditions at STARTING, effects at COMPLETING.

    Subclasses declare objects, preconditions and effects in their description;
    they may add checks the PDDL does not say (:meth:`fit_problems`) and fill
    :meth:`measured_results` with what they measured (the brick's pose).
    """

    description: ClassVar[SkillDescription]

    def _views(self) -> dict[str, ObjectView]:
        return {spec.name: {"id": self.parameters[spec.name], "type": spec.type, **self.objects[spec.name]}
                for spec in self.description.objects}

    def on_starting(self) -> bool | None:
        unmet = _knowledge(self).unmet(self.description.parsed_preconditions(), self.parameters)
        problems = [str(u) for u in unmet] + self.fit_problems(self._views(), self._type_of)
        if problems:
            raise LegoSkillError(self.name, problems)
        return super().on_starting()  # type: ignore[misc]

    @classmethod
    def symbolic_check(cls, objects: Mapping[str, ObjectView], board: Any) -> list[str]:
        """The dry run's part (:mod:`repac_core.dry_run`): the checks beyond the preconditions."""
        def type_of(type_id: str) -> Mapping[str, Any] | None:
            found = board.find(type_id)
            return None if found is None else found.parameters

        return cls.fit_problems(objects, type_of)

    def _type_of(self, type_id: str) -> Mapping[str, Any] | None:
        found = _board(self).find(type_id)
        return None if found is None else found.parameters

    @classmethod
    def fit_problems(cls, objects: Mapping[str, ObjectView], type_of: Any) -> list[str]:
        """Checks beyond the preconditions; ``type_of(id)`` gives a brick type's parameters."""
        brick = objects["brick"]
        problem = brick_type_problem(brick["brick_type"], type_of(brick["brick_type"]), brick["id"])
        return [problem] if problem else []

    def measured_results(self) -> dict[str, dict[str, Any]]:
        """Object results measured in the run (per object name), e.g. the brick's new pose."""
        return {}

    def on_completing(self) -> bool | None:
        writes = _knowledge(self).effect_writes(self.description.parsed_effects(), self.parameters)
        binding = self.context.services["blackboard"]
        measured = self.measured_results()
        brick_id = self.parameters["brick"]
        where = writes.get(brick_id, {}).get(binding.name_on_board(self.name, "location"),
                                             self.objects["brick"].get("location"))
        for spec in self.description.objects:
            object_id, written = self.parameters[spec.name], writes.get(self.parameters[spec.name], {})
            results = {p: written[binding.name_on_board(self.name, p)] for p in spec.results
                       if binding.name_on_board(self.name, p) in written}
            if "holds" in spec.results:  # the mirror of the brick's location
                held = self.objects[spec.name].get("holds")
                results["holds"] = brick_id if where == object_id else (None if held == brick_id else held)
            results.update(measured.get(spec.name, {}))
            self.object_results[spec.name] = results
        return super().on_completing()  # type: ignore[misc]


def _fits_location(objects: Mapping[str, ObjectView], colour: bool) -> list[str]:
    brick, location = objects["brick"], objects["location"]
    wanted = location.get("brick_type")
    if wanted is not None and wanted != brick["brick_type"]:
        return [f"{location['id']} takes a {wanted}, but {brick['id']} is a {brick['brick_type']}"]
    if colour and location.get("colour") and brick.get("colour") != location["colour"]:
        return [f"{location['id']} takes a {location['colour']} {wanted}, but {brick['id']} is "
                f"{brick.get('colour')}"]
    return []


# -- pick_brick ------------------------------------------------------------------------------------
def _plan_pick(skill: Any) -> dict[str, Any]:
    """Script state: the grasp from the brick's pose on the blackboard and its type's sizes."""
    brick, gripper = skill.objects["brick"], skill.objects["gripper"]
    kind = brick_type(skill, brick, skill.parameters["brick"])
    reference = _reference(skill)
    grasp = geo.grasp_pose(brick["pose"], kind.half_size, gripper["pad_half_height"], reference)
    over = geo.above(grasp, APPROACH)
    return {"opening": kind.grip_opening, "over": over, "grasp": grasp, "zone": _zone(reference, over),
            "across": 2 * min(kind.half_size[0], kind.half_size[1])}


def _zone(start: geo.Pose, over: geo.Pose) -> float:
    """Blend radius of the move to ``over``: ZONE, or less when that move is short (at most half of it)."""
    return min(ZONE, 0.5 * math.dist(start[:3], over[:3]))


class PickBrick(ObjectSkill, CompositeSkill):
    """Table 2 of the REpac paper, as a state machine on the motion primitives."""

    description = SkillDescription(
        name="pick_brick",
        description="pick the given brick from its location with the gripper",
        parameters=(_VELOCITY, _FORCE),
        results=(Param("grasp_pose", "pose", unit="m, quaternion (w, x, y, z)",
                       description="TCP pose measured at the grasp"),
                 Param("lift_pose", "pose", unit="m, quaternion (w, x, y, z)",
                       description="TCP pose measured after lifting the brick"),
                 Param("width", "float", unit="m", description="finger opening on the brick")),
        objects=(ObjectSpec("brick", "brick", parameters=("pose", "brick_type", "location"),
                            results=("pose", "location")),
                 ObjectSpec("location", "location", parameters=("holds",), results=("holds",)),
                 ObjectSpec("gripper", "gripper", parameters=("holds", "pad_half_height"), results=("holds",))),
        preconditions=("(brick-at ?brick ?location)", "(gripper-free ?gripper)"),
        # No (location-free ?location) nor (not (location-filled ?location)): true for a storage
        # slot, false for the table (an area holding many bricks), and the knowledge base refuses
        # an effect the blackboard does not bear out. The application's action table narrows
        # ?location to an area for planning (domains/lego/stage3/repac.toml; plugins/repac-planners).
        effects=("(brick-in-gripper ?brick ?gripper)", "(not (brick-at ?brick ?location))",
                 "(not (gripper-free ?gripper))"),
        capabilities=frozenset({"cartesian_motion", "gripper"}),
    )
    flow = StateMachine(
        initial="plan",
        states={
            "plan": Script(_plan_pick, then="open"),
            "open": Call("grip", {"action": "open", "width": Result("plan", "opening"), "force": Arg("force"),
                                  "speed": FINGER_SPEED}, then="over"),
            "over": Call("move_to_pose", {"pose": Result("plan", "over"), "velocity": Arg("velocity"),
                                          "zone": Result("plan", "zone")}, then="down"),
            "down": Call("move_linear", {"pose": Result("plan", "grasp"), "velocity": DOWN_SPEED}, then="close"),
            "close": Call("grip", {"action": "close", "width": 0.0, "force": Arg("force"), "expect_object": True,
                                   "speed": FINGER_SPEED, "object_width": Result("plan", "across")},
                          then="lift"),
            "lift": Call("move_linear", {"pose": Result("plan", "over"), "velocity": UP_SPEED}, then=DONE),
        },
        results={"grasp_pose": Result("down", "pose"), "lift_pose": Result("lift", "pose"),
                 "width": Result("close", "width")},
    )

    def measured_results(self) -> dict[str, dict[str, Any]]:
        kind = brick_type(self, self.objects["brick"], self.parameters["brick"])
        pose = held_brick_pose(self.results["lift_pose"], kind.half_size,
                               self.objects["gripper"]["pad_half_height"])
        return {"brick": {"pose": list(pose)}}


# -- place_brick and assemble_brick ------------------------------------------------------------------
def _plan_place(skill: Any) -> dict[str, Any]:
    """Script state: where the TCP goes to set the held brick down at the location."""
    brick, location, gripper = (skill.objects[n] for n in ("brick", "location", "gripper"))
    kind = brick_type(skill, brick, skill.parameters["brick"])
    target = geo.centre_on(location["pose"], kind.half_size)
    reference = _reference(skill)
    place = geo.place_pose(target, kind.half_size, gripper["pad_half_height"], reference)
    over = geo.above(place, APPROACH)
    return {"over": over, "place": place, "opening": kind.grip_opening, "zone": _zone(reference, over)}


def _released_pose(skill: Any, tcp: geo.Pose) -> list[float]:
    """The brick's pose once let go at ``tcp``: it drops the place clearance."""
    kind = brick_type(skill, skill.objects["brick"], skill.parameters["brick"])
    pose = held_brick_pose(tcp, kind.half_size, skill.objects["gripper"]["pad_half_height"])
    return [pose[0], pose[1], pose[2] - geo.PLACE_CLEARANCE, *pose[3:]]


_PLACE_POSE = Param("place_pose", "pose", unit="m, quaternion (w, x, y, z)",
                    description="TCP pose measured where the brick was let go")


class PlaceBrick(ObjectSkill, CompositeSkill):
    """Put the held brick down at a free location (a storage slot of its type, say)."""

    description = SkillDescription(
        name="place_brick",
        description="put the brick held by the gripper down at the given free location",
        parameters=(_VELOCITY, _FORCE),
        results=(_PLACE_POSE,),
        objects=(ObjectSpec("brick", "brick", parameters=("pose", "brick_type", "location"),
                            results=("pose", "location")),
                 ObjectSpec("location", "location", parameters=("pose", "brick_type", "holds"),
                            results=("holds",)),
                 ObjectSpec("gripper", "gripper", parameters=("holds", "pad_half_height"), results=("holds",))),
        preconditions=("(brick-in-gripper ?brick ?gripper)", "(location-free ?location)",
                       "(fits ?brick ?location)"),
        effects=("(brick-at ?brick ?location)", "(not (brick-in-gripper ?brick ?gripper))",
                 "(gripper-free ?gripper)", "(not (location-free ?location))", "(location-filled ?location)"),
        capabilities=frozenset({"cartesian_motion", "gripper"}),
    )
    flow = StateMachine(
        initial="plan",
        states={
            "plan": Script(_plan_place, then="over"),
            "over": Call("move_to_pose", {"pose": Result("plan", "over"), "velocity": Arg("velocity"),
                                          "zone": Result("plan", "zone")}, then="lower"),
            "lower": Call("move_linear", {"pose": Result("plan", "place"), "velocity": DOWN_SPEED}, then="release"),
            "release": Call("grip", {"action": "open", "width": Result("plan", "opening"), "force": Arg("force"),
                                     "speed": FINGER_SPEED}, then="retreat"),
            "retreat": Call("move_linear", {"pose": Result("plan", "over"), "velocity": UP_SPEED}, then=DONE),
        },
        results={"place_pose": Result("lower", "pose")},
    )

    @classmethod
    def fit_problems(cls, objects: Mapping[str, ObjectView], type_of: Any) -> list[str]:
        return super().fit_problems(objects, type_of) or _fits_location(objects, colour=False)

    def measured_results(self) -> dict[str, dict[str, Any]]:
        return {"brick": {"pose": _released_pose(self, self.results["place_pose"])}}


class AssembleBrick(ObjectSkill, CompositeSkill):
    """Set the held brick onto its assembly location: a script on the motion primitives."""

    description = SkillDescription(
        name="assemble_brick",
        description="assemble the brick held by the gripper at its assembly location",
        parameters=(_VELOCITY, _FORCE),
        results=(_PLACE_POSE,),
        objects=(ObjectSpec("brick", "brick", parameters=("pose", "brick_type", "colour", "location"),
                            results=("pose", "location", "assembled")),
                 ObjectSpec("location", "assembly_location", parameters=("pose", "brick_type", "colour", "holds"),
                            results=("holds",)),
                 ObjectSpec("gripper", "gripper", parameters=("holds", "pad_half_height"), results=("holds",))),
        preconditions=("(brick-in-gripper ?brick ?gripper)", "(location-free ?location)",
                       "(fits ?brick ?location)"),
        effects=("(brick-at ?brick ?location)", "(brick-assembled ?brick)",
                 "(not (brick-in-gripper ?brick ?gripper))", "(gripper-free ?gripper)",
                 "(not (location-free ?location))", "(location-filled ?location)"),
        capabilities=frozenset({"cartesian_motion", "gripper"}),
    )
    uses = frozenset({"move_to_pose", "move_linear", "grip"})

    def script(self) -> Mapping[str, Any]:
        poses = _plan_place(self)
        self.call("move_to_pose", pose=poses["over"], velocity=self.parameters["velocity"], zone=poses["zone"])
        lowered = self.call("move_linear", pose=poses["place"], velocity=DOWN_SPEED)
        self.call("grip", action="open", width=poses["opening"], force=self.parameters["force"], speed=FINGER_SPEED)
        self.call("move_linear", pose=poses["over"], velocity=UP_SPEED)
        return {"place_pose": lowered["pose"]}

    @classmethod
    def fit_problems(cls, objects: Mapping[str, ObjectView], type_of: Any) -> list[str]:
        return super().fit_problems(objects, type_of) or _fits_location(objects, colour=True)

    def measured_results(self) -> dict[str, dict[str, Any]]:
        return {"brick": {"pose": _released_pose(self, self.results["place_pose"])}}


# -- assign_target -----------------------------------------------------------------------------------
class AssignTarget(PrimitiveSkill):
    """Choose the brick for the next assembly step from the blackboard.

    A primitive skill that uses the blackboard's services directly, as the
    paper allows; it never moves the robot and writes nothing.
    """

    description = SkillDescription(
        name="assign_target",
        description="choose a brick of the given type (and colour) that is not assembled yet and lies in "
                    "the storage; return it and its location for the next assembly step",
        parameters=(Param("brick_type", "str", description="id of a brick_type object, e.g. brick_2x2"),
                    Param("colour", "str", default="", description="wanted colour; empty: any"),
                    Param("source", "str", default="storage_slot",
                          description="type of the locations to take bricks from")),
        results=(Param("brick", "object", description="id of the chosen brick"),
                 Param("location", "object", description="id of the location it lies in")),
    )

    def on_starting(self) -> bool | None:
        self.results.update(self.symbolic_results(self.parameters, _board(self), self.name))
        return True

    @classmethod
    def symbolic_results(cls, parameters: Mapping[str, Any], board: Any, name: str = "assign_target"
                         ) -> dict[str, str]:
        """The choice on ``board`` (the run's, or a dry run's copy: :mod:`repac_core.dry_run`)."""
        world = WorldCopy(board.query(parameters.get("source", "storage_slot")) + board.query("brick"))
        return cls.choose(world, parameters, name)

    def on_completing(self) -> bool | None:
        return True

    @classmethod
    def choose(cls, world: WorldCopy, parameters: Mapping[str, Any], name: str = "assign_target") -> dict[str, str]:
        """The choice on a copy of the world; raises :class:`LegoSkillError` if there is none."""
        brick_type, colour = parameters["brick_type"], parameters.get("colour", "")
        source = parameters.get("source", "storage_slot")
        found = choose_brick(world.objects.values(), brick_type, colour, source)
        if found is None:
            left = supply(world.objects.values(), source)
            what = ", ".join(f"{n} {c} {t}" for (t, c), n in sorted(left.items())) or "nothing"
            wanted = f"{colour} {brick_type}" if colour else brick_type
            raise LegoSkillError(name, [f"no {wanted} that is not assembled yet lies in a {source} "
                                        f"(they hold: {what})"])
        brick, location = found
        return {"brick": brick["id"], "location": location["id"]}


ALL_SKILLS = (PickBrick, PlaceBrick, AssembleBrick, AssignTarget)
