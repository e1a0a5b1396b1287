"""The simulated LEGO cell: a :class:`repac_core.robot.Robot` on MuJoCo.

Control scheme: every arm joint has a PD position servo with velocity
feed-forward (two MuJoCo actuators: ``kp (q_ref - q)`` and ``kv (qdot_ref -
qdot)``), gravity is compensated (``gravcomp``), and the motor's reflected inertia
is modelled as joint armature. The motions add the torque their accelerations need
to the position setpoint (``M qddot / kp``), so the arm tracks its jerk-limited
profiles and stops without waiting long to settle. Trajectories are generated here, evaluated at
every physics step and fed to the servos, so the arm is fully dynamic and every
contact is physical. The gripper is one force-limited position actuator on the
opening width of two coupled slide fingers.

Time: physics advances only while a motion is stepped (``step``/``decelerate``,
one control cycle of ``control_substeps`` physics steps each) or while
:meth:`MujocoCell.settle` runs. Setpoints persist between calls, so a motion
that is no longer stepped leaves the arm holding its last setpoint and the
gripper squeezing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import mujoco
import numpy as np
from dm_control import mjcf
from repac_core.robot import CameraFrame, GripperState, RobotInfo

from . import checkpoint, scene
from . import layout as layout_mod
from .camera import Cameras
from .data import CellData, load_cell_data
from .errors import RobotError
from .kinematics import Kinematics, as_slice
from .motion import ArmMotion, GripMotion, Tail, _CellMotion
from .planner import Blend, Planner
from .plugin import CAPABILITIES
from .poses import Pose, make_pose, split


class MujocoCell:
    """The example cell. Build it with :func:`create` or ``MujocoCell(config)``.

    Config keys (all optional): ``data_dir`` (folder with the YAML files, default
    ``$REPAC_LEGO_DATA``, else the files the package carries), ``layout`` (a layout
    file instead of the folder's ``layout.yaml``), ``seed`` (scatter of the
    loose bricks, default 0), ``name`` (robot name, default the arm's name).
    """

    def __init__(self, config: dict[str, Any] | None = None) -> None:
        config = dict(config or {})
        self.data: CellData = load_cell_data(config.get("data_dir"), config.get("layout"))
        self.seed = int(config.get("seed", 0))
        self.bricks = {b.name: b for b in layout_mod.initial_bricks(self.data, self.seed)}
        self.mjcf_model = scene.build_model(self.data, list(self.bricks.values()))
        self.physics = mjcf.Physics.from_mjcf_model(self.mjcf_model)
        self.model: mujoco.MjModel = self.physics.model.ptr
        self.mjdata: mujoco.MjData = self.physics.data.ptr
        self._setup_indices()
        self._setup_limits(config)
        self.kinematics = Kinematics(self.model, self.info.joint_names, scene.TCP_SITE)
        self.planner = Planner(self.kinematics, self.info, self.speed_limits, self.accel_limits,
                               self._shoulder_and_reach(), self.jerk_limits)
        self.cameras = Cameras(self.model, self.data.cell["camera"])
        self._active: _CellMotion | None = None
        #: The rest of a blended motion that handed over in its zone, for the next motion.
        self._tail: Tail | None = None
        #: Called after every control cycle when set (a viewer's update); None costs nothing.
        self.on_cycle: Callable[[], None] | None = None
        self.reset()
        #: Which model this is (sizes, SHA-256 as built): a checkpoint names the model it is of.
        self.identity = {**checkpoint.model_identity(self.model), "data": str(self.data.folder), "seed": self.seed}

    # -- set-up -----------------------------------------------------------------
    def _setup_indices(self) -> None:
        m = self.model
        names = [j.name for j in self.data.joints]
        self._qadr = as_slice([m.jnt_qposadr[m.joint(n).id] for n in names])
        self._dadr = as_slice([m.jnt_dofadr[m.joint(n).id] for n in names])
        pos_ids = [m.actuator(f"{n}_pos").id for n in names]
        vel_ids = [m.actuator(f"{n}_vel").id for n in names]
        self._act_pos, self._act_vel = as_slice(pos_ids), as_slice(vel_ids)
        self._act_grip = m.actuator(scene.GRIPPER_ACTUATOR).id
        # Both servo sets as one block of ``ctrl`` (scene.py interleaves them), so that a cycle
        # of a tabulated motion writes its setpoints with one assignment of a prepared row.
        block = sorted(pos_ids + vel_ids)
        self._arm_ctrl = as_slice(block)
        self._row_pos = as_slice([block.index(i) for i in pos_ids])
        self._row_vel = as_slice([block.index(i) for i in vel_ids])
        self._finger_q = [m.jnt_qposadr[m.joint(n).id] for n in scene.FINGER_JOINTS]
        self._finger_v = [m.jnt_dofadr[m.joint(n).id] for n in scene.FINGER_JOINTS]
        self._pads = [m.geom(n).id for n in scene.PAD_GEOMS]
        self._gripper_bodies = {m.body(n).id for n in ("gripper", "finger_left", "finger_right")}
        self._geom_body: list[int] = m.geom_bodyid.tolist()
        self._pad_side = {pad: side for side, pad in enumerate(self._pads)}
        self._elliptic = m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        # Views of the model's and data's buffers (fixed for their lifetime), fetched once:
        # every attribute access on MjData/MjModel builds a new array object.
        d = self.mjdata
        self._ctrl, self._qpos, self._qvel = d.ctrl, d.qpos, d.qvel
        self._forcerange = m.actuator_forcerange

    def _setup_limits(self, config: dict[str, Any]) -> None:
        cell, arm, grip = self.data.cell, self.data.cell["arm"], self.data.cell["gripper"]
        joints = self.data.joints
        self.timestep = float(cell["physics"]["timestep"])
        self.substeps = int(cell["physics"]["control_substeps"])
        self.control_period = self.timestep * self.substeps
        self.speed_limits = np.array([j.speed for j in joints])
        self.accel_limits = np.array([j.accel for j in joints])
        self.arm_kp = np.array([j.kp for j in joints])
        # jerk_deg per joint in cell.yaml; a data folder without it: full acceleration in 20 ms
        self.jerk_limits = np.radians([float(j.get("jerk_deg", 50.0 * float(j["accel_deg"]))) for j in arm["joints"]])
        self.settle_tolerance = float(arm["settle_tolerance"])
        self.settle_speed = float(arm["settle_speed"])
        self.settle_timeout = float(arm["settle_timeout"])
        self.gripper_close_speed = float(grip["close_speed"])
        self.gripper_open_speed = float(grip["open_speed"])
        self.gripper_speed_range = tuple(float(v) for v in grip.get("speed_range", (0.02, 0.15)))  # 2F-85
        self.gripper_contact_margin = float(grip.get("contact_margin", 0.002))
        self.gripper_kp = float(grip["kp"])
        self.gripper_stroke = float(grip["stroke"])
        self.force_range = tuple(grip["force_range"])
        self._contact_threshold = float(grip["contact_force_threshold"])
        self.home = np.radians(arm["home_deg"])
        self.camera_clear = np.radians(arm["camera_clear_deg"])
        self.info = RobotInfo(
            name=str(config.get("name", arm["name"])),
            joint_names=tuple(j.name for j in joints),
            joint_limits=tuple((j.lower, j.upper) for j in joints),
            joint_speed_limits=tuple(float(v) for v in self.speed_limits),
            capabilities=CAPABILITIES,
            max_tcp_speed=float(arm["max_tcp_speed"]),
        )

    def reset(self, joints: Sequence[float] | None = None, gripper_width: float | None = None) -> None:
        """Bricks back to their starting poses, arm at ``joints`` (default home), time 0."""
        mujoco.mj_resetData(self.model, self.mjdata)
        q = self.home if joints is None else np.asarray(joints, float)
        width = self.gripper_stroke if gripper_width is None else float(gripper_width)
        self.mjdata.qpos[self._qadr] = q
        for j in self._finger_q:
            self.mjdata.qpos[j] = width / 2
        self._q_ref = q.copy()
        self._width_ref = width
        self._command_arm(q, None)
        self._command_gripper(width)
        self._set_grip_force(float(self.data.cell["gripper"]["default_force"]))
        self._active = None
        self._tail = None
        mujoco.mj_forward(self.model, self.mjdata)

    # -- Robot protocol: state --------------------------------------------------
    def joint_positions(self) -> tuple[float, ...]:
        """Measured joint positions (rad)."""
        return tuple(float(v) for v in self._arm_q())

    def tcp_pose(self) -> Pose:
        """Measured TCP pose (the point between the finger pads)."""
        pos, quat = self.kinematics.fk(self._arm_q())
        return make_pose(pos, quat)

    def gripper_width(self) -> float:
        qpos, (left, right) = self._qpos, self._finger_q
        return float(qpos[left]) + float(qpos[right])

    def gripper_state(self) -> GripperState:
        """Width (m), squeezing force (N, the weaker pad's normal force on the held
        object) and ``holding``: both pads press one object with at least the
        contact threshold."""
        forces = self._pad_forces()
        best = 0.0
        for left, right in forces.values():
            best = max(best, min(left, right))
        width = self.gripper_width()
        holding = best >= self._contact_threshold and width > 5e-4
        return GripperState(width=width, force=best, holding=holding)

    def held_object(self) -> str | None:
        """Name of the body both pads squeeze, or None (for tests and the blackboard)."""
        forces = self._pad_forces()
        if not forces:
            return None
        body, (left, right) = max(forces.items(), key=lambda kv: min(kv[1]))
        if min(left, right) < self._contact_threshold:
            return None
        return self.model.body(body).name

    # -- Robot protocol: motions ------------------------------------------------
    def move_joints(self, target: Sequence[float], velocity: float, zone: float = 0.0,
                    acceleration: float = 1.0) -> ArmMotion:
        """Joint-space straight line to ``target`` at ``velocity`` x the speed limits.

        ``zone`` (m, default 0: stop on the target) lets the motion blend into the next
        arm motion within that radius of its target (see :class:`ArmMotion`);
        ``acceleration`` is the fraction (0, 1] of the declared joint accelerations and jerks.
        """
        return self._arm_motion(self.planner.joint_line(self._plan_start(), target, velocity,
                                                        self._blend(zone, acceleration)))

    def move_to_pose(self, pose: Pose, velocity: float, zone: float = 0.0,
                     acceleration: float = 1.0) -> ArmMotion:
        """Joint-interpolated motion to ``pose``; the TCP never exceeds ``velocity`` m/s."""
        return self._arm_motion(self.planner.to_pose(self._plan_start(), pose, velocity,
                                                     self._blend(zone, acceleration)))

    def move_linear(self, pose: Pose, velocity: float, zone: float = 0.0,
                    acceleration: float = 1.0) -> ArmMotion:
        """Straight TCP line (position linear, orientation slerp) at ``velocity`` m/s.

        A line through the wrist singularity (axis 5 at zero) is allowed but slowed
        down, so that axes 4 and 6 stay within their acceleration limits.
        """
        return self._arm_motion(self.planner.linear(self._plan_start(), pose, velocity,
                                                    self._blend(zone, acceleration)))

    def grip(self, width: float, force: float, speed: float | None = None,
             contact_width: float | None = None) -> GripMotion:
        """Fingers towards ``width`` (m, 0 to the stroke), squeezing with at most ``force`` N.

        ``speed`` (m/s per finger, within the 2F-85's range, default the cell's
        ``close_speed`` / ``open_speed``) is the travel speed; closing with a
        ``contact_width`` (m, the object expected between the pads) the fingers travel
        at ``speed`` to ``contact_margin`` from it and squeeze at ``close_speed``.
        """
        if not (isinstance(width, (int, float)) and 0.0 <= width <= self.gripper_stroke):
            raise RobotError(f"gripper width must be within [0, {self.gripper_stroke}] m, got {width!r}")
        lo, hi = self.force_range
        if not (isinstance(force, (int, float)) and lo <= force <= hi):
            raise RobotError(f"grip force must be within [{lo}, {hi}] N, got {force!r}")
        slow, fast = self.gripper_speed_range
        if speed is not None and not (isinstance(speed, (int, float)) and slow <= speed <= fast):
            raise RobotError(f"finger speed must be within [{slow}, {fast}] m/s (2F-85 data sheet), got {speed!r}")
        if contact_width is not None and not (isinstance(contact_width, (int, float))
                                              and 0.0 <= contact_width <= self.gripper_stroke):
            raise RobotError(f"contact width must be within [0, {self.gripper_stroke}] m, got {contact_width!r}")
        return GripMotion(self, float(width), float(force), None if speed is None else float(speed),
                          None if contact_width is None else float(contact_width))

    def _blend(self, zone: float, acceleration: float) -> Blend:
        previous = self._tail.zone if self._tail is not None else 0.0
        return Blend(zone, previous, acceleration)

    def _plan_start(self) -> np.ndarray:
        """Where the next arm motion starts: the target of a blended motion whose tail is pending
        (the two superpose), else the current setpoint."""
        return self._tail.target if self._tail is not None else self._q_ref

    def _arm_motion(self, plan: tuple[Any, ...]) -> ArmMotion:
        path, limits, blend_s, zone, profile = plan
        return ArmMotion(self, path, limits, blend_s, zone, profile)

    def _take_tail(self) -> Tail | None:
        tail, self._tail = self._tail, None
        return tail

    def capture(self, camera: str) -> CameraFrame:
        """Render an RGB-D frame of the named camera (off-screen, ``MUJOCO_GL=egl``)."""
        if camera not in self.cameras.names:
            raise RobotError(f"unknown camera {camera!r} (cameras: {', '.join(self.cameras.names)})")
        return self.cameras.capture(camera, self.mjdata)

    # -- extras for tests and benchmarks -----------------------------------------
    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.mjdata.time)

    def settle(self, seconds: float) -> None:
        """Let ``seconds`` of simulated time pass, holding every setpoint.

        A motion interrupted this way (not braked first) restarts from rest on its
        path when it is stepped again. The pending tail of a blended motion that has
        finished (its skill completed inside the zone) runs out first: it is the end of
        that motion, a brake onto its target.
        """
        if self._active is not None:
            self._active._interrupt()
        tail, self._tail = self._tail, None
        for _ in range(max(0, round(seconds / self.control_period))):
            row = tail.take() if tail is not None else None
            if row is not None:
                q = tail.target + row[0]
                self._cycle_arm(q, self._arm_rows(q[None, :], row[1][None, :])[0])
                continue
            if tail is not None:
                self._command_arm(tail.target, None)
                tail = None
            self._command_arm(None, None)
            self._cycle()
        if tail is not None:  # not run out: the servos stop the arm where it is
            self._command_arm(self._q_ref, None)

    def run(self, motion: Any, timeout: float = 30.0) -> Any:
        """Step ``motion`` until it finishes; raise RobotError on a timeout."""
        end = self.time + timeout
        while not motion.step():
            if self.time > end:
                raise RobotError(f"motion did not finish within {timeout} s")
        return motion

    def reachable(self, pose: Pose) -> str | None:
        """None if the TCP can reach ``pose`` (tool orientation included) within the joint
        limits, else why (:class:`repac_core.robot.ReachQuery`); nothing moves."""
        return self.planner.reach_problem(pose, self._q_ref)

    def checkpoint(self) -> bytes:
        """The whole state: physics and setpoints (:class:`repac_core.robot.Checkpointing`); nothing changes."""
        return checkpoint.save(self)

    def restore_checkpoint(self, saved: bytes) -> None:
        """Put a :meth:`checkpoint` back; one of another model raises
        :class:`repac_core.errors.CheckpointError` naming both, the cell unchanged."""
        checkpoint.load(self, saved)

    def solve_ik(self, pose: Pose, seed: Sequence[float] | None = None) -> tuple[float, ...]:
        """Joint vector for ``pose`` (nearest to ``seed``, default the current setpoint)."""
        seed_q = self._q_ref if seed is None else np.asarray(seed, float)
        return tuple(float(v) for v in self.planner.solve(pose, seed_q))

    def forward_kinematics(self, joints: Sequence[float]) -> Pose:
        pos, quat = self.kinematics.fk(np.asarray(joints, float))
        return make_pose(pos, quat)

    def brick_names(self) -> list[str]:
        return list(self.bricks)

    def loose_brick_names(self) -> list[str]:
        """The bricks that start loose on the table (after those in the trays)."""
        count = sum(int(b["count"]) for b in self.data.layout["loose"]["bricks"])
        return list(self.bricks)[len(self.bricks) - count:]

    def brick_pose(self, name: str) -> Pose:
        """True pose of a brick (ground truth, not for skills)."""
        adr = self._brick_qadr(name)
        return make_pose(self.mjdata.qpos[adr:adr + 3], self.mjdata.qpos[adr + 3:adr + 7])

    def set_brick_pose(self, name: str, pose: Pose) -> None:
        """Teleport a brick (setting up a scene, never during a grasp); wakes it."""
        self._put_brick(name, pose)
        mujoco.mj_forward(self.model, self.mjdata)

    def scatter_bricks(self, names: Sequence[str], seed: int,
                       region: dict[str, list[float]] | None = None,
                       min_distance: float | None = None) -> dict[str, Pose]:
        """Put ``names`` at seeded random resting poses on the table; returns them.

        All bricks move at once, so none lands inside another's old place.
        """
        types = [self.bricks[n].brick_type for n in names]
        poses = layout_mod.scatter_poses(self.data, types, seed, region, min_distance)
        for name, pose in zip(names, poses, strict=True):
            self._put_brick(name, pose)
        mujoco.mj_forward(self.model, self.mjdata)
        return dict(zip(names, poses, strict=True))

    def _put_brick(self, name: str, pose: Pose) -> None:
        adr = self._brick_qadr(name)
        position, quat = split(pose)
        self.mjdata.qpos[adr:adr + 3] = position
        self.mjdata.qpos[adr + 3:adr + 7] = quat
        dof = self.model.jnt_dofadr[self.model.joint(name).id]
        self.mjdata.qvel[dof:dof + 6] = 0.0

    def locations(self) -> dict[str, layout_mod.Location]:
        return layout_mod.locations(self.data)

    def product_targets(self, product: str) -> list[layout_mod.ProductBrick]:
        return layout_mod.product_targets(self.data, product)

    def _shoulder_and_reach(self) -> tuple[np.ndarray, float]:
        arm = self.data.cell["arm"]
        shoulder = np.array([*arm["base"], self.data.table_top + arm["base_height"]])
        reach = arm["a1"] + arm["a2"] + arm["d4"] + arm["d6"] + self.data.cell["gripper"]["tcp_offset"]
        return shoulder, float(reach)

    # -- controller internals (used by the motions) -------------------------------
    def _activate(self, motion: _CellMotion) -> None:
        self._active = motion

    def _cycle(self) -> None:
        """One control cycle on the setpoints as the caller has set them: the physics steps.

        Setpoints are updated once per cycle (the servos themselves act at every
        physics step); motions command the mid-cycle value of their trajectory.
        """
        self._step_physics(self.substeps)
        if self.on_cycle is not None:
            self.on_cycle()

    def _arm_rows(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Rows of both arm servo setpoints, in the order of ``ctrl``, for the rows of ``q``, ``qdot``."""
        rows = np.empty((len(q), 2 * q.shape[1]))
        rows[:, self._row_pos], rows[:, self._row_vel] = q, qdot
        return rows

    def _cycle_arm(self, q: np.ndarray, row: np.ndarray) -> None:
        """A control cycle commanding the arm ``q``; ``row`` is ``_arm_rows`` of ``q`` and its
        velocity feed-forward. Both arrays nobody writes: they are kept, not copied."""
        self._q_ref = q
        self._ctrl[self._arm_ctrl] = row
        self._step_physics(self.substeps)  # the rest of ``_cycle``, inline: this is the hot path
        if self.on_cycle is not None:
            self.on_cycle()

    def _step_physics(self, nstep: int) -> None:
        mujoco.mj_step(self.model, self.mjdata, nstep)

    def _command_arm(self, q: np.ndarray | None, qdot: np.ndarray | None) -> None:
        """Servo setpoints; None keeps the position setpoint / zeroes the velocity one."""
        if q is not None:
            self._q_ref = np.array(q, dtype=float)  # always a copy
        ctrl = self._ctrl
        ctrl[self._act_pos] = self._q_ref
        ctrl[self._act_vel] = 0.0 if qdot is None else qdot

    def _command_gripper(self, width: float) -> None:
        self._width_ref = float(width)
        self._ctrl[self._act_grip] = self._width_ref

    def _set_grip_force(self, force: float) -> None:
        self._forcerange[self._act_grip] = (-force, force)

    def _arm_q(self) -> np.ndarray:
        return self._qpos[self._qadr].copy()

    def _arm_settled_on_setpoint(self) -> bool:
        # Called every cycle while a motion settles: ufunc reductions, no helper frames.
        if float(_largest(np.abs(self._qpos[self._qadr] - self._q_ref))) > self.settle_tolerance:
            return False
        return float(_largest(np.abs(self._qvel[self._dadr]))) <= self.settle_speed

    def _finger_speed(self) -> float:
        qvel, (left, right) = self._qvel, self._finger_v
        return max(abs(float(qvel[left])), abs(float(qvel[right])))

    def _pad_forces(self) -> dict[int, list[float]]:
        """Per touched body: total normal force from the left and the right pad."""
        d, m = self.mjdata, self.model
        out: dict[int, list[float]] = {}
        if d.ncon == 0:
            return out
        # A handful of contacts: plain Python on one list beats a dozen numpy calls on tiny arrays.
        contact = d.contact
        geoms = contact.geom.tolist()  # (ncon, 2), read at once rather than contact by contact
        elliptic, geom_body, skip, side_of = self._elliptic, self._geom_body, self._gripper_bodies, self._pad_side
        hits: tuple[list[tuple[int, int]], list[tuple[int, int]]] = ([], [])  # per pad: (contact, other geom)
        for i, (g0, g1) in enumerate(geoms):
            if g0 in side_of:
                hits[side_of[g0]].append((i, g1))
            if g1 in side_of:
                hits[side_of[g1]].append((i, g0))
        rows = efc_force = wrench = None
        for side, pad_hits in enumerate(hits):
            for i, other in pad_hits:
                body = geom_body[other]
                if body in skip or body == 0:
                    continue
                if elliptic:  # the first constraint row of an elliptic contact is its normal force
                    if rows is None:
                        rows, efc_force = contact.efc_address.tolist(), d.efc_force
                    row = rows[i]
                    force = abs(float(efc_force[row])) if row >= 0 else 0.0
                else:
                    if wrench is None:
                        wrench = np.zeros(6)
                    mujoco.mj_contactForce(m, d, i, wrench)
                    force = abs(float(wrench[0]))
                out.setdefault(body, [0.0, 0.0])[side] += force
        return out

    def _brick_qadr(self, name: str) -> int:
        if name not in self.bricks:
            raise KeyError(f"unknown brick {name!r}")
        return int(self.model.jnt_qposadr[self.model.joint(name).id])


_largest = np.maximum.reduce  # ``a.max()`` without the Python frame ndarray.max goes through


def create(config: dict[str, Any]) -> MujocoCell:
    """Robot factory registered as ``mujoco_cell``."""
    return MujocoCell(config)
