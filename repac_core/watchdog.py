"""The task controller's watchdog: a thread that costs the normal path nothing and acts on overrun.

The thread driving a task writes one timestamp per control cycle (``task._beat``:
when the running cycle began, ``inf`` while it waits or is between steps), and each
skill records when it entered its state. The watchdog sleeps until the nearest
deadline or until told that something it cares about happened (a command, or a
skill entering a state that has a time limit), and then:

1. **answers commands during an overrun**: a hold, stop or abort posted while a
   cycle has run for more than :data:`COMMAND_GRACE` is applied by the watchdog
   (commands are thread-safe and change the state at once); the routine of the new
   state runs when the driving thread is back;
2. **enforces time limits** (:mod:`repac_core.limits`): a skill in an acting state
   past its limit aborts with a timeout error naming skill, state and limit; one
   past its ABORTING limit is made ABORTED without (the rest of) ``on_aborting``;
3. **abandons a stuck thread**: when a skill was made ABORTED that way and the
   driving thread still has not come back from the cycle it was in, the task ends
   FAILED and the controller goes on with a fresh thread. A Python thread cannot be
   killed: the old one stays blocked in the routine (it is a daemon thread) and,
   should the routine ever return, touches nothing. This is why blocking routines
   are not allowed.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

from .events import StatusEvent
from .limits import TimeLimits
from .states import State

if TYPE_CHECKING:
    from .skill import Skill

#: Seconds a cycle may run before the watchdog applies a waiting command itself.
COMMAND_GRACE = 0.01
INF = float("inf")


def chain(skill: Skill | None) -> Iterator[Skill]:
    """The running skill and, inward, the subordinates it drives right now."""
    depth = 0
    while skill is not None and depth < 64:
        yield skill
        skill, depth = skill.subordinate, depth + 1


class Watchdog:
    """Supervises the task being run; ``apply(task)`` and ``abandon(task)`` are the controller's."""

    def __init__(self, limits: TimeLimits, apply: Callable[[Any], None], abandon: Callable[[Any], None],
                 grace: float = COMMAND_GRACE) -> None:
        self.limits, self._apply, self._abandon, self.grace = limits, apply, abandon, grace
        self._cond = threading.Condition(threading.Lock())  # a leaf lock: nothing is taken while holding it
        self._task: Any = None
        self._dirty = False
        self._closed = False
        self._thread: threading.Thread | None = None

    # -- from the driving thread and command threads -------------------------------
    def watch(self, task: Any) -> None:
        """Supervise ``task`` from now on (one task at a time)."""
        task._wake = self.poke
        with self._cond:
            self._task, self._dirty, self._closed = task, True, False
            if self._thread is None or not self._thread.is_alive():
                self._thread = threading.Thread(target=self._main, name="repac-watchdog", daemon=True)
                self._thread.start()
            self._cond.notify()

    def unwatch(self, task: Any) -> None:
        with self._cond:
            if self._task is task:
                self._task, self._dirty = None, True
                self._cond.notify()

    def close(self) -> None:
        """End the watchdog thread (a later :meth:`watch` starts a new one)."""
        with self._cond:
            self._closed, self._dirty, self._thread = True, True, None
            self._cond.notify()

    def poke(self) -> None:
        """Look again now (a command was posted)."""
        with self._cond:
            self._dirty = True
            self._cond.notify()

    def observe(self, event: StatusEvent) -> None:
        """A status observer: entering a state that has a limit somewhere moves a deadline."""
        if event.to_state in self.limits.states and self._task is not None:
            self.poke()

    # -- the watchdog thread ---------------------------------------------------------
    def _main(self) -> None:
        timeout: float | None = None
        while True:
            with self._cond:
                if not self._dirty:
                    self._cond.wait(timeout)
                self._dirty = False
                if self._closed:
                    return
                task = self._task
            try:
                timeout = self._check(task) if task is not None else None
            except Exception:  # noqa: BLE001 - a bug here must not end the supervision
                timeout = 0.1

    def _check(self, task: Any) -> float | None:
        """Act on what is overdue; returns the seconds until the next deadline, or None."""
        now = time.monotonic()
        waits: list[float] = []
        beat = task._beat
        if task._request is not None and beat != INF:
            if now - beat >= self.grace:
                self._apply(task)
            else:
                waits.append(beat + self.grace - now)
        forced = task._forced_at
        if forced is not None:
            if beat < forced:  # the driving thread has not begun a cycle since: it is stuck
                if now - forced >= self.grace:
                    self._abandon(task)
                    return None
                waits.append(forced + self.grace - now)
            else:
                task._forced_at = None
        for skill in chain(task.skill):
            state, since = skill._state, skill._since
            limit = self.limits.limit(skill, state)
            if limit is None:
                continue
            left = since + limit - now
            if left > 0:
                waits.append(left)
            elif skill._expire(state, since, f"timeout: skill {skill.name!r} stayed in {state} longer "
                                             f"than its limit of {limit:g} s"):
                if state is State.ABORTING:
                    task._forced_at = time.monotonic()
                waits.append(0.0)
        return max(0.0, min(waits)) if waits else None
