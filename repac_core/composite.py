"""Composite skills: structured flows of subordinate skills.

A composite drives its children one control cycle at a time from its own
EXECUTE cycles, so a hold, stop or abort of the composite reaches the running
child at the next cycle. The flow is either a :class:`StateMachine` (states call
children, transitions follow their outcomes), a Python script using
:meth:`CompositeSkill.call`, or both (a state machine whose states may be scripts).
Plugins can add further styles by subclassing :class:`Flow` and registering it
through the ``repac_register_flow_styles`` hook.
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from .errors import RepacError, SkillFailed
from .skill import Skill
from .states import RESTING, State

DONE = "DONE"
"""Transition target that ends the flow successfully."""
FAIL = "FAIL"
"""Transition target that fails the composite (it aborts)."""
OUTCOMES = ("succeeded", "failed", "stopped")


class SkillInterrupted(RepacError):
    """Raised inside a script when its composite is stopped or aborted."""


@dataclass(frozen=True)
class Arg:
    """A child parameter taken from the composite's own parameter ``name``."""

    name: str


@dataclass(frozen=True)
class Result:
    """A child parameter taken from the results of an earlier flow state."""

    state: str
    name: str


# -- running one child ---------------------------------------------------------
class ChildCall:
    """One run of a subordinate skill, advanced by its parent's control cycles."""

    def __init__(self, parent: Skill, skill_name: str, parameters: dict[str, Any]) -> None:
        self.skill = parent.context.create(skill_name)
        self.skill.start(**parameters)
        self.outcome: str | None = None
        self.results: dict[str, Any] = {}

    def cycle(self) -> bool:
        """Advance the child one cycle; True once it is back to rest with an outcome."""
        child = self.skill
        state = child.step()
        if state is State.COMPLETE:
            self.results = child.reset()
        elif state is State.IDLE and self.outcome is None:
            self.outcome = "succeeded"
        elif state is State.ABORTED:
            self.outcome = "failed"
        elif state is State.STOPPED:
            self.outcome = "stopped"
        return self.outcome is not None

    @property
    def error(self) -> str | None:
        return self.skill.error


def forward(child: Skill | None, state: State) -> bool:
    """Pass the composite's hold/unhold/stop/abort on to ``child``; True once it followed."""
    if child is None or child.state in RESTING:
        return True
    if state is State.HOLDING:
        if child.state is State.EXECUTE:
            child.hold()
        return child.step() in (State.HELD, *RESTING)
    if state is State.UNHOLDING:
        if child.state is State.HELD:
            child.unhold()
        return child.step() not in (State.HELD, State.UNHOLDING)
    if state is State.STOPPING:
        if child.state not in (State.STOPPING, State.ABORTING):
            child.stop()
    elif state is State.ABORTING and child.state is not State.ABORTING:
        child.abort("parent aborted")
    return child.step() in RESTING


# -- flows -----------------------------------------------------------------------
class FlowRun(ABC):
    """One execution of a flow inside one composite run."""

    @abstractmethod
    def cycle(self) -> bool:
        """One control cycle of EXECUTE; True once the flow has finished."""

    @property
    @abstractmethod
    def child(self) -> Skill | None:
        """The subordinate skill running now, if any (commands are forwarded to it)."""

    def cancel(self) -> None:
        """The composite is stopping or aborting: end what the flow is doing."""

    @property
    def results(self) -> dict[str, Any]:
        """What the flow hands to the composite's results when it finishes."""
        return {}


class Flow(ABC):
    """A way to compose subordinate skills; declared on a composite skill class."""

    #: Name under which the style is registered (``repac_register_flow_styles``).
    style: ClassVar[str] = ""

    @abstractmethod
    def begin(self, skill: CompositeSkill) -> FlowRun:
        """Start one execution for ``skill`` (called at the first EXECUTE cycle)."""

    def children(self) -> set[str]:
        """Names of the subordinate skills the flow calls (checked at registration)."""
        return set()

    def validate(self, skill: type[CompositeSkill]) -> None:
        """Raise ``ValueError`` if the flow does not fit the skill's description."""

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any]) -> Flow:
        """Build the flow from data, for composites declared as ``{"style": ...}``."""
        raise ValueError(f"flow style {cls.style!r} cannot be built from data")


@dataclass(frozen=True)
class Call:
    """A state-machine state that runs subordinate skill ``skill``.

    ``parameters`` maps the child's parameter names onto :class:`Arg` (a composite
    parameter), :class:`Result` (an earlier state's result) or a constant: this is
    the remapping that lets one primitive be used twice with different names.
    ``then`` is the next state on success, or a mapping from outcome
    (``succeeded``, ``failed``, ``stopped``) to state; unmapped failures fail the
    composite.
    """

    skill: str
    parameters: Mapping[str, Any] = field(default_factory=dict)
    then: str | Mapping[str, str] = DONE


@dataclass(frozen=True)
class Script:
    """A state-machine state that runs a Python function ``fn(skill) -> results``.

    Inside it, ``skill.call(name, **parameters)`` runs subordinate skills.
    """

    fn: Callable[[Any], Mapping[str, Any] | None]
    then: str | Mapping[str, str] = DONE
    uses: tuple[str, ...] = ()  # the skills fn calls, checked at registration


def _targets(then: str | Mapping[str, str]) -> dict[str, str]:
    return {"succeeded": then} if isinstance(then, str) else dict(then)


class StateMachine(Flow):
    """States that call skills or scripts; transitions follow their outcomes."""

    style = "state_machine"

    def __init__(self, initial: str, states: Mapping[str, Call | Script],
                 results: Mapping[str, Result] | None = None) -> None:
        self.initial, self.states, self.result_map = initial, dict(states), dict(results or {})

    def begin(self, skill: CompositeSkill) -> FlowRun:
        return _StateMachineRun(self, skill)

    def children(self) -> set[str]:
        return {name for s in self.states.values() for name in ((s.skill,) if isinstance(s, Call) else s.uses)}

    def validate(self, skill: type[CompositeSkill]) -> None:
        names = set(self.states)
        if self.initial not in names:
            raise ValueError(f"initial state {self.initial!r} is not a state")
        params = {p.name for p in skill.description.all_parameters}
        for state_name, state in self.states.items():
            for outcome, target in _targets(state.then).items():
                if outcome not in OUTCOMES:
                    raise ValueError(f"state {state_name!r}: unknown outcome {outcome!r}")
                if target not in names | {DONE, FAIL}:
                    raise ValueError(f"state {state_name!r}: transition to unknown state {target!r}")
            for value in getattr(state, "parameters", {}).values():
                if isinstance(value, Arg) and value.name not in params:
                    raise ValueError(f"state {state_name!r}: {value.name!r} is not a parameter of the skill")
                if isinstance(value, Result) and value.state not in names:
                    raise ValueError(f"state {state_name!r}: result of unknown state {value.state!r}")
        declared = {r.name for r in skill.description.results}
        for name, ref in self.result_map.items():
            if name not in declared:
                raise ValueError(f"result {name!r} is not declared in the description")
            if ref.state not in names:
                raise ValueError(f"result {name!r} comes from unknown state {ref.state!r}")

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any]) -> Flow:
        raise ValueError("declare a StateMachine in Python")


class _StateMachineRun(FlowRun):
    def __init__(self, machine: StateMachine, skill: CompositeSkill) -> None:
        self.machine, self.skill = machine, skill
        self.current: str | None = machine.initial
        self.outputs: dict[str, dict[str, Any]] = {}
        self.work: ChildCall | _ScriptRun | None = None

    @property
    def child(self) -> Skill | None:
        return self.work.child if isinstance(self.work, _ScriptRun) else getattr(self.work, "skill", None)

    def cancel(self) -> None:
        if isinstance(self.work, _ScriptRun):
            self.work.cancel()

    def _value(self, value: Any) -> Any:
        if isinstance(value, Arg):
            return self.skill.parameters[value.name]
        if isinstance(value, Result):
            return self.outputs.get(value.state, {}).get(value.name)
        return value

    def cycle(self) -> bool:
        if self.current in (None, DONE):
            return True
        state = self.machine.states[self.current]
        if self.work is None:
            if isinstance(state, Call):
                params = {k: self._value(v) for k, v in state.parameters.items()}
                self.work = ChildCall(self.skill, state.skill, params)
            else:
                self.work = _ScriptRun(self.skill, state.fn)
        if not self.work.cycle():
            return False
        outcome, error, self.outputs[self.current] = self.work.outcome, self.work.error, self.work.results
        self.work = None
        target = _targets(state.then).get(outcome or "failed")
        if target is None or target == FAIL:
            raise SkillFailed(f"{self.skill.name}.{self.current}", outcome or "failed", error)
        self.current = target
        return target == DONE

    @property
    def results(self) -> dict[str, Any]:
        return {name: self.outputs.get(ref.state, {}).get(ref.name)
                for name, ref in self.machine.result_map.items()}


class _ScriptRun(FlowRun):
    """Runs a script on a helper thread; its ``call``s are driven by the composite."""

    def __init__(self, skill: CompositeSkill, fn: Callable[[Any], Any]) -> None:
        self.skill, self.fn = skill, fn
        self.signal = threading.Condition()
        self.request: tuple[str, dict[str, Any]] | None = None
        self.call_state: ChildCall | None = None
        self.answer: ChildCall | None = None
        self.cancelled = False
        self.finished = False
        self.outcome: str | None = None
        self.error: str | None = None
        self.output: dict[str, Any] = {}
        self.thread = threading.Thread(target=self._main, name=f"script:{skill.name}", daemon=True)

    @property
    def child(self) -> Skill | None:
        return self.call_state.skill if self.call_state else None

    def _main(self) -> None:
        self.skill._script_runs.run = self
        try:
            self.output = dict(self.fn(self.skill) or {})
            self.outcome = "succeeded"
        except SkillInterrupted:
            self.outcome = "stopped"
        except Exception as error:  # noqa: BLE001 - the composite reports it
            self.outcome = "failed"
            self.error = str(error) if isinstance(error, RepacError) else f"{type(error).__name__}: {error}"
        with self.signal:
            self.finished = True
            self.signal.notify_all()

    @property
    def results(self) -> dict[str, Any]:
        return self.output

    def call(self, skill_name: str, parameters: dict[str, Any]) -> dict[str, Any]:
        """On the script thread: ask the driver to run a child and wait for it."""
        with self.signal:
            if self.cancelled:
                raise SkillInterrupted(f"{self.skill.name} was interrupted")
            self.request, self.answer = (skill_name, parameters), None
            self.signal.notify_all()
            self.signal.wait_for(lambda: self.answer is not None or self.cancelled)
            answer, self.answer = self.answer, None
        if answer is None:
            raise SkillInterrupted(f"{self.skill.name} was interrupted")
        if answer.outcome != "succeeded":
            raise SkillFailed(answer.skill.name, answer.skill.state.value, answer.error)
        return answer.results

    def cycle(self) -> bool:
        if not self.thread.is_alive() and not self.finished:
            self.thread.start()
        with self.signal:
            if self.call_state is None and self.request is None and not self.finished:
                self.signal.wait(0.005)  # let the script run until it calls or ends
            request, self.request = self.request, None
        if request is not None:
            self.call_state = ChildCall(self.skill, *request)
        if self.call_state is not None and self.call_state.cycle():
            with self.signal:
                self.answer, self.call_state = self.call_state, None
                self.signal.notify_all()
        if self.finished:
            if self.outcome == "failed" and self.skill.flow_run is self:
                raise RepacError(self.error or "script failed")
            return True
        return False

    def cancel(self) -> None:
        with self.signal:
            self.cancelled = True
            self.signal.notify_all()


class ScriptFlow(Flow):
    """The scripting style: the composite's :meth:`CompositeSkill.script` method."""

    style = "script"

    def __init__(self, uses: Iterable[str] = ()) -> None:
        self.uses = frozenset(uses)

    def begin(self, skill: CompositeSkill) -> FlowRun:
        return _ScriptRun(skill, type(skill).script)

    def children(self) -> set[str]:
        return set(self.uses)

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any]) -> Flow:
        return cls()


# -- the composite base ------------------------------------------------------------
class CompositeSkill(Skill):
    """A skill made of subordinate skills.

    Declare ``flow`` (a :class:`StateMachine`, or ``{"style": name, ...}`` for a
    plugin's style), or override :meth:`script` and call subordinate skills with
    :meth:`call`. The flow's results become the composite's results.
    """

    flow: ClassVar[Flow | Mapping[str, Any] | None] = None
    #: For the scripting style: the skills :meth:`script` calls. Declared, they are
    #: checked to be installed when the skill registers and counted in reuse reports.
    uses: ClassVar[frozenset[str]] = frozenset()

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.flow_run: FlowRun | None = None
        self._script_runs = threading.local()

    @classmethod
    def resolved_flow(cls) -> Flow:
        """The flow instance (a script flow when ``script`` is overridden)."""
        if isinstance(cls.flow, Flow):
            return cls.flow
        if cls.flow is None and cls.script is not CompositeSkill.script:
            return ScriptFlow(cls.uses)
        raise RepacError(f"composite skill {cls.description.name!r} declares no usable flow")

    def script(self) -> Mapping[str, Any] | None:
        """The scripting style: run subordinate skills with :meth:`call`; return results."""
        raise NotImplementedError

    def call(self, skill_name: str, **parameters: Any) -> dict[str, Any]:
        """From a script: run a subordinate skill to the end and return its results.

        Raises :class:`SkillFailed` if it fails and :class:`SkillInterrupted` if the
        composite is stopped or aborted meanwhile.
        """
        run = getattr(self._script_runs, "run", None)
        if run is None:
            raise RepacError(f"{self.name}.call() is only available inside a script")
        return run.call(skill_name, parameters)

    def on_starting(self) -> bool | None:
        self.flow_run = None
        return True

    def on_execute(self) -> bool | None:
        if self.flow_run is None:
            self.flow_run = self.resolved_flow().begin(self)
        if not self.flow_run.cycle():
            return False
        self.results.update(self.flow_run.results)
        return True

    def _child(self) -> Skill | None:
        return self.flow_run.child if self.flow_run else None

    @property
    def subordinate(self) -> Skill | None:
        return self._child()

    def _force_aborted(self, reason: str) -> None:
        if self.flow_run:  # a script waiting for a call must not wait for ever
            self.flow_run.cancel()
        super()._force_aborted(reason)

    def on_holding(self) -> bool | None:
        return forward(self._child(), State.HOLDING)

    def on_unholding(self) -> bool | None:
        return forward(self._child(), State.UNHOLDING)

    def on_stopping(self) -> bool | None:
        if self.flow_run:
            self.flow_run.cancel()
        return forward(self._child(), State.STOPPING)

    def on_aborting(self) -> bool | None:
        if self.flow_run:
            self.flow_run.cancel()
        return forward(self._child(), State.ABORTING)

    def on_resetting(self) -> bool | None:
        self.flow_run = None
        return True

    on_clearing = on_resetting
