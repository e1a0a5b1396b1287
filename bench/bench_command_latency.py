"""Command latency: a hold of the running skill while its routine blocks for 10 s (issue 11.3).

Measured: an ``Application`` runs a one-step plan; once the step's ``on_execute`` is
inside a call that blocks for 10 s (``time.sleep``-like: an ``Event.wait(10)``), the
main thread waits a random 0-30 ms (so that the hold lands anywhere in the overrun,
also before the watchdog's grace has passed) and calls ``task.hold()``; the latency is
the time until the skill's HOLDING status event (the hold accepted by the state table
and published). The first sample lets the routine block its whole 10 s; the others
release it once the hold was answered, to keep the run short (the latency does not
depend on how long the routine goes on blocking after it).

Baseline, in the same run: the same measurement with a well-behaved routine that
returns at once every cycle (the stage-1 demo's kind), where the task controller
applies the hold at the next cycle.

Target: < 50 ms (absolute) with the blocking routine. Median and worst of 15 samples each.

    python bench/bench_command_latency.py
"""

from __future__ import annotations

import random
import statistics
import threading
import time
import types
from collections.abc import Callable

from _timing import verdict

from repac_core import PrimitiveSkill, SkillDescription, SkillsManager, State, hookimpl
from repac_core.app import Application
from repac_core.task import TaskStatus

BLOCK = 10.0
SAMPLES = 15
TARGET_MS = 50.0


class WellBehaved(PrimitiveSkill):
    description = SkillDescription("well_behaved", "one short cycle after another until stopped")

    def on_execute(self) -> bool:
        entered.set()
        return False


class Blocking(PrimitiveSkill):
    description = SkillDescription("blocking", "blocks for 10 s in on_execute")

    def on_execute(self) -> bool:
        entered.set()
        release.wait(BLOCK)
        return False


entered, release = threading.Event(), threading.Event()


def plugin() -> types.ModuleType:
    module = types.ModuleType("bench_latency_plugin")

    @hookimpl
    def repac_register_skills(register: Callable[[type], None]) -> None:
        register(WellBehaved)
        register(Blocking)

    module.repac_register_skills = repac_register_skills  # type: ignore[attr-defined]
    return module


def sample(app: Application, skill: str, rng: random.Random, full_block: bool = False) -> float:
    """Seconds from ``task.hold()`` to the HOLDING event, once the routine is running."""
    holding, when = threading.Event(), []

    def observe(event) -> None:
        if event.to_state is State.HOLDING and not holding.is_set():
            when.append(time.perf_counter())
            holding.set()

    entered.clear()
    release.clear()
    app.context.observers.append(observe)
    try:
        task = app.submit(app.parse_plan({"steps": [{"skill": skill}]}))
        if not entered.wait(30):
            raise RuntimeError(f"{skill} never entered EXECUTE")
        time.sleep(rng.uniform(0, 0.03))
        start = time.perf_counter()
        task.hold()
        if not holding.wait(BLOCK + 30):
            raise RuntimeError(f"the hold of {skill} was never answered")
        if not full_block:
            release.set()
        if task.wait_until(TaskStatus.HELD, timeout=BLOCK + 30) is not TaskStatus.HELD:
            raise RuntimeError(f"{skill} did not reach HELD: {task.status} {task.failure}")
        task.stop()
        task.wait(30)
        return when[0] - start
    finally:
        release.set()
        app.context.observers.remove(observe)


def summary(samples: list[float]) -> tuple[float, float]:
    return statistics.median(samples) * 1e3, max(samples) * 1e3


def main() -> None:
    rng = random.Random(11)
    app = Application(manager=SkillsManager([plugin()], installed=False))
    try:
        sample(app, "well_behaved", rng)  # warm up: starts the worker and watchdog threads
        base = [sample(app, "well_behaved", rng) for _ in range(SAMPLES)]
        blocked = [sample(app, "blocking", rng, full_block=True)]
        blocked += [sample(app, "blocking", rng) for _ in range(SAMPLES - 1)]
    finally:
        app.close()
    base_median, base_max = summary(base)
    median, worst = summary(blocked)
    print(f"bench_command_latency: hold of the running skill, Task.hold() to its HOLDING event "
          f"({SAMPLES} samples each, hold 0-30 ms into the routine's cycle)")
    print(f"  well-behaved routine (baseline)   median {base_median:7.3f} ms   worst {base_max:7.3f} ms")
    print(f"  routine blocking for {BLOCK:g} s       median {median:7.3f} ms   worst {worst:7.3f} ms   "
          f"median ratio to the baseline {median / base_median:.0f}x")
    print(verdict(worst < TARGET_MS, f"hold answered within {TARGET_MS:g} ms while a routine blocks "
                                     f"(worst {worst:.1f} ms of {SAMPLES})"))


if __name__ == "__main__":
    main()
