"""The key expressions of a served cell, written down once (the README's table mirrors this).

Everything of cell ``NAME`` lives under ``repac/cell/NAME``; its liveliness token is
``repac/alive/NAME`` so that one liveliness subscriber on ``repac/alive/*`` sees every
cell come and go.
"""

from __future__ import annotations

import re

ROOT = "repac"
_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")

#: queryables: last key segment -> what a ``get`` returns (or does)
QUERIES = {
    "skills": "the skill descriptions (a list of SkillDescription.to_dict())",
    "config": "the loaded application configuration",
    "blackboard": "a snapshot of the blackboard's objects (stage 2 and 3)",
    "tasks": "every task's id, plan name and status, the running task and event counters",
    "task": "one task's state: payload {\"task\": ID}",
    "submit": "queue a plan ({\"plan\": PLAN}) or run a mission ({\"mission\": MISSION, \"backend\": NAME})",
    "command": "hold, unhold, stop or abort: {\"command\": NAME, \"task\": ID (default: the running task)}",
    "mission": "one mission's state: payload {\"mission\": ID}",
    "planning": "the planning state (stage 3): domain text, objects, atoms; with {\"mission\": M} its goal",
    "clock": "the robot's clock: {\"time\": simulated s or null, \"wall\": s}",
}

#: publications: last key segment -> what is published
EVENTS = {
    "status": "every status event of every skill (StatusEvent)",
    "progress": "a step started or ended (Progress)",
    "task": "a task's state when it starts and when it finishes",
    "blackboard": "the changes of each blackboard commit",
    "mission": "a mission's progress lines and its final report",
}


def check_name(name: str) -> str:
    """A cell name is one key segment: letters, digits, ``_ . -``."""
    from .errors import RemoteError

    if not isinstance(name, str) or not _NAME.match(name):
        raise RemoteError(f"cell name {name!r}: use letters, digits, '_', '.' or '-' (one key segment)")
    return name


def query(cell: str, what: str) -> str:
    return f"{ROOT}/cell/{cell}/{what}"


def event(cell: str, what: str) -> str:
    return f"{ROOT}/cell/{cell}/event/{what}"


def alive(cell: str) -> str:
    return f"{ROOT}/alive/{cell}"


ALIVE_ANY = f"{ROOT}/alive/*"


def cell_of_alive(key: str) -> str:
    """The cell name of a liveliness key ``repac/alive/NAME``."""
    return str(key).rsplit("/", 1)[-1]
