"""Benchmark: detect_bricks on seeded random layouts of the simulated cell.

For each layout, ``--bricks`` bricks (the cell's loose ones, then tray bricks) are
scattered with the layout's seed into the cell's loose-brick region, at least
``--min-distance`` apart (centres), so some touch; the arm is at its camera-clear
pose. The detect_bricks skill renders one frame and detects; its results are
scored against the simulator's ground truth.

Unoccluded (``repac_skills_vision.evaluation.unoccluded``): lying flat on the table,
the footprint grown by one pixel on the table touches no other brick, and the arm
is out of view. Only unoccluded bricks count for recall and errors; touching ones
are reported as "unresolved" by the skill or matched when it still finds them.

Targets: every unoccluded brick found, position error <= 3 mm, yaw error <= 5 deg
(modulo the type's symmetry). Baseline in the same run: the same segmentation
with blob moments (centroid, principal axis, type by area) instead of the
footprint fit.

    MUJOCO_GL=egl python bench/bench_vision.py [--layouts 50] [--resolution 640x480]
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import shutil  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from repac_cell_mujoco.cell import MujocoCell  # noqa: E402
from repac_skills_vision import DetectBricks  # noqa: E402
from repac_skills_vision.detector import _plane_crossings, _rays  # noqa: E402
from repac_skills_vision.evaluation import match, scatter_scene, unoccluded  # noqa: E402
from scipy import ndimage  # noqa: E402

from repac_core import SkillContext  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "domains" / "lego"


def cell_with(resolution: str | None, workdir: Path) -> MujocoCell:
    if resolution is None:
        return MujocoCell({"data_dir": str(DATA)})
    width, height = (int(v) for v in resolution.split("x"))
    data = workdir / resolution
    data.mkdir()
    for path in DATA.glob("*.yaml"):
        shutil.copy(path, data / path.name)
    text = (data / "cell.yaml").read_text()
    (data / "cell.yaml").write_text(re.sub(r"resolution: \[\d+, \d+\]", f"resolution: [{width}, {height}]", text))
    return MujocoCell({"data_dir": str(data)})


def moments_baseline(frame, region, table_z: float) -> list[dict]:
    """Centroid + principal axis of each top-face blob; type by area; no colour."""
    rays, origin = _rays(frame, frame.depth.shape)
    z = origin[2] + rays[..., 2] * frame.depth
    top = np.abs(z - table_z - 0.0096) < 0.00005
    crossings = _plane_crossings(rays, origin, table_z + 0.0096)
    labels, count = ndimage.label(top, np.ones((3, 3)))
    pixel = float(np.linalg.norm(crossings[0, 1] - crossings[0, 0]))
    out = []
    for index in range(1, count + 1):
        pts = crossings[labels == index]
        area = len(pts) * pixel ** 2
        if area < 100e-6:
            continue
        centre = pts.mean(axis=0)
        cov = np.cov((pts - centre).T)
        w, v = np.linalg.eigh(cov)
        yaw = math.atan2(v[1, 1], v[0, 1])
        kind = "brick_2x2" if area < 375e-6 else "brick_2x4"
        period = math.pi / 2 if kind == "brick_2x2" else math.pi
        yaw = (yaw + period / 2) % period - period / 2
        out.append({"pose": [*centre, table_z + 0.0048, math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)],
                    "brick_type": kind, "colour": "?"})
    return out


def stats(values: list[float], scale: float) -> str:
    if not values:
        return "n/a"
    a = np.asarray(values) * scale
    return f"mean {a.mean():.2f}  p95 {np.percentile(a, 95):.2f}  max {a.max():.2f}"


def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def run(resolution: str | None, layouts: int, bricks: int, min_distance: float, workdir: Path) -> None:
    cell = cell_with(resolution, workdir)
    width, height = cell.data.cell["camera"]["resolution"]
    skill = DetectBricks(SkillContext(robot=cell))
    region = cell.data.layout["loose"]["region"]
    look = {"x": [region["x"][0] - 0.02, region["x"][1] + 0.02], "y": [region["y"][0] - 0.02, region["y"][1] + 0.02]}
    gap = (cell.data.cell["camera"]["pos"][2] - cell.data.table_top) / focal_length(cell)
    found = total = type_ok = colour_ok = extra = unresolved = touching = 0
    pos, yaw, yaw_by = [], [], {"brick_2x2": [], "brick_2x4": []}
    base_found, base_pos, base_yaw = 0, [], []
    times = []
    skill.run(region=look)  # first frame builds the renderer: not timed
    for seed in range(layouts):
        truths = scatter_scene(cell, seed, bricks, min_distance=min_distance)
        start = time.perf_counter()
        results = skill.run(region=look)
        times.append(time.perf_counter() - start)
        flags = unoccluded(truths, cell.data.table_top, gap)
        clear = [t for t, f in zip(truths, flags, strict=True) if f]
        touching += len(truths) - len(clear)
        unresolved += results["unresolved"]
        matches = match(truths, results["bricks"])
        extra += len(results["bricks"]) - sum(m.found is not None for m in matches)
        for m, flag in zip(matches, flags, strict=True):
            if not flag:
                continue
            total += 1
            if m.found is None:
                continue
            found += 1
            pos.append(m.position_error)
            yaw.append(m.yaw_error)
            yaw_by[m.truth.brick_type].append(m.yaw_error)
            type_ok += m.type_ok
            colour_ok += m.colour_ok
        frame = cell.capture("overhead")
        for m in match(clear, moments_baseline(frame, look, cell.data.table_top)):
            if m.found is not None:
                base_found += 1
                base_pos.append(m.position_error)
                base_yaw.append(m.yaw_error)
    name = f"{width}x{height}" + ("" if resolution else " (the cell as it is)")
    print(f"\n== detect_bricks, overhead camera {name}: {layouts} layouts x {bricks} bricks, "
          f"centres >= {min_distance * 1000:.0f} mm apart ==")
    print(f"unoccluded bricks {total}, touching (not counted) {touching}; skill: unresolved blobs {unresolved}, "
          f"detections matching no brick {extra}")
    print(f"recall of unoccluded bricks   {found}/{total}   {verdict(found == total)} (every one)")
    print(f"position error (mm)           {stats(pos, 1000)}   {verdict(bool(pos) and max(pos) <= 0.003)} (<= 3 mm)")
    print(f"yaw error (deg)               {stats(yaw, 180 / math.pi)}   "
          f"{verdict(bool(yaw) and max(yaw) <= math.radians(5))} (<= 5 deg)")
    for kind, values in yaw_by.items():
        print(f"  {kind} ({len(values):3d})            {stats(values, 180 / math.pi)}   "
              f"{verdict(bool(values) and max(values) <= math.radians(5))}")
    print(f"type accuracy                 {type_ok}/{found}   colour accuracy {colour_ok}/{found}")
    t = np.asarray(times) * 1000
    print(f"time per detection (render + processing, ms)  mean {t.mean():.1f}  p95 {np.percentile(t, 95):.1f}  "
          f"max {t.max():.1f}")
    print(f"baseline, blob moments: recall {base_found}/{total}, position (mm) {stats(base_pos, 1000)}, "
          f"yaw (deg) {stats(base_yaw, 180 / math.pi)}")
    if base_yaw and yaw:
        print(f"  ratio of mean yaw errors, baseline / skill: {np.mean(base_yaw) / np.mean(yaw):.1f}x")
    cell.cameras.close()


def focal_length(cell: MujocoCell) -> float:
    return cell.cameras.intrinsics("overhead")[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--layouts", type=int, default=50)
    parser.add_argument("--bricks", type=int, default=8)
    parser.add_argument("--min-distance", type=float, default=0.025, help="m between brick centres")
    parser.add_argument("--resolution", action="append",
                        help="WIDTHxHEIGHT of the overhead camera (a copy of the cell data); repeatable; "
                             "default: the cell as it is and 640x480")
    args = parser.parse_args()
    resolutions = args.resolution or [None, "640x480"]
    with tempfile.TemporaryDirectory() as workdir:
        for resolution in resolutions:
            run(resolution, args.layouts, args.bricks, args.min_distance, Path(workdir))


if __name__ == "__main__":
    main()
