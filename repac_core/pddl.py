"""A PDDL domain as repac needs it, parsed with tarski (stage 3).

:class:`Domain` keeps what the knowledge base, the mission checker and the
planner need: types with their parents, constants, predicates with argument
types, actions with typed parameters, preconditions (the plain literals, and the
whole formula with ``or``, ``not``, ``=``, ``forall``, ``exists``), effects (plain,
and conditional ``when`` / ``forall`` ones), the requirements the domain declares
and the ones its constructs need (``features``). Nothing is silently dropped: a
construct repac cannot represent (numeric fluents, derived predicates, durative
actions) is an error naming the file, the line and the token. It also writes PDDL
problem files.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from .description import Literal
from .errors import PlanningError
from .formula import FALSE, TRUE, Formula, as_literal, as_literals, atom, conjuncts, requirements


@dataclass(frozen=True)
class Predicate:
    name: str
    types: tuple[str, ...]


@dataclass(frozen=True)
class Effect:
    """An effect that is not a plain add or delete: ``(when CONDITION LITERAL)``, possibly under
    ``(forall (VARIABLES) ...)``."""

    literal: Literal
    condition: Formula = TRUE
    variables: tuple[tuple[str, str], ...] = ()  # ("?x", type)

    def __str__(self) -> str:
        text = str(self.literal) if self.condition.op == "true" else f"(when {self.condition} {self.literal})"
        if self.variables:
            text = f"(forall ({' '.join(f'{v} - {t}' for v, t in self.variables)}) {text})"
        return text


@dataclass(frozen=True)
class Action:
    """An action. ``preconditions`` and ``effects`` are its plain literals (the whole of a STRIPS
    action); ``precondition`` is the whole precondition formula and ``conditional`` the effects
    under a condition or a quantifier, so nothing the domain says is lost."""

    name: str
    parameters: tuple[tuple[str, str], ...]  # (variable without '?', type)
    preconditions: tuple[Literal, ...]
    effects: tuple[Literal, ...]
    precondition: Formula = TRUE
    conditional: tuple[Effect, ...] = ()

    @property
    def is_strips(self) -> bool:
        """A conjunction of literals as precondition and only plain effects."""
        return not self.conditional and as_literals(self.precondition) is not None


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
    constants: dict[str, str] = field(default_factory=dict)  # constant -> type
    #: PDDL requirement -> the first construct that needs it, with its action and line
    features: dict[str, str] = field(default_factory=dict)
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
        _refuse_unrepresentable(text, source)
        reader = PDDLReader(raise_on_error=True, strict_with_requirements=False)
        try:
            reader.parse_domain_string(text)
        except Exception as error:  # noqa: BLE001 - tarski raises many kinds; all mean "bad domain"
            raise PlanningError(f"{source}: not a valid PDDL domain: {_located(error, text)}") from error
        problem = reader.problem
        language = problem.language
        parents = {sort.name: parent.name if parent is not None else None
                   for sort, parent in language.immediate_parent.items()
                   if sort.name not in _NUMERIC}
        predicates = {p.name: Predicate(p.name, tuple(s.name for s in p.sort))
                      for p in language.predicates if not p.builtin}
        constants = {c.name: c.sort.name for c in language.constants() if c.sort.name not in _NUMERIC}
        actions: dict[str, Action] = {}
        features: dict[str, str] = {}
        for name, action in problem.actions.items():
            where = f"in action {name} ({source}, line {_line_of(text, f'(:action {name}')})"
            actions[name] = _action(action, where)
            for requirement, construct in _action_features(actions[name], where).items():
                features.setdefault(requirement, construct)
        if re.search(r"\(\s*increase\s*\(\s*total-cost", text, flags=re.I):
            features.setdefault(":action-costs", f"(increase (total-cost) ...) in {source}")
        match = re.search(r"\(:requirements([^)]*)\)", text, flags=re.I)
        requirements = frozenset(r.lower() for r in (match.group(1).split() if match else ()))
        return cls(problem.domain_name, source, text, requirements, parents, predicates, actions, constants,
                   features)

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


_NUMERIC = ("Real", "Integer", "Natural", "number")
#: Constructs of PDDL that tarski reads but repac cannot represent: refused, naming the line.
_UNREPRESENTABLE = {":derived": "derived predicates", ":durative-action": "durative actions",
                    "(:functions": "numeric fluents"}


def _line_of(text: str, token: str, start: int = 0) -> int:
    """The 1-based line of the first ``token`` at or after ``start`` (1 when it cannot be found)."""
    index = text.lower().find(token.lower(), start)
    return text.count("\n", 0, index) + 1 if index >= 0 else 1


def _refuse_unrepresentable(text: str, source: str) -> None:
    code = re.sub(r";[^\n]*", lambda m: " " * len(m.group()), text)  # comments out, offsets kept
    for token, what in _UNREPRESENTABLE.items():
        index = code.lower().find(token)
        if index < 0:
            continue
        if token == "(:functions" and re.fullmatch(r"\(:functions\s*\(total-cost\)\s*(-\s*number\s*)?\)",
                                                   _balanced(code, index), flags=re.I):
            continue  # action costs: Fast Downward reads them from the domain text, which is passed on
        raise PlanningError(f"{source}, line {code.count(chr(10), 0, index) + 1}: {token!r}: {what} are not "
                            "supported by repac's PDDL reader")


def _balanced(text: str, start: int) -> str:
    depth = 0
    for index in range(start, len(text)):
        depth += {"(": 1, ")": -1}.get(text[index], 0)
        if depth == 0:
            return text[start:index + 1]
    return text[start:]


def _located(error: Exception, text: str) -> str:
    """tarski's message, with the line of the element it names when it names one."""
    message = str(error)
    name = getattr(error, "name", None)
    if name is None:
        found = re.search(r"applying element (\S+?)/\d+", message)  # ArityMismatch
        name = found.group(1) if found else None
    if name is None or "line " in message:
        return message
    body = text.lower().find("(:action")
    pattern = re.compile(rf"[(\s]{re.escape(str(name).lower())}[\s)]")
    found = pattern.search(text.lower(), max(body, 0))
    line = text.count("\n", 0, found.start()) + 1 if found else None
    return f"line {line}: {message} (token {name!r})" if line else message


def _term(term) -> str:  # tarski terms print as their names; variables keep the '?'
    return str(term.symbol) if hasattr(term, "symbol") else str(term)


def _formula(formula, where: str) -> Formula:
    """tarski's formula as a :class:`Formula`; what has no counterpart is an error naming it."""
    from tarski.syntax import Atom, CompoundFormula, Connective, QuantifiedFormula, Quantifier, Tautology
    from tarski.syntax.formulas import Contradiction

    if formula is None or isinstance(formula, Tautology):
        return TRUE
    if isinstance(formula, Contradiction):
        return FALSE
    if isinstance(formula, Atom):
        terms = tuple(_term(t) for t in formula.subterms)
        if formula.predicate.builtin:
            if str(formula.predicate.name) in ("=", "BuiltinPredicateSymbol.EQ") and len(terms) == 2:
                return Formula("=", terms=terms)
            raise PlanningError(f"{where}: the comparison {formula} is not supported")
        return atom(formula.predicate.name, terms)
    if isinstance(formula, CompoundFormula):
        children = tuple(_formula(sub, where) for sub in formula.subformulas)
        if formula.connective is Connective.And:
            return Formula("and", children)
        if formula.connective is Connective.Or:
            return Formula("or", children)
        if formula.connective is Connective.Not:
            return Formula("not", children)
    if isinstance(formula, QuantifiedFormula):
        variables = tuple((_term(v), v.sort.name) for v in formula.variables)
        op = "forall" if formula.quantifier is Quantifier.Forall else "exists"
        return Formula(op, (_formula(formula.formula, where),), variables=variables)
    raise PlanningError(f"{where}: the formula {formula} is not supported")


def _effects(effect, where: str, variables: tuple[tuple[str, str], ...] = ()) -> list[Effect]:
    from tarski.fstrips import AddEffect, DelEffect, UniversalEffect

    if isinstance(effect, UniversalEffect):
        inner = tuple((_term(v), v.sort.name) for v in effect.variables)
        if not isinstance(effect.condition, type(None)) and _formula(effect.condition, where).op != "true":
            raise PlanningError(f"{where}: a condition on a forall effect is not supported: {effect}")
        return [e for sub in effect.effects for e in _effects(sub, where, variables + inner)]
    if isinstance(effect, AddEffect | DelEffect):
        atom_ = effect.atom
        literal = Literal(atom_.predicate.name, tuple(_term(t) for t in atom_.subterms), isinstance(effect, DelEffect))
        return [Effect(literal, _formula(effect.condition, where), variables)]
    raise PlanningError(f"{where}: the effect {effect} is not supported (only add, delete, when and forall)")


def _action(action, where: str) -> Action:
    precondition = _formula(action.precondition, where)
    plain: list[Effect] = []
    conditional: list[Effect] = []
    for effect in action.effects:
        for one in _effects(effect, where):
            (plain if one.condition.op == "true" and not one.variables else conditional).append(one)
    literals = [as_literal(part) for part in conjuncts(precondition)]
    parameters = tuple((v.symbol.lstrip("?"), v.sort.name) for v in action.parameters)
    return Action(action.name, parameters, tuple(lit for lit in literals if lit is not None),
                  tuple(e.literal for e in plain), precondition, tuple(conditional))


def _action_features(action: Action, where: str) -> dict[str, str]:
    found = requirements(action.precondition, where)
    for effect in action.conditional:
        if effect.condition.op != "true" or effect.variables:
            found.setdefault(":conditional-effects", f"{effect} {where}")
        for requirement, construct in requirements(effect.condition, where).items():
            found.setdefault(requirement, construct)
    return found


def write_problem(domain: Domain, name: str, objects: dict[str, str], init: list[tuple[str, ...]],
                  goal: Iterable[Literal | Formula]) -> str:
    """A PDDL problem: ``objects`` name -> type (not the domain's constants), ``init`` atoms,
    ``goal`` conjuncts (literals or formulas)."""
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
