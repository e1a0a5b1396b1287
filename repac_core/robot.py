"""The robot interface that primitive skills talk to.

Skills never reach a simulator or a controller directly: they get an object that
satisfies :class:`Robot` and drive the :class:`Motion` objects it returns one
control cycle at a time. Stepping cycle by cycle is what lets the framework hold,
stop or abort a skill in the middle of a motion.

Units are SI throughout: metres, radians, seconds, newtons. A pose is a position
followed by a unit quaternion ``(x, y, z, qw, qx, qy, qz)`` in the world frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

Pose = tuple[float, float, float, float, float, float, float]
"""Position (m) and unit quaternion (w, x, y, z) in the world frame."""

#: Capabilities a robot may declare; skills and the marketplace name them.
CAPABILITIES = frozenset({"joint_motion", "cartesian_motion", "gripper", "rgbd_camera"})


@runtime_checkable
class Motion(Protocol):
    """A motion (or gripper action) in progress, advanced by the caller."""

    def step(self) -> bool:
        """Advance one control cycle; return True once the motion is finished."""

    def decelerate(self) -> bool:
        """Brake for one control cycle within the robot's limits; True once still.

        Called while a skill is HOLDING or STOPPING. After the robot is still,
        :meth:`step` may be called again to continue the same motion.
        """

    @property
    def error(self) -> str | None:
        """Why the motion failed (for example a missed grasp), or None."""


@dataclass(frozen=True)
class CameraFrame:
    """One RGB-D image with what is needed to turn pixels into world points."""

    rgb: Any  # numpy uint8 array, H x W x 3
    depth: Any  # numpy float32 array, H x W, metres along the optical axis
    intrinsics: tuple[float, float, float, float]  # fx, fy, cx, cy in pixels
    camera_pose: Pose  # optical frame in the world (z forward, x right, y down)
    time: float = 0.0


@dataclass(frozen=True)
class GripperState:
    """Finger opening (m), squeezing force (N) and whether an object is held."""

    width: float
    force: float
    holding: bool


@dataclass(frozen=True)
class RobotInfo:
    """What a robot says about itself: shown by the CLI and checked by skills."""

    name: str
    joint_names: tuple[str, ...]
    joint_limits: tuple[tuple[float, float], ...]
    joint_speed_limits: tuple[float, ...]
    capabilities: frozenset[str] = field(default_factory=frozenset)
    max_tcp_speed: float = 1.0  # m/s


@runtime_checkable
class Robot(Protocol):
    """A robot (simulated or real) as the skills see it.

    A robot may also answer reachability before motion (:class:`ReachQuery`,
    ``reachable(pose) -> str | None``); ask through :func:`reach_problem`.
    """

    info: RobotInfo

    def joint_positions(self) -> Sequence[float]:
        """Current joint positions (rad)."""

    def tcp_pose(self) -> Pose:
        """Current pose of the tool centre point."""

    def move_joints(self, target: Sequence[float], velocity: float) -> Motion:
        """Plan a joint-space motion; ``velocity`` is a fraction (0, 1] of the limits.

        Raises :class:`repac_core.errors.RobotError` before moving when the target
        is outside the joint limits.
        """

    def move_to_pose(self, pose: Pose, velocity: float) -> Motion:
        """Plan a motion that brings the TCP to ``pose`` (joint-interpolated).

        ``velocity`` is the TCP speed in m/s. Raises ``RobotError`` before moving
        when the pose is unreachable or the speed exceeds the robot's limit.
        """

    def move_linear(self, pose: Pose, velocity: float) -> Motion:
        """Plan a straight-line TCP motion to ``pose`` at ``velocity`` m/s."""

    def grip(self, width: float, force: float) -> Motion:
        """Move the fingers towards ``width`` (m), squeezing with at most ``force`` N."""

    def gripper_state(self) -> GripperState:
        """Finger opening, force and grasp detection."""

    def capture(self, camera: str) -> CameraFrame:
        """Render or grab one RGB-D frame from the named camera."""


@runtime_checkable
class ReachQuery(Protocol):
    """What a robot may add to :class:`Robot`: "can you reach this pose?", asked before anything moves.

    Separate from :class:`Robot` so that robots without it still satisfy the interface;
    ask through :func:`reach_problem`, which treats a robot without it as "unknown,
    assume yes". Plan checks (``repac run PLAN --check``) and the motion skills'
    validation use it to name an unreachable pose before the arm moves.
    """

    def reachable(self, pose: Pose) -> str | None:
        """None if the TCP can reach ``pose`` (position and tool orientation) from where the
        arm is now, else the reason (for example "1.20 m from the shoulder, reach 0.95 m").
        Must not move the robot or change its state."""


def reach_problem(robot: Any, pose: Pose) -> str | None:
    """Why ``robot`` cannot reach ``pose``, or None if it can or cannot tell (no :class:`ReachQuery`)."""
    return robot.reachable(pose) if isinstance(robot, ReachQuery) else None


@runtime_checkable
class Checkpointing(Protocol):
    """What a robot may add to :class:`Robot`: its whole state saved and put back (a simulator).

    The execution record (:mod:`repac_core.record`) saves a checkpoint with each step's
    start and each blackboard write of a task, in the same SQLite transaction, so that
    ``--resume`` after a crash finds the world where the blackboard says it is. A real
    robot cannot be put back into a state and does not offer this: it resumes from the
    world as it is (re-read), its steps' preconditions re-checked.
    """

    def checkpoint(self) -> bytes:
        """The robot's (and its world's) whole state, self-describing: which model it is of,
        so that :meth:`restore_checkpoint` can refuse another one. Must not change the state."""

    def restore_checkpoint(self, checkpoint: bytes) -> None:
        """Put the state of ``checkpoint`` back. A checkpoint of another model raises
        :class:`repac_core.errors.CheckpointError` naming both, the state left unchanged."""


def checkpointer(robot: Any) -> Checkpointing | None:
    """``robot`` if it can save and restore its state (:class:`Checkpointing`), else None."""
    return robot if isinstance(robot, Checkpointing) else None
