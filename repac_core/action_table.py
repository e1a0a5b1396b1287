"""Which skill carries out each PDDL action, and how its parameters map (stage 3).

Configured in the planner component; an action whose skill has its name needs no
entry, and each action parameter goes to the skill parameter of the same name
unless the table says otherwise::

    [components.planner.actions.take-from-conveyor]
    skill = "pick_part"                                  # the skill that carries it out
    parameters = { part = "part", conveyor = "source" }  # action parameter -> skill parameter
    values = { speed = 0.2 }                             # further skill parameters, fixed
    types = { conveyor = "conveyor" }                    # planning types narrower than the skill's

An action parameter mapped to ``""`` is not passed to the skill. ``types`` is the
application's planning view of an action: a parameter's type in the domain,
narrower than the skill's object type (the LEGO refill picks only from an
``area``). ``repac domain generate`` writes the actions with these names and
types, and the domain must declare each such parameter with that type. The whole table
is checked against the domain and the installed skills when the application
starts, before any planner runs: an action with no skill, a parameter with no
counterpart, a type that does not fit, each one message naming the action and
the field.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from .description import SkillDescription
from .errors import PlanningError, RepacError
from .pddl import Action, Domain
from .symbols import SymbolMap

#: Skill parameter types that can take a PDDL object's name.
_NAME_TYPES = ("str", "object", "any")
WHERE = "actions"  # under [components.planner], which the configuration error names


@dataclass(frozen=True)
class ActionBinding:
    """One action's skill and parameter mapping."""

    action: str
    skill: str
    parameters: Mapping[str, str]  # action parameter (no '?') -> skill parameter ("" = not passed)
    values: Mapping[str, Any] = field(default_factory=dict)
    types: Mapping[str, str] = field(default_factory=dict)  # action parameter -> its planning type

    def step(self, arguments: tuple[str, ...], action: Action) -> dict[str, Any]:
        """The skill's parameters for the action applied to ``arguments``."""
        parameters = dict(self.values)
        for (variable, _), value in zip(action.parameters, arguments, strict=True):
            name = self.parameters.get(variable, variable)
            if name:
                parameters[name] = value
        return parameters


def read_action_table(raw: Any, domain: Domain) -> dict[str, ActionBinding]:
    """The configured table (``actions`` of the planner component), checked for its shape."""
    actions = {name.lower(): name for name in domain.actions}
    table: dict[str, ActionBinding] = {}
    for name, binding in read_entries(raw).items():
        if name.lower() not in actions:
            raise PlanningError(f"{WHERE}.{name}: the domain {domain.source} has no action {name!r} "
                                f"(actions: {', '.join(sorted(domain.actions))})")
        action = actions[name.lower()]
        skill = binding.skill if binding.skill != name else action
        table[action] = replace(binding, action=action, skill=skill)
    return table


def read_entries(raw: Any) -> dict[str, ActionBinding]:
    """The table's entries, each checked for its shape, before any domain exists (``domain generate``)."""
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise PlanningError(f"{WHERE}: expected a table of action name -> {{skill, parameters, values, types}}")
    return {str(name): _entry(str(name), entry) for name, entry in raw.items()}


def _entry(name: str, entry: Any) -> ActionBinding:
    where = f"{WHERE}.{name}"
    if not isinstance(entry, Mapping) or set(entry) - {"skill", "parameters", "values", "types"}:
        raise PlanningError(f"{where}: expected the keys skill, parameters, values, types")
    skill = entry.get("skill", name)
    parameters, values, types = entry.get("parameters", {}), entry.get("values", {}), entry.get("types", {})
    if not isinstance(skill, str) or not skill:
        raise PlanningError(f"{where}.skill: expected a skill name")
    if not isinstance(parameters, Mapping) or not all(isinstance(v, str) for v in parameters.values()):
        raise PlanningError(f"{where}.parameters: expected a table of action parameter -> skill parameter")
    if not isinstance(values, Mapping):
        raise PlanningError(f"{where}.values: expected a table of skill parameter -> value")
    if not isinstance(types, Mapping) or not all(isinstance(v, str) and v for v in types.values()):
        raise PlanningError(f"{where}.types: expected a table of action parameter -> PDDL type")
    return ActionBinding(name, skill, {k.lstrip("?"): v for k, v in parameters.items()}, dict(values),
                         {k.lstrip("?"): v for k, v in types.items()})


def bind_actions(domain: Domain, table: Mapping[str, ActionBinding], describe: Callable[[str], SkillDescription],
                 symbols: SymbolMap | None = None, subtypes: Mapping[str, str] | None = None
                 ) -> dict[str, ActionBinding]:
    """A binding for every action of the domain, each checked against its skill's description."""
    bound = {}
    for name, action in domain.actions.items():
        binding = table.get(name) or ActionBinding(name, name, {})
        where = f"{WHERE}.{name}" if name in table else f"action {name}"
        try:
            description = describe(binding.skill)
        except RepacError:
            hint = (f"skill {binding.skill!r} is not installed" if name in table else
                    f"no installed skill is named {name!r}; bind it to one under "
                    f"[components.planner.actions.{name}] skill = \"...\"")
            raise PlanningError(f"{where}: {hint}") from None
        _check(action, binding, description, where, domain, symbols, subtypes or {})
        bound[name] = binding
    return bound


def _check(action: Action, binding: ActionBinding, skill: SkillDescription, where: str, domain: Domain,
           symbols: SymbolMap | None, subtypes: Mapping[str, str]) -> None:
    objects = {o.name: o.type for o in skill.objects}
    params = {p.name: p for p in skill.parameters}
    known = sorted({*objects, *params})
    variables = {v for v, _ in action.parameters}
    for key, extra in sorted((k, x) for k in ("parameters", "types") for x in set(getattr(binding, k)) - variables):
        raise PlanningError(f"{where}.{key}.{extra}: action {action.name} has no parameter ?{extra} "
                            f"(its parameters: {', '.join('?' + v for v in sorted(variables))})")
    declared = dict(action.parameters)
    for variable, wanted in sorted(binding.types.items()):
        if declared[variable] != wanted:
            raise PlanningError(f"{where}.types.{variable}: ?{variable} is a {declared[variable]} in the domain "
                                f"{domain.source}, but the table's types say {wanted}")
    given = set(binding.values)
    for variable, pddl_type in action.parameters:
        name = binding.parameters.get(variable, variable)
        if not name:
            continue
        field_ = f"{where}.parameters.{variable}" if variable in binding.parameters else f"{where}: ?{variable}"
        if name in objects:
            if not _fits(pddl_type, objects[name], domain, symbols, subtypes):
                raise PlanningError(f"{field_}: ?{variable} is a {pddl_type} in the domain, but skill "
                                    f"{skill.name!r} takes a {objects[name]} as {name!r}")
        elif name in params:
            if params[name].type not in _NAME_TYPES:
                raise PlanningError(f"{field_}: skill {skill.name!r} parameter {name!r} is a {params[name].type}, "
                                    f"which cannot take the object ?{variable} (a {pddl_type})")
        else:
            raise PlanningError(f"{field_}: skill {skill.name!r} has no parameter {name!r} for ?{variable} "
                                f"(its parameters: {', '.join(known) or 'none'}; map it under parameters, "
                                "or to \"\" to leave it out)")
        given.add(name)
    for unknown in sorted(set(binding.values) - set(known)):
        raise PlanningError(f"{where}.values.{unknown}: skill {skill.name!r} has no parameter {unknown!r} "
                            f"(its parameters: {', '.join(known) or 'none'})")
    missing = [o for o in objects if o not in given] + [p.name for p in skill.parameters
                                                         if p.required and p.name not in given]
    if missing:
        raise PlanningError(f"{where}: skill {skill.name!r} needs {', '.join(map(repr, missing))}, which action "
                            f"{action.name} does not give (map an action parameter to it, or set it under values)")


def _fits(pddl_type: str, skill_type: str, domain: Domain, symbols: SymbolMap | None,
          subtypes: Mapping[str, str]) -> bool:
    """Whether the objects of ``pddl_type`` can be the skill's object of type ``skill_type``:
    the domain says so (same name, or a subtype), or every blackboard type mapped onto it is
    (by the blackboard's subtypes) a ``skill_type``."""
    if skill_type in domain.parents and domain.is_a(pddl_type, skill_type):
        return True
    if symbols is None:
        return False
    sources = [board for board, typing in symbols.objects.items()
               for mapped in ([typing.fixed] if typing.fixed else list((typing.types or {}).values()))
               if domain.is_a(mapped, pddl_type) or domain.is_a(pddl_type, mapped)]
    return bool(sources) and all(_board_is_a(b, skill_type, subtypes) for b in sources)


def _board_is_a(board_type: str, wanted: str, subtypes: Mapping[str, str]) -> bool:
    seen: set[str] = set()
    while board_type not in seen:
        if board_type == wanted:
            return True
        seen.add(board_type)
        board_type = subtypes.get(board_type, board_type)
    return False
