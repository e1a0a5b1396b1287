"""The symbolic dry run (``repac run PLAN --dry-run``, ``repac mission --dry-run``) on the kitting
cell, a domain that is not LEGO: preconditions and effects on a copy of the blackboard and KB
through the symbol map, the first refused step named, the final difference, nothing written."""

from __future__ import annotations

import json
import sys
import types

import pytest
import yaml
from support import ROOT, stage3_config

from repac_core import PrimitiveSkill, SkillDescription, SkillsManager, hookimpl
from repac_core.blackboard import Blackboard
from repac_core.cli import main

sys.path.insert(0, str(ROOT / "tests" / "data" / "kitting"))
import kitting_cell as cell  # noqa: E402


class Beep(PrimitiveSkill):
    """A skill without a symbolic description: the dry run passes it through."""

    description = SkillDescription("beep", "make a sound")


def _manager() -> SkillsManager:
    extra = types.ModuleType("beep_skill")
    extra.repac_register_skills = hookimpl(lambda register: register(Beep))
    manager = SkillsManager([cell.plugin(), extra], installed=False)
    assert manager.load().ok
    return manager


@pytest.fixture(scope="module")
def manager() -> SkillsManager:
    return _manager()


@pytest.fixture
def world(tmp_path):
    """A kitting blackboard in a SQLite file, a stage-3 configuration naming it, the first slot and its part."""
    state = tmp_path / "kitting.sqlite"
    board = Blackboard.open(state)
    cell.seed(board, 2)
    slot = board.query("location", kind="kit")[0]
    part = board.query("part", part_kind=slot["part_kind"])[0]
    board.close()
    config = stage3_config(tmp_path, state, cell.DOMAIN, cell.SYMBOLS, **{"components.planner.actions": """
take-from-conveyor = { skill = "pick_part", parameters = { p = "part", c = "source", t = "" } }
put-in-kit = { skill = "place_part", parameters = { p = "part", s = "slot" } }
change-tool = { skill = "swap_tool", parameters = { old = "current", new = "tool" } }
"""})
    return types.SimpleNamespace(state=state, config=config, slot=slot.id, part=part.id, tmp=tmp_path)


def _plan(world, *steps) -> str:
    path = world.tmp / "plan.yaml"
    path.write_text(yaml.safe_dump({"name": "kit", "steps": list(steps)}), encoding="utf-8")
    return str(path)


def _pick(world, id="pick"):
    return {"id": id, "skill": "pick_part", "parameters": {"part": world.part, "source": "conveyor_1"}}


def _place(world, id="place"):
    return {"id": id, "skill": "place_part", "parameters": {"part": world.part, "slot": world.slot}}


def _saved(world) -> str:
    board = Blackboard.load(world.state)
    try:
        return board.to_json()
    finally:
        board.close()


def test_a_valid_plan_gives_the_final_state_difference_and_writes_nothing(world, manager, capsys):
    before = _saved(world)
    plan = _plan(world, _pick(world), {"id": "beep", "skill": "beep"}, _place(world))
    assert main(["run", plan, "--dry-run", "--config", str(world.config)], manager) == 0
    out = capsys.readouterr().out
    assert "step 2 ('beep', beep): passed (no symbolic description" in out
    assert "3 step(s), 2 applied symbolically, 1 passed through; nothing moved, nothing written" in out
    assert f"{world.part}.location: conveyor_1 -> {world.slot}" in out
    assert f"+ (slot-filled {world.slot})" in out and f"- (slot-free {world.slot})" in out
    assert f"- (part-at {world.part} conveyor_1)" in out
    assert "(holding" not in out  # held in between, not at the end
    assert _saved(world) == before


def test_the_first_refused_step_is_named_with_what_is_the_case_instead(world, manager, capsys):
    before = _saved(world)
    plan = _plan(world, _pick(world), _place(world), _place(world, "again"))
    assert main(["run", plan, "--dry-run", "--config", str(world.config)], manager) == 1
    err = capsys.readouterr().err
    assert (f"step 3 ('again', place_part): precondition (holding ?part) is false: (holding {world.part}) does "
            f"not hold ({world.part}.location is {world.slot})") in err
    assert f"(slot-free {world.slot}) does not hold ({world.part}.location is {world.slot})" in err
    assert "step 3 of 3 cannot go ahead; nothing moved, nothing written" in err
    assert _saved(world) == before


def test_the_refusal_counts_the_plans_steps_not_those_tried(world, manager, capsys):
    plan = _plan(world, _place(world), _pick(world), _place(world, "again"))
    assert main(["run", plan, "--dry-run", "--config", str(world.config)], manager) == 1
    assert "plan 'kit': step 1 of 3 cannot go ahead" in capsys.readouterr().err


def test_a_dry_run_creates_no_blackboard_file(world, manager, capsys):
    for path in world.tmp.glob("kitting.sqlite*"):  # the board and its lock: an empty folder
        path.unlink()
    plan = _plan(world, _pick(world))
    assert main(["run", plan, "--dry-run", "--config", str(world.config)], manager) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"repac: error: no blackboard file {world.state} (the dry run reads it") and \
        err.count("\n") == 1, err
    assert sorted(p.name for p in world.tmp.iterdir()) == ["plan.yaml", "repac.toml"]


def test_the_report_as_json(world, manager, capsys):
    plan = _plan(world, _place(world))
    assert main(["run", plan, "--dry-run", "--json", "--config", str(world.config)], manager) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is False and report["refused_step"] == 1 and report["symbolic"] is True
    (unmet, *_) = report["steps"][0]["unmet"]
    assert unmet == {"precondition": "(holding ?part)", "literal": f"(holding {world.part})",
                     "instead": f"{world.part}.location is conveyor_1"}
    assert main(["run", _plan(world, _pick(world)), "--dry-run", "--json", "--config", str(world.config)],
                manager) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is True and report["changed"] == {world.part: {"location": {"was": "conveyor_1",
                                                                                   "is": "hand"}}}
    assert f"(holding {world.part})" in report["atoms_added"] and "(hand-empty)" in report["atoms_removed"]


def test_an_object_that_is_not_on_the_blackboard_is_named(world, manager, capsys):
    step = {"id": "pick", "skill": "pick_part", "parameters": {"part": "part_99", "source": "conveyor_1"}}
    assert main(["run", _plan(world, step), "--dry-run", "--config", str(world.config)], manager) == 1
    err = capsys.readouterr().err
    assert "step 1 ('pick', pick_part): object 'part': unknown object 'part_99' (on the blackboard, part: " \
           "part_0, part_1)" in err


def test_bad_input_is_exit_2_and_names_the_file(world, manager, capsys):
    assert main(["run", str(world.tmp / "nothing.yaml"), "--dry-run", "--config", str(world.config)], manager) == 2
    assert "nothing.yaml" in capsys.readouterr().err
    unknown = {"id": "x", "skill": "weld", "parameters": {}}
    assert main(["run", _plan(world, unknown), "--dry-run", "--config", str(world.config)], manager) == 2
    assert "weld" in capsys.readouterr().err


def test_a_mission_is_planned_then_run_symbolically(world, manager, capsys):
    mission = world.tmp / "kit.yaml"
    mission.write_text(yaml.safe_dump({"name": "kit", "goal": cell.GOAL}), encoding="utf-8")
    before = _saved(world)
    assert main(["mission", str(mission), "--dry-run", "--config", str(world.config)], manager) == 0
    out = capsys.readouterr().out
    assert "tried symbolically:" in out and "nothing moved, nothing written" in out
    board = Blackboard.load(world.state)
    slots = [s.id for s in board.query("location", kind="kit")]
    board.close()
    assert all(f"+ (slot-filled {s})" in out for s in slots), out
    assert _saved(world) == before
    assert main(["mission", str(mission), "--dry-run", "--json", "--config", str(world.config)], manager) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and report["backend"] == "fast_downward" and report["steps"][0]["status"] == "applied"


def test_an_unsolvable_mission_is_a_planning_failure(world, manager, capsys):
    board = Blackboard.open(world.state)
    board.add("slot_gear", "location", kind="kit", part_kind="gear", tray="tray_0")  # no part is a gear
    board.close()
    before = _saved(world)
    mission = world.tmp / "kit.yaml"
    mission.write_text(yaml.safe_dump({"name": "kit", "goal": cell.GOAL}), encoding="utf-8")
    assert main(["mission", str(mission), "--dry-run", "--config", str(world.config)], manager) == 3
    assert "no plan:" in capsys.readouterr().err
    assert main(["mission", str(mission), "--dry-run", "--json", "--config", str(world.config)], manager) == 3
    out, err = capsys.readouterr()
    report = json.loads(out)
    assert (report["ok"], report["kind"], report["exit"]) == (False, "no plan", 3)
    assert err == f"repac: no plan: {report['error']}\n"
    assert _saved(world) == before


def test_bad_input_with_json_is_a_json_error_too(world, manager, capsys):
    unknown = {"id": "x", "skill": "weld", "parameters": {}}
    assert main(["run", _plan(world, unknown), "--dry-run", "--json", "--config", str(world.config)], manager) == 2
    out, err = capsys.readouterr()
    report = json.loads(out)
    assert (report["ok"], report["exit"]) == (False, 2) and "weld" in report["error"]
    assert err == f"repac: error: {report['error']}\n"


def test_without_a_symbol_map_every_step_passes_and_the_report_says_so(world, manager, capsys, tmp_path):
    config = tmp_path / "stage2.toml"
    config.write_text(f'[application]\nstage = 2\n[components.blackboard]\npath = "{world.state}"\n',
                      encoding="utf-8")
    assert main(["run", _plan(world, _place(world)), "--dry-run", "--config", str(config)], manager) == 0
    out = capsys.readouterr().out
    assert "passed (no symbol map configured: preconditions not checked)" in out
    assert "no symbol map configured ([components.knowledge_base] domain and symbols)" in out


def test_a_stage2_application_may_configure_the_knowledge_base(world, manager, capsys, tmp_path):
    """Stage 2 with the knowledge base (no planner): the dry run checks the preconditions, and so does the run."""
    config = tmp_path / "stage2.toml"
    config.write_text(f'[application]\nstage = 2\n[components.blackboard]\npath = "{world.state}"\n'
                      f'[components.knowledge_base]\ndomain = "{cell.DOMAIN}"\nsymbols = "{cell.SYMBOLS}"\n',
                      encoding="utf-8")
    plan = _plan(world, _place(world))
    assert main(["run", plan, "--dry-run", "--config", str(config)], manager) == 1
    assert f"(holding {world.part}) does not hold" in capsys.readouterr().err
    before = _saved(world)
    assert main(["run", plan, "--config", str(config)], manager) == 1  # the KB refuses it at STARTING
    assert f"precondition (holding ?part) is false: (holding {world.part}) does not hold" in capsys.readouterr().err
    assert _saved(world).count('"location": "hand"') == before.count('"location": "hand"') == 0


@pytest.mark.parametrize("command", ["run", "mission"])
def test_resume_with_a_dry_run_is_refused(world, manager, capsys, command):
    target = _plan(world, _pick(world)) if command == "run" else str(world.tmp / "kit.yaml")
    assert main([command, target, "--resume", "--dry-run", "--config", str(world.config)], manager) == 2
    assert capsys.readouterr().err == "repac: error: --resume cannot go with --dry-run: a resumed run moves " \
                                      "the robot (leave out --resume to dry-run the whole plan)\n"


def test_bad_configuration_and_plan_keys_name_the_file_key_and_what_is_allowed(world, manager, capsys):
    good = world.config.read_text()
    world.config.write_text(good.replace("[components.planner]\n", '[components.planner]\nbackend = "fast-downward"\n'))
    plan = _plan(world, _pick(world))
    assert main(["run", plan, "--dry-run", "--config", str(world.config)], manager) == 2
    assert capsys.readouterr().err == (f"repac: error: {world.config}: components.planner.backend: unknown backend "
                                       "'fast-downward' (known: fast_downward, pyperplan)\n")
    path = world.tmp / "typo.yaml"
    path.write_text(yaml.safe_dump({"name": "kit", "stpes": [_pick(world)]}), encoding="utf-8")
    world.config.write_text(good)
    assert main(["run", str(path), "--dry-run", "--config", str(world.config)], manager) == 2
    err = capsys.readouterr().err
    assert f"{path}" in err and "unknown key(s) stpes (keys: description, metadata, name, steps)" in err, err
    missing = world.tmp / "gone.yaml"
    assert main(["run", str(missing), "--config", str(world.config)], manager) == 2
    assert str(missing) in capsys.readouterr().err
