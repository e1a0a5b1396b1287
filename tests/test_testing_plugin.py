"""repac's pytest plugin, registered through the ``pytest11`` entry point, and the docs' skill test.

The example of the testing tutorial (a composite skill on the ``move_linear`` primitive
and its test on the simulated cell, docs/tutorials/testing-skills.md) is extracted from
the page and run as it stands, so the documentation cannot drift from what works.
"""

from __future__ import annotations

import importlib.metadata as metadata
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

from support import ROOT

PYTEST = ("-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", "-W", "ignore::DeprecationWarning")


def _pytest(project: Path, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(project), "MUJOCO_GL": "egl"}
    return subprocess.run([sys.executable, *PYTEST, *args], capture_output=True, text=True, cwd=cwd or project,
                          env=env, timeout=600)


TUTORIAL = ROOT / "docs" / "tutorials" / "testing-skills.md"


def page_blocks(heading: str) -> dict[str, str]:
    """The ```python title="PATH" blocks of a section of the testing tutorial, keyed by PATH."""
    text = TUTORIAL.read_text(encoding="utf-8")
    section = re.split(r"\n#{2,3} ", text.split(heading, 1)[1], maxsplit=1)[0]
    return dict(re.findall(r'```python title="([^"]+)"\n(.*?)```', section, flags=re.S))


def test_the_plugin_is_registered_through_a_pytest11_entry_point():
    points = [ep for ep in metadata.entry_points(group="pytest11") if ep.value == "repac_core.testing"]
    assert [(ep.name, ep.dist.name) for ep in points] == [("repac_core.testing", "repac")]


def test_without_asking_for_its_fixtures_a_run_is_unchanged(tmp_path):
    """Nothing autouse, the markers registered (--strict-markers), the environment left alone."""
    (tmp_path / "test_plain.py").write_text(textwrap.dedent("""\
        import os
        import pytest

        def test_no_fixture_is_forced_on_me(request):
            assert request.config.pluginmanager.has_plugin("repac_core.testing")
            assert request.fixturenames == ["request"]
            assert "MUJOCO_GL" not in os.environ

        @pytest.mark.repac_skills("x.plugin")
        @pytest.mark.repac_cell(data_dir="x")
        @pytest.mark.repac_domain(domain="d.pddl", symbols="s.yaml")
        def test_its_markers_are_registered():
            pass
        """))
    env_without_gl = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    for extra in ((), ("-p", "no:repac_core.testing")):
        result = subprocess.run([sys.executable, *PYTEST, "--strict-markers", *extra], capture_output=True,
                                text=True, cwd=tmp_path, env=env_without_gl, timeout=300)
        if extra:  # without the plugin: no such plugin, and the markers are unknown
            assert result.returncode != 0 and "'repac_skills' not found in `markers`" in result.stdout
        else:
            assert result.returncode == 0 and "2 passed" in result.stdout, result.stdout + result.stderr


def test_its_fixtures_work_from_a_nested_folder_without_any_conftest(tmp_path):
    (tmp_path / "mine.py").write_text(textwrap.dedent("""\
        from repac_core import PrimitiveSkill, SkillDescription, hookimpl

        class Mine(PrimitiveSkill):
            description = SkillDescription("mine", "my only skill")

        @hookimpl
        def repac_register_skills(register):
            register(Mine)
        """))
    nested = tmp_path / "deep" / "tests"
    nested.mkdir(parents=True)
    (nested / "test_board.py").write_text(textwrap.dedent("""\
        import pytest

        def test_blackboard(blackboard):
            blackboard.add("b1", "brick", pose=[0, 0, 0])
            assert len(blackboard) == 1

        @pytest.mark.repac_skills("mine")
        def test_only_mine(skills_manager):
            assert list(skills_manager.skills) == ["mine"]
        """))
    result = _pytest(tmp_path, cwd=tmp_path)
    assert result.returncode == 0 and "2 passed" in result.stdout, result.stdout + result.stderr


def test_the_tutorial_skill_test_passes_on_the_simulated_cell(tmp_path):
    blocks = page_blocks("## The whole of it: a composite skill and its test")
    assert set(blocks) == {"my_skills/plugin.py", "tests/test_bob.py"}
    for relative, code in blocks.items():
        target = tmp_path / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(code, encoding="utf-8")
    (tmp_path / "my_skills" / "__init__.py").write_text("")
    result = _pytest(tmp_path, "tests")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 passed" in result.stdout and "skipped" not in result.stdout, result.stdout
