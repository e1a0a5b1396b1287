"""The skill base: framework-owned state handling around developer routines.

A skill's commands (:meth:`Skill.start`, :meth:`Skill.hold`, ...) may be called
from any thread; each is checked against the state table and, if allowed,
changes the state at once. The routines of acting states run on the thread that
*drives* the skill with :meth:`Skill.step` or :meth:`Skill.spin`, one control
cycle at a time, so a hold, stop or abort takes effect at the next cycle.

Developers fill in the ``on_<state>`` routines. Each is called once per control
cycle while the skill is in that state and returns ``True`` (or ``None``) when
the state's work is done, ``False`` to be called again at the next cycle.

Blocking routines are not allowed: a routine does one cycle of work and returns
(wait by returning ``False``, not by sleeping). The task controller's watchdog
answers commands while a routine overruns and ends a skill that stays in an
acting state past its time limit (:attr:`Skill.time_limits`) ABORTED, but a
Python thread cannot be killed: a routine that never returns keeps its thread.
"""

from __future__ import annotations

import os
import threading
import time
import traceback
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

from .context import SkillContext
from .description import SkillDescription
from .errors import DescriptionError, RepacError, SkillFailed, TransitionError
from .events import Observer, StatusEvent
from .limits import Limits, check_limits
from .robot import Motion, Robot
from .states import RESTING, ROUTINE_DONE, Command, State, next_state
from .values import check_value

_EXECUTE = State.EXECUTE
"""The control loop's state, looked up once: reading an Enum member off its class costs a Python-level
lookup on every cycle (Python 3.11)."""

_ROUTINES = {
    State.STARTING: "on_starting",
    State.EXECUTE: "on_execute",
    State.COMPLETING: "on_completing",
    State.RESETTING: "on_resetting",
    State.HOLDING: "on_holding",
    State.UNHOLDING: "on_unholding",
    State.STOPPING: "on_stopping",
    State.ABORTING: "on_aborting",
    State.CLEARING: "on_clearing",
}


class Skill:
    """Base of every skill. Subclass :class:`PrimitiveSkill` or :class:`CompositeSkill`."""

    #: The skill's self-description; every concrete skill class sets it.
    description: ClassVar[SkillDescription]
    #: Seconds between control cycles while acting; 0 runs cycles back to back.
    cycle_time: ClassVar[float] = 0.0
    #: Longest time, in seconds, the skill may stay in each acting state at a stretch
    #: (``{"EXECUTE": 30.0}``; None: no limit). The configuration's ``[watchdog]`` table
    #: may override it; :mod:`repac_core.limits` says how limits combine.
    time_limits: ClassVar[Mapping[str, float | None]] = {}
    _time_limits: ClassVar[Limits] = {}
    #: Groups of optional parameters of which a step must give exactly one
    #: (``(("pose", "offset"),)``): checked when a plan is loaded or checked
    #: (:mod:`repac_core.plan_check`), with no robot, before anything runs.
    exactly_one_of: ClassVar[tuple[tuple[str, ...], ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "time_limits" in cls.__dict__:  # checked once, where it is declared
            description = cls.__dict__.get("description")
            name = getattr(description, "name", cls.__name__)
            try:
                cls._time_limits = check_limits(cls.time_limits)
            except ValueError as error:
                raise DescriptionError(name, "time_limits", str(error)) from None

    def __init__(self, context: SkillContext | None = None, name: str | None = None) -> None:
        self.context = context or SkillContext()
        self.name = name or self.description.name
        self.parameters: dict[str, Any] = {}
        self.results: dict[str, Any] = {}
        self.error: str | None = None
        #: Object parameters read from the blackboard at STARTING, by object name.
        self.objects: dict[str, dict[str, Any]] = {}
        #: Object results to write back at COMPLETING, by object name.
        self.object_results: dict[str, dict[str, Any]] = {}
        self._prepared = False
        self._state = State.IDLE
        self._since = time.monotonic()  # when the current state was entered (the watchdog reads it)
        self._lock = threading.Condition(threading.RLock())
        self._drive = threading.Lock()
        self._observers: list[Observer] = list(self.context.observers)

    @property
    def blackboard(self) -> Any:
        """The configured blackboard (stage 2 and 3); a clear error when there is none."""
        binding = self.context.services.get("blackboard")
        if binding is None:
            raise RepacError(f"skill {self.name!r} needs a blackboard: configure expansion stage 2 or higher")
        return binding.board

    # -- observing -------------------------------------------------------------
    @property
    def state(self) -> State:
        return self._state

    @property
    def subordinate(self) -> Skill | None:
        """The skill this one drives right now (a composite's running child), if any."""
        return None

    def subscribe(self, observer: Observer) -> Callable[[], None]:
        """Call ``observer`` on every state change; returns an unsubscribe function."""
        self._observers.append(observer)
        return lambda: self._observers.remove(observer)

    def _move(self, target: State, detail: str = "") -> None:
        """Change state and publish the event (caller holds the lock).

        An observer that raises (a ``repac_skill_status`` hook, say) does not stop the
        others; the skill then aborts with the error, which so reaches the task's report.
        """
        event = StatusEvent(self.name, self._state, target, time.time(), detail, self.error)
        self._state, self._since = target, time.monotonic()
        failed: tuple[Observer, BaseException] | None = None
        for observer in self._observers:
            try:
                observer(event)
            except Exception as error:  # noqa: BLE001 - one broken observer must not break the skill's states
                failed = failed or (observer, error)
        self._lock.notify_all()
        if failed is not None:
            self._observer_failed(event, *failed)

    def _observer_failed(self, event: StatusEvent, observer: Observer, error: BaseException) -> None:
        name = getattr(observer, "__qualname__", None) or type(observer).__name__
        message = f"status observer {name} failed on '{event}': {describe_error(error)}"
        if self._state in (State.ABORTING, State.ABORTED):
            self.error = self.error or message
        else:
            self.error = message
            self._move(State.ABORTING, "a status observer failed")

    def _expire(self, state: State, since: float, reason: str) -> bool:
        """The watchdog: ``state``, entered at ``since``, lasted too long. ABORTING is ended at
        once (ABORTED), any other state aborts; False if the skill has moved on meanwhile."""
        with self._lock:
            if self._state is not state or self._since != since:
                return False
            if state is State.ABORTING:
                self._force_aborted(reason)
            else:
                self.error = reason
                self._move(State.ABORTING, "time limit")
            return True

    def _force_aborted(self, reason: str) -> None:
        """ABORTED without running (the rest of) ``on_aborting``: the watchdog's last resort."""
        with self._lock:
            if self._state in RESTING:
                return
            self.error = f"{self.error}; {reason}" if self.error and reason not in self.error else reason
            if self._state is not State.ABORTING:
                self._move(State.ABORTING, "time limit")
            if self._state is State.ABORTING:
                self._move(State.ABORTED, "time limit: routine did not finish")

    # -- commands ----------------------------------------------------------------
    def _command(self, command: Command, detail: str = "") -> None:
        with self._lock:
            target = next_state(self._state, command)
            if target is None:
                raise TransitionError(self.name, self._state.value, command.value)
            self._move(target, detail or command.value)

    def start(self, **parameters: Any) -> None:
        """IDLE -> STARTING with checked parameters; on bad ones the skill stays IDLE."""
        with self._lock:
            if self._state is not State.IDLE:
                raise TransitionError(self.name, self._state.value, Command.START.value)
            self.parameters = self.description.bind(parameters)
            self.results, self.error, self._prepared = {}, None, False
            self._move(State.STARTING, "start")

    def hold(self) -> None:
        """EXECUTE -> HOLDING -> HELD."""
        self._command(Command.HOLD)

    def unhold(self) -> None:
        """HELD -> UNHOLDING -> EXECUTE, continuing the same work."""
        self._command(Command.UNHOLD)

    def stop(self) -> None:
        """Bring the skill to STOPPED in an orderly way."""
        self._command(Command.STOP)

    def abort(self, reason: str = "") -> None:
        """Bring the skill to ABORTED at once."""
        with self._lock:
            if reason and next_state(self._state, Command.ABORT) is not None:
                self.error = reason
            self._command(Command.ABORT, reason)

    def clear(self) -> None:
        """ABORTED -> CLEARING -> STOPPED."""
        self._command(Command.CLEAR)

    def reset(self) -> dict[str, Any]:
        """COMPLETE or STOPPED -> RESETTING -> IDLE; returns the results."""
        with self._lock:
            results = dict(self.results) if self._state is State.COMPLETE else {}
            self._command(Command.RESET)
            return results

    # -- driving -----------------------------------------------------------------
    def step(self) -> State:
        """Run one control cycle of the current acting state; returns the new state."""
        with self._drive:
            state = self._state
            try:
                if state is _EXECUTE:  # the control loop's case: one cycle of the work, nothing else
                    done = self.on_execute()
                else:
                    name = _ROUTINES.get(state)
                    if name is None:
                        return state
                    if state is State.STARTING and not self._prepared:
                        self._prepare()
                    done = getattr(self, name)()
                    if done is not False and state is State.COMPLETING:
                        self._check_results()
                        for participant in reversed(self.context.participants):
                            participant.completing(self)
            except Exception as error:  # a routine failed: the table says abort
                self._fail(state, error)
                return self._state
            except BaseException as error:  # SystemExit, KeyboardInterrupt: abort, and let it go on up
                self._fail(state, error)
                raise
            if done is not False:
                with self._lock:
                    if self._state is state:  # a command may have moved us meanwhile
                        self._move(ROUTINE_DONE[state])
            return self._state

    def _fail(self, state: State, error: BaseException) -> None:
        with self._lock:
            self.error = f"{type(error).__name__}: {error}" if not isinstance(error, RepacError) else str(error)
            if state is State.ABORTING:
                if self._state is State.ABORTING:
                    self._move(State.ABORTED, "error while aborting")
            elif self._state not in (State.ABORTING, State.ABORTED):
                self._move(State.ABORTING, f"error in {_ROUTINES[state]}")

    def spin(self, timeout: float | None = None) -> State:
        """Drive the skill until it rests in IDLE, COMPLETE, STOPPED or ABORTED.

        While HELD it waits for unhold, stop or abort from another thread. Returns
        the state reached, or the current one once ``timeout`` seconds have passed.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            state = self.step()
            if state in RESTING:
                return state
            remaining = None if deadline is None else deadline - time.monotonic()
            if remaining is not None and remaining <= 0:
                return state
            if state is State.HELD:
                with self._lock:
                    if self._state is State.HELD:
                        self._lock.wait(remaining)
            elif self.cycle_time > 0:
                with self._lock:
                    self._lock.wait(self.cycle_time if remaining is None else min(remaining, self.cycle_time))

    def run(self, **parameters: Any) -> dict[str, Any]:
        """Start, drive to the end and reset; returns the results.

        Raises :class:`SkillFailed` if the skill ends STOPPED or ABORTED (the skill
        is left in that state for inspection).
        """
        self.start(**parameters)
        final = self.spin()
        if final is not State.COMPLETE:
            raise SkillFailed(self.name, final.value, self.error)
        results = self.reset()
        self.spin()
        return results

    def _prepare(self) -> None:
        """First STARTING cycle: let the blackboard and KB read or check what they need."""
        self._prepared = True
        participants = self.context.participants
        if self.description.objects and not participants:
            names = ", ".join(o.name for o in self.description.objects)
            raise RepacError(f"skill {self.name!r} acts on objects ({names}) and needs a blackboard: "
                             "configure expansion stage 2 or higher")
        for participant in participants:
            participant.starting(self)

    def _check_results(self) -> None:
        for result in self.description.results:
            if result.name not in self.results:
                if result.required:
                    raise RepacError(f"result {result.name!r} was not set")
                self.results[result.name] = result.default
            elif self.results[result.name] is not None:
                try:
                    self.results[result.name] = check_value(result.type, self.results[result.name])
                except ValueError as error:
                    raise RepacError(f"result {result.name!r}: {error}") from error

    # -- routines developers fill in -----------------------------------------------
    def on_starting(self) -> bool | None:
        """STARTING: prepare the work from ``self.parameters`` (check, plan, look up)."""

    def on_execute(self) -> bool | None:
        """EXECUTE: one control cycle of the work; return False while not finished."""

    def on_completing(self) -> bool | None:
        """COMPLETING: finish up and put what the skill returns into ``self.results``."""

    def on_resetting(self) -> bool | None:
        """RESETTING: make the skill ready for the next start."""

    def on_holding(self) -> bool | None:
        """HOLDING: bring the work to a safe pause; return False while not paused yet."""

    def on_unholding(self) -> bool | None:
        """UNHOLDING: prepare to continue the paused work in EXECUTE."""

    def on_stopping(self) -> bool | None:
        """STOPPING: end the work in an orderly way; return False while not finished."""

    def on_aborting(self) -> bool | None:
        """ABORTING: end the work at once (``self.error`` says why, if an error did it)."""

    def on_clearing(self) -> bool | None:
        """CLEARING: after an abort, make the skill safe to reset."""

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} {self._state}>"


class PrimitiveSkill(Skill):
    """A skill that talks to the robot directly through the robot interface.

    Most primitive skills only implement :meth:`plan_motion`: the base steps the
    motion in EXECUTE, brakes it while HOLDING or STOPPING, continues it after
    unhold, and stops stepping it at once on abort.
    """

    motion: Motion | None = None

    @property
    def robot(self) -> Robot:
        if self.context.robot is None:
            raise RepacError(f"skill {self.name!r} needs a robot, and none is configured")
        return self.context.robot

    def plan_motion(self) -> Motion | None:
        """Called in STARTING: return the motion EXECUTE steps, or None for none."""
        return None

    def on_starting(self) -> bool | None:
        self.motion = self.plan_motion()
        return True

    def on_execute(self) -> bool | None:
        if self.motion is None:
            return True
        done = self.motion.step()
        if done and self.motion.error:
            raise RepacError(f"{self.name}: {self.motion.error}")
        return done

    def on_holding(self) -> bool | None:
        return self.motion is None or self.motion.decelerate()

    on_stopping = on_holding

    def on_resetting(self) -> bool | None:
        self.motion = None
        return True

    on_clearing = on_resetting


def describe_error(error: BaseException) -> str:
    """``Type: message (in function, file:line)``: the innermost frame names the code that raised."""
    text = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
    frames = traceback.extract_tb(error.__traceback__)
    if frames:
        frame = frames[-1]
        text += f" (in {frame.name}, {os.path.basename(frame.filename)}:{frame.lineno})"
    return text
