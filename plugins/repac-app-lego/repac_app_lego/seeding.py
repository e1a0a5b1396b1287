"""The blackboard's first contents, from the cell's layout data and the stage-2 data.

Nothing here looks at the simulator: slot and assembly poses come from the YAML
layout, the bricks in the storage from ``stage2/storage.yaml``. Brick ids are the
cell layout's brick names (``brick1`` ...), matched by type and colour, loose
bricks first and then those in the trays, so the simulated cell can put them
where the blackboard says.
"""

from __future__ import annotations

from typing import Any

from repac_skills_lego.geometry import centre_on
from repac_skills_lego.stock import ObjectView

from .stage2_products import GRIPPER, Stage2Data, assembly_steps


def seed_objects(data: Stage2Data) -> list[ObjectView]:
    """Every object a new blackboard starts with (gripper, brick types, slots, bricks,
    assembly locations), as views (``id``, ``type`` and parameters)."""
    from repac_cell_mujoco.data import load_cell_data  # the layout helpers of the cell (data only)
    from repac_cell_mujoco.layout import initial_bricks, storage_locations

    cell_data = load_cell_data(data.folder)
    out: list[ObjectView] = [{"id": GRIPPER, "type": "gripper", "holds": None,
                              "pad_half_height": float(data.cell["gripper"]["pad"]["half_height"])}]
    for name, spec in data.bricks["types"].items():
        out.append({"id": name, "type": "brick_type", "half_size": list(spec["half_size"]),
                    "grip_opening": float(spec["grip_opening"]), "studs": list(spec["studs"])})
    free = list(reversed(initial_bricks(cell_data)))  # loose bricks first
    contents: dict[str, str] = data.storage["slots"]
    bricks: list[ObjectView] = []
    for slot in storage_locations(cell_data):
        colour = contents.get(slot.name)
        holder: ObjectView = {"id": slot.name, "type": "storage_slot", "pose": list(slot.pose),
                              "brick_type": slot.brick_type, "holds": None}
        out.append(holder)
        if colour is None:
            continue
        match = next((b for b in free if b.brick_type == slot.brick_type and b.colour == colour), None)
        if match is None:
            raise ValueError(f"{data.stage2 / 'storage.yaml'}: slots.{slot.name}: the cell has no "
                             f"{colour} {slot.brick_type} left for it")
        free.remove(match)
        half = data.bricks["types"][slot.brick_type]["half_size"]
        holder["holds"] = match.name
        bricks.append({"id": match.name, "type": "brick", "brick_type": slot.brick_type, "colour": colour,
                       "pose": list(centre_on(slot.pose, half)), "location": slot.name, "assembled": False})
    for step in assembly_steps(data):
        out.append({"id": step.location, "type": "assembly_location", "pose": list(step.support),
                    "brick_type": step.brick_type, "colour": step.colour, "product": step.product,
                    "step": step.index + 1, "holds": None})
    return out + bricks


def missing_objects(board: Any, data: Stage2Data) -> list[ObjectView]:
    """The seed objects a blackboard lacks: all of them for a new one; for an old one only
    assembly locations and brick types added to the data since (never bricks or slots,
    whose state the blackboard keeps)."""
    seeds = seed_objects(data)
    if len(board) == 0:
        return seeds
    return [o for o in seeds if o["type"] in ("assembly_location", "brick_type") and o["id"] not in board]


def add_objects(board: Any, objects: list[ObjectView]) -> None:
    """Add the views to the board in one transaction."""
    with board.transaction() as tx:
        for view in objects:
            params = {k: v for k, v in view.items() if k not in ("id", "type")}
            tx.add(view["id"], view["type"], **params)
