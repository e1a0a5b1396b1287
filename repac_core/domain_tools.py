"""A PDDL domain from the skills' descriptions, and the differences between a domain and the skills.

``generate_domain`` writes a domain whose actions are the skills that declare
preconditions or effects: parameters from the skill's objects, the type
hierarchy from the application's ``subtypes`` (child -> parent, the blackboard
component's setting), each predicate argument typed with the most specific
type that covers every skill's use of it. The application's action table
(:mod:`repac_core.action_table`) names the actions and may narrow a parameter
below the skill's object type (its ``types``: the LEGO refill picks only from an
``area``), as a hand-written domain does; ``narrow`` overrides it.

``check_domain`` lists every mismatch between a domain and the installed
skills' descriptions: actions, parameters, preconditions, effects, and, given
the subtypes, the type hierarchy and the predicates' argument types. The
domain is read with :mod:`repac_core.pddl` (repac's one reader), so any
precondition the reader accepts (``=``, ``or``, quantifiers) is compared, never a crash.
Semantic differences between two domains: :mod:`repac_core.domain_diff`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import replace
from typing import Any

from .action_table import WHERE, ActionBinding
from .description import Literal, ObjectSpec, SkillDescription, parse_literal
from .domain_diff import effect_text
from .errors import PlanningError
from .formula import Formula
from .pddl import Domain


def planning_skills(descriptions: Iterable[SkillDescription]) -> list[SkillDescription]:
    """The skills usable as planning actions: those with preconditions or effects."""
    return [d for d in descriptions if d.preconditions or d.effects]


# -- types ----------------------------------------------------------------------------------------
def hierarchy(types: Iterable[str], subtypes: Mapping[str, str] | None) -> dict[str, str | None]:
    """type -> parent for ``types`` and every type ``subtypes`` names; ``object`` at the root."""
    parents: dict[str, str | None] = {"object": None}
    for child, parent in (subtypes or {}).items():
        parents[str(child)] = str(parent)
        parents.setdefault(str(parent), "object")
    for name in types:
        parents.setdefault(name, "object")
    for name in parents:
        _ancestors(name, parents)  # raises on a cycle
    return parents


def _ancestors(name: str, parents: Mapping[str, str | None]) -> list[str]:
    chain: list[str] = []
    current: str | None = name
    while current is not None:
        if current in chain:
            raise PlanningError(f"subtypes: the type hierarchy has a cycle: {' -> '.join([*chain, current])}")
        chain.append(current)
        current = parents.get(current, "object" if current != "object" else None)
    return chain


def common_type(types: Iterable[str], parents: Mapping[str, str | None]) -> str:
    """The most specific type that every one of ``types`` is (``object`` at worst)."""
    chains = [_ancestors(t, parents) for t in types]
    if not chains:
        return "object"
    shared = set(chains[0]).intersection(*chains[1:])
    return next(t for t in chains[0] if t in shared)


def _is_a(name: str, wanted: str, parents: Mapping[str, str | None]) -> bool:
    return wanted in _ancestors(name, parents)


# -- generate -------------------------------------------------------------------------------------
def generate_domain(descriptions: Iterable[SkillDescription], name: str = "repac-skills", *,
                    subtypes: Mapping[str, str] | None = None,
                    narrow: Mapping[str, Mapping[str, str]] | None = None,
                    actions: Mapping[str, ActionBinding] | None = None) -> str:
    """PDDL text for the planning skills.

    ``subtypes``: child type -> parent type (the type hierarchy; without it every
    type is an ``object``). ``actions``: the application's action table: each entry
    is an action of its skill, with the entry's name, its parameters named as the
    table maps them and typed with its ``types``; a planning skill no entry names
    is an action of its own name. ``narrow``: action -> {parameter: type}, a
    planning view narrower than the skill's object type (it must be a subtype of
    it) that overrides the table's ``types``. Raises naming a predicate used with
    different numbers of arguments, or a narrowing that does not fit.
    """
    skills = {s.name: s for s in planning_skills(descriptions)}
    if not skills:
        raise PlanningError("no installed skill declares preconditions or effects")
    views = sorted(_action_views(skills, actions or {}), key=lambda view: view[0].name)
    narrow = {k: dict(v) for k, v in (narrow or {}).items()}
    used = ({o.type for s, _ in views for o in s.objects} | {t for _, w in views for t in w.values()}
            | {t for v in narrow.values() for t in v.values()})
    parents = hierarchy(used, subtypes)
    parameters = {}
    for view, types in views:
        parameters[view.name] = _parameters(view, f"{WHERE}.{view.name}.types", types, parents)
        if view.name in narrow:
            parameters[view.name] = _narrowed(view, parameters[view.name], narrow.pop(view.name), parents)
    if narrow:
        raise PlanningError(f"narrow: {', '.join(sorted(narrow))}: no planning action of that name")
    predicates = predicate_signatures([v for v, _ in views], parents, {k: dict(v) for k, v in parameters.items()})
    lines = [f"; generated by `repac domain generate` from the skills: {', '.join(sorted(skills))}",
             f"(define (domain {name})", "  (:requirements :strips :typing)", "  (:types",
             *_type_lines(parents), "  )", "  (:predicates"]
    for predicate, signature in sorted(predicates.items()):
        lines.append("    (" + " ".join((predicate, *(f"{v} - {t}" for v, t in signature))) + ")")
    lines.append("  )")
    for view, _ in views:
        lines += [f"  (:action {view.name}",
                  f"    :parameters ({' '.join(f'?{v} - {t}' for v, t in parameters[view.name])})",
                  f"    :precondition (and {' '.join(view.preconditions)})",
                  f"    :effect (and {' '.join(view.effects)}))"]
    lines.append(")")
    return "\n".join(lines) + "\n"


def _action_views(skills: Mapping[str, SkillDescription], table: Mapping[str, ActionBinding]
                  ) -> list[tuple[SkillDescription, dict[str, str]]]:
    """(the skill as the action sees it: renamed, its objects named as the action's parameters;
    the table's planning types) for every action: the table's, then the skills no entry names."""
    views = []
    for action, binding in table.items():
        skill = skills.get(binding.skill)
        if skill is None:
            raise PlanningError(f"{WHERE}.{action}.skill: {binding.skill!r} is no installed skill that declares "
                                f"preconditions or effects (planning skills: {', '.join(sorted(skills))})")
        views.append((_as_action(skill, action, binding), dict(binding.types)))
    named = {b.skill for b in table.values()}
    views += [(skill, {}) for skill_name, skill in skills.items() if skill_name not in named]
    return views


def _as_action(skill: SkillDescription, action: str, binding: ActionBinding) -> SkillDescription:
    """The skill with the action's name and its objects renamed to the action's parameters."""
    inverse = {target: variable for variable, target in binding.parameters.items() if target}
    rename = {o.name: inverse.get(o.name, o.name) for o in skill.objects}
    if len(set(rename.values())) != len(rename):
        raise PlanningError(f"{WHERE}.{action}.parameters: two of skill {skill.name!r}'s objects get one name")

    def renamed(text: str) -> str:
        parsed = parse_literal(text)
        return str(replace(parsed, arguments=tuple(f"?{rename.get(a[1:], a[1:])}" if a.startswith("?") else a
                                                    for a in parsed.arguments)))

    return replace(skill, name=action, objects=tuple(ObjectSpec(rename[o.name], o.type) for o in skill.objects),
                   preconditions=tuple(map(renamed, skill.preconditions)), effects=tuple(map(renamed, skill.effects)))


def _parameters(skill: SkillDescription, where: str, narrow: Mapping[str, str],
                parents: Mapping[str, str | None]) -> list[tuple[str, str]]:
    out = []
    for spec in skill.objects:
        wanted = narrow.get(spec.name, spec.type)
        if not _is_a(wanted, spec.type, parents):
            raise PlanningError(f"{where}.{spec.name}: {wanted} is not a subtype of the skill's "
                                f"object type {spec.type} (give the subtypes)")
        out.append((spec.name, wanted))
    unknown = sorted(set(narrow) - {o.name for o in skill.objects})
    if unknown:
        raise PlanningError(f"{where}.{', '.join(unknown)}: not a parameter of the action "
                            f"(its parameters: {', '.join(o.name for o in skill.objects)})")
    return out


def _narrowed(skill: SkillDescription, parameters: list[tuple[str, str]], narrow: Mapping[str, str],
              parents: Mapping[str, str | None]) -> list[tuple[str, str]]:
    """``--narrow`` over the table's types: each still a subtype of the skill's object type."""
    return _parameters(skill, f"narrow: {skill.name}", {v: t for v, t in parameters} | dict(narrow), parents)


def _type_lines(parents: Mapping[str, str | None]) -> list[str]:
    """``child ... - parent`` lines, every parent declared before its children (pyperplan's rule)."""
    lines, done = [], {"object"}
    while len(done) < len(parents):
        ready = sorted({p for c, p in parents.items() if c not in done and p in done})
        for parent in ready:
            children = sorted(c for c, p in parents.items() if p == parent and c not in done)
            lines.append(f"    {' '.join(children)} - {parent}")
            done |= set(children)
    return lines


def predicate_signatures(skills: Iterable[SkillDescription], parents: Mapping[str, str | None],
                         types: Mapping[str, Mapping[str, str]] | None = None) -> dict[str, list[tuple[str, str]]]:
    """predicate -> [(?name, type)]: per argument the most specific type covering every use of it.

    A use's types are the action's parameter types (``types``: skill -> {object: type}, the
    domain's or the narrowed ones), else the skill's object types.
    """
    uses: dict[str, list[tuple[Literal, dict[str, str], str]]] = {}
    for skill in skills:
        known = {o.name: o.type for o in skill.objects} | dict((types or {}).get(skill.name, {}))
        for literal in (*skill.parsed_preconditions(), *skill.parsed_effects()):
            if all(v in known for v in literal.variables):  # else the description is invalid: said elsewhere
                uses.setdefault(literal.predicate, []).append((literal, known, skill.name))
    signatures = {}
    for predicate, found in uses.items():
        arities = {len(lit.arguments) for lit, _, _ in found}
        if len(arities) > 1:
            raise PlanningError(f"predicate {predicate!r} is used with different numbers of arguments: "
                                + "; ".join(f"{len(lit.arguments)} in {skill!r}" for lit, _, skill in found))
        names = _distinct([a.lstrip("?") for a in found[0][0].arguments])
        columns = zip(*([known[a[1:]] for a in lit.arguments] for lit, known, _ in found), strict=True)
        signatures[predicate] = [(f"?{n}", common_type(c, parents)) for n, c in zip(names, columns, strict=True)]
    return signatures


def _distinct(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}{seen[name]}")
    return out


# -- check ----------------------------------------------------------------------------------------
def check_domain(domain: Domain, descriptions: Iterable[SkillDescription],
                 subtypes: Mapping[str, str] | None = None,
                 actions: Mapping[str, ActionBinding] | None = None) -> list[str]:
    """Every difference between the domain and the skills; empty when they agree.

    ``domain``: a :class:`~repac_core.pddl.Domain`. With ``subtypes``
    (the application's child -> parent types) the type hierarchy and each
    predicate's argument types are compared too; with ``actions`` (the action
    table) each action is compared with its skill as the table renames it.
    """
    model = domain
    descriptions = _as_actions(descriptions, actions)
    skills = {name: b.skill for name, b in (actions or {}).items()}
    problems = [p for action in model.actions.values()
                for p in _check_action(model, action, descriptions, skills)]
    parents = dict(model.parents)
    for child, parent in (subtypes or {}).items():
        if child in model.parents and model.parents[child] != parent:
            problems.append(f"type {child}: its parent is {model.parents[child]} in the domain, "
                            f"{parent} in the subtypes")
        parents[child] = parent
    problems += _check_predicates(model, parents)
    return problems


def _check_action(model: Domain, action: Any, descriptions: list[SkillDescription],
                  skills: Mapping[str, str]) -> list[str]:
    where = f"action {action.name}"
    skill = next((d for d in descriptions if d.name == action.name), None)
    if skill is None:
        return [f"{where}: no installed skill of that name"]
    label = skills.get(skill.name, skill.name)  # the skill's own name, for an action the table renames
    problems: list[str] = []
    objects = {o.name: o.type for o in skill.objects}
    parameters = dict(action.parameters)
    for missing in sorted(set(objects) - set(parameters)):
        problems.append(f"{where}: skill object {missing!r} is not a parameter of the action")
    for extra in sorted(set(parameters) - set(objects)):
        problems.append(f"{where}: parameter ?{extra} is not an object of skill {label!r}")
    for variable in sorted(set(objects) & set(parameters)):
        if objects[variable] not in model.parents:
            problems.append(f"{where}: skill object {variable!r} has type {objects[variable]!r}, "
                            "which the domain does not declare")
        elif not model.is_a(parameters[variable], objects[variable]):
            problems.append(f"{where}: ?{variable} is a {parameters[variable]} in the domain, "
                            f"but the skill's object is a {objects[variable]}")
    effects = {effect_text(e) for e in action.all_effects}
    for kind, in_domain, in_skill in (("precondition", set(conjuncts(action.precondition)), skill.preconditions),
                                      ("effect", effects, skill.effects)):
        skill_set = {str(x).lower() for x in (skill.parsed_preconditions() if kind == "precondition"
                                      else skill.parsed_effects())} if in_skill else set()
        for literal in sorted(in_domain - skill_set):
            problems.append(f"{where}: {kind} {literal} is in the domain but not in skill {label!r}")
        for literal in sorted(skill_set - in_domain):
            problems.append(f"{where}: {kind} {literal} is in skill {label!r} but not in the domain")
    return problems


def conjuncts(node: Formula) -> list[str]:
    """The conjuncts of a formula as PDDL text (one for a formula that is no conjunction)."""
    if node.op == "and":
        return [text for part in node.children for text in conjuncts(part)]
    return [] if node.op == "true" else [str(node)]


def _check_predicates(model: Domain, parents: Mapping[str, str | None]) -> list[str]:
    """Each predicate's argument types against the types the domain's actions use it with."""
    uses: dict[str, list[tuple[str, ...]]] = {}
    for action in model.actions.values():
        types = {f"?{v}": t for v, t in action.parameters} | model.constants
        for literal, bound in _atoms(action.precondition, types):
            uses.setdefault(literal.predicate, []).append(tuple(bound.get(a, "object") for a in literal.arguments))
        for effect in action.all_effects:
            inner = types | dict(effect.variables)
            for literal, bound in [*_atoms(effect.condition, inner), (effect.literal, inner)]:
                uses.setdefault(literal.predicate, []).append(tuple(bound.get(a, "object") for a in literal.arguments))
    problems = []
    for predicate, found in sorted(uses.items()):
        known = model.predicates.get(predicate)
        declared = known.types if known is not None else None
        if declared is None or any(len(u) != len(declared) for u in found):
            continue  # an arity tarski has refused already
        for index, (have, column) in enumerate(zip(declared, zip(*found, strict=True), strict=True), 1):
            wanted = common_type(column, parents)
            if have != wanted:
                how = "wider than" if _is_a(wanted, have, parents) else "not"
                problems.append(f"predicate {predicate}: argument {index} is a {have} in the domain, "
                                f"{how} the type its uses need ({wanted})")
    return problems


def _atoms(node: Formula, types: Mapping[str, str]):
    """(atom's literal, the types of the variables in scope) for every atom of a formula (not ``=``)."""
    if node.op == "atom":
        yield node.atom_literal, types
    elif node.op in ("forall", "exists"):
        yield from _atoms(node.children[0], dict(types) | dict(node.variables))
    else:
        for part in node.children:
            yield from _atoms(part, types)


def skills_outside(domain: Domain, descriptions: Iterable[SkillDescription],
                   actions: Mapping[str, ActionBinding] | None = None) -> list[str]:
    """Planning skills that are no action of the domain (not wrong: just not planned with)."""
    declared = {name.lower() for name in domain.actions}
    used = {b.skill for name, b in (actions or {}).items() if name.lower() in declared}
    return sorted(d.name for d in planning_skills(descriptions) if d.name not in used and d.name not in declared)


def _as_actions(descriptions: Iterable[SkillDescription], actions: Mapping[str, ActionBinding] | None
                ) -> list[SkillDescription]:
    """The descriptions, and each table entry's skill as its action (renamed) in front of them."""
    descriptions = list(descriptions)
    by_name = {d.name: d for d in descriptions}
    views = [_as_action(by_name[b.skill], name, b) for name, b in (actions or {}).items() if b.skill in by_name]
    return views + [d for d in descriptions if d.name not in {v.name for v in views}]
