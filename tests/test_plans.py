"""Action plans: checked whole before anything runs, then run step by step."""

from __future__ import annotations

import threading

import pytest
from support import Blocker, Counter, manager_with

from repac_core import Param, PlanError, PrimitiveSkill, SkillDescription
from repac_core.app import Application
from repac_core.task import TaskStatus


class Fails(PrimitiveSkill):
    description = SkillDescription("fails", "fails in EXECUTE", parameters=(Param("why", "str"),))

    def on_execute(self):
        raise RuntimeError(self.parameters["why"])


@pytest.fixture(scope="module")
def app():
    application = Application(manager=manager_with(Counter, Blocker, Fails))
    yield application
    application.close()


def _write(tmp_path, text: str):
    path = tmp_path / "plan.yaml"
    path.write_text(text)
    return path


def _problems(app, tmp_path, text: str) -> str:
    with pytest.raises(PlanError) as caught:
        app.load_plan(_write(tmp_path, text))
    message = str(caught.value)
    assert message.startswith(f"{tmp_path / 'plan.yaml'}: invalid action plan")
    return message


def test_a_valid_plan_forwards_results_between_steps(app, tmp_path):
    plan = app.load_plan(_write(tmp_path, """
name: two counts
steps:
  - id: first
    skill: counter
    parameters: {n: 2, label: hello}
  - skill: counter
    parameters: {n: $first.count, label: $first.label}
"""))
    task = app.run(plan, timeout=10)
    assert task.status is TaskStatus.DONE
    assert task.results == {"first": {"count": 2, "label": "hello"}, "step2": {"count": 2, "label": "hello"}}


@pytest.mark.parametrize("body, expected", [
    ("- skill: teleport", "step 1 ('step1'): field 'skill': unknown skill 'teleport'"),
    ("- skill: counter\n  parameters: {speed: 3}", "step 1 ('step1'): parameter 'speed': unknown for skill 'counter'"),
    ("- skill: counter\n  parameters: {n: three}", "step 1 ('step1'): parameter 'n': expected an integer, got str"),
    ("- skill: fails", "step 1 ('step1'): parameter 'why': missing (required by 'fails', type str)"),
    ("- skill: counter\n  parameters: {n: $later.count}", "parameter 'n': reference '$later.count': no earlier step 'later'"),
    ("- {id: a, skill: counter}\n- skill: counter\n  parameters: {n: $a.cycles}",
     "step 2 ('step2'): parameter 'n': reference '$a.cycles': skill 'counter' has no result 'cycles'"),
    ("- {id: a, skill: counter}\n- skill: counter\n  parameters: {n: $a.label}",
     "reference '$a.label' gives str, expected int"),
    ("- {id: a, skill: counter}\n- {id: a, skill: counter}", "step 2 ('a'): field 'id': duplicate step id 'a'"),
    ("- {skill: counter, param: {n: 1}}", "step 1 ('step1'): unknown field 'param'"),
    ("- skill: counter\n  parameters: {n: $broken}", "bad reference '$broken'"),
])
def test_plan_errors_name_file_step_and_field(app, tmp_path, body, expected):
    assert expected in _problems(app, tmp_path, "steps:\n" + "\n".join("  " + line for line in body.splitlines()))


def test_every_problem_of_a_plan_is_reported_at_once(app, tmp_path):
    message = _problems(app, tmp_path, "steps:\n  - skill: teleport\n  - skill: counter\n    parameters: {n: x}\n")
    assert "unknown skill 'teleport'" in message and "parameter 'n'" in message


@pytest.mark.parametrize("text, expected", [
    ("steps: [", "not valid YAML"),
    ("just a string", "expected a mapping with 'steps'"),
    ("steps: []", "'steps' must be a non-empty list"),
    ("stpes: []", "unknown key(s) stpes"),
])
def test_malformed_plan_files(app, tmp_path, text, expected):
    assert expected in _problems(app, tmp_path, text)


def test_a_missing_plan_file_is_named(app, tmp_path):
    with pytest.raises(PlanError, match="nowhere.yaml: invalid action plan:\n  cannot read"):
        app.load_plan(tmp_path / "nowhere.yaml")


def test_a_failing_step_stops_the_plan_with_a_report(app):
    plan = app.parse_plan({"steps": [{"skill": "counter"}, {"id": "bad", "skill": "fails", "parameters": {"why": "no air"}},
                                     {"skill": "counter"}]})
    task = app.run(plan, timeout=10)
    assert task.status is TaskStatus.FAILED
    assert (task.failure.step, task.failure.skill, task.failure.state) == ("bad", "fails", "ABORTED")
    assert "RuntimeError: no air" in task.failure.error
    assert list(task.results) == ["step1"]


class _Steps:
    """The task's progress events, waited on (no polling): ``started(i)`` blocks until step
    ``i`` has started; ``then`` runs an action on the task's thread as an event arrives."""

    def __init__(self, then=None) -> None:
        self.events, self.then = [], then or (lambda progress: None)
        self._changed = threading.Condition()

    def __call__(self, progress) -> None:
        self.then(progress)
        with self._changed:
            self.events.append(progress)
            self._changed.notify_all()

    def started(self, index: int, timeout: float = 30.0) -> None:
        with self._changed:
            seen = self._changed.wait_for(
                lambda: any(p.index == index and p.status == "started" for p in self.events), timeout)
        assert seen, f"step {index + 1} never started"


def test_hold_unhold_and_stop_of_the_task_reach_the_running_skill(app):
    Blocker.release.clear()
    # once step 2 starts the blocker must block again: cleared on the task's thread, as it starts
    steps = _Steps(then=lambda p: Blocker.release.clear() if (p.index, p.status) == (1, "started") else None)
    app.tasks.on_progress = steps
    try:
        task = app.submit(app.parse_plan({"steps": [{"skill": "blocker"}, {"skill": "blocker"}]}))
        steps.started(0)  # from here a hold reaches the skill (before, the plan pauses before it)
        app.controller.hold()
        assert task.wait_until(TaskStatus.HELD, timeout=30) is TaskStatus.HELD
        assert task.skill.state.value == "HELD"
        app.controller.unhold()
        assert task.wait_until(TaskStatus.RUNNING, timeout=30) is TaskStatus.RUNNING
        Blocker.release.set()
        steps.started(1)
        app.controller.stop()
        assert task.wait(30) is TaskStatus.STOPPED
        assert task.failure.step == "step2" and task.failure.state == "STOPPED"
        assert [(p.index, p.status) for p in steps.events] == [(0, "started"), (0, "done"), (1, "started"),
                                                               (1, "stopped")]
    finally:
        app.tasks.on_progress = None
        Blocker.release.set()


def test_tasks_queue_and_report_status(app):
    Blocker.release.clear()
    first = app.submit(app.parse_plan({"name": "first", "steps": [{"skill": "blocker"}]}))
    second = app.submit(app.parse_plan({"name": "second", "steps": [{"skill": "counter"}]}))
    assert first.wait_until(TaskStatus.RUNNING, timeout=30) is TaskStatus.RUNNING
    assert second.status is TaskStatus.QUEUED
    Blocker.release.set()
    assert second.wait(30) is TaskStatus.DONE and first.status is TaskStatus.DONE
    statuses = {name: status for _, name, status in app.controller.status()}
    assert statuses["first"] is TaskStatus.DONE and statuses["second"] is TaskStatus.DONE


def test_abort_from_another_thread_fails_the_task(app):
    Blocker.release.clear()
    steps = _Steps()
    app.tasks.on_progress = steps
    try:
        task = app.submit(app.parse_plan({"steps": [{"skill": "blocker"}]}))
        steps.started(0)
        threading.Thread(target=app.controller.abort).start()
        assert task.wait(30) is TaskStatus.FAILED
        assert task.failure.state == "ABORTED" and "task aborted" in task.failure.error
    finally:
        app.tasks.on_progress = None
        Blocker.release.set()


def test_plans_may_carry_metadata_for_tools(app):
    plan = app.parse_plan({"metadata": {"product": "tower"},
                           "steps": [{"skill": "counter", "metadata": {"brick": "b1"}}]})
    assert plan.metadata == {"product": "tower"} and plan.steps[0].metadata == {"brick": "b1"}
    with pytest.raises(PlanError, match="step 1 \\('step1'\\): field 'metadata': expected a mapping"):
        app.parse_plan({"steps": [{"skill": "counter", "metadata": 3}]})
