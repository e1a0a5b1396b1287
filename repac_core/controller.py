"""The robot controller: accepts tasks into a queue and runs them one at a time.

The worker thread never dies of a task: a task hook that raises fails that task
(with the error) and the next task runs; a task whose driving thread the
watchdog gave up (a routine that never returned) is finished by a fresh worker,
which then goes on with the queue.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from typing import Any

from . import interrupts
from .errors import RepacError
from .plan import ActionPlan
from .skill import describe_error
from .task import FINISHED, CommandRefused, StepFailure, Task, TaskController, TaskStatus, _pass_on_interrupt

logger = logging.getLogger("repac.controller")
_JOIN_SLICE = 0.1


class RobotController:
    """Queues tasks and hands them, in order, to the task controller on a worker thread.

    ``on_task`` is called with ``("started" | "finished", task)``; the skills
    manager's plugin hooks are wired to it by :class:`repac_core.app.Application`.
    """

    def __init__(self, tasks: TaskController, on_task: Callable[[str, Task], Any] | None = None) -> None:
        self.tasks = tasks
        self.on_task = on_task
        self.history: list[Task] = []
        self._queue: queue.Queue[Task | None] = queue.Queue()
        self._current: Task | None = None
        self._worker: threading.Thread | None = None
        self._lock = threading.Lock()
        self._refusing: int | None = None  # the signal after which no task starts
        #: The execution record (:class:`repac_core.record.Recorder`), if the application keeps one:
        #: it opens a task's row before the start hooks and closes it after the finish hooks.
        self.record: Any = None
        tasks.on_abandon = self._abandoned
        interrupts.track(self)

    def submit(self, plan: ActionPlan, *, first_step: int = 0, results: dict[str, dict[str, Any]] | None = None,
               resumes: int | None = None) -> Task:
        """Queue a checked plan; returns the task (status ``queued``).

        A resumed task (:mod:`repac_core.resume`) starts at ``first_step`` with the
        ``results`` of the steps done before the crash; ``resumes`` is the recorded task it goes on with.

        Raises :class:`~repac_core.interrupts.Interrupted` once a signal interrupted
        the run (:class:`~repac_core.interrupts.StopOnSignals`): no new task starts.
        """
        task = Task(plan, results=dict(results or {}), first_step=first_step, resumes=resumes)
        with self._lock:
            if self._refusing is not None:
                raise interrupts.Interrupted(self._refusing)
            self.history.append(task)
            if self._worker is None:
                self._worker = self._start_worker(None)
        self._queue.put(task)
        return task

    @property
    def current(self) -> Task | None:
        """The running task, if any."""
        return self._current

    def status(self) -> list[tuple[int, str, TaskStatus]]:
        """(task id, plan name, status) for every task submitted so far."""
        return [(t.id, t.plan.name, t.status) for t in self.history]

    def _running(self) -> Task:
        task = self._current
        if task is None or task.status in FINISHED:
            raise RepacError("no task is running")
        return task

    def hold(self) -> None:
        self._running().hold()

    def unhold(self) -> None:
        self._running().unhold()

    def stop(self) -> None:
        self._running().stop()

    def abort(self) -> None:
        self._running().abort()

    def interrupt(self, signum: int, abort: bool = False) -> Task | None:
        """Stop (``abort``: abort) the running task, cancel the queued ones and refuse new ones.

        What a signal does (:class:`~repac_core.interrupts.StopOnSignals`); returns the
        task that was told, if one was running.
        """
        with self._lock:
            self._refusing = signum
            queued = [t for t in self.history if t.status is TaskStatus.QUEUED]
        reason = interrupts.Interrupted(signum).signal_name
        task = self._current
        for other in queued:
            if other is not task:
                other._cancel(reason)
        if task is None or task.status in FINISHED:
            return None
        try:
            (task.abort if abort else task.stop)(reason)
        except CommandRefused:
            return None
        return task

    def resume(self) -> None:
        """Accept tasks again after :meth:`interrupt` (the signal guard's block has ended)."""
        with self._lock:
            self._refusing = None

    def shutdown(self, timeout: float | None = None) -> None:
        """Finish the queued tasks, then end the worker and watchdog threads."""
        with self._lock:
            worker = self._worker
        if worker is None:
            self.tasks.watchdog.close()
            return
        self._queue.put(None)
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:  # in slices: a worker given up by the watchdog never ends, its successor does
            left = None if deadline is None else deadline - time.monotonic()
            worker.join(_JOIN_SLICE if left is None else max(0.0, min(left, _JOIN_SLICE)))
            with self._lock:
                successor = self._worker
            if successor is not None and successor is not worker:
                worker = successor
            elif not worker.is_alive() or (left is not None and left <= 0):
                break
        with self._lock:
            self._worker = None
        self.tasks.watchdog.close()

    # -- the worker ---------------------------------------------------------------------
    def _start_worker(self, abandoned: Task | None) -> threading.Thread:
        worker = threading.Thread(target=self._work, args=(abandoned,), name="repac-robot-controller", daemon=True)
        worker.start()
        return worker

    def _abandoned(self, task: Task) -> None:
        """The watchdog gave up the worker running ``task``: a fresh worker finishes it and goes on."""
        with self._lock:
            self._worker = self._start_worker(task)

    def _work(self, abandoned: Task | None) -> None:
        if abandoned is not None:
            self._finish(abandoned)
        while (task := self._queue.get()) is not None:
            self._current = task  # first: an interrupt between the two lines must reach it
            if not task._claim():
                self._current = None
                continue  # cancelled while queued
            try:
                self._run(task)
            except BaseException as error:  # noqa: BLE001 - a bug must not end the queue silently
                logger.exception("robot controller: task %s", task.id)
                task._end(TaskStatus.FAILED, StepFailure("", "", "", f"robot controller: {describe_error(error)}"))
                task._release()
            if task._abandoned:
                return  # the watchdog's fresh worker has taken over the queue
            self._current = None
            if task._interrupt_main:
                _pass_on_interrupt()

    def _run(self, task: Task) -> None:
        broken = self._recorded("task_started", task) or self._notify("started", task)
        if broken:
            task._end(TaskStatus.FAILED, StepFailure("", "", "", broken))
        else:
            self.tasks._execute(task)
            if task._abandoned:
                return
        self._finish(task)

    def _finish(self, task: Task) -> None:
        broken = self._notify("finished", task)
        if broken:
            failure = task.failure
            error = f"{failure}; then {broken}" if failure else broken
            task._end(TaskStatus.FAILED, StepFailure(failure.step if failure else "", failure.skill if failure else "",
                                                     failure.state if failure else "", error))
        broken = self._recorded("task_ended", task)
        if broken:
            failure = task.failure
            task._end(TaskStatus.FAILED, StepFailure("", "", "", f"{failure}; then {broken}" if failure else broken))
        task._release()
        if self._current is task:
            self._current = None

    def _recorded(self, what: str, task: Task) -> str | None:
        """Tell the execution record; returns what went wrong, if anything (the task fails of it)."""
        if self.record is None:
            return None
        try:
            getattr(self.record, what)(task)
        except RepacError as error:
            return str(error)
        return None

    def _notify(self, what: str, task: Task) -> str | None:
        """Call ``on_task``; returns what went wrong in it, if anything."""
        if self.on_task is None:
            return None
        try:
            self.on_task(what, task)
        except BaseException as error:  # noqa: BLE001 - the task fails, the controller goes on
            if isinstance(error, KeyboardInterrupt):
                task._interrupt_main = True
            return f"repac_task_{what} hook failed: {describe_error(error)}"
        return None
