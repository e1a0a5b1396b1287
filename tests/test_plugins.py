"""Plugins are found through the ``repac`` entry-point group of real pip installs.

A broken plugin is reported with its distribution, version and reason; the rest load.
"""

from __future__ import annotations

import inspect
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from support import BROKEN_ENTRY_POINTS, ROOT

from repac_core import hookspecs


def _rows(stdout: str) -> dict[tuple[str, str, str], str]:
    rows = {}
    for line in stdout.splitlines()[1:]:
        parts = re.split(r"\s{2,}", line.strip(), maxsplit=5)
        if len(parts) >= 5:
            kind, name, dist, *rest = parts
            rows[(kind, name, dist)] = "  ".join(rest)
    return rows


def test_an_installed_plugin_is_found_through_its_entry_point(plugin_venv):
    result = plugin_venv.run("repac", "skills", "list", "--strict", disable=BROKEN_ENTRY_POINTS)
    assert result.returncode == 0, result.stderr
    rows = _rows(result.stdout)
    assert rows[("skill", "wait", "repac-skills-basic")].startswith("0.1.0  loaded")
    assert rows[("skill", "log", "repac-skills-basic")].startswith("0.1.0  loaded")
    assert ("flow style", "state_machine", "repac") in rows


def test_broken_plugins_are_reported_and_the_rest_still_load(plugin_venv):
    result = plugin_venv.run("repac", "skills", "list")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    rows = _rows(out)
    assert rows[("skill", "wait", "repac-skills-basic")].startswith("0.1.0  loaded")
    assert rows[("skill", "nap", "repac-skills-copycat")].startswith("0.0.1  loaded")
    failures = {(kind, dist): reason for (kind, _, dist), reason in rows.items() if "failed" in reason}
    assert "cannot import 'broken_import.plugin': ModuleNotFoundError" in failures[("plugin", "repac-broken-import")]
    assert "bad hook" in failures[("plugin", "repac-broken-hook")] and "robot" in failures[("plugin", "repac-broken-hook")]
    assert "skill 'spin': parameters.speed.type: unknown type 'rpm'" in failures[("skill", "repac-broken-description")]
    assert "licence server unreachable" in failures[("plugin", "repac-broken-raises")]
    assert "needs repac>=99, installed is 0.1.0" in failures[("plugin", "repac-incompatible")]
    clash = failures[("skill", "repac-skills-copycat")]
    assert "duplicate skill name 'wait'" in clash
    assert "repac-skills-basic 0.1.0" in clash and "repac-skills-copycat 0.0.1" in clash
    assert "6 item(s) failed to load" in result.stderr


def test_strict_mode_makes_any_failure_fatal(plugin_venv):
    assert plugin_venv.run("repac", "skills", "list", "--strict").returncode == 1
    assert plugin_venv.run("repac", "skills", "list", "--strict", disable=BROKEN_ENTRY_POINTS).returncode == 0


def test_skills_show_prints_a_description_and_where_it_comes_from(plugin_venv):
    result = plugin_venv.run("repac", "skills", "show", "wait", disable=BROKEN_ENTRY_POINTS)
    assert result.returncode == 0
    assert result.stdout.startswith("Description of a primitive skill\nName                 wait\n")
    assert "From: repac-skills-basic 0.1.0" in result.stdout
    unknown = plugin_venv.run("repac", "skills", "show", "fly", disable=BROKEN_ENTRY_POINTS)
    assert unknown.returncode == 2 and "unknown skill 'fly' (registered: log, wait)" in unknown.stderr


def test_repac_run_shows_progress_step_by_step(plugin_venv, tmp_path):
    plan = tmp_path / "hello.yaml"
    plan.write_text("steps:\n  - {id: hi, skill: log, parameters: {message: hello}}\n"
                    "  - {skill: wait, parameters: {duration: 0.05}}\n"
                    "  - {skill: log, parameters: {message: $hi.message}}\n")
    result = plugin_venv.run("repac", "run", str(plan), disable=BROKEN_ENTRY_POINTS)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == "[1/3] hi (log) ..." and lines[1].startswith("[1/3] hi (log) done in ")
    assert lines[-1].startswith("plan 'hello' done: 3 step(s) in ")
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps:\n  - {skill: wait, parameters: {duration: soon}}\n")
    result = plugin_venv.run("repac", "run", str(bad), disable=BROKEN_ENTRY_POINTS)
    assert result.returncode == 2
    assert f"{bad}: invalid action plan:\n  step 1 ('step1'): parameter 'duration': expected a finite number" in result.stderr


def test_a_stage_1_application_loads_no_blackboard_kb_or_planner_code(plugin_venv, tmp_path):
    (tmp_path / "repac.toml").write_text('[application]\nname = "stage1"\nstage = 1\n')
    plan = tmp_path / "p.yaml"
    plan.write_text("steps:\n  - {skill: wait, parameters: {duration: 0.01}}\n")
    script = ("import sys; from repac_core.app import Application\n"
              "app = Application.from_file()\n"
              f"task = app.run(app.load_plan({str(plan)!r}))\n"
              "assert task.status.value == 'done', task.failure\n"
              "heavy = [m for m in sys.modules if m.split('.')[0] in ('tarski', 'sqlite3', 'mujoco', 'dm_control')"
              " or m.startswith(('repac_core.blackboard', 'repac_core.kb', 'repac_core.planning'))]\n"
              "print(heavy)\n")
    result = plugin_venv.run("python", "-c", script, cwd=tmp_path, disable=BROKEN_ENTRY_POINTS)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_every_hook_is_documented_and_named_in_the_plugins_guide():
    readme = (ROOT / "docs" / "guide" / "plugins.md").read_text()
    hooks = [name for name, fn in inspect.getmembers(hookspecs, inspect.isfunction) if name.startswith("repac_")]
    assert len(hooks) >= 8
    for name in hooks:
        assert (getattr(hookspecs, name).__doc__ or "").strip(), f"{name} has no docstring"
        assert f"`{name}" in readme, f"{name} is not in docs/guide/plugins.md"


def test_the_hookspec_module_imports_nothing_heavy():
    source = Path(hookspecs.__file__).read_text()
    imports = re.findall(r"^(?:from|import) (\S+)", source, flags=re.M)
    assert set(imports) <= {"__future__", "typing", "collections.abc", "pluggy"}


@pytest.mark.parametrize("package", sorted(p.name for p in (ROOT / "tests" / "plugins").iterdir()))
def test_each_broken_plugin_has_an_entry_point_in_the_disable_list(package):
    text = (ROOT / "tests" / "plugins" / package / "pyproject.toml").read_text()
    entry = re.search(r"\[project.entry-points.repac\]\n(\w+) =", text).group(1)
    assert entry in BROKEN_ENTRY_POINTS.split(",")


def _distribution(site: Path, name: str, requires: list[str]) -> None:
    """An installed distribution as pip lays it out: a module and its .dist-info."""
    module = name.replace("-", "_")
    (site / f"{module}.py").write_text(textwrap.dedent(f"""\
        from repac_core import PrimitiveSkill, SkillDescription, hookimpl

        class Skill(PrimitiveSkill):
            description = SkillDescription({module!r}, "a skill of {name}")

        @hookimpl
        def repac_register_skills(register):
            register(Skill)
        """))
    info = site / f"{module}-1.0.dist-info"
    info.mkdir()
    headers = "".join(f"Requires-Dist: {r}\n" for r in requires)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n{headers}\n")
    (info / "entry_points.txt").write_text(f"[repac]\n{module} = {module}\n")


def test_core_requirements_are_read_as_pep_508_extras_and_markers_included(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    cases = {"req-extras": ["numpy>=1", "repac[cell] >=0.1, <1"],            # loads
             "req-marker-here": ['repac>=0.1; python_version >= "3"'],      # applies: loads
             "req-marker-not-here": ['repac>=99; python_version < "3"'],    # does not apply: loads
             "req-extra-only": ['repac>=99; extra == "dev"'],               # only for its own extra: loads
             "req-too-new": ['repac[cell]>=99'],
             "req-malformed": ["repac>=0.1;;"]}
    for name, requires in cases.items():
        _distribution(site, name, requires)
    script = ("from repac_core import SkillsManager\nm = SkillsManager(); r = m.load()\n"
              "print(sorted(n for n in m.skills if n.startswith('req_')))\n"
              "for row in r.failures: print('FAILED', row.distribution, row.reason)\n")
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=300,
                         check=True).stdout
    assert "['req_extra_only', 'req_extras', 'req_marker_here', 'req_marker_not_here']" in out, out
    assert "FAILED req-too-new needs repac>=99, installed is 0.1.0" in out
    assert "FAILED req-malformed invalid repac requirement 'repac>=0.1;;': Expected" in out
