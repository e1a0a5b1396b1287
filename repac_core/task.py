"""The task controller: runs an action plan step by step through the skills.

Thread model. The thread that calls :meth:`TaskController.run` (the robot
controller's worker) *drives* each step's skill cycle by cycle. Commands of the
task (hold, unhold, stop, abort) come from any thread: they are posted to the
task, and the driving thread applies them at the next control cycle. A
:class:`~repac_core.watchdog.Watchdog` thread supervises the run at no cost to the
normal path (it reads one timestamp written per cycle) and acts only on overrun:
it applies a command itself when a cycle runs long, ends a skill that overstays an
acting state's time limit ABORTED, and gives up a driving thread stuck in a
routine that never returns (blocking routines are not allowed).

Every fault ends the task, never the controller: an exception in a routine
(``SystemExit`` included), in a progress callback or in a status observer fails
the task with a report naming the step, the skill, its state and the error. A
``KeyboardInterrupt`` in a routine fails the task too and is then passed on to the
main thread's handling.

Holds are never lost: a hold accepted while the task runs is honoured (the skill
holds in EXECUTE, or the plan pauses before its next step, or after its last
one), and once the last step is complete every command is refused with
:class:`CommandRefused`.
"""

from __future__ import annotations

import _thread
import itertools
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from .context import SkillContext
from .errors import RepacError
from .limits import TimeLimits
from .plan import ActionPlan, Step
from .skill import Skill, describe_error
from .states import RESTING, State
from .watchdog import INF, Watchdog, chain


class TaskStatus(str, Enum):
    QUEUED = "queued"
    RUNNING = "running"
    HELD = "held"
    DONE = "done"
    FAILED = "failed"
    STOPPED = "stopped"

    def __str__(self) -> str:
        return self.value


FINISHED = frozenset({TaskStatus.DONE, TaskStatus.FAILED, TaskStatus.STOPPED})


class CommandRefused(RepacError):
    """A task command came too late (the task is finishing or has finished); nothing changed."""


@dataclass(frozen=True)
class StepFailure:
    """Why a plan ended early: which step, which skill, in which state, what error.

    ``step`` is empty when no step is to blame (a task hook failed, the task was
    cancelled before it started).
    """

    step: str
    skill: str
    state: str
    error: str

    def __str__(self) -> str:
        if not self.step:
            return self.error
        return f"step {self.step!r} (skill {self.skill!r}) ended {self.state}: {self.error}"


@dataclass(frozen=True)
class Progress:
    """Published when a step starts or ends; ``index`` counts from 0."""

    task: int
    index: int
    total: int
    step: str
    skill: str
    status: str  # "started", "done", "failed" or "stopped"


_ids = itertools.count(1)
_ACTIVE_STOPPABLE = frozenset({State.STARTING, State.EXECUTE, State.COMPLETING, State.HOLDING, State.HELD,
                               State.UNHOLDING})


class _Abandoned(Exception):  # noqa: N818 - internal signal, never seen outside this module
    """The watchdog gave up the thread driving this task (a routine never returned)."""


@dataclass(eq=False)
class Task:
    """One plan submitted for execution, and what became of it."""

    plan: ActionPlan
    id: int = field(default_factory=lambda: next(_ids))
    status: TaskStatus = TaskStatus.QUEUED
    current_step: int = -1
    results: dict[str, dict[str, Any]] = field(default_factory=dict)
    failure: StepFailure | None = None
    started: float | None = None
    finished: float | None = None
    record_id: int | None = None  # its row in the execution record (repac_core.record), if one is kept
    first_step: int = 0  # a resumed task (repac_core.resume) starts past the steps done before the crash
    resumes: int | None = None  # ... and names the recorded task it goes on with

    def __post_init__(self) -> None:
        self._done = threading.Event()
        self._lock = threading.Condition()
        self._request: str | None = None  # "hold", "stop" or "abort" waiting for a cycle
        self._reason = ""  # why stop or abort was asked for (a signal, say)
        self._held = False
        self._finishing = False  # past the end of the plan: commands are refused
        self.skill: Skill | None = None
        self.on_status: Callable[[Task, TaskStatus], None] | None = None  # the execution record's
        # supervision (see repac_core.watchdog)
        self._beat = INF  # when the running cycle began; inf while waiting or between steps
        self._driving = False  # the driving thread is in a skill's cycles
        self._steer = False  # ... and the task's commands may be applied to that skill
        self._forced_at: float | None = None
        self._abandoned = False
        self._wake: Callable[[], None] | None = None
        self._interrupt_main = False

    def wait(self, timeout: float | None = None) -> TaskStatus:
        """Block until the task has finished (or ``timeout``); returns its status."""
        self._done.wait(timeout)
        return self.status

    def wait_until(self, *statuses: TaskStatus, timeout: float | None = None) -> TaskStatus:
        """Block until the task's status is one of ``statuses`` or it has finished (or ``timeout``)."""
        with self._lock:
            self._lock.wait_for(lambda: self.status in statuses or self._done.is_set(), timeout)
            return self.status

    # -- commands from any thread; the controller applies them at the next cycle ------
    def hold(self) -> None:
        """Pause: the running skill holds (EXECUTE -> HOLDING -> HELD), or the plan pauses
        before its next step (after its last one, the task is held before it is done)."""
        self._post("hold")

    def unhold(self) -> None:
        with self._lock:
            self._request = None if self._request == "hold" else self._request
            self._held = False
            skill = self.skill
            if skill is not None and skill.state is State.HELD:
                skill.unhold()
            self._lock.notify_all()

    def stop(self, reason: str = "") -> None:
        """End the task in an orderly way (the skill goes STOPPING -> STOPPED); ``reason`` is reported."""
        self._post("stop", reason)

    def abort(self, reason: str = "") -> None:
        """End the task at once (the skill goes ABORTING -> ABORTED)."""
        self._post("abort", reason)

    def _post(self, request: str, reason: str = "") -> None:
        with self._lock:
            if self.status in FINISHED:
                raise CommandRefused(f"task {self.id} has already {self.status}: {request} refused")
            if self._finishing:
                raise CommandRefused(f"task {self.id} is finishing: its last step is complete, "
                                     f"nothing is left to {request}")
            if request == "hold":
                self._held = True
            if self._request not in ("stop", "abort") or request == "abort":
                self._request = request
                self._reason = reason or self._reason
            self._lock.notify_all()
        wake = self._wake
        if wake is not None:
            wake()

    # -- status, from the controller ---------------------------------------------------
    def _set(self, status: TaskStatus) -> None:
        if self.status is not status:
            with self._lock:
                self.status = status
                self._lock.notify_all()
            if self.on_status is not None:
                self.on_status(self, status)

    def _claim(self) -> bool:
        """QUEUED -> RUNNING; False if the task was cancelled meanwhile."""
        with self._lock:
            if self.status is not TaskStatus.QUEUED:
                return False
            self.status, self.started = TaskStatus.RUNNING, time.time()
            self._lock.notify_all()
            return True

    def _end(self, status: TaskStatus, failure: StepFailure | None) -> None:
        with self._lock:
            self.status, self.failure, self.finished = status, failure, time.time()
            self.skill, self._finishing = None, True
            self._lock.notify_all()

    def _release(self) -> None:
        """Let waiters go: the task's outcome is final (hooks included)."""
        with self._lock:
            self._done.set()
            self._lock.notify_all()

    def _cancel(self, reason: str) -> bool:
        """A queued task that will never run; True if it was still queued."""
        with self._lock:
            if self.status is not TaskStatus.QUEUED:
                return False
            self._end(TaskStatus.STOPPED, StepFailure("", "", "QUEUED", f"cancelled before it started ({reason})"))
        self._release()
        return True


class TaskController:
    """Runs plans; ``context`` is what every step's skill gets (robot, services).

    ``limits`` are the acting states' time limits the watchdog enforces (by default
    :data:`repac_core.limits.DEFAULT_LIMITS` and what each skill class declares).
    ``on_abandon(task)`` is called (on the watchdog thread) when the thread running
    ``task`` was given up; the robot controller then goes on with a fresh thread.
    """

    def __init__(self, create: Callable[[str, SkillContext], Skill], context: SkillContext,
                 on_progress: Callable[[Progress], None] | None = None,
                 limits: TimeLimits | None = None) -> None:
        self.create, self.context, self.on_progress = create, context, on_progress
        self.limits = limits or TimeLimits()
        self.watchdog = Watchdog(self.limits, self._apply_late, self._abandon)
        context.observers.append(self.watchdog.observe)
        self.on_abandon: Callable[[Task], None] | None = None
        #: The execution record (:class:`repac_core.record.Recorder`), attached by the application:
        #: told of every step, and offered its batch of events at the end of each cycle that left one.
        self.record: Any = None

    def run(self, task: Task) -> Task:
        """Execute the task's plan to its end on the calling thread."""
        if task.status is TaskStatus.QUEUED:
            task._claim()
        self._execute(task)
        if not task._abandoned:
            task._release()
        if task._interrupt_main:
            _pass_on_interrupt()
        return task

    def _execute(self, task: Task) -> None:
        """Run the plan and set the task's outcome; never raises.

        A KeyboardInterrupt met on the way sets ``task._interrupt_main``: the caller
        passes it on (:func:`_pass_on_interrupt`) once the task is released.
        """
        self.watchdog.watch(task)
        try:
            status, failure = self._run_steps(task)
        except _Abandoned:
            return
        except BaseException as error:  # noqa: BLE001 - a fault ends the task, never the controller
            status, failure = self._escaped(task, error)
        finally:
            self.watchdog.unwatch(task)
        with task._lock:
            if not task._abandoned:
                task._end(status, failure)

    def _escaped(self, task: Task, error: BaseException) -> tuple[TaskStatus, StepFailure]:
        if isinstance(error, KeyboardInterrupt):
            task._interrupt_main = True
        skill = task.skill
        reason = f"controller: {describe_error(error)}"
        if skill is not None and skill.state not in RESTING:
            try:  # brake as a routine error would: abort and drive the abort, briefly
                if skill.state is not State.ABORTING:
                    skill.abort(reason)
                skill.spin(timeout=self.limits.limit(skill, State.ABORTING) or 5.0)
            except BaseException:  # noqa: BLE001, S110 - a second interrupt: give up braking
                pass
            for inner in reversed(list(chain(skill))):
                inner._force_aborted(reason)
        step = task.plan.steps[task.current_step] if 0 <= task.current_step < len(task.plan.steps) else None
        return TaskStatus.FAILED, StepFailure(step.id if step else "", step.skill if step else "",
                                              skill.state.value if skill else "IDLE",
                                              skill.error or reason if skill else reason)

    def _run_steps(self, task: Task) -> tuple[TaskStatus, StepFailure | None]:
        steps = task.plan.steps
        for index in range(task.first_step, len(steps)):
            step = steps[index]
            task.current_step = index
            outcome = self._run_step(task, index, step)
            if outcome is not None:
                return outcome
        if not self._wait_while_held(task, final=True):  # a stop or abort that came as the last step ended
            return self._ended_between(task, steps[-1], "COMPLETE", "after its last step")
        return TaskStatus.DONE, None

    def _ended_between(self, task: Task, step: Step, state: str, when: str) -> tuple[TaskStatus, StepFailure]:
        """A stop (the task ends stopped) or an abort (failed) between two steps."""
        aborted = task._request == "abort"
        what = self._why(task, f"{'aborted' if aborted else 'stopped'} on request {when}")
        return TaskStatus.FAILED if aborted else TaskStatus.STOPPED, StepFailure(step.id, step.skill, state, what)

    def _publish(self, task: Task, index: int, step: Step, status: str) -> str | None:
        """Tell the record and ``on_progress``; returns what went wrong in them, if anything."""
        callback, record = self.on_progress, self.record
        if callback is None and record is None:
            return None
        try:
            if record is not None:  # first: what a progress line announces is already recorded
                record.step(task, index, status)
            if callback is not None:
                callback(Progress(task.id, index, len(task.plan.steps), step.id, step.skill, status))
        except BaseException as error:  # noqa: BLE001 - the task fails, the controller goes on
            if isinstance(error, KeyboardInterrupt):
                task._interrupt_main = True
            return f"progress callback failed on {status!r}: {describe_error(error)}"
        return None

    def _run_step(self, task: Task, index: int, step: Step) -> tuple[TaskStatus, StepFailure] | None:
        """Run one step; None when it is done and the plan goes on, else the task's outcome."""
        if not self._wait_while_held(task):
            return self._ended_between(task, step, "IDLE", "before it started")
        broken = self._publish(task, index, step, "started")
        if broken:
            return self._fail(task, index, step, "IDLE", broken, publish=False)
        try:
            skill = self.create(step.skill, self.context)
            self.limits.of(type(skill), step.skill)  # the watchdog learns which states it must watch
            skill.start(**step.resolve(task.results))
        except Exception as error:  # noqa: BLE001 - a bad step fails the plan, not the controller
            reason = str(error) if isinstance(error, RepacError) else f"{type(error).__name__}: {error}"
            return self._fail(task, index, step, "IDLE", reason)
        task.skill = skill
        final = self._drive(task, skill)
        if final is State.COMPLETE:
            task.results[step.id] = skill.reset()
            self._drive(task, skill, commands=False)
            task.skill = None
            broken = self._publish(task, index, step, "done")
            return self._fail(task, index, step, "COMPLETE", broken, publish=False) if broken else None
        task.skill = None
        if final is State.STOPPED:
            failure = StepFailure(step.id, step.skill, final.value, self._why(task, "stopped on request"))
            broken = self._publish(task, index, step, "stopped")
            return TaskStatus.STOPPED, _with(failure, broken)
        return self._fail(task, index, step, final.value, skill.error or "aborted")

    @staticmethod
    def _why(task: Task, what: str) -> str:
        return f"{what} ({task._reason})" if task._reason else what

    def _fail(self, task: Task, index: int, step: Step, state: str, error: str,
              publish: bool = True) -> tuple[TaskStatus, StepFailure]:
        failure = StepFailure(step.id, step.skill, state, error)
        if publish:
            failure = _with(failure, self._publish(task, index, step, "failed"))
        return TaskStatus.FAILED, failure

    def _wait_while_held(self, task: Task, final: bool = False) -> bool:
        """Between steps (and after the last) a hold pauses the plan; False if stopped meanwhile.

        ``final``: the plan is through; from here on commands are refused.
        """
        with task._lock:
            if task._held:
                task._set(TaskStatus.HELD)
                task._lock.wait_for(lambda: not task._held or task._request in ("stop", "abort"))
            if task._request in ("stop", "abort"):
                return False
            task._request = None
            task._finishing = final
            task._set(TaskStatus.RUNNING)
            return True

    def _drive(self, task: Task, skill: Skill, commands: bool = True) -> State:
        """Step ``skill`` until it rests; ``commands``: apply the task's commands to it."""
        task._driving, task._steer = True, commands  # no lock: the watchdog acts on True only
        try:
            return self._cycles(task, skill, commands)
        finally:
            with task._lock:
                task._beat, task._driving, task._steer = INF, False, False
                if task._abandoned:
                    raise _Abandoned  # noqa: B012 - the watchdog ended the task meanwhile: touch nothing more

    def _cycles(self, task: Task, skill: Skill, commands: bool) -> State:
        step, execute, paced, clock = skill.step, State.EXECUTE, skill.cycle_time > 0, time.monotonic
        record = self.record
        pending, cycle_end = (record.pending, record.cycle_end) if record is not None else ((), None)
        while True:
            task._beat = clock()
            if commands and task._request is not None:
                self._apply_request(task, skill)
            try:
                state = step()
            except BaseException as error:  # noqa: BLE001 - SystemExit from a routine: the skill aborts
                if isinstance(error, KeyboardInterrupt):
                    task._interrupt_main = True
                state = skill.state
            if pending:  # status events waiting: the record writes them when they are due
                cycle_end()  # type: ignore[misc]  # pending is a record's list, so cycle_end is its method
            if state is execute and not paced:  # the hot path: one motion cycle after another
                continue
            if state in RESTING:
                return state
            task._beat = INF
            if state is State.HELD:
                self._while_held(task, skill)
            elif paced:
                time.sleep(skill.cycle_time)

    @staticmethod
    def _while_held(task: Task, skill: Skill) -> None:
        task._set(TaskStatus.HELD)
        with task._lock:
            if not task._held and skill.state is State.HELD:  # unhold came while HOLDING
                skill.unhold()
            task._lock.wait_for(lambda: skill.state is not State.HELD or task._request in ("stop", "abort"),
                                timeout=0.1)
        if skill.state is not State.HELD:
            task._set(TaskStatus.RUNNING)

    @staticmethod
    def _apply_request(task: Task, skill: Skill) -> None:
        """Apply the waiting command if the skill's state takes it; otherwise it waits (between steps)."""
        with task._lock:
            request, state = task._request, skill.state
            if request == "hold" and state is State.EXECUTE:
                skill.hold()
            elif request == "stop" and state in _ACTIVE_STOPPABLE:
                skill.stop()
            elif request == "abort" and state not in RESTING and state is not State.ABORTING:
                skill.abort(TaskController._why(task, "task aborted"))
            else:
                return
            task._request = None

    def _apply_late(self, task: Task) -> None:
        """The watchdog: a command waits while a cycle overruns; apply it from here."""
        with task._lock:
            skill = task.skill
            if task._steer and skill is not None and task._request is not None and task._beat != INF:
                self._apply_request(task, skill)

    def _abandon(self, task: Task) -> None:
        """The watchdog: the driving thread is stuck in a routine; end the task without it."""
        with task._lock:
            skill = task.skill
            if task._abandoned or not task._driving or skill is None:
                return  # the driving thread got out meanwhile
            task._abandoned = True
        skills = list(chain(skill))
        reason = next((inner.error for inner in reversed(skills) if inner.error), "") or "timeout"
        for inner in reversed(skills):  # innermost first: the error that caused it reaches the top
            inner._force_aborted(reason)
        index = task.current_step
        step = task.plan.steps[index]
        error = (f"{skill.error}; the routine did not return, so the thread driving the skill was "
                 "abandoned (blocking routines are not allowed)")
        failure = self._fail(task, index, step, skill.state.value, error)[1]
        task._end(TaskStatus.FAILED, failure)
        self.watchdog.unwatch(task)
        if self.on_abandon is not None:
            self.on_abandon(task)
        else:
            task._release()


def _with(failure: StepFailure, broken: str | None) -> StepFailure:
    if not broken:
        return failure
    return StepFailure(failure.step, failure.skill, failure.state, f"{failure.error}; then the {broken}")


def _pass_on_interrupt() -> None:
    """A KeyboardInterrupt raised on a controller thread goes to the main thread's handling.

    A real SIGINT to the main thread where Python handles SIGINT: unlike
    ``_thread.interrupt_main`` alone it wakes a main thread blocked in a wait (an
    ``Event.wait(60)`` would otherwise notice only when its timeout ends).
    """
    main = threading.main_thread()
    if threading.current_thread() is main:
        raise KeyboardInterrupt
    if hasattr(signal, "pthread_kill") and main.ident is not None and callable(signal.getsignal(signal.SIGINT)):
        signal.pthread_kill(main.ident, signal.SIGINT)
    else:  # SIGINT ignored or left to the system (it would end the process), or no pthreads
        _thread.interrupt_main()
