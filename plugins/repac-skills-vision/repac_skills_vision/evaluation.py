"""Scoring detections against known poses (tests and benchmarks; the skills never use it).

"Unoccluded" is defined on the true scene, from the camera's point of view:
a brick is unoccluded when it lies flat on the table (no tilt, nothing under it),
its footprint grown by ``gap`` (about one pixel on the table) touches no other
brick's footprint, and nothing above it hides it (the arm is out of the view:
capture from the arm's camera-clear pose). The working area lies well inside the
camera's view, so the image border is no concern there.
Touching bricks merge into one blob in the image, so they are outside what a
single frame can be asked to separate.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .catalogue import LEGO, Catalogue


@dataclass(frozen=True)
class Truth:
    """A brick as the simulator knows it."""

    name: str
    brick_type: str
    colour: str
    pose: tuple[float, ...]  # x, y, z, qw, qx, qy, qz


@dataclass(frozen=True)
class Match:
    truth: Truth
    found: Mapping | None  # the detection (a ``bricks`` result entry), None when missed
    position_error: float = math.nan  # m
    yaw_error: float = math.nan  # rad, modulo the type's symmetry

    @property
    def type_ok(self) -> bool:
        return self.found is not None and self.found["brick_type"] == self.truth.brick_type

    @property
    def colour_ok(self) -> bool:
        return self.found is not None and self.found["colour"] == self.truth.colour


def yaw_of(quat: Sequence[float]) -> float:
    w, x, y, z = quat
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def yaw_error(a: float, b: float, period: float) -> float:
    """|a - b| modulo ``period`` (rad), in [0, period / 2]."""
    return abs((a - b + period / 2) % period - period / 2)


def _corners(truth: Truth, catalogue: Catalogue, grow: float = 0.0) -> np.ndarray:
    brick = catalogue.type(truth.brick_type)
    yaw = yaw_of(truth.pose[3:])
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = brick.half_x + grow, brick.half_y + grow
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return np.asarray(truth.pose[:2]) + local @ np.array([[c, s], [-s, c]])


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test of two convex quadrilaterals."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def unoccluded(bricks: Sequence[Truth], table_z: float, gap: float,
               catalogue: Catalogue = LEGO) -> list[bool]:
    """Which bricks a single top-down frame can be asked to find (see the module doc)."""
    flags = []
    for i, brick in enumerate(bricks):
        kind = catalogue.type(brick.brick_type)
        w, x, y, _ = brick.pose[3:]
        tilt = 2 * math.degrees(math.asin(min(1.0, math.hypot(x, y) / math.hypot(w, x, y, brick.pose[6]))))
        flat = abs(brick.pose[2] - (table_z + kind.half_z)) < 0.001 and tilt < 2.0
        grown = _corners(brick, catalogue, gap)
        apart = not any(_overlap(grown, _corners(other, catalogue)) for j, other in enumerate(bricks) if j != i)
        flags.append(flat and apart)
    return flags


def match(truths: Sequence[Truth], found: Sequence[Mapping], catalogue: Catalogue = LEGO,
          radius: float = 0.01) -> list[Match]:
    """Pair each true brick with the nearest unused detection within ``radius`` (m)."""
    used: set[int] = set()
    out = []
    for truth in truths:
        best, distance = None, radius
        for k, detection in enumerate(found):
            d = float(np.linalg.norm(np.subtract(detection["pose"][:2], truth.pose[:2])))
            if k not in used and d <= distance:
                best, distance = k, d
        if best is None:
            out.append(Match(truth, None))
            continue
        used.add(best)
        detection = found[best]
        period = catalogue.type(truth.brick_type).symmetry
        out.append(Match(truth, detection,
                         float(np.linalg.norm(np.subtract(detection["pose"][:3], truth.pose[:3]))),
                         yaw_error(yaw_of(detection["pose"][3:]), yaw_of(truth.pose[3:]), period)))
    return out


def scatter_scene(cell: object, seed: int, count: int, region: Mapping[str, Sequence[float]] | None = None,
                  min_distance: float | None = None) -> list[Truth]:
    """Scatter ``count`` bricks of the example cell (its loose ones first, then tray bricks
    picked with ``seed``) into ``region`` (default the cell's loose-brick region), arm at
    its camera-clear pose; returns the ground truth. Uses the cell's test extras."""
    names = cell.brick_names()  # type: ignore[attr-defined]
    loose = cell.loose_brick_names()  # type: ignore[attr-defined]
    others = [n for n in names if n not in loose]
    rng = np.random.default_rng(seed)
    extra = [str(n) for n in rng.choice(others, max(0, count - len(loose)), replace=False)]
    chosen = (loose + extra)[:count]
    cell.reset(joints=cell.camera_clear)  # type: ignore[attr-defined]
    region = dict(region or cell.data.layout["loose"]["region"])  # type: ignore[attr-defined]
    cell.scatter_bricks(chosen, seed=seed, region=region, min_distance=min_distance)  # type: ignore[attr-defined]
    bricks = cell.bricks  # type: ignore[attr-defined]
    return [Truth(n, bricks[n].brick_type, bricks[n].colour, tuple(cell.brick_pose(n)))  # type: ignore[attr-defined]
            for n in chosen]
