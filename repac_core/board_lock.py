"""One writer per blackboard file: an OS lock on a sidecar ``<file>.lock``.

Two processes writing one SQLite file each keep their own copy of the objects in
memory and overwrite each other's updates without a word. So the board that
writes a file holds an exclusive ``flock`` on ``<file>.lock`` for as long as it is
open, with its pid written inside for the error message of the next comer. The
OS releases the lock when the process ends, however it ends (``kill -9``
included), so a lock is never stale; the ``.lock`` file itself stays (removing it
would let a third process lock a new file while the second still holds the old
one). Readers (``Blackboard.load``, ``repac board check``/``backup``) take no
lock: SQLite's WAL lets them read while the writer writes. POSIX only.
"""

from __future__ import annotations

import fcntl
import os
import time
from pathlib import Path

from .errors import BlackboardError, BoardInUseError


def lock_path(board: Path) -> Path:
    """The sidecar lock file of the blackboard file ``board``."""
    return board.with_name(board.name + ".lock")


class BoardLock:
    """An exclusive, non-blocking lock on one blackboard file, held until :meth:`release`."""

    def __init__(self, board: Path) -> None:
        self.board, self.path = board, lock_path(board)
        self._fd: int | None = None
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as error:
            raise BlackboardError(f"{board}: cannot make its lock file {self.path.name} ({error.strerror}); "
                                  f"a blackboard is written only where its lock can be") from error
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _pid_in(fd)
            os.close(fd)
            raise BoardInUseError(board, holder) from None
        except BaseException:
            os.close(fd)
            raise
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd

    def release(self) -> None:
        """Give the file up (the lock file stays, empty of meaning until the next lock)."""
        if self._fd is not None:
            fd, self._fd = self._fd, None
            try:
                os.ftruncate(fd, 0)  # still locked: the next comer never reads a pid that let go
            finally:
                os.close(fd)  # closing the descriptor releases the flock

    __del__ = release  # a board dropped without close() does not keep its file for ever


def holder(board: Path) -> int | None:
    """The pid of the process writing ``board`` now (0 if its pid is not written yet), None if nobody."""
    path = lock_path(board)
    if not path.exists():
        return None
    fd = os.open(path, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _pid_in(fd) or 0
        return None
    finally:
        os.close(fd)


def _pid_in(fd: int) -> int | None:
    """The live holder's pid in the lock file, waiting a moment for one that has just locked.

    Between its ``flock`` and its ``write`` a new holder's file is empty, or names a
    killed one (a clean release empties it); so a missing or dead pid is read again.
    """
    for _ in range(50):
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        if text.isdigit() and _alive(int(text)):
            return int(text)
        time.sleep(0.01)
    return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
