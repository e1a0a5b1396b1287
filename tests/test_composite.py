"""Composite skills: state machines, scripts, both, and a plugin's own flow style."""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

import pytest
from support import Blocker, Counter, manager_with

from repac_core import (
    Arg,
    Call,
    CompositeSkill,
    Flow,
    FlowRun,
    Param,
    Result,
    Script,
    SkillDescription,
    SkillFailed,
    State,
    StateMachine,
)
from repac_core.composite import ChildCall


class CountTwice(CompositeSkill):
    """The same primitive used twice, its ``n`` fed from two differently named parameters."""

    description = SkillDescription(
        "count_twice", "count to first, then to second",
        parameters=(Param("first", "int"), Param("second", "int")),
        results=(Param("total", "int"), Param("echo", "str")))
    flow = StateMachine(
        initial="one",
        states={
            "one": Call("counter", {"n": Arg("first"), "label": "from one"}, then="two"),
            "two": Call("counter", {"n": Arg("second"), "label": Result("one", "label")}),
        },
        results={"total": Result("two", "count"), "echo": Result("two", "label")})


class Failing(Counter):
    description = SkillDescription("failing", "always fails in EXECUTE")

    def on_execute(self):
        raise RuntimeError("gripper jammed")


class Recovering(CompositeSkill):
    description = SkillDescription("recovering", "try, and recover on failure",
                                   results=(Param("count", "int"),))
    flow = StateMachine("try", {
        "try": Call("failing", then={"succeeded": "DONE", "failed": "recover"}),
        "recover": Call("counter", {"n": 2}),
    }, results={"count": Result("recover", "count")})


class Unforgiving(CompositeSkill):
    description = SkillDescription("unforgiving", "a failure that nobody handles")
    flow = StateMachine("try", {"try": Call("failing")})


class Scripted(CompositeSkill):
    description = SkillDescription("scripted", "count by script", parameters=(Param("n", "int"),),
                                   results=(Param("total", "int"), Param("caught", "str")))

    def script(self):
        total = sum(self.call("counter", n=self.parameters["n"])["count"] for _ in range(3))
        try:
            self.call("failing")
        except SkillFailed as failure:
            caught = failure.error
        return {"total": total, "caught": caught}


def _double(skill) -> Mapping[str, Any]:
    result = skill.call("counter", n=skill.parameters["n"])
    return {"n": result["count"] * 2}


class Mixed(CompositeSkill):
    description = SkillDescription("mixed", "a script state inside a state machine",
                                   parameters=(Param("n", "int"),), results=(Param("count", "int"),))
    flow = StateMachine("double", {
        "double": Script(_double, then="count"),
        "count": Call("counter", {"n": Result("double", "n")}),
    }, results={"count": Result("count", "count")})


class HoldsBlocker(CompositeSkill):
    description = SkillDescription("holds_blocker", "runs the blocker", results=(Param("cycles", "int"),))
    flow = StateMachine("block", {"block": Call("blocker")}, results={"cycles": Result("block", "cycles")})


class ScriptsBlocker(CompositeSkill):
    description = SkillDescription("scripts_blocker", "runs the blocker from a script")

    def script(self):
        self.call("blocker")


ALL = (Counter, Failing, Blocker, CountTwice, Recovering, Unforgiving, Scripted, Mixed, HoldsBlocker,
       ScriptsBlocker)


@pytest.fixture(scope="module")
def manager():
    manager = manager_with(*ALL)
    assert manager.report.ok, manager.report.format()
    return manager


def test_state_machine_remaps_parameters_and_forwards_results(manager):
    assert manager.create("count_twice").run(first=2, second=5) == {"total": 5, "echo": "from one"}


def test_transitions_follow_the_childs_outcome(manager):
    assert manager.create("recovering").run() == {"count": 2}


def test_an_unhandled_child_failure_aborts_the_composite_naming_state_and_error(manager):
    skill = manager.create("unforgiving")
    with pytest.raises(SkillFailed) as caught:
        skill.run()
    assert skill.state is State.ABORTED
    assert "unforgiving.try" in skill.error and "gripper jammed" in skill.error
    assert "gripper jammed" in str(caught.value)


def test_scripts_call_subordinate_skills_and_see_their_failures(manager):
    assert manager.create("scripted").run(n=4) == {"total": 12, "caught": "RuntimeError: gripper jammed"}


def test_a_state_machine_state_may_be_a_script(manager):
    assert manager.create("mixed").run(n=3) == {"count": 6}


def _step_until(skill, done, cycles: int = 10_000) -> None:
    """Drive ``skill`` ourselves, one cycle at a time, until ``done()``: commands go in
    between two steps, so nothing races and nothing busy-waits."""
    for _ in range(cycles):
        if done():
            return
        skill.step()
    raise AssertionError(f"{skill.name}: not reached in {cycles} cycles (state {skill.state})")


def _running(skill, child_name: str):
    Blocker.release.clear()
    skill.start()
    found = []

    def child_executes() -> bool:
        child = skill._child()
        if child is not None and child.name == child_name and child.state is State.EXECUTE:
            found.append(child)
        return bool(found)

    _step_until(skill, child_executes)
    return found[0]


@pytest.mark.parametrize("name", ["holds_blocker", "scripts_blocker"])
def test_hold_and_unhold_of_a_composite_reach_the_running_child(manager, name):
    skill = manager.create(name)
    child = _running(skill, "blocker")
    skill.hold()
    _step_until(skill, lambda: skill.state is State.HELD)
    assert child.state is State.HELD
    skill.unhold()
    _step_until(skill, lambda: child.state is State.EXECUTE)
    Blocker.release.set()
    _step_until(skill, lambda: skill.state is State.COMPLETE)


@pytest.mark.parametrize("name", ["holds_blocker", "scripts_blocker"])
@pytest.mark.parametrize("command, final", [("stop", State.STOPPED), ("abort", State.ABORTED)])
def test_stop_and_abort_of_a_composite_reach_the_running_child(manager, name, command, final):
    skill = manager.create(name)
    child = _running(skill, "blocker")
    getattr(skill, command)()
    _step_until(skill, lambda: skill.state is final)
    assert child.state is final
    Blocker.release.set()


# -- a further composition style from a plugin -------------------------------------
class Sequence(Flow):
    """Runs the named skills one after another (a stand-in for behaviour trees)."""

    style = "sequence"

    def __init__(self, skills: list[str]) -> None:
        self.skills = skills

    @classmethod
    def from_spec(cls, spec):
        return cls(list(spec["skills"]))

    def children(self):
        return set(self.skills)

    def begin(self, skill):
        return _SequenceRun(self.skills, skill)


class _SequenceRun(FlowRun):
    def __init__(self, names, skill):
        self.names, self.skill, self.call, self.done = list(names), skill, None, []

    @property
    def child(self):
        return self.call.skill if self.call else None

    def cycle(self):
        if self.call is None:
            if not self.names:
                return True
            self.call = ChildCall(self.skill, self.names.pop(0), {})
        if self.call.cycle():
            self.done.append(self.call.results["count"])
            self.call = None
        return False

    @property
    def results(self):
        return {"counts": self.done}


class Sequenced(CompositeSkill):
    description = SkillDescription("sequenced", "two counters in a sequence", results=(Param("counts", "list"),))
    flow = {"style": "sequence", "skills": ["counter", "counter"]}


def test_a_plugin_adds_a_composition_style_through_a_hook():
    manager = manager_with(Counter, Sequenced, repac_register_flow_styles=lambda register: register(Sequence))
    assert manager.report.ok, manager.report.format()
    assert "sequence" in manager.flow_styles
    assert manager.create("sequenced").run() == {"counts": [3, 3]}


def test_composites_are_checked_when_they_register():
    class BadTarget(CompositeSkill):
        description = SkillDescription("bad_target", "goes nowhere")
        flow = StateMachine("a", {"a": Call("counter", then="nowhere")})

    class NeedsMissing(CompositeSkill):
        description = SkillDescription("needs_missing", "calls a skill that is not installed")
        flow = StateMachine("a", {"a": Call("teleport")})

    class UnknownStyle(CompositeSkill):
        description = SkillDescription("unknown_style", "uses a style nobody registered")
        flow = {"style": "behaviour_tree"}

    manager = manager_with(Counter, BadTarget, NeedsMissing, UnknownStyle)
    reasons = {r.name: r.reason for r in manager.report.failures}
    assert "transition to unknown state 'nowhere'" in reasons["bad_target"]
    assert "needs skill(s) not installed: teleport" in reasons["needs_missing"]
    assert "unknown flow style 'behaviour_tree'" in reasons["unknown_style"]
    assert set(manager.skills) == {"counter"}


# -- the watchdog inside composites (issue 11.3) ------------------------------------------
class Stuck(Counter):
    """A child whose ``on_execute`` blocks until the test lets it go."""

    description = SkillDescription("stuck", "blocks in EXECUTE")
    time_limits = {"EXECUTE": 0.2, "ABORTING": 0.2}
    inside, release = threading.Event(), threading.Event()

    def on_execute(self):
        type(self).inside.set()
        type(self).release.wait(60)
        return True


class Lingers(Counter):
    description = SkillDescription("lingers", "never finishes EXECUTE, but returns every cycle")
    time_limits = {"EXECUTE": 0.2}

    def on_execute(self):
        return False


class RunsStuck(CompositeSkill):
    description = SkillDescription("runs_stuck", "a state machine whose child blocks")
    flow = StateMachine("block", {"block": Call("stuck")})


class ScriptsLingers(CompositeSkill):
    description = SkillDescription("scripts_lingers", "a script whose child overruns its limit")
    uses = frozenset({"lingers"})

    def script(self):
        self.call("lingers")


def test_a_childs_time_limit_fails_the_composite_with_the_childs_timeout():
    from repac_core.app import Application
    from repac_core.task import TaskStatus

    app = Application(manager=manager_with(Counter, Lingers, ScriptsLingers))
    try:
        task = app.run(app.parse_plan({"steps": [{"skill": "scripts_lingers"}]}), timeout=30)
        assert task.status is TaskStatus.FAILED and task.failure.state == "ABORTED"
        assert "timeout: skill 'lingers' stayed in EXECUTE longer than its limit of 0.2 s" in task.failure.error
    finally:
        app.close()


def test_a_child_stuck_in_a_routine_is_given_up_with_its_parent_and_the_queue_goes_on():
    from repac_core.app import Application
    from repac_core.task import TaskStatus

    Stuck.inside.clear()
    Stuck.release.clear()
    app = Application(manager=manager_with(Counter, Stuck, RunsStuck))
    try:
        stuck = app.submit(app.parse_plan({"steps": [{"skill": "runs_stuck"}]}))
        after = app.submit(app.parse_plan({"steps": [{"skill": "counter"}]}))
        assert Stuck.inside.wait(30)
        assert stuck.wait(30) is TaskStatus.FAILED
        assert "skill 'stuck' stayed in EXECUTE longer than its limit" in stuck.failure.error
        assert "abandoned" in stuck.failure.error
        assert after.wait(30) is TaskStatus.DONE
    finally:
        Stuck.release.set()
        app.close()
