"""``repac mission --resume`` after ``kill -9`` (issue 15.2), in real processes with a real planner.

The stage-3 application of ``tests/test_faults_signals.py`` (three bricks on the table, three
storage slots, ``pick_brick`` and ``place_brick`` of ``tests/drivers/repac_with_test_skills.py``,
pyperplan), with ``pick_brick`` done after 20 cycles. The kill waits on a line the process
printed (a pick starting to move); the resume goes on with the recorded plan and the mission
then finds its goal holding: every slot filled once, every brick in one slot.
"""

from __future__ import annotations

import signal
import sys

import pytest
from support import stage3_config
from test_faults_signals import DRIVER, PLANNING, Process

from repac_core.blackboard import Blackboard
from repac_core.record import read_task, read_tasks

pytestmark = pytest.mark.timeout(600)
ENV = {"REPAC_DISABLE_PLUGINS": "skills_lego,skills_vision", "REPAC_TEST_PICK_CYCLES": "20"}


@pytest.fixture
def stage3(tmp_path):
    config = stage3_config(tmp_path, tmp_path / "board.sqlite", PLANNING / "domain.pddl", PLANNING / "symbols.yaml",
                           'backend = "pyperplan"')
    (tmp_path / "refill.yaml").write_text('name: refill\ngoal: "(forall (?s - slot) (slot-filled ?s))"\n')
    seeded = Process(sys.executable, str(DRIVER), "seed", str(config), cwd=tmp_path, **ENV)
    assert seeded.finish(300)[0] == 0
    return tmp_path


def _mission(folder, *more: str) -> Process:
    return Process(sys.executable, str(DRIVER), "mission", "refill.yaml", "--config", "repac.toml", *more,
                   cwd=folder, **ENV)


def test_a_mission_killed_in_a_step_resumes_its_recorded_plan_and_fills_every_slot_once(stage3):
    first = _mission(stage3)
    first.wait_for("status place_brick: COMPLETE -> RESETTING")  # one brick stored, the next pick to come
    first.wait_for("status pick_brick: STARTING -> EXECUTE")
    with first._new:
        first._new.wait_for(lambda: first.ended or sum("pick_brick: STARTING -> EXECUTE" in line
                                                        for line in first.lines) >= 2, 120)
    first.popen.send_signal(signal.SIGKILL)
    code, out, err = first.finish()
    assert code == -signal.SIGKILL, (out, err)
    resumed = _mission(stage3, "--resume")
    code, out, err = resumed.finish(300)
    assert code == 0, (out, err)
    assert "-- resuming task 1 of plan 'refill'" in out and "mission 'refill': achieved" in out
    board = Blackboard.load(stage3 / "board.sqlite")
    slots = {b.id: b["location"] for b in board.query("brick")}
    assert sorted(slots.values()) == ["slot_0", "slot_1", "slot_2"], slots
    path = stage3 / "board.sqlite"
    tasks = read_tasks(path)
    assert tasks[1].resumes == tasks[0].id and tasks[1].status == "done"
    placed = [e.name for t in tasks[:2] for e in read_task(path, t.id)[1]
              if e.kind == "step" and e.what == "done" and e.name.startswith("place")]
    assert len(placed) == len(set(placed)) == 3, placed  # each place step of the plan ran once


def test_mission_resume_with_nothing_to_resume_says_so(stage3):
    code, out, err = _mission(stage3, "--resume").finish(300)
    assert code == 2 and "nothing to resume" in err, (out, err)
