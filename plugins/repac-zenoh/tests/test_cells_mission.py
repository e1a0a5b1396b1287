"""One mission over two served cells: planned once by the real Fast Downward on the combined
problem (each cell a PDDL object), each action run on the cell owning its objects, the
cells' steps concurrently; kill -9 of one cell mid-mission."""

from __future__ import annotations

import threading

import pytest
from repac_zenoh import Coordinator, connect
from repac_zenoh.combined import CellState, CombinedError, CombinedTask

from repac_core import SkillsManager
from repac_core.blackboard import Blackboard

REFILL = {"name": "refill", "goal": "(forall (?s - slot) (slot-filled ?s))"}


@pytest.fixture(scope="module")
def manager() -> SkillsManager:
    manager = SkillsManager()
    manager.load()
    return manager


def board_of(served) -> dict[str, dict]:
    """A snapshot of the cell's blackboard file (read while, or after, its process writes it)."""
    return {o.id: dict(o.parameters) for o in Blackboard.load(served.folder / "board.sqlite")}


def test_one_mission_is_planned_over_both_cells_and_run_on_each(serve, symbolic, manager, tmp_path):
    left, right = serve("left", args=symbolic), serve("right", args=symbolic)
    events = []
    cells = {s.name: connect(s.name, connect=[s.endpoint], timeout=10) for s in (left, right)}
    try:
        coordinator = Coordinator(cells, on_event=events.append)
        plan = coordinator.plan_mission(REFILL, manager, workdir=tmp_path / "plan")
        problem = plan.problem_file.read_text(encoding="utf-8")
        assert "(owned-by left.slot_0 left)" in problem and "(slot-filled right.slot_1)" in problem
        assert "(owned-by ?brick ?cell)" in plan.domain_file.read_text(encoding="utf-8")
        assert sorted(s.planned.cell for s in plan.steps) == ["left"] * 4 + ["right"] * 4
        for run in plan.steps:  # a step waits for its own cell's previous step only
            mine = [s.planned.index for s in plan.steps[:run.planned.index] if s.planned.cell == run.planned.cell]
            assert run.after == tuple(mine[-1:])
        outcome = coordinator.run_mission(REFILL, manager, workdir=tmp_path / "plan")
        tasks = {name: cell.status() for name, cell in cells.items()}
    finally:
        for cell in cells.values():
            cell.close()
    assert outcome.achieved, outcome.summary()
    planned = [e for e in events if e.startswith("planned")]  # "joined" lines may come as well, any time
    assert len(planned) == 1 and planned[0].startswith("planned 8 step(s) over 2 cell(s) by fast_downward")
    assert not [e for e in events if "lost" in e]
    assert len(outcome.done("left")) == len(outcome.done("right")) == 4
    assert all(len(t) == 4 and all(str(s) == "done" for _, _, s in t) for t in tasks.values()), tasks
    for served in (left, right):  # each cell filled its own slots with its own bricks
        board = board_of(served)
        assert {board[b]["location"] for b in ("brick_0", "brick_1")} == {"slot_0", "slot_1"}


def test_a_cell_killed_mid_mission_is_reported_and_the_other_finishes(serve, symbolic, manager, tmp_path):
    doomed = serve("left", args=[*symbolic, "2"])  # its second pick never ends
    survivor = serve("right", args=symbolic)
    blocked, lost, events = threading.Event(), threading.Event(), []

    def on_progress(item):
        if item.status == "started" and item.skill == "pick_brick" and "place_brick" in done_left:
            blocked.set()
    done_left: list[str] = []

    def on_event(text):
        events.append(text)
        if text.startswith("left: place_brick"):
            done_left.append("place_brick")
        if text == "cell 'left' lost":
            lost.set()
    cells = {"left": connect("left", connect=[doomed.endpoint], timeout=10, on_progress=on_progress),
             "right": connect("right", connect=[survivor.endpoint], timeout=10)}
    result = {}
    try:
        coordinator = Coordinator(cells, on_event=on_event)
        runner = threading.Thread(target=lambda: result.update(
            outcome=coordinator.run_mission(REFILL, manager, workdir=tmp_path / "plan")))
        runner.start()
        assert blocked.wait(120), events  # observed: left is in its second pick
        doomed.kill()
        assert lost.wait(30), events
        runner.join(120)
        assert not runner.is_alive()
        right_tasks = cells["right"].status()
        right_board = {o["id"]: o["parameters"] for o in cells["right"].blackboard()}
    finally:
        for cell in cells.values():
            cell.close()
    outcome = result["outcome"]
    assert not outcome.achieved and outcome.lost == ["left"]
    left_steps = [s for s in outcome.plan.steps if s.planned.cell == "left"]
    assert [s.status for s in left_steps] == ["done", "done", "lost", "skipped"]
    assert outcome.done("left") == [s.planned.step["id"] for s in left_steps[:2]]
    assert "cell 'left' LOST: 2/4 steps done" in outcome.summary()
    assert len(outcome.done("right")) == 4 and all(str(s) == "done" for _, _, s in right_tasks)
    assert {right_board[b]["location"] for b in ("brick_0", "brick_1")} == {"slot_0", "slot_1"}
    left_board = board_of(doomed)  # what the killed cell committed: one brick stored, the pick it died in none
    assert sorted(left_board[b]["location"] for b in ("brick_0", "brick_1")) in (["slot_0", "table"],
                                                                              ["slot_1", "table"])


def test_cells_with_different_domains_are_refused():
    state = {"domain": "(define (domain a) (:requirements :strips :typing) (:types t) (:predicates (p ?x - t)))",
             "objects": {"x": "t"}, "atoms": [], "goal": ["(p x)"]}
    other = {**state, "domain": state["domain"].replace("(domain a)", "(domain b)")}
    with pytest.raises(CombinedError, match="different planning domains"):
        CombinedTask({"one": CellState.from_reply("one", state), "two": CellState.from_reply("two", other)})
    task = CombinedTask({"one": CellState.from_reply("one", state), "two": CellState.from_reply("two", state)})
    assert task.goal == ["(p one.x)", "(p two.x)"]
    assert ("owned-by", "two.x", "two") in task.init
