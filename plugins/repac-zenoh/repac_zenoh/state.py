"""Plain-data views of tasks, events and blackboard changes: what a cell publishes and replies."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from repac_core import StatusEvent
from repac_core.task import Progress, Task


def task_state(task: Task) -> dict[str, Any]:
    """Everything a client needs to mirror a task (ids of the steps, so it can say which were done)."""
    return {
        "id": task.id, "plan": task.plan.name, "status": str(task.status),
        "current_step": task.current_step, "steps": [step.id for step in task.plan.steps],
        "results": task.results, "failure": asdict(task.failure) if task.failure else None,
        "started": task.started, "finished": task.finished,
    }


def status_event(event: StatusEvent) -> dict[str, Any]:
    return {"skill": event.skill, "from": event.from_state.value, "to": event.to_state.value,
            "time": event.time, "detail": event.detail, "error": event.error}


def progress(item: Progress) -> dict[str, Any]:
    return asdict(item)


def changes(items: list[Any]) -> list[dict[str, Any]]:
    """Blackboard changes: kind, object id, the object before and after (None when absent)."""
    return [{"kind": str(getattr(c.kind, "value", c.kind)), "id": c.id,
             "before": c.before.to_dict() if c.before else None,
             "after": c.after.to_dict() if c.after else None} for c in items]


def config_view(config: Any) -> dict[str, Any]:
    return {"name": config.name, "stage": config.stage, "robot": config.robot,
            "robot_config": config.robot_config, "components": config.components, "source": config.source}
