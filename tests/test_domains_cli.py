"""`repac mission` as a user runs it: a real process, a real SQLite world, the installed LEGO
skills and planners; one message and the documented exit status for each kind of failure
(0 ok, 1 task failed, 2 bad input, 3 planning failed)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from support import ROOT

from repac_core.blackboard import Blackboard

LEGO = ROOT / "domains" / "lego" / "planning"
REPAC = Path(sys.executable).parent / "repac"

pytest.importorskip("repac_skills_lego", reason="needs the installed repac-skills-lego skills")
pytest.importorskip("repac_planners", reason="needs the installed repac-planners backends")


def _world(path: Path, bricks: list[str], slots: list[str]) -> None:
    board = Blackboard.open(str(path))
    with board.transaction() as tx:
        tx.add("gripper", "gripper")
        tx.add("table", "area")
        for i, brick_type in enumerate(slots):
            tx.add(f"slot_{i}", "storage_slot", brick_type=brick_type)
        for i, brick_type in enumerate(bricks):
            tx.add(f"brick_{i}", "brick", brick_type=brick_type, location="table")
    board.close()


def _config(tmp_path: Path, domain: Path = LEGO / "domain.pddl", timeout: float = 30, **worlds) -> Path:
    config = tmp_path / "repac.toml"
    config.write_text(f"""
[application]
stage = 3
[components.blackboard]
path = "{tmp_path / 'world.sqlite'}"
[components.knowledge_base]
domain = "{domain}"
symbols = "{LEGO / 'symbols.yaml'}"
[components.planner]
timeout = {timeout}
workdir = "{tmp_path / 'plans'}"
""")
    return config


def _mission(tmp_path: Path, goal: str = "(forall (?s - storage_slot) (location-filled ?s))") -> Path:
    mission = tmp_path / "refill.yaml"
    mission.write_text(f'name: refill\ngoal: "{goal}"\n')
    return mission


def _repac(config: Path, mission: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run([str(REPAC), "mission", str(mission), "--config", str(config), "--plan-only"],
                          capture_output=True, text=True, timeout=300, env=env)


def test_a_mission_is_planned_exit_0(tmp_path):
    _world(tmp_path / "world.sqlite", ["2x2", "2x4"], ["2x4", "2x2"])
    result = _repac(_config(tmp_path), _mission(tmp_path))
    assert result.returncode == 0, result.stderr
    assert "plan by fast_downward" in result.stdout and result.stdout.count("place_brick brick=") == 2


def test_an_unsolvable_mission_exits_3_naming_the_unreachable_literal(tmp_path):
    _world(tmp_path / "world.sqlite", ["2x2", "2x4"], ["2x4", "1x1"])
    result = _repac(_config(tmp_path), _mission(tmp_path))
    assert result.returncode == 3, result.stderr
    assert "repac: no plan:" in result.stderr and "can make (location-filled slot_1) true" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_planner_timeout_exits_3_with_its_own_message(tmp_path):
    _world(tmp_path / "world.sqlite", ["2x2"] * 200, ["2x2"] * 200)
    result = _repac(_config(tmp_path, timeout=0.5), _mission(tmp_path))
    assert result.returncode == 3, result.stdout + result.stderr
    assert "repac: planner timeout: planner 'fast_downward' found no plan within 0.5 s" in result.stderr


@pytest.mark.parametrize(("change", "goal", "message"), [
    (None, "(location-filed slot_0)", "unknown predicate 'location-filed'"),
    (None, "(location-filled slot_0 slot_1)", r"location-filled takes 1 argument\(s\)"),
    (None, "(location-filled slot_7)", "unknown object 'slot_7'"),
    (("(:action place_brick", "(:action polish-brick :parameters (?b - brick) :precondition (brick-assembled ?b)"
      " :effect (not (brick-assembled ?b)))\n  (:action place_brick"), None,
     "action polish-brick: no installed skill is named 'polish-brick'"),
    (("(gripper-free ?gripper))", "(gripper-free ?gripper)))"), None, r"domain.pddl:\d+: malformed PDDL"),
    (("(:requirements :strips :typing)", "(:requirements :strips :typing :fluents)"), None,
     r"does not support :fluents \(declared in \(:requirements"),
])
def test_bad_input_exits_2_with_one_message_before_anything_moves(tmp_path, change, goal, message):
    import re

    _world(tmp_path / "world.sqlite", ["2x2"], ["2x2"])
    domain = LEGO / "domain.pddl"
    if change is not None:
        domain = tmp_path / "domain.pddl"
        text = (LEGO / "domain.pddl").read_text()
        assert change[0] in text
        domain.write_text(text.replace(change[0], change[1], 1))
    result = _repac(_config(tmp_path, domain=domain), _mission(tmp_path, goal or "(location-filled slot_0)"))
    assert result.returncode == 2, result.stdout + result.stderr
    (line,) = [x for x in result.stderr.splitlines() if x.startswith("repac: error:")]
    assert re.search(message, line), line
    assert "Traceback" not in result.stderr
    assert not list((tmp_path / "plans").glob("*.pddl")), "refused before any problem was written"
