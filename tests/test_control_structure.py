"""The unified control structure: the adapted PackML table of DESIGN.md, pair by pair."""

from __future__ import annotations

import random
import threading
import time

import pytest
from support import Blocker, Counter, Gate

from repac_core import Command, RepacError, SkillFailed, State, TransitionError
from repac_core.states import ACTING, RESTING, ROUTINE_DONE, TRANSITIONS, WAITING

S = State


def _path(*steps):
    """A recipe to bring a fresh Gate skill into a state: commands and advances."""
    def reach(skill: Gate) -> None:
        for step in steps:
            if step == "advance":
                skill.advance()
            else:
                getattr(skill, step)()
    return reach


REACH = {
    S.IDLE: _path(),
    S.STARTING: _path("start"),
    S.EXECUTE: _path("start", "advance"),
    S.COMPLETING: _path("start", "advance", "advance"),
    S.COMPLETE: _path("start", "advance", "advance", "advance"),
    S.RESETTING: _path("start", "advance", "advance", "advance", "reset"),
    S.HOLDING: _path("start", "advance", "hold"),
    S.HELD: _path("start", "advance", "hold", "advance"),
    S.UNHOLDING: _path("start", "advance", "hold", "advance", "unhold"),
    S.STOPPING: _path("stop"),
    S.STOPPED: _path("stop", "advance"),
    S.ABORTING: _path("abort"),
    S.ABORTED: _path("abort", "advance"),
    S.CLEARING: _path("abort", "advance", "clear"),
}

EXPECTED_ALLOWED = {
    (S.IDLE, "start"): S.STARTING,
    (S.COMPLETE, "reset"): S.RESETTING,
    (S.EXECUTE, "hold"): S.HOLDING,
    (S.HELD, "unhold"): S.UNHOLDING,
    (S.STOPPED, "reset"): S.RESETTING,
    (S.ABORTED, "clear"): S.CLEARING,
    **{(s, "stop"): S.STOPPING for s in (S.IDLE, S.STARTING, S.EXECUTE, S.COMPLETING, S.COMPLETE,
                                         S.RESETTING, S.HOLDING, S.HELD, S.UNHOLDING)},
    **{(s, "abort"): S.ABORTING for s in State if s not in (S.ABORTING, S.ABORTED)},
}


def test_the_table_in_code_is_the_table_in_design_md():
    assert {(s, c.value): t for (s, c), t in TRANSITIONS.items()} == EXPECTED_ALLOWED
    assert len(State) == 14 and len(Command) == 7
    assert ACTING | {S.IDLE, S.COMPLETE, S.HELD, S.STOPPED, S.ABORTED} == set(State)
    assert WAITING & ACTING == {S.EXECUTE}


@pytest.mark.parametrize("state", list(State), ids=str)
def test_every_state_is_reachable_by_the_recipes(state):
    skill = Gate()
    REACH[state](skill)
    assert skill.state is state


@pytest.mark.parametrize("command", list(Command), ids=str)
@pytest.mark.parametrize("state", list(State), ids=str)
def test_state_command_pair(state, command):
    skill = Gate()
    REACH[state](skill)
    events = []
    skill.subscribe(events.append)
    expected = EXPECTED_ALLOWED.get((state, command.value))
    if expected is None:
        with pytest.raises(TransitionError) as caught:
            getattr(skill, command.value)()
        message = str(caught.value)
        assert "gate" in message and state.value in message and command.value in message
        assert skill.state is state and events == []
    else:
        getattr(skill, command.value)()
        assert skill.state is expected
        assert [(e.from_state, e.to_state) for e in events] == [(state, expected)]


@pytest.mark.parametrize("state", sorted(ROUTINE_DONE, key=str), ids=str)
def test_each_acting_state_moves_on_when_its_routine_is_done(state):
    skill = Gate()
    REACH[state](skill)
    assert skill.step() is state, "a routine returning False keeps the state"
    assert skill.advance() is ROUTINE_DONE[state]


@pytest.mark.parametrize("state", sorted(ACTING - {S.ABORTING}, key=str), ids=str)
def test_an_exception_in_a_routine_leads_to_aborted_with_the_error_kept(state):
    skill = Gate()
    REACH[state](skill)
    events = []
    skill.subscribe(events.append)
    skill.fail_in = state
    skill.step()
    assert skill.state is S.ABORTING
    assert events[-1].to_state is S.ABORTING and "boom" in events[-1].error
    skill.fail_in = None
    assert skill.advance() is S.ABORTED
    assert f"boom in {state}" in skill.error


def test_an_exception_while_aborting_still_ends_aborted():
    skill = Gate()
    skill.abort()
    skill.fail_in = S.ABORTING
    assert skill.step() is S.ABORTED
    assert "boom" in skill.error


def test_parameters_at_start_results_at_reset_and_events_for_every_change():
    skill = Counter()
    events = []
    skill.subscribe(events.append)
    skill.start(n=4, label="x")
    assert skill.spin() is S.COMPLETE
    assert skill.reset() == {"count": 4, "label": "x"}
    assert skill.spin() is S.IDLE
    assert [(e.from_state.value, e.to_state.value) for e in events] == [
        ("IDLE", "STARTING"), ("STARTING", "EXECUTE"), ("EXECUTE", "COMPLETING"),
        ("COMPLETING", "COMPLETE"), ("COMPLETE", "RESETTING"), ("RESETTING", "IDLE")]
    assert all(e.skill == "counter" and e.time > 0 for e in events)
    assert events[0].detail == "start"


def test_bad_parameters_at_start_leave_the_skill_idle():
    skill = Counter()
    for bad in ({"n": "three"}, {"unknown": 1}, {"n": 2.5}):
        with pytest.raises(RepacError) as caught:
            skill.start(**bad)
        assert "counter" in str(caught.value)
        assert skill.state is S.IDLE


def test_a_missing_required_result_aborts_the_skill():
    class Forgetful(Counter):
        def on_completing(self):
            self.results["label"] = "x"

    with pytest.raises(SkillFailed, match="result 'count' was not set"):
        Forgetful().run()


def test_hold_from_another_thread_takes_effect_at_the_next_cycle_and_unhold_continues():
    Blocker.release.clear()
    skill = Blocker()
    skill.start()
    driver = threading.Thread(target=skill.spin)
    driver.start()
    while skill.state is not S.EXECUTE:
        pass
    skill.hold()
    while skill.state is not S.HELD:
        pass
    held_cycles = skill.cycles
    threading.Event().wait(0.05)
    assert skill.cycles == held_cycles, "no EXECUTE cycles run while HELD"
    skill.unhold()
    Blocker.release.set()
    driver.join(5)
    assert not driver.is_alive() and skill.state is S.COMPLETE
    assert skill.reset()["cycles"] > held_cycles


def test_stop_and_abort_from_another_thread_end_a_running_skill():
    for command, final in (("stop", S.STOPPED), ("abort", S.ABORTED)):
        Blocker.release.clear()
        skill = Blocker()
        skill.start()
        driver = threading.Thread(target=skill.spin)
        driver.start()
        while skill.state is not S.EXECUTE:
            pass
        getattr(skill, command)()
        driver.join(5)
        assert skill.state is final


def _legal(event) -> bool:
    if ROUTINE_DONE.get(event.from_state) is event.to_state:
        return True
    if event.to_state is S.ABORTING or (event.from_state, event.to_state) == (S.ABORTING, S.ABORTED):
        return True
    return any(TRANSITIONS.get((event.from_state, c)) is event.to_state for c in Command)


class Slow(Counter):
    cycle_time = 0.0005


#: stop and abort are rare enough for runs to complete, yet every command is sent.
WEIGHTS = {Command.START: 3, Command.RESET: 3, Command.CLEAR: 3, Command.UNHOLD: 3, Command.HOLD: 2,
           Command.STOP: 1, Command.ABORT: 1}


def test_threads_hammering_one_skill_never_break_the_table_or_deadlock():
    skill = Slow()
    events = []
    changed = threading.Condition()

    def record(event) -> None:
        with changed:
            events.append(event)
            changed.notify_all()

    skill.subscribe(record)
    stop_hammering = threading.Event()
    refused = []

    def hammer(seed: int) -> None:
        rng = random.Random(seed)
        while not stop_hammering.is_set():
            time.sleep(rng.uniform(0, 0.002))
            command = rng.choices(list(WEIGHTS), weights=list(WEIGHTS.values()))[0]
            try:
                if command is Command.START:
                    skill.start(n=3)
                else:
                    getattr(skill, command.value)()
            except TransitionError:
                refused.append(command)

    def drive() -> None:
        while not stop_hammering.is_set():
            skill.spin(timeout=0.01)

    threads = [threading.Thread(target=hammer, args=(seed,)) for seed in range(4)]
    threads.append(threading.Thread(target=drive))
    for thread in threads:
        thread.start()
    with changed:  # hammer until every state was seen (about 1 s here), then 200 events more
        changed.wait_for(lambda: {e.to_state for e in events} == set(State), timeout=60.0)
        enough = len(events) + 200
        changed.wait_for(lambda: len(events) >= enough, timeout=60.0)
    stop_hammering.set()
    for thread in threads:
        thread.join(10)
    assert not any(t.is_alive() for t in threads), "deadlock"
    missing = set(State) - {e.to_state for e in events}
    assert refused and not missing, f"the hammering never reached {missing}"
    for before, after in zip(events, events[1:]):
        assert before.to_state is after.from_state, "events form one chain"
    assert all(_legal(e) for e in events), [str(e) for e in events if not _legal(e)][:5]
    assert events[-1].to_state is skill.state


def test_run_raises_when_the_skill_does_not_complete():
    class Broken(Counter):
        def on_starting(self):
            raise OSError("sensor unplugged")

    skill = Broken()
    with pytest.raises(SkillFailed, match="ABORTED: OSError: sensor unplugged"):
        skill.run()
    assert skill.state is S.ABORTED and skill.state in RESTING


def test_system_exit_in_a_routine_aborts_the_skill_and_goes_on_up_to_the_driver():
    class Exits(Counter):
        def on_execute(self):
            raise SystemExit(2)

    skill = Exits()
    skill.start()
    with pytest.raises(SystemExit):
        skill.spin()
    assert skill.state is S.ABORTING and skill.error == "SystemExit: 2"
    assert skill.spin() is S.ABORTED, "the abort routine still runs when the driver goes on"


def test_time_limits_are_declared_per_acting_state_and_checked_once():
    class Limited(Counter):
        time_limits = {"execute": 2.5, S.STOPPING: None}

    assert Limited._time_limits == {S.EXECUTE: 2.5, S.STOPPING: None}
    assert Counter._time_limits == {}, "a subclass's declaration stays its own"
