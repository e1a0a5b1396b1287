"""Where things are in the cell, computed from the YAML data alone (no MuJoCo).

Skills, the blackboard and benchmarks use these poses; the scene builder uses
them to place the static parts and the bricks' starting poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .data import CellData
from .poses import Pose, make_pose, yaw_quat


@dataclass(frozen=True)
class Location:
    """A place a brick can be: a tray compartment, a storage slot or the baseplate.

    ``pose`` is the support point: where the bottom centre of a brick resting there
    is, with the brick's heading (for the baseplate: the centre of its top face).
    ``brick_type`` is a storage slot's type, else None. See :func:`resting_pose`.
    """

    name: str
    kind: str  # "tray", "storage" or "baseplate"
    pose: Pose
    brick_type: str | None = None


@dataclass(frozen=True)
class BrickInstance:
    """A brick in the scene: unique name, type, colour and starting pose."""

    name: str
    brick_type: str
    colour: str
    pose: Pose


@dataclass(frozen=True)
class ProductBrick:
    """One brick of a product with its target pose (brick centre) on the baseplate."""

    index: int
    brick_type: str
    colour: str
    pose: Pose


def _planar(origin: list[float], yaw_deg: float, offset: tuple[float, float]) -> np.ndarray:
    yaw = math.radians(yaw_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([origin[0] + c * offset[0] - s * offset[1], origin[1] + s * offset[0] + c * offset[1]])


def _grid_offset(i: int, j: int, grid: list[int], pitch: list[float]) -> tuple[float, float]:
    return ((i - (grid[0] - 1) / 2) * pitch[0], (j - (grid[1] - 1) / 2) * pitch[1])


def _rest_pose(data: CellData, xy: np.ndarray, surface: float, brick_type: str, yaw: float) -> Pose:
    half_z = data.brick_types[brick_type].half_size[2]
    return make_pose((xy[0], xy[1], surface + half_z), yaw_quat(yaw))


def tray_locations(data: CellData) -> list[Location]:
    """Tray compartments, named ``<tray>_<index>``, filled in index order."""
    geometry = data.layout["tray_geometry"]
    surface = data.table_top + geometry["floor_thickness"]
    out = []
    for tray in data.layout["trays"]:
        nx, ny = tray["grid"]
        for k in range(nx * ny):
            xy = _planar(tray["pos"], tray["yaw_deg"], _grid_offset(k % nx, k // nx, tray["grid"], tray["pitch"]))
            pose = make_pose((xy[0], xy[1], surface), yaw_quat(math.radians(tray["yaw_deg"])))
            out.append(Location(f"{tray['name']}_{k}", "tray", pose))
    return out


def storage_locations(data: CellData) -> list[Location]:
    """Typed storage slots, named ``storage_<row>_<col>``; pose of a stored brick."""
    storage = data.layout["storage"]
    rows = storage["rows"]
    grid = [len(rows[0]), len(rows)]
    surface = data.table_top + storage["thickness"]
    yaw = math.radians(storage["yaw_deg"])
    out = []
    for r, row in enumerate(rows):
        for c, brick_type in enumerate(row):
            xy = _planar(storage["pos"], storage["yaw_deg"], _grid_offset(c, r, grid, storage["pitch"]))
            pose = make_pose((xy[0], xy[1], surface), yaw_quat(yaw))
            out.append(Location(f"{storage['name']}_{r}_{c}", "storage", pose, brick_type))
    return out


def baseplate_location(data: CellData) -> Location:
    plate = data.layout["baseplate"]
    top = data.table_top + plate["thickness"]
    pose = make_pose((*plate["pos"], top), yaw_quat(math.radians(plate["yaw_deg"])))
    return Location(plate["name"], "baseplate", pose)


def resting_pose(data: CellData, location: Location, brick_type: str) -> Pose:
    """Pose of the centre of a ``brick_type`` brick resting at ``location``."""
    half_z = data.brick_types[brick_type].half_size[2]
    return (*location.pose[:2], location.pose[2] + half_z, *location.pose[3:])  # type: ignore[return-value]


def locations(data: CellData) -> dict[str, Location]:
    """All named locations of the cell (a layout may leave the baseplate out)."""
    plate = [baseplate_location(data)] if "baseplate" in data.layout else []
    every = [*tray_locations(data), *storage_locations(data), *plate]
    return {loc.name: loc for loc in every}


def product_targets(data: CellData, product: str) -> list[ProductBrick]:
    """Target poses (brick centres) of a product's bricks, in assembly order."""
    try:
        spec = data.products["products"][product]
    except KeyError:
        raise KeyError(f"unknown product {product!r}; known: {sorted(data.products['products'])}") from None
    plate = data.layout["baseplate"]
    pitch = data.bricks["pitch"]
    height = data.bricks["body_height"]
    top = data.table_top + plate["thickness"]
    out = []
    for index, brick in enumerate(spec["bricks"]):
        xy = _planar(plate["pos"], plate["yaw_deg"], (brick["at"][0] * pitch, brick["at"][1] * pitch))
        yaw = math.radians(plate["yaw_deg"] + brick["yaw_deg"])
        surface = top + brick["layer"] * height
        pose = _rest_pose(data, xy, surface, brick["type"], yaw)
        out.append(ProductBrick(index, brick["type"], brick["colour"], pose))
    return out


def initial_bricks(data: CellData, seed: int = 0) -> list[BrickInstance]:
    """Bricks at the start: each tray's set in its compartments, then loose ones.

    Bricks are named ``brick1``, ``brick2``, ... in that order; loose bricks are
    scattered in the layout's region with ``seed``. A tray with no ``set`` starts
    empty (an order tray, say).
    """
    sets = data.products["sets"]
    compartments = {loc.name: loc for loc in tray_locations(data)}
    placed: list[tuple[str, str, Pose]] = []
    for tray in data.layout["trays"]:
        if tray.get("set") is None:
            continue
        for k, brick in enumerate(sets[tray["set"]]["bricks"]):
            pose = resting_pose(data, compartments[f"{tray['name']}_{k}"], brick["type"])
            placed.append((brick["type"], brick["colour"], pose))
    loose = data.layout["loose"]
    kinds = [(b["type"], b["colour"]) for b in loose["bricks"] for _ in range(b["count"])]
    for (brick_type, colour), pose in zip(kinds, scatter_poses(data, [k[0] for k in kinds], seed), strict=True):
        placed.append((brick_type, colour, pose))
    return [BrickInstance(f"brick{i + 1}", t, c, p) for i, (t, c, p) in enumerate(placed)]


def scatter_poses(
    data: CellData,
    brick_types: list[str],
    seed: int,
    region: dict[str, list[float]] | None = None,
    min_distance: float | None = None,
) -> list[Pose]:
    """Seeded random resting poses on the table, at least ``min_distance`` apart."""
    loose = data.layout["loose"]
    region = region or loose["region"]
    min_distance = loose["min_distance"] if min_distance is None else min_distance
    rng = np.random.default_rng(seed)
    centres: list[np.ndarray] = []
    poses = []
    for brick_type in brick_types:
        for _ in range(10_000):
            xy = np.array([rng.uniform(*region["x"]), rng.uniform(*region["y"])])
            if all(np.linalg.norm(xy - c) >= min_distance for c in centres):
                break
        else:
            raise ValueError(f"cannot scatter {len(brick_types)} bricks {min_distance} m apart in {region}")
        centres.append(xy)
        poses.append(_rest_pose(data, xy, data.table_top, brick_type, rng.uniform(-math.pi, math.pi)))
    return poses
