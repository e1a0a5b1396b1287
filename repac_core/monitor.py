"""Execution monitoring (stage 3): plan, run, and when the world disagrees, look again and replan.

A step that fails (a grasp misses, a precondition no longer holds) or a plan that
ends without the goal holding makes the runner refresh the world (run the
configured perception plan, which writes what it sees to the blackboard and so to
the KB) and plan again, up to a configured number of attempts.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from .mission import Mission
from .plan import ActionPlan
from .planning import PlanResult, TaskPlanner
from .task import Task, TaskStatus


@dataclass
class Attempt:
    number: int
    plan: PlanResult
    task: Task | None = None
    outcome: str = ""  # "done", "step failed: ...", "goal not reached: ...", "stopped"


@dataclass
class MissionReport:
    mission: Mission
    attempts: list[Attempt] = field(default_factory=list)
    achieved: bool = False

    def summary(self) -> str:
        lines = [f"mission {self.mission.name!r}: {'achieved' if self.achieved else 'NOT achieved'} "
                 f"after {len(self.attempts)} attempt(s)"]
        for attempt in self.attempts:
            lines.append(f"  attempt {attempt.number}: {len(attempt.plan.plan.steps)} step(s) planned in "
                         f"{attempt.plan.seconds:.2f} s by {attempt.plan.backend}; {attempt.outcome}")
        return "\n".join(lines)


class MissionRunner:
    """Runs missions on an application: ``run_plan(plan) -> Task`` executes a plan."""

    def __init__(self, planner: TaskPlanner, run_plan: Callable[[ActionPlan], Task],
                 refresh: ActionPlan | None = None, attempts: int = 3,
                 on_event: Callable[[str], None] | None = None) -> None:
        self.planner, self.run_plan, self.refresh = planner, run_plan, refresh
        self.attempts = attempts
        self.on_event = on_event or (lambda message: None)

    def run(self, mission: Mission, backend: str | None = None) -> MissionReport:
        report = MissionReport(mission)
        for number in range(1, self.attempts + 1):
            result = self.planner.plan(mission, backend)
            attempt = Attempt(number, result)
            report.attempts.append(attempt)
            self.on_event(f"attempt {number}: planned {len(result.plan.steps)} step(s) in {result.seconds:.2f} s")
            task = attempt.task = self.run_plan(result.plan)
            if task.status is TaskStatus.STOPPED:
                attempt.outcome = "stopped"
                return report
            unmet = mission.unmet(self.planner.kb.holds)
            if task.status is TaskStatus.DONE and not unmet:
                attempt.outcome = "done: the goal holds"
                report.achieved = True
                return report
            attempt.outcome = (f"step failed: {task.failure}" if task.status is TaskStatus.FAILED
                               else f"goal not reached: {', '.join(unmet[:5])}")
            self.on_event(f"attempt {number}: {attempt.outcome}")
            if number < self.attempts and self.refresh is not None:
                self.on_event("refreshing the world before planning again")
                self.run_plan(self.refresh)
        return report
