"""The perception skills of the storage refill (stage 3 of the REpac paper, Table 3).

``detect_bricks`` looks at the working area with the robot's RGB-D camera and
puts what it finds on the blackboard; ``find_missing_parts`` compares the storage
slots on the blackboard with the bricks stored in them. Neither moves the robot,
so neither has preconditions or effects: they change what the robot knows, not
the world.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from repac_core import Param, PrimitiveSkill, RepacError, Skill, SkillDescription

if TYPE_CHECKING:  # numpy and scipy load when a detector is built, not when the plugin registers
    from .detector import DetectionResult, Region

#: Object type and marker of detected bricks on the blackboard.
BRICK = "brick"
DETECTED_PREFIX = "detected_"

_REGION_HELP = ("working area to look at, as in layout.yaml: {x: [x_min, x_max], y: [y_min, y_max]} "
                "in the world frame; a brick counts when its centre lies inside; none: the whole view")


def parse_region(value: Mapping[str, Any] | None) -> Region | None:
    """``{x: [x0, x1], y: [y0, y1]}`` as ((x0, x1), (y0, y1)); raises ValueError naming the problem."""
    if value is None:
        return None
    try:
        bounds = tuple((float(value[k][0]), float(value[k][1])) for k in ("x", "y"))
        if any(len(value[k]) != 2 for k in ("x", "y")):
            raise ValueError
    except (KeyError, TypeError, ValueError, IndexError):
        raise ValueError(f"region must be {{x: [x_min, x_max], y: [y_min, y_max]}} in metres, got {value!r}") from None
    if not all(math.isfinite(v) for b in bounds for v in b) or any(lo >= hi for lo, hi in bounds):
        raise ValueError(f"region bounds must be finite with min < max, got {value!r}")
    return bounds  # type: ignore[return-value]


def _board(skill: Skill) -> Any:
    """The blackboard of the ``blackboard`` service, or None in a stage-1 application."""
    return getattr(skill.context.services.get("blackboard"), "board", None)


class DetectBricks(PrimitiveSkill):
    """One RGB-D frame in, the bricks lying in the working area out (and onto the blackboard)."""

    description = SkillDescription(
        name="detect_bricks",
        description="capture one RGB-D frame with the robot's camera, find the bricks lying in the working "
                    "area, and estimate each brick's pose (centre position and yaw), type and colour; "
                    "with a blackboard, replace the earlier detections in the area by these",
        parameters=(
            Param("camera", "str", default="overhead", description="name of the robot's RGB-D camera"),
            Param("region", "dict", unit="m", default=None, description=_REGION_HELP),
            Param("location", "str", default="table",
                  description="location written for the detected bricks on the blackboard"),
        ),
        results=(
            Param("count", "int", description="number of bricks found"),
            Param("bricks", "list", unit="m, quaternion (w, x, y, z)",
                  description="one {id, pose, brick_type, colour} per brick; pose (x, y, z, qw, qx, qy, qz) of "
                              "the brick centre, yaw within the type's symmetry (2x2: +-45 deg, 2x4: +-90 deg); "
                              "id is the blackboard object, or None without a blackboard"),
            Param("unresolved", "int",
                  description="blobs standing a brick high that no single brick explains (touching or "
                              "partly hidden bricks); not reported as bricks"),
        ),
        capabilities=frozenset({"rgbd_camera"}),
    )

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        from .detector import BrickDetector

        self.detector = BrickDetector()
        self.detection: DetectionResult | None = None

    def on_starting(self) -> bool:
        try:
            self.region = parse_region(self.parameters["region"])
        except ValueError as error:
            raise RepacError(f"{self.name}: {error}") from None
        self.detection = None
        return True

    def on_execute(self) -> bool:
        frame = self.robot.capture(self.parameters["camera"])
        self.detection = self.detector.detect(frame, self.region)
        return True

    def on_completing(self) -> bool:
        assert self.detection is not None
        bricks = [{"id": None, **d.to_dict()} for d in self.detection.bricks]
        board = _board(self)
        if board is not None:
            ids = write_detections(board, bricks, self.region, self.parameters["location"])
            for brick, object_id in zip(bricks, ids, strict=True):
                brick["id"] = object_id
        self.results.update(count=len(bricks), bricks=bricks, unresolved=len(self.detection.rejected))
        return True


def write_detections(board: Any, bricks: list[dict[str, Any]], region: Region | None, location: str) -> list[str]:
    """Replace the detected bricks at ``location`` (inside ``region``) by ``bricks``, in one transaction.

    Bricks that were never detected (known from a layout, say) and detections at
    other locations or outside the region stay. Returns the new objects' ids.
    """
    def earlier(obj: Any) -> bool:
        pose = obj.get("pose")
        if not obj.get("detected") or obj.get("location") != location or pose is None:
            return False
        return region is None or (region[0][0] <= pose[0] <= region[0][1] and region[1][0] <= pose[1] <= region[1][1])

    ids = []
    with board.transaction() as tx:
        stale = board.query(BRICK, where=earlier)
        for obj in stale:
            tx.remove(obj.id)
        taken = {o.id for o in board} - {o.id for o in stale}
        number = 0
        for brick in bricks:
            number += 1
            while f"{DETECTED_PREFIX}{number}" in taken:
                number += 1
            object_id = f"{DETECTED_PREFIX}{number}"
            tx.add(object_id, BRICK, pose=list(brick["pose"]), brick_type=brick["brick_type"],
                   colour=brick["colour"], location=location, detected=True)
            ids.append(object_id)
    return ids


class FindMissingParts(Skill):
    """Which storage slots are empty, and which brick type each one needs (blackboard only)."""

    description = SkillDescription(
        name="find_missing_parts",
        description="compare the storage layout on the blackboard (the storage_slot objects, each with its "
                    "brick_type) with the bricks stored there, and report every empty slot with the brick "
                    "type it takes",
        parameters=(
            Param("slot_type", "str", default="storage_slot",
                  description="blackboard type of the storage slots"),
        ),
        results=(
            Param("missing", "list", description="one {slot, brick_type} per empty slot, in blackboard order"),
            Param("count", "int", description="number of empty slots"),
            Param("by_type", "dict", description="brick type -> number of bricks needed"),
        ),
    )

    def on_execute(self) -> bool:
        board = _board(self)
        if board is None:
            raise RepacError(f"skill {self.name!r} reads the storage layout from the blackboard and needs one: "
                             "configure expansion stage 2 or higher")
        self.results.update(missing_parts(board, self.parameters["slot_type"]))
        return True


def missing_parts(board: Any, slot_type: str = "storage_slot") -> dict[str, Any]:
    """``missing``, ``count`` and ``by_type`` of the empty slots on ``board``.

    The LEGO skills' convention (``repac_skills_lego.stock``, the symbol map's
    ``location-filled``): a slot is filled when it ``holds`` a brick or some
    object's ``location`` names it.
    """
    slots = board.query(slot_type)
    if not slots:
        raise RepacError(f"no storage slots on the blackboard (objects of type {slot_type!r})")
    named = {o.get("location") for o in board if o.type != slot_type}
    missing = [{"slot": s.id, "brick_type": s.get("brick_type")} for s in slots
               if s.get("holds") is None and s.id not in named]
    by_type: dict[str, int] = {}
    for part in missing:
        by_type[str(part["brick_type"])] = by_type.get(str(part["brick_type"]), 0) + 1
    return {"missing": missing, "count": len(missing), "by_type": by_type}
