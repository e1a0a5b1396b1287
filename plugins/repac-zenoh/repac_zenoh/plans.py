"""Plans and missions as the data a cell reads (the cell checks them against its own skills)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from repac_core import PlanError
from repac_core.errors import MissionError
from repac_core.files import read_yaml
from repac_core.plan import ActionPlan, Ref

from .errors import InputFileError


def _read(path: Path, kind: str, invalid: Any) -> Any:
    """The YAML in a plan or mission file; a missing or unreadable file names the file and its kind."""
    try:
        with path.open(encoding="utf-8"):
            pass
    except OSError as error:
        raise InputFileError(kind, path, f"cannot read it ({error.strerror or error})") from error
    return read_yaml(path, invalid, kind)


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
        data = _read(path, "plan", lambda problem: PlanError(str(path), [problem]))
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
        data = _read(path, "mission", lambda problem: MissionError(f"mission file {path}: {problem}"))
        if not isinstance(data, dict):
            raise MissionError(f"mission file {path}: must hold a mapping (name, goal)")
        return {"name": path.stem, **data}, str(path)
    if isinstance(mission, Mapping):
        return dict(mission), "<mission>"
    raise MissionError(f"<mission>: expected mission data or a file, got {type(mission).__name__}")
