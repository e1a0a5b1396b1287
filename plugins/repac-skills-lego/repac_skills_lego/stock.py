"""What the storage holds: stock queries on the blackboard's objects (no predicate meanings).

What a predicate means on the blackboard is the symbol map's (read by the core's
knowledge base); these are plain queries over the LEGO objects' parameters, shared by
``assign_target`` (and its dry run) and the applications' supply checks:

- ``brick``: ``pose``, ``brick_type``, ``colour``, ``location`` (id of the slot, area,
  assembly location or gripper holding it, or None), ``assembled``
- ``storage_slot``, ``assembly_location``, ``area`` (each a ``location``) and ``gripper``:
  ``holds`` mirrors the bricks' ``location`` (the skills write both; the symbol map and
  these queries read ``location`` only)
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from typing import Any

#: Child type -> parent type, for the blackboard component's ``subtypes`` setting.
#: An ``area`` (the table) is a location many bricks lie in.
SUBTYPES: dict[str, str] = {"storage_slot": "location", "assembly_location": "location", "area": "location"}

ObjectView = dict[str, Any]  # an object's parameters plus "id" and "type"


def _stored(objects: Iterable[ObjectView], source: str) -> list[tuple[ObjectView, ObjectView]]:
    """(brick, location) for every unassembled brick lying in a location of type ``source``, in
    the order of the locations (then of the bricks) on the blackboard."""
    everything = list(objects)
    bricks = [o for o in everything if o["type"] == "brick" and not o.get("assembled")]
    return [(brick, location) for location in everything if location["type"] == source
            for brick in bricks if brick.get("location") == location["id"]]


def choose_brick(objects: Iterable[ObjectView], brick_type: str, colour: str = "",
                 source: str = "storage_slot") -> tuple[ObjectView, ObjectView] | None:
    """The first brick of ``brick_type`` (and ``colour``, if given) that is not assembled
    and lies in a location of type ``source``, with that location; None if there is none.

    "First" is the order of the locations on the blackboard, so the choice is
    repeatable: the storage is emptied slot by slot.
    """
    for brick, location in _stored(objects, source):
        if brick.get("brick_type") == brick_type and (not colour or brick.get("colour") == colour):
            return brick, location
    return None


def supply(objects: Iterable[ObjectView], source: str = "storage_slot") -> dict[tuple[str, str], int]:
    """How many unassembled bricks of each (type, colour) the ``source`` locations hold."""
    counts: dict[tuple[str, str], int] = {}
    for brick, _ in _stored(objects, source):
        key = (brick.get("brick_type"), brick.get("colour"))
        counts[key] = counts.get(key, 0) + 1
    return counts


class WorldCopy:
    """A copy of the blackboard's objects as views, for the stock queries (never written back)."""

    def __init__(self, objects: Iterable[Any], extra: Iterable[ObjectView] = ()) -> None:
        self.objects: dict[str, ObjectView] = {}
        for obj in objects:
            view = {"id": obj.id, "type": obj.type, **copy.deepcopy(obj.to_dict()["parameters"])} \
                if hasattr(obj, "parameters") else copy.deepcopy(dict(obj))
            self.objects[view["id"]] = view
        for view in extra:
            self.objects.setdefault(view["id"], copy.deepcopy(dict(view)))

    def find(self, object_id: str) -> ObjectView | None:
        return self.objects.get(object_id)

    def of_type(self, object_type: str) -> list[ObjectView]:
        return [o for o in self.objects.values() if o["type"] == object_type]
