"""The client: a served cell seen through the API of a local :class:`~repac_core.app.Application`.

``connect("cell1")`` opens a zenoh session, checks that the cell's liveliness token
is there (else :class:`CellNotFound` within the timeout) and subscribes to the cell's
publications, so that the :class:`RemoteTask` objects it hands out follow their
tasks without polling. When the token goes away (the cell's process died), every
unfinished task is marked ``lost`` and its ``wait`` returns.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import zenoh

from repac_core import State, StatusEvent
from repac_core.description import SkillDescription
from repac_core.task import FINISHED, Progress, StepFailure, TaskStatus

from . import keys
from .errors import CellNotFound, RemoteError
from .plans import mission_data, plan_data
from .wire import dumps
from .zconfig import default_endpoint, endpoints, open_session, session_config


class RemoteTask:
    """A task on a served cell: the fields of :class:`repac_core.task.Task`, kept up to date by events."""

    def __init__(self, cell: RemoteCell, task_id: int) -> None:
        self.cell, self.id = cell, task_id
        self.plan, self.status, self.current_step = "", TaskStatus.QUEUED, -1
        self.steps: list[str] = []
        self.results: dict[str, Any] = {}
        self.failure: StepFailure | None = None
        self.started: float | None = None
        self.finished: float | None = None
        self.done_steps: list[str] = []
        self.lost = False
        self._finished = threading.Event()

    def _update(self, data: Mapping[str, Any]) -> None:
        # events of different keys arrive on different threads: a task snapshot taken when the task
        # started may come after a step's progress, so what is known never goes back
        self.plan, self.steps = data["plan"], list(data["steps"])
        if self.status not in FINISHED:
            self.status = TaskStatus(data["status"])
        self.current_step = max(self.current_step, data["current_step"])
        self.results = {**self.results, **data["results"]}
        self.started, self.finished = data["started"], data["finished"] or self.finished
        self.failure = StepFailure(**data["failure"]) if data["failure"] else self.failure
        self.done_steps += [s for s in self.steps if s in self.results and s not in self.done_steps]
        if self.status in FINISHED:
            self._finished.set()

    def _lose(self) -> None:
        if self.status not in FINISHED:
            self.lost = True
            self._finished.set()

    def wait(self, timeout: float | None = None) -> TaskStatus:
        """Block until the task has finished, its cell was lost, or ``timeout``; returns the status."""
        remaining = timeout
        while not self._finished.is_set() and (remaining is None or remaining > 0):
            slice_ = 1.0 if remaining is None else min(remaining, 1.0)
            if self._finished.wait(slice_):
                break
            remaining = None if remaining is None else remaining - slice_
            if not self.cell.alive:
                self._lose()
            else:  # a missed publication must not leave us waiting: ask
                self.refresh()
        return self.status

    def refresh(self) -> RemoteTask:
        self._update(self.cell._get("task", {"task": self.id}))
        return self

    def hold(self) -> None:
        self.cell.command("hold", self.id)

    def unhold(self) -> None:
        self.cell.command("unhold", self.id)

    def stop(self) -> None:
        self.cell.command("stop", self.id)

    def abort(self) -> None:
        self.cell.command("abort", self.id)

    def __repr__(self) -> str:
        return f"<RemoteTask {self.cell.name}#{self.id} {self.plan!r} {self.status}{' LOST' if self.lost else ''}>"


class RemoteMissionReport:
    """What became of a mission run on a cell (``achieved``, ``summary()``, the task ids)."""

    def __init__(self, data: Mapping[str, Any]) -> None:
        self.id, self.name, self.status = data["id"], data["name"], data["status"]
        self.achieved, self.tasks, self.events = bool(data["achieved"]), list(data["tasks"]), list(data["events"])
        self._summary = data["summary"]

    def summary(self) -> str:
        return self._summary


class RemoteCell:
    """A served cell. Same names as a local Application for tasks: ``submit``, ``run``,
    ``run_mission``, ``controller.hold()``..., plus ``subscribe`` for status events."""

    def __init__(self, name: str, *, connect: list[str] | None = None, config_file: str | Path | None = None,
                 timeout: float = 5.0, on_progress: Callable[[Progress], None] | None = None) -> None:
        self.name, self.timeout, self.on_progress = keys.check_name(name), timeout, on_progress
        if connect is None and config_file is None:
            connect = [default_endpoint()]
        config = session_config(connect=connect, file=config_file, open_timeout=timeout)
        self.endpoints = endpoints(config, "connect")
        self.session = open_session(config, f"cell {name!r}")
        self._tasks: dict[int, RemoteTask] = {}
        self._missions: dict[int, threading.Event] = {}
        self._lock = threading.Lock()
        self._observers: list[Callable[[StatusEvent], None]] = []
        self._board_observers: list[Callable[[list[dict[str, Any]]], None]] = []
        self._liveliness: list[Callable[[bool], None]] = []
        self._alive = threading.Event()
        self._subscribers = [self.session.declare_subscriber(keys.event(name, what), handler)
                             for what, handler in (("status", self._on_status), ("progress", self._on_progress),
                                                   ("task", self._on_task), ("blackboard", self._on_board),
                                                   ("mission", self._on_mission))]
        self._subscribers.append(self.session.liveliness().declare_subscriber(
            keys.alive(name), self._on_liveliness, history=True))
        if not self._alive.wait(0) and not self._ask_alive():
            self.session.close()
            raise CellNotFound(name, timeout, self.endpoints)

    # -- requests ------------------------------------------------------------------------
    def _ask_alive(self) -> bool:
        replies = list(self.session.liveliness().get(keys.alive(self.name), timeout=self.timeout))
        if any(r.ok is not None for r in replies):
            self._alive.set()
        return self._alive.is_set()

    def _get(self, what: str, payload: Any = None) -> Any:
        """One query to the cell; its error reply is raised as :class:`RemoteError` with its message."""
        body = None if payload is None else (payload if isinstance(payload, bytes) else dumps(payload))
        replies = list(self.session.get(keys.query(self.name, what), payload=body, timeout=self.timeout))
        for reply in replies:
            if reply.ok is not None:
                return json.loads(reply.ok.payload.to_bytes())
            error = json.loads(reply.err.payload.to_bytes())
            raise RemoteError(error["error"])
        raise CellNotFound(self.name, self.timeout, self.endpoints)

    @property
    def alive(self) -> bool:
        """False once the cell's liveliness token is gone (until it comes back)."""
        return self._alive.is_set()

    def skills(self) -> list[SkillDescription]:
        return [SkillDescription.from_dict(item) for item in self._get("skills")]

    def describe(self, name: str) -> SkillDescription:
        for description in self.skills():
            if description.name == name:
                return description
        raise RemoteError(f"cell {self.name!r} has no skill {name!r}")

    @property
    def config(self) -> dict[str, Any]:
        """The cell's loaded configuration (as plain data)."""
        return self._get("config")

    def blackboard(self) -> list[dict[str, Any]]:
        """A snapshot of the cell's blackboard objects (id, type, parameters)."""
        return self._get("blackboard")["objects"]

    def tasks(self) -> dict[str, Any]:
        return self._get("tasks")

    def query(self, what: str, payload: Mapping[str, Any] | None = None) -> Any:
        """Any query of the cell by its last key segment, e.g. an application's own (``check``)."""
        return self._get(what, dict(payload) if payload is not None else None)

    def planning(self, mission: Any = None) -> dict[str, Any]:
        """The cell's planning state (domain text, objects, atoms); with a mission, its grounded goal."""
        if mission is None:
            return self._get("planning")
        data, _ = mission_data(mission)
        return self._get("planning", {"mission": data})

    def clock(self) -> float | None:
        """The robot's simulated time in seconds (None if its robot keeps none)."""
        return self._get("clock")["time"]

    # -- tasks -----------------------------------------------------------------------------
    def _task(self, task_id: int) -> RemoteTask:
        with self._lock:
            task = self._tasks.get(task_id)
            if task is None:
                task = self._tasks[task_id] = RemoteTask(self, task_id)
            return task

    def submit(self, plan: Any) -> RemoteTask:
        """Queue a plan (an ActionPlan, plan data or a plan file); the cell checks it."""
        data, source = plan_data(plan)
        reply = self._get("submit", {"plan": data, "source": source})
        task = self._task(reply["task"])
        if task.plan == "":
            task.plan = reply["plan"]
        return task

    def run(self, plan: Any, timeout: float | None = None) -> RemoteTask:
        task = self.submit(plan)
        task.wait(timeout)
        return task

    def run_mission(self, mission: Any, backend: str | None = None,
                    on_event: Callable[[str], None] | None = None, timeout: float | None = None) -> RemoteMissionReport:
        """Plan and run a mission on the cell (stage 3 there); returns its report when it ends."""
        data, source = mission_data(mission)
        payload: dict[str, Any] = {"mission": data, "source": source}
        if backend:
            payload["backend"] = backend
        done = threading.Event()
        number = self._get("submit", payload)["mission"]
        with self._lock:
            self._missions[number] = done
            self._mission_events = on_event
        remaining = timeout
        while not done.wait(1.0 if remaining is None else min(1.0, remaining)):
            if remaining is not None:
                remaining -= 1.0
                if remaining <= 0:
                    break
            if not self.alive:
                break
            if self._get("mission", {"mission": number})["status"] != "running":
                break
        return RemoteMissionReport(self._get("mission", {"mission": number}))

    def command(self, command: str, task: int | None = None) -> dict[str, Any]:
        """hold, unhold, stop or abort the given task (default: the running one)."""
        payload: dict[str, Any] = {"command": command}
        if task is not None:
            payload["task"] = task
        return self._get("command", payload)

    def hold(self, task: int | None = None) -> None:
        self.command("hold", task)

    def unhold(self, task: int | None = None) -> None:
        self.command("unhold", task)

    def stop(self, task: int | None = None) -> None:
        self.command("stop", task)

    def abort(self, task: int | None = None) -> None:
        self.command("abort", task)

    def status(self) -> list[tuple[int, str, TaskStatus]]:
        """(task id, plan name, status) of every task, as ``RobotController.status``."""
        return [(t["id"], t["plan"], TaskStatus(t["status"])) for t in self.tasks()["tasks"]]

    @property
    def controller(self) -> RemoteCell:
        """``cell.controller.hold()`` as on a local Application: the cell is its own controller."""
        return self

    # -- observing -------------------------------------------------------------------------
    def subscribe(self, observer: Callable[[StatusEvent], None]) -> Callable[[], None]:
        """Call ``observer`` with every status event of the cell; returns an unsubscribe function."""
        self._observers.append(observer)
        return lambda: self._observers.remove(observer)

    def subscribe_blackboard(self, observer: Callable[[list[dict[str, Any]]], None]) -> Callable[[], None]:
        self._board_observers.append(observer)
        return lambda: self._board_observers.remove(observer)

    def on_liveliness(self, observer: Callable[[bool], None]) -> Callable[[], None]:
        """Call ``observer(False)`` when the cell is lost, ``observer(True)`` when it (re)joins."""
        self._liveliness.append(observer)
        return lambda: self._liveliness.remove(observer)

    def _on_status(self, sample: zenoh.Sample) -> None:
        if not self._observers:
            return
        data = json.loads(sample.payload.to_bytes())
        event = StatusEvent(data["skill"], State(data["from"]), State(data["to"]), data["time"],
                            data["detail"], data["error"])
        for observer in list(self._observers):
            observer(event)

    def _on_progress(self, sample: zenoh.Sample) -> None:
        item = Progress(**json.loads(sample.payload.to_bytes()))
        task = self._task(item.task)
        task.current_step = item.index
        if item.status == "done" and item.step not in task.done_steps:
            task.done_steps.append(item.step)
        if self.on_progress:
            self.on_progress(item)

    def _on_task(self, sample: zenoh.Sample) -> None:
        data = json.loads(sample.payload.to_bytes())
        self._task(data["id"])._update(data)

    def _on_board(self, sample: zenoh.Sample) -> None:
        changes = json.loads(sample.payload.to_bytes())
        for observer in list(self._board_observers):
            observer(changes)

    def _on_mission(self, sample: zenoh.Sample) -> None:
        data = json.loads(sample.payload.to_bytes())
        with self._lock:
            done, on_event = self._missions.get(data["mission"]), getattr(self, "_mission_events", None)
        if data.get("done"):
            if done is not None:
                done.set()
        elif on_event is not None:
            on_event(data["event"])

    def _on_liveliness(self, sample: zenoh.Sample) -> None:
        alive = sample.kind == zenoh.SampleKind.PUT
        if alive:
            with self._lock:  # a restarted cell counts its tasks from 1 again: forget the lost ones
                self._tasks = {i: t for i, t in self._tasks.items() if not t.lost}
            self._alive.set()
        else:
            self._alive.clear()
            with self._lock:
                tasks = list(self._tasks.values())
            for task in tasks:
                task._lose()
        for observer in list(self._liveliness):
            observer(alive)

    def close(self) -> None:
        self.session.close()

    def __enter__(self) -> RemoteCell:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def connect(name: str, *, connect: list[str] | None = None, config_file: str | Path | None = None,
            timeout: float = 5.0, on_progress: Callable[[Progress], None] | None = None) -> RemoteCell:
    """The served cell ``name`` (default endpoint ``tcp/127.0.0.1:7447``); :class:`CellNotFound`
    if it does not answer within ``timeout`` seconds."""
    return RemoteCell(name, connect=connect, config_file=config_file, timeout=timeout, on_progress=on_progress)
