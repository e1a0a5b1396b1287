"""The simulated cell on real MuJoCo physics: building, kinematics, motions, grasping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from repac_core.robot import Motion, Robot

from repac_cell_mujoco import MujocoCell, RobotError
from repac_cell_mujoco.grasp import above
from repac_cell_mujoco.plugin import repac_register_robots
from repac_cell_mujoco.poses import angle_between, make_pose, quat_mul, slerp, split, yaw_quat
from repac_cell_mujoco.routines import pick, place, placement_error, run_ok


def test_cell_builds_and_bricks_rest(cell: MujocoCell) -> None:
    assert isinstance(cell, Robot)
    assert cell.info.joint_names == ("j1", "j2", "j3", "j4", "j5", "j6")
    assert len(cell.brick_names()) == 14  # 3 trays (3 + 3 + 4) and 4 loose
    before = {n: cell.brick_pose(n) for n in cell.brick_names()}
    cell.settle(0.5)
    for name, pose in before.items():
        assert np.allclose(cell.brick_pose(name)[:3], pose[:3], atol=5e-5), name


def test_plugin_registers_the_cell_factory(data_dir) -> None:
    registered = {}
    repac_register_robots(lambda name, factory: registered.setdefault(name, factory))
    robot = registered["mujoco_cell"]({"data_dir": str(data_dir), "name": "cell1"})
    assert robot.info.name == "cell1"


def test_ik_round_trip(cell: MujocoCell) -> None:
    rng = np.random.default_rng(0)
    lower, upper = np.array(cell.info.joint_limits).T
    for _ in range(20):
        q = rng.uniform(0.7 * lower, 0.7 * upper)
        pose = cell.forward_kinematics(q)
        seed = q + rng.normal(0.0, 0.1, 6)
        solution = cell.solve_ik(pose, seed)
        back = cell.forward_kinematics(solution)
        assert np.allclose(back[:3], pose[:3], atol=1e-6)
        assert math.degrees(_angle(back, pose)) < 1e-3


def _angle(a, b) -> float:
    from repac_cell_mujoco.poses import angle_between

    return angle_between(a[3:], b[3:])


@pytest.mark.parametrize(
    "call",
    [
        lambda c: c.move_joints([0, math.radians(120), 0, 0, 1.5, 0], 0.5),  # j2 above +110 deg
        lambda c: c.move_joints([0, 0, 0, 0, 1.5], 0.5),  # five joints
        lambda c: c.move_joints(c.home, 1.5),  # faster than the limits
        lambda c: c.move_to_pose((1.5, 0.0, 1.0, 0, 1, 0, 0), 0.2),  # out of reach
        lambda c: c.move_to_pose(c.tcp_pose(), 5.0),  # above the TCP speed limit
        lambda c: c.move_linear((1.5, 0.0, 1.0, 0, 1, 0, 0), 0.2),
        lambda c: c.move_linear((0.4, 0.0, 0.9), 0.2),  # not a pose
        lambda c: c.grip(0.2, 20.0),  # wider than the stroke
        lambda c: c.grip(0.0, 500.0),  # more force than allowed
    ],
)
def test_bad_requests_raise_before_moving(cell: MujocoCell, call) -> None:
    q, t = cell.joint_positions(), cell.time
    with pytest.raises(RobotError):
        call(cell)
    assert cell.joint_positions() == q and cell.time == t


def test_unreachable_pose_is_named_in_plain_numbers(cell: MujocoCell) -> None:
    with pytest.raises(RobotError, match=r"pose \(1\.5, 0\.0, 1\.0\) unreachable at \d+% of the line: 1\.\d+ m from the shoulder"):
        cell.move_linear((1.5, 0.0, 1.0, 0, 1, 0, 0), 0.2)


def test_pose_outside_joint_limits_is_refused(cell: MujocoCell) -> None:
    # Within reach, but the tool would point up from below the shoulder: needs j5
    # beyond +-115 deg or j2 below -90.
    with pytest.raises(RobotError, match="unreachable"):
        cell.move_to_pose((0.05, 0.0, 0.78, 1, 0, 0, 0), 0.2)


def test_joint_motion_respects_speed_and_acceleration_limits(cell: MujocoCell) -> None:
    target = np.radians([60, 30, -40, 90, 45, -120])
    motion = cell.move_joints(target, 1.0)
    assert isinstance(motion, Motion)
    refs = []
    while not motion.step():  # the path's setpoints (ctrl adds the torque feed-forward to them)
        refs.append(np.array(cell._q_ref))
    refs = np.array(refs)
    dt = cell.control_period
    vel = np.diff(refs, axis=0) / dt
    acc = np.diff(vel, axis=0) / dt
    assert np.all(np.max(np.abs(vel), axis=0) <= cell.speed_limits * 1.001)
    assert np.all(np.max(np.abs(acc), axis=0) <= cell.accel_limits * 1.01)
    assert np.max(np.abs(np.array(cell.joint_positions()) - target)) < 1e-4


def test_linear_motion_is_straight(cell: MujocoCell) -> None:
    start = np.array(cell.tcp_pose()[:3])
    goal = (*(start + [0.1, -0.15, -0.2]), *cell.tcp_pose()[3:])
    motion = cell.move_linear(goal, 0.5)
    worst, positions = 0.0, []
    while not motion.step():
        p = np.array(cell.tcp_pose()[:3])
        positions.append(p)
        d = p - start
        axis = (np.array(goal[:3]) - start) / np.linalg.norm(np.array(goal[:3]) - start)
        worst = max(worst, float(np.linalg.norm(d - axis * (d @ axis))))
    assert worst < 5e-4
    speed = np.max(np.linalg.norm(np.diff(positions, axis=0), axis=1)) / cell.control_period
    assert speed <= 0.5 * 1.05
    assert np.allclose(cell.tcp_pose()[:3], goal[:3], atol=2e-5)


@pytest.mark.parametrize("offset, turn_deg", [((0.0, 0.0, -0.05), 0.0), ((0.1, -0.15, -0.2), 0.0),
                                              ((0.05, -0.05, -0.1), 40.0), ((0.0, 0.0, 0.0), 90.0)])
def test_planned_line_stays_on_the_line(cell: MujocoCell, offset, turn_deg: float) -> None:
    """Geometry of the plan itself: position linear and orientation slerp at every s, to micrometres."""
    p0, r0 = split(cell.tcp_pose())
    r1 = quat_mul(r0, yaw_quat(math.radians(turn_deg)))
    p1 = p0 + np.array(offset)
    path, *_ = cell.planner.linear(cell._q_ref, make_pose(p1, r1), 0.2)
    for s, q in zip(np.linspace(0.0, 1.0, 401), path.eval_many(np.linspace(0.0, 1.0, 401))[0], strict=True):
        position, quat = cell.kinematics.fk(q)
        assert np.linalg.norm(position - (p0 + s * (p1 - p0))) < 5e-6
        assert angle_between(quat, slerp(r0, r1, float(s))) < 1e-4


@pytest.mark.parametrize("wrist, offset", [(0.1, (0.0, 0.15, 0.0)), (0.2, (0.1, 0.1, -0.1)), (0.3, (0.0, 0.3, 0.0))])
def test_line_near_the_wrist_singularity_is_planned_with_more_knots(cell: MujocoCell, wrist: float, offset) -> None:
    """Axis 5 near zero: the joint rates grow, so the first 50 mm knots miss; denser ones do not."""
    q_mid = np.array(cell.home)
    q_mid[4] = wrist
    p_mid, r_mid = split(cell.forward_kinematics(q_mid))
    start = np.array(cell.solve_ik(make_pose(p_mid - offset, r_mid), q_mid))
    goal = p_mid + offset
    path, *_ = cell.planner.linear(start, make_pose(goal, r_mid), 0.25)
    assert len(path.knots) - 1 > math.ceil(2 * np.linalg.norm(offset) / 0.05)  # refined
    p0 = p_mid - offset
    for s, q in zip(np.linspace(0.0, 1.0, 201), path.eval_many(np.linspace(0.0, 1.0, 201))[0], strict=True):
        assert np.linalg.norm(cell.kinematics.fk(q)[0] - (p0 + s * (goal - p0))) < 5e-6


def test_a_joint_target_is_copied_not_kept(cell: MujocoCell) -> None:
    target = np.array(cell.home) + 0.2
    cell.run(cell.move_joints(target, 0.5))
    target[:] = 0.0  # the caller reuses its array
    cell.settle(0.3)
    assert np.allclose(cell.joint_positions(), np.array(cell.home) + 0.2, atol=1e-4)


@pytest.mark.parametrize("brick, product, index", [("brick2", "tower", 1), ("brick1", "tower", 0)])
def test_pick_and_place_within_tolerance(cell: MujocoCell, brick: str, product: str, index: int) -> None:
    target = cell.product_targets(product)[index].pose
    if index > 0:  # build on a brick already on the plate: put it there directly
        cell.set_brick_pose("brick1", cell.product_targets(product)[0].pose)
    pick(cell, brick)
    place(cell, brick, target)
    cell.settle(0.3)
    error, angle = placement_error(cell, brick, target)
    assert error < 1.5e-3 and angle < 3.0, (error, angle)


def test_hold_mid_motion_then_continue_to_the_same_target(cell: MujocoCell) -> None:
    start = cell.tcp_pose()
    goal = (start[0] + 0.05, start[1] - 0.2, start[2] - 0.25, *start[3:])
    motion = cell.move_linear(goal, 0.8)
    while motion.progress < 0.4:
        assert not motion.step()
    braking = 0
    while not motion.decelerate():
        braking += 1
        assert braking < 200
    held_q = np.array(cell.joint_positions())
    held_s = motion.progress
    assert 0.4 <= held_s < 1.0
    cell.settle(1.0)  # nobody steps: the arm holds still
    assert np.max(np.abs(np.array(cell.joint_positions()) - held_q)) < 2 * cell.settle_tolerance
    p0, p1 = np.array(start[:3]), np.array(goal[:3])
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    worst = 0.0
    while not motion.step():  # continue the same motion, still on the same line
        d = np.array(cell.tcp_pose()[:3]) - p0
        worst = max(worst, float(np.linalg.norm(d - axis * (d @ axis))))
    assert motion.error is None
    assert worst < 5e-4
    assert np.allclose(cell.tcp_pose()[:3], goal[:3], atol=2e-5)


def test_gripper_keeps_the_brick_when_the_motion_is_abandoned(cell: MujocoCell) -> None:
    grasp = pick(cell, "brick2")
    before = np.array(cell.brick_pose("brick2")[:3]) - np.array(cell.tcp_pose()[:3])
    motion = cell.move_to_pose(above(grasp, 0.2), 0.5)
    for _ in range(40):
        motion.step()  # abandoned while moving: an abort
    cell.settle(2.0)
    assert cell.held_object() == "brick2"
    assert cell.gripper_state().holding
    after = np.array(cell.brick_pose("brick2")[:3]) - np.array(cell.tcp_pose()[:3])
    assert np.linalg.norm(after - before) < 1e-3
    assert np.max(np.abs(cell.mjdata.qvel[cell._dadr])) < 1e-3
    with pytest.raises(RobotError, match="superseded"):
        cell.move_joints(cell.home, 0.5) and motion.step()


def test_closing_on_nothing_holds_nothing(cell: MujocoCell) -> None:
    motion = cell.run(cell.grip(0.0, 20.0))
    assert motion.error is None  # whether that is a missed grasp is the skill's call
    assert not cell.gripper_state().holding
    assert cell.gripper_width() < 1e-3


def test_fingers_blocked_by_a_tray_rim_are_an_error(cell: MujocoCell) -> None:
    from repac_cell_mujoco.grasp import grasp_pose

    half = cell.data.brick_types["brick_2x2"].half_size
    grasp = grasp_pose(cell.brick_pose("brick2"), half, 0.007, cell.tcp_pose())
    run_ok(cell, cell.grip(2 * half[1] + 0.016, 20.0))
    run_ok(cell, cell.move_to_pose(above(grasp, 0.05), 0.5))
    run_ok(cell, cell.move_linear(grasp, 0.1))
    motion = cell.run(cell.grip(cell.gripper_stroke, 20.0))  # wide open inside the tray
    assert motion.error and "stalled" in motion.error


def test_camera_frame(cell: MujocoCell) -> None:
    run_ok(cell, cell.move_joints(cell.camera_clear, 1.0))
    frame = cell.capture("overhead")
    # Every loose brick is seen: its top is 9.6 mm nearer than the table.
    for name in cell.loose_brick_names():
        x, y, z = (np.array(cell.brick_pose(name)[:3]) - np.array(frame.camera_pose[:3])) * [1, -1, -1]
        u, v = frame.intrinsics[0] * x / z + frame.intrinsics[2], frame.intrinsics[1] * y / z + frame.intrinsics[3]
        assert float(frame.depth[round(v), round(u)]) == pytest.approx(z - 0.0048, abs=1.5e-3), name
    width, height = cell.data.cell["camera"]["resolution"]
    assert (width, height) == (640, 480)  # domains/lego/cell.yaml: what detect_bricks needs
    assert frame.rgb.shape == (height, width, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.shape == (height, width)
    fx, fy, cx, cy = frame.intrinsics
    # Project a free spot of the table top into the image: its depth is the
    # camera's height above the table.
    from repac_cell_mujoco.poses import mat_from_quat

    position, rotation = np.array(frame.camera_pose[:3]), mat_from_quat(frame.camera_pose[3:])
    x, y, z = rotation.T @ (np.array([0.2, -0.2, cell.data.table_top]) - position)
    u, v = fx * x / z + cx, fy * y / z + cy
    assert z == pytest.approx(1.0)
    assert float(frame.depth[round(v), round(u)]) == pytest.approx(1.0, abs=2e-3)
    # At home the TCP (between the pads) shows up nearer, where it projects.
    cell.reset()
    frame = cell.capture("overhead")
    tcp = np.array(cell.tcp_pose()[:3])
    x, y, z = rotation.T @ (tcp - position)
    assert float(frame.depth[round(fy * y / z + cy), round(fx * x / z + cx)]) < z
    with pytest.raises(RobotError):
        cell.capture("nope")


def test_frames_can_be_captured_from_any_thread(cell: MujocoCell) -> None:
    """The renderer is not bound to the thread that rendered first (the task controller's
    worker thread of each Application captures, then another one does)."""
    import threading

    frames, errors = [], []

    def capture() -> None:
        try:
            frames.append(cell.capture("overhead"))
        except Exception as error:  # noqa: BLE001 - reported below
            errors.append(error)

    for _ in range(2):  # two different threads, one after the other
        worker = threading.Thread(target=capture)
        worker.start()
        worker.join()
    capture()  # and the main thread after them
    workers = [threading.Thread(target=capture) for _ in range(3)]  # and several at once (serialised)
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    assert not errors, errors
    assert len(frames) == 6
    assert all(np.array_equal(f.depth, frames[0].depth) for f in frames)
    done = threading.Thread(target=cell.cameras.close)  # closing from yet another thread works too
    done.start()
    done.join()
    assert cell.capture("overhead").depth.shape == frames[0].depth.shape  # and rendering again after it


def test_installed_plugin_loads_through_the_skills_manager(data_dir) -> None:
    from importlib.metadata import entry_points

    if not any(ep.value == "repac_cell_mujoco.plugin" for ep in entry_points(group="repac")):
        pytest.skip("repac-cell-mujoco is not installed (pip install -e plugins/repac-cell-mujoco)")
    from repac_core.manager import SkillsManager

    manager = SkillsManager()
    manager.load()
    assert "mujoco_cell" in manager.robots
    robot = manager.make_robot("mujoco_cell", {"data_dir": str(data_dir)})
    assert isinstance(robot, Robot)


def test_grip_holds_mid_closing_then_completes_the_grasp(cell: MujocoCell) -> None:
    half = cell.data.brick_types["brick_2x2"].half_size
    from repac_cell_mujoco.grasp import grasp_pose

    grasp = grasp_pose(cell.brick_pose("brick2"), half, 0.007, cell.tcp_pose())
    run_ok(cell, cell.grip(0.04, 20.0))
    run_ok(cell, cell.move_to_pose(above(grasp, 0.05), 0.5))
    run_ok(cell, cell.move_linear(grasp, 0.1))
    motion = cell.grip(0.0, 20.0)
    for _ in range(round(0.24 / cell.control_period)):  # 0.24 s at 50 mm/s: from 40 to 28 mm, not touching yet
        assert not motion.step()
    while not motion.decelerate():
        pass
    width = cell.gripper_width()
    cell.settle(0.5)
    assert abs(cell.gripper_width() - width) < 1e-4
    run_ok(cell, motion)
    assert cell.held_object() == "brick2"
    assert cell.gripper_state().force == pytest.approx(20.0, rel=0.15)


def test_seeded_scatter_is_repeatable_and_bricks_rest(cell: MujocoCell) -> None:
    names = cell.loose_brick_names()
    first = cell.scatter_bricks(names, seed=7)
    assert cell.scatter_bricks(names, seed=8) != first
    again = cell.scatter_bricks(names, seed=7)
    assert first == again
    cell.settle(0.5)
    for name, pose in again.items():
        assert np.allclose(cell.brick_pose(name)[:3], pose[:3], atol=1e-4), name


def test_each_set_holds_the_bricks_of_its_product(cell: MujocoCell) -> None:
    products = cell.data.products
    for name, spec in products["sets"].items():
        in_set = sorted((b["type"], b["colour"]) for b in spec["bricks"])
        needed = sorted((b.brick_type, b.colour) for b in cell.product_targets(spec["product"]))
        assert in_set == needed, name
    storage = [loc for loc in cell.locations().values() if loc.kind == "storage"]
    assert {loc.brick_type for loc in storage} == set(cell.data.brick_types)
