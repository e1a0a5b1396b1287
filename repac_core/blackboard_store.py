"""SQLite files of the blackboard: one row per object, one SQLite transaction per commit.

Plain data in and out (the board turns rows into objects), so this module knows
nothing of :mod:`repac_core.blackboard`. SQLite's journal makes each transaction
atomic on disk: a process killed in the middle of a write (``kill -9``) leaves
the file as it was before that transaction.

A file is only ever written by a :class:`SqliteStore`, which holds the file's
lock (:mod:`repac_core.board_lock`) and first checks that the file is a sound
repac blackboard through a read-only connection: an empty file, another
program's database or a damaged one is refused with one :class:`BoardFileError`
and its bytes are left alone. Each row carries a CRC-32 of its id, type,
parameters and order, so damage SQLite cannot see (a changed digit in a pose)
is refused too.
"""

from __future__ import annotations

import json
import os
import sqlite3
import threading
import zlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from .board_lock import BoardLock
from .errors import BlackboardError, BoardFileError

SCHEMA_VERSION = 2
_MAGIC = b"SQLite format 3\x00"
_SCHEMA = """
CREATE TABLE repac_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE objects (
    id TEXT PRIMARY KEY,
    type TEXT NOT NULL,
    parameters TEXT NOT NULL,
    seq INTEGER NOT NULL,
    crc INTEGER NOT NULL
);
"""
_INSERT = "INSERT INTO objects (id, type, parameters, seq, crc) VALUES (?, ?, ?, ?, ?)"
_UPDATE = "UPDATE objects SET parameters = ?, crc = ? WHERE id = ?"
_DELETE = "DELETE FROM objects WHERE id = ?"

#: One object as stored: id, type, parameters as JSON text.
Row = tuple[str, str, str]
#: One change to write: ``added``/``updated``/``removed``, id, type, parameters as JSON text.
Write = tuple[str, str, str, str]


def row_crc(object_id: str, object_type: str, parameters: str, seq: int) -> int:
    """The checksum a row carries: what SQLite cannot check for us."""
    return zlib.crc32(f"{object_id}\x00{object_type}\x00{parameters}\x00{seq}".encode())


@dataclass(frozen=True)
class BoardInfo:
    """What a sound blackboard file holds (``repac board check`` prints it)."""

    path: Path
    schema: int
    objects: int
    bytes: int


class _Stored(NamedTuple):  # a tuple: ten thousand of them are made per open
    id: str
    type: str
    text: str
    seq: int
    parameters: dict[str, Any]


def read_board(path: Path) -> tuple[BoardInfo, list[tuple[str, str, dict[str, Any]]]]:
    """Check that ``path`` is a sound repac blackboard and read its objects, never writing to it.

    Raises :class:`BoardFileError` naming the file and what is wrong.
    """
    schema, stored = _read(path, full=True)
    info = BoardInfo(path, schema, len(stored), path.stat().st_size)
    return info, [(s.id, s.type, s.parameters) for s in stored]


def _read(path: Path, full: bool) -> tuple[int, list[_Stored]]:
    """Through a read-only connection: the header, the tables and the schema version; and
    if ``full``, SQLite's integrity check and every row (checksum, JSON)."""
    problem = _header_problem(path)
    if problem:
        raise BoardFileError(path, problem)
    db = _connect_read_only(path)
    try:
        return _verified(db, path, full)
    finally:
        db.close()


def _header_problem(path: Path) -> str | None:
    try:
        with open(path, "rb") as file:
            head = file.read(100)
    except FileNotFoundError:
        return "no such file"
    except IsADirectoryError:
        return "a folder, not a file"
    except OSError as error:
        return f"cannot read it ({error.strerror})"
    if not head:
        return "the file is empty (0 bytes)"
    if not head.startswith(_MAGIC):
        return "not an SQLite file"
    return None


def _connect_read_only(path: Path) -> sqlite3.Connection:
    try:
        return sqlite3.connect(path.resolve().as_uri() + "?mode=ro", uri=True, timeout=5.0)
    except sqlite3.Error as error:
        raise BoardFileError(path, f"cannot open it ({error})") from error


def _verified(db: sqlite3.Connection, path: Path, full: bool) -> tuple[int, list[_Stored]]:
    """The schema version and (if ``full``) the rows of a board file, every check passed."""
    try:
        if full:
            result = [row[0] for row in db.execute("PRAGMA integrity_check(5)")]
            if result != ["ok"]:
                raise BoardFileError(path, "damaged: " + "; ".join(map(str, result)))
        tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not {"repac_meta", "objects"} <= tables:
            names = ", ".join(sorted(map(str, tables))) or "none"
            raise BoardFileError(path, f"an SQLite database of other tables ({names})")
        row = db.execute("SELECT value FROM repac_meta WHERE key = 'schema'").fetchone()
        value = row[0] if row else None
        if value not in ("1", str(SCHEMA_VERSION)):
            raise BoardFileError(path, f"blackboard schema {value}, this repac reads 1 and {SCHEMA_VERSION}")
        schema = int(value)
        if not full:
            return schema, []
        crc = "crc" if schema >= 2 else "0"
        rows = db.execute(f"SELECT id, type, parameters, seq, {crc} FROM objects ORDER BY seq").fetchall()
    except sqlite3.DatabaseError as error:
        raise BoardFileError(path, f"damaged ({error})") from error
    except UnicodeDecodeError as error:
        raise BoardFileError(path, f"damaged: text that is not UTF-8 ({error.reason})") from error
    return schema, [_checked(path, schema, *row) for row in rows]


def _checked(path: Path, schema: int, object_id: Any, object_type: Any, text: Any, seq: Any,
             crc: Any) -> _Stored:
    if not (isinstance(object_id, str) and isinstance(object_type, str) and isinstance(text, str)
            and isinstance(seq, int)):
        raise BoardFileError(path, f"damaged: a row of the wrong shape (object {object_id!r})")
    if schema >= 2 and crc != row_crc(object_id, object_type, text, seq):
        raise BoardFileError(path, f"damaged: object {object_id!r} fails its checksum")
    try:
        parameters = json.loads(text)
    except ValueError:
        parameters = None
    if not isinstance(parameters, dict):
        raise BoardFileError(path, f"damaged: object {object_id!r}: its parameters are not a JSON object")
    return _Stored(object_id, object_type, text, seq, parameters)


def _create(path: Path) -> None:
    """Make a new, empty board file at ``path`` all at once: never a half-made file."""
    partial = path.with_name(f".{path.name}.{os.getpid()}.new")
    try:
        db = sqlite3.connect(partial, isolation_level=None)
        try:
            db.execute("PRAGMA journal_mode=WAL")
            db.executescript(f"BEGIN; {_SCHEMA} INSERT INTO repac_meta VALUES ('schema', '{SCHEMA_VERSION}'); COMMIT;")
        finally:
            db.close()
        os.link(partial, path)  # fails rather than replace a file made meanwhile
    finally:
        for suffix in ("", "-wal", "-shm", "-journal"):
            partial.with_name(partial.name + suffix).unlink(missing_ok=True)


class SqliteStore:
    """The one writer of a blackboard file: holds its lock and writes each transaction through.

    Opening checks the file (read-only) before anything else, takes the lock
    (:class:`~repac_core.errors.BoardInUseError` if another board has it), makes
    the file if there is none, and reads the objects into :attr:`loaded`.
    ``busy_timeout`` is how long a write waits for SQLite's own lock (held by an
    outside tool, or a reader's checkpoint) before it is refused.
    """

    def __init__(self, path: Path, busy_timeout: float = 5.0) -> None:
        self.path = path
        if not path.parent.is_dir():
            raise BlackboardError(f"{path}: folder {path.parent} does not exist")
        if path.exists() or path.is_symlink():
            _read(path, full=False)  # refuses what is no board before taking its lock or writing
        self._file_lock = BoardLock(path)
        self._lock = threading.Lock()
        self._db: sqlite3.Connection | None = None
        try:
            if not path.exists():
                _create(path)
            schema, stored = _read(path, full=True)  # all checks, under the lock: what this board writes on
            self._db = sqlite3.connect(path, isolation_level=None, check_same_thread=False,
                                       timeout=busy_timeout)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            if schema < SCHEMA_VERSION:
                self._migrate(stored)
        except BaseException:
            self.close()
            raise
        self._seqs = {s.id: s.seq for s in stored}
        self._next = max(self._seqs.values(), default=0) + 1
        self.loaded = [(s.id, s.type, s.parameters) for s in stored]
        #: More statements for the same SQLite transaction as each write: the execution record
        #: (repac_core.record) logs a task's changes with them, so a crash keeps both or neither.
        self.with_each_write: Callable[[list[Write]], list[tuple[str, tuple[Any, ...]]]] | None = None

    def _migrate(self, stored: list[_Stored]) -> None:
        """Schema 1 had no checksums: add them, in one transaction."""
        self._transact([
            ("ALTER TABLE objects ADD COLUMN crc INTEGER NOT NULL DEFAULT 0", ()),
            *((_UPDATE, (s.text, row_crc(s.id, s.type, s.text, s.seq), s.id)) for s in stored),
            ("UPDATE repac_meta SET value = ? WHERE key = 'schema'", (str(SCHEMA_VERSION),)),
        ], "upgrade to schema 2 failed, the file is unchanged")

    def write(self, changes: Iterable[Write]) -> None:
        """Apply one transaction's changes in one SQLite transaction; all or nothing."""
        seqs: dict[str, int | None] = {}
        statements: list[tuple[str, tuple[Any, ...]]] = []
        next_seq = self._next
        changes = list(changes)
        for kind, object_id, object_type, text in changes:
            if kind == "removed":
                seqs[object_id] = None
                statements.append((_DELETE, (object_id,)))
            elif kind == "added":
                seqs[object_id], next_seq = next_seq, next_seq + 1
                crc = row_crc(object_id, object_type, text, seqs[object_id])  # type: ignore[arg-type]
                statements.append((_INSERT, (object_id, object_type, text, seqs[object_id], crc)))
            else:
                seq = self._seqs[object_id]
                statements.append((_UPDATE, (text, row_crc(object_id, object_type, text, seq), object_id)))
        if self.with_each_write is not None:
            statements += self.with_each_write(changes)
        self._transact(statements, "write failed, nothing changed")
        self._next = next_seq
        for object_id, new_seq in seqs.items():
            if new_seq is None:
                self._seqs.pop(object_id, None)
            else:
                self._seqs[object_id] = new_seq

    def replace(self, rows: list[Row]) -> None:
        """Make the file hold exactly ``rows``, in one transaction."""
        numbered = [(i, t, text, seq, row_crc(i, t, text, seq)) for seq, (i, t, text) in enumerate(rows, 1)]
        self._transact([("DELETE FROM objects", ()), *((_INSERT, row) for row in numbered)],
                       "save failed, the file is unchanged")
        self._seqs = {row[0]: row[3] for row in numbered}
        self._next = len(numbered) + 1

    def _transact(self, statements: Iterable[tuple[str, tuple[Any, ...]]], failure: str) -> None:
        """Run ``statements`` in one SQLite transaction; on any exception roll back and re-raise."""
        db = self._db
        if db is None:
            raise BlackboardError(f"{self.path}: the blackboard file is closed")
        with self._lock:
            try:
                db.execute("BEGIN IMMEDIATE")
                for sql, parameters in statements:
                    db.execute(sql, parameters)
                db.execute("COMMIT")
            except BaseException as error:
                if db.in_transaction:
                    db.execute("ROLLBACK")
                if isinstance(error, sqlite3.Error):
                    raise BlackboardError(f"{self.path}: {failure} ({error})") from error
                raise

    def close(self) -> None:
        """Close the file and give up its lock (idempotent)."""
        if self._db is not None:
            db, self._db = self._db, None
            db.close()
        self._file_lock.release()


def backup_board(source: Path, dest: Path) -> BoardInfo:
    """Copy the blackboard file ``source`` to the new file ``dest`` through SQLite's backup API.

    A copy of the main file alone misses what the WAL holds (every transaction since
    the last checkpoint): the backup reads through SQLite, so it has everything
    committed, and one read transaction makes it one consistent state, even while
    another process writes. Allowed beside the writer; ``dest`` must not exist.
    Returns what the copy holds, checked.
    """
    read_board(source)  # refuses a file that is not a sound board, before copying anything
    if dest.exists() or dest.is_symlink():
        raise BlackboardError(f"{dest}: already exists; a backup never replaces a file")
    if not dest.parent.is_dir():
        raise BlackboardError(f"{dest}: folder {dest.parent} does not exist")
    partial = dest.with_name(f".{dest.name}.{os.getpid()}.new")
    try:
        reader, writer = _connect_read_only(source), sqlite3.connect(partial)
        try:
            reader.backup(writer)
        except sqlite3.Error as error:
            raise BlackboardError(f"{source}: backup to {dest} failed ({error})") from error
        finally:
            writer.close()
            reader.close()
        info, _ = read_board(partial)
        os.link(partial, dest)
    finally:
        for suffix in ("", "-wal", "-shm", "-journal"):
            partial.with_name(partial.name + suffix).unlink(missing_ok=True)
    return BoardInfo(dest, info.schema, info.objects, dest.stat().st_size)


def remove_board(path: Path) -> None:
    """Delete the blackboard file ``path`` and SQLite's files beside it (a fresh start).

    Refused with :class:`~repac_core.errors.BoardInUseError` while a board writes the
    file: deleting it under a running writer would lose everything it writes after.
    """
    if not path.parent.is_dir():
        return
    lock = BoardLock(path)
    try:
        for suffix in ("", "-wal", "-shm", "-journal"):
            path.with_name(path.name + suffix).unlink(missing_ok=True)
    finally:
        lock.release()
