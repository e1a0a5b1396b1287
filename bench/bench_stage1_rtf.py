"""Real-time factor of the stage-1 demo (viewing off) against raw ``mujoco.mj_step``.

Measured: every product plan of the stage-1 demo run through the installed skills
and the Application's robot and task controllers on a freshly built cell, with
viewing off: simulated seconds / wall seconds (planning, IK and the control loop
included; building the cell and loading the plans are not timed).

Baseline, in the same run, on the same compiled model for the same number of
physics steps, raw ``mujoco.mj_step`` in a Python loop:
  * replay: the demo's own actuator commands (recorded in a separate run) fed to
    ``mj_step`` from the same initial state, so the physics does the same work
    (moving arm, contacts, bricks waking up); the cost of copying the recorded
    commands into ``MjData`` is timed separately and subtracted. This is the
    baseline of the target: what the framework adds on top of the physics.
  * at rest (for information): the cell left alone, bricks asleep.

overhead = raw RTF / demo RTF. Each figure is the best of 21 interleaved runs (noise on a shared machine
only ever adds time, as ``timeit`` argues). Why 21: slow spells of this machine last many seconds; in a
recorded series of 31 pairs the ratio of minima over any 7 consecutive pairs ranged 0.89-1.24x (5th-95th
percentile), over 11 pairs 1.09-1.18x, over 21 pairs 1.12-1.14x. The median of the paired ratios and
their range are printed beside it, to show the noise. The process is pinned to one CPU (see
``pin_to_one_cpu``); the main thread only waits while the controller thread runs the demo.
The same ratio by process CPU time is printed beside it (on a busy machine wall time counts
what other processes take; CPU time mostly does not). Target: overhead <= 1.25x (on wall
time). ``--profile [N]`` first prints a cProfile of one demo run on the robot-controller thread (the N costliest functions by own time, 25 by default): where the time goes beside
``mj_step``, for finding what to make cheaper.

Recording overhead (issue 15.1): the same demo with the execution record on (``[record] path``,
every status event, step and result written to SQLite, one transaction per control cycle
with events) against off, interleaved with the runs above: best-of-21 wall time on / off and
process CPU time on / off. Target: <= 1.05x.

    MUJOCO_GL=egl python bench/bench_stage1_rtf.py [--profile [N]]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import tempfile
import threading
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from _timing import verdict  # noqa: E402
from repac_app_lego.demo import prepare, run_products  # noqa: E402
from repac_cell_mujoco import MujocoCell  # noqa: E402

from repac_core import SkillsManager  # noqa: E402
from repac_core.app import Application  # noqa: E402
from repac_core.config import parse_config  # noqa: E402

TARGET = 1.25
RECORD_TARGET = 1.05
REPEAT = 21


class RecordingCell(MujocoCell):
    """The cell, logging the actuator commands and grip force before every physics step."""

    def __init__(self, config):
        self.log: list[tuple[np.ndarray, float]] = []
        super().__init__(config)
        self.log.clear()

    def _step_physics(self, nstep: int) -> None:
        self.log.append((self.mjdata.ctrl.copy(), float(self.model.actuator_forcerange[self._act_grip][1]), nstep))
        super()._step_physics(nstep)


CPU: list[float] = []
"""Process CPU seconds of the last demo_run / replay (the main thread only waits meanwhile)."""


def demo_run(manager: SkillsManager, stage, cls=MujocoCell, record: str | None = None,
             ) -> tuple[float, float, MujocoCell]:
    """Simulated and wall seconds of one demo run on a fresh cell (``record``: its record file)."""
    cell = cls({"data_dir": str(stage.data.folder)})
    config = parse_config({"record": {"path": record}}) if record else None
    app = Application(config, manager=manager, robot=cell)
    try:
        start, cpu = time.perf_counter(), time.process_time()
        rows = run_products(app, cell, stage)
        wall = time.perf_counter() - start
        CPU[:] = [time.process_time() - cpu]
    finally:
        app.close()
    if not all(r.ok for r in rows):
        raise RuntimeError("the demo failed: " + ", ".join(f"{r.product} {r.part.brick}" for r in rows if not r.ok))
    return cell.time, wall, cell


def replay(stage, log, step: bool) -> float:
    """Wall seconds to feed the recorded commands (and step the physics if ``step``)."""
    cell = MujocoCell({"data_dir": str(stage.data.folder)})
    m, d, grip = cell.model, cell.mjdata, cell._act_grip
    start, cpu = time.perf_counter(), time.process_time()
    for ctrl, force, nstep in log:
        d.ctrl[:] = ctrl
        m.actuator_forcerange[grip][0], m.actuator_forcerange[grip][1] = -force, force
        if step:
            mujoco.mj_step(m, d, nstep)
    CPU[:] = [time.process_time() - cpu]
    return time.perf_counter() - start


def at_rest(stage, steps: int) -> float:
    cell = MujocoCell({"data_dir": str(stage.data.folder)})
    start = time.perf_counter()
    mujoco.mj_step(cell.model, cell.mjdata, steps)
    return time.perf_counter() - start


def profile_controller(manager: SkillsManager, stage, top: int) -> None:
    """Print the ``top`` costliest functions of one demo run on the thread that runs the tasks."""
    profile = cProfile.Profile()

    def start(*_) -> None:  # the first event of each thread started while set: profile the controller's only
        if threading.current_thread().name == "repac-robot-controller":
            profile.enable()
        else:
            sys.setprofile(None)

    threading.setprofile(start)
    try:
        demo_run(manager, stage)
    finally:
        threading.setprofile(None)
    print(f"cProfile of one demo run on the robot-controller thread, the {top} costliest functions:")
    pstats.Stats(profile).sort_stats("tottime").print_stats(top)


def pin_to_one_cpu() -> str:
    """Run every thread of this process on one CPU (Linux): both sides alike, and the controller
    thread is not moved between cores mid-run (unpinned, the demo's best of 21 still swung
    0.71-0.76 s from series to series while the raw side held 0.61 s)."""
    if not hasattr(os, "sched_setaffinity"):
        return "not pinned (no sched_setaffinity)"
    cpu = max(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    return f"pinned to CPU {cpu}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", nargs="?", type=int, const=25, metavar="N",
                        help="first print a cProfile of one demo run on the robot-controller thread "
                             "(the N costliest functions, 25 by default)")
    args = parser.parse_args()
    pinned = pin_to_one_cpu()
    manager = SkillsManager()
    manager.load()
    stage = prepare(manager)
    demo_run(manager, stage)  # warm up (imports, caches)
    if args.profile:
        profile_controller(manager, stage, args.profile)
    _, _, recorded = demo_run(manager, stage, RecordingCell)
    log = recorded.log
    steps = sum(n for _, _, n in log)
    step_s = recorded.timestep
    # Interleaved, so that a slow spell of a shared machine hits both sides alike.
    walls, raws, copies, rests, cpus = [], [], [], [], {"demo": [], "raw": [], "copy": [], "record": []}
    recorded_walls: list[float] = []
    record = os.path.join(tempfile.mkdtemp(prefix="bench-record-"), "record.sqlite")
    demo_run(manager, stage, record=record)  # warm up the record's imports and file
    for _ in range(REPEAT):
        sim, wall, _ = demo_run(manager, stage)
        walls.append(wall)
        cpus["demo"] += CPU
        recorded_walls.append(demo_run(manager, stage, record=record)[1])
        cpus["record"] += CPU
        raws.append(replay(stage, log, True))
        cpus["raw"] += CPU
        copies.append(replay(stage, log, False))
        cpus["copy"] += CPU
        rests.append(at_rest(stage, steps))
    wall, raw, copying, rest = min(walls), min(raws), min(copies), min(rests)
    raw_net = raw - copying
    demo_rtf, raw_rtf, rest_rtf = sim / wall, sim / raw_net, sim / rest
    overhead = raw_rtf / demo_rtf
    print(f"bench_stage1_rtf: stage-1 demo ({', '.join(stage.plans)}), viewing off, best of {REPEAT}, {pinned}")
    print(f"  demo through skills + task controller  {sim:7.2f} s simulated ({round(sim / step_s)} physics steps) "
          f"in {wall:.3f} s wall: RTF {demo_rtf:6.1f}x")
    print(f"  raw mj_step replaying its commands     {steps} steps in {raw_net:.3f} s "
          f"({raw:.3f} s minus {copying:.3f} s copying commands): RTF {raw_rtf:6.1f}x, "
          f"{steps / raw_net / 1e3:.0f}k steps/s")
    print(f"  (for information) raw mj_step at rest  {steps} steps in {rest:.3f} s: RTF {rest_rtf:6.1f}x, "
          f"{steps / rest / 1e3:.0f}k steps/s; at-rest RTF / demo RTF = {rest_rtf / demo_rtf:.2f}x")
    paired = sorted(w / (r - c) for w, r, c in zip(walls, raws, copies, strict=True))
    print(f"  overhead = raw RTF / demo RTF          {overhead:.2f}x  (target <= {TARGET}x); "
          f"median of the {REPEAT} paired ratios {paired[REPEAT // 2]:.2f}x, "
          f"range {paired[0]:.2f}-{paired[-1]:.2f}x")
    cpu_overhead = min(cpus["demo"]) / (min(cpus["raw"]) - min(cpus["copy"]))
    print(f"  the same by process CPU time           {cpu_overhead:.2f}x  (best of {REPEAT} each; CPU time leaves "
          "out the time other processes of a busy machine take, wall time does not)")
    record_wall = min(recorded_walls) / wall
    record_cpu = min(cpus["record"]) / min(cpus["demo"])
    events = _events(record)
    print(f"  execution record on / off              {record_wall:.3f}x wall ({min(recorded_walls):.3f} s / "
          f"{wall:.3f} s), {record_cpu:.3f}x CPU time (best of {REPEAT} each; {events} events per demo run "
          f"recorded) (target <= {RECORD_TARGET}x)")
    print(verdict(overhead <= TARGET, f"stage-1 demo overhead over raw mj_step {overhead:.2f}x (target <= {TARGET}x)"))
    print(verdict(record_wall <= RECORD_TARGET, f"execution record overhead {record_wall:.3f}x wall, "
                                                f"{record_cpu:.3f}x CPU (target <= {RECORD_TARGET}x)"))


def _events(record: str) -> int:
    """Events the record holds per demo run (the file holds REPEAT + 1 runs)."""
    import sqlite3

    db = sqlite3.connect(record)
    try:
        return db.execute("SELECT COUNT(*) FROM repac_events").fetchone()[0] // (REPEAT + 1)
    finally:
        db.close()


if __name__ == "__main__":
    main()
