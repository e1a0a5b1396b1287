"""``repac mission MISSION --resume``: go on with a mission a crash interrupted.

The last task of the execution record, if it never ended, is the mission's: a plan
the planner made for it (its steps are recorded, as no file holds them) or the
mission's refresh plan. The world is put back (the robot's checkpoint, when it
saves them: :func:`repac_core.resume.restore_world`), the recorded plan goes on
from its first step not done (:func:`repac_core.resume.find_resume_point`: a done
step never runs twice; the interrupted one re-checks its preconditions as it
starts), and then the mission runs as usual: it plans from the world as it is now,
which is an empty plan if the recorded one reached the goal. When the recorded
plan cannot go on (a precondition no longer holds), the reason is told and the
mission replans from the world as it is.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .errors import RepacError
from .plan import ActionPlan, parse_plan
from .record import TaskRecord, plan_source, read_task, read_tasks
from .resume import find_resume_point, restore_world
from .task import TaskStatus


def recorded_plan(record: Any, task: TaskRecord, describe: Any) -> ActionPlan | None:
    """The plan of a recorded task that came from no file (its "plan" event), or None."""
    for event in read_task(record, task.id)[1]:
        if event.kind == "task" and event.what == "plan":
            return parse_plan(event.data, describe, source=task.source)
    return None


def resume_mission(app: Any, mission: Any, backend: str | None = None,
                   on_event: Callable[[str], None] | None = None) -> Any:
    """Continue the interrupted task of ``mission``, then run the mission; returns its report."""
    tell = on_event or (lambda text: None)
    if app.record is None:
        raise RepacError(f"{app.config.source}: --resume needs the execution record, and this application "
                         "keeps none (set [record] path, or use a blackboard file)")
    path = app.record.path
    tasks = read_tasks(path)
    if not tasks or not tasks[-1].unfinished:
        last = f"its last task ({tasks[-1].id}, plan {tasks[-1].plan!r}) ended {tasks[-1].status}" if tasks \
            else "it records no task"
        raise RepacError(f"{path}: {last}: nothing to resume (run the mission without --resume)")
    plan = _plan_of(app, mission, tasks[-1])
    point = find_resume_point(path, plan)
    tell(point.note)
    tell(restore_world(app.robot, point))
    if point.first_step < len(plan.steps):
        task = app.submit(plan, first_step=point.first_step, results=point.results, resumes=point.task.id)
        task.wait()
        if task.status is TaskStatus.STOPPED:
            raise RepacError(f"the resumed task {task.id} was stopped: {task.failure}")
        if task.status is not TaskStatus.DONE:
            tell(f"the recorded plan cannot go on: {task.failure}; planning again from the world as it is now")
    return app.run_mission(mission, backend, on_event=on_event)


def _plan_of(app: Any, mission: Any, last: TaskRecord) -> ActionPlan:
    """The interrupted task's plan: one planned for ``mission``, or its refresh plan; else refused."""
    planner = app.planner
    if last.source.startswith("plan for ") and last.plan == mission.name:
        plan = recorded_plan(app.record.path, last, app.manager.describe)
        if plan is not None:
            return plan
        raise RepacError(f"{app.record.path}: task {last.id} of mission {mission.name!r} has no recorded plan "
                         "(recorded by an older repac): run the mission without --resume")
    if planner.refresh and last.source == plan_source(planner.refresh):
        return app.load_plan(planner.refresh)
    raise RepacError(f"{app.record.path}: the unfinished task {last.id} (plan {last.plan!r}, {last.source}) is "
                     f"not one of mission {mission.name!r}: not resuming it here")
