"""Resume after ``kill -9`` (issue 15.2) of a real ``repac run`` of a stage-2 plan: six bricks
moved from the tray into six slots on the blackboard (``transfer`` of
``tests/drivers/repac_resume_skills.py``, which refuses a brick not on the tray or a slot
not empty, so a brick placed twice fails the run). Every kill waits on a line the process
printed first; where in the step it then lands is random, and every moment must resume."""

from __future__ import annotations

import os
import random
import signal
import sys
import time

import pytest
from support import ROOT
from test_faults_signals import Process

from repac_core.blackboard import Blackboard
from repac_core.record import read_task, read_tasks

pytestmark = pytest.mark.timeout(600)

DRIVER = ROOT / "tests" / "drivers" / "repac_resume_skills.py"
BRICKS = 6
SEED = int(os.environ.get("REPAC_RESUME_SEED", "15"))


def _plan_text(long_step: int | None = None, hang: int | None = None, long_cycles: int = 100_000) -> str:
    lines = ["name: shelve", "steps:"]
    for i in range(1, BRICKS + 1):
        cycles = long_cycles if i == long_step else 20
        lines.append(f"  - {{id: put{i}, skill: transfer, parameters: {{brick: brick{i}, slot: slot{i}, "
                     f"cycles: {cycles}, hang: {'true' if i == hang else 'false'}}}}}")
    return "\n".join(lines) + "\n"


@pytest.fixture
def cell(tmp_path):
    """A stage-2 application folder: configuration, plan, a board with six bricks on the tray."""
    (tmp_path / "repac.toml").write_text('[application]\nstage = 2\n[components.blackboard]\n'
                                         'path = "state.sqlite"\n')
    (tmp_path / "plan.yaml").write_text(_plan_text())
    seeded = Process(sys.executable, str(DRIVER), "seed", "repac.toml", str(BRICKS), cwd=tmp_path)
    assert seeded.finish()[0] == 0
    return tmp_path


def _run(folder, *more: str) -> Process:
    return Process(sys.executable, str(DRIVER), "run", "plan.yaml", "--config", "repac.toml", *more, cwd=folder)


def _wait_count(process: Process, text: str, count: int, timeout: float = 120) -> None:
    """Until ``count`` lines of stdout hold ``text``."""
    def seen() -> int:
        return sum(text in line for line in process.lines)
    with process._new:
        process._new.wait_for(lambda: process.ended or seen() >= count, timeout)
    assert seen() >= count, process.lines


def _wait_recorded(folder, step_id: str, timeout: float = 120) -> None:
    """Until the record in ``folder`` holds the start of step ``step_id`` (polled: another process writes it)."""
    import threading
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for task in read_tasks(folder / "state.sqlite"):
            if any(e.kind == "step" and e.name == step_id and e.what == "started"
                   for e in read_task(folder / "state.sqlite", task.id)[1]):
                return
        threading.Event().wait(0.02)
    raise AssertionError(f"the record never showed step {step_id} started")


def _kill(process: Process) -> int:
    process.popen.send_signal(signal.SIGKILL)
    return process.finish()[0]


def _check_the_end(folder) -> None:
    """Every brick in its own slot, each slot holding its brick; no step done twice."""
    board = Blackboard.load(folder / "state.sqlite")
    for i in range(1, BRICKS + 1):
        assert board.get(f"brick{i}")["at"] == f"slot{i}" and board.get(f"slot{i}")["holds"] == f"brick{i}"
    done: dict[str, int] = {}
    for task in read_tasks(folder / "state.sqlite"):
        for event in read_task(folder / "state.sqlite", task.id)[1]:
            if event.kind == "step" and event.what == "started":
                assert event.name not in done, f"step {event.name} started again in task {task.id} after it was done"
            if event.kind == "step" and event.what == "done":
                done[event.name] = task.id
            if event.kind == "board":  # a brick moved twice would show as a second change of it
                assert event.data["parameters"] in ({"at": event.name.replace("brick", "slot")},
                                                    {"holds": event.name.replace("slot", "brick")})
    moves = [e.name for t in read_tasks(folder / "state.sqlite")
             for e in read_task(folder / "state.sqlite", t.id)[1] if e.kind == "board"]
    assert sorted(moves) == sorted(f"{kind}{i}" for kind in ("brick", "slot") for i in range(1, BRICKS + 1))


def _resume_to_the_end(folder, rng: random.Random, kills_left: int) -> list[str]:
    """Resume (killing the resume itself, at random, up to ``kills_left`` times) until the plan is done."""
    notes = []
    while True:
        process = _run(folder, "--resume")
        process.wait_for("resuming task")
        note = next(line for line in process.lines if line.startswith("resuming task"))
        notes.append(note)
        if kills_left and "going on with step" in note and rng.random() < 0.5:
            first = int(note.rsplit("going on with step ", 1)[1].split()[0])
            process.wait_for(f"[{first}/{BRICKS}] put{first} (transfer) ...")
            time.sleep(rng.uniform(0, 0.08))  # not to synchronise: to spread the kill over the step
            _kill(process)
            kills_left -= 1
            continue
        code, out, err = process.finish()
        assert code == 0, (out, err)
        assert "plan 'shelve' done" in out
        return notes


def test_kills_at_random_moments_each_resumed_to_completion_place_every_brick_once(tmp_path):
    rng = random.Random(SEED)
    for round_ in range(4):
        folder = tmp_path / f"round{round_}"
        folder.mkdir()
        (folder / "repac.toml").write_text('[application]\nstage = 2\n[components.blackboard]\n'
                                           'path = "state.sqlite"\n')
        # the last step runs ~2 s: the kill, at most 0.08 s after a marker of an earlier step, lands before the end
        (folder / "plan.yaml").write_text(_plan_text(long_step=BRICKS, long_cycles=400))
        assert Process(sys.executable, str(DRIVER), "seed", "repac.toml", str(BRICKS), cwd=folder).finish()[0] == 0
        step = rng.randint(1, BRICKS - 2)  # two steps, the long one among them, are left after the marker
        marker = f"[{step}/{BRICKS}] put{step} (transfer) " + rng.choice(["...", "done in"])
        first = _run(folder)
        first.wait_for(marker)
        time.sleep(rng.uniform(0, 0.08))  # not to synchronise: to spread the kill over the step
        assert _kill(first) == -signal.SIGKILL, f"seed {SEED} round {round_}: the run ended before the kill"
        notes = _resume_to_the_end(folder, rng, kills_left=1)
        _check_the_end(folder)
        print(f"seed {SEED} round {round_}: killed after {marker!r}; " + " | ".join(notes))


def test_a_kill_inside_a_step_resumes_at_that_step_and_never_repeats_the_ones_before(cell):
    (cell / "plan.yaml").write_text(_plan_text(long_step=3))
    first = _run(cell)
    first.wait_for("[3/6] put3 (transfer) ...")
    assert _kill(first) == -signal.SIGKILL
    (cell / "plan.yaml").write_text(_plan_text())  # the same steps ... but not the same file
    changed = _run(cell, "--resume")
    code, out, err = changed.finish()
    assert code == 2 and out == ""
    assert err == ("repac: error: plan.yaml: the plan file changed since task 1 ran; not resuming (nothing "
                   "was run; run it without --resume to start afresh)\n")
    assert len(read_tasks(cell / "state.sqlite")) == 1
    (cell / "plan.yaml").write_text(_plan_text(long_step=3))
    board = Blackboard.open(cell / "state.sqlite")  # the brick was taken off the tray meanwhile
    board.update("brick3", at="floor")
    board.close()
    refused = _run(cell, "--resume")
    code, out, err = refused.finish()
    assert code == 1
    assert ("resuming task 1 of plan 'shelve': 2 of 6 step(s) were done; step 'put3' (transfer) was "
            "interrupted before its changes were written: it runs again, its preconditions checked as it "
            "starts; going on with step 3 ('put3')") in out
    assert "[1/6]" not in out and "[2/6]" not in out
    assert "brick brick3 is not on the tray (it is at 'floor')" in err
    board = Blackboard.load(cell / "state.sqlite")
    assert [board.get(f"brick{i}")["at"] for i in range(1, 7)] == ["slot1", "slot2", "floor", "tray", "tray", "tray"]
    tasks = read_tasks(cell / "state.sqlite")
    assert [(t.status, t.resumes) for t in tasks] == [("running", None), ("failed", 1)]


def test_a_kill_after_a_steps_changes_were_written_counts_it_done_and_never_places_its_brick_twice(cell):
    (cell / "plan.yaml").write_text(_plan_text(hang=4))
    first = _run(cell)
    _wait_count(first, "status transfer: COMPLETE -> RESETTING", 4)  # put4's changes are written, its done is not
    assert not any("[4/6] put4 (transfer) done" in line for line in first.lines)
    assert _kill(first) == -signal.SIGKILL
    assert Blackboard.load(cell / "state.sqlite").get("brick4")["at"] == "slot4"
    code, out, err = _run(cell, "--resume").finish()
    assert code == 0, (out, err)
    assert ("3 of 6 step(s) were done; step 'put4' was interrupted after its blackboard changes were written: "
            "it counts as done; going on with step 5 ('put5')") in out
    assert "[4/6]" not in out and "[5/6] put5 (transfer) done" in out
    _check_the_end(cell)


def test_a_step_counted_done_in_an_earlier_resume_stays_done_in_the_next(cell):
    """Kill 1 after put4's changes landed (counted done, no done event); the resume does put5 and
    is killed in put6; the second resume goes on with put6: put5 is never run twice."""
    (cell / "plan.yaml").write_text(_plan_text(long_step=6, hang=4, long_cycles=2000))  # put6: about 10 s
    first = _run(cell)
    _wait_count(first, "status transfer: COMPLETE -> RESETTING", 4)
    assert _kill(first) == -signal.SIGKILL
    second = _run(cell, "--resume")
    _wait_count(second, "[6/6] put6 (transfer) ...", 1)  # put6 (100,000 cycles) runs
    _wait_recorded(cell, "put6")  # and the record holds its start, with put5's end
    assert _kill(second) == -signal.SIGKILL
    code, out, err = _run(cell, "--resume").finish()
    assert code == 0, (out, err)
    assert "step 'put4' was interrupted after its blackboard changes were written: it counts as done" in out
    assert "going on with step 6 ('put6')" in out and "[5/6]" not in out
    _check_the_end(cell)


def test_resume_with_nothing_to_resume_or_no_record_says_so(cell, tmp_path):
    done = _run(cell)
    assert done.finish()[0] == 0
    again = _run(cell, "--resume")
    code, out, err = again.finish()
    assert code == 2 and "task 1 of plan plan.yaml ended done: nothing to resume" in err
    stage1 = tmp_path / "stage1"
    stage1.mkdir()
    (stage1 / "repac.toml").write_text('[application]\nname = "one"\n')
    (stage1 / "plan.yaml").write_text("steps:\n  - {skill: log, parameters: {message: hi}}\n")
    code, out, err = _run(stage1, "--resume").finish()
    assert code == 2 and "repac.toml: --resume needs the execution record, and this application keeps none" in err
    (stage1 / "repac.toml").write_text('[record]\npath = "r.sqlite"\n')
    code, out, err = _run(stage1, "--resume").finish()
    assert code == 2 and "r.sqlite: no recorded task of plan plan.yaml: nothing to resume" in err
