"""Check object-centred plans against the blackboard before the robot moves.

The plan loader checks a plan against the skills' descriptions (names, types,
references); this goes on to try the plan out on a *copy* of the blackboard:
every object a step names must be there, of the right type, with the object
parameters the skill reads; every precondition must hold when the step comes;
each step's effects are applied to the copy for the next; ``assign_target``
makes the same choice it will make in the run. The board itself is not touched,
so a plan that would fail half-way fails here, with the blackboard unchanged.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from repac_core import PlanError, RepacError, SkillDescription
from repac_core.blackboard import Blackboard
from repac_core.object_binding import ObjectBinding
from repac_core.plan import ActionPlan, Ref
from repac_skills_lego.skills import AssignTarget, LegoSkillError, ObjectSkill
from repac_skills_lego.world import (
    SUBTYPES,
    ObjectView,
    WorldCopy,
    apply_effects,
    effect_parameters,
    unmet_preconditions,
)

_UNKNOWN = object()  # a value only the run will tell (the result of a step not tried out)


def _known_ids(world: WorldCopy, wanted: str, binding: Any) -> str:
    ids = sorted(o["id"] for o in world.objects.values() if binding.is_a(o["type"], wanted))
    return ", ".join(ids[:10]) + (" ..." if len(ids) > 10 else "") if ids else "none"


def _bind_objects(description: SkillDescription, parameters: dict[str, Any], world: WorldCopy,
                  binding: Any) -> tuple[dict[str, ObjectView], list[str]]:
    """The skill's objects as it will see them (its own parameter names), or the problems."""
    views: dict[str, ObjectView] = {}
    problems: list[str] = []
    touched = effect_parameters(description)
    for spec in description.objects:
        object_id = parameters.get(spec.name, _UNKNOWN)
        if object_id is _UNKNOWN:
            continue
        obj = world.find(object_id)
        if obj is None:
            problems.append(f"object {spec.name!r}: unknown object {object_id!r} "
                            f"(on the blackboard, {spec.type}: {_known_ids(world, spec.type, binding)})")
            continue
        if not binding.is_a(obj["type"], spec.type):
            problems.append(f"object {spec.name!r}: {object_id!r} is a {obj['type']}, "
                            f"but {description.name} needs a {spec.type}")
            continue
        names = {p: binding.name_on_board(description.name, p) for p in (*spec.parameters, *touched[spec.name])}
        lacking = [p for p in spec.parameters if names[p] not in obj]
        if lacking:
            has = ", ".join(k for k in obj if k not in ("id", "type")) or "none"
            problems.append(f"object {object_id!r} ({obj['type']}) lacks parameter(s) "
                            f"{', '.join(map(repr, lacking))} that {description.name} needs (it has: {has})")
            continue
        views[spec.name] = {"id": object_id, "type": obj["type"],
                            **{p: obj.get(on_board) for p, on_board in names.items()}}
    return views, problems


def try_step(skill_class: type, parameters: dict[str, Any], world: WorldCopy, binding: Any) -> tuple[dict, list]:
    """Try one step on ``world``; returns (its results as far as known, problems)."""
    description: SkillDescription = skill_class.description
    if issubclass(skill_class, AssignTarget):
        if any(v is _UNKNOWN for v in parameters.values()):
            return {}, []
        try:
            return AssignTarget.choose(world, {**_defaults(description), **parameters}), []
        except LegoSkillError as error:
            return {}, error.problems
    if not description.objects:
        return {}, []
    views, problems = _bind_objects(description, parameters, world, binding)
    if problems or len(views) < len(description.objects):
        return {}, problems
    problems = unmet_preconditions(description, views)
    if issubclass(skill_class, ObjectSkill):
        problems += skill_class.fit_problems(views, world.find)
    if problems:
        return {}, problems
    apply_effects(description, views)
    for name, reads in effect_parameters(description).items():
        obj = world.objects[views[name]["id"]]
        for p in reads:
            obj[binding.name_on_board(description.name, p)] = views[name].get(p)
    return {}, []


def _defaults(description: SkillDescription) -> dict[str, Any]:
    return {p.name: p.default for p in description.parameters if not p.required}


def check_plans(plans: Sequence[ActionPlan], objects: Iterable[Any], skill_class: Any, binding: Any = None,
                subtypes: dict[str, str] | None = None) -> WorldCopy:
    """Try ``plans`` one after the other on a copy of ``objects`` (blackboard objects or views).

    ``skill_class(name)`` gives a skill's class (the skills manager's
    ``skill_class``). Raises :class:`repac_core.PlanError` naming the plan, the
    step and every problem; returns the world as the plans would leave it.
    """
    binding = binding or ObjectBinding(Blackboard(), subtypes=subtypes or SUBTYPES)  # no aliases
    world = WorldCopy(objects)
    for plan in plans:
        results: dict[str, dict[str, Any]] = {}
        problems: list[str] = []
        for index, step in enumerate(plan.steps):
            parameters = {k: (results.get(v.step, {}).get(v.result, _UNKNOWN) if isinstance(v, Ref) else v)
                          for k, v in step.parameters.items()}
            try:
                cls = skill_class(step.skill)
            except RepacError as error:
                problems.append(f"step {index + 1} ({step.id!r}): {error}")
                continue
            results[step.id], found = try_step(cls, parameters, world, binding)
            problems += [f"step {index + 1} ({step.id!r}, {step.skill}): {p}" for p in found]
            if found:
                break  # later steps depend on this one: their problems would only echo it
        if problems:
            raise PlanError(plan.source, problems)
    return world
