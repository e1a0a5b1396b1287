"""The command-line conventions a Python user expects of ``repac``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest
from support import ROOT


def _repac(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "repac_core", *args], capture_output=True, text=True,
                          timeout=120, **kwargs)


def test_version_is_the_installed_distributions():
    done = _repac("--version")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"repac {version('repac')}"


def test_python_dash_m_runs_the_command():
    done = _repac("skills", "list")
    assert done.returncode == 0, done.stderr
    assert "state_machine" in done.stdout


def test_a_closed_pipe_is_no_traceback():
    with subprocess.Popen([sys.executable, "-m", "repac_core", "skills", "list"],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE) as reader:
        reader.stdout.close()  # like `| head` that has read enough
        stderr = reader.stderr.read().decode()
        assert reader.wait(timeout=120) == 0
    assert "Traceback" not in stderr and "BrokenPipeError" not in stderr


# -- exit codes, --json, -v/-q ----------------------------------------------------------------
def test_the_help_lists_the_exit_codes_and_the_options_every_command_takes():
    done = _repac("--help")
    assert done.returncode == 0, done.stderr
    for line in ("exit status:", "  0    ok", "  1    a task failed", "  2    usage error or bad input",
                 "  3    planning failed", "  130  stopped by Ctrl-C", "  143  stopped by SIGTERM", "REPAC_CONFIG"):
        assert line in done.stdout
    assert "--verbose" in done.stdout and "--quiet" in done.stdout


def test_a_usage_error_and_bad_input_exit_2():
    assert _repac("skills", "lsit").returncode == 2
    done = _repac("skills", "show", "no_such_skill")
    assert done.returncode == 2 and "no_such_skill" in done.stderr and "Traceback" not in done.stderr


def test_skills_list_and_show_as_json():
    done = _repac("skills", "list", "--json")
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)
    assert {"kind": "flow style", "name": "state_machine", "distribution": "repac", "status": "loaded"}.items() <= next(
        r for r in rows if r["name"] == "state_machine").items()
    assert {"kind", "name", "distribution", "version", "status", "reason"} == set(rows[0])
    shown = json.loads(_repac("skills", "show", "move_joints", "--json").stdout)
    assert shown["name"] == "move_joints" and shown["from"]["distribution"] == "repac-skills-motion"
    assert {p["name"] for p in shown["parameters"]} >= {"joints"}


def _catalogue(folder: Path) -> Path:
    """A marketplace folder whose catalogue offers the installed motion skills (browsing reads only it)."""
    from repac_core import SkillsManager
    from repac_core.market.catalogue import Catalogue, Release

    manager = SkillsManager()
    manager.load()
    skills = tuple(manager.describe(n) for n in ("move_joints", "move_linear"))
    release = Release("repac-skills-motion", "0.1.0", "joint and Cartesian motion", "repac_skills_motion-0.1.0-py3-"
                      "none-any.whl", "0" * 64, 1, requires_core=">=0.1", skills=skills)
    (folder / "catalogue.json").write_bytes(Catalogue([release]).to_json())
    return folder


def test_market_search_and_show_as_json(tmp_path):
    index = str(_catalogue(tmp_path))
    done = _repac("market", "search", "joint", "--json", "--index", index)
    assert done.returncode == 0, done.stderr
    hits = json.loads(done.stdout)
    assert {"skill": "move_joints", "package": "repac-skills-motion", "version": "0.1.0", "core": "ok"}.items() \
        <= hits[0].items()
    none = _repac("market", "search", "teleport", "--json", "--index", index)
    assert none.returncode == 1 and json.loads(none.stdout) == []
    skill = json.loads(_repac("market", "show", "move_linear", "--json", "--index", index).stdout)
    assert skill["skill"]["name"] == "move_linear" and skill["package"]["name"] == "repac-skills-motion"
    assert skill["core"] == "ok" and skill["installed"].startswith("yes (repac-skills-motion ")
    package = json.loads(_repac("market", "show", "repac-skills-motion", "--json", "--index", index).stdout)
    assert package["skill"] is None and [v["version"] for v in package["versions"]] == ["0.1.0"]
    missing = _repac("market", "show", "fly", "--json", "--index", index)
    assert missing.returncode == 2 and "'fly' is neither a skill nor a package" in missing.stderr


def test_the_parser_spells_the_index_defaults_as_the_index_does():
    from repac_core.market import cli, index

    assert (cli.DEFAULT_INDEX, cli.INDEX_ENV) == (index.DEFAULT_INDEX, index.INDEX_ENV)


def test_verbose_shows_the_librarys_log_and_quiet_hides_warnings(tmp_path):
    index = str(_catalogue(tmp_path))
    script = ("import logging, sys\nfrom repac_core.cli import main\n"
              "code = main(sys.argv[1:])\nlogging.getLogger('repac_core.x').warning('a warning')\n"
              "logging.getLogger('repac_core.x').info('some info')\nsys.exit(code)\n")

    def run(*words: str) -> str:
        done = subprocess.run([sys.executable, "-c", script, *words, "market", "search", "joint", "--index", index],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        return done.stderr

    assert run() == "repac: WARNING: repac_core.x: a warning\n"
    assert "repac: INFO: repac_core.x: some info" in run("-v")
    assert run("-q") == ""


def test_mission_plan_only_as_json_from_repac_config_with_paths_relative_to_it(tmp_path):
    """The LEGO stage-3 configuration, named by $REPAC_CONFIG, run from another folder: its
    domain, symbol map and refresh plan are found next to it; the world is ./repac-stage3.sqlite."""
    pytest.importorskip("repac_planners", reason="needs the installed planner backends")
    from repac_core.blackboard import Blackboard

    board = Blackboard.open(str(tmp_path / "repac-stage3.sqlite"))
    with board.transaction() as tx:
        tx.add("gripper", "gripper")
        tx.add("table", "area")
        tx.add("slot_0", "storage_slot", brick_type="2x4")
        tx.add("brick_0", "brick", brick_type="2x4", location="table")
    board.close()
    stage3 = ROOT / "domains" / "lego" / "stage3"
    env = {**os.environ, "REPAC_CONFIG": str(stage3 / "repac.toml"), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = _repac("mission", str(stage3 / "refill.yaml"), "--plan-only", "--json", cwd=tmp_path, env=env)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["backend"] == "fast_downward" and "(location-filled slot_0)" in result["problem"]
    assert [step["skill"] for step in result["steps"]] == ["pick_brick", "place_brick"]
    assert result["steps"][0]["parameters"]["brick"] == "brick_0"


def test_skills_show_strips_terminal_escapes_from_an_installed_description(tmp_path):
    """A skill package's description reaches the terminal without its escape sequences (issue 11.7)."""
    driver = tmp_path / "driver.py"
    driver.write_text('''import sys
from repac_core import PrimitiveSkill, SkillDescription, SkillsManager, hookimpl
from repac_core.cli import main


class Loud(PrimitiveSkill):
    description = SkillDescription(name="loud", description="clears \\x1b[2J the screen \\x1b]8;;http://x\\x07link")

    def on_execute(self):
        return True


@hookimpl
def repac_register_skills(register):
    register(Loud)


manager = SkillsManager(plugins=[sys.modules[__name__]], installed=False)
manager.load()
sys.exit(main(["skills", "show", "loud"], manager=manager))
''')
    done = subprocess.run([sys.executable, str(driver)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "clears" in done.stdout and "the screen" in done.stdout
    assert "\x1b" not in done.stdout and "\x07" not in done.stdout
