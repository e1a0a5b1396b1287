"""Order picking at stage 3 (plugins/repac-app-sorting): success rate, simulated time per brick,
and mission -> plan time against the raw planner on the same files.

For orders of 4, 8 and 16 bricks, over 20 seeded layouts each (24 mixed bricks scattered by
the seed; the order drawn with the same seed from what lies there, packed into the order
trays in turn): the whole stage-3 run -- survey with the camera, the mission "every open
order is complete" planned with Fast Downward and executed with execution monitoring --
judged in the simulation (every ordered brick in its compartment, of its type and colour,
no other brick moved).

Planning: after the survey, before the mission runs, repac's mission -> action plan call
(mission check, KB -> problem, files, the backend, plan parse and check) and Fast Downward's
own command line on the same domain and problem files, after one warm-up call, ``REPEAT``
times each, interleaved in alternating order; the ratio of the medians per layout, and its
median per size.

Targets: 20/20 for 4 and 8 bricks; planning within 1.2x the raw backend.
``--layouts N`` runs fewer layouts (the figures then say so).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import yaml  # noqa: E402
from _timing import verdict  # noqa: E402
from repac_app_sorting.data import Files, find_data_folder  # noqa: E402
from repac_app_sorting.run import SortingRun  # noqa: E402
from repac_planners.backends import FastDownward  # noqa: E402

from repac_core import SkillsManager  # noqa: E402

SIZES = (4, 8, 16)
TARGET_RATE = {4: 1.0, 8: 1.0}
TARGET_PLANNING = 1.2
REPEAT = 3


def random_order(cell_data, size: int, seed: int) -> dict:
    """``size`` bricks drawn (seeded) from the layout's loose bricks, packed into the trays in turn."""
    kinds = [(b["type"], b["colour"]) for b in cell_data.layout["loose"]["bricks"] for _ in range(b["count"])]
    rng = np.random.default_rng(1000 + seed)
    drawn = [kinds[i] for i in rng.choice(len(kinds), size, replace=False)]
    trays = [(t["name"], t["grid"][0] * t["grid"][1]) for t in cell_data.layout["trays"] if t.get("set") is None]
    orders, start = [], 0
    for number, (tray, room) in enumerate(trays, 1):
        part = drawn[start:start + room]
        start += room
        if not part:
            break
        counts: dict[tuple[str, str], int] = {}
        for kind in part:
            counts[kind] = counts.get(kind, 0) + 1
        orders.append({"id": f"order_{number}", "tray": tray,
                       "items": [{"type": t, "colour": c, "quantity": n} for (t, c), n in counts.items()]})
    return {"orders": orders}


def raw_backend(planner, last) -> float:
    """Fast Downward's own command line on the domain and problem repac wrote for ``last``; wall seconds."""
    with tempfile.TemporaryDirectory(prefix="bench-raw-") as work:
        command = FastDownward().command((planner.workdir / "domain.pddl").resolve(), last.problem_file.resolve(),
                                         Path(work) / "plan")
        start = time.perf_counter()
        result = subprocess.run(command, cwd=work, capture_output=True, text=True, timeout=300)
        wall = time.perf_counter() - start
        steps = sum(1 for line in (Path(work) / "plan").read_text().splitlines() if line.startswith("("))
    if result.returncode != 0 or steps != len(last.actions):
        raise SystemExit(f"the raw backend's plan differs from repac's: exit {result.returncode}, {steps} vs "
                         f"{len(last.actions)} actions")
    return wall


class PlanningTimes:
    """``before_mission``: repac's planning call and the raw backend, interleaved, on the KB after the survey."""

    def __init__(self) -> None:
        self.repac: list[float] = []
        self.raw: list[float] = []

    def __call__(self, app, mission) -> None:
        repac, raw = [], []
        last = app.planner.plan(mission)  # warm-up; writes the problem file the raw runs read
        for i in range(2 * REPEAT):  # alternate which goes first, so neither gains from the order
            if i % 2 == (i // 2) % 2:
                start = time.perf_counter()
                last = app.planner.plan(mission)
                repac.append(time.perf_counter() - start)
            else:
                raw.append(raw_backend(app.planner, last))
        self.repac.append(statistics.median(repac))
        self.raw.append(statistics.median(raw))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--layouts", type=int, default=20, help="seeded layouts per order size (default 20)")
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="order sizes (bricks)")
    args = parser.parse_args()
    manager = SkillsManager()
    manager.load()
    files = Files(find_data_folder())
    rows, ok = [], True
    with tempfile.TemporaryDirectory(prefix="bench-sorting-") as tmp:
        tmp_path = Path(tmp)
        for size in args.sizes:
            passed, per_brick, failures, times = 0, [], [], PlanningTimes()
            for seed in range(args.layouts):
                workdir = tmp_path / f"plans-{size}-{seed}"
                order = tmp_path / f"order-{size}-{seed}.yaml"
                run = SortingRun(manager, files, files.example_order, 3, tmp_path / "bb.sqlite", seed,
                                 out=lambda text: None, workdir=workdir)
                order.write_text(yaml.safe_dump(random_order(run.cell_data, size, seed)), encoding="utf-8")
                run = SortingRun(manager, files, order, 3, tmp_path / "bb.sqlite", seed, out=lambda text: None,
                                 workdir=workdir, before_mission=times)
                result = run.run()
                passed += result.ok
                if not result.ok:
                    failures.append(seed)
                per_brick.append(result.simulated / size)
                planned, raw = times.repac[-1], times.raw[-1]
                print(f"  {size:2} bricks, seed {seed:2}: {'PASS' if result.ok else 'FAIL'}, "
                      f"{result.simulated / size:.2f} s simulated per brick, planning {planned:.3f} s "
                      f"(raw {raw:.3f} s, {planned / raw:.2f}x), {len(run.report.attempts)} attempt(s)", flush=True)
            ratios = [a / b for a, b in zip(times.repac, times.raw, strict=True)]
            rows.append((size, passed, per_brick, times.repac, times.raw, ratios, failures))
    print(f"\norder picking, stage 3, {args.layouts} seeded layouts per size ({sys.platform}, "
          f"{os.cpu_count()} CPUs)")
    print(f"{'bricks':>6} {'success':>8} {'sim s/brick':>12} {'plan repac s':>13} {'raw FD s':>9} {'ratio':>6}")
    for size, passed, per_brick, repac_s, raw_s, ratios, failures in rows:
        print(f"{size:>6} {passed:>4}/{args.layouts:<3} {statistics.median(per_brick):>12.2f} "
              f"{statistics.median(repac_s):>13.3f} {statistics.median(raw_s):>9.3f} "
              f"{statistics.median(ratios):>5.2f}x" + (f"  (failed seeds: {failures})" if failures else ""))
    for size, passed, _, _, _, ratios, _ in rows:
        if size in TARGET_RATE:
            hit = passed >= TARGET_RATE[size] * args.layouts
            ok &= hit
            print(verdict(hit, f"{size} bricks: {passed}/{args.layouts} orders filled (target "
                               f"{TARGET_RATE[size] * args.layouts:.0f}/{args.layouts})"))
        hit = statistics.median(ratios) <= TARGET_PLANNING
        ok &= hit
        print(verdict(hit, f"{size} bricks: mission -> plan {statistics.median(ratios):.2f}x the raw backend "
                           f"(target <= {TARGET_PLANNING}x)"))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
