"""Checks of a loaded plan against the robot, before anything moves (``repac run PLAN --check``).

Loading a plan already checks its skills, parameter types and references. What only
the robot can tell (can the arm reach this pose with this tool orientation?) each
skill class declares as a classmethod::

    @classmethod
    def check_parameters(cls, parameters: Mapping[str, Any], robot: Any) -> list[tuple[str, str]]:
        ...  # (parameter name, reason) for every literal value the robot refuses

It gets the step's literal parameters only (a ``$step.result`` reference is known at
run time, and is checked then, when the skill plans its motion) and must not move
the robot. A skill without the classmethod has nothing to check here.

What needs no robot is checked even without one: a skill class's ``exactly_one_of``
groups (a step must give exactly one parameter of each group, a literal or a reference).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .plan import ActionPlan, Ref


@dataclass(frozen=True)
class StepProblem:
    """One refusal: which step (1-based ``index`` and id), skill, parameter, and why."""

    index: int
    step: str
    skill: str
    parameter: str
    reason: str

    def __str__(self) -> str:
        return f"step {self.index} ({self.step!r}, skill {self.skill!r}): parameter {self.parameter!r}: {self.reason}"


def literal_parameters(parameters: Mapping[str, Any]) -> dict[str, Any]:
    """The parameters known before the plan runs (references to earlier results left out)."""
    return {k: v for k, v in parameters.items() if not isinstance(v, Ref)}


def check_plan(plan: ActionPlan, skill_class: Any, robot: Any) -> tuple[list[StepProblem], int]:
    """Ask each step's skill class about its literal parameters; returns the problems and
    how many steps declared a check. ``skill_class(name)`` gives a skill's class (the
    skills manager's ``skill_class``); ``robot`` may be None (no robot configured: the
    skills' checks then have nothing to ask)."""
    problems: list[StepProblem] = []
    checked = 0
    for index, step in enumerate(plan.steps, start=1):
        cls = skill_class(step.skill)
        for parameter, reason in group_problems(getattr(cls, "exactly_one_of", ()), step.parameters):
            problems.append(StepProblem(index, step.id, step.skill, parameter, reason))
        check = getattr(cls, "check_parameters", None)
        if check is None or robot is None:
            continue
        checked += 1
        for parameter, reason in check(literal_parameters(step.parameters), robot):
            problems.append(StepProblem(index, step.id, step.skill, parameter, reason))
    return problems, checked



def group_problems(groups: Any, parameters: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(parameters, reason) for each ``exactly_one_of`` group the step gives none or several of."""
    found = []
    for group in groups:
        given = [name for name in group if parameters.get(name) is not None]
        if len(given) != 1:
            names = " and ".join(repr(n) for n in group)
            reason = f"gives {' and '.join(given)}" if given else "gives neither"
            found.append(("/".join(group), f"needs exactly one of {names} ({reason})"))
    return found
