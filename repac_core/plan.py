"""Action plans: ordered skill calls, loaded from YAML and checked before anything runs.

A plan file looks like::

    name: tower
    description: stack three 2x2 bricks
    steps:
      - id: home
        skill: move_joints
        parameters: {joints: [0, 0, 0, 0, 0, 0], velocity: 0.5}
      - id: grip
        skill: grip
        parameters: {width: $home.width}   # an earlier step's result

A string starting with ``$`` refers to a result of an earlier step
(``$step_id.result_name``); write ``$$`` for a literal leading dollar sign.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .description import SkillDescription
from .errors import PlanError, UnknownSkillError
from .files import read_yaml
from .values import assignable, check_value

Describe = Callable[[str], SkillDescription]
_REF = re.compile(r"^\$([A-Za-z_][A-Za-z0-9_-]*)\.([A-Za-z_][A-Za-z0-9_]*)$")
_STEP_KEYS = {"id", "skill", "parameters", "description", "metadata"}


@dataclass(frozen=True)
class Ref:
    """A parameter value taken from an earlier step's result."""

    step: str
    result: str

    def __str__(self) -> str:
        return f"${self.step}.{self.result}"


@dataclass(frozen=True)
class Step:
    id: str
    skill: str
    parameters: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)  # free data for tools; repac ignores it

    def resolve(self, results: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
        """The parameters with references replaced by earlier steps' results."""
        return {k: results[v.step][v.result] if isinstance(v, Ref) else v
                for k, v in self.parameters.items()}


@dataclass(frozen=True)
class ActionPlan:
    name: str
    steps: tuple[Step, ...]
    source: str = "<plan>"
    description: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)  # free data for tools; repac ignores it

    @property
    def skills(self) -> list[str]:
        """The skill names the plan uses, in order of first use."""
        return list(dict.fromkeys(s.skill for s in self.steps))


_PLAN_KEYS = frozenset({"name", "description", "steps", "metadata"})


def load_plan(path: str | Path, describe: Describe) -> ActionPlan:
    """Read and check a plan file; raises :class:`PlanError` naming file, step and field."""
    path = Path(path)
    data = read_yaml(path, lambda problem: PlanError(str(path), [problem]), "plan")
    return parse_plan(data, describe, source=str(path), default_name=path.stem)


def parse_plan(data: Any, describe: Describe, source: str = "<plan>", default_name: str = "plan") -> ActionPlan:
    """Check plan data (a mapping with ``steps``, or a bare list of steps)."""
    if isinstance(data, list):
        data = {"steps": data}
    if not isinstance(data, dict):
        raise PlanError(source, ["expected a mapping with 'steps' (or a list of steps)"])
    unknown = set(data) - _PLAN_KEYS
    if unknown:
        raise PlanError(source, [f"unknown key(s) {', '.join(sorted(map(str, unknown)))} "
                                 f"(keys: {', '.join(sorted(_PLAN_KEYS))})"])
    raw_steps = data.get("steps")
    if not isinstance(raw_steps, list) or not raw_steps:
        raise PlanError(source, ["'steps' must be a non-empty list"])
    checker = _Checker(describe)
    steps = tuple(checker.step(index, raw) for index, raw in enumerate(raw_steps))
    if checker.problems:
        raise PlanError(source, checker.problems)
    metadata = data.get("metadata") or {}
    if not isinstance(metadata, dict):
        raise PlanError(source, ["'metadata' must be a mapping"])
    return ActionPlan(str(data.get("name", default_name)), steps, source, str(data.get("description", "")),
                      metadata)


class _Checker:
    """Checks steps one by one, collecting every problem (not just the first)."""

    def __init__(self, describe: Describe) -> None:
        self.describe = describe
        self.problems: list[str] = []
        self.earlier: dict[str, SkillDescription | None] = {}

    def step(self, index: int, raw: Any) -> Step:
        where = f"step {index + 1}"
        if not isinstance(raw, dict):
            self.problems.append(f"{where}: expected a mapping with 'skill' and 'parameters'")
            return Step(f"step{index + 1}", "?")
        step_id = str(raw.get("id", f"step{index + 1}"))
        where = f"step {index + 1} ({step_id!r})"
        for key in sorted(set(raw) - _STEP_KEYS, key=str):
            self.problems.append(f"{where}: unknown field {key!r} (fields: {', '.join(sorted(_STEP_KEYS))})")
        if step_id in self.earlier:
            self.problems.append(f"{where}: field 'id': duplicate step id {step_id!r}")
        skill = raw.get("skill")
        description = None
        if not isinstance(skill, str):
            self.problems.append(f"{where}: field 'skill': missing or not a string")
            skill = "?"
        else:
            try:
                description = self.describe(skill)
            except UnknownSkillError as error:
                self.problems.append(f"{where}: field 'skill': {error}")
        params = raw.get("parameters") or {}
        if not isinstance(params, dict):
            self.problems.append(f"{where}: field 'parameters': expected a mapping")
            params = {}
        checked = self.parameters(where, description, params) if description else dict(params)
        self.earlier[step_id] = description
        metadata = raw.get("metadata") or {}
        if not isinstance(metadata, dict):
            self.problems.append(f"{where}: field 'metadata': expected a mapping")
            metadata = {}
        return Step(step_id, skill, checked, str(raw.get("description", "")), metadata)

    def parameters(self, where: str, description: SkillDescription, params: dict) -> dict[str, Any]:
        declared = {p.name: p for p in description.all_parameters}
        checked: dict[str, Any] = {}
        for name, value in params.items():
            field_name = f"{where}: parameter {name!r}"
            param = declared.get(name)
            if param is None:
                self.problems.append(f"{field_name}: unknown for skill {description.name!r} "
                                     f"(declared: {', '.join(declared) or 'none'})")
                continue
            if isinstance(value, str) and value.startswith("$") and not value.startswith("$$"):
                checked[name] = self.reference(field_name, value, param.type)
                continue
            if isinstance(value, str) and value.startswith("$$"):
                value = value[1:]
            try:
                checked[name] = check_value(param.type, value)
            except ValueError as error:
                self.problems.append(f"{field_name}: {error}")
        for name, param in declared.items():
            if param.required and name not in params:
                self.problems.append(f"{where}: parameter {name!r}: missing (required by {description.name!r}, "
                                     f"type {param.type})")
        return checked

    def reference(self, field_name: str, text: str, wanted: str) -> Ref | None:
        match = _REF.match(text)
        if not match:
            self.problems.append(f"{field_name}: bad reference {text!r} (expected $step_id.result)")
            return None
        ref = Ref(*match.groups())
        if ref.step not in self.earlier:
            self.problems.append(f"{field_name}: reference {text!r}: no earlier step {ref.step!r}")
            return ref
        source = self.earlier[ref.step]
        result = source.result(ref.result) if source else None
        if source and result is None:
            self.problems.append(f"{field_name}: reference {text!r}: skill {source.name!r} has no result "
                                 f"{ref.result!r} (results: {', '.join(r.name for r in source.results) or 'none'})")
        elif result is not None and not assignable(result.type, wanted):
            self.problems.append(f"{field_name}: reference {text!r} gives {result.type}, expected {wanted}")
        return ref
