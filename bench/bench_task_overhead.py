"""Task-controller overhead per step of a 1,000-step plan of no-op skills.

Measured: an ``Application`` (skills manager holding only a no-op
``PrimitiveSkill``, registered by an in-memory plugin module) runs a parsed plan of
1,000 steps of that skill: the time from ``submit`` until ``task.wait()`` returns,
per step. The plan is parsed once, outside the clock; one warm-up task starts the
robot controller's worker thread first.

Baseline, in the same run: the same no-op skill's ``run()`` called 1,000 times in a
loop on one instance, so the ratio shows what the robot and task controllers add
(a fresh instance per step is printed for information).

Each figure is the median of 5 runs. Target: <= 200 us per step (absolute).
"""

from __future__ import annotations

import time
import types
from collections.abc import Callable

from _timing import Noop, median_of, verdict

from repac_core import SkillsManager, hookimpl
from repac_core.app import Application
from repac_core.task import TaskStatus

STEPS = 1_000
TARGET_US = 200.0


def plugin() -> types.ModuleType:
    module = types.ModuleType("bench_noop_plugin")

    @hookimpl
    def repac_register_skills(register: Callable[[type], None]) -> None:
        register(Noop)

    module.repac_register_skills = repac_register_skills  # type: ignore[attr-defined]
    return module


def controller_run(app: Application, plan: object) -> float:
    start = time.perf_counter()
    task = app.submit(plan)  # type: ignore[arg-type]
    status = task.wait(60)
    seconds = time.perf_counter() - start
    if status is not TaskStatus.DONE or len(task.results) != STEPS:
        raise RuntimeError(f"task ended {status} with {len(task.results)} results: {task.failure}")
    return seconds


def direct_run(make: Callable[[], Noop]) -> float:
    start = time.perf_counter()
    for _ in range(STEPS):
        make().run()
    return time.perf_counter() - start


def main() -> None:
    app = Application(manager=SkillsManager([plugin()], installed=False))
    try:
        start = time.perf_counter()
        plan = app.parse_plan({"name": "noops", "steps": [{"skill": "noop"}] * STEPS})
        parse = time.perf_counter() - start
        controller_run(app, plan)  # warm up: starts the worker thread
        controller, _ = median_of(lambda: controller_run(app, plan))
    finally:
        app.close()
    one = Noop()
    direct, _ = median_of(lambda: direct_run(lambda: one))
    fresh, _ = median_of(lambda: direct_run(Noop))

    per_step, base = controller / STEPS * 1e6, direct / STEPS * 1e6
    print(f"bench_task_overhead: {STEPS}-step plan of no-op skills (median of 5, us per step)")
    print(f"  Application.submit + wait   {per_step:8.1f} us/step  (target <= {TARGET_US:.0f} us)")
    print(f"  skill.run() in a loop       {base:8.1f} us/step  controller / direct = {per_step / base:.1f}x")
    print(f"    (for information: a fresh instance per run() {fresh / STEPS * 1e6:.1f} us/step; "
          f"parsing the plan {parse * 1e3:.1f} ms, not timed above)")
    print(f"  controller overhead         {per_step - base:8.1f} us/step")
    print(verdict(per_step <= TARGET_US, f"task controller <= {TARGET_US:.0f} us per step ({per_step:.1f} us)"))


if __name__ == "__main__":
    main()
