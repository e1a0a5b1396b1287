"""Raw speeds of the cell: physics steps, control cycles, IK, camera frames.

    MUJOCO_GL=egl python bench/speed.py
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE.parents[2])]

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from repac_cell_mujoco import MujocoCell  # noqa: E402

DATA = HERE.parents[2] / "domains" / "lego"


def timed(label: str, count, unit: str, fn) -> None:
    """Time ``fn``; ``count`` is the number of ``unit`` it ran, or a function returning it
    after the run (what was measured, not what was meant to run)."""
    start = time.perf_counter()
    fn()
    wall = time.perf_counter() - start
    count = count() if callable(count) else count
    print(f"{label:<44s} {count / wall:>10.0f} {unit}/s  ({count} in {wall * 1e3:.0f} ms, {wall / count * 1e3:.3f} ms each)")


def main() -> None:
    start = time.perf_counter()
    cell = MujocoCell({"data_dir": str(DATA)})
    print(f"{'build the cell':<44s} {(time.perf_counter() - start) * 1e3:>10.0f} ms")
    cell.settle(1.0)  # let the bricks fall asleep
    m, d = cell.model, cell.mjdata
    print(f"awake trees after 1 s: {d.ntree_awake} of {m.ntree}")
    timed("mj_step, arm holding, bricks resting", 5000, "steps", lambda: [mujoco.mj_step(m, d) for _ in range(5000)])
    cycles = [0]

    def count_cycle() -> None:
        cycles[0] += 1

    cell.on_cycle = count_cycle  # counts the control cycles really run (settle, the motion)
    timed(f"settle(): Python control cycle ({cell.substeps} steps)", lambda: cycles[0], "cycles",
          lambda: cell.settle(10.0))
    motion = cell.move_joints(np.radians([40, 20, -10, 30, 60, 20]), 1.0)
    cycles[0] = 0

    def move() -> None:
        while not motion.step():
            pass

    start = time.perf_counter()
    move()
    wall = time.perf_counter() - start
    cell.on_cycle = None
    print(f"{'move_joints stepped to the end':<44s} {cycles[0] / wall:>10.0f} cycles/s  "
          f"(sim {cycles[0] * cell.control_period:.2f} s in wall {wall * 1e3:.0f} ms)")
    pose = cell.tcp_pose()
    target = (pose[0], pose[1] - 0.1, pose[2] - 0.1, *pose[3:])
    timed("solve_ik from the current setpoint", 200, "solves", lambda: [cell.solve_ik(target) for _ in range(200)])
    timed("plan move_linear over 0.14 m", 50, "plans", lambda: [cell.move_linear(target, 0.5) for _ in range(50)])
    frame = cell.capture("overhead")
    height, width = frame.rgb.shape[:2]  # the size rendered, not a number written here
    timed(f"capture RGB + depth {width}x{height}", 50, "frames", lambda: [cell.capture("overhead") for _ in range(50)])


if __name__ == "__main__":
    main()
