"""Missions: goal states over the knowledge base's predicates, checked before planning.

A mission file::

    name: refill
    description: every storage slot holds a brick of its type
    goal:                                # a list of literals ...
      - (slot-filled slot_0_0)
    # ... or one PDDL goal formula with and / forall over the KB's objects:
    # goal: "(forall (?s - slot) (slot-filled ?s))"
    backend: fast_downward               # optional
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .description import Literal, parse_literal
from .errors import MissionError
from .files import read_yaml
from .pddl import Domain


@dataclass(frozen=True)
class Mission:
    name: str
    goal: tuple[Literal, ...]  # ground literals
    source: str = "<mission>"
    description: str = ""
    backend: str | None = None


def load_mission(path: str | Path, domain: Domain, objects: dict[str, str]) -> Mission:
    """Read and check a mission file against the domain and the KB's objects."""
    path = Path(path)
    data = read_yaml(path, lambda problem: MissionError(f"{path}: {problem}"), "mission")
    return parse_mission(data, domain, objects, str(path), path.stem)


def parse_mission(data: Any, domain: Domain, objects: dict[str, str], source: str = "<mission>",
                  default_name: str = "mission") -> Mission:
    if not isinstance(data, dict) or "goal" not in data:
        raise MissionError(f"{source}: expected a mapping with 'goal'")
    unknown = set(data) - {"name", "description", "goal", "backend"}
    if unknown:
        raise MissionError(f"{source}: unknown key(s) {', '.join(sorted(map(str, unknown)))}")
    raw = data["goal"]
    lowered = {name.lower(): name for name in objects}  # once per mission, not once per literal
    if isinstance(raw, str):
        goal = _expand(_sexpr(raw, source), objects, lowered, domain, source, "goal")
    elif isinstance(raw, list) and raw and all(isinstance(g, str) for g in raw):
        goal = []
        for index, text in enumerate(raw):
            goal += _expand(_sexpr(text, source), objects, lowered, domain, source, f"goal[{index}]")
    else:
        raise MissionError(f"{source}: goal: expected a list of literals or one PDDL formula")
    if not goal:
        raise MissionError(f"{source}: goal: empty (a forall over a type with no objects?)")
    backend = data.get("backend")
    if backend is not None and not isinstance(backend, str):
        raise MissionError(f"{source}: backend: must be a name")
    return Mission(str(data.get("name", default_name)), tuple(dict.fromkeys(goal)), source,
                   str(data.get("description", "")), backend)


def _sexpr(text: str, source: str) -> Any:
    tokens = re.findall(r"\(|\)|[^\s()]+", text)
    stack: list[list[Any]] = [[]]
    for token in tokens:
        if token == "(":
            stack.append([])
        elif token == ")":
            if len(stack) == 1:
                raise MissionError(f"{source}: unbalanced parentheses in {text!r}")
            done = stack.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(token.lower())
    if len(stack) != 1:
        raise MissionError(f"{source}: unbalanced parentheses in {text!r} (a ')' is missing)")
    if len(stack[0]) != 1 or not isinstance(stack[0][0], list):
        raise MissionError(f"{source}: expected one parenthesised formula, got {text!r}")
    return stack[0][0]


def _expand(form: list[Any], objects: dict[str, str], lowered: dict[str, str], domain: Domain, source: str,
            where: str, binding: dict[str, str] | None = None) -> list[Literal]:
    """Ground literals of ``form``; ``lowered`` maps each object id, lower-cased, to its spelling."""
    binding = binding or {}
    head = form[0] if form else None
    if head == "and":
        return [lit for sub in form[1:] for lit in _expand(sub, objects, lowered, domain, source, where, binding)]
    if head == "forall":
        if len(form) != 3 or not isinstance(form[1], list):
            raise MissionError(f"{source}: {where}: expected (forall (?x - type) formula)")
        variables = _typed_variables(form[1], domain, source, where)
        results: list[Literal] = []
        for values in _combinations(variables, objects, domain):
            results += _expand(form[2], objects, lowered, domain, source, where, {**binding, **values})
        return results
    text = _render(form, binding)
    try:
        literal = parse_literal(text)
    except ValueError as error:
        raise MissionError(f"{source}: {where}: {error}") from error
    literal = Literal(literal.predicate, tuple(lowered.get(a, a) for a in literal.arguments), literal.negated)
    try:
        domain.check_literal(literal, objects, f"{source}: {where}")
    except MissionError:
        raise
    except Exception as error:  # PlanningError from the domain check
        raise MissionError(str(error)) from error
    return [literal]


def _render(form: Any, binding: dict[str, str]) -> str:
    if isinstance(form, list):
        return "(" + " ".join(_render(f, binding) for f in form) + ")"
    return binding.get(form, form)


def _typed_variables(items: list[Any], domain: Domain, source: str, where: str) -> list[tuple[str, str]]:
    variables, pending = [], []
    tokens = list(items)
    while tokens:
        token = tokens.pop(0)
        if token == "-":
            type_name = tokens.pop(0) if tokens else None
            if type_name not in domain.parents:
                raise MissionError(f"{source}: {where}: unknown type {type_name!r} in forall")
            variables += [(v, type_name) for v in pending]
            pending = []
        elif isinstance(token, str) and token.startswith("?"):
            pending.append(token)
        else:
            raise MissionError(f"{source}: {where}: bad variable list in forall")
    variables += [(v, "object") for v in pending]
    return variables


def _combinations(variables: list[tuple[str, str]], objects: dict[str, str], domain: Domain):
    if not variables:
        yield {}
        return
    (name, type_name), rest = variables[0], variables[1:]
    for obj, obj_type in sorted(objects.items()):
        if domain.is_a(obj_type, type_name):
            for more in _combinations(rest, objects, domain):
                yield {name: obj, **more}
