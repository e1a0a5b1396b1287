"""Order picking for real: the simulated cell, the camera, the LEGO skills reused, Fast Downward,
judged in the simulation (every ordered brick in its compartment, no other brick moved)."""

from __future__ import annotations

from pathlib import Path

import pytest
from repac_core.blackboard import Blackboard
from repac_core.cli import main as repac_main

from repac_app_sorting.orders import order_slots, plan_text
from repac_app_sorting.run import SortingRun

ROOT = Path(__file__).resolve().parents[3]


def test_the_committed_example_plan_is_what_the_order_gives(manager, files) -> None:
    from repac_cell_mujoco.data import load_cell_data

    from repac_app_sorting.orders import load_orders

    cell_data = load_cell_data(layout=files.layout)
    orders = load_orders(files.example_order, cell_data)
    assert files.example_plan.read_text() == plan_text(orders, order_slots(orders, cell_data)), \
        "regenerate with: python -m repac_app_sorting.orders"


def test_the_package_links_its_domain_to_domains_sorting() -> None:
    link = ROOT / "plugins" / "repac-app-sorting" / "repac_app_sorting" / "domain"
    assert link.is_symlink() and link.resolve() == (ROOT / "domains" / "sorting").resolve()


@pytest.mark.parametrize("stage", [2, 3])
def test_an_order_is_filled_and_judged_in_the_simulation(manager, files, state, stage) -> None:
    lines: list[str] = []
    run = SortingRun(manager, files, files.example_order, stage, state, seed=3, out=lines.append)
    result = run.run()
    assert result.ok, "\n".join(lines)
    assert result.judgement is not None and len(result.judgement.slots) == 5 and not result.judgement.moved
    assert result.detected == 24
    board = Blackboard.load(state)
    for slot in run.slots:  # what the robot knows agrees with the simulation
        held = [b for b in board.query("brick") if b.get("location") == slot.id]
        assert len(held) == 1 and held[0]["brick_type"] == slot.brick_type and held[0]["colour"] == slot.colour
    if stage == 3:
        assert result.planning and any("every open order is complete" in line for line in lines)


def test_repac_demo_app_sorting_runs_from_the_command_line(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert repac_main(["demo", "--app", "sorting", "--stage", "2", "--seed", "5"]) == 0
    out = capsys.readouterr().out
    assert "5/5 ordered bricks in their compartments; no other brick moved" in out and "PASS" in out
