"""The primitive skills of Table 1 of the REpac paper and their companions.

Each plans its motion at STARTING (so a bad target fails before the arm moves),
and the :class:`~repac_core.PrimitiveSkill` base steps it in EXECUTE, brakes it
while HOLDING or STOPPING and continues it after unhold.
"""

from __future__ import annotations

from repac_core import Param, PrimitiveSkill, RobotError, SkillDescription
from repac_core.robot import Motion

_POSE = Param("pose", "pose", unit="m, quaternion (w, x, y, z)", default=None,
              description="target pose of the TCP in the world frame")
_TCP_SPEED = Param("velocity", "float", unit="m/s", default=0.25, description="TCP speed")
_REACHED = Param("pose", "pose", unit="m, quaternion (w, x, y, z)", description="TCP pose reached")


class _Move(PrimitiveSkill):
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


class MoveToPose(_Move):
    description = SkillDescription(
        name="move_to_pose",
        description="move the tool center point (TCP) of the robot to the given pose with the specified velocity",
        parameters=(Param("pose", "pose", unit="m, quaternion (w, x, y, z)",
                          description="target pose of the TCP in the world frame"), _TCP_SPEED),
        results=(_REACHED,),
        capabilities=frozenset({"cartesian_motion"}),
    )

    def plan_motion(self) -> Motion:
        return self.robot.move_to_pose(self.parameters["pose"], self._tcp_speed())


class MoveLinear(_Move):
    description = SkillDescription(
        name="move_linear",
        description="move the TCP in a straight line to the given pose, or by the given offset, "
                    "with the specified velocity",
        parameters=(_POSE,
                    Param("offset", "position", unit="m", default=None,
                          description="world-frame offset from the current TCP pose (instead of pose)"),
                    Param("velocity", "float", unit="m/s", default=0.05, description="TCP speed")),
        results=(_REACHED,),
        capabilities=frozenset({"cartesian_motion"}),
    )

    def plan_motion(self) -> Motion:
        pose, offset = self.parameters["pose"], self.parameters["offset"]
        if (pose is None) == (offset is None):
            raise RobotError(f"{self.name}: needs exactly one of 'pose' and 'offset'")
        if offset is not None:
            current = self.robot.tcp_pose()
            pose = tuple(c + o for c, o in zip(current[:3], offset, strict=True)) + tuple(current[3:])
        return self.robot.move_linear(pose, self._tcp_speed())


class MoveJoints(PrimitiveSkill):
    description = SkillDescription(
        name="move_joints",
        description="move the arm's joints to the given positions, at a fraction of their speed limits",
        parameters=(Param("joints", "joints", unit="rad", description="target joint positions"),
                    Param("velocity", "float", unit="fraction of the limits", default=0.5,
                          description="joint speed as a fraction (0, 1] of each joint's limit")),
        results=(Param("joints", "joints", unit="rad", description="joint positions reached"),),
        capabilities=frozenset({"joint_motion"}),
    )

    def plan_motion(self) -> Motion:
        velocity = self.parameters["velocity"]
        if not 0.0 < velocity <= 1.0:
            raise RobotError(f"{self.name}: velocity {velocity} is outside (0, 1], the fraction of "
                             "each joint's speed limit")
        return self.robot.move_joints(self.parameters["joints"], velocity)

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
                          description="on close, fail if nothing is held")),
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
        return self.robot.grip(width, self.parameters["force"])

    def on_completing(self) -> bool:
        state = self.robot.gripper_state()
        if self.parameters["action"] == "close" and self.parameters["expect_object"] and not state.holding:
            raise RobotError(f"{self.name}: grasp missed: the fingers closed to {state.width * 1000:.1f} mm "
                             "holding nothing")
        self.results.update(width=state.width, holding=state.holding)
        return True
