"""Faults stay contained (issue 11.2): whatever raises in a hook, a callback or a routine fails
that task with the error, and the next task runs. Through the public Application API, with the
real basic skills and test skills, each trigger on its own application."""

from __future__ import annotations

import threading

import pytest
from support import Counter, manager_with

from repac_core import PrimitiveSkill, SkillDescription
from repac_core.app import Application
from repac_core.task import TaskStatus


class Exits(PrimitiveSkill):
    description = SkillDescription("exits", "calls sys.exit in EXECUTE")

    def on_execute(self):
        raise SystemExit(3)


class Interrupts(PrimitiveSkill):
    description = SkillDescription("interrupts", "raises KeyboardInterrupt in EXECUTE")

    def on_execute(self):
        raise KeyboardInterrupt


class Braking(PrimitiveSkill):
    """Records that its abort routine ran: a fault must still brake the robot."""

    description = SkillDescription("braking", "exits in EXECUTE, brakes in ABORTING")
    braked = threading.Event()

    def on_execute(self):
        raise SystemExit("no")

    def on_aborting(self):
        type(self).braked.set()


def _app(*hooks_and_skills, **hooks) -> Application:
    return Application(manager=manager_with(Counter, Exits, Interrupts, Braking, *hooks_and_skills, **hooks))


def _plan(app, *skills):
    return app.parse_plan({"steps": [{"skill": s} for s in skills]})


def _next_task_runs(app) -> None:
    task = app.run(_plan(app, "counter"), timeout=20)
    assert task.status is TaskStatus.DONE, task.failure
    assert app.controller._worker.is_alive(), "the controller thread died"


@pytest.mark.parametrize("hook", ["repac_task_started", "repac_task_finished"])
def test_a_task_hook_that_raises_fails_that_task_and_the_next_runs(hook):
    seen = []

    def broken(task):
        seen.append(task.id)
        if len(seen) == 1:
            raise RuntimeError("hook blew up")

    app = _app(**{hook: broken})
    try:
        task = app.run(_plan(app, "counter"), timeout=20)
        assert task.status is TaskStatus.FAILED
        message = str(task.failure)
        assert f"{hook} hook failed: RuntimeError: hook blew up (in broken" in message
        if hook == "repac_task_started":
            assert task.results == {}, "a task whose start hook failed does not run"
        else:
            assert list(task.results) == ["step1"], "it ran; its finish hook failed"
        _next_task_runs(app)
    finally:
        app.close()


def test_a_skill_status_hook_that_raises_aborts_the_skill_and_fails_that_task_only():
    def status(event):
        if event.skill == "counter" and event.to_state.value == "EXECUTE" and not status.fired:
            status.fired = True
            raise ValueError("observer broken")
    status.fired = False

    app = _app(repac_skill_status=status)
    try:
        task = app.run(_plan(app, "counter", "counter"), timeout=20)
        assert task.status is TaskStatus.FAILED
        assert (task.failure.step, task.failure.state) == ("step1", "ABORTED")
        assert "status observer" in task.failure.error and "ValueError: observer broken" in task.failure.error
        assert "in status" in task.failure.error, "the message names the hook implementation"
        _next_task_runs(app)
    finally:
        app.close()


@pytest.mark.parametrize("when", ["started", "done"])
def test_a_progress_callback_that_raises_fails_that_task_and_the_next_runs(when):
    def progress(event):
        if event.status == when and progress.armed:
            progress.armed = False
            raise RuntimeError(f"printer jammed on {when}")
    progress.armed = True

    app = _app()
    app.tasks.on_progress = progress
    try:
        task = app.run(_plan(app, "counter", "counter"), timeout=20)
        assert task.status is TaskStatus.FAILED
        assert task.failure.step == "step1"
        assert f"progress callback failed on {when!r}: RuntimeError: printer jammed on {when}" in task.failure.error
        assert list(task.results) == ([] if when == "started" else ["step1"])
        _next_task_runs(app)
    finally:
        app.close()


def test_sys_exit_in_a_routine_fails_the_task_after_the_abort_routine_ran():
    Braking.braked.clear()
    app = _app()
    try:
        task = app.run(_plan(app, "exits"), timeout=20)
        assert task.status is TaskStatus.FAILED
        assert task.failure.state == "ABORTED" and task.failure.error == "SystemExit: 3"
        task = app.run(_plan(app, "braking"), timeout=20)
        assert task.failure.state == "ABORTED" and Braking.braked.is_set()
        _next_task_runs(app)
    finally:
        app.close()


def test_keyboard_interrupt_in_a_routine_fails_the_task_and_reaches_the_main_thread():
    app = _app()
    try:
        with pytest.raises(KeyboardInterrupt):
            task = app.submit(_plan(app, "interrupts"))
            task.wait(20)
            threading.Event().wait(20)  # the interrupt comes to the main thread once the task is released
        assert task.status is TaskStatus.FAILED
        assert task.failure.state == "ABORTED" and "KeyboardInterrupt" in task.failure.error
        _next_task_runs(app)
    finally:
        app.close()


def test_a_broken_status_observer_does_not_hide_the_state_change_from_the_others():
    skill = Counter()
    events = []

    def broken(event):
        raise RuntimeError("nope")

    skill.subscribe(broken)
    skill.subscribe(events.append)
    skill.start(n=2)
    assert skill.spin() is skill.state.ABORTED
    assert [(e.from_state.value, e.to_state.value) for e in events] == [
        ("IDLE", "STARTING"), ("STARTING", "ABORTING"), ("ABORTING", "ABORTED")]
    assert "status observer" in skill.error and "RuntimeError: nope" in skill.error
