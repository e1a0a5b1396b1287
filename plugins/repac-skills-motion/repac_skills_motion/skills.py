"""The primitive skills of Table 1 of the REpac paper and their companions.

Each plans its motion at STARTING (so a bad target fails before the arm moves),
and the :class:`~repac_core.PrimitiveSkill` base steps it in EXECUTE, brakes it
while HOLDING or STOPPING and continues it after unhold.

Blending: the arm motions take a ``zone`` (blend radius, m, default 0: stop on the
target). With a zone the skill completes as soon as the arm is inside the zone of
its target, still moving, and the next arm motion (of the next plan step or the
next child of a composite skill) takes over without a stop, rounding the corner
within about the zone, as industrial controllers' fly-by points do. A move that
must stop (before a grip, a place, the end of a plan) keeps zone 0; a grip started
after a blended move lets the arm finish and settle first. A zone larger than half
of this move or of the next is refused when that move is planned, naming the step.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from repac_core import Param, PrimitiveSkill, RobotError, SkillDescription
from repac_core.robot import Motion, reach_problem

_POSE = Param("pose", "pose", unit="m, quaternion (w, x, y, z)", default=None,
              description="target pose of the TCP in the world frame")
_TCP_SPEED = Param("velocity", "float", unit="m/s", default=0.25, description="TCP speed")
_REACHED = Param("pose", "pose", unit="m, quaternion (w, x, y, z)", description="TCP pose reached")
_ZONE = Param("zone", "float", unit="m", default=0.0,
              description="blend radius: 0 stops on the target; more lets the next arm motion take over "
                          "without a stop within this distance of the target (at most half of this move "
                          "and of the next)")
_ACCELERATION = Param("acceleration", "float", unit="fraction of the limits", default=1.0,
                      description="fraction (0, 1] of the arm's declared joint accelerations and jerks")


class _Move(PrimitiveSkill):
    @classmethod
    def check_parameters(cls, parameters: Mapping[str, Any], robot: Any) -> list[tuple[str, str]]:
        """Validation time (:mod:`repac_core.plan_check`): is the target ``pose`` reachable?

        Asks the robot (:func:`repac_core.robot.reach_problem`; a robot that cannot tell
        passes), so that ``repac run PLAN --check`` names an unreachable pose before
        anything moves. A target given as an ``offset`` or a reference is known at run
        time only; the straight line of ``move_linear`` is checked when it is planned.
        """
        pose = parameters.get("pose")
        if pose is None:
            return []
        reason = reach_problem(robot, tuple(pose))
        return [] if reason is None else [("pose", reason)]

    def _tcp_speed(self) -> float:
        """The ``velocity`` parameter, refused before moving if above the robot's TCP limit."""
        velocity, limit = self.parameters["velocity"], self.robot.info.max_tcp_speed
        if not 0.0 < velocity <= limit:
            raise RobotError(f"{self.name}: velocity {velocity} m/s is outside (0, {limit}] m/s, "
                             f"the TCP speed limit of robot {self.robot.info.name!r}")
        return velocity

    def on_completing(self) -> bool:
        self.results["pose"] = self.robot.tcp_pose()
        return True


def _blending(skill: PrimitiveSkill) -> dict[str, float]:
    """The ``zone`` and ``acceleration`` keywords for the robot's motion call, checked.

    Passed only when they differ from the defaults, so robots without blending still
    run every plan that does not ask for it.
    """
    zone, acceleration = skill.parameters["zone"], skill.parameters["acceleration"]
    if not (isinstance(zone, (int, float)) and zone >= 0.0):
        raise RobotError(f"{skill.name}: zone {zone!r} must be a distance >= 0 m")
    if not (isinstance(acceleration, (int, float)) and 0.0 < acceleration <= 1.0):
        raise RobotError(f"{skill.name}: acceleration {acceleration!r} is outside (0, 1], the fraction of the "
                         f"declared joint accelerations of robot {skill.robot.info.name!r}")
    out = {}
    if zone:
        out["zone"] = float(zone)
    if acceleration != 1.0:
        out["acceleration"] = float(acceleration)
    return out


def _plan(skill: PrimitiveSkill, move: Any, *args: Any) -> Motion:
    """``move(*args, **blending)``; a refusal names the skill (the task names its step)."""
    keywords = _blending(skill)
    try:
        return move(*args, **keywords)
    except RobotError as e:
        raise RobotError(f"{skill.name}: {e}") from e
    except TypeError as e:
        if keywords:
            raise RobotError(f"{skill.name}: robot {skill.robot.info.name!r} does not support "
                             f"{' and '.join(keywords)}: {e}") from e
        raise


class MoveToPose(_Move):
    description = SkillDescription(
        name="move_to_pose",
        description="move the tool center point (TCP) of the robot to the given pose with the specified velocity",
        parameters=(Param("pose", "pose", unit="m, quaternion (w, x, y, z)",
                          description="target pose of the TCP in the world frame"), _TCP_SPEED,
                    _ZONE, _ACCELERATION),
        results=(_REACHED,),
        capabilities=frozenset({"cartesian_motion"}),
    )

    def plan_motion(self) -> Motion:
        return _plan(self, self.robot.move_to_pose, self.parameters["pose"], self._tcp_speed())


class MoveLinear(_Move):
    description = SkillDescription(
        name="move_linear",
        description="move the TCP in a straight line to the given pose, or by the given offset, "
                    "with the specified velocity",
        parameters=(_POSE,
                    Param("offset", "position", unit="m", default=None,
                          description="world-frame offset from the current TCP pose (instead of pose)"),
                    Param("velocity", "float", unit="m/s", default=0.05, description="TCP speed"),
                    _ZONE, _ACCELERATION),
        results=(_REACHED,),
        capabilities=frozenset({"cartesian_motion"}),
    )
    exactly_one_of = (("pose", "offset"),)  # refused when the plan is loaded or checked

    def plan_motion(self) -> Motion:
        pose, offset = self.parameters["pose"], self.parameters["offset"]
        if (pose is None) == (offset is None):
            raise RobotError(f"{self.name}: needs exactly one of 'pose' and 'offset'")
        if offset is not None:
            current = self.robot.tcp_pose()
            pose = tuple(c + o for c, o in zip(current[:3], offset, strict=True)) + tuple(current[3:])
        return _plan(self, self.robot.move_linear, pose, self._tcp_speed())


class MoveJoints(PrimitiveSkill):
    description = SkillDescription(
        name="move_joints",
        description="move the arm's joints to the given positions, at a fraction of their speed limits",
        parameters=(Param("joints", "joints", unit="rad", description="target joint positions"),
                    Param("velocity", "float", unit="fraction of the limits", default=0.5,
                          description="joint speed as a fraction (0, 1] of each joint's limit"),
                    _ZONE, _ACCELERATION),
        results=(Param("joints", "joints", unit="rad", description="joint positions reached"),),
        capabilities=frozenset({"joint_motion"}),
    )

    def plan_motion(self) -> Motion:
        velocity = self.parameters["velocity"]
        if not 0.0 < velocity <= 1.0:
            raise RobotError(f"{self.name}: velocity {velocity} is outside (0, 1], the fraction of "
                             "each joint's speed limit")
        return _plan(self, self.robot.move_joints, self.parameters["joints"], velocity)

    def on_completing(self) -> bool:
        self.results["joints"] = tuple(self.robot.joint_positions())
        return True


class Grip(PrimitiveSkill):
    """Open or close the gripper.

    Opening without a ``width`` opens :attr:`RELEASE_MARGIN` wider than the
    fingers are now: enough to let go of what they hold, and no wider, so the
    fingers do not reach a tray rim or a neighbouring part (a fully open
    2F-85-like gripper spans 85 mm). Plans that approach a part pass the
    approach opening explicitly (the LEGO cell's ``grip_opening`` per brick type).
    """

    description = SkillDescription(
        name="grip",
        description="open the gripper, or close it on an object squeezing with at most the given force",
        parameters=(Param("action", "str", description="'open' or 'close'"),
                    Param("force", "float", unit="N", default=20.0, description="maximum squeezing force"),
                    Param("width", "float", unit="m", default=None,
                          description="finger opening to open or close to (default: on open, 16 mm wider "
                                      "than now, enough to release what is held; on close, 0)"),
                    Param("expect_object", "bool", default=True,
                          description="on close, fail if nothing is held"),
                    Param("speed", "float", unit="m/s", default=None,
                          description="finger travel speed (per finger; default the robot's own; the 2F-85 "
                                      "does 0.02-0.15 m/s)"),
                    Param("object_width", "float", unit="m", default=None,
                          description="on close, the width of the object expected between the pads: the "
                                      "fingers travel at 'speed' until just before it and squeeze gently "
                                      "(default: the whole close at the gentle squeeze speed)")),
        results=(Param("width", "float", unit="m", description="finger opening reached"),
                 Param("holding", "bool", description="whether an object is held")),
        capabilities=frozenset({"gripper"}),
    )

    #: Default opening on release, beyond the current finger width (m).
    RELEASE_MARGIN = 0.016

    def plan_motion(self) -> Motion:
        action, width = self.parameters["action"], self.parameters["width"]
        if action not in ("open", "close"):
            raise RobotError(f"{self.name}: action must be 'open' or 'close', got {action!r}")
        if width is None:
            width = self.robot.gripper_state().width + self.RELEASE_MARGIN if action == "open" else 0.0
        speed, object_width = self.parameters["speed"], self.parameters["object_width"]
        keywords: dict[str, float] = {}
        if speed is not None:
            keywords["speed"] = speed
        if object_width is not None and action == "close":
            keywords["contact_width"] = object_width
        try:
            return self.robot.grip(width, self.parameters["force"], **keywords)
        except RobotError as e:
            raise RobotError(f"{self.name}: {e}") from e

    def on_completing(self) -> bool:
        state = self.robot.gripper_state()
        if self.parameters["action"] == "close" and self.parameters["expect_object"] and not state.holding:
            raise RobotError(f"{self.name}: grasp missed: the fingers closed to {state.width * 1000:.1f} mm "
                             "holding nothing")
        self.results.update(width=state.width, holding=state.holding)
        return True
