"""Malformed requests on every key get an error reply naming the field; the cell goes on unchanged."""

from __future__ import annotations

import json

import pytest
import zenoh
from repac_zenoh import keys, session_config
from repac_zenoh.wire import MAX_PAYLOAD

from repac_core import PlanError, SkillsManager
from repac_core.plan import parse_plan


@pytest.fixture(scope="module")
def raw(cell):
    """A bare zenoh session: sends whatever bytes a test wants."""
    session = zenoh.open(session_config(connect=[cell.endpoint]))
    yield session
    session.close()


def ask(session, cell, what: str, payload: bytes | None) -> tuple[bool, dict]:
    replies = list(session.get(keys.query(cell.name, what), payload=payload, timeout=10))
    assert len(replies) == 1, f"{what}: {len(replies)} replies"
    reply = replies[0]
    if reply.ok is not None:
        return True, json.loads(reply.ok.payload.to_bytes())
    return False, json.loads(reply.err.payload.to_bytes())


BAD = [
    ("submit", b"{not json", "payload", "not JSON"),
    ("submit", b"[1, 2]", "payload", "must be a JSON object, got list"),
    ("submit", b'{"plan": {"steps": []}, "extra": 1}', "extra", "unknown field"),
    ("submit", b'{"plan": 5}', "plan", "must be an object or a list, got int"),
    ("submit", b"{}", "plan", "give exactly one of 'plan' and 'mission'"),
    ("command", b'{"command": "jump"}', "command", "unknown command 'jump'"),
    ("command", b'{"command": "hold", "task": "1"}', "task", "must be an integer, got str"),
    ("command", b'{"command": "hold", "task": true}', "task", "must be an integer, got bool"),
    ("command", b'{"task": 1}', "command", "missing"),
    ("command", b'{"command": "stop", "task": 4242}', "task", "no task 4242 on cell 'cell1'"),
    ("task", b'{"task": 4242}', "task", "no task 4242"),
    ("task", b"\xff\xfe", "payload", "not JSON"),
    ("mission", b'{"mission": 7}', "mission", "no mission 7"),
    ("skills", b'{"x": 1}', "x", "unknown field"),
    ("blackboard", b"null", "payload", "must be a JSON object"),
    ("config", b'"text"', "payload", "must be a JSON object"),
    ("tasks", b"1e999999", "payload", "must be a JSON object"),
    ("planning", b'{"mission": 5}', "mission", "must be an object, got int"),
    ("planning", b'{"goal": "(done)"}', "goal", "unknown field"),
    ("clock", b'{"x": 1}', "x", "unknown field"),
]


@pytest.mark.parametrize(("what", "payload", "field", "message"), BAD, ids=[f"{b[0]}-{b[2]}-{i}" for i, b in
                                                                            enumerate(BAD)])
def test_malformed_payload_gets_an_error_naming_the_field(raw, cell, what, payload, field, message):
    board = ask(raw, cell, "blackboard", None)
    ok, reply = ask(raw, cell, what, payload)
    assert not ok
    assert reply["field"] == field and message in reply["error"]
    assert f"repac/cell/cell1/{what}" in reply["error"]
    assert ask(raw, cell, "blackboard", None) == board


def test_a_huge_message_is_refused_unread(raw, cell):
    ok, reply = ask(raw, cell, "submit", b"{" + b" " * (MAX_PAYLOAD + 10) + b"}")
    assert not ok and reply["field"] == "payload" and f"more than the limit of {MAX_PAYLOAD}" in reply["error"]


@pytest.mark.parametrize("plan", [
    {"steps": [{"id": "a", "skill": "fly", "parameters": {}}]},
    {"steps": [{"id": "a", "skill": "log", "parameters": {"message": 3}}]},
    {"steps": [{"id": "a", "skill": "log", "parameters": {"mesage": "hi"}}]},
], ids=["unknown-skill", "bad-type", "unknown-parameter"])
def test_a_plan_is_checked_like_a_local_one(raw, cell, plan):
    manager = SkillsManager()
    manager.load()
    with pytest.raises(PlanError) as local:
        parse_plan(plan, manager.describe, "mine.yaml")
    before = ask(raw, cell, "tasks", None)[1]["tasks"]
    ok, reply = ask(raw, cell, "submit", json.dumps({"plan": plan, "source": "mine.yaml"}).encode())
    assert not ok and reply["error"] == str(local.value)
    assert ask(raw, cell, "tasks", None)[1]["tasks"] == before  # nothing was queued


def test_a_mission_on_a_cell_without_a_planner_names_what_to_configure(raw, cell):
    ok, reply = ask(raw, cell, "submit", b'{"mission": {"goal": "(done)"}}')
    assert not ok and "components.planner" in reply["error"]


def test_planning_on_a_cell_without_a_planner_names_what_to_configure_and_its_clock_is_none(raw, cell):
    ok, reply = ask(raw, cell, "planning", None)
    assert not ok and "components.planner" in reply["error"]
    assert ask(raw, cell, "clock", None)[1]["time"] is None  # no robot, no simulated time


def test_the_cell_still_runs_plans_after_all_that(client):
    task = client.run({"steps": [{"id": "a", "skill": "log", "parameters": {"message": "still here"}}]}, timeout=60)
    assert task.results == {"a": {"message": "still here"}}
