"""Plans and missions as the data a cell reads (the cell checks them against its own skills)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from repac_core import PlanError
from repac_core.files import read_yaml
from repac_core.plan import ActionPlan, Ref


def _value(value: Any) -> Any:
    if isinstance(value, Ref):
        return str(value)
    if isinstance(value, str) and value.startswith("$"):
        return "$" + value  # a literal leading dollar sign is written "$$" in plan data
    return value


def plan_data(plan: ActionPlan | Mapping[str, Any] | list | str | Path) -> tuple[Any, str]:
    """(plan data, source name) for a checked plan, raw plan data or a plan file."""
    if isinstance(plan, ActionPlan):
        steps = [{"id": s.id, "skill": s.skill, "parameters": {k: _value(v) for k, v in s.parameters.items()},
                  "description": s.description, "metadata": dict(s.metadata)} for s in plan.steps]
        return ({"name": plan.name, "description": plan.description, "metadata": dict(plan.metadata),
                 "steps": steps}, plan.source)
    if isinstance(plan, (str, Path)):
        path = Path(plan)
        data = read_yaml(path, lambda problem: PlanError(str(path), [problem]), "plan")
        if isinstance(data, dict) and "name" not in data:
            data = {"name": path.stem, **data}
        return data, str(path)
    if isinstance(plan, (Mapping, list)):
        return (dict(plan) if isinstance(plan, Mapping) else list(plan)), "<plan>"
    raise PlanError("<plan>", [f"expected an ActionPlan, plan data or a file, got {type(plan).__name__}"])


def mission_data(mission: Mapping[str, Any] | str | Path) -> tuple[dict[str, Any], str]:
    """(mission data, source name) for mission data or a mission file."""
    if isinstance(mission, (str, Path)):
        path = Path(mission)
        data = read_yaml(path, lambda problem: PlanError(str(path), [problem]), "mission")
        if not isinstance(data, dict):
            raise PlanError(str(path), ["a mission file holds a mapping (name, goal)"])
        return {"name": path.stem, **data}, str(path)
    if isinstance(mission, Mapping):
        return dict(mission), "<mission>"
    raise PlanError("<mission>", [f"expected mission data or a file, got {type(mission).__name__}"])
