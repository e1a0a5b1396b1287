"""SQLite persistence of the blackboard: one row per object, one transaction per commit.

SQLite's journal makes each transaction atomic on disk: a process killed in the
middle of a write (``kill -9``) leaves the file as it was before that transaction.
"""

from __future__ import annotations

import json
import sqlite3
import threading
from pathlib import Path
from typing import Any

from .blackboard import Change, WorldObject, _encode, _make
from .errors import BlackboardError

SCHEMA_VERSION = "1"
_INSERT = "INSERT INTO objects (id, type, parameters, seq) VALUES (?, ?, ?, ?)"
_SCHEMA = """
CREATE TABLE IF NOT EXISTS repac_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS objects (
    id TEXT PRIMARY KEY,
    type TEXT NOT NULL,
    parameters TEXT NOT NULL,
    seq INTEGER NOT NULL
);
"""


class SqliteStore:
    """A blackboard file. Opening checks that it is one (or makes a new one)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._lock = threading.Lock()
        try:
            if path.parent and not path.parent.exists():
                raise BlackboardError(f"{path}: folder {path.parent} does not exist")
            self._db = sqlite3.connect(path, isolation_level=None, check_same_thread=False)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._check_schema()
        except sqlite3.DatabaseError as error:
            raise BlackboardError(f"{path}: not a repac blackboard file ({error})") from error
        self._seq = self._db.execute("SELECT COALESCE(MAX(seq), 0) FROM objects").fetchone()[0]

    def _check_schema(self) -> None:
        tables = {row[0] for row in self._db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if tables and "repac_meta" not in tables:
            raise BlackboardError(f"{self.path}: an SQLite file, but not a repac blackboard "
                                  f"(tables: {', '.join(sorted(tables))})")
        self._db.executescript(_SCHEMA)
        row = self._db.execute("SELECT value FROM repac_meta WHERE key='schema'").fetchone()
        if row is None:
            self._db.execute("INSERT INTO repac_meta VALUES ('schema', ?)", (SCHEMA_VERSION,))
        elif row[0] != SCHEMA_VERSION:
            raise BlackboardError(f"{self.path}: blackboard schema {row[0]}, this repac reads {SCHEMA_VERSION}")

    def read(self) -> list[WorldObject]:
        try:
            rows = self._db.execute("SELECT id, type, parameters FROM objects ORDER BY seq").fetchall()
            return [_make(i, t, json.loads(p)) for i, t, p in rows]
        except (sqlite3.DatabaseError, ValueError) as error:
            raise BlackboardError(f"{self.path}: cannot read the blackboard ({error})") from error

    def _row(self, obj: WorldObject, encoded: str = "") -> tuple[Any, ...]:
        self._seq += 1
        return obj.id, obj.type, encoded or _encode(obj._values), self._seq

    def write(self, changes: list[Change]) -> None:
        """Apply one transaction's changes in one SQLite transaction."""
        db = self._db
        with self._lock:
            try:
                db.execute("BEGIN IMMEDIATE")
                for change in changes:
                    if change.after is None:
                        db.execute("DELETE FROM objects WHERE id = ?", (change.id,))
                    elif change.before is None:
                        db.execute(_INSERT, self._row(change.after, change.encoded))
                    else:
                        db.execute("UPDATE objects SET parameters = ? WHERE id = ?", (change.encoded, change.id))
                db.execute("COMMIT")
            except sqlite3.Error as error:
                self._db.execute("ROLLBACK") if self._db.in_transaction else None
                raise BlackboardError(f"{self.path}: write failed, nothing changed ({error})") from error

    def replace(self, objects: list[WorldObject]) -> None:
        """Make the file hold exactly ``objects``, in one transaction."""
        with self._lock:
            try:
                self._db.execute("BEGIN IMMEDIATE")
                self._db.execute("DELETE FROM objects")
                self._seq = 0
                self._db.executemany(_INSERT, [self._row(obj) for obj in objects])
                self._db.execute("COMMIT")
            except sqlite3.Error as error:
                self._db.execute("ROLLBACK") if self._db.in_transaction else None
                raise BlackboardError(f"{self.path}: save failed, the file is unchanged ({error})") from error
            finally:
                self.close()

    def close(self) -> None:
        self._db.close()
