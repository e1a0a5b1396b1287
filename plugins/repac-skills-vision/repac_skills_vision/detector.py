"""Brick detection in one RGB-D frame: segment by height, fit the known footprints, name the colour.

Only the :class:`~repac_core.robot.CameraFrame` is used: the depth image and the
intrinsics turn every pixel into a world point; pixels standing one brick height
above the table are top faces; each connected blob of them is explained by the
rectangle of a known brick type.

Why a model fit rather than blob moments: at the example cell's 320 x 240 pixels a
2x2 brick covers about 4 x 4 pixels, and a square's second moments carry no
orientation at all. The renderer samples each pixel at its centre (no
multisampling), so a pixel belongs to a brick's top face exactly when its viewing
ray crosses the top-face plane inside the brick's rectangle. The fit looks for
every (yaw, x, y) whose rectangle contains the blob's ray crossings and none of the
neighbouring ones, and reports the middle of that set: the expected pose given
the image. Pixels seeing a side face cross the top plane outside the rectangle,
so perspective needs no special case.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from .catalogue import LEGO, BrickType, Catalogue

Region = tuple[tuple[float, float], tuple[float, float]]
"""(x_min, x_max), (y_min, y_max) in the world frame (m)."""

_EIGHT = np.ones((3, 3), bool)


@dataclass(frozen=True)
class Detection:
    """One brick found in a frame."""

    position: tuple[float, float, float]  # brick centre in the world (m)
    yaw: float  # rad, about +z, within the type's symmetry range centred on 0
    brick_type: str
    colour: str
    pixels: int  # top-face pixels
    misfit: int  # pixels the fitted rectangle does not explain (0: a perfect fit)
    colour_distance: float  # RGB distance (0..1 scale) to the named colour
    layer: int = 1  # 1: lying on the table, 2: on one brick, ...

    @property
    def pose(self) -> tuple[float, ...]:
        """(x, y, z, qw, qx, qy, qz) of the brick centre."""
        return (*self.position, math.cos(self.yaw / 2), 0.0, 0.0, math.sin(self.yaw / 2))

    def to_dict(self) -> dict[str, Any]:
        return {"pose": [float(v) for v in self.pose], "brick_type": self.brick_type, "colour": self.colour,
                "yaw": float(self.yaw), "pixels": self.pixels, "misfit": self.misfit}


@dataclass(frozen=True)
class Rejected:
    """A blob that looked like a brick top but was not explained by one brick."""

    centre: tuple[float, float]
    pixels: int
    reason: str


@dataclass
class DetectionResult:
    bricks: list[Detection] = field(default_factory=list)
    rejected: list[Rejected] = field(default_factory=list)
    table_z: float = float("nan")


class BrickDetector:
    """Finds bricks lying on a flat table in an RGB-D frame of a camera looking down on it.

    ``height_tolerance`` (m): how far a top-face point may lie from its nominal
    height. The default is tight because the tray rims of the example cell stand
    9 mm proud, 0.6 mm short of a brick. ``max_misfit``: pixels a fit may leave
    unexplained before the blob counts as touching or occluded bricks.
    """

    def __init__(self, catalogue: Catalogue = LEGO, *, table_colour: Sequence[float] | None = None,
                 height_tolerance: float = 0.00005, max_layers: int = 1, max_misfit: int = 2,
                 colour_tolerance: float = 0.25) -> None:
        self.catalogue = catalogue
        self.table_colour = None if table_colour is None else np.asarray(table_colour[:3], float)
        self.height_tolerance = height_tolerance
        self.max_layers = max_layers
        self.max_misfit = max_misfit
        self.colour_tolerance = colour_tolerance
        self._palette_names = list(catalogue.colours)
        self._palette = np.array([catalogue.colours[n] for n in self._palette_names])
        self._rays: tuple[Any, np.ndarray, np.ndarray] | None = None

    # -- public ----------------------------------------------------------------------
    def detect(self, frame: Any, region: Region | None = None) -> DetectionResult:
        """Every brick whose centre lies in ``region`` (default: the whole view)."""
        depth = np.asarray(frame.depth, np.float64)
        key = (tuple(frame.intrinsics), tuple(frame.camera_pose), depth.shape)
        if self._rays is None or self._rays[0] != key:  # a fixed camera: compute once
            self._rays = (key, *_rays(frame, depth.shape))
        rays, origin = self._rays[1:]
        points = origin + rays * depth[..., None]
        in_region = _inside(points[..., 0], points[..., 1], region, margin=0.03)
        result = DetectionResult(table_z=_table_height(points[..., 2], in_region))
        gain = self._colour_gain(np.asarray(frame.rgb), points[..., 2], result.table_z, in_region)
        height = points[..., 2] - result.table_z
        for layer in range(1, self.max_layers + 1):
            z_top = result.table_z + layer * self.catalogue.body_height
            top = (np.abs(height - layer * self.catalogue.body_height) <= self.height_tolerance) & in_region
            labels, count = ndimage.label(top, structure=_EIGHT)
            for index, box in enumerate(ndimage.find_objects(labels), start=1):
                self._blob(frame, rays, origin, points, labels, index, box, z_top, layer, gain, region, result)
        return result

    # -- one blob --------------------------------------------------------------------
    def _blob(self, frame: Any, rays: np.ndarray, origin: np.ndarray, points: np.ndarray, labels: np.ndarray,
              index: int,
              box: tuple[slice, slice], z_top: float, layer: int, gain: np.ndarray, region: Region | None,
              result: DetectionResult) -> None:
        height, width = labels.shape
        pad = 3
        rows = slice(max(box[0].start - pad, 0), min(box[0].stop + pad, height))
        cols = slice(max(box[1].start - pad, 0), min(box[1].stop + pad, width))
        window = labels[rows, cols] == index
        crossings = _plane_crossings(rays[rows, cols], origin, z_top)
        inside_xy = crossings[window]
        centre = inside_xy.mean(axis=0)
        pixel = _pixel_size(crossings)
        area = len(inside_xy) * pixel ** 2
        smallest = min(t.area for t in self.catalogue.types)
        if area < 0.4 * smallest:
            return  # specks: a rim corner, an edge of a tray floor
        touches_border = (box[0].start == 0 or box[1].start == 0 or box[0].stop == height or box[1].stop == width)
        if touches_border:
            result.rejected.append(Rejected(tuple(centre), int(window.sum()), "cut by the image border"))
            return
        candidates = [t for t in self.catalogue.types if 1 / 1.6 < area / t.area < 1.6] or list(self.catalogue.types)
        xy, inside, grow = self._constraints(points[rows, cols], labels[rows, cols], index, crossings, z_top)
        fits = [(_fit(xy, inside, t, centre, pixel, grow), t) for t in candidates]
        (misfit, yaw, xy), brick = min(fits, key=lambda f: (f[0][0], abs(f[1].area - area)))
        if misfit > self.max_misfit:
            reason = f"{misfit} pixels unexplained by one brick (touching or occluded bricks?)"
            result.rejected.append(Rejected(tuple(centre), int(window.sum()), reason))
            return
        if not _inside(np.array(xy[0]), np.array(xy[1]), region, margin=0.0):
            return
        rgb = np.asarray(frame.rgb)[rows, cols][window].reshape(-1, 3).mean(axis=0) / 255.0 / gain
        distances = np.linalg.norm(self._palette - rgb, axis=1)
        best = int(np.argmin(distances))
        if distances[best] > self.colour_tolerance:
            reason = f"colour {np.round(rgb, 2).tolist()} is none of {', '.join(self._palette_names)}"
            result.rejected.append(Rejected(tuple(centre), int(window.sum()), reason))
            return
        result.bricks.append(Detection(
            position=(float(xy[0]), float(xy[1]), float(z_top - brick.half_z)), yaw=float(yaw),
            brick_type=brick.name, colour=self._palette_names[best], pixels=int(window.sum()),
            misfit=int(misfit), colour_distance=float(distances[best]), layer=layer))

    def _constraints(self, points: np.ndarray, labels: np.ndarray, index: int, crossings: np.ndarray,
                     z_top: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Labelled plane points of a window, plus the brick's own side-face points.

        Every pixel gives its ray's crossing of the top plane, inside the rectangle
        exactly when the pixel is top face. A pixel seeing a side face of this
        brick also gives a point (from its depth) on the rectangle's edge: inside the
        rectangle grown by a hair and outside it shrunk by a hair. Side faces show
        only off the optical axis, a fraction of a pixel wide, but each one pins an
        edge far more tightly than the top-face pixels do.
        """
        mine = labels == index
        height = points[..., 2] - (z_top - self.catalogue.body_height)
        side = (height > 0.0005) & (height < self.catalogue.body_height - 2 * self.height_tolerance)
        side &= ndimage.binary_dilation(mine, _EIGHT, iterations=2)
        side &= ~ndimage.binary_dilation((labels != 0) & ~mine, _EIGHT, iterations=3)
        edge = points[side][:, :2]
        eps = 0.0001
        xy = np.concatenate([crossings.reshape(-1, 2), edge, edge])
        inside = np.concatenate([mine.ravel(), np.ones(len(edge), bool), np.zeros(len(edge), bool)])
        grow = np.concatenate([np.zeros(mine.size), np.full(len(edge), eps), np.full(len(edge), -eps)])
        return xy, inside, grow

    def _colour_gain(self, rgb: np.ndarray, z: np.ndarray, table_z: float, mask: np.ndarray) -> np.ndarray:
        """Per-channel rendering gain measured on the table, when its true colour is known."""
        if self.table_colour is None:
            return np.ones(3)
        table = mask & (np.abs(z - table_z) < 0.0005)
        seen = rgb[table].reshape(-1, 3)
        if len(seen) == 0:
            return np.ones(3)
        return np.clip(np.median(seen, axis=0) / 255.0 / np.maximum(self.table_colour, 1e-3), 0.2, 5.0)


# -- geometry -------------------------------------------------------------------------
def _rays(frame: Any, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """World direction of every pixel's ray, scaled so that its optical-axis component is 1."""
    fx, fy, cx, cy = frame.intrinsics
    pose = np.asarray(frame.camera_pose, float)
    rotation = _matrix(pose[3:])
    v, u = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    camera = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)], axis=-1)
    return camera @ rotation.T, pose[:3]


def _matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _plane_crossings(rays: np.ndarray, origin: np.ndarray, z: float) -> np.ndarray:
    """x, y where each ray crosses the horizontal plane at height ``z``."""
    t = (z - origin[2]) / rays[..., 2]
    return origin[:2] + rays[..., :2] * t[..., None]


def _pixel_size(crossings: np.ndarray) -> float:
    """Spacing (m) of neighbouring pixels' crossings: the sampling step on the plane."""
    du = np.linalg.norm(np.diff(crossings, axis=1), axis=-1)
    dv = np.linalg.norm(np.diff(crossings, axis=0), axis=-1)
    return float(np.sqrt(np.median(du) * np.median(dv)))


def _table_height(z: np.ndarray, mask: np.ndarray) -> float:
    """The most common height (the table fills most of the view), refined by a median."""
    values = z[mask] if mask.any() else z.ravel()
    bins = np.round(values / 0.0005)
    modes, counts = np.unique(bins, return_counts=True)
    mode = modes[np.argmax(counts)] * 0.0005
    return float(np.median(values[np.abs(values - mode) < 0.001]))


def _inside(x: np.ndarray, y: np.ndarray, region: Region | None, margin: float) -> np.ndarray:
    if region is None:
        return np.ones(np.shape(x), bool)
    (x0, x1), (y0, y1) = region
    return (x >= x0 - margin) & (x <= x1 + margin) & (y >= y0 - margin) & (y <= y1 + margin)


# -- the footprint fit -------------------------------------------------------------------
def _fit(points: np.ndarray, inside: np.ndarray, brick: BrickType, centre: np.ndarray,
         pixel: float, grow: np.ndarray | None = None) -> tuple[int, float, tuple[float, float]]:
    """Best (misfit, yaw, (x, y)) of ``brick``'s rectangle for labelled plane points.

    ``grow`` (m, per point) widens or narrows the rectangle for that point (side-face
    points sit on its edge). Coarse: the whole symmetry range in 2 degree steps,
    +-1.5 pixels in 1/4 pixel steps. Fine: each run of coarse yaws within one pixel
    of the least misfit (plus a step either side) in 0.1 to 0.4 degree steps,
    +-0.75 pixel in 1/16 pixel steps; the run reaching the least misfit wins. Last:
    at most 41 yaws and 1/40 pixel steps around the winners. The answer is the mean
    of every candidate with the least misfit: the middle of what the image allows
    (the first best candidate would sit at one end of it).
    """
    # Points that every candidate rectangle holds, or none does, add the same to every
    # cost: drop them (the search moves the centre by at most 1.5 + 0.6 pixels).
    reach = 2.2 * pixel
    distance = np.linalg.norm(points - centre, axis=1)
    keep = np.where(inside, distance > brick.half_y - reach,
                    distance < math.hypot(brick.half_x, brick.half_y) + reach)
    grow = np.zeros(len(points)) if grow is None else grow
    points, inside, grow = points[keep], inside[keep], grow[keep].astype(np.float32)
    sign = np.where(inside, -1.0, 1.0).astype(np.float32)
    n_inside = int(inside.sum())
    period = brick.symmetry
    step = math.radians(2.0)
    coarse = np.arange(-period / 2, period / 2, step)
    costs, grids = _costs(points, grow, sign, n_inside, brick, coarse, centre, np.linspace(-1.5, 1.5, 13) * pixel)
    per_yaw = costs.reshape(len(coarse), -1).min(axis=1)
    candidates = []
    for lo, hi in _runs(per_yaw <= per_yaw.min() + 1):
        middle = (lo + hi) // 2 % len(coarse)
        j, k = np.unravel_index(int(np.argmin(costs[middle])), costs.shape[1:])
        # the whole run of good coarse yaws, and a coarse step either side of it
        span = (hi - lo + 2) * step
        yaws = coarse[0] + (lo - 1) * step + np.arange(0.0, span + 1e-9, min(max(span / 50, math.radians(0.1)),
                                                                               math.radians(0.4)))
        candidates.append(_best_set(points, grow, sign, n_inside, brick, yaws, grids[middle, j, k],
                                    np.linspace(-0.75, 0.75, 25) * pixel))
    best, yaws, centres = min(candidates, key=lambda c: (c[0], -len(c[1])))
    # last pass: finer still around what the image allows
    margin = math.radians(0.5)
    around = np.linspace(yaws.min() - margin, yaws.max() + margin,
                         min(41, int((yaws.max() - yaws.min() + 2 * margin) / math.radians(0.1)) + 1))
    final = _best_set(points, grow, sign, n_inside, brick, around, centres.mean(axis=0),
                      np.linspace(-0.3, 0.3, 25) * pixel)
    if final[0] <= best:
        best, yaws, centres = final
    mean_yaw = (float(np.mean(yaws)) + period / 2) % period - period / 2
    return int(best), mean_yaw, (float(centres[:, 0].mean()), float(centres[:, 1].mean()))


def _best_set(points: np.ndarray, grow: np.ndarray, sign: np.ndarray, n_inside: int, brick: BrickType, yaws: np.ndarray,
              centre: np.ndarray, offsets: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """Least misfit over the grid, with the yaws and centres of every candidate reaching it."""
    costs, grids = _costs(points, grow, sign, n_inside, brick, yaws, centre, offsets)
    best = int(costs.min())
    t, j, k = np.nonzero(costs == best)
    return best, yaws[t], grids[t, j, k]


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of every circular run of True in ``flags``; ``last`` may exceed
    the length when the run wraps round."""
    n = len(flags)
    if flags.all():
        return [(0, n - 1)]
    start = int(np.argmin(flags))  # a False: no run crosses it
    runs, run_start = [], None
    for i in range(start + 1, start + n + 1):
        if flags[i % n] and i < start + n:
            run_start = i if run_start is None else run_start
        elif run_start is not None:
            runs.append((run_start, i - 1))
            run_start = None
    return runs


def _costs(points: np.ndarray, grow: np.ndarray, sign: np.ndarray, n_inside: int, brick: BrickType, yaws: np.ndarray,
           centre: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Misfit for every yaw and centre offset (along the rectangle's own axes).

    A rectangle's inside test splits into one test per axis, so for each yaw the
    count over a whole grid of centres is one matrix product: inside points outside
    the rectangle plus outside points inside it.
    """
    c, s = np.cos(yaws), np.sin(yaws)
    rel = points - centre
    u = rel[None, :, 0] * c[:, None] + rel[None, :, 1] * s[:, None]  # (T, N)
    v = -rel[None, :, 0] * s[:, None] + rel[None, :, 1] * c[:, None]
    ok_u = (np.abs(u[:, :, None] - offsets[None, None, :]) <= brick.half_x + grow[None, :, None]).astype(np.float32)
    ok_v = (np.abs(v[:, :, None] - offsets[None, None, :]) <= brick.half_y + grow[None, :, None]).astype(np.float32)
    costs = n_inside + np.matmul((ok_u * sign[None, :, None]).transpose(0, 2, 1), ok_v)  # (T, J, K)
    # centre of candidate (t, j, k) in the world: centre + offset_j * axis_u + offset_k * axis_v
    gx = centre[0] + offsets[None, :, None] * c[:, None, None] - offsets[None, None, :] * s[:, None, None]
    gy = centre[1] + offsets[None, :, None] * s[:, None, None] + offsets[None, None, :] * c[:, None, None]
    return np.rint(costs).astype(int), np.stack([gx, gy], axis=-1)
