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
# # Order picking: a second application on the same cell
#
# The LEGO application (notebooks 01-03) builds products and refills a storage. **Order picking** runs on the very
# same simulated hardware -- arm, gripper, camera -- with another table layout: mixed bricks lie on the table, and
# an *order* says how many bricks of which type and colour go into which order tray.
#
# **What it reuses, unchanged.** The motion primitives, `pick_brick` and `place_brick` (repac-skills-lego),
# `detect_bricks` (repac-skills-vision), the planners, the robot. **What it adds.** One skill, `assign_item`
# (repac-skills-sorting: a brick of a type and colour lying on the table), and its own application package
# (`plugins/repac-app-sorting`): the orders, its PDDL domain and symbol map, the mission, the judge.
#
# **What you write.** An order (`domains/sorting/orders/example.yaml`), and at stage 3 only the goal:
# `(forall (?s - open_slot) (location-filled ?s))`, "every open order is complete".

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

# %%
import tempfile
from repac_app_sorting import run as sorting
from repac_app_sorting.data import Files
from repac_app_sorting.orders import plan_text

files = Files(ROOT / "domains" / "sorting")
print(files.example_order.read_text())
state = Path(tempfile.mkdtemp(prefix="repac-nb4-")) / "repac-sorting.sqlite"
run = sorting.SortingRun(manager, files, files.example_order, 3, state)   # every check, before anything is built
print(f"{len(run.orders)} orders -> {len(run.slots)} order slots: "
      + ", ".join(f"{s.id} ({s.colour} {s.brick_type})" for s in run.slots))

# %% [markdown]
# ## Stage 2: a plan that names objects
#
# Each ordered brick is three steps: `assign_item` chooses a brick of the wanted type and colour on the table (from
# the blackboard), `pick_brick` and `place_brick` -- the LEGO skills, unchanged -- move it into its compartment.
# No pose anywhere: the skills look them up on the blackboard.

# %%
print("\n".join(plan_text(run.orders, run.slots).splitlines()[:16]), "\n  ...")

# %% [markdown]
# ## The world, and what the robot knows
#
# The cell is built with the order-picking layout (`layout.yaml`, the cell's `layout` key): three empty order trays,
# 24 mixed bricks scattered (seeded). The blackboard starts with the gripper, the brick types, the table area and
# one *order slot* per ordered brick -- but no brick: the camera will find them.

# %%
cell = sorting.make_cell(manager, run.robot_config, seed=0)
app = Application(run.config, manager=manager, robot=cell)
board, kb = app.services["blackboard"].board, app.services["knowledge_base"]
sorting.seed_board(board, run.cell_data, run.orders, run.slots)
start = {n: cell.brick_pose(n) for n in cell.brick_names()}      # the judge's reference (ground truth)
dash = Dashboard(app, cell=cell, plans={"survey": files.survey, "look": files.folder / "look.yaml"},
                 missions={"orders": files.mission}, pace=PACE)
dash

# %%
seen = run.survey(app)          # detect_bricks; then the orders are checked against what the camera saw
fig, ax = plt.subplots(figsize=(7, 5))
show_frame(cell, ax=ax, title=f"overhead camera: {len(seen)} bricks detected on the table")
plt.show()

# %% [markdown]
# ## Stage 3: the mission, planned over the application's own domain
#
# The domain (`domains/sorting/planning/domain.pddl`) narrows the reused skills for this job: `pick_brick` only
# from the table, `place_brick` only into a slot of an open order, of the slot's type (`fits`) and colour
# (`same-colour`). The symbol map types a slot `open_slot` while its order is open. **Plan** in the dashboard
# shows the plan before anything moves; the same through the API:

# %%
print(files.mission.read_text())
dash.tasks.select("mission: orders")
result = dash.tasks.plan_mission()             # the Plan button
print(f"{len(result.plan.steps)} steps planned by {result.backend} in {result.seconds:.3f} s:")
for i, step in enumerate(result.plan.steps, 1):
    print(f"  {i:2}. {step.skill} " + " ".join(f"{k}={v}" for k, v in step.parameters.items()))

# %% [markdown]
# ## Run it, then judge in the simulation
#
# Every ordered brick must lie in its compartment, of its type and colour; no other brick may have moved.

# %%
task = dash.tasks.run(); dash.tasks.wait()     # the Run button: exactly the plan shown above
print(f"plan {task.status}")
cell.settle(0.2)
verdict = sorting.judge(cell, run.slots, start)
print(sorting.format_judgement(verdict))
assert verdict.ok
fig, ax = plt.subplots(figsize=(7, 5))
show_frame(cell, ax=ax, title="the orders packed"); plt.show()

# %% [markdown]
# ## Reuse across applications (Fig. 6, extended)
#
# What order picking uses, against what the LEGO application uses (its plans and the actions of its domain):

# %%
from repac_core.reuse import SkillSet, format_reuse, reuse_report
from repac_core.pddl import Domain

def domain_skills(path):
    return SkillSet(str(path), tuple(sorted(Domain.read(path).actions)))

lego = [app.load_plan(p) for p in [*sorted((LEGO / "products").glob("*.yaml")),
                                   *sorted((LEGO / "stage2" / "plans").glob("*.yaml")),
                                   LEGO / "stage3" / "survey.yaml", LEGO / "stage3" / "look.yaml"]]
lego.append(domain_skills(LEGO / "planning" / "domain.pddl"))
ours = [app.load_plan(files.example_plan), app.load_plan(files.survey), app.load_plan(files.folder / "look.yaml"),
        domain_skills(files.folder / "planning" / "domain.pddl")]
reuse = reuse_report([("lego", lego), ("sorting", ours)], manager.skill_class)
print(format_reuse(reuse))
fig, ax = plt.subplots(figsize=(6.5, 2.2))
ax.barh([r.stage for r in reuse], [len(r.reused) for r in reuse], color="tab:blue", label="reused")
ax.barh([r.stage for r in reuse], [len(r.new) for r in reuse], left=[len(r.reused) for r in reuse],
        color="tab:orange", label="new")
ax.invert_yaxis(); ax.set_xlabel("skills used"); ax.legend(); fig.tight_layout(); plt.show()

# %% [markdown]
# ## Your turn
#
# The `look` plan (up, arm out of the camera's view, detect again) starts below and this cell returns at once; watch
# the **Blackboard** tab: the packed bricks are no longer on the table. Then press **Plan** on `mission: orders`:
# the goal holds, so the plan is empty. Edit the order file and run `repac demo --app sorting --order FILE`.

# %% tags=["interactive"]
dash.cell_view.pace = 1.0
dash.tasks.select("plan: look")
task = dash.tasks.run()
print(f"task {task.id} {task.status}: look -- the kernel is free -- use the buttons above")
