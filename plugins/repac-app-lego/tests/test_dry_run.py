"""``repac run PLAN --dry-run`` on the LEGO stage-2 plans and on an order-picking plan: the skills'
preconditions and effects through the applications' symbol maps, on a copy of the blackboard
(no robot, no physics: symbolic only), nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import yaml
from repac_core.blackboard import Blackboard
from repac_core.cli import main

from repac_app_lego.seeding import add_objects, seed_objects
from repac_app_lego.stage2_products import assembly_steps

DOMAINS = Path(__file__).resolve().parents[3] / "domains"  # the human-facing files (the wheels carry copies)
DATA, SORTING = DOMAINS / "lego", DOMAINS / "sorting"


def _config(tmp_path, state, domain, subtypes: str) -> str:
    config = tmp_path / "repac.toml"
    config.write_text(f"""[application]
stage = 2
[components.blackboard]
path = "{state}"
subtypes = {subtypes}
[components.knowledge_base]
domain = "{domain / 'planning' / 'domain.pddl'}"
symbols = "{domain / 'planning' / 'symbols.yaml'}"
""", encoding="utf-8")
    return str(config)


def _lego(tmp_path, data) -> tuple[str, str]:
    state = tmp_path / "repac-state.sqlite"
    board = Blackboard.open(state)
    add_objects(board, seed_objects(data))  # the stage-2 world as the application seeds it
    text = board.to_json()
    board.close()
    subtypes = '{ storage_slot = "location", assembly_location = "location", area = "location" }'
    return _config(tmp_path, state, DATA, subtypes), text


def _saved(state) -> str:
    board = Blackboard.load(state)
    try:
        return board.to_json()
    finally:
        board.close()


def test_a_stage2_product_plan_runs_symbolically(manager, data, tmp_path, capsys):
    config, before = _lego(tmp_path, data)
    plan = DATA / "stage2" / "plans" / "pillar.yaml"
    assert main(["run", str(plan), "--dry-run", "--config", config], manager) == 0
    out = capsys.readouterr().out
    assert "6 step(s), 4 applied symbolically, 2 passed through; nothing moved, nothing written" in out
    steps = assembly_steps(data, "pillar")
    assert out.count("+ (brick-assembled ") == 2
    for step in steps:
        assert f"+ (location-filled {step.location})" in out
    moved = [line for line in out.splitlines() if ".location: storage_" in line]
    assert len(moved) == 2 and all(f"-> {s.location}" in "".join(moved) for s in steps)
    assert _saved(tmp_path / "repac-state.sqlite") == before


def test_a_stage2_plan_whose_step_3_precondition_fails(manager, data, tmp_path, capsys):
    config, before = _lego(tmp_path, data)
    plan = tmp_path / "twice.yaml"
    pick = {"skill": "pick_brick", "parameters": {"brick": "$choose.brick", "location": "$choose.location",
                                                 "gripper": "gripper"}}
    plan.write_text(yaml.safe_dump({"name": "twice", "steps": [
        {"id": "choose", "skill": "assign_target", "parameters": {"brick_type": "brick_2x2", "colour": "red"}},
        {"id": "pick", **pick}, {"id": "again", **pick}]}), encoding="utf-8")
    assert main(["run", str(plan), "--dry-run", "--config", config], manager) == 1
    err = capsys.readouterr().err
    assert ("step 3 ('again', pick_brick): precondition (brick-at ?brick ?location) is false: (brick-at brick12 "
            "storage_1_0) does not hold (brick12.location is gripper); precondition (gripper-free ?gripper) is "
            "false: (gripper-free gripper) does not hold (brick12.location is gripper)") in err
    assert _saved(tmp_path / "repac-state.sqlite") == before
    assert main(["run", str(plan), "--dry-run", "--json", "--config", config], manager) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["refused_step"] == 3 and report["steps"][0]["results"] == {"brick": "brick12",
                                                                            "location": "storage_1_0"}
    assert report["steps"][2]["unmet"][1] == {"precondition": "(gripper-free ?gripper)",
                                              "literal": "(gripper-free gripper)",
                                              "instead": "brick12.location is gripper"}


def test_an_order_picking_plan_runs_symbolically(manager, tmp_path, capsys):
    if "assign_item" not in manager.skills:
        import pytest

        pytest.skip("needs repac-skills-sorting installed")
    state = tmp_path / "repac-sorting.sqlite"
    board = Blackboard.open(state)
    with board.transaction() as tx:
        tx.add("gripper", "gripper", holds=None, pad_half_height=0.01)
        tx.add("brick_2x2", "brick_type", half_size=[0.008, 0.008, 0.0096], grip_opening=0.03)
        tx.add("table", "area", holds=None)
        tx.add("tray_1_0", "order_slot", pose=[0.5, 0.1, 0.0, 1, 0, 0, 0], brick_type="brick_2x2", colour="red",
               order="order_1", status="open", holds=None)
        tx.add("brick_a", "brick", pose=[0.4, 0.0, 0.0096, 1, 0, 0, 0], brick_type="brick_2x2", colour="blue",
               location="table", assembled=False)
        tx.add("brick_b", "brick", pose=[0.4, 0.1, 0.0096, 1, 0, 0, 0], brick_type="brick_2x2", colour="red",
               location="table", assembled=False)
    before = board.to_json()
    board.close()
    config = _config(tmp_path, state, SORTING, '{ order_slot = "location", area = "location" }')
    steps = [{"id": "assign", "skill": "assign_item", "parameters": {"brick_type": "brick_2x2", "colour": "red"}},
             {"id": "pick", "skill": "pick_brick",
              "parameters": {"brick": "$assign.brick", "location": "$assign.location", "gripper": "gripper"}},
             {"id": "place", "skill": "place_brick", "parameters": {"brick": "$assign.brick", "location": "tray_1_0",
                                                                    "gripper": "gripper"}}]
    plan = tmp_path / "order.yaml"
    plan.write_text(yaml.safe_dump({"name": "order", "steps": steps}), encoding="utf-8")
    assert main(["run", str(plan), "--dry-run", "--config", config], manager) == 0
    out = capsys.readouterr().out
    assert "brick_b.location: table -> tray_1_0" in out and "+ (location-filled tray_1_0)" in out
    assert "brick_a" not in out
    plan.write_text(yaml.safe_dump({"name": "order", "steps": steps + [{**steps[2], "id": "again"}]}),
                    encoding="utf-8")
    assert main(["run", str(plan), "--dry-run", "--config", config], manager) == 1
    err = capsys.readouterr().err
    assert ("step 4 ('again', place_brick): precondition (brick-in-gripper ?brick ?gripper) is false: "
            "(brick-in-gripper brick_b gripper) does not hold (brick_b.location is tray_1_0)") in err
    assert _saved(state) == before
