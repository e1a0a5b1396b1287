"""The LEGO world on the blackboard: object types, what the PDDL predicates mean there,
and a dry run of a plan against a copy of the board.

Objects (type: parameters)

- ``brick``: ``pose`` (centre), ``brick_type`` (id of a ``brick_type`` object),
  ``colour``, ``location`` (id of the location or gripper holding it, or None),
  ``assembled`` (bool)
- ``storage_slot`` and ``assembly_location`` (both a ``location``): ``pose``
  (support point: bottom centre of a brick resting there, with its heading),
  ``brick_type`` (what fits there), ``holds`` (brick id or None); an assembly
  location also has ``colour``, ``product`` and ``step``
- ``area`` (a ``location`` too): the table, where detected bricks lie; ``holds`` is
  None (it holds any number of bricks, whose ``location`` names it)
- ``gripper``: ``holds`` (brick id or None), ``pad_half_height``
- ``brick_type``: ``half_size`` (box half sizes), ``grip_opening``

The predicates of the skills' preconditions and effects are read off these
parameters (``(brick-at ?b ?l)``: the brick's ``location`` is ``l``), so a skill
checks its preconditions at STARTING against what it read from the board, and
its effects give the symbolic object results it writes back at COMPLETING.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from repac_core.description import Literal, SkillDescription

#: Child type -> parent type, for the blackboard component's ``subtypes`` setting.
#: An ``area`` (the table) is a location many bricks lie in (its ``holds`` stays None).
SUBTYPES: dict[str, str] = {"storage_slot": "location", "assembly_location": "location", "area": "location"}

ObjectView = dict[str, Any]  # an object's parameters plus "id" and "type"


@dataclass(frozen=True)
class Predicate:
    """What a PDDL predicate means on the blackboard.

    ``test(*objects)`` says whether it holds; ``add`` / ``delete`` make it true /
    false by changing the objects' parameters; ``reads`` names, per argument, the
    object parameters it looks at and changes.
    """

    test: Callable[..., bool]
    add: Callable[..., None]
    delete: Callable[..., None]
    reads: tuple[tuple[str, ...], ...]


def _put(brick: ObjectView, holder: ObjectView) -> None:
    brick["location"], holder["holds"] = holder["id"], brick["id"]


def _take(brick: ObjectView, holder: ObjectView) -> None:
    if brick.get("location") == holder["id"]:
        brick["location"] = None
    if holder.get("holds") == brick["id"]:
        holder["holds"] = None


def _set(key: str, value: Any) -> Callable[[ObjectView], None]:
    return lambda obj: obj.__setitem__(key, value)


def _nothing(*_: ObjectView) -> None:
    """Made false by another effect (the literal that fills the holder)."""


PREDICATES: dict[str, Predicate] = {
    "brick-at": Predicate(lambda b, loc: b.get("location") == loc["id"], _put, _take,
                          (("location",), ("holds",))),
    "brick-in-gripper": Predicate(lambda b, g: b.get("location") == g["id"], _put, _take,
                                  (("location",), ("holds",))),
    "gripper-free": Predicate(lambda g: g.get("holds") is None, _set("holds", None), _nothing, (("holds",),)),
    "location-free": Predicate(lambda loc: loc.get("holds") is None, _set("holds", None), _nothing,
                               (("holds",),)),
    "location-filled": Predicate(lambda loc: loc.get("holds") is not None, _nothing, _nothing,
                                 (("holds",),)),
    "fits": Predicate(lambda b, loc: loc.get("brick_type") is not None and b.get("brick_type") == loc["brick_type"],
                      _nothing, _nothing, (("brick_type",), ("brick_type",))),
    "brick-assembled": Predicate(lambda b: bool(b.get("assembled")), _set("assembled", True),
                                 _set("assembled", False), (("assembled",),)),
}


def _arguments(literal: Literal, objects: Mapping[str, ObjectView]) -> list[ObjectView]:
    return [objects[name] for name in literal.variables]


def describe_object(obj: ObjectView) -> str:
    """A short account of an object for error messages."""
    if obj.get("type") == "brick":
        where = obj.get("location")
        return f"{obj['id']} is {'nowhere known' if where is None else f'at {where}'}"
    holds = obj.get("holds")
    return f"{obj['id']} holds {holds}" if holds is not None else f"{obj['id']} is free"


def unmet_preconditions(description: SkillDescription, objects: Mapping[str, ObjectView]) -> list[str]:
    """The preconditions that do not hold, each with what is the case instead."""
    problems = []
    for literal in description.parsed_preconditions():
        holds = PREDICATES[literal.predicate].test(*_arguments(literal, objects))
        if holds == literal.negated:
            involved = "; ".join(describe_object(o) for o in _arguments(literal, objects))
            bound = str(literal)
            for name in literal.variables:
                bound = bound.replace(f"?{name}", objects[name]["id"])
            problems.append(f"precondition {literal} is false: {bound} does not hold ({involved})")
    return problems


def apply_effects(description: SkillDescription, objects: Mapping[str, ObjectView]) -> None:
    """Make the skill's effects true in ``objects`` (deletes first, then adds, as in PDDL)."""
    effects = description.parsed_effects()
    for literal in (e for e in effects if e.negated):
        PREDICATES[literal.predicate].delete(*_arguments(literal, objects))
    for literal in (e for e in effects if not e.negated):
        PREDICATES[literal.predicate].add(*_arguments(literal, objects))


def effect_parameters(description: SkillDescription) -> dict[str, set[str]]:
    """Per object name: the object parameters the skill's effects change."""
    touched: dict[str, set[str]] = {o.name: set() for o in description.objects}
    for literal in description.parsed_effects():
        for name, reads in zip(literal.variables, PREDICATES[literal.predicate].reads, strict=True):
            touched[name].update(reads)
    return touched


def check_predicates(description: SkillDescription) -> None:
    """Raise ``ValueError`` if a precondition or effect uses a predicate this world does not know."""
    for literal in (*description.parsed_preconditions(), *description.parsed_effects()):
        predicate = PREDICATES.get(literal.predicate)
        if predicate is None:
            raise ValueError(f"{description.name}: unknown predicate {literal.predicate!r} "
                             f"(known: {', '.join(PREDICATES)})")
        if len(predicate.reads) != len(literal.arguments):
            raise ValueError(f"{description.name}: {literal} takes {len(predicate.reads)} argument(s)")


# -- choosing bricks (assign_target and its dry run share this) ------------------------------------
def choose_brick(objects: Iterable[ObjectView], brick_type: str, colour: str = "",
                 source: str = "storage_slot") -> tuple[ObjectView, ObjectView] | None:
    """The first brick of ``brick_type`` (and ``colour``, if given) that is not assembled
    and lies in a location of type ``source``, with that location; None if there is none.

    "First" is the order of the locations on the blackboard, so the choice is
    repeatable: the storage is emptied slot by slot.
    """
    everything = list(objects)
    by_id = {o["id"]: o for o in everything}
    for location in (o for o in everything if o["type"] == source):
        brick = by_id.get(location.get("holds"))
        if (brick is not None and brick["type"] == "brick" and brick.get("brick_type") == brick_type
                and (not colour or brick.get("colour") == colour) and not brick.get("assembled")
                and brick.get("location") == location["id"]):
            return brick, location
    return None


def supply(objects: Iterable[ObjectView], source: str = "storage_slot") -> dict[tuple[str, str], int]:
    """How many unassembled bricks of each (type, colour) the ``source`` locations hold."""
    everything = list(objects)
    by_id = {o["id"]: o for o in everything}
    counts: dict[tuple[str, str], int] = {}
    for location in (o for o in everything if o["type"] == source):
        brick = by_id.get(location.get("holds"))
        if brick is not None and not brick.get("assembled") and brick.get("location") == location["id"]:
            key = (brick.get("brick_type"), brick.get("colour"))
            counts[key] = counts.get(key, 0) + 1
    return counts


class WorldCopy:
    """A copy of the blackboard's objects that a plan can be tried out on."""

    def __init__(self, objects: Iterable[Any], extra: Iterable[ObjectView] = ()) -> None:
        self.objects: dict[str, ObjectView] = {}
        for obj in objects:
            view = {"id": obj.id, "type": obj.type, **copy.deepcopy(dict(obj.parameters))} \
                if hasattr(obj, "parameters") else copy.deepcopy(dict(obj))
            self.objects[view["id"]] = view
        for view in extra:
            self.objects.setdefault(view["id"], copy.deepcopy(dict(view)))

    def find(self, object_id: str) -> ObjectView | None:
        return self.objects.get(object_id)

    def of_type(self, object_type: str) -> list[ObjectView]:
        return [o for o in self.objects.values() if o["type"] == object_type]
