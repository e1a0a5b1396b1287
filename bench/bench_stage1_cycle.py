"""Cycle time per brick of the stage-1 plans, in simulated seconds, vs the IRB 140 data sheet.

Measured (simulated time, through the installed skills and the Application's task
controller on the simulated cell):
  * per brick of the stage-1 demo: from the first step of a brick (opening the
    gripper or the approach) to the end of its last (retreat after release), and
    its breakdown by phase (approach: open, over, down; grasp: the squeezes and
    what lies between them; transfer: lift and carry; place: lower and release;
    retreat) and by skill; also the whole demo's time divided by its bricks;
  * the data sheet's standard cycle run as a plan of primitive skills on the same
    arm: up 25 mm, 300 mm across, down 25 mm and back, at the cell's TCP speed
    limit (1 m/s); with straight lines (move_linear) and with the 300 mm legs
    joint-interpolated (move_to_pose), each once with every corner a stop and once
    blended (zone 12.5 mm, half the 25 mm legs, at the upper corners; the lower
    ones reverse, so they stop).

Baseline: ABB's published standard cycle for the IRB 140, "25 x 300 x 25 mm with
1 kg: 0.85 s" (data sheet ROB0013EN; `standard_cycle` in domains/lego/cell.yaml).
Ratio = simulated / 0.85 s. Targets (issue 16): the standard cycle <= 1.3x the data
sheet; a stage-1 brick <= 3.0 s.

    MUJOCO_GL=egl python bench/bench_stage1_cycle.py
"""

from __future__ import annotations

import os
from collections import defaultdict

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from repac_app_lego import products  # noqa: E402
from repac_app_lego.demo import prepare  # noqa: E402

from repac_core import SkillsManager  # noqa: E402
from repac_core.app import Application  # noqa: E402
from repac_core.task import Progress, TaskStatus  # noqa: E402

DOWN = [0.0, 1.0, 0.0, 0.0]  # tool pointing down


class StepTimes:
    """Simulated seconds of every step, by step id and by skill."""

    def __init__(self, cell, plan) -> None:
        self.cell, self.plan = cell, plan
        self.start: dict[int, float] = {}
        self.took: dict[str, float] = {}
        self.first: dict[str, float] = {}
        self.last: dict[str, float] = {}

    def __call__(self, progress: Progress) -> None:
        step = self.plan.steps[progress.index]
        if progress.status == "started":
            self.start[progress.index] = self.cell.time
            return
        self.took[step.id] = self.cell.time - self.start[progress.index]
        brick = step.id.partition("_")[0]
        self.first.setdefault(brick, self.start[progress.index])
        self.last[brick] = self.cell.time


def run(app, cell, plan) -> StepTimes:
    times = StepTimes(cell, plan)
    app.tasks.on_progress = times
    task = app.run(plan)
    app.tasks.on_progress = None
    if task.status is not TaskStatus.DONE:
        raise RuntimeError(f"{plan.name}: {task.failure}")
    return times


PHASES = {"open": "approach", "over": "approach", "over_centre": "approach", "down_centre": "approach",
          "centre": "grasp", "let_go": "grasp", "up_centre": "grasp", "turn": "grasp", "down": "grasp",
          "grasp": "grasp", "lift": "transfer", "carry": "transfer", "lower": "place", "release": "place",
          "retreat": "retreat"}
"""Plan step (id after ``b<n>_``) -> phase. In the centring plans the second approach (turn, down) is
part of the grasp; in the aimed plans ``down`` is the approach's."""

CYCLE_TARGET, BRICK_TARGET = 1.3, 3.0


def phase_of(step_name: str, centring: bool) -> str:
    return "approach" if step_name == "down" and not centring else PHASES[step_name]


def standard_cycle(app, cell, joint_legs: bool, zone: float = 0.0) -> tuple[float, StepTimes]:
    spec = cell.data.cell["arm"]["standard_cycle"]
    up, across = float(spec["up"]), float(spec["across"])
    z = cell.data.table_top + 0.10
    a, b = [0.42, -across / 2, z], [0.42, across / 2, z]
    speed = cell.info.max_tcp_speed

    def leg(skill: str, p: list[float], blend: float = 0.0) -> dict:
        extra = {"zone": blend} if blend else {}
        return {"skill": skill, "parameters": {"pose": [*p, *DOWN], "velocity": speed, **extra}}

    lift = lambda p: [p[0], p[1], p[2] + up]  # noqa: E731
    across_skill = "move_to_pose" if joint_legs else "move_linear"
    steps = [leg("move_to_pose", a),
             leg("move_linear", lift(a), zone), leg(across_skill, lift(b), zone), leg("move_linear", b),
             leg("move_linear", lift(b), zone), leg(across_skill, lift(a), zone), leg("move_linear", a)]
    plan = app.parse_plan({"name": "standard_cycle", "steps": steps})
    times = run(app, cell, plan)
    return sum(times.took[f"step{i}"] for i in range(2, 8)), times


def main() -> None:
    manager = SkillsManager()
    manager.load()
    stage = prepare(manager)
    cell = manager.make_robot("mujoco_cell", {"data_dir": str(stage.data.folder)})
    app = Application(manager=manager, robot=cell)
    spec = cell.data.cell["arm"]["standard_cycle"]
    reference, zone = float(spec["time"]), 0.5 * float(spec["up"])
    try:
        per_brick, by_skill, by_phase = [], defaultdict(float), defaultdict(float)
        start = cell.time
        for name, plan in stage.plans.items():
            times = run(app, cell, plan)
            for part in products.parts(stage.data, name):
                key = f"b{part.index + 1}"
                per_brick.append(times.last[key] - times.first[key])
            for step in plan.steps:
                if step.id.startswith("b"):
                    by_skill[step.skill] += times.took[step.id]
                    by_phase[phase_of(step.id.partition("_")[2], centring=False)] += times.took[step.id]
        demo_total = cell.time - start
        cycles = {
            "straight lines, stop at every corner": standard_cycle(app, cell, False)[0],
            "300 mm legs joint-interpolated, stop at every corner": standard_cycle(app, cell, True)[0],
            f"straight lines, upper corners blended (zone {zone * 1e3:.1f} mm)": standard_cycle(app, cell, False,
                                                                                               zone)[0],
            f"300 mm legs joint-interpolated, blended (zone {zone * 1e3:.1f} mm)": standard_cycle(app, cell, True,
                                                                                                 zone)[0],
        }
    finally:
        app.close()
    bricks = len(per_brick)
    mean = float(np.mean(per_brick))
    print("bench_stage1_cycle: simulated seconds; baseline: ABB IRB 140 data sheet standard cycle "
          f"(25 x 300 x 25 mm, 1 kg) {reference:.2f} s")
    print(f"  {'what':<66} {'simulated':>10} {'data sheet':>10} {'ratio':>7}")
    rows = [(f"standard cycle at 1 m/s, {what}", value) for what, value in cycles.items()] + [
        (f"per brick, stage-1 plan (mean of {bricks}; min {min(per_brick):.2f}, max {max(per_brick):.2f})", mean),
        (f"per brick, whole demo / bricks ({demo_total:.1f} s / {bricks})", demo_total / bricks),
    ]
    for what, value in rows:
        print(f"  {what:<66} {value:9.2f}s {reference:9.2f}s {value / reference:6.2f}x")
    order = ("approach", "grasp", "transfer", "place", "retreat")
    print("  per brick by phase (mean): " + ", ".join(f"{p} {by_phase[p] / bricks:.2f} s" for p in order)
          + f" (sum {sum(by_phase.values()) / bricks:.2f} s)")
    print("  per brick by skill (mean): "
          + ", ".join(f"{skill} {t / bricks:.2f} s" for skill, t in sorted(by_skill.items(), key=lambda kv: -kv[1])))
    best = min(cycles.values())
    ratio = best / reference
    print(f"{'PASS' if ratio <= CYCLE_TARGET else 'MISS'} arm standard cycle {best:.2f} s = {ratio:.2f}x the "
          f"data sheet's {reference:.2f} s (target <= {CYCLE_TARGET}x)")
    print(f"{'PASS' if mean <= BRICK_TARGET else 'MISS'} per-brick cycle of the stage-1 plans {mean:.2f} s "
          f"(target <= {BRICK_TARGET:.1f} s) = {mean / reference:.1f}x the data sheet's standard cycle "
          "(a brick is an aimed squeeze, a place and four vertical approaches)")


if __name__ == "__main__":
    main()
