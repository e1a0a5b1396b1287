"""Measure placement precision and speed of the cell over seeded layouts.

Per seed: build both products from their trays (6 bricks, stacked up to 3
layers), then put each loose brick (seeded random pose on the table) into a free
storage slot of its type. Every brick's final pose is compared to its target.

    MUJOCO_GL=egl python bench/placement.py --seeds 20 [--speed 0.5]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE.parents[2])]

import numpy as np  # noqa: E402

from repac_cell_mujoco import MujocoCell  # noqa: E402
from repac_cell_mujoco.layout import resting_pose  # noqa: E402
from repac_cell_mujoco.routines import RoutineError, pick, place, placement_error  # noqa: E402

DATA = HERE.parents[2] / "domains" / "lego"


def run_seed(seed: int, speed: float) -> tuple[list[tuple[str, float, float]], float, float, int]:
    cell = MujocoCell({"data_dir": str(DATA), "seed": seed})
    steps0 = 0
    targets: dict[str, tuple] = {}
    trays = {"tower": ["brick1", "brick2", "brick3"], "bridge": ["brick4", "brick5", "brick6"]}
    for product, names in trays.items():
        for name, spec in zip(names, cell.product_targets(product), strict=True):
            targets[name] = spec.pose
    slots = [loc for loc in cell.locations().values() if loc.kind == "storage"]
    for name in cell.loose_brick_names():
        kind = cell.bricks[name].brick_type
        slot = next(s for s in slots if s.brick_type == kind)
        slots.remove(slot)
        targets[name] = resting_pose(cell.data, slot, kind)
    wall = time.perf_counter()
    failures = []
    for name, target in targets.items():
        try:
            pick(cell, name, speed=speed)
            place(cell, name, target, speed=speed)
        except RoutineError as e:
            failures.append(f"{name}: {e}")
    cell.settle(0.2)
    wall = time.perf_counter() - wall
    steps = round(cell.time / cell.timestep) - steps0
    errors = [(name, *placement_error(cell, name, target)) for name, target in targets.items()]
    for f in failures:
        print(f"  seed {seed} FAILED {f}")
    return errors, cell.time, wall, steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--speed", type=float, default=0.5, help="carry speed (m/s) of the transfer moves")
    args = parser.parse_args()
    all_errors, sim, wall, steps = [], 0.0, 0.0, 0
    for seed in range(args.seeds):
        errors, s, w, n = run_seed(seed, args.speed)
        all_errors += errors
        sim, wall, steps = sim + s, wall + w, steps + n
        worst = max(errors, key=lambda e: e[1])
        print(f"seed {seed:3d}: worst {worst[0]} {worst[1] * 1e3:.3f} mm, "
              f"max angle {max(e[2] for e in errors):.3f} deg, sim {s:.1f} s, wall {w:.2f} s")
    pos = np.array([e[1] for e in all_errors]) * 1e3
    ang = np.array([e[2] for e in all_errors])
    ok = int(np.sum((pos < 1.5) & (ang < 3.0)))
    print(f"\n{len(pos)} placements, {ok} within 1.5 mm / 3 deg")
    print(f"position error mm: mean {pos.mean():.3f}  p95 {np.percentile(pos, 95):.3f}  max {pos.max():.3f}")
    print(f"angle error deg:   mean {ang.mean():.3f}  p95 {np.percentile(ang, 95):.3f}  max {ang.max():.3f}")
    print(f"sim {sim:.1f} s in wall {wall:.2f} s: {sim / wall:.0f}x real time, {steps / wall:.0f} physics steps/s")
    print(f"per pick-and-place: sim {sim / len(pos):.2f} s, wall {wall / len(pos) * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
