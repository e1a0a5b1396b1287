"""The basic skills, run through the installed plugin like any user would."""

from __future__ import annotations

import logging
import threading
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


def test_time_spent_held_does_not_count_as_waiting(manager):
    skill = manager.create("wait")
    skill.start(duration=0.1)
    driver = threading.Thread(target=skill.spin)
    driver.start()
    while skill.state is not State.EXECUTE:
        time.sleep(0.001)
    skill.hold()
    while skill.state is not State.HELD:
        time.sleep(0.001)
    time.sleep(0.2)
    assert skill.state is State.HELD
    skill.unhold()
    driver.join(5)
    waited = skill.reset()["waited"]
    assert 0.1 <= waited < 0.2


def test_a_negative_duration_aborts_with_the_reason(manager):
    with pytest.raises(SkillFailed, match="duration must not be negative"):
        manager.create("wait").run(duration=-1.0)


def test_log_writes_the_message(manager, caplog):
    with caplog.at_level(logging.INFO, logger="repac.plan"):
        assert manager.create("log").run(message="brick placed") == {"message": "brick placed"}
    assert caplog.records[-1].getMessage() == "brick placed"
    with pytest.raises(SkillFailed, match="unknown log level 'loud'"):
        manager.create("log").run(message="x", level="loud")
