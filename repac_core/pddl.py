"""A PDDL domain as repac needs it, parsed with tarski (stage 3).

:class:`Domain` keeps what the knowledge base, the mission checker and the
planner need: types with their parents, predicates with argument types, actions
with typed parameters, preconditions and effects as literals, and the
requirements the domain declares. It also writes PDDL problem files.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from .description import Literal
from .errors import PlanningError


@dataclass(frozen=True)
class Predicate:
    name: str
    types: tuple[str, ...]


@dataclass(frozen=True)
class Action:
    name: str
    parameters: tuple[tuple[str, str], ...]  # (variable without '?', type)
    preconditions: tuple[Literal, ...]
    effects: tuple[Literal, ...]


@dataclass(frozen=True)
class Domain:
    """A parsed PDDL domain."""

    name: str
    source: str
    text: str
    requirements: frozenset[str]
    parents: dict[str, str | None]  # type -> parent type (None for 'object')
    predicates: dict[str, Predicate]
    actions: dict[str, Action]
    _is_a: dict[tuple[str, str], bool] = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def read(cls, path: str | Path) -> Domain:
        """Parse a domain file; errors name the file."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as error:
            raise PlanningError(f"{path}: cannot read the PDDL domain: {error.strerror or error}") from error
        return cls.parse(text, str(path))

    @classmethod
    def parse(cls, text: str, source: str = "<domain>") -> Domain:
        from tarski.io import PDDLReader  # stage 3 only

        undeclared = undeclared_parent_types(text)
        if undeclared:  # tarski (and pyperplan) refuse these; say so plainly
            raise PlanningError(f"{source}: parent type(s) {', '.join(undeclared)} used in (:types ...) "
                                "but not declared there (declare them, e.g. 'location - object')")
        reader = PDDLReader(raise_on_error=True, strict_with_requirements=False)
        try:
            reader.parse_domain_string(text)
        except Exception as error:  # noqa: BLE001 - tarski raises many kinds; all mean "bad domain"
            raise PlanningError(f"{source}: not a valid PDDL domain: {error}") from error
        problem = reader.problem
        language = problem.language
        parents = {sort.name: parent.name if parent is not None else None
                   for sort, parent in language.immediate_parent.items()
                   if sort.name not in ("Real", "Integer", "Natural", "number")}
        predicates = {p.name: Predicate(p.name, tuple(s.name for s in p.sort))
                      for p in language.predicates if not p.builtin}
        actions = {name: _action(action) for name, action in problem.actions.items()}
        match = re.search(r"\(:requirements([^)]*)\)", text, flags=re.I)
        requirements = frozenset(r.lower() for r in (match.group(1).split() if match else ()))
        return cls(problem.domain_name, source, text, requirements, parents, predicates, actions)

    # -- types -------------------------------------------------------------------
    def is_a(self, type_name: str, wanted: str) -> bool:
        """Whether ``type_name`` is ``wanted`` or one of its subtypes (memoised: the KB asks per atom)."""
        key = (type_name, wanted)
        known = self._is_a.get(key)
        if known is None:
            known = self._is_a[key] = self._walk_is_a(type_name, wanted)
        return known

    def _walk_is_a(self, type_name: str, wanted: str) -> bool:
        seen: set[str] = set()
        current: str | None = type_name
        while current is not None and current not in seen:
            if current == wanted:
                return True
            seen.add(current)
            current = self.parents.get(current)
        return False

    def check_literal(self, literal: Literal, types: dict[str, str], where: str) -> None:
        """Check a ground or lifted literal: known predicate, arity, argument types.

        ``types`` gives the type of each argument (object name or ``?variable``).
        """
        predicate = self.predicates.get(literal.predicate)
        if predicate is None:
            raise PlanningError(f"{where}: unknown predicate {literal.predicate!r} "
                                f"(the domain has: {', '.join(sorted(self.predicates))})")
        if len(literal.arguments) != len(predicate.types):
            raise PlanningError(f"{where}: {literal.predicate} takes {len(predicate.types)} argument(s) "
                                f"({' '.join(predicate.types)}), got {len(literal.arguments)}: {literal}")
        for argument, wanted in zip(literal.arguments, predicate.types, strict=True):
            if argument not in types:
                raise PlanningError(f"{where}: unknown object {argument!r} in {literal}")
            if not self.is_a(types[argument], wanted):
                raise PlanningError(f"{where}: {argument!r} is a {types[argument]}, but {literal.predicate} "
                                    f"needs a {wanted} there ({literal})")


def _term(term) -> str:  # tarski terms print as their names; variables keep the '?'
    return str(term.symbol) if hasattr(term, "symbol") else str(term)


def _literals(formula) -> tuple[Literal, ...]:
    from tarski.syntax import Atom, CompoundFormula, Connective, Tautology

    if formula is None or isinstance(formula, Tautology):
        return ()
    if isinstance(formula, Atom):
        return (Literal(formula.predicate.name, tuple(_term(t) for t in formula.subterms)),)
    if isinstance(formula, CompoundFormula):
        if formula.connective is Connective.And:
            return tuple(lit for sub in formula.subformulas for lit in _literals(sub))
        if formula.connective is Connective.Not and isinstance(formula.subformulas[0], Atom):
            (atom,) = _literals(formula.subformulas[0])
            return (Literal(atom.predicate, atom.arguments, True),)
    raise PlanningError(f"only conjunctions of literals are supported, not {formula}")


def _action(action) -> Action:
    from tarski.fstrips import AddEffect, DelEffect

    effects = []
    for effect in action.effects:
        if not isinstance(effect, AddEffect | DelEffect):
            raise PlanningError(f"action {action.name}: only add and delete effects are supported, not {effect}")
        atom = effect.atom
        effects.append(Literal(atom.predicate.name, tuple(_term(t) for t in atom.subterms),
                               isinstance(effect, DelEffect)))
    parameters = tuple((v.symbol.lstrip("?"), v.sort.name) for v in action.parameters)
    return Action(action.name, parameters, _literals(action.precondition), tuple(effects))


def write_problem(domain: Domain, name: str, objects: dict[str, str], init: list[tuple[str, ...]],
                  goal: list[Literal]) -> str:
    """A PDDL problem: ``objects`` name -> type, ``init`` atoms, ``goal`` literals."""
    by_type: dict[str, list[str]] = {}
    for obj, type_name in sorted(objects.items()):
        by_type.setdefault(type_name, []).append(obj)
    object_lines = "\n".join(f"    {' '.join(names)} - {type_name}" for type_name, names in sorted(by_type.items()))
    init_lines = "\n".join(f"    ({' '.join(atom)})" for atom in sorted(init))
    goal_lines = "\n".join(f"      {literal}" for literal in goal)
    return (f"(define (problem {name})\n  (:domain {domain.name})\n  (:objects\n{object_lines}\n  )\n"
            f"  (:init\n{init_lines}\n  )\n  (:goal (and\n{goal_lines}\n  ))\n)\n")


def undeclared_parent_types(text: str) -> list[str]:
    """Parent types named in ``(:types ...)`` that are not declared themselves.

    PDDL allows ``(:types slot - location)`` without declaring ``location``; some
    planners (pyperplan) reject it.
    """
    match = re.search(r"\(:types(.*?)\)", text, flags=re.S | re.I)
    if not match:
        return []
    tokens = re.sub(r";[^\n]*", "", match.group(1)).split()
    declared, parents = set(), []
    for index, token in enumerate(tokens):
        if token == "-":
            continue
        if index > 0 and tokens[index - 1] == "-":
            parents.append(token.lower())
        else:
            declared.add(token.lower())
    return sorted({p for p in parents if p not in declared and p != "object"})
