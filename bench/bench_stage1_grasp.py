"""Grasp reliability of the stage-1 product plans with bricks lying off their expected pose.

Measured: rounds of the stage-1 demo's products, run through the installed skills,
the Application's robot and task controllers on the simulated cell, with the plans
for uncertain poses (``products.plan_data(..., centring=True)``: two squeezes 90 deg
apart; the committed plans in domains/lego/products squeeze once, aimed at the
pose the cell puts every brick at, and one squeeze cannot remove an offset along
the jaws' width). Before each round the cell is reset and every tray brick is
moved off the pose the plans expect by a seeded random offset, uniform in +-5 mm
along x and y and +-10 deg in yaw. Each brick is one pick-and-place trial; a trial
fails if its plan fails before placing it or if it ends more than 1.5 mm / 3 deg
from its target pose (measured in the simulation, after 0.2 s of settling).

Baseline, in the same run: one round of the committed (one-squeeze) plans with every
brick at its expected pose.
Target: at most 1 failure in 200 trials.

    MUJOCO_GL=egl python bench/bench_stage1_grasp.py [--trials 200] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from _timing import verdict  # noqa: E402
from repac_app_lego import products  # noqa: E402
from repac_app_lego.demo import prepare, run_products  # noqa: E402
from repac_cell_mujoco.poses import make_pose, quat_mul, split, yaw_quat  # noqa: E402

from repac_core import SkillsManager  # noqa: E402
from repac_core.app import Application  # noqa: E402

OFFSET = 0.005  # m, along x and y each
YAW = math.radians(10.0)
MAX_FAILURES = 1


def offset_bricks(cell, stage, rng: np.random.Generator) -> dict[str, tuple[float, float, float]]:
    """Move every brick the plans pick off its expected pose; returns (dx mm, dy mm, yaw deg)."""
    offsets = {}
    for name in stage.plans:
        for part in products.parts(stage.data, name):
            dx, dy = rng.uniform(-OFFSET, OFFSET, 2)
            yaw = rng.uniform(-YAW, YAW)
            position, quat = split(part.expected)
            cell.set_brick_pose(part.brick, make_pose(position + [dx, dy, 0.0], quat_mul(quat, yaw_quat(yaw))))
            offsets[part.brick] = (dx * 1e3, dy * 1e3, math.degrees(yaw))
    return offsets


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    manager = SkillsManager()
    manager.load()
    stage = prepare(manager)
    cell = manager.make_robot("mujoco_cell", {"data_dir": str(stage.data.folder)})
    app = Application(manager=manager, robot=cell)
    per_round = sum(len(products.parts(stage.data, n)) for n in stage.plans)
    rounds = math.ceil(args.trials / per_round)
    rng = np.random.default_rng(args.seed)
    wall = time.perf_counter()
    try:
        baseline = run_products(app, cell, stage)
        stage.plans = {name: app.parse_plan(products.plan_data(stage.data, name, centring=True))
                       for name in stage.plans}
        rows, failures = [], []
        for k in range(rounds):
            cell.reset()
            offsets = offset_bricks(cell, stage, rng)
            result = run_products(app, cell, stage)[: args.trials - len(rows)]
            rows += result
            for r in result:
                if not r.ok:
                    failures.append((k, r, offsets[r.part.brick]))
            print(f"round {k + 1:3d}/{rounds}: {len(rows):4d} trials, {len(failures)} failed "
                  f"(wall {time.perf_counter() - wall:6.1f} s)", flush=True)
    finally:
        app.close()
    placed = [r for r in rows if r.placed]
    pos = np.array([r.position_error for r in placed]) * 1e3
    rot = np.array([r.rotation_error for r in placed])
    base_pos = np.array([r.position_error for r in baseline]) * 1e3
    print(f"\nbench_stage1_grasp: {len(rows)} pick-and-place trials through the stage-1 plans, bricks up to "
          f"+-{OFFSET * 1e3:g} mm (x and y) and +-{math.degrees(YAW):g} deg off the expected pose")
    for k, r, (dx, dy, yaw) in failures:
        why = "not placed (plan failed)" if not r.placed else \
            f"{r.position_error * 1e3:.3f} mm / {r.rotation_error:.3f} deg"
        print(f"  FAILED round {k + 1} {r.product} brick {r.part.index + 1} ({r.part.brick}) offset "
              f"({dx:+.2f} mm, {dy:+.2f} mm, {yaw:+.2f} deg): {why}")
    print(f"  failures            {len(failures)} of {len(rows)}  (target <= {MAX_FAILURES})")
    if len(pos):
        print(f"  position error mm   mean {pos.mean():.3f}  p95 {np.percentile(pos, 95):.3f}  max {pos.max():.3f}")
        print(f"  rotation error deg  mean {rot.mean():.3f}  p95 {np.percentile(rot, 95):.3f}  max {rot.max():.3f}")
    ok_base = sum(r.ok for r in baseline)
    print(f"  baseline (no offset, {len(baseline)} bricks): {ok_base} placed within tolerance, position mean "
          f"{base_pos.mean():.3f} mm, max {base_pos.max():.3f} mm; offset max / baseline max = "
          f"{(pos.max() / base_pos.max()) if len(pos) else float('nan'):.2f}x")
    print(f"  wall {time.perf_counter() - wall:.1f} s")
    print(verdict(len(failures) <= MAX_FAILURES,
                  f"grasp reliability: {len(failures)} failure(s) in {len(rows)} offset trials "
                  f"(target <= {MAX_FAILURES})"))


if __name__ == "__main__":
    main()
