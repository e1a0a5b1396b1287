"""A checked ActionPlan travels as plan data and means the same on the cell (references, literal dollars)."""

from __future__ import annotations

from repac_zenoh.plans import plan_data

from repac_core import SkillsManager
from repac_core.plan import parse_plan
from repac_core.task import TaskStatus

DOLLARS = {"name": "dollars", "steps": [{"id": "a", "skill": "log", "parameters": {"message": "$$5"}},
                                        {"id": "b", "skill": "log", "parameters": {"message": "$a.message"}}]}


def test_an_action_plan_round_trips_through_plan_data():
    manager = SkillsManager()
    manager.load()
    plan = parse_plan(DOLLARS, manager.describe)
    data, source = plan_data(plan)
    assert parse_plan(data, manager.describe).steps == plan.steps and source == plan.source


def test_a_literal_dollar_and_a_reference_mean_the_same_remotely(client):
    manager = SkillsManager()
    manager.load()
    task = client.run(parse_plan(DOLLARS, manager.describe), timeout=60)
    assert task.status is TaskStatus.DONE
    assert task.results == {"a": {"message": "$5"}, "b": {"message": "$5"}}
