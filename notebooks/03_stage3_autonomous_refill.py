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
# # Stage 3: the autonomous storage refill -- give a mission, not a plan
#
# **What this stage adds.** A *symbolic knowledge base* (atoms such as `(brick-at brick2 storage_0_1)` over the PDDL
# domain in `domains/lego/planning/domain.pddl`, kept by tarski and synchronised with the blackboard on every
# change) and a *task planner* (KB state + goal -> PDDL problem -> Fast Downward or pyperplan -> an action plan of
# the skills of the same names). Execution monitoring: when a step fails or the goal does not hold, the robot
# looks again (`look.yaml`) and replans.
#
# **What you write.** A **mission**: only the goal --
# `(forall (?s - storage_slot) (location-filled ?s))`, "every storage slot holds a brick". Plus configuration:
# ```toml
# [application]
# stage = 3
# [components.knowledge_base]
# domain = "domains/lego/planning/domain.pddl"
# symbols = "domains/lego/planning/symbols.yaml"
# [components.planner]
# backend = "fast_downward"
# refresh = "domains/lego/stage3/look.yaml"
# ```
# The skills are the same as in stage 2; their descriptions' preconditions and effects *are* the planning domain.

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
from repac_app_lego import stage3 as s3
from repac_app_lego.stage2_products import load_data

data = load_data(LEGO)
files = s3.stage3_files(data)
cell = manager.make_robot("mujoco_cell", {"data_dir": str(LEGO)})
scene = s3.set_up_scene(cell, data, seed=0, filled=2, extra=1)       # the world (the robot does not know it)
state = Path(tempfile.mkdtemp(prefix="repac-nb3-")) / "repac-stage3.sqlite"
app = s3.make_application(manager, cell, data, state)
board, kb = app.services["blackboard"].board, app.services["knowledge_base"]
s3.seed_board(board, data, scene.stored(cell))      # what the robot knows beforehand: slots, stored bricks, no loose brick
print(f"stage {app.config.stage}: {', '.join(app.services)}; {len(scene.dropped)} bricks dropped in the working area, "
      f"{len(scene.prefilled)} of {scene.slots} slots filled; the KB holds {len(kb.atoms)} atoms")

# %% [markdown]
# ## First, look: an action plan of perception skills
#
# `survey.yaml`: `find_missing_parts` (which slots are empty and what type each takes) and `detect_bricks` (RGB-D
# frame -> brick poses, types and colours, written onto the blackboard, and so into the KB).

# %%
dash = Dashboard(app, cell=cell, plans={"survey": files["survey"], "look": files["look"]},
                 missions={"refill": files["mission"]}, pace=PACE)
dash

# %%
survey = app.load_plan(files["survey"])
task = dash.tasks.run(survey); dash.tasks.wait()
missing, seen = task.results["missing"], task.results["detect"]
print(f"survey {task.status}: missing {missing['by_type']}; detected {seen['count']} brick(s)")
fig, ax = plt.subplots(figsize=(7, 5))
show_frame(cell, ax=ax, title=f"overhead camera: {seen['count']} bricks detected in the working area")
print("\n".join(f"  {b['id']}: {b['colour']} {b['brick_type']} at ({b['pose'][0]:.4f}, {b['pose'][1]:.4f}) m, "
                 f"yaw {b['yaw']:.1f} deg" for b in seen["bricks"]))
plt.show()

# %% [markdown]
# ## The knowledge base sees what the blackboard holds
#
# The **Knowledge base** tab of the dashboard shows the atoms, live. The same from code:

# %%
from collections import Counter
counts = Counter(atom[0] for atom in kb.atoms)
print(", ".join(f"{p}: {n}" for p, n in sorted(counts.items())))
print(sorted(a for a in kb.atoms if a[0] == "brick-at")[:6], "...")

# %% [markdown]
# ## What you write: the mission. The planner writes the plan
#
# In the dashboard, the mission is loaded into the task panel: **Plan** shows the generated action plan (and what
# planning took) *before* anything moves; **Run** runs exactly that plan. The same through the API:

# %%
print(open(files["mission"]).read())
dash.tasks.select("mission: refill")
result = dash.tasks.plan_mission()             # the Plan button
print(f"{len(result.plan.steps)} steps planned by {result.backend} in {result.seconds:.3f} s:")
for i, step in enumerate(result.plan.steps, 1):
    print(f"  {i:2}. {step.skill} " + " ".join(f"{k}={v}" for k, v in step.parameters.items()))

# %%
import time
times = {}
mission = app.planner.load_mission(files["mission"])
for backend in ("fast_downward", "pyperplan"):
    try:
        r = app.planner.plan(mission, backend)
        times[backend] = r.timings | {"steps": len(r.plan.steps)}
    except Exception as error:                 # a backend not installed: say so, plot the others
        print(f"{backend}: {error}")
fig, ax = plt.subplots(figsize=(7, 2.6))
for i, (name, t) in enumerate(times.items()):
    left = 0
    for part, colour in (("problem", "tab:gray"), ("backend", "tab:blue"), ("plan", "tab:green")):
        ax.barh(i, t.get(part, 0), left=left, color=colour, label=part if i == 0 else None); left += t.get(part, 0)
    ax.text(left, i, f"  {left:.2f} s, {t['steps']} steps", va="center")
ax.set_yticks(range(len(times)), list(times)); ax.set_xlabel("planning time (s)")
ax.set_xlim(0, 1.8 * max(sum(t.get(k, 0) for k in ("problem", "backend", "plan")) for t in times.values()))
ax.legend(loc="center right", fontsize=8)
ax.set_title("planning the refill mission"); fig.tight_layout(); plt.show()

# %% [markdown]
# ## Run the plan, then check the storage in the simulation
#
# The planned plan runs through the task panel (Run). If the goal does not hold afterwards -- a grasp missed, a
# brick was not where the camera said -- `app.run_mission` would look again and replan; here we call it only
# if needed. Then every slot is checked against the simulation (ground truth).

# %%
task = dash.tasks.run(); dash.tasks.wait()     # the Run button: exactly the plan shown above
unmet = [str(g) for g in mission.goal if not kb.holds(g)]
print(f"plan {task.status}; goal literals not holding: {len(unmet)}")
if unmet or str(task.status) != "done":
    report = app.run_mission(mission, on_event=print)   # execution monitoring: look again, replan
    print(report.summary())
cell.settle(0.2)
checks = s3.check_storage(cell, data, scene)
print(s3.format_checks(checks))
assert all(c.ok for c in checks)

# %%
fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw={"width_ratios": [1, 1.3]})
a1.bar([c.slot for c in checks], [c.position_error * 1e3 for c in checks],
       color=["tab:gray" if c.prefilled else "tab:blue" for c in checks])
a1.axhline(s3.POSITION_TOLERANCE * 1e3, color="r", ls="--", label="tolerance"); a1.legend()
a1.set_ylabel("position error in the slot (mm)"); a1.tick_params(axis="x", rotation=60)
a1.set_title("storage after the refill (grey: stored before)")
_ = cell.run(cell.move_joints(cell.camera_clear, 1.0)); dash.cell_view.update()
show_frame(cell, ax=a2, title="the storage refilled"); fig.tight_layout(); plt.show()

# %% [markdown]
# ## Skill reuse across the three stages (Fig. 6 of the paper)

# %%
from repac_core.reuse import format_reuse, reuse_report
stage1 = [app.load_plan(LEGO / "products" / f"{n}.yaml") for n in ("tower", "bridge", "pyramid")]
stage2 = [app.load_plan(p) for p in sorted((LEGO / "stage2" / "plans").glob("*.yaml"))]
stage3 = [survey, result.plan, app.load_plan(files["look"])]
reuse = reuse_report([("stage 1", stage1), ("stage 2", stage2), ("stage 3", stage3)], manager.skill_class)
print(format_reuse(reuse))
fig, ax = plt.subplots(figsize=(6.5, 2.6))
ax.barh([r.stage for r in reuse], [len(r.reused) for r in reuse], color="tab:blue", label="reused")
ax.barh([r.stage for r in reuse], [len(r.new) for r in reuse], left=[len(r.reused) for r in reuse],
        color="tab:orange", label="new")
ax.invert_yaxis(); ax.set_xlabel("skills used"); ax.legend(); fig.tight_layout(); plt.show()

# %% [markdown]
# ## Your turn
#
# The survey plan (find the missing parts, detect the bricks again) starts below and this cell returns at once; watch the
# **Blackboard** and **Knowledge base** tabs update. Then load `mission: refill`, press **Plan** (the goal holds:
# an empty plan), or edit the goal.

# %% tags=["interactive"]
dash.cell_view.pace = 1.0
dash.tasks.select("plan: survey")
task = dash.tasks.run()
print(f"task {task.id} {task.status}: survey -- the kernel is free -- use the buttons above")
