"""find_missing_parts needs only the blackboard: no robot, no camera."""

from __future__ import annotations

import pytest
from repac_core.app import Application
from repac_core.blackboard import Blackboard
from repac_core.object_binding import ObjectBinding
from repac_core.task import TaskStatus

from repac_skills_vision.skills import missing_parts


def storage_board(cell) -> Blackboard:
    """The cell's storage slots as storage_slot objects (what a stage-2/3 set-up puts on the board)."""
    board = Blackboard()
    with board.transaction() as tx:
        for loc in cell.locations().values():
            if loc.kind == "storage":
                tx.add(loc.name, "storage_slot", brick_type=loc.brick_type, pose=list(loc.pose), holds=None)
        tx.add("table", "area", holds=None)
    return board


def find(board: Blackboard | None, manager):
    services = {} if board is None else {"blackboard": ObjectBinding(board)}
    app = Application(manager=manager, robot=None, services=services)
    task = app.run(app.parse_plan({"steps": [{"id": "find", "skill": "find_missing_parts"}]}), timeout=10)
    app.close()
    return task


def test_a_partly_filled_storage_reports_its_empty_slots(cell, manager) -> None:
    board = storage_board(cell)
    slots = {o.id: o["brick_type"] for o in board.query("storage_slot")}
    assert len(slots) == 8
    filled = ["storage_0_0", "storage_0_2", "storage_1_1"]
    with board.transaction() as tx:
        for i, slot in enumerate(filled):
            tx.add(f"brick{i + 1}", "brick", brick_type=slots[slot], colour="red", location=slot)
            tx.update(slot, holds=f"brick{i + 1}")
        tx.add("detected_1", "brick", brick_type="brick_2x2", colour="blue", location="table", detected=True)
    task = find(board, manager)
    assert task.status is TaskStatus.DONE, task.failure
    results = task.results["find"]
    expected = [{"slot": s, "brick_type": t} for s, t in slots.items() if s not in filled]
    assert results["missing"] == expected
    assert results["count"] == 5
    assert results["by_type"] == {"brick_2x4": 2, "brick_2x2": 3}


def test_a_full_and_an_empty_storage(cell, manager) -> None:
    board = storage_board(cell)
    assert find(board, manager).results["find"]["count"] == 8
    with board.transaction() as tx:
        for slot in board.query("storage_slot"):
            tx.add(f"in_{slot.id}", "brick", brick_type=slot["brick_type"], location=slot.id)
    assert find(board, manager).results["find"] == {"missing": [], "count": 0, "by_type": {}}


def test_without_a_blackboard_or_without_slots_it_says_what_is_missing(manager) -> None:
    task = find(None, manager)
    assert task.status is TaskStatus.FAILED and "needs one: configure expansion stage 2" in str(task.failure)
    task = find(Blackboard(), manager)
    assert task.status is TaskStatus.FAILED and "no storage slots on the blackboard" in str(task.failure)


def test_the_description_has_no_preconditions_or_effects(manager) -> None:
    for name in ("find_missing_parts", "detect_bricks"):
        description = manager.describe(name)
        assert not description.preconditions and not description.effects  # they change no PDDL fact
        assert all(p.description for p in (*description.parameters, *description.results))


def test_missing_parts_as_a_function() -> None:
    board = Blackboard()
    board.add("s1", "storage_slot", brick_type="brick_2x2", holds=None)
    board.add("s2", "storage_slot", brick_type="brick_2x4", holds=None)
    board.add("s3", "storage_slot", brick_type="brick_2x4", holds="b3")  # filled by the holder's side alone
    board.add("b", "brick", location="s2")  # filled by the brick's side alone
    assert missing_parts(board) == {"missing": [{"slot": "s1", "brick_type": "brick_2x2"}], "count": 1,
                                    "by_type": {"brick_2x2": 1}}
    with pytest.raises(Exception, match="type 'shelf'"):
        missing_parts(board, slot_type="shelf")
