# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Stage 1: predefined products from action plans
#
# **What this stage adds.** Skills, the skills manager, the robot controller and the task controller: the
# smallest repac application. No blackboard, no knowledge base, no planner is loaded.
#
# **What you write.** An *action plan*: an ordered list of skill calls with **every parameter written out**:
# joint targets, TCP poses (x, y, z, qw, qx, qy, qz in metres, world frame), speeds, gripper widths and forces.
# The robot does exactly what the plan says; if a brick is not where the plan expects it, the plan
# does not know.
#
# Here the plans build three predefined LEGO products (tower, bridge, pyramid) from the parts trays of the
# simulated cell (MuJoCo: an IRB 140-like arm, a 2F-85-like gripper, physical grasping by contact and friction).

# %%
import os
os.environ.setdefault("MUJOCO_GL", "egl")     # off-screen rendering of the simulated cell
from pathlib import Path

ROOT = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "domains" / "lego").is_dir())
LEGO = ROOT / "domains" / "lego"             # the cell's data: layout, bricks, products, plans
# The live meshcat view is paced to PACE x real time (0: as fast as the simulation runs).
PACE = float(os.environ.get("REPAC_VIEW_PACE", "1"))

import matplotlib.pyplot as plt
import numpy as np
from repac_core import SkillsManager
from repac_core.app import Application
from repac_dashboard import Dashboard, SkillsView, show_frame

manager = SkillsManager()
report = manager.load()          # every installed plugin registers its skills, robots, planners
print(f"{len(manager.skills)} skills, robots: {', '.join(manager.robots)}; problems: {len(report.failures)}")

# %% [markdown]
# ## The skills this stage uses
#
# Primitive skills from `repac-skills-motion` talk to the robot through the core's robot interface. Each is
# *self-describing*: its description is data (parameters with types, units, defaults) that the dashboard,
# the CLI (`repac skills show NAME`) and the marketplace show without running the skill.

# %%
from repac_core.showing import format_description
print(format_description(manager.describe("move_linear")))
SkillsView(manager).widget

# %% [markdown]
# ## The cell
#
# The robot is a plugin too (`repac-cell-mujoco` registers `mujoco_cell`). The overhead RGB-D camera shows
# the table: three parts trays, the buffer storage, the baseplate and loose bricks.

# %%
cell = manager.make_robot("mujoco_cell", {"data_dir": str(LEGO)})
app = Application(manager=manager, robot=cell)     # stage 1: no [components] at all
print("services:", app.services or "none (stage 1)")
_ = cell.run(cell.move_joints(cell.camera_clear, 1.0))   # arm out of the camera's view for a picture
fig, ax = plt.subplots(figsize=(7, 5)); show_frame(cell, ax=ax, title="overhead camera before the run"); plt.show()
cell.reset()

# %% [markdown]
# ## What you write: an action plan
#
# `domains/lego/products/tower.yaml` (generated from the product data by `python -m repac_app_lego.products`).
# Every brick costs a dozen steps: open, approach, centre the brick with a first squeeze, grasp, lift, carry,
# place, release, retreat -- with every pose spelled out.

# %%
from repac_dashboard import plan_text
PLANS = {name: LEGO / "products" / f"{name}.yaml" for name in ("tower", "bridge", "pyramid")}
tower = app.load_plan(PLANS["tower"])          # checked against the skills' descriptions before anything runs
print(f"{len(tower.steps)} steps, skills: {', '.join(tower.skills)}\n")
print("\n".join(plan_text(tower).splitlines()[:24]), "\n...")

# %% [markdown]
# ## The dashboard
#
# Left: the live meshcat view of the cell (it comes over the notebook's own connection, so it shows on a remote
# kernel too). Right: the task panel -- pick a plan, edit it if you like, **Run**; while it runs, **Hold /
# Unhold / Stop / Abort**, each skill's live PackML state and a progress bar over the plan's steps. The robot controller runs the task on its own thread, so this
# notebook stays usable while the robot works. **Reset** readies the panel after a task has ended.

# %%
dash = Dashboard(app, cell=cell, plans=PLANS, pace=PACE)
dash

# %% [markdown]
# ## Build all three products and measure them
#
# Each plan goes through the dashboard's task panel (watch the progress bar and the PackML states above);
# `wait()` is only here so the measurements below see the finished products. Every brick is then measured in
# the simulation (ground truth, outside the skills) against the product's target pose: pass within
# 1.5 mm and 3 degrees.

# %%
import time
from repac_app_lego import demo, products
from repac_cell_mujoco.routines import placement_error

TOLERANCE_MM, TOLERANCE_DEG = demo.POSITION_TOLERANCE * 1e3, demo.ROTATION_TOLERANCE   # 1.5 mm, 3 degrees
stage1 = demo.prepare(manager, list(PLANS), LEGO)
rows, wall = [], time.perf_counter()
for name, plan in stage1.plans.items():
    task = dash.tasks.run(plan)
    dash.tasks.wait()
    cell.settle(0.2)
    for part in products.parts(stage1.data, name):
        error, angle = placement_error(cell, part.brick, part.target)
        rows.append((name, part.index + 1, part.brick, part.brick_type, part.colour, error * 1e3, angle))
    print(f"{name}: {task.status} in {task.finished - task.started:.1f} s wall, {len(plan.steps)} steps")
print(f"simulated {cell.time:.1f} s in {time.perf_counter() - wall:.1f} s wall")
for row in rows:
    print("{:8} #{} {:8} {:10} {:7} {:7.3f} mm {:6.3f} deg".format(*row))
assert all(r[5] <= TOLERANCE_MM and r[6] <= TOLERANCE_DEG for r in rows), "a brick is off"

# %%
labels = [f"{r[0]} #{r[1]}" for r in rows]
fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.5))
a1.bar(labels, [r[5] for r in rows], color="tab:blue"); a1.axhline(TOLERANCE_MM, color="r", ls="--", label=f"tolerance {TOLERANCE_MM:g} mm")
a1.set_ylabel("position error (mm)"); a1.set_yscale("log"); a1.legend(); a1.tick_params(axis="x", rotation=60)
a2.bar(labels, [r[6] for r in rows], color="tab:green"); a2.axhline(TOLERANCE_DEG, color="r", ls="--", label=f"tolerance {TOLERANCE_DEG:g} deg")
a2.set_ylabel("rotation error (deg)"); a2.set_yscale("log"); a2.legend(); a2.tick_params(axis="x", rotation=60)
fig.suptitle("Stage 1: placement errors measured in the simulation"); fig.tight_layout(); plt.show()

# %%
_ = cell.run(cell.move_joints(cell.camera_clear, 1.0))
fig, ax = plt.subplots(figsize=(7, 5)); show_frame(cell, ax=ax, title="the three products on the baseplate"); plt.show()
dash.cell_view.update()

# %% [markdown]
# ## What stage 1 cannot do
#
# The plans aim at where they *expect* each brick. Nudge one brick before the run and the plan grasps air or
# knocks it over; a new product needs a new plan full of poses. Stage 2 (the next notebook) lets the plan name
# *objects* and look their poses up on a blackboard.
#
# ## Your turn: command the robot while it works
#
# The cell is reset and the tower's plan starts below -- and this cell returns at once. Press **Hold** in the
# dashboard: the running skill brakes and waits in `HELD`; **Unhold** continues on the same path; **Stop** or
# **Abort** ends the plan. Or edit the plan in the editor and **Run** it.

# %% tags=["interactive"]
cell.reset(); dash.cell_view.update()
dash.cell_view.pace = 0.5                      # half real time, to watch it (about 20 s for the tower)
dash.tasks.select("plan: tower")
task = dash.tasks.run()
print(f"task {task.id} {task.status}: the kernel is free -- use the buttons above")
