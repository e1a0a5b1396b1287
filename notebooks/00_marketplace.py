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
# # The skills marketplace: browse, inspect and install skills
#
# Skills ship as separate pip-installable packages. The **marketplace** is a package index on disk
# (`skill-repo/`, PEP 503 with sha256 fragments and PEP 658 metadata) plus a **catalogue** of every published
# skill's *description* -- so you can browse and compare skills **before installing them, without running any
# skill code**. The same folder can be served over HTTP for several robots (`repac market serve`, 127.0.0.1).
#
# | command | what it does |
# |---|---|
# | `repac market publish plugins/NAME` | build the package, read its skills' descriptions, add both to the index |
# | `repac market search TEXT` | skills whose name or description holds TEXT (catalogue only) |
# | `repac market show NAME` | a skill's description laid out like the paper's Tables 1 and 2, versions, compatibility |
# | `repac market install NAME` | check compatibility, download, verify sha256, `pip install` |
#
# This notebook uses the Python API behind those commands.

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
# ## A marketplace to browse
#
# `skill-repo/` is filled by `nox -s publish` (its contents are build output, not in git). If it is empty here,
# we publish two packages of this checkout into a fresh index of our own.

# %%
import tempfile, time
from repac_core.market.catalogue import Catalogue
from repac_core.market.index import Index
from repac_core.market.publish import publish

repo = ROOT / "skill-repo"
if (repo / "catalogue.json").is_file():
    index = Index(repo)
else:
    index = Index(Path(tempfile.mkdtemp(prefix="repac-market-")) / "skill-repo")
    started = time.perf_counter()
    published = publish([ROOT / "plugins" / "repac-skills-basic", ROOT / "plugins" / "repac-skills-lego"], index,
                        isolation=False, say=lambda line: None)
    print(f"published {', '.join(str(r) for r in published)} in {time.perf_counter() - started:.1f} s")
catalogue = Catalogue.load(index)
for release in catalogue.latest():
    print(f"{release.name} {release.version}: {release.summary}\n    skills: "
          f"{', '.join(s.name for s in release.skills) or '-'}; needs repac{release.requires_core}")

# %% [markdown]
# ## Browse by description
#
# Searching reads only `catalogue.json`: no package is imported, no skill code runs.

# %%
from repac_core.showing import format_description
for release, skill in catalogue.search("brick"):
    print(f"{skill.name if skill else '-':16} {release.name:20} {skill.description if skill else release.summary}")
print()
release = catalogue.skill_releases("pick_brick")[-1]
skill = next(s for s in release.skills if s.name == "pick_brick")
print(format_description(skill))

# %% [markdown]
# ## Installing
#
# `install` resolves the package and its marketplace dependencies, checks that the installed repac core and the
# robot's capabilities fit, downloads the wheels, verifies their sha256 and hands pip only those local files.
# Here everything is installed already (this notebook runs in the development environment), so we ask for a
# **dry run**: the checks run, nothing is installed.

# %%
from repac_core.market.install import install
would = install(["repac-skills-lego"], index, manager, dry_run=True, say=print)
print("would install:", ", ".join(str(r) for r in would) or "nothing")

# %% [markdown]
# ## What is installed here
#
# After an install, the skills manager finds the new skills at the next start-up through their entry points
# (nothing to edit): every skill, robot, planner and plugin, with its load status and the reason when it failed.
# Pick a skill to read its description.

# %%
SkillsView(manager).widget

# %%
by_dist = {}
for entry in manager.skills.values():
    by_dist.setdefault(entry.plugin.distribution or "repac (built in)", []).append(entry.name)
fig, ax = plt.subplots(figsize=(7, 2.8))
names = sorted(by_dist)
ax.barh(names, [len(by_dist[n]) for n in names], color="tab:blue")
for i, n in enumerate(names):
    ax.text(len(by_dist[n]) + 0.1, i, ", ".join(sorted(by_dist[n])), va="center", fontsize=8)
ax.set_xlabel("skills"); ax.set_title("installed skills by package"); ax.set_xlim(0, max(map(len, by_dist.values())) + 6)
fig.tight_layout(); plt.show()
