"""The watchdog (issue 11.3): time limits per acting state, commands answered while a routine
overruns, and a thread stuck in a routine given up so that the queue goes on.

Blocking routines here block on an Event the test sets at the end; every wait is on an
observable state (a status event, the task's status), never on a sleep."""

from __future__ import annotations

import threading

import pytest
from support import Counter, manager_with

from repac_core import ConfigError, DescriptionError, PrimitiveSkill, SkillDescription, State
from repac_core.app import Application
from repac_core.config import parse_config
from repac_core.limits import DEFAULT_LIMITS, TimeLimits
from repac_core.task import TaskStatus

QUICK = 0.2  # seconds: short limits, so that the tests end soon; nothing asserts on time


class Dawdles(PrimitiveSkill):
    """EXECUTE never finishes, though every routine returns at once (a responsive overrun)."""

    description = SkillDescription("dawdles", "never done")
    time_limits = {"EXECUTE": QUICK}

    def on_execute(self):
        return False


class Blocks(PrimitiveSkill):
    """``on_execute`` blocks until the test lets it go: the forbidden kind of routine."""

    description = SkillDescription("blocks", "blocks in EXECUTE")
    time_limits = {"ABORTING": QUICK}
    inside = threading.Event()
    release = threading.Event()
    returned = threading.Event()

    def on_execute(self):
        type(self).inside.set()
        type(self).release.wait(60)
        type(self).returned.set()
        return True


class NeverStops(Counter):
    description = SkillDescription("never_stops", "its stop routine never ends")
    time_limits = {"STOPPING": QUICK}

    def on_execute(self):
        return False

    def on_stopping(self):
        return False


class NeverAborts(NeverStops):
    description = SkillDescription("never_aborts", "its abort routine never ends")
    time_limits = {"ABORTING": QUICK}

    def on_aborting(self):
        return False


def _app(config=None) -> Application:
    return Application(config, manager=manager_with(Counter, Dawdles, Blocks, NeverStops, NeverAborts))


def _plan(app, *skills):
    return app.parse_plan({"steps": [{"skill": s} for s in skills]})


@pytest.fixture
def app():
    application = _app()
    yield application
    Blocks.release.set()
    application.close()


@pytest.fixture(autouse=True)
def _reset_blocks():
    for event in (Blocks.inside, Blocks.release, Blocks.returned):
        event.clear()


def _states_seen(app):
    """An observer recording every state entered, with an Event per state."""
    seen: dict[State, threading.Event] = {state: threading.Event() for state in State}
    app.context.observers.append(lambda event: seen[event.to_state].set())
    return seen


def test_a_routine_past_its_limit_ends_the_skill_aborted_with_a_timeout_naming_skill_state_and_limit(app):
    task = app.run(_plan(app, "dawdles", "counter"), timeout=30)
    assert task.status is TaskStatus.FAILED
    assert (task.failure.step, task.failure.state) == ("step1", "ABORTED")
    assert f"timeout: skill 'dawdles' stayed in EXECUTE longer than its limit of {QUICK:g} s" in task.failure.error
    assert app.run(_plan(app, "counter"), timeout=30).status is TaskStatus.DONE


def test_a_stop_routine_that_never_ends_is_aborted_by_its_limit(app):
    seen = _states_seen(app)
    task = app.submit(_plan(app, "never_stops"))
    assert seen[State.EXECUTE].wait(30)
    task.stop()
    assert task.wait(30) is TaskStatus.FAILED
    assert task.failure.state == "ABORTED" and "stayed in STOPPING longer than its limit" in task.failure.error
    assert seen[State.STOPPING].is_set() and seen[State.ABORTING].is_set()


def test_an_abort_routine_that_never_ends_is_made_aborted_by_its_limit(app):
    seen = _states_seen(app)
    task = app.submit(_plan(app, "never_aborts"))
    assert seen[State.EXECUTE].wait(30)
    task.abort()
    assert task.wait(30) is TaskStatus.FAILED
    assert task.failure.state == "ABORTED" and "stayed in ABORTING longer than its limit" in task.failure.error
    assert app.run(_plan(app, "counter"), timeout=30).status is TaskStatus.DONE


def test_commands_are_answered_while_a_routine_blocks(app):
    seen = _states_seen(app)
    task = app.submit(_plan(app, "blocks"))
    assert Blocks.inside.wait(30)
    app.controller.hold()
    assert seen[State.HOLDING].wait(30), "the hold was not answered while the routine blocked"
    assert not Blocks.returned.is_set(), "answered while the routine still blocked"
    Blocks.release.set()
    assert task.wait_until(TaskStatus.HELD, timeout=30) is TaskStatus.HELD
    app.controller.unhold()
    assert task.wait(30) is TaskStatus.DONE


def test_a_routine_that_never_returns_is_given_up_and_the_queue_goes_on(app):
    seen = _states_seen(app)
    stuck = app.submit(_plan(app, "blocks", "counter"))
    after = app.submit(_plan(app, "counter"))
    assert Blocks.inside.wait(30)
    stuck.abort()
    assert seen[State.ABORTING].wait(30)
    assert stuck.wait(30) is TaskStatus.FAILED
    assert stuck.failure.state == "ABORTED" and "stayed in ABORTING longer than its limit" in stuck.failure.error
    assert "the thread driving the skill was abandoned" in stuck.failure.error
    assert after.wait(30) is TaskStatus.DONE, after.failure
    Blocks.release.set()  # the abandoned routine returns at last: it touches nothing
    assert Blocks.returned.wait(30)
    assert app.run(_plan(app, "counter"), timeout=30).status is TaskStatus.DONE
    assert stuck.status is TaskStatus.FAILED and stuck.results == {}


def test_close_returns_while_a_routine_blocks():
    application = _app(parse_config({"watchdog": {"stopping": QUICK}}))
    stuck = application.submit(_plan(application, "blocks"))
    assert Blocks.inside.wait(30)
    stuck.stop()
    application.close()  # STOPPING times out (the configured limit), then ABORTING: the thread is given up
    assert stuck.status is TaskStatus.FAILED and "abandoned" in stuck.failure.error
    assert "stayed in STOPPING longer than its limit of 0.2 s" in stuck.failure.error
    Blocks.release.set()


def test_the_configuration_sets_limits_for_every_skill_and_per_skill():
    config = parse_config({"watchdog": {"execute": 5, "stopping": False,
                                        "skills": {"dawdles": {"execute": 60}, "counter": {"completing": 1.5}}}})
    limits = _app(config).tasks.limits
    assert limits.limit(Dawdles(), State.EXECUTE) == 60.0, "configuration per skill over the class"
    assert limits.limit(Counter(), State.EXECUTE) == 5.0 and limits.limit(Counter(), State.COMPLETING) == 1.5
    assert limits.limit(Counter(), State.STOPPING) is None, "false: no limit"
    assert limits.limit(Counter(), State.ABORTING) == DEFAULT_LIMITS[State.ABORTING]
    assert TimeLimits().limit(Dawdles(), State.EXECUTE) == QUICK, "the class's own declaration"
    assert TimeLimits().limit(Counter(), State.EXECUTE) is None, "no limit on work by default"


@pytest.mark.parametrize("table, key, problem", [
    ({"executing": 3}, "watchdog.executing", "unknown key (keys: aborting, clearing"),
    ({"execute": 0}, "watchdog.execute", "expected seconds > 0, or false for no limit, got 0"),
    ({"execute": "3 s"}, "watchdog.execute", "got '3 s'"),
    ({"execute": True}, "watchdog.execute", "got True"),
    ({"skills": {"counter": {"idle": 1}}}, "watchdog.skills.counter.idle", "unknown key"),
    ({"skills": {"counter": 3}}, "watchdog.skills.counter", "must be a table"),
    ({"skills": []}, "watchdog.skills", "must be a table of skill names"),
])
def test_bad_watchdog_configuration_is_named(table, key, problem):
    with pytest.raises(ConfigError) as caught:
        parse_config({"watchdog": table}, "cell.toml")
    assert str(caught.value).startswith(f"cell.toml: {key}: ") and problem in str(caught.value)


def test_a_limit_for_a_skill_that_is_not_installed_is_named():
    with pytest.raises(ConfigError, match="cell.toml: watchdog.skills.teleport: no installed skill 'teleport'"):
        _app(parse_config({"watchdog": {"skills": {"teleport": {"execute": 1}}}}, "cell.toml"))


def test_a_skill_declaring_a_bad_limit_is_refused_when_its_class_is_made():
    with pytest.raises(DescriptionError, match="skill 'sloppy': time_limits: 'EXECUTING' is not an acting state"):
        class Sloppy(PrimitiveSkill):
            description = SkillDescription("sloppy", "bad limits")
            time_limits = {"EXECUTING": 3}
    with pytest.raises(DescriptionError, match="time_limits: HOLDING: expected seconds > 0 or None, got -1"):
        class Negative(PrimitiveSkill):
            description = SkillDescription("negative", "bad limits")
            time_limits = {State.HOLDING: -1}
