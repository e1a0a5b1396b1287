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
        return self.robot.move_to_pose(self.parameters["pose"], self.parameters["velocity"])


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
            raise RobotError("move_linear needs exactly one of 'pose' and 'offset'")
        if offset is not None:
            current = self.robot.tcp_pose()
            pose = tuple(c + o for c, o in zip(current[:3], offset, strict=True)) + tuple(current[3:])
        return self.robot.move_linear(pose, self.parameters["velocity"])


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
        return self.robot.move_joints(self.parameters["joints"], self.parameters["velocity"])

    def on_completing(self) -> bool:
        self.results["joints"] = tuple(self.robot.joint_positions())
        return True


class Grip(PrimitiveSkill):
    description = SkillDescription(
        name="grip",
        description="open the gripper, or close it on an object squeezing with at most the given force",
        parameters=(Param("action", "str", description="'open' or 'close'"),
                    Param("force", "float", unit="N", default=20.0, description="maximum squeezing force"),
                    Param("width", "float", unit="m", default=None,
                          description="finger opening to open to (default: fully open) or close to (default: 0)"),
                    Param("expect_object", "bool", default=True,
                          description="on close, fail if nothing is held")),
        results=(Param("width", "float", unit="m", description="finger opening reached"),
                 Param("holding", "bool", description="whether an object is held")),
        capabilities=frozenset({"gripper"}),
    )

    OPEN_WIDTH = 0.085

    def plan_motion(self) -> Motion:
        action, width = self.parameters["action"], self.parameters["width"]
        if action not in ("open", "close"):
            raise RobotError(f"grip action must be 'open' or 'close', got {action!r}")
        if width is None:
            width = self.OPEN_WIDTH if action == "open" else 0.0
        return self.robot.grip(width, self.parameters["force"])

    def on_completing(self) -> bool:
        state = self.robot.gripper_state()
        if self.parameters["action"] == "close" and self.parameters["expect_object"] and not state.holding:
            raise RobotError(f"grasp missed: the fingers closed to {state.width * 1000:.1f} mm holding nothing")
        self.results.update(width=state.width, holding=state.holding)
        return True
