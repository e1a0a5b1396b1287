"""``repac skill new NAME``: a skill package that passes its own tests and publishes as it is."""

from __future__ import annotations

import keyword
import re
from pathlib import Path

from .errors import RepacError
from .plugins import core_version

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")

_PYPROJECT = '''\
[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "{dist}"
version = "0.1.0"
description = "The {name} skill for repac robots"
readme = "README.md"
requires-python = ">=3.11"
license = "MIT"
dependencies = ["repac{core}"]

[project.optional-dependencies]
test = ["pytest>=8"]

[project.entry-points.repac]
{package} = "{package}.plugin"

[tool.setuptools.packages.find]
include = ["{package}*"]

[tool.pytest.ini_options]
testpaths = ["tests"]
xfail_strict = true
addopts = "-ra --strict-markers"
filterwarnings = ["error"]
'''

_README = '''\
# {dist}

The `{name}` skill for repac, made by `repac skill new {name}`.

```sh
pip install -e ".[test]" && pytest          # its tests (fixtures of the plugin repac_core.testing)
repac skills show {name}                    # its description, once installed
repac market publish .                      # into the marketplace (./skill-repo or $REPAC_INDEX)
```

Edit `{package}/skills.py`: the description (parameters, results, objects,
preconditions, effects, robot capabilities) and the routines of the acting states.
Raise the version in `pyproject.toml` before publishing again: published versions
are immutable.
'''

_INIT = '''\
"""The ``{name}`` skill."""

from .skills import {cls}

__all__ = ["{cls}"]
'''

_PLUGIN = '''\
"""Entry point of ``{dist}`` (group ``repac``): registers the skill."""

from repac_core import hookimpl

from .skills import {cls}


@hookimpl
def repac_register_skills(register):
    register({cls})
'''

_SKILLS = '''\
"""The ``{name}`` skill: replace the example routines with what it does."""

from __future__ import annotations

from repac_core import Param, PrimitiveSkill, SkillDescription


class {cls}(PrimitiveSkill):
    """An example primitive skill: counts control cycles in EXECUTE, needs no robot."""

    description = SkillDescription(
        name="{name}",
        description="an example skill made by repac skill new: count control cycles, then report how many",
        parameters=(Param("cycles", "int", default=3, description="control cycles to spend in EXECUTE"),),
        results=(Param("cycles_done", "int", description="control cycles spent in EXECUTE"),),
        # capabilities=frozenset({{"gripper"}}),   # robot capabilities the skill needs, if any
    )

    def on_starting(self) -> bool:
        """STARTING: check and prepare from self.parameters; raise to abort."""
        if self.parameters["cycles"] < 1:
            raise ValueError("cycles must be at least 1")
        self.done = 0
        return True

    def on_execute(self) -> bool:
        """EXECUTE: one control cycle; return False to be called again."""
        self.done += 1
        return self.done >= self.parameters["cycles"]

    def on_completing(self) -> bool:
        """COMPLETING: fill self.results."""
        self.results["cycles_done"] = self.done
        return True
'''

_CONFTEST = '''\
"""Shared fixtures of these tests.

The fixtures skills_manager, skill_context, blackboard, knowledge_base and simulated_cell
come from repac's pytest plugin (repac_core.testing), which pytest loads by itself when
repac is installed: no pytest_plugins line here (pytest refuses one outside the rootdir).
"""
'''

_TEST = '''\
"""Tests of the ``{name}`` skill, on a skills manager holding only this package's skills."""

import pytest

from repac_core import ParameterError, State

pytestmark = pytest.mark.repac_skills("{package}.plugin")


def test_the_skill_is_registered_with_a_valid_description(skills_manager):
    description = skills_manager.describe("{name}")
    assert description.validate() is description
    assert description.parameter("cycles").default == 3
    assert [r.name for r in description.results] == ["cycles_done"]


def test_the_skill_runs_to_its_results(skills_manager):
    skill = skills_manager.create("{name}")
    assert skill.run(cycles=2) == {{"cycles_done": 2}}


def test_wrong_parameters_are_refused_and_the_skill_stays_idle(skills_manager):
    skill = skills_manager.create("{name}")
    with pytest.raises(ParameterError):
        skill.start(cycles="many")
    assert skill.state is State.IDLE


def test_the_blackboard_fixture_is_empty(blackboard):
    assert len(blackboard) == 0
'''


def _core_requirement() -> str:
    version = core_version()
    parts = [int(p) for p in re.findall(r"\d+", version)[:2]] if version else []
    if len(parts) < 2:
        return ""
    return f">={parts[0]}.{parts[1]},<{parts[0] + 1}"


def create_skill_package(name: str, path: str | Path = ".") -> Path:
    """Write the package ``repac-skills-<name>`` under ``path``; returns its folder."""
    if not _NAME.match(name) or keyword.iskeyword(name):
        raise RepacError(f"skill name {name!r}: use a lower-case identifier like screw_in")
    dist = "repac-skills-" + name.replace("_", "-")
    package = "repac_skills_" + name
    cls = "".join(part.capitalize() for part in name.split("_")) + "Skill"
    folder = Path(path) / dist
    if folder.exists():
        raise RepacError(f"{folder} already exists: choose another name or --path")
    values = {"name": name, "dist": dist, "package": package, "cls": cls, "core": _core_requirement()}
    files = {
        "pyproject.toml": _PYPROJECT, "README.md": _README,
        f"{package}/__init__.py": _INIT, f"{package}/plugin.py": _PLUGIN, f"{package}/skills.py": _SKILLS,
        "tests/conftest.py": _CONFTEST, f"tests/test_{name}.py": _TEST,
    }
    for relative, template in files.items():
        target = folder / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(template.format(**values), encoding="utf-8")
    return folder
