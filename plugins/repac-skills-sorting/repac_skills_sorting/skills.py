"""``assign_item``: which brick to pick next for an order, chosen on the blackboard.

LEGO's ``assign_target`` takes bricks from typed slots (a slot ``holds`` one brick);
order picking takes them from an *area* that holds any number of bricks, each
naming it as its ``location`` (the convention of the symbol map's ``brick-at``, and
what ``detect_bricks`` writes). The skill reasons on the blackboard only: it never
moves the robot and writes nothing.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from repac_core import Param, PrimitiveSkill, RepacError, SkillDescription


class SortingSkillError(RepacError):
    """An order-picking skill found nothing to do what it was asked (names what there is instead)."""


def choose_item(bricks: Iterable[Mapping[str, Any]], brick_type: str, colour: str, area: str) -> str | None:
    """Id of the first brick (by id) of ``brick_type`` and ``colour`` whose ``location`` is ``area``."""
    found = sorted(b["id"] for b in bricks
                   if b.get("location") == area and b.get("brick_type") == brick_type and b.get("colour") == colour)
    return found[0] if found else None


def _lying_in(bricks: Iterable[Mapping[str, Any]], area: str) -> str:
    counts: dict[tuple[str, str], int] = {}
    for b in bricks:
        if b.get("location") == area:
            key = (str(b.get("colour")), str(b.get("brick_type")))
            counts[key] = counts.get(key, 0) + 1
    return ", ".join(f"{n} {c} {t}" for (c, t), n in sorted(counts.items())) or "nothing"


class AssignItem(PrimitiveSkill):
    """Choose the brick for the next item of an order from those lying in an area."""

    description = SkillDescription(
        name="assign_item",
        description="choose a brick of the given type and colour that lies in the given area (the table) "
                    "and return it and the area, for the pick of the next item of an order",
        parameters=(Param("brick_type", "str", description="id of a brick_type object, e.g. brick_2x2"),
                    Param("colour", "str", description="wanted colour, e.g. red"),
                    Param("area", "str", default="table", description="id of the area to take bricks from")),
        results=(Param("brick", "object", description="id of the chosen brick"),
                 Param("location", "object", description="id of the area it lies in")),
    )

    def on_starting(self) -> bool | None:
        service = self.context.services.get("blackboard")
        if service is None:
            raise RepacError(f"skill {self.name!r} needs a blackboard: configure expansion stage 2 or higher")
        self.results.update(self.symbolic_results(self.parameters, service.board))
        return True

    @classmethod
    def symbolic_results(cls, parameters: Mapping[str, Any], board: Any) -> dict[str, str]:
        """The choice on ``board`` (the run's, or a dry run's copy: ``repac run --dry-run``)."""
        return cls.choose([{"id": o.id, **o.parameters} for o in board.query("brick")], parameters)

    def on_completing(self) -> bool | None:
        return True

    @classmethod
    def choose(cls, bricks: list[Mapping[str, Any]], parameters: Mapping[str, Any]) -> dict[str, str]:
        """The choice for ``parameters``; raises :class:`SortingSkillError` naming what the area holds."""
        area = parameters.get("area", "table")
        brick = choose_item(bricks, parameters["brick_type"], parameters["colour"], area)
        if brick is None:
            raise SortingSkillError(f"assign_item: no {parameters['colour']} {parameters['brick_type']} lies in "
                                    f"{area} (it holds: {_lying_in(bricks, area)})")
        return {"brick": brick, "location": area}


ALL_SKILLS = (AssignItem,)
