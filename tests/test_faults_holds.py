"""Holds are never lost (issue 15.4): a hold accepted at any moment of a task is honoured
(the task is held: in a skill, between steps or after the last one) or refused with a
message; 500 tasks, a hold at a random moment of each."""

from __future__ import annotations

import random
import threading
import time

import pytest
from support import Counter, manager_with

from repac_core.app import Application
from repac_core.task import CommandRefused, TaskStatus

TASKS = 500


class Quick(Counter):
    cycle_time = 0.0002  # a few ms per task: holds land in every phase of it


@pytest.fixture(scope="module")
def app():
    application = Application(manager=manager_with(Quick))
    yield application
    application.close()


def test_every_accepted_hold_holds_and_every_refused_one_says_why(app):
    rng = random.Random(15)
    plan = app.parse_plan({"steps": [{"skill": "counter", "parameters": {"n": 3}},
                                     {"skill": "counter", "parameters": {"n": 6}}]})
    where: dict[str, int] = {}
    for number in range(TASKS):
        task = app.submit(plan)
        time.sleep(rng.uniform(0, 0.006))  # a random moment, not a synchronisation: every outcome is checked
        try:
            task.hold()
        except CommandRefused as refused:
            assert f"task {task.id}" in str(refused) and ("finishing" in str(refused) or "already" in str(refused))
            assert task.wait(30) is TaskStatus.DONE, task.failure
            where["refused"] = where.get("refused", 0) + 1
            continue
        status = task.wait_until(TaskStatus.HELD, timeout=30)
        assert status is TaskStatus.HELD, f"task {number}: hold accepted but the task ended {status}"
        skill = task.skill
        phase = "in a skill" if skill is not None and skill.state.value == "HELD" else "between or after steps"
        where[phase] = where.get(phase, 0) + 1
        task.unhold()
        assert task.wait(30) is TaskStatus.DONE, task.failure
        assert len(task.results) == 2
    print(f"{TASKS} holds: {where}")
    assert sum(where.values()) == TASKS and where.get("in a skill", 0) > 0


def test_a_hold_that_comes_as_the_last_step_completes_holds_the_task_before_it_is_done(app):
    """The window of issue 15.4: the hold is accepted while the last step completes."""
    completing = threading.Event()
    go_on = threading.Event()

    class Slow(Counter):
        def on_completing(self):
            completing.set()
            go_on.wait(30)
            return super().on_completing()

    application = Application(manager=manager_with(Slow))
    try:
        task = application.submit(application.parse_plan({"steps": [{"skill": "counter"}]}))
        assert completing.wait(30)
        task.hold()  # accepted: the skill cannot hold in COMPLETING, so the task holds after the step
        go_on.set()
        assert task.wait_until(TaskStatus.HELD, timeout=30) is TaskStatus.HELD
        assert task.results == {"step1": {"count": 3, "label": ""}}
        task.unhold()
        assert task.wait(30) is TaskStatus.DONE
        with pytest.raises(CommandRefused, match=f"task {task.id} has already done: hold refused"):
            task.hold()
    finally:
        go_on.set()
        application.close()
