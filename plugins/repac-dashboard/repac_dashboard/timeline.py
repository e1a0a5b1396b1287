"""A recorded task as a timeline: its steps, skill state changes, holds and board changes.

The data behind the dashboard's Timeline tab (:class:`~repac_dashboard.timeline_view.TimelineView`),
kept apart from the widgets so it is tested without a browser. It reads only the
execution record (:mod:`repac_core.record`) and, when the record lives in the
blackboard's own file (stage 2 and 3), that board: a finished task, or one whose
process is long gone, is read from the SQLite file alone.

Why the board is rebuilt the way it is: the record keeps, for each blackboard
change, the object *after* it (or its removal), not before. So the board at a
moment of a task is: each object as its last recorded change up to that moment
left it; before an object's first change in this task, as an earlier task's last
change left it, else as the board file holds it now when nothing in the record
changed it since (then that is what it was). An object whose first ever recorded
change comes later has no recorded state before it (it was seeded outside any
task): :attr:`BoardEntry.known` is False there, and a replay leaves it alone.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from repac_core.record import EventRecord, TaskRecord, process_alive, read_task, read_tasks

#: Skill states that a hold, an unhold, a stop or an abort puts a skill in (what the timeline lists).
INTERVENTION_STATES = {"HOLDING": "hold", "HELD": "held", "UNHOLDING": "unhold", "STOPPING": "stop",
                       "STOPPED": "stopped", "ABORTING": "abort", "ABORTED": "aborted"}


@dataclass
class StepSpan:
    """One step of the task as it ran: from its start to its end (``end`` None: it never ended)."""

    index: int
    id: str
    skill: str
    start: float
    end: float | None = None
    status: str = "started"  # done, failed, stopped; "running" or "interrupted" when it never ended
    parameters: dict[str, Any] = field(default_factory=dict)
    results: dict[str, Any] = field(default_factory=dict)

    @property
    def seconds(self) -> float | None:
        return None if self.end is None else self.end - self.start


@dataclass(frozen=True)
class SkillChange:
    """A skill's PackML state change (``detail``: the command or the error that caused it)."""

    time: float
    skill: str
    before: str
    after: str
    detail: str = ""


@dataclass(frozen=True)
class Intervention:
    """A hold, unhold, stop or abort: of the task (``who`` is the plan) or a skill's state change."""

    time: float
    who: str
    what: str
    detail: str = ""


@dataclass(frozen=True)
class BoardChange:
    time: float
    object: str
    kind: str  # added, updated, removed
    type: str | None
    parameters: dict[str, Any] | None


@dataclass(frozen=True)
class BoardEntry:
    """One object of the board at a moment; ``since``: the time of the change that made it so
    (None: from before the task); ``known`` False: no recorded state (see the module's text)."""

    id: str
    type: str | None
    parameters: dict[str, Any] | None
    since: float | None
    known: bool = True

    @property
    def pose(self) -> tuple[float, ...] | None:
        """The object's ``pose`` parameter when it is a position and a unit quaternion (7 numbers)."""
        pose = (self.parameters or {}).get("pose") if self.known else None
        if not isinstance(pose, list | tuple) or len(pose) != 7:
            return None
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in pose):
            return None
        return tuple(float(v) for v in pose)


class Timeline:
    """``Timeline.load(path, task_id)``: one recorded task, ready to show and to replay.

    ``times`` are the distinct moments of its events (wall-clock seconds, as recorded),
    the frames of a replay; every ``*_at(t)`` answers for the moment ``t``.
    """

    def __init__(self, task: TaskRecord, events: Sequence[EventRecord],
                 before: Mapping[str, BoardEntry] | None = None) -> None:
        self.task, self.events = task, list(events)
        self.steps: list[StepSpan] = []
        self.skill_changes: list[SkillChange] = []
        self.interventions: list[Intervention] = []
        self.board_changes: list[BoardChange] = []
        self.before: dict[str, BoardEntry] = dict(before or {})
        for event in self.events:
            self._take(event)
        self._close_open_steps()
        self.times = sorted({self.task.started, *(e.time for e in self.events)})

    # -- building --------------------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path, task_id: int) -> Timeline:
        """Task ``task_id`` of the record in ``path`` (a :class:`~repac_core.record.RecordError`
        names the file and the ids there are)."""
        path = Path(path)
        task, events = read_task(path, task_id)
        return cls(task, events, _board_before(path, task))

    def _take(self, event: EventRecord) -> None:
        data = event.data if isinstance(event.data, dict) else {}
        if event.kind == "step":
            self._step(event, data)
        elif event.kind == "status":
            before, _, after = event.what.partition(" -> ")
            detail = "; ".join(str(data[k]) for k in ("detail", "error") if data.get(k))
            self.skill_changes.append(SkillChange(event.time, event.name, before, after, detail))
            if after in INTERVENTION_STATES:
                self.interventions.append(Intervention(event.time, event.name, INTERVENTION_STATES[after], detail))
        elif event.kind == "task":
            self.interventions.append(Intervention(event.time, event.name, f"task {event.what}"))
        elif event.kind == "board":
            self.board_changes.append(BoardChange(event.time, event.name, event.what, data.get("type"),
                                                  data.get("parameters") if event.what != "removed" else None))

    def _step(self, event: EventRecord, data: dict[str, Any]) -> None:
        if event.what == "started":
            self.steps.append(StepSpan(int(data.get("index", len(self.steps))), event.name,
                                       str(data.get("skill", "?")), event.time,
                                       parameters=dict(data.get("parameters") or {})))
            return
        span = next((s for s in reversed(self.steps) if s.id == event.name and s.end is None), None)
        if span is None:  # an end without its start (not written by this repac): keep it as an instant
            span = StepSpan(int(data.get("index", len(self.steps))), event.name, str(data.get("skill", "?")),
                            event.time)
            self.steps.append(span)
        span.end, span.status = event.time, event.what
        span.results = dict(data.get("results") or {})

    def _close_open_steps(self) -> None:
        alive = self.task.unfinished and process_alive(self.task.pid)
        for span in self.steps:
            if span.end is None:
                span.status = "running" if alive else "interrupted"

    # -- questions -------------------------------------------------------------------------------
    @property
    def start(self) -> float:
        return self.task.started

    @property
    def end(self) -> float:
        """When the task ended (its last event if it never did)."""
        return self.task.finished if self.task.finished is not None else self.times[-1]

    def step_at(self, t: float) -> StepSpan | None:
        """The step running at ``t`` (the last one started at or before it), None before the first."""
        running = None
        for span in self.steps:
            if span.start > t:
                break
            running = span
        return running

    def skill_states_at(self, t: float) -> dict[str, str]:
        """Each skill seen so far and the state its last change at or before ``t`` left it in."""
        states: dict[str, str] = {}
        for change in self.skill_changes:
            if change.time > t:
                break
            states[change.skill] = change.after
        return states

    def board_at(self, t: float) -> dict[str, BoardEntry]:
        """The blackboard as the record knows it at ``t`` (removed objects left out)."""
        board = dict(self.before)
        decided = set(board)
        for change in self.board_changes:
            decided_now = change.object in decided
            decided.add(change.object)
            if change.time <= t:
                board[change.object] = BoardEntry(change.object, change.type, change.parameters, change.time)
            elif not decided_now and change.kind != "added":  # first changed later, never recorded before
                board[change.object] = BoardEntry(change.object, change.type, None, None, known=False)
        return {key: entry for key, entry in sorted(board.items())
                if not entry.known or entry.parameters is not None}

    def poses_at(self, t: float) -> dict[str, tuple[float, ...]]:
        """The objects with a recorded pose (``pose``: x, y, z, qw, qx, qy, qz) at ``t``."""
        return {key: pose for key, entry in self.board_at(t).items() if (pose := entry.pose) is not None}

    def frame(self, t: float) -> int:
        """The index in :attr:`times` of the moment ``t`` (the last at or before it)."""
        return max(0, bisect.bisect_right(self.times, t) - 1)


def recorded_tasks(path: str | Path) -> list[TaskRecord]:
    """Every task of the record in ``path``, newest first (what a picker lists)."""
    return list(reversed(read_tasks(path)))


def _board_before(path: Path, task: TaskRecord) -> dict[str, BoardEntry]:
    """The board just before ``task``: earlier tasks' last changes, else the board file's
    objects that nothing in the record changed from then on."""
    before: dict[str, BoardEntry] = {}
    later: set[str] = set()  # objects some change at or after the task's start touched
    for other in read_tasks(path):
        for event in read_task(path, other.id)[1]:
            if event.kind != "board":
                continue
            if other.id < task.id:
                data = event.data if isinstance(event.data, dict) else {}
                before[event.name] = BoardEntry(event.name, data.get("type"), data.get("parameters")
                                                if event.what != "removed" else None, None)
            else:
                later.add(event.name)
    for object_id, object_type, parameters in _board_objects(path):
        if object_id not in before:  # what it holds now, if nothing recorded changed it since
            known = object_id not in later
            before[object_id] = BoardEntry(object_id, object_type, parameters if known else None, None, known)
    return before


def _board_objects(path: Path) -> list[tuple[str, str, dict[str, Any]]]:
    """The objects of the blackboard in ``path`` now; none when the file holds no board."""
    from repac_core.blackboard_store import read_board
    from repac_core.errors import RepacError

    try:
        return read_board(path)[1]
    except RepacError:  # a record of its own ([record] path), not a blackboard's file
        return []
