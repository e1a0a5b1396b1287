"""One mission over several served cells: planned once (the real planner binary), run concurrently.

:func:`plan_mission` asks every cell for its planning state, builds the combined task
(:mod:`repac_zenoh.combined`), and runs the configured planner backend (Fast Downward,
through repac's backend registry) on it. :func:`run_planned` then runs each action on its
cell as a one-step plan: a step waits only for the steps it depends on -- the previous step
of its own cell, and every earlier step naming one of its objects -- so the cells' steps
run side by side. One thread per cell sends its steps in plan order.

When a cell is lost (its liveliness token goes), its running step is marked ``lost``,
nothing more is sent to it, and every step depending on one of its steps is ``skipped``;
the other cells go on with what does not depend on it. The outcome says which steps
were done, on which cell, and each step's simulated duration (the cell's clock before
and after it), from which the simulated makespan follows.
"""

from __future__ import annotations

import re
import tempfile
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from repac_core.task import TaskStatus

from .client import RemoteCell
from .combined import CellState, CombinedTask, PlannedStep
from .errors import RemoteError
from .plans import mission_data


@dataclass
class StepRun:
    """A planned step and what became of it."""

    planned: PlannedStep
    after: tuple[int, ...]  # indices of the steps it waits for
    status: str = "waiting"  # waiting, running, done, failed, lost, skipped
    simulated: float | None = None  # s of the cell's clock the step took
    wall: tuple[float, float] | None = None  # perf_counter at submit and at the end
    failure: str | None = None
    ended: threading.Event = field(default_factory=threading.Event)


@dataclass
class MultiCellPlan:
    task: CombinedTask
    steps: list[StepRun]
    backend: str
    seconds: float  # planning, the cells' queries included
    domain_file: Path
    problem_file: Path


@dataclass
class MultiCellOutcome:
    """What became of a multi-cell mission: every step's status, the cells lost."""

    plan: MultiCellPlan
    lost: list[str]
    wall: float

    @property
    def achieved(self) -> bool:
        return not self.lost and all(s.status == "done" for s in self.plan.steps)

    def done(self, cell: str | None = None) -> list[str]:
        return [s.planned.step["id"] for s in self.plan.steps
                if s.status == "done" and (cell is None or s.planned.cell == cell)]

    def makespan(self) -> float | None:
        """Simulated makespan of the run's schedule: each step starts when the steps it waited
        for have ended; durations are the cells' own clocks (None if a duration is unknown)."""
        return schedule_length(self.plan.steps)

    def sequential(self) -> float | None:
        """The same steps one after the other (one cell doing every job): the sum of the durations."""
        durations = [s.simulated for s in self.plan.steps]
        return None if any(d is None for d in durations) else float(sum(durations))  # type: ignore[arg-type]

    def summary(self) -> str:
        lines = []
        for cell in sorted({s.planned.cell for s in self.plan.steps}):
            mine = [s for s in self.plan.steps if s.planned.cell == cell]
            done = [s.planned.step["id"] for s in mine if s.status == "done"]
            state = "LOST" if cell in self.lost else ("done" if len(done) == len(mine) else "not done")
            others = ", ".join(f"{s.planned.step['id']} {s.status}" for s in mine if s.status != "done")
            lines.append(f"cell {cell!r} {state}: {len(done)}/{len(mine)} steps done "
                         f"({', '.join(done) or 'none'})" + (f"; {others}" if others else ""))
        verdict = "achieved" if self.achieved else "not achieved"
        return f"mission {verdict} on {len({s.planned.cell for s in self.plan.steps})} cell(s)\n" + "\n".join(lines)


def schedule_length(steps: list[StepRun]) -> float | None:
    ends: dict[int, float] = {}
    for run in steps:
        if run.simulated is None:
            return None
        ends[run.planned.index] = max((ends[i] for i in run.after), default=0.0) + run.simulated
    return max(ends.values(), default=0.0)


def dependencies(steps: list[PlannedStep], sequential: bool = False) -> list[tuple[int, ...]]:
    """For each step, the earlier steps it waits for: the previous one of its cell, and each
    earlier step sharing an object with it (``sequential``: simply the previous step)."""
    out = []
    for i, step in enumerate(steps):
        if sequential:
            out.append((i - 1,) if i else ())
            continue
        same = [j for j in range(i) if steps[j].cell == step.cell]
        shared = [j for j in range(i) if steps[j].cell != step.cell and set(steps[j].names) & set(step.names)]
        out.append(tuple(sorted(set(same[-1:] + shared))))
    return out


def plan_mission(cells: Mapping[str, RemoteCell], mission: Any, manager: Any, *, backend: str | None = None,
                 timeout: float = 60.0, workdir: str | Path | None = None,
                 sequential: bool = False) -> MultiCellPlan:
    """Plan ``mission`` (data or file) once over every cell; ``manager`` has the planner backends."""
    started = time.perf_counter()
    data, _ = mission_data(mission)
    states = {name: CellState.from_reply(name, cell.planning(data)) for name, cell in cells.items()}
    task = CombinedTask(states, re.sub(r"[^A-Za-z0-9_-]", "-", str(data.get("name", "mission"))).strip("-") or "mission")
    name = backend or data.get("backend") or "fast_downward"
    folder = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="repac-cells-plan-"))
    planned = solve(task, manager, name, timeout, folder)
    steps = [StepRun(p, after) for p, after in zip(planned, dependencies(planned, sequential), strict=True)]
    return MultiCellPlan(task, steps, name, time.perf_counter() - started, folder / "domain.pddl",
                         folder / "problem.pddl")


def solve(task: CombinedTask, manager: Any, backend: str = "fast_downward", timeout: float = 60.0,
          folder: str | Path | None = None) -> list[PlannedStep]:
    """Write the combined domain and problem into ``folder`` (``domain.pddl``, ``problem.pddl``),
    run the registered planner ``backend`` on them, and return the plan as each cell's steps."""
    entry = manager.planners.get(backend)
    if entry is None:
        raise RemoteError(f"planner backend {backend!r} is not installed (installed: "
                          f"{', '.join(sorted(manager.planners)) or 'none'})")
    folder = Path(folder) if folder else Path(tempfile.mkdtemp(prefix="repac-cells-plan-"))
    folder.mkdir(parents=True, exist_ok=True)
    domain_file, problem_file = folder / "domain.pddl", folder / "problem.pddl"
    domain_file.write_text(task.domain_text, encoding="utf-8")
    problem_file.write_text(task.problem_text, encoding="utf-8")
    lines = entry.value({}).solve(domain_file, problem_file, timeout)
    return [task.step(i, line) for i, line in enumerate(lines)]


def run_planned(cells: Mapping[str, RemoteCell], plan: MultiCellPlan,
                on_event: Callable[[str], None] | None = None, announce_losses: bool = True) -> MultiCellOutcome:
    """Run every step on its cell, concurrently across cells; returns when every step has ended
    (done, failed, lost or skipped). ``on_event`` hears each step's end and, with
    ``announce_losses``, each cell lost (a :class:`Coordinator` announces those itself)."""
    say = on_event or (lambda text: None)
    lost: list[str] = []
    unwatch = []
    for name, cell in cells.items():
        def changed(alive: bool, name: str = name) -> None:
            if not alive:
                lost.append(name)
                if announce_losses:
                    say(f"cell {name!r} lost")
        unwatch.append(cell.on_liveliness(changed))
    started = time.perf_counter()
    threads = [threading.Thread(target=_run_cell, args=(cells[name], name, plan.steps, say, lost),
                                name=f"repac-cells-{name}", daemon=True)
               for name in dict.fromkeys(s.planned.cell for s in plan.steps)]
    try:
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    finally:
        for stop in unwatch:
            stop()
    return MultiCellOutcome(plan, list(dict.fromkeys(lost)), time.perf_counter() - started)


def _run_cell(cell: RemoteCell, name: str, steps: list[StepRun], say: Callable[[str], None],
              lost: list[str]) -> None:
    by_index = {s.planned.index: s for s in steps}
    for run in (s for s in steps if s.planned.cell == name):
        try:
            for index in run.after:
                by_index[index].ended.wait()
            blocked = [by_index[i].planned.step["id"] for i in run.after if by_index[i].status != "done"]
            if blocked or name in lost:
                run.status, run.failure = "skipped", (f"after {', '.join(blocked)}" if blocked else "cell lost")
            else:
                _run_step(cell, run, say)
        except Exception as error:  # noqa: BLE001 - the other cells' steps must never wait for ever
            run.status, run.failure = "failed", f"{type(error).__name__}: {error}"
        finally:
            run.ended.set()


def _run_step(cell: RemoteCell, run: StepRun, say: Callable[[str], None]) -> None:
    step = run.planned
    try:
        before, begun = cell.clock(), time.perf_counter()
        run.status = "running"
        task = cell.run({"name": step.step["id"], "steps": [step.step]})
        run.wall = (begun, time.perf_counter())
        if task.lost:
            run.status = "lost"
        elif task.status is TaskStatus.DONE:
            after = cell.clock()
            run.status = "done"
            run.simulated = (after - before) if before is not None and after is not None else None
        else:
            run.status, run.failure = "failed", str(task.failure or task.status)
    except RemoteError as error:  # the cell went away between two queries, or refused the step
        run.status, run.failure = ("lost" if not cell.alive else "failed"), str(error)
    say(f"{step.cell}: {step.step['id']} ({step.step['skill']} "
        f"{' '.join(str(v) for v in step.step['parameters'].values())}) {run.status}"
        + (f" ({run.simulated:.2f} s simulated)" if run.simulated is not None else "")
        + (f": {run.failure}" if run.failure and run.status == "failed" else ""))
