"""Two cell processes, one coordinator: kill -9 one mid-task; the other's task and blackboard are untouched."""

from __future__ import annotations

import threading

from repac_zenoh import Coordinator, connect

from repac_core import State
from repac_core.task import TaskStatus

STAGE2 = '[application]\nname = "right"\nstage = 2\n[components.blackboard]\npath = "board.sqlite"\n'


def plan(pause: float) -> dict:
    return {"name": f"pause{pause:g}", "steps": [
        {"id": "first", "skill": "log", "parameters": {"message": "x"}},
        {"id": "pause", "skill": "wait", "parameters": {"duration": pause}},
        {"id": "last", "skill": "log", "parameters": {"message": "y"}}]}


def test_a_lost_cell_is_reported_and_the_other_cell_finishes_untouched(serve, tmp_path):
    from repac_core.blackboard import Blackboard

    folder = tmp_path / "right"
    folder.mkdir()
    seeded = Blackboard.open(folder / "board.sqlite")
    seeded.add("slot_1", "storage_slot", holds="brick_4")
    seeded.close()
    doomed, survivor = serve("left"), serve("right", STAGE2, folder=folder)
    events, waiting = [], {"left": threading.Event(), "right": threading.Event()}
    lost = threading.Event()
    cells = {name: connect(name, connect=[s.endpoint], timeout=10) for name, s in (("left", doomed),
                                                                                 ("right", survivor))}
    try:
        for name, cell in cells.items():
            cell.subscribe(lambda e, n=name: waiting[n].set() if (e.skill, e.to_state) == ("wait", State.EXECUTE)
                           else None)
        board = cells["right"].blackboard()

        def on_event(text):
            events.append(text)
            if text == "cell 'left' lost":
                lost.set()
        coordinator = Coordinator(cells, on_event=on_event)
        tasks = coordinator.start({"left": plan(600), "right": plan(0.5)})
        assert waiting["left"].wait(60) and waiting["right"].wait(60)
        doomed.kill()
        assert lost.wait(30)
        outcomes = coordinator.wait(tasks, timeout=120)
    finally:
        for cell in cells.values():
            cell.close()
    left, right = outcomes["left"], outcomes["right"]
    assert left.lost and left.done_steps == ("first",)
    assert str(left) == "cell 'left' lost during task 1 (at step 'pause'); steps done: first"
    assert not right.lost and right.status is TaskStatus.DONE and right.done_steps == ("first", "pause", "last")
    assert "left" in coordinator.lost_at and "right" not in coordinator.lost_at
    with connect("right", connect=[survivor.endpoint], timeout=10) as again:
        assert again.blackboard() == board == [{"id": "slot_1", "type": "storage_slot",
                                                "parameters": {"holds": "brick_4"}}]
