"""Widget updates from other threads, applied on the kernel's own thread.

The robot controller runs tasks on a worker thread; skill status events,
progress and blackboard changes arrive there. Setting widget traits from that
thread races with the kernel's own message handling, so every update goes
through a :class:`UiDispatcher`: it is keyed and coalesced (only the latest
update per key is applied: a thousand control cycles make one redraw), and
applied on the thread that created the dispatcher, through that thread's
running asyncio loop (``loop.call_soon_threadsafe``), at most every
``interval`` seconds. Outside a running loop (plain Python, tests) updates
are applied at once under a lock.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from typing import Any


class UiDispatcher:
    def __init__(self, interval: float = 0.05) -> None:
        try:
            self.loop: asyncio.AbstractEventLoop | None = asyncio.get_running_loop()
        except RuntimeError:
            self.loop = None
        self.thread = threading.get_ident()
        self.interval = interval
        self._pending: dict[Any, Callable[[], None]] = {}
        self._lock = threading.Lock()
        self._apply_lock = threading.RLock()
        self._scheduled = False
        self.errors: list[str] = []

    def call(self, key: Any, fn: Callable[[], None]) -> None:
        """Run ``fn`` on the UI thread soon; a later call with the same key replaces it."""
        if self.loop is None or self.loop.is_closed():
            self._run(fn)
            return
        if threading.get_ident() == self.thread:
            with self._lock:
                self._pending.pop(key, None)
            self._run(fn)
            return
        with self._lock:
            self._pending[key] = fn
            if self._scheduled:
                return
            self._scheduled = True
        try:
            self.loop.call_soon_threadsafe(self.loop.call_later, self.interval, self.flush)
        except RuntimeError:  # the loop has closed meanwhile
            self.flush()

    def flush(self) -> None:
        """Apply every pending update now (on the calling thread)."""
        with self._lock:
            pending, self._pending, self._scheduled = list(self._pending.values()), {}, False
        for fn in pending:
            self._run(fn)

    def _run(self, fn: Callable[[], None]) -> None:
        with self._apply_lock:
            try:
                fn()
            except Exception as error:  # noqa: BLE001 - a broken redraw must not kill the robot's thread
                self.errors.append(f"{type(error).__name__}: {error}")
