"""The robot controller: accepts tasks into a queue and runs them one at a time."""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any

from .errors import RepacError
from .plan import ActionPlan
from .task import FINISHED, Task, TaskController, TaskStatus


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

    def submit(self, plan: ActionPlan) -> Task:
        """Queue a checked plan; returns the task (status ``queued``)."""
        task = Task(plan)
        with self._lock:
            self.history.append(task)
            if self._worker is None:
                self._worker = threading.Thread(target=self._work, name="repac-robot-controller", daemon=True)
                self._worker.start()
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

    def shutdown(self, timeout: float | None = None) -> None:
        """Finish the queued tasks, then end the worker thread."""
        with self._lock:
            worker = self._worker
        if worker is not None:
            self._queue.put(None)
            worker.join(timeout)
            self._worker = None

    def _work(self) -> None:
        while (task := self._queue.get()) is not None:
            if task.status is not TaskStatus.QUEUED:
                continue
            self._current = task
            task.status = TaskStatus.RUNNING
            self._notify("started", task)
            self.tasks.run(task)
            self._notify("finished", task)
            self._current = None

    def _notify(self, what: str, task: Task) -> None:
        if self.on_task:
            self.on_task(what, task)

