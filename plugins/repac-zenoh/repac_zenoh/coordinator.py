"""Several served cells at once: plans started on each, or one mission planned over all of them,
run concurrently, liveliness watched.

The coordinator owns no robot: each cell runs its own plan on its own controller and
blackboard. When a cell's liveliness token goes away, the coordinator says so at once
(``on_event``) and its report names the steps that cell had done; the other cells go on.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from repac_core.task import TaskStatus

from .client import RemoteCell, RemoteTask
from .multicell import MultiCellOutcome, MultiCellPlan, plan_mission, run_planned


@dataclass(frozen=True)
class CellOutcome:
    """What became of one cell's part: its task's status, the steps done, whether the cell was lost."""

    cell: str
    task: int
    status: TaskStatus
    steps: tuple[str, ...]
    done_steps: tuple[str, ...]
    lost: bool
    failure: str | None = None

    def __str__(self) -> str:
        if self.lost:
            current = next((s for s in self.steps if s not in self.done_steps), "-")
            return (f"cell {self.cell!r} lost during task {self.task} (at step {current!r}); steps done: "
                    f"{', '.join(self.done_steps) or 'none'}")
        why = f": {self.failure}" if self.failure else ""
        return f"cell {self.cell!r}: task {self.task} {self.status} ({len(self.done_steps)}/{len(self.steps)} steps){why}"


class Coordinator:
    """``cells``: name -> connected :class:`RemoteCell`; ``on_event(text)`` hears of losses and rejoins."""

    def __init__(self, cells: Mapping[str, RemoteCell], on_event: Callable[[str], None] | None = None) -> None:
        self.cells = dict(cells)
        self.on_event = on_event or (lambda text: None)
        self.lost_at: dict[str, float] = {}
        for name, cell in self.cells.items():
            cell.on_liveliness(self._watcher(name))

    def _watcher(self, name: str) -> Callable[[bool], None]:
        def changed(alive: bool) -> None:
            if alive:
                self.lost_at.pop(name, None)
                self.on_event(f"cell {name!r} joined")
            else:
                self.lost_at[name] = time.time()
                self.on_event(f"cell {name!r} lost")
        return changed

    def start(self, plans: Mapping[str, Any]) -> dict[str, RemoteTask]:
        """Submit each cell's plan; each cell checks its own (a refused plan raises, naming the cell's error)."""
        unknown = sorted(set(plans) - set(self.cells))
        if unknown:
            from .errors import RemoteError

            raise RemoteError(f"no cell {', '.join(map(repr, unknown))} in this coordinator "
                              f"(cells: {', '.join(self.cells)})")
        return {name: self.cells[name].submit(plan) for name, plan in plans.items()}

    def wait(self, tasks: Mapping[str, RemoteTask], timeout: float | None = None) -> dict[str, CellOutcome]:
        """Wait for every task to end or its cell to be lost; one outcome per cell."""
        deadline = None if timeout is None else time.monotonic() + timeout
        outcomes = {}
        for name, task in tasks.items():
            task.wait(None if deadline is None else max(0.0, deadline - time.monotonic()))
            outcomes[name] = CellOutcome(name, task.id, task.status, tuple(task.steps), tuple(task.done_steps),
                                         task.lost, str(task.failure) if task.failure else None)
        return outcomes

    def run(self, plans: Mapping[str, Any], timeout: float | None = None) -> dict[str, CellOutcome]:
        """Start every cell's plan, then wait for all of them (they run concurrently)."""
        return self.wait(self.start(plans), timeout)

    def plan_mission(self, mission: Any, manager: Any, **options: Any) -> MultiCellPlan:
        """Plan one mission over every cell (:func:`repac_zenoh.multicell.plan_mission`): each cell
        a PDDL object, each action on the cell owning its objects; ``manager`` has the backends."""
        return plan_mission(self.cells, mission, manager, **options)

    def run_mission(self, mission: Any, manager: Any, **options: Any) -> MultiCellOutcome:
        """Plan ``mission`` over every cell, then run it, the cells' steps concurrently; a cell lost
        meanwhile is announced through ``on_event`` and its steps (and those after them) not run."""
        plan = self.plan_mission(mission, manager, **options)
        self.on_event(f"planned {len(plan.steps)} step(s) over {len(self.cells)} cell(s) by {plan.backend} "
                      f"in {plan.seconds:.3f} s")
        return run_planned(self.cells, plan, self.on_event, announce_losses=False)
