"""Ctrl-C and SIGTERM stop the robot through the state table: :class:`StopOnSignals`.

::

    with StopOnSignals("repac run") as guard:
        task = app.run(plan)          # SIGINT: the running skill goes STOPPING -> STOPPED
    return guard.exit_code(0 if task.status is TaskStatus.DONE else 1)   # 130 after SIGINT, 143 after SIGTERM

While the block runs, the first SIGINT or SIGTERM stops the running task of every
robot controller of the process (the skill goes STOPPING -> STOPPED, the task
ends "stopped", its report names the signal), cancels their queued tasks and
makes them refuse new ones (:class:`Interrupted`) until the block ends; it then finishes as
usual and :meth:`StopOnSignals.exit_code` gives 128 + the signal's number. A
second signal aborts the running task (ABORTING -> ABORTED); a third raises
``KeyboardInterrupt``, for when even the abort does not end. Handlers can only be
set on the main thread: elsewhere the guard does nothing.
"""

from __future__ import annotations

import os
import signal
import threading
import weakref
from types import FrameType
from typing import Any

from .errors import RepacError
from .task import FINISHED

#: The signals the guard handles.
SIGNALS = (signal.SIGINT, signal.SIGTERM)
_controllers: weakref.WeakSet[Any] = weakref.WeakSet()


class Interrupted(RepacError):
    """No new task starts: a signal interrupted the run. ``exit_code`` is 128 + its number."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.signal_name = signal.Signals(signum).name
        self.exit_code = 128 + signum
        super().__init__(f"interrupted by {self.signal_name}: no new task is started")


def track(controller: Any) -> None:
    """Robot controllers register here; a signal reaches every one alive (``controller.interrupt``)."""
    _controllers.add(controller)


class StopOnSignals:
    """Context manager: SIGINT and SIGTERM stop the running tasks (see the module's docstring).

    ``name`` starts the lines printed to stderr when a signal arrives.
    """

    def __init__(self, name: str = "repac") -> None:
        self.name = name
        #: The first signal received (its number), or None.
        self.signal: int | None = None
        self.count = 0
        self._previous: dict[int, Any] = {}
        self._told: list[Any] = []

    def __enter__(self) -> StopOnSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()
        for controller in self._told:  # the interrupted run is over: controllers that live on accept tasks
            controller.resume()
        self._told.clear()

    def exit_code(self, code: int) -> int:
        """``code``, or 128 + the signal's number once a signal was received."""
        return code if self.signal is None else 128 + self.signal

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.count += 1
        if self.signal is None:
            self.signal = signum
        name = signal.Signals(signum).name
        if self.count > 2:
            self._say(f"{name} again: giving up")
            raise KeyboardInterrupt
        abort = self.count == 2
        controllers = list(_controllers)
        self._told += [c for c in controllers if c not in self._told]
        # Said before the robot is told, so this line comes before the task's "stopped" line.
        if any(_busy(c) for c in controllers):
            what, hint = ("aborting", "") if abort else ("stopping", "; again to abort")
            self._say(f"{name}: {what} the running task{hint}")
        else:
            self._say(f"{name}: no task running; none will start")
        for controller in controllers:
            controller.interrupt(self.signal, abort=abort)

    def _say(self, text: str) -> None:
        try:  # os.write: a handler may run while the main thread is inside print()
            os.write(2, f"{self.name}: {text}\n".encode())
        except OSError:
            pass


def _busy(controller: Any) -> bool:
    """Whether ``controller`` has a current task that has not finished (what ``interrupt`` stops)."""
    task = getattr(controller, "current", None)
    return task is not None and task.status not in FINISHED

