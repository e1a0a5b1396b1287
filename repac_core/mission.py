"""Missions: goal states over the knowledge base's predicates, checked before planning.

A mission file::

    name: refill
    description: every storage slot holds a brick of its type
    goal:                                # a list of literals ...
      - (slot-filled slot_0_0)
    # ... or one PDDL goal formula: and, or, not, imply, =, forall / exists over a type
    # (and its subtypes), expanded over the KB's objects:
    # goal: "(forall (?s - slot) (slot-filled ?s))"
    backend: fast_downward               # optional

The goal is grounded when the mission is read: quantifiers become conjunctions or
disjunctions over the objects, ``=`` is decided, and what is left is a conjunction
of literals (any backend) and, for ``or``, of disjunctions (backends supporting
``:disjunctive-preconditions``). Negated literals need ``:negative-preconditions``.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .description import Literal
from .errors import MissionError, PlanningError
from .files import read_yaml
from .formula import (
    FALSE,
    TRUE,
    Formula,
    as_literal,
    atom,
    atoms_of,
    conjuncts,
    ground,
    holds,
    negation,
    requirements,
)
from .pddl import Domain


@dataclass(frozen=True)
class Mission:
    """A checked, ground goal: ``goal`` its literal conjuncts, ``formulas`` the others (``or``)."""

    name: str
    goal: tuple[Literal, ...]  # ground literals
    source: str = "<mission>"
    description: str = ""
    backend: str | None = None
    formulas: tuple[Formula, ...] = ()  # ground conjuncts that are no literal (disjunctions)

    @property
    def conjuncts(self) -> tuple[Literal | Formula, ...]:
        return (*self.goal, *self.formulas)

    @property
    def features(self) -> dict[str, str]:
        """PDDL requirement -> the first goal construct needing it (quantifiers and ``=`` are
        expanded away when the goal is grounded, so only ``not`` and ``or`` remain)."""
        found: dict[str, str] = {}
        where = f"in the goal of {self.source}"
        for literal in self.goal:
            if literal.negated:
                found.setdefault(":negative-preconditions", f"{literal} {where}")
        for formula in self.formulas:
            for requirement, construct in requirements(formula, where).items():
                found.setdefault(requirement, construct)
        return found

    def holds(self, present: Callable[[Literal], bool]) -> bool:
        """Whether the goal holds, ``present(literal)`` telling whether a literal does."""
        return all(present(g) for g in self.goal) and all(
            holds(f, lambda atom: present(Literal(atom[0], atom[1:]))) for f in self.formulas)

    def unmet(self, present: Callable[[Literal], bool]) -> list[str]:
        return [str(g) for g in self.goal if not present(g)] + [
            str(f) for f in self.formulas if not holds(f, lambda atom: present(Literal(atom[0], atom[1:])))]


def load_mission(path: str | Path, domain: Domain, objects: dict[str, str]) -> Mission:
    """Read and check a mission file against the domain and the KB's objects (and constants)."""
    path = Path(path)
    data = read_yaml(path, lambda problem: MissionError(f"{path}: {problem}"), "mission")
    return parse_mission(data, domain, objects, str(path), path.stem)


def parse_mission(data: Any, domain: Domain, objects: dict[str, str], source: str = "<mission>",
                  default_name: str = "mission") -> Mission:
    if not isinstance(data, dict) or "goal" not in data:
        raise MissionError(f"{source}: expected a mapping with 'goal'")
    unknown = set(data) - {"name", "description", "goal", "backend"}
    if unknown:
        raise MissionError(f"{source}: unknown key(s) {', '.join(sorted(map(str, unknown)))} "
                           "(keys: name, description, goal, backend)")
    raw = data["goal"]
    lowered = {name.lower(): name for name in objects}  # once per mission, not once per literal
    if isinstance(raw, str):
        parts = [(_formula(_sexpr(raw, source), domain, source, "goal", set()), "goal")]
    elif isinstance(raw, list) and raw and all(isinstance(g, str) for g in raw):
        parts = [(_formula(_sexpr(text, source), domain, source, f"goal[{i}]", set()), f"goal[{i}]")
                 for i, text in enumerate(raw)]
    else:
        raise MissionError(f"{source}: goal: expected a list of literals or one PDDL formula")
    by_type: dict[str, list[str]] = {}

    def objects_of(type_name: str) -> list[str]:
        if type_name not in by_type:
            by_type[type_name] = sorted(o for o, t in objects.items() if domain.is_a(t, type_name))
        return by_type[type_name]

    literals: list[Literal] = []
    formulas: list[Formula] = []
    for lifted, where in parts:
        grounded = ground(_respell(lifted, lowered), {}, objects_of)
        if grounded.op == "false":
            raise MissionError(f"{source}: {where}: the goal is false whatever the world ({lifted}: an '=' "
                               "between different objects, or an exists over a type with no objects)")
        _check_atoms(grounded, domain, objects, f"{source}: {where}")
        for part in conjuncts(grounded):
            literal = as_literal(part)
            (literals.append(literal) if literal is not None else formulas.append(part))
    if not literals and not formulas:
        raise MissionError(f"{source}: goal: empty (a forall over a type with no objects?)")
    backend = data.get("backend")
    if backend is not None and not isinstance(backend, str):
        raise MissionError(f"{source}: backend: must be a name")
    return Mission(str(data.get("name", default_name)), tuple(dict.fromkeys(literals)), source,
                   str(data.get("description", "")), backend, tuple(dict.fromkeys(formulas)))


def _check_atoms(formula: Formula, domain: Domain, objects: dict[str, str], where: str) -> None:
    """Every atom names known objects of the predicate's types (raises MissionError naming it)."""
    for literal in dict.fromkeys(atoms_of(formula)):
        try:
            domain.check_literal(literal, objects, where)
        except PlanningError as error:
            raise MissionError(str(error)) from error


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


def _formula(form: Any, domain: Domain, source: str, where: str, bound: set[str]) -> Formula:
    """The lifted formula of an s-expression; predicates, arities and variables checked."""
    if not isinstance(form, list) or not form or not isinstance(form[0], str):
        raise MissionError(f"{source}: {where}: expected a formula such as (predicate object ...), got {_show(form)}")
    head, rest = form[0], form[1:]
    if head in ("and", "or"):
        children = tuple(_formula(f, domain, source, where, bound) for f in rest)
        return Formula(head, children) if children else (TRUE if head == "and" else FALSE)
    if head == "not":
        if len(rest) != 1:
            raise MissionError(f"{source}: {where}: (not ...) takes one formula, got {_show(form)}")
        return negation(_formula(rest[0], domain, source, where, bound))
    if head == "imply":
        if len(rest) != 2:
            raise MissionError(f"{source}: {where}: (imply A B) takes two formulas, got {_show(form)}")
        return Formula("or", (negation(_formula(rest[0], domain, source, where, bound)),
                              _formula(rest[1], domain, source, where, bound)))
    if head in ("forall", "exists"):
        if len(rest) != 2 or not isinstance(rest[0], list):
            raise MissionError(f"{source}: {where}: expected ({head} (?x - type) formula)")
        variables = _typed_variables(rest[0], domain, source, where, head)
        inner = _formula(rest[1], domain, source, where, bound | {v for v, _ in variables})
        return Formula(head, (inner,), variables=tuple(variables))
    if any(isinstance(a, list) for a in rest):
        raise MissionError(f"{source}: {where}: unknown connective {head!r} in {_show(form)} "
                           "(and, or, not, imply, forall, exists, = and literals)")
    for argument in rest:
        if argument.startswith("?") and argument not in bound:
            raise MissionError(f"{source}: {where}: variable {argument} is not bound by a forall or exists")
    if head == "=":
        if len(rest) != 2:
            raise MissionError(f"{source}: {where}: (= A B) takes two terms, got {_show(form)}")
        return Formula("=", terms=tuple(rest))
    predicate = domain.predicates.get(head)
    if predicate is None:
        raise MissionError(f"{source}: {where}: unknown predicate {head!r} "
                           f"(the domain has: {', '.join(sorted(domain.predicates))})")
    if len(rest) != len(predicate.types):
        raise MissionError(f"{source}: {where}: {head} takes {len(predicate.types)} argument(s) "
                           f"({' '.join(predicate.types)}), got {len(rest)}: {_show(form)}")
    return atom(head, rest)


def _respell(formula: Formula, lowered: dict[str, str]) -> Formula:
    """Object names as the KB spells them (the goal text is read lower-cased)."""
    if formula.op == "atom":
        lit = formula.atom_literal
        return atom(lit.predicate, (lowered.get(a, a) for a in lit.arguments))
    if formula.op == "=":
        return Formula("=", terms=tuple(lowered.get(t, t) for t in formula.terms))
    if formula.children:
        return Formula(formula.op, tuple(_respell(c, lowered) for c in formula.children), formula.literal,
                       formula.terms, formula.variables)
    return formula


def _show(form: Any) -> str:
    if isinstance(form, list):
        return "(" + " ".join(_show(f) for f in form) + ")"
    return str(form)


def _typed_variables(items: list[Any], domain: Domain, source: str, where: str,
                     head: str) -> list[tuple[str, str]]:
    variables: list[tuple[str, str]] = []
    pending: list[str] = []
    tokens = list(items)
    while tokens:
        token = tokens.pop(0)
        if token == "-":
            type_name = tokens.pop(0) if tokens else None
            if type_name not in domain.parents:
                raise MissionError(f"{source}: {where}: unknown type {type_name!r} in {head} "
                                   f"(types: {', '.join(sorted(domain.parents))})")
            variables += [(v, type_name) for v in pending]
            pending = []
        elif isinstance(token, str) and token.startswith("?"):
            pending.append(token)
        else:
            raise MissionError(f"{source}: {where}: bad variable list in {head}")
    variables += [(v, "object") for v in pending]
    return variables
