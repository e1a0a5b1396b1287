"""The execution record: what every task did, in order, with times, in a SQLite file.

Each task leaves one row in ``repac_tasks`` and, in ``repac_events``, its status
events (every skill state change), its steps (parameters when a step starts,
results when it is done), its task status changes (holds between steps) and the
blackboard changes made while it ran. ``repac trace list`` / ``repac trace show``
read it back.

Why it is cheap on the hot path: the record is an *observer*. It is attached
through the mechanisms that already exist (the skills' status observers, the
blackboard's subscribers, the robot controller's task start and end) and only
appends tuples to a list while a skill runs. The task controller offers that
batch at the end of each control cycle that left one (a cycle without events costs
one truth test), and it is written, one SQLite transaction per batch, once it is
:data:`FLUSH_EVERY` old, and at once when a step starts (with the end of the step
before it), fails or stops, when the task is held and when it ends. So a ``kill -9``
loses at most the status events of the last 50 ms, and a step's end only in the
instant before the next step starts. Blackboard changes are written in the board's
own transaction when the record is in its file (with the events pending before
them), so a crash keeps both or neither: a resume sees a step that wrote the board
as done even if its end was lost. (A transaction costs about 40-90 us of CPU here;
the stage-1 demo makes some 700 events and 90 steps in 0.6 s: one transaction per
cycle that made events cost 9 %.)

Where it is written: the blackboard's own file at stage 2 and 3 (the record
travels with the world it describes, in tables of its own beside the board's),
else the ``[record] path`` of the configuration; a stage-1 application without
one keeps no record. A file whose record was written by a newer repac is refused
with one :class:`RecordError`, and nothing in it is touched.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import threading
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import RepacError
from .plan import Ref

RECORD_SCHEMA = 1
#: Seconds a batch of status events may wait before it is written (steps are written at once).
FLUSH_EVERY = 0.05
_MAGIC = b"SQLite format 3\x00"
_TABLES = """
CREATE TABLE IF NOT EXISTS repac_record_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS repac_tasks (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    plan TEXT NOT NULL,
    source TEXT NOT NULL,
    plan_sha256 TEXT NOT NULL,
    steps INTEGER NOT NULL,
    pid INTEGER NOT NULL,
    status TEXT NOT NULL,
    started REAL NOT NULL,
    finished REAL,
    failure TEXT,
    resumes INTEGER
);
CREATE TABLE IF NOT EXISTS repac_events (
    seq INTEGER PRIMARY KEY,  -- the rowid: in order, as no event is ever deleted
    task INTEGER NOT NULL,
    time REAL NOT NULL,
    kind TEXT NOT NULL,
    name TEXT NOT NULL,
    what TEXT NOT NULL,
    data TEXT
);
CREATE TABLE IF NOT EXISTS repac_checkpoints (
    task INTEGER PRIMARY KEY,  -- one per task, its newest (replaced in place: cheap at every step)
    time REAL NOT NULL,
    step TEXT NOT NULL,  -- the step it was taken in, and when: "STEP started", "STEP wrote the board", "end"
    state BLOB NOT NULL
);
"""
_EVENT = "INSERT INTO repac_events (task, time, kind, name, what, data) VALUES (?, ?, ?, ?, ?, ?)"
_CHECKPOINT = "INSERT OR REPLACE INTO repac_checkpoints (task, time, step, state) VALUES (?, ?, ?, ?)"


class RecordError(RepacError):
    """An execution record that cannot be read or written; names the file and what is wrong."""

    def __init__(self, path: object, problem: str) -> None:
        super().__init__(f"{path}: execution record: {problem}")
        self.path, self.problem = path, problem


def _json(value: Any) -> str:
    """JSON text of any step data (numpy arrays and such become their repr: a record never refuses)."""
    return json.dumps(value, default=_fallback, separators=(",", ":"))


def _fallback(value: Any) -> Any:
    tolist = getattr(value, "tolist", None)
    if callable(tolist):
        return tolist()
    if isinstance(value, tuple | set | frozenset):
        return list(value)
    if hasattr(value, "items"):
        return dict(value.items())
    return repr(value)


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` still runs (a recorded task of a live process is not a crash)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def plan_digest(source: str) -> str:
    """SHA-256 of a plan file's bytes ("" when the plan came from no file): resume checks it."""
    try:
        return hashlib.sha256(Path(source).read_bytes()).hexdigest()
    except OSError:
        return ""


def plan_data(plan: Any) -> dict[str, Any]:
    """A plan as plan-file data (references as ``$step.result``, a literal ``$`` doubled): what
    :func:`repac_core.plan.parse_plan` reads back. Recorded for plans that come from no file."""
    def value(v: Any) -> Any:
        if isinstance(v, Ref):
            return str(v)
        return "$" + v if isinstance(v, str) and v.startswith("$") else v

    return {"name": plan.name, "description": plan.description,
            "steps": [{"id": s.id, "skill": s.skill, "parameters": {k: value(v) for k, v in s.parameters.items()},
                       "description": s.description} for s in plan.steps]}


def plan_source(source: str) -> str:
    """A plan file's absolute path (what ``--resume`` matches on); other sources as they are."""
    path = Path(source)
    return str(path.resolve()) if path.is_file() else source


def check_file(path: Path, *, board: bool = False) -> int | None:
    """The record schema of ``path`` (None: no record in it yet); refuses what it must not touch.

    ``board``: the file is the blackboard's, so record tables may be added to it.
    """
    if not path.exists():
        return None
    try:
        with open(path, "rb") as file:
            head = file.read(16)
    except OSError as error:
        raise RecordError(path, f"cannot read it ({error.strerror})") from error
    if head and head != _MAGIC:
        raise RecordError(path, "not an SQLite file; it was left as it is")
    if not head:
        return None
    try:
        db = sqlite3.connect(path.resolve().as_uri() + "?mode=ro", uri=True, timeout=5.0)
        try:
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if "repac_record_meta" not in tables:
                if tables and not board:
                    names = ", ".join(sorted(tables))
                    raise RecordError(path, f"an SQLite database of other tables ({names}); it was left as it is")
                return None
            row = db.execute("SELECT value FROM repac_record_meta WHERE key = 'schema'").fetchone()
        finally:
            db.close()
    except sqlite3.DatabaseError as error:
        raise RecordError(path, f"damaged ({error}); it was left as it is") from error
    schema = int(row[0]) if row and str(row[0]).isdigit() else -1
    if schema > RECORD_SCHEMA:
        raise RecordError(path, f"written by a newer repac (record schema {schema}, this repac reads "
                                f"{RECORD_SCHEMA}); upgrade repac to read it, nothing in the file was changed")
    if schema < 1:
        raise RecordError(path, f"damaged: record schema {row[0] if row else 'missing'!r}")
    return schema


class Recorder:
    """Writes the record of the tasks of one application into ``path``.

    ``pending`` is the batch of the running control cycle; :meth:`flush` writes it
    in one transaction. Observers append from the thread that drives the skill
    (status events) or from any thread that writes the blackboard.
    """

    def __init__(self, path: str | Path, *, in_board: bool = False) -> None:
        """``in_board``: ``path`` is the blackboard's file (see :meth:`attach_board`)."""
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise RecordError(self.path, f"folder {self.path.parent} does not exist")
        check_file(self.path, board=in_board)
        self.pending: list[tuple[Any, ...]] = []
        self._due = 0.0  # when the pending batch must be written
        self._lock = threading.Lock()
        self._task: int | None = None  # the record id of the running task
        #: The robot's state saver (:class:`repac_core.robot.Checkpointing`), if it has one.
        self.robot: Any = None
        self._robot_thread: int | None = None  # the thread that drives the robot (steps run on it)
        self._step = ""  # the id of the step running
        try:
            self._db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False, timeout=5.0)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")  # a process kill loses nothing committed
            self._db.executescript(f"BEGIN; {_TABLES} INSERT OR IGNORE INTO repac_record_meta VALUES "
                                   f"('schema', '{RECORD_SCHEMA}'); COMMIT;")
        except sqlite3.Error as error:
            raise RecordError(self.path, f"cannot write it ({error})") from error

    # -- observers ---------------------------------------------------------------------
    def observe(self, event: Any) -> None:
        """A skill's status event (a :data:`~repac_core.events.Observer`)."""
        task = self._task
        if task is not None:
            data = _json({"detail": event.detail, "error": event.error}) if event.detail or event.error else None
            if not self.pending:
                self._due = time.monotonic() + FLUSH_EVERY
            self.pending.append((task, event.time, "status", event.skill,
                                 f"{event.from_state.value} -> {event.to_state.value}", data))

    def attach_board(self, board: Any) -> None:
        """Record the running task's blackboard changes.

        When the record is in the board's own file, they are written in the board's
        SQLite transaction (with the cycle's events before them): a crash keeps the
        change and its record, or neither, which is what lets a resume tell whether an
        interrupted step's changes had landed. Otherwise the record hears of them as a
        subscriber, just after they are committed.
        """
        store = getattr(board, "_store", None)
        if store is not None and store.path.resolve() == self.path.resolve():
            store.with_each_write = self._board_rows
        else:
            board.subscribe(self.board_changed)

    def _board_rows(self, changes: list[tuple[str, str, str, str]]) -> list[tuple[str, tuple[Any, ...]]]:
        """Statements for the board's transaction: the pending events, then one row per change."""
        task = self._task
        if task is None:
            return []
        now = time.time()
        with self._lock:
            rows = [(_EVENT, event) for event in self._take()]
        for kind, object_id, object_type, text in changes:
            data = None if kind == "removed" else f'{{"type":{json.dumps(object_type)},"parameters":{text}}}'
            rows.append((_EVENT, (task, now, "board", object_id, str(getattr(kind, "value", kind)), data)))
        if self._can_save():  # never mid-motion
            rows += self._checkpoint_rows(task, f"{self._step} wrote the board")
        return rows

    def attach_robot(self, robot: Any) -> None:
        """Save ``robot``'s state (a :class:`~repac_core.robot.Checkpointing` robot) with each step's
        start, each blackboard write of a step and the task's end, in the same transaction as
        their record: a resume puts the world back where the record and the board say it is."""
        self.robot = robot

    def _checkpoint_rows(self, task: int, when: str) -> list[tuple[str, tuple[Any, ...]]]:
        state = self.robot.checkpoint()
        return [(_CHECKPOINT, (task, time.time(), when, state))]

    def _take(self) -> list[tuple[Any, ...]]:
        """The pending batch, emptied in place (the task controller holds the list); an event
        appended meanwhile by another thread stays for the next batch."""
        batch = self.pending[:]
        del self.pending[:len(batch)]
        return batch

    def board_changed(self, changes: Iterable[Any]) -> None:
        """A blackboard transaction (a blackboard subscriber): one row per changed object."""
        task = self._task
        if task is None:
            return
        now = time.time()
        with self._lock:
            for change in changes:  # the board's own JSON of the parameters: nothing encoded twice
                data = (f'{{"type":{json.dumps(change.after.type)},"parameters":{change.encoded}}}'
                        if change.after is not None else None)
                self.pending.append((task, now, "board", change.id, change.kind.value, data))
            self._write_pending(self._checkpoint_rows(task, f"{self._step} wrote the board") if self._can_save() else ())

    def task_status(self, task: Any, status: Any) -> None:
        """The task's own status changed (held between steps, running again)."""
        record_id = getattr(task, "record_id", None)
        if record_id is not None:
            self.pending.append((record_id, time.time(), "task", task.plan.name, str(status), None))
            self.flush()

    def step(self, task: Any, index: int, status: str) -> None:
        """A step started (with its parameters) or ended (with its results, if done)."""
        record_id = getattr(task, "record_id", None)
        if record_id is None:
            return
        step = task.plan.steps[index]
        self._step, self._robot_thread = step.id, threading.get_ident()
        if status == "started":
            try:
                parameters = step.resolve(task.results)
            except (KeyError, TypeError):  # a reference the plan check let through: the step fails on it
                parameters = {}
            data = _json({"index": index, "skill": step.skill, "parameters": parameters})
        else:
            data = _json({"index": index, "skill": step.skill, "results": task.results.get(step.id, {})})
        if not self.pending:
            self._due = time.monotonic() + FLUSH_EVERY
        self.pending.append((record_id, time.time(), "step", step.id, status, data))
        if status == "started" and self.robot is not None:  # the world as the step finds it, with its start
            with self._lock:
                self._write_pending(self._checkpoint_rows(record_id, f"{step.id} started"))
        elif status != "done":  # a step's end is written with the next step's start, or the task's end
            self.flush()

    # -- tasks -------------------------------------------------------------------------
    def task_started(self, task: Any) -> None:
        """A row for the task; its events follow."""
        plan = task.plan
        with self._lock:
            self._write_pending()
            cursor = self._execute(
                "INSERT INTO repac_tasks (plan, source, plan_sha256, steps, pid, status, started, resumes) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (plan.name, plan_source(plan.source), plan_digest(plan.source), len(plan.steps), os.getpid(),
                 str(task.status), task.started or time.time(), getattr(task, "resumes", None)))
            task.record_id = self._task = cursor.lastrowid
            if not Path(plan.source).is_file():  # a planned plan: its steps are in no file, so here
                self.pending.append((self._task, time.time(), "task", plan.name, "plan", _json(plan_data(plan))))
                self._write_pending()
        task.on_status = self.task_status

    def task_ended(self, task: Any) -> None:
        """The task's outcome, after the finishing hooks (its final word)."""
        record_id = getattr(task, "record_id", None)
        if record_id is None:
            return
        task.on_status = None
        with self._lock:
            ending = self._checkpoint_rows(record_id, "end") if self._can_save() else []
            self._write_pending(ending)
            self._execute("UPDATE repac_tasks SET status = ?, finished = ?, failure = ? WHERE id = ?",
                          (str(task.status), task.finished or time.time(),
                           str(task.failure) if task.failure else None, record_id))
            if self._task == record_id:
                self._task = None

    # -- writing -----------------------------------------------------------------------
    def cycle_end(self) -> None:
        """The task controller, after a cycle that left events: write them once they are due."""
        if time.monotonic() >= self._due:
            self.flush()

    def flush(self) -> None:
        """Write the events of the cycle in one transaction."""
        with self._lock:
            self._write_pending()

    def _can_save(self) -> bool:
        """A checkpoint now would not catch the robot mid-motion: the robot's own thread asks."""
        return self.robot is not None and threading.get_ident() == self._robot_thread

    def _write_pending(self, extra: Sequence[tuple[str, tuple[Any, ...]]] = ()) -> None:
        if not self.pending and not extra:
            return
        batch = self._take()
        try:
            self._db.execute("BEGIN")
            self._db.executemany(_EVENT, batch)
            for statement, parameters in extra:
                self._db.execute(statement, parameters)
            self._db.execute("COMMIT")
        except sqlite3.Error as error:
            self._rollback()
            raise RecordError(self.path, f"write failed ({error}); {len(batch)} event(s) not recorded") from error

    def _execute(self, sql: str, parameters: tuple[Any, ...]) -> sqlite3.Cursor:
        try:
            return self._db.execute(sql, parameters)
        except sqlite3.Error as error:
            raise RecordError(self.path, f"write failed ({error})") from error

    def _rollback(self) -> None:
        try:
            self._db.execute("ROLLBACK")
        except sqlite3.Error:
            pass

    def close(self) -> None:
        with self._lock:
            try:
                self._write_pending()
            finally:
                self._db.close()


# -- reading ---------------------------------------------------------------------------
@dataclass(frozen=True)
class TaskRecord:
    """One recorded task; ``status`` is what it last wrote (``running`` for a task that never ended)."""

    id: int
    plan: str
    source: str
    plan_sha256: str
    steps: int
    pid: int
    status: str
    started: float
    finished: float | None
    failure: str | None
    resumes: int | None

    @property
    def unfinished(self) -> bool:
        return self.finished is None

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class EventRecord:
    seq: int
    time: float
    kind: str  # "task", "step", "status" or "board"
    name: str  # the plan, step, skill or object
    what: str
    data: Any

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def _read_only(path: Path) -> sqlite3.Connection:
    schema = check_file(path, board=True)
    if schema is None:
        raise RecordError(path, "no execution record in this file" if path.exists() else "no such file")
    return sqlite3.connect(path.resolve().as_uri() + "?mode=ro", uri=True, timeout=5.0)


_TASK_COLUMNS = "id, plan, source, plan_sha256, steps, pid, status, started, finished, failure, resumes"


def read_tasks(path: str | Path) -> list[TaskRecord]:
    """Every recorded task of ``path``, oldest first."""
    path = Path(path)
    db = _read_only(path)
    try:
        return [TaskRecord(*row) for row in db.execute(f"SELECT {_TASK_COLUMNS} FROM repac_tasks ORDER BY id")]
    except sqlite3.DatabaseError as error:
        raise RecordError(path, f"damaged ({error})") from error
    finally:
        db.close()


def read_task(path: str | Path, task_id: int) -> tuple[TaskRecord, list[EventRecord]]:
    """One task and its events in order; an unknown id names the ids there are."""
    path = Path(path)
    db = _read_only(path)
    try:
        row = db.execute(f"SELECT {_TASK_COLUMNS} FROM repac_tasks WHERE id = ?", (task_id,)).fetchone()
        if row is None:
            ids = [r[0] for r in db.execute("SELECT id FROM repac_tasks ORDER BY id")]
            known = f"tasks {ids[0]}-{ids[-1]}" if ids else "no tasks"
            raise RecordError(path, f"no task {task_id} (recorded: {known})")
        events = [EventRecord(seq, t, kind, name, what, json.loads(data) if data else None)
                  for seq, t, kind, name, what, data in db.execute(
                      "SELECT seq, time, kind, name, what, data FROM repac_events WHERE task = ? ORDER BY seq",
                      (task_id,))]
    except sqlite3.DatabaseError as error:
        raise RecordError(path, f"damaged ({error})") from error
    finally:
        db.close()
    return TaskRecord(*row), events


@dataclass(frozen=True)
class Checkpoint:
    """The newest saved robot state of some tasks: which task, when (``step``) and the state."""

    task: int
    step: str
    time: float
    state: bytes


def read_checkpoint(path: str | Path, tasks: Iterable[int]) -> Checkpoint | None:
    """The newest checkpoint of any of ``tasks`` (a resumed task and those it resumed), or None:
    each task keeps its newest, and a task that resumes another is numbered after it."""
    path = Path(path)
    ids = sorted(set(tasks))
    if not ids:
        return None
    db = _read_only(path)
    try:
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if "repac_checkpoints" not in tables:
            return None
        marks = ", ".join("?" * len(ids))
        row = db.execute(f"SELECT task, step, time, state FROM repac_checkpoints WHERE task IN ({marks}) "
                         "ORDER BY task DESC LIMIT 1", ids).fetchone()  # a resume's task is newer
    except sqlite3.DatabaseError as error:
        raise RecordError(path, f"damaged ({error})") from error
    finally:
        db.close()
    return None if row is None else Checkpoint(row[0], row[1], row[2], bytes(row[3]))
