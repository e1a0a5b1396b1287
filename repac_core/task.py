"""The task controller: runs an action plan step by step through the skills.

It drives each step's skill cycle by cycle on its own thread, so hold, unhold,
stop and abort of the task (from any thread) reach the running skill at the next
control cycle. A failing step ends the plan with a report naming the step, the
skill, its state and the error.
"""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from .context import SkillContext
from .errors import RepacError
from .plan import ActionPlan, Step
from .skill import Skill
from .states import RESTING, State


class TaskStatus(str, Enum):
    QUEUED = "queued"
    RUNNING = "running"
    HELD = "held"
    DONE = "done"
    FAILED = "failed"
    STOPPED = "stopped"

    def __str__(self) -> str:
        return self.value


FINISHED = frozenset({TaskStatus.DONE, TaskStatus.FAILED, TaskStatus.STOPPED})


@dataclass(frozen=True)
class StepFailure:
    """Why a plan ended early: which step, which skill, in which state, what error."""

    step: str
    skill: str
    state: str
    error: str

    def __str__(self) -> str:
        return f"step {self.step!r} (skill {self.skill!r}) ended {self.state}: {self.error}"


@dataclass(frozen=True)
class Progress:
    """Published when a step starts or ends; ``index`` counts from 0."""

    task: int
    index: int
    total: int
    step: str
    skill: str
    status: str  # "started", "done", "failed" or "stopped"


_ids = itertools.count(1)


@dataclass(eq=False)
class Task:
    """One plan submitted for execution, and what became of it."""

    plan: ActionPlan
    id: int = field(default_factory=lambda: next(_ids))
    status: TaskStatus = TaskStatus.QUEUED
    current_step: int = -1
    results: dict[str, dict[str, Any]] = field(default_factory=dict)
    failure: StepFailure | None = None
    started: float | None = None
    finished: float | None = None

    def __post_init__(self) -> None:
        self._done = threading.Event()
        self._lock = threading.Condition()
        self._request: str | None = None  # "hold", "stop" or "abort" waiting for a cycle
        self._held = False
        self.skill: Skill | None = None

    def wait(self, timeout: float | None = None) -> TaskStatus:
        """Block until the task has finished (or ``timeout``); returns its status."""
        self._done.wait(timeout)
        return self.status

    # commands from any thread; the controller applies them at the next cycle
    def hold(self) -> None:
        self._post("hold")

    def unhold(self) -> None:
        with self._lock:
            self._request = None if self._request == "hold" else self._request
            self._held = False
            skill = self.skill
            if skill is not None and skill.state is State.HELD:
                skill.unhold()
            self._lock.notify_all()

    def stop(self) -> None:
        self._post("stop")

    def abort(self) -> None:
        self._post("abort")

    def _post(self, request: str) -> None:
        with self._lock:
            if self.status in FINISHED:
                raise RepacError(f"task {self.id} has already {self.status}")
            if request == "hold":
                self._held = True
            if self._request not in ("stop", "abort") or request == "abort":
                self._request = request
            self._lock.notify_all()


class TaskController:
    """Runs plans; ``context`` is what every step's skill gets (robot, services)."""

    def __init__(self, create: Callable[[str, SkillContext], Skill], context: SkillContext,
                 on_progress: Callable[[Progress], None] | None = None) -> None:
        self.create, self.context, self.on_progress = create, context, on_progress

    def run(self, task: Task) -> Task:
        """Execute the task's plan to its end on the calling thread."""
        task.status, task.started = TaskStatus.RUNNING, time.time()
        try:
            for index, step in enumerate(task.plan.steps):
                task.current_step = index
                if not self._run_step(task, index, step):
                    break
            else:
                task.status = TaskStatus.DONE
        finally:
            task.skill, task.finished = None, time.time()
            task._done.set()
        return task

    def _publish(self, task: Task, index: int, step: Step, status: str) -> None:
        if self.on_progress:
            self.on_progress(Progress(task.id, index, len(task.plan.steps), step.id, step.skill, status))

    def _run_step(self, task: Task, index: int, step: Step) -> bool:
        if not self._wait_while_held(task):
            task.status = TaskStatus.STOPPED
            return False
        self._publish(task, index, step, "started")
        try:
            skill = self.create(step.skill, self.context)
            skill.start(**step.resolve(task.results))
        except Exception as error:  # noqa: BLE001 - a bad step fails the plan, not the controller
            reason = str(error) if isinstance(error, RepacError) else f"{type(error).__name__}: {error}"
            return self._fail(task, index, step, "IDLE", reason)
        task.skill = skill
        final = self._drive(task, skill)
        if final is State.COMPLETE:
            task.results[step.id] = skill.reset()
            skill.spin()
            self._publish(task, index, step, "done")
            return True
        if final is State.STOPPED:
            task.status = TaskStatus.STOPPED
            task.failure = StepFailure(step.id, step.skill, final.value, "stopped on request")
            self._publish(task, index, step, "stopped")
            return False
        return self._fail(task, index, step, final.value, skill.error or "aborted")

    def _fail(self, task: Task, index: int, step: Step, state: str, error: str) -> bool:
        task.status = TaskStatus.FAILED
        task.failure = StepFailure(step.id, step.skill, state, error)
        self._publish(task, index, step, "failed")
        return False

    def _wait_while_held(self, task: Task) -> bool:
        """Between steps a hold pauses the plan; returns False if stopped meanwhile."""
        with task._lock:
            if task._held:
                task.status = TaskStatus.HELD
                task._lock.wait_for(lambda: not task._held or task._request in ("stop", "abort"))
            if task._request in ("stop", "abort"):
                return False
            task._request = None
            task.status = TaskStatus.RUNNING
            return True

    def _drive(self, task: Task, skill: Skill) -> State:
        step, execute, paced = skill.step, State.EXECUTE, skill.cycle_time > 0
        while True:
            if task._request is not None:
                self._apply_request(task, skill)
            state = step()
            if state is execute and not paced:  # the hot path: one motion cycle after another
                continue
            if state in RESTING:
                return state
            if state is State.HELD:
                task.status = TaskStatus.HELD
                with task._lock:
                    if not task._held and skill.state is State.HELD:  # unhold came while HOLDING
                        skill.unhold()
                    task._lock.wait_for(lambda: skill.state is not State.HELD or task._request in ("stop", "abort"),
                                        timeout=0.1)
                if skill.state is not State.HELD:
                    task.status = TaskStatus.RUNNING
            elif skill.cycle_time > 0:
                time.sleep(skill.cycle_time)

    @staticmethod
    def _apply_request(task: Task, skill: Skill) -> None:
        request = task._request
        if request is None:
            return
        with task._lock:
            state = skill.state
            if request == "hold" and state is State.EXECUTE:
                skill.hold()
                task._request = None
            elif request == "stop" and state not in (State.STOPPING, State.STOPPED, State.ABORTING, State.ABORTED):
                skill.stop()
                task._request = None
            elif request == "abort" and state not in (State.ABORTING, State.ABORTED):
                skill.abort("task aborted")
                task._request = None
