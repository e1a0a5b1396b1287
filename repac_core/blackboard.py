"""The skills blackboard: object-centred shared memory of the robot's world (stage 2).

Objects have an id, a type and parameters (pose, brick type, colour, state...).
Skills read them at STARTING and write them at COMPLETING; other parts (the
knowledge base, notebook views) subscribe to the changes. Every write is a
transaction: all of its changes apply or none do, and subscribers hear of them
once, after they apply. A refused transaction (an unknown object, a value that
is not JSON data, a failed write, any exception in the ``with`` block) changes
nothing and leaves the board usable at once.

With a file attached (:meth:`Blackboard.open`) every transaction is also written
through to a SQLite file, so nothing committed is lost when the process dies.
One board writes a file at a time, across processes: a second gets
:class:`~repac_core.errors.BoardInUseError` naming the holder's pid (see
:mod:`repac_core.board_lock`); snapshots (:meth:`Blackboard.load`) read beside it.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from types import MappingProxyType
from typing import Any

from .blackboard_store import SqliteStore, read_board
from .errors import BlackboardError, UnknownObjectError


def _freeze(value: Any) -> Any:
    """Lists become tuples so that a stored value cannot change behind our back."""
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    if isinstance(value, dict):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    return value


def _thaw(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_thaw(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _thaw(v) for k, v in value.items()}
    return value


def _encode(values: Mapping[str, Any]) -> str:
    """Parameters as JSON text (tuples become lists); raises TypeError for non-JSON data."""
    return json.dumps(values, default=_json_default)


def _json_default(value: Any) -> Any:
    if isinstance(value, MappingProxyType):
        return dict(value)
    raise TypeError(f"{type(value).__name__} is not JSON data")


@dataclass(frozen=True)
class WorldObject:
    """One object on the blackboard. Immutable: updates make a new one."""

    id: str
    type: str
    parameters: Mapping[str, Any]
    _values: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def __getitem__(self, name: str) -> Any:
        return self.parameters[name]

    def get(self, name: str, default: Any = None) -> Any:
        return self.parameters.get(name, default)

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "type": self.type, "parameters": _thaw(self.parameters)}


def _make(object_id: str, object_type: str, parameters: Mapping[str, Any]) -> WorldObject:
    values = {k: _freeze(v) for k, v in parameters.items()}
    return WorldObject(object_id, object_type, MappingProxyType(values), values)


class ChangeKind(str, Enum):
    ADDED = "added"
    UPDATED = "updated"
    REMOVED = "removed"


@dataclass(frozen=True)
class Change:
    """What one transaction did to one object (``before`` / ``after`` None when absent)."""

    kind: ChangeKind
    id: str
    before: WorldObject | None
    after: WorldObject | None
    encoded: str = field(default="", repr=False, compare=False)  # ``after``'s parameters as JSON

    @property
    def object(self) -> WorldObject:
        return self.after or self.before  # type: ignore[return-value]


Subscriber = Callable[[list[Change]], None]


class Transaction:
    """Changes staged against a view of the blackboard, applied together on commit."""

    def __init__(self, board: Blackboard) -> None:
        self._board = board
        self._staged: dict[str, WorldObject | None] = {}
        self._order: list[str] = []

    def _current(self, object_id: str) -> WorldObject | None:
        if object_id in self._staged:
            return self._staged[object_id]
        return self._board._objects.get(object_id)

    def _stage(self, object_id: str, value: WorldObject | None) -> None:
        if object_id not in self._staged:
            self._order.append(object_id)
        self._staged[object_id] = value

    def add(self, object_id: str, object_type: str, **parameters: Any) -> WorldObject:
        if not isinstance(object_id, str) or not object_id:
            raise BlackboardError(f"object id must be a non-empty string, got {object_id!r}")
        if not isinstance(object_type, str) or not object_type:
            raise BlackboardError(f"object {object_id!r}: type must be a non-empty string")
        if self._current(object_id) is not None:
            raise BlackboardError(f"object {object_id!r} is already on the blackboard")
        obj = _make(object_id, object_type, parameters)
        self._stage(object_id, obj)
        return obj

    def update(self, object_id: str, **parameters: Any) -> WorldObject:
        current = self._current(object_id)
        if current is None:
            raise self._board._unknown(object_id)
        obj = _make(object_id, current.type, {**current._values, **parameters})
        self._stage(object_id, obj)
        return obj

    def remove(self, object_id: str) -> None:
        if self._current(object_id) is None:
            raise self._board._unknown(object_id)
        self._stage(object_id, None)

    def changes(self) -> list[Change]:
        changes = []
        for object_id in self._order:
            before, after = self._board._objects.get(object_id), self._staged[object_id]
            if before is None and after is None:
                continue
            kind = ChangeKind.ADDED if before is None else ChangeKind.REMOVED if after is None else ChangeKind.UPDATED
            encoded = _checked_json(object_id, after._values) if after is not None else ""
            changes.append(Change(kind, object_id, before, after, encoded))
        return changes


def _checked_json(object_id: str, values: Mapping[str, Any]) -> str:
    try:
        return _encode(values)
    except (TypeError, ValueError) as error:
        raise BlackboardError(f"object {object_id!r}: parameters must be JSON data: {error}") from error


class Blackboard:
    """Objects by id, with a type index, transactions and change notifications.

    Thread-safe: one lock guards the objects; subscribers are called after the
    lock is released, in commit order, on the committing thread (so they may read
    and write the board). A subscriber
    that raises does not undo the commit (it applied): the error reaches the
    committer and the other subscribers are skipped for that commit.
    """

    def __init__(self) -> None:
        self._objects: dict[str, WorldObject] = {}
        self._by_type: dict[str, dict[str, None]] = {}
        self._subscribers: list[Subscriber] = []
        self._lock = threading.RLock()
        self._order = _InOrder()
        self._store: SqliteStore | None = None

    # -- reading -----------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._objects)

    def __contains__(self, object_id: object) -> bool:
        return object_id in self._objects

    def __iter__(self) -> Iterator[WorldObject]:
        return iter(list(self._objects.values()))

    def get(self, object_id: str) -> WorldObject:
        """The object, or :class:`UnknownObjectError` naming it."""
        obj = self._objects.get(object_id)
        if obj is None:
            raise self._unknown(object_id)
        return obj

    def find(self, object_id: str) -> WorldObject | None:
        return self._objects.get(object_id)

    def query(self, type: str | None = None, where: Callable[[WorldObject], bool] | None = None,
              **equals: Any) -> list[WorldObject]:
        """Objects of ``type`` (all if None) whose parameters equal ``equals`` and pass ``where``.

        ``query("brick", brick_type="2x2", assembled=False)``; results keep insertion order.
        """
        with self._lock:
            if type is None:
                candidates = list(self._objects.values())
            else:
                candidates = [self._objects[i] for i in self._by_type.get(type, ())]
        missing = object()
        for key, value in equals.items():  # one pass per condition: each pass narrows the next
            value = _freeze(value)
            candidates = [o for o in candidates if o._values.get(key, missing) == value]
        if where is not None:
            candidates = [o for o in candidates if where(o)]
        return candidates

    def types(self) -> list[str]:
        return [t for t, ids in self._by_type.items() if ids]

    def _unknown(self, object_id: str) -> UnknownObjectError:
        return UnknownObjectError(object_id, list(self._objects))

    # -- writing -----------------------------------------------------------------
    def transaction(self) -> _Commit:
        """``with board.transaction() as tx: tx.add(...); tx.update(...)`` -- all or nothing."""
        return _Commit(self)

    def add(self, object_id: str, object_type: str, **parameters: Any) -> WorldObject:
        with self.transaction() as tx:
            return tx.add(object_id, object_type, **parameters)

    def update(self, object_id: str, **parameters: Any) -> WorldObject:
        with self.transaction() as tx:
            return tx.update(object_id, **parameters)

    def remove(self, object_id: str) -> None:
        with self.transaction() as tx:
            tx.remove(object_id)

    def clear(self) -> None:
        """Remove every object (in one transaction)."""
        with self.transaction() as tx:
            for object_id in list(self._objects):
                tx.remove(object_id)

    def _apply(self, changes: list[Change]) -> None:
        if self._store is not None:  # raises before anything changes in memory
            self._store.write([(c.kind, c.id, c.object.type, c.encoded) for c in changes])  # a str enum
        for change in changes:
            if change.after is None:
                del self._objects[change.id]
                self._by_type[change.before.type].pop(change.id, None)  # type: ignore[union-attr]
            else:
                self._objects[change.id] = change.after
                self._by_type.setdefault(change.after.type, {})[change.id] = None

    # -- observing -----------------------------------------------------------------
    def _tell(self, changes: list[Change]) -> None:
        for subscriber in list(self._subscribers):
            subscriber(changes)

    def subscribe(self, subscriber: Subscriber) -> Callable[[], None]:
        """Call ``subscriber(changes)`` after every commit; returns an unsubscribe function."""
        self._subscribers.append(subscriber)
        return lambda: self._subscribers.remove(subscriber)

    # -- persistence -------------------------------------------------------------------
    @classmethod
    def open(cls, path: str | Path, busy_timeout: float = 5.0) -> Blackboard:
        """A blackboard backed by the SQLite file ``path``: loaded from it if it exists,
        and every later transaction written through to it until :meth:`close`.

        Refuses a file that is not a sound repac blackboard (:class:`BoardFileError`,
        the file untouched) and a file another board writes (:class:`BoardInUseError`
        with its pid). ``busy_timeout``: seconds a write waits for SQLite's lock.
        """
        board = cls()
        store = SqliteStore(Path(path), busy_timeout)
        board._fill(store.loaded)
        store.loaded = []
        board._store = store
        return board

    def _fill(self, rows: list[tuple[str, str, dict[str, Any]]]) -> None:
        for object_id, object_type, parameters in rows:
            self._objects[object_id] = _make(object_id, object_type, parameters)
            self._by_type.setdefault(object_type, {})[object_id] = None

    @property
    def path(self) -> Path | None:
        return self._store.path if self._store is not None else None

    def save(self, path: str | Path) -> None:
        """Write a snapshot to the blackboard file ``path``, replacing what it held, atomically.

        A file that is not a blackboard, or one another board writes, is refused.
        """
        path = Path(path)
        with self._lock:
            rows = [(o.id, o.type, _encode(o._values)) for o in self._objects.values()]
        if self._store is not None and path.exists() and path.samefile(self._store.path):
            self._store.replace(rows)  # its own file: this board holds the lock already
            return
        store = SqliteStore(path)
        try:
            store.replace(rows)
        finally:
            store.close()

    @classmethod
    def load(cls, path: str | Path) -> Blackboard:
        """A blackboard holding a snapshot read from ``path`` (read-only: not written through,
        and allowed while another process writes the file)."""
        path = Path(path)
        if not path.exists():
            raise BlackboardError(f"{path}: no blackboard file")
        board = cls()
        board._fill(read_board(path)[1])
        return board

    def close(self) -> None:
        """Detach the file (the board stays usable in memory) and give up its lock."""
        if self._store is not None:
            self._store.close()
            self._store = None

    def to_json(self) -> str:
        """All objects as JSON, for people (``import_json`` reads it back)."""
        return json.dumps({"objects": [o.to_dict() for o in self]}, indent=2)

    def import_json(self, text: str, source: str = "<json>") -> None:
        """Add the objects of a ``to_json`` document (one transaction; errors name the source)."""
        try:
            data = json.loads(text)
            items = data["objects"]
            with self.transaction() as tx:
                for index, item in enumerate(items):
                    try:
                        tx.add(item["id"], item["type"], **item.get("parameters", {}))
                    except (KeyError, TypeError, BlackboardError) as error:
                        raise BlackboardError(f"{source}: objects[{index}]: {error}") from error
        except (ValueError, KeyError, TypeError) as error:
            raise BlackboardError(f"{source}: not a blackboard JSON document: {error}") from error


class _Commit:
    """Context manager that applies a transaction atomically on a clean exit."""

    def __init__(self, board: Blackboard) -> None:
        self.board = board

    def __enter__(self) -> Transaction:
        self.board._lock.acquire()
        self.tx = Transaction(self.board)
        return self.tx

    def __exit__(self, kind: Any, error: Any, traceback: Any) -> None:
        board = self.board
        try:
            changes = self.tx.changes() if kind is None else []
            if changes:
                board._apply(changes)
        except BaseException:
            board._lock.release()  # refused: nothing applied, nobody told, every lock free
            raise
        tell = bool(changes and board._subscribers)
        ticket = board._order.ticket() if tell else None  # under the board lock: commit order
        board._lock.release()
        if tell:
            board._order.run(ticket, lambda: board._tell(changes))


class _InOrder:
    """Each commit's notification in commit order, waited for without the board lock.

    A committer takes a ticket under the board lock, lets the lock go, then waits for
    its turn: so a subscriber may query or write the board while another thread
    commits (waiting with the lock held deadlocked there). A write made by a subscriber
    is told at once, inside the round that caused it (it cannot wait for its own round).
    A committer interrupted while it waits gives its turn up rather than block the rest.
    """

    def __init__(self) -> None:
        self._turn = threading.Condition()
        self._issued = self._serving = 0
        self._finished: set[int] = set()
        self._local = threading.local()

    def ticket(self) -> int | None:
        """The next turn (None inside a subscriber: told at once). Call under the board lock."""
        if getattr(self._local, "inside", False):
            return None
        self._issued += 1
        return self._issued - 1

    def run(self, ticket: int | None, tell: Callable[[], None]) -> None:
        if ticket is None:
            tell()
            return
        try:
            with self._turn:
                self._turn.wait_for(lambda: self._serving == ticket)
            self._local.inside = True
            tell()
        finally:
            self._local.inside = False
            with self._turn:
                self._finished.add(ticket)
                while self._serving in self._finished:
                    self._finished.discard(self._serving)
                    self._serving += 1
                self._turn.notify_all()
