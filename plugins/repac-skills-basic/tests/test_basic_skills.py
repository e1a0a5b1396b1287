"""The basic skills, run through the installed plugin like any user would."""

from __future__ import annotations

import logging
import time

import pytest

from repac_core import SkillFailed, SkillsManager, State


@pytest.fixture(scope="module")
def manager():
    manager = SkillsManager()
    manager.load()
    assert manager.skills["wait"].plugin.distribution == "repac-skills-basic"
    return manager


def test_wait_waits_for_its_duration(manager):
    started = time.monotonic()
    results = manager.create("wait").run(duration=0.05)
    assert time.monotonic() - started >= 0.05
    assert results["waited"] >= 0.05


def _step_until(skill, *states: State, limit: float = 60.0) -> None:
    """Drive ``skill`` ourselves, one control cycle at a time, until it is in one of ``states``.

    Bounded by ``limit`` seconds, not by a count of cycles: a wait is done when its time is up,
    and a fast machine runs any fixed number of cycles in less time than that."""
    give_up = time.monotonic() + limit
    while time.monotonic() < give_up:
        if skill.step() in states:
            return
    raise AssertionError(f"{skill.name} never reached {states} in {limit} s, still {skill.state}")


def test_time_spent_held_does_not_count_as_waiting(manager):
    """The test steps the skill itself and commands it between two steps: nothing races.
    The time it is held is long (time passing on purpose, not a synchronisation); what
    is asserted is an inequality between intervals the test brackets, whatever the load."""
    skill = manager.create("wait")
    started = time.monotonic()
    skill.start(duration=0.1)
    _step_until(skill, State.EXECUTE)
    skill.hold()  # between two cycles: the wait has run at most one of its own
    _step_until(skill, State.HELD)
    held_from = time.monotonic()
    time.sleep(0.3)
    assert skill.step() is State.HELD  # nobody unheld it: a step does nothing
    held_for = time.monotonic() - held_from  # inside the span the skill spends HELD
    skill.unhold()
    _step_until(skill, State.COMPLETE)
    total = time.monotonic() - started
    waited = skill.reset()["waited"]
    assert 0.1 <= waited <= total - held_for  # the held 0.3 s are not counted


def test_a_negative_duration_aborts_with_the_reason(manager):
    with pytest.raises(SkillFailed, match="duration must not be negative"):
        manager.create("wait").run(duration=-1.0)


def test_log_writes_the_message(manager, caplog):
    with caplog.at_level(logging.INFO, logger="repac.plan"):
        assert manager.create("log").run(message="brick placed") == {"message": "brick placed"}
    assert caplog.records[-1].getMessage() == "brick placed"
    with pytest.raises(SkillFailed, match="unknown log level 'loud'"):
        manager.create("log").run(message="x", level="loud")
