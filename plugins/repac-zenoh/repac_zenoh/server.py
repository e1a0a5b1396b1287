"""Serving an :class:`~repac_core.app.Application` over zenoh: one cell, one session.

Thread model: zenoh calls the query handlers on its own threads; a handler checks the
request, then acts through the application's public API (``parse_plan``, ``submit``,
a task's ``hold``...), which is thread-safe by design. A mission runs on a thread of
its own (planning takes seconds). Status events are published from the control
thread with congestion control BLOCK, so that a subscriber loses none; publishing
one costs about 10 microseconds.

Every handler is wrapped: whatever goes wrong with one request becomes an error reply
(``{"error", "field"}``) and the cell keeps serving. A request is fully checked before
it changes anything, so a refused one leaves the blackboard as it was.
"""

from __future__ import annotations

import itertools
import threading
import time
from collections import Counter
from collections.abc import Callable, Mapping
from typing import Any

import zenoh

from repac_core import RepacError
from repac_core.app import Application
from repac_core.backend import PlannerCrash, PlanningFailure

from . import keys, state
from .errors import PayloadError
from .wire import dumps, error_payload, request
from .zconfig import open_session

COMMANDS = ("hold", "unhold", "stop", "abort")


class _AnyFields(dict):
    """The fields of an application's own query: any name, any JSON value (its handler checks them)."""

    def __contains__(self, name: object) -> bool:
        return True

    def __getitem__(self, name: str) -> type:
        return object


class CellServer:
    """Serves ``app`` as cell ``name``; the liveliness token is declared last (ready when visible)."""

    def __init__(self, app: Application, name: str, config: zenoh.Config,
                 queries: Mapping[str, Callable[[dict[str, Any]], Any]] | None = None) -> None:
        """``queries``: an application's own queryables, last key segment -> ``handle(request)``
        (the request a JSON object, the reply plain data; errors become error replies)."""
        self.app, self.name = app, keys.check_name(name)
        self.counts: Counter[str] = Counter()
        self._missions: dict[int, dict[str, Any]] = {}
        self._mission_ids = itertools.count(1)
        self._lock = threading.Lock()
        self.session = open_session(config, f"cell {name!r}")
        block = zenoh.CongestionControl.BLOCK
        self._publishers = {what: self.session.declare_publisher(keys.event(name, what), congestion_control=block)
                            for what in keys.EVENTS}
        handlers: dict[str, Callable[[str, bytes | None], Any]] = {
            "skills": self._skills, "config": self._config, "blackboard": self._blackboard,
            "tasks": self._tasks, "task": self._task, "submit": self._submit, "command": self._command,
            "mission": self._mission, "planning": self._planning, "clock": self._clock,
        }
        for what, handle in (queries or {}).items():
            if what in handlers or what == "event":
                raise RepacError(f"cell {name!r}: query {what!r} is one of the cell's own")
            handlers[what] = self._extra(handle)
        self._queryables = [self.session.declare_queryable(keys.query(name, what), self._handler(what, handle))
                            for what, handle in handlers.items()]
        self._attach()
        self._token = self.session.liveliness().declare_token(keys.alive(name))

    # -- publishing ----------------------------------------------------------------------
    def publish(self, what: str, value: Any) -> None:
        self._publishers[what].put(dumps(value))
        self.counts[what] += 1

    def _attach(self) -> None:
        """Hook the application's observers (status, progress, tasks, blackboard) to publications."""
        app = self.app
        app.context.observers.append(lambda event: self.publish("status", state.status_event(event)))
        previous_progress = app.tasks.on_progress

        def on_progress(item: Any) -> None:
            if previous_progress:
                previous_progress(item)
            self.publish("progress", state.progress(item))
        app.tasks.on_progress = on_progress
        previous_task = app.controller.on_task

        def on_task(what: str, task: Any) -> None:
            if previous_task:
                previous_task(what, task)
            self.publish("task", {"event": what, **state.task_state(task)})
        app.controller.on_task = on_task
        board = self._board()
        if board is not None:
            board.subscribe(lambda changes: self.publish("blackboard", state.changes(changes)))

    def _board(self) -> Any:
        """The Blackboard itself (the ``blackboard`` service is its binding to the skills), or None."""
        service = self.app.services.get("blackboard")
        board = getattr(service, "board", service)
        return board if callable(getattr(board, "subscribe", None)) else None

    # -- queries -----------------------------------------------------------------------
    def _handler(self, what: str, handle: Callable[[str, bytes | None], Any]) -> Callable[[zenoh.Query], None]:
        key = keys.query(self.name, what)

        def on_query(query: zenoh.Query) -> None:
            payload = query.payload.to_bytes() if query.payload is not None else None
            try:
                reply = dumps(handle(key, payload))
            except PayloadError as error:
                query.reply_err(error_payload(str(error), error.field))
                return
            except RepacError as error:
                query.reply_err(error_payload(str(error)))
                return
            except Exception as error:  # noqa: BLE001 - one bad request must never end the cell
                query.reply_err(error_payload(f"{key}: {type(error).__name__}: {error}"))
                return
            query.reply(key, reply)
        return on_query

    def _skills(self, key: str, payload: bytes | None) -> Any:
        request(key, payload, {})
        return [self.app.manager.describe(name).to_dict() for name in sorted(self.app.manager.skills)]

    def _config(self, key: str, payload: bytes | None) -> Any:
        request(key, payload, {})
        return state.config_view(self.app.config)

    def _blackboard(self, key: str, payload: bytes | None) -> Any:
        request(key, payload, {})
        board = self._board()
        if board is None:
            raise RepacError(f"cell {self.name!r} has no blackboard (expansion stage {self.app.config.stage})")
        return {"objects": [item.to_dict() for item in board]}

    def _tasks(self, key: str, payload: bytes | None) -> Any:
        request(key, payload, {})
        current = self.app.controller.current
        return {"cell": self.name, "tasks": [{"id": i, "plan": p, "status": str(s)}
                                              for i, p, s in self.app.controller.status()],
                "current": current.id if current else None, "published": dict(self.counts)}

    def _find_task(self, key: str, task_id: int) -> Any:
        for task in self.app.controller.history:
            if task.id == task_id:
                return task
        known = ", ".join(str(t.id) for t in self.app.controller.history) or "none"
        raise PayloadError(key, "task", f"no task {task_id} on cell {self.name!r} (tasks: {known})")

    def _task(self, key: str, payload: bytes | None) -> Any:
        data = request(key, payload, {"task": int}, required=("task",))
        return state.task_state(self._find_task(key, data["task"]))

    def _command(self, key: str, payload: bytes | None) -> Any:
        data = request(key, payload, {"command": str, "task": int}, required=("command",))
        command = data["command"]
        if command not in COMMANDS:
            raise PayloadError(key, "command", f"unknown command {command!r} (commands: {', '.join(COMMANDS)})")
        if "task" in data:
            task = self._find_task(key, data["task"])
            getattr(task, command)()
        else:
            task = self.app.controller.current
            getattr(self.app.controller, command)()  # "no task is running" when there is none
        return {"task": task.id if task else None, "command": command, "status": str(task.status) if task else None}

    def _submit(self, key: str, payload: bytes | None) -> Any:
        data = request(key, payload, {"plan": (dict, list), "mission": dict, "backend": str, "source": str})
        if ("plan" in data) == ("mission" in data):
            raise PayloadError(key, "plan", "give exactly one of 'plan' and 'mission'")
        source = data.get("source", f"<plan sent to cell {self.name}>")
        if "plan" in data:
            if "backend" in data:
                raise PayloadError(key, "backend", "only a mission has a planner backend")
            task = self.app.submit(self.app.parse_plan(data["plan"], source))
            return {"task": task.id, "plan": task.plan.name, "status": str(task.status)}
        planner = self.app.planner  # a clear ConfigError below stage 3
        mission = planner.parse_mission(data["mission"], source)
        return {"mission": self._start_mission(planner, mission, data.get("backend"))}

    def _start_mission(self, planner: Any, mission: Any, backend: str | None) -> int:
        from repac_core.monitor import MissionRunner

        number = next(self._mission_ids)
        record: dict[str, Any] = {"id": number, "name": mission.name, "status": "running", "events": [],
                                  "tasks": [], "summary": "", "achieved": None}
        self._missions[number] = record

        def run_plan(plan: Any) -> Any:
            task = self.app.submit(plan)
            record["tasks"].append(task.id)
            task.wait()
            return task

        def on_event(text: str) -> None:
            record["events"].append(text)
            self.publish("mission", {"mission": number, "event": text})

        def work() -> None:
            try:
                refresh = self.app.load_plan(planner.refresh) if planner.refresh else None
                report = MissionRunner(planner, run_plan, refresh, planner.attempts, on_event).run(mission, backend)
                record.update(status="achieved" if report.achieved else "not achieved",
                              achieved=report.achieved, summary=report.summary())
            except (*PlanningFailure, PlannerCrash) as error:  # as `repac mission` locally: exit 3
                kind = {"NoPlanError": "no plan", "PlannerTimeout": "planner timeout"}.get(type(error).__name__,
                                                                                         "planner crash")
                record.update(status="planning failed", achieved=False,
                              summary=f"mission {mission.name!r}: {kind}: {error}")
            except Exception as error:  # noqa: BLE001 - reported to the client, the cell goes on
                record.update(status="failed", achieved=False, summary=f"mission {mission.name!r} failed: {error}")
            self.publish("mission", {"mission": number, "done": True, **record})

        threading.Thread(target=work, name=f"repac-mission-{number}", daemon=True).start()
        return number

    def _mission(self, key: str, payload: bytes | None) -> Any:
        data = request(key, payload, {"mission": int}, required=("mission",))
        record = self._missions.get(data["mission"])
        if record is None:
            raise PayloadError(key, "mission", f"no mission {data['mission']} on cell {self.name!r}")
        return record

    def _planning(self, key: str, payload: bytes | None) -> Any:
        """What a coordinator needs to plan over several cells: this cell's domain, its planning
        objects and atoms, and (given a mission) the mission's goal checked and grounded here."""
        data = request(key, payload, {"mission": dict})
        planner = self.app.planner  # a clear ConfigError below stage 3
        kb = planner.kb
        reply: dict[str, Any] = {"domain": kb.domain.text, "source": kb.domain.source, "objects": kb.objects,
                                 "atoms": sorted(kb.atoms),
                                 "actions": {name: {"skill": b.skill, "parameters": dict(b.parameters),
                                                    "values": dict(b.values)} for name, b in planner.actions.items()}}
        if "mission" in data:
            mission = planner.parse_mission(data["mission"], f"<mission sent to cell {self.name}>")
            reply["goal"] = [str(part) for part in mission.conjuncts]
            reply["mission"] = mission.name
        return reply

    def _clock(self, key: str, payload: bytes | None) -> Any:
        """The robot's simulated time (None for a robot without one) and the wall clock."""
        request(key, payload, {})
        robot_time = getattr(self.app.robot, "time", None)
        return {"time": float(robot_time) if isinstance(robot_time, int | float) else None, "wall": time.time()}

    def _extra(self, handle: Callable[[dict[str, Any]], Any]) -> Callable[[str, bytes | None], Any]:
        def on_request(key: str, payload: bytes | None) -> Any:
            data = request(key, payload, _AnyFields())
            return handle(data)
        return on_request

    def close(self) -> None:
        """Withdraw the liveliness token first (clients see the cell leave), then close the session."""
        self._token.undeclare()
        self.session.close()
