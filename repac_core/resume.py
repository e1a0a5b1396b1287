"""Resume after a crash (``repac run PLAN --resume``): go on from the first step not done.

The execution record (:mod:`repac_core.record`) says which steps of the last,
unfinished task of the plan were done (across earlier resumes of it, too). The
resumed task starts at the first step not done, with the recorded results of the
steps before it, so a completed step is never repeated.

The interrupted step (started, not done) is the one that needs judgement. Its
blackboard changes are written in one transaction at COMPLETING, with their record
(the record lives in the board's file); the process may have died just after that
commit. So the step counts as done when the record holds board changes it made;
otherwise it runs again, and its STARTING
re-checks its preconditions against the blackboard before anything moves (a brick
that is not where the step expects it fails the step, naming why).

The world: a robot that can save its state (:class:`~repac_core.robot.Checkpointing`,
the simulated cell) has it saved with each step's start, each blackboard write and
the task's end, in the record's transaction; :func:`restore_world` puts the newest
of the chain back before the resumed task starts, so the world is where the record
and the blackboard say (an interrupted step re-runs from the world it started in; a
brick held between two steps is held again). A robot without it resumes from the
world as it is, and a held object the blackboard names may have fallen: the
interrupted step's preconditions, checked as it starts, say so.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import RepacError
from .plan import ActionPlan, Ref
from .record import (
    Checkpoint,
    EventRecord,
    TaskRecord,
    plan_digest,
    plan_source,
    process_alive,
    read_checkpoint,
    read_task,
    read_tasks,
)
from .robot import checkpointer


@dataclass
class ResumePoint:
    """Where a resumed task starts, and why."""

    task: TaskRecord
    first_step: int
    results: dict[str, dict[str, Any]] = field(default_factory=dict)
    note: str = ""
    #: the newest saved robot state of the task and those it resumed (None: none saved)
    checkpoint: Checkpoint | None = None


def find_resume_point(record: Path, plan: ActionPlan) -> ResumePoint:
    """The point to resume ``plan`` from, or a :class:`RepacError` saying why there is none."""
    source = plan_source(plan.source)
    mine = [t for t in read_tasks(record) if t.source == source]
    if not mine:
        raise RepacError(f"{record}: no recorded task of plan {plan.source}: nothing to resume")
    last = mine[-1]
    if not last.unfinished:
        raise RepacError(f"{record}: task {last.id} of plan {plan.source} ended {last.status}: nothing to resume "
                         "(run it again without --resume)")
    if last.pid != os.getpid() and process_alive(last.pid):
        raise RepacError(f"{record}: task {last.id} of plan {plan.source} is still running in process {last.pid}")
    if plan_digest(plan.source) != last.plan_sha256:
        raise RepacError(f"{plan.source}: the plan file changed since task {last.id} ran; not resuming "
                         "(nothing was run; run it without --resume to start afresh)")
    chain = _chain(last, {t.id: t for t in mine})
    events = [e for task in chain for e in read_task(record, task.id)[1]]
    done, results = _done(events)
    first, landed = 0, []
    while first < len(plan.steps):  # done, or interrupted after its board changes landed (in any task of the chain)
        step = plan.steps[first]
        if step.id in done:
            first += 1
            continue
        started = [e for e in events if e.kind == "step" and e.name == step.id and e.what == "started"]
        if not (started and _landed(events, started[-1])):
            break
        first += 1
        landed.append(step.id)
        results[step.id] = {}  # done, its results unknown (no later step needs them: checked below)
        _check_no_use(plan, first, step.id)
    note = f"resuming task {last.id} of plan {plan.name!r}: {first - len(landed)} of {len(plan.steps)} step(s) were done"
    for step_id in landed:
        note += f"; step {step_id!r} was interrupted after its blackboard changes were written: it counts as done"
    if first < len(plan.steps):
        step = plan.steps[first]
        if any(e.kind == "step" and e.name == step.id and e.what == "started" for e in events):
            note += (f"; step {step.id!r} ({step.skill}) was interrupted before its changes were written: "
                     "it runs again, its preconditions checked as it starts")
    if first < len(plan.steps):
        note += f"; going on with step {first + 1} ({plan.steps[first].id!r})"
    return ResumePoint(last, first, results, note, read_checkpoint(record, (t.id for t in chain)))


def restore_world(robot: Any, point: ResumePoint) -> str:
    """Put the world of ``point``'s newest checkpoint back into ``robot``; returns what was done.

    A checkpoint that does not fit the robot raises its
    :class:`~repac_core.errors.CheckpointError` before anything changed (nothing is
    recorded yet either: the resumed task has not started).
    """
    saver, saved = checkpointer(robot), point.checkpoint
    if saved is None:
        return "no world checkpoint recorded: going on from the world as it is"
    if saver is None:
        name = getattr(getattr(robot, "info", None), "name", "none")
        return f"the record holds a world checkpoint, but robot {name!r} cannot restore one: " \
               "going on from the world as it is"
    saver.restore_checkpoint(saved.state)
    return f"world restored from the checkpoint of task {saved.task} ({saved.step})"


def _chain(last: TaskRecord, tasks: dict[int, TaskRecord]) -> list[TaskRecord]:
    """``last`` and the tasks it resumed, oldest first."""
    chain: list[TaskRecord] = []
    task: TaskRecord | None = last
    seen: set[int] = set()
    while task is not None and task.id not in seen:
        seen.add(task.id)
        chain.append(task)
        task = tasks.get(task.resumes) if task.resumes else None
    return chain[::-1]


def _done(events: list[EventRecord]) -> tuple[set[str], dict[str, dict[str, Any]]]:
    done, results = set(), {}
    for event in events:
        if event.kind == "step" and event.what == "done":
            done.add(event.name)
            results[event.name] = dict((event.data or {}).get("results", {}))
    return done, results


def _landed(events: list[EventRecord], started: EventRecord) -> bool:
    """Did the interrupted step's blackboard transaction commit before the process died?

    Exact when the record is in the board's file (the change and its record are one
    SQLite transaction); with a record file of its own, a crash in the instant between
    the two commits would go unseen.
    """
    for event in events:  # the step's own changes: up to the next step's start (of this task or a later one)
        if event.seq <= started.seq:
            continue
        if event.kind == "step" and event.what == "started":
            return False
        if event.kind == "board":
            return True
    return False


def _check_no_use(plan: ActionPlan, first: int, step_id: str) -> None:
    """A step counted as done without its results: no later step may need them."""
    for later in plan.steps[first:]:
        for name, value in later.parameters.items():
            if isinstance(value, Ref) and value.step == step_id:
                raise RepacError(f"{plan.source}: step {step_id!r} was interrupted after its blackboard changes "
                                 f"were written but before its results were recorded, and step {later.id!r} "
                                 f"needs {value} ({name}): cannot continue")
