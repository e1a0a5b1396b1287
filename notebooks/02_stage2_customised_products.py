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
# # Stage 2: customised products with the skills blackboard
#
# **What this stage adds.** The *skills blackboard*: object-centred shared memory. Every brick, storage slot,
# assembly location, the gripper and the brick types are objects with an id, a type and parameters (pose,
# brick type, colour, where a brick lies, what a slot holds). Skills that declare **objects** in their description
# read the objects' parameters from the blackboard at STARTING and write their results back at COMPLETING, in one
# transaction. The board is a SQLite file: the next run continues where this one stopped.
#
# **What you write.** An action plan that *names objects* -- "pick brick 3 from slot 2" -- instead of poses:
# three steps per brick (Table 3 of the REpac paper), `assign_target` (choose a brick of the wanted type and
# colour), `pick_brick`, `assemble_brick`. And a few lines of configuration switch the stage on: the
# blackboard, and the knowledge base through which the skills read their preconditions and effects (the
# planning domain and its symbol map, the same files stage 3 plans with; no planner yet):
#
# ```toml
# [application]
# stage = 2
# [components.blackboard]
# path = "repac-state.sqlite"
# [components.knowledge_base]
# domain = "../planning/domain.pddl"
# symbols = "../planning/symbols.yaml"
# ```
# No skill and no core code changes; the stage-1 primitives are reused inside the new composite skills.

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
from repac_app_lego.stage2 import POSITION_TOLERANCE, ROTATION_TOLERANCE, Stage2, make_application
from repac_app_lego.stage2_products import load_data
from repac_app_lego import stage2_products as product_data
from repac_skills_lego.geometry import centre_on
from repac_cell_mujoco.routines import placement_error

data = load_data(LEGO)
state = Path(tempfile.mkdtemp(prefix="repac-nb-")) / "repac-state.sqlite"   # a new blackboard file
app, cell = make_application(manager, state, data)          # stage 2: [components.blackboard] switched on
board = app.services["blackboard"].board
print("stage", app.config.stage, "services:", ", ".join(app.services), "| blackboard file:", state)

# %% [markdown]
# ## The object-centred skills
#
# `pick_brick` is a state machine over the stage-1 primitives; its description names its objects, the object
# parameters it reads, the object results it writes, and preconditions and effects (used by stage 3).

# %%
from repac_core.showing import format_description
print(format_description(manager.describe("pick_brick")))

# %% [markdown]
# ## What you write: a plan that names objects
#
# `domains/lego/stage2/plans/cross.yaml`: no pose anywhere. `$assign_1.brick` forwards the brick that
# `assign_target` chose to the next steps.

# %%
stage = Stage2(app, cell, data, out=print)
names = stage.default_products()                 # the next two products not built yet
plans = stage.load_plans(names)
stage.prepare(plans)                             # check every plan on a copy of the board, then seed it
stage.restore_scene()                            # bricks where the blackboard says
print(open(data.plan_path(names[0])).read())

# %% [markdown]
# ## The dashboard, now with the blackboard
#
# The **Blackboard** tab lists every object, updated live while the skills write (select an object to edit its
# parameters: an edit is a transaction like any skill's). Query it from code as well:

# %%
dash = Dashboard(app, cell=cell, plans={p.name: p for p in plans}, pace=PACE)
print(len(board), "objects of types", ", ".join(sorted(board.types())))
free_2x4 = board.query("brick", brick_type="brick_2x4", assembled=False)
print("2x4 bricks not assembled yet:", ", ".join(b.id for b in free_2x4))
dash

# %% [markdown]
# ## Build the products and measure them
#
# Each plan runs through the dashboard's task panel. The bricks' poses come from the blackboard; every placement is
# measured in the simulation against its assembly location.

# %%
before = {o.id: o for o in board}
runs = []
for plan in plans:
    task = dash.tasks.run(plan)
    dash.tasks.wait()
    cell.settle(0.2)
    for step in product_data.assembly_steps(data, plan.name):
        brick = board.get(step.location).get("holds")
        half = data.bricks["types"][step.brick_type]["half_size"]
        error, angle = placement_error(cell, brick, centre_on(step.support, half))
        source = task.results[f"assign_{step.index + 1}"]["location"]
        runs.append((plan.name, step.index + 1, brick, source, step.location, error * 1e3, angle))
    print(f"{plan.name}: {task.status} in {task.finished - task.started:.1f} s wall")
for r in runs:
    print("{:7} #{} {:8} from {:13} to {:21} {:6.3f} mm {:6.3f} deg".format(*r))
assert all(r[5] <= POSITION_TOLERANCE * 1e3 and r[6] <= ROTATION_TOLERANCE for r in runs)
changed = [o.id for o in board if before.get(o.id) != o]
print(f"the skills changed {len(changed)} objects on the blackboard:", ", ".join(changed))

# %%
fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.5))
labels = [f"{r[0]} #{r[1]}\n{r[2]}" for r in runs]
a1.bar(labels, [r[5] for r in runs]); a1.axhline(POSITION_TOLERANCE * 1e3, color="r", ls="--", label=f"tolerance {POSITION_TOLERANCE * 1e3:g} mm")
a1.set_yscale("log"); a1.set_ylabel("position error (mm)"); a1.legend()
slots = board.query("storage_slot")
a2.bar(["filled", "empty"], [sum(s.get("holds") is not None for s in slots), sum(s.get("holds") is None for s in slots)],
       color=["tab:green", "tab:gray"])
a2.set_title("buffer storage after the run (from the blackboard)")
fig.tight_layout(); plt.show()
_ = cell.run(cell.move_joints(cell.camera_clear, 1.0)); dash.cell_view.update()
fig, ax = plt.subplots(figsize=(7, 5)); show_frame(cell, ax=ax, title="stage 2: customised products"); plt.show()

# %% [markdown]
# ## What the record says: a timeline, and a replay
#
# Every task is recorded in the blackboard's file (the *execution record*): its steps with their parameters and
# results, every skill state change, the holds and stops, and the blackboard changes the skills made, with times.
# The dashboard's **Timeline** tab shows a recorded task (the file alone is enough: a task of a process long gone
# shows the same). Its player steps through the recorded moments: the step running, the skills' states, the
# blackboard as it was then, and the bricks at their recorded poses in the 3D view (**Live** shows the cell again).
# The arm is not in the record: it stays where it is.

# %%
tl = dash.timeline.select(task.record_id)             # the last product built
for s in tl.steps:
    print(f"{s.id:11} {s.skill:15} {s.start - tl.start:6.3f} .. {s.end - tl.start:6.3f} s  {s.status}  {s.results}")
pick = tl.steps[1]
dash.timeline.slider.value = tl.frame(pick.end)       # just after the first pick: the brick in the gripper
brick = pick.parameters["brick"]
print(f"at {pick.end - tl.start:.3f} s {brick} is", tl.board_at(pick.end)[brick].parameters["location"])
dash.timeline.widget

# %% [markdown]
# ## Skill reuse across the stages (Fig. 6 of the paper)
#
# Which skills each stage's plans use, with the subordinate skills of the composites: stage 2 reuses the
# stage-1 motion primitives (`grip`, `move_to_pose`, `move_linear`) inside `pick_brick` and `assemble_brick`; only the composites and `assign_target` are new.

# %%
from repac_core.reuse import format_reuse, reuse_report
stage1_plans = [app.load_plan(LEGO / "products" / f"{n}.yaml") for n in ("tower", "bridge", "pyramid")]
stage2_plans = [app.load_plan(p) for p in sorted((LEGO / "stage2" / "plans").glob("*.yaml"))]
reuse = reuse_report([("stage 1", stage1_plans), ("stage 2", stage2_plans)], manager.skill_class)
print(format_reuse(reuse))
fig, ax = plt.subplots(figsize=(6, 2.5))
ax.barh([r.stage for r in reuse], [len(r.reused) for r in reuse], color="tab:blue", label="reused")
ax.barh([r.stage for r in reuse], [len(r.new) for r in reuse], left=[len(r.reused) for r in reuse],
        color="tab:orange", label="new")
ax.set_xlabel("skills used"); ax.invert_yaxis(); ax.legend(); fig.tight_layout(); plt.show()

# %% [markdown]
# ## The board persists
#
# The blackboard is a SQLite file written through on every transaction. A new application on the same file
# continues where this one stopped (the next products, from the bricks left in the storage).
#
# ## Your turn
#
# The next product starts below and this cell returns at once: watch the **Blackboard** tab update live while
# the skills write, press **Hold** / **Unhold** / **Stop**, or edit an object on the board.

# %% tags=["interactive"]
more = [n for n in stage.default_products() if n not in names][:1]
if more:
    next_plans = stage.load_plans(more); stage.prepare(next_plans)
    dash.tasks.sources.update({f"plan: {p.name}": ("plan", p) for p in next_plans})
    dash.tasks.choose.options = list(dash.tasks.sources)
    dash.cell_view.pace = 1.0                  # real time, to watch it
    task = dash.tasks.run(next_plans[0])
    print(f"task {task.id} {task.status}: {next_plans[0].name} -- the kernel is free -- use the buttons above")
