"""PDDL domains and problems as repac keeps them, parsed with tarski (stage 3): repac's one reader.

:class:`Domain` keeps the whole of a domain, for every user: the knowledge base,
the mission checker and the planner (with the backends' capability checks), the
plan validator (:mod:`repac_core.validate`) and ``repac domain diff`` / ``check``.
It holds types with their parents, constants, predicates with argument types,
actions with typed parameters, preconditions (the plain literals, and the whole
:class:`~repac_core.formula.Formula` with ``or``, ``not``, ``=``, ``forall``,
``exists``), effects (plain, and conditional ``when`` / ``forall`` ones), the
requirements the domain declares and the ones its constructs need
(``features``). :func:`read_task` reads a problem of it (:class:`Problem`).

Nothing is silently dropped: what repac cannot represent (numeric fluents,
derived predicates, ``either`` types, durative actions) and malformed PDDL are a
:class:`PDDLError` naming the file, the line and the token. Action costs
(``(:functions (total-cost))``) are read for Fast Downward, which takes them from
the domain's text. Names are lower case (PDDL is case-insensitive; tarski
lower-cases its input). It also writes PDDL problem files.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from .description import Literal
from .errors import PlanningError
from .formula import FALSE, TRUE, Formula, as_literal, as_literals, atom, conjunction, conjuncts, requirements


class PDDLError(PlanningError):
    """A PDDL file is malformed or uses what repac does not support; names file, line and token."""

    def __init__(self, source: str, problem: str, line: int | None = None, token: str | None = None) -> None:
        self.source, self.problem, self.line, self.token = source, problem, line, token
        where = f"{source}:{line}" if line else source
        near = f" (at {token!r})" if token else ""
        super().__init__(f"{where}: {problem}{near}")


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

    @property
    def all_effects(self) -> tuple[Effect, ...]:
        """Every effect as an :class:`Effect`, the plain ones first (condition true, no variables)."""
        return (*(Effect(literal) for literal in self.effects), *self.conditional)

    @property
    def signature(self) -> str:
        """The parameters as PDDL writes them: ``?brick - brick ?location - area``."""
        return " ".join(f"?{v} - {t}" for v, t in self.parameters)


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
        """Parse a domain file; a :class:`PDDLError` names the file, line and token of what is wrong."""
        return cls.parse(_read_text(path, "domain"), str(path))

    @classmethod
    def parse(cls, text: str, source: str = "<domain>") -> Domain:
        return _parse_domain(_reader(), text, source)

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


def _read_text(path: str | Path, what: str) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise PDDLError(str(path), f"cannot read the PDDL {what}: {getattr(error, 'strerror', None) or error}"
                        ) from error


def _reader():
    from tarski.io import PDDLReader  # stage 3 only

    return PDDLReader(raise_on_error=True, strict_with_requirements=False)


def _parse_domain(reader, text: str, source: str) -> Domain:
    """The domain ``text`` parsed into ``reader`` (which a problem of it is parsed with next)."""
    undeclared = undeclared_parent_types(text)
    if undeclared:  # tarski (and pyperplan) refuse these; say so plainly
        raise PDDLError(source, f"parent type(s) {', '.join(undeclared)} used in (:types ...) but not declared "
                        "there (declare them, e.g. 'location - object')", _first_use(text, undeclared[0]))
    _refuse_unsupported(text, source)
    _parse(lambda: reader.parse_domain_string(text), text, source)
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
        where = f"in action {name} ({source}, line {_line_of_token(text, f'(:action {name}')})"
        actions[name] = _action(action, where)
        for requirement, construct in _action_features(actions[name], where).items():
            features.setdefault(requirement, construct)
    if re.search(r"\(\s*increase\s*\(\s*total-cost", text, flags=re.I):
        features.setdefault(":action-costs", f"(increase (total-cost) ...) in {source}")
    match = re.search(r"\(:requirements([^)]*)\)", _strip_comments(text), flags=re.I)
    requirements_ = frozenset(r.lower() for r in (match.group(1).split() if match else ()))
    return Domain(problem.domain_name, source, text, requirements_, parents, predicates, actions, constants, features)


def _line_of_token(text: str, token: str, start: int = 0) -> int:
    """The 1-based line of the first ``token`` at or after ``start`` (1 when it cannot be found)."""
    index = text.lower().find(token.lower(), start)
    return text.count("\n", 0, index) + 1 if index >= 0 else 1


_UNSUPPORTED = ((r"\(\s*:functions\b", "numeric fluents ((:functions ...)) are not supported"),
                (r"\(\s*:derived\b", "derived predicates ((:derived ...)) are not supported"),
                (r"\(\s*either\b", "'either' types are not supported"),
                (r"\(\s*:durative-action\b", "durative actions are not supported"))


def _refuse_unsupported(text: str, source: str) -> None:
    clean = _strip_comments(text)
    for pattern, problem in _UNSUPPORTED:
        for match in re.finditer(pattern, clean, flags=re.I):
            if problem.startswith("numeric") and re.fullmatch(
                    r"\(\s*:functions\s*\(\s*total-cost\s*\)\s*(-\s*number\s*)?\)",
                    _balanced(clean, match.start()), flags=re.I):
                continue  # action costs: Fast Downward reads them from the domain text, which is passed on
            raise PDDLError(source, problem, _line_of(clean, match.start()), match.group(0).lstrip("( \t\n"))


def _balanced(text: str, start: int) -> str:
    depth = 0
    for index in range(start, len(text)):
        depth += {"(": 1, ")": -1}.get(text[index], 0)
        if depth == 0:
            return text[start:index + 1]
    return text[start:]


def _parse(parse, text: str, source: str) -> None:
    from tarski.errors import TarskiError
    from tarski.io._fstrips.reader import ParsingError, UnsupportedLanguageFeature

    try:
        parse()
    except ParsingError as error:
        raise _syntax_error(str(error), text, source) from error
    except UnsupportedLanguageFeature as error:
        raise PDDLError(source, f"not supported: {error}") from error
    except (TarskiError, SyntaxError) as error:
        raise _semantic_error(error, text, source) from error
    except Exception as error:  # noqa: BLE001 - tarski's visitors raise plain errors on odd input
        raise PDDLError(source, f"not valid PDDL: {type(error).__name__}: {error}") from error


def _syntax_error(message: str, text: str, source: str) -> PDDLError:
    """tarski's ANTLR messages read 'line L:C what at input 'TOKEN''."""
    match = re.match(r"line (\d+):(\d+) (.*)", message, flags=re.S)
    if match is None:
        return PDDLError(source, f"malformed PDDL: {message}")
    line, column, what = int(match.group(1)), int(match.group(2)), match.group(3).strip()
    quoted = re.search(r"(?:input|at:) '([^']*)'", what)
    token = quoted.group(1) if quoted else _token_at(text, line, column)
    return PDDLError(source, f"malformed PDDL, column {column + 1}: {what}", line, token)


def _token_at(text: str, line: int, column: int) -> str | None:
    lines = text.splitlines()
    if not 0 < line <= len(lines):
        return None
    found = re.match(r"\(|\)|[^\s()]+", lines[line - 1][column:])
    return found.group(0) if found else None


def _semantic_error(error: Exception, text: str, source: str) -> PDDLError:
    """Undefined names and arity mismatches carry no position: find the first use in the text."""
    message = str(error)
    name = re.search(r'Undefined element "([^"]+)"', message)
    kind = type(error).__name__
    if name:
        token = name.group(1)
        what = {"UndefinedPredicate": "unknown predicate", "UndefinedConstant": "unknown object",
                "UndefinedVariable": "undeclared variable", "UndefinedSort": "unknown type"}.get(kind, "unknown name")
        return PDDLError(source, f"{what} {token!r}", _first_use(text, token), token)
    duplicate = re.search(r'Duplicate definition of element "([^"]+)"', message)
    if duplicate:
        token = duplicate.group(1)
        return PDDLError(source, f"{token!r} is declared twice", _first_use(text, token, nth=2), token)
    arity = re.search(r"applying element ([^\s/]+)/(\d+)", message)
    if arity:
        token, wanted = arity.group(1), int(arity.group(2))
        return PDDLError(source, f"{token} takes {wanted} argument(s)", _wrong_arity_line(text, token, wanted), token)
    return PDDLError(source, f"not valid PDDL: {message}")


def _strip_comments(text: str) -> str:
    return re.sub(r";[^\n]*", lambda m: " " * len(m.group(0)), text)


def _line_of(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def _first_use(text: str, token: str, nth: int = 1) -> int | None:
    """The line of the ``nth`` whole-word use of ``token`` (outside comments)."""
    clean = _strip_comments(text)
    uses = re.finditer(rf"(?<![\w?-]){re.escape(token)}(?![\w-])", clean, flags=re.I)
    match = next(itertools.islice(uses, nth - 1, None), None)
    return _line_of(clean, match.start()) if match else None


def _wrong_arity_line(text: str, predicate: str, wanted: int) -> int | None:
    clean = _strip_comments(text)
    for match in re.finditer(rf"\(\s*{re.escape(predicate)}((?:\s+[^\s()]+)*)\s*\)", clean, flags=re.I):
        arguments = match.group(1).split()
        if "-" not in arguments and len(arguments) != wanted:  # a typed declaration is no use
            return _line_of(clean, match.start())
    return None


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
            raise PDDLError(where, f"the comparison {formula} is not supported")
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
    raise PDDLError(where, f"the formula {formula} is not supported")


def _effects(effect, where: str, variables: tuple[tuple[str, str], ...] = (), condition: Formula = TRUE
             ) -> list[Effect]:
    """The add and delete effects under ``effect``, each with the conjunction of the ``when``
    conditions around it and the variables of the ``forall`` ones."""
    from tarski.fstrips import AddEffect, DelEffect, UniversalEffect

    own = _formula(getattr(effect, "condition", None), where)
    both = conjunction((condition, own))
    if isinstance(effect, UniversalEffect):
        inner = tuple((_term(v), v.sort.name) for v in effect.variables)
        return [e for sub in effect.effects for e in _effects(sub, where, variables + inner, both)]
    if isinstance(effect, AddEffect | DelEffect):
        atom_ = effect.atom
        literal = Literal(atom_.predicate.name, tuple(_term(t) for t in atom_.subterms), isinstance(effect, DelEffect))
        return [Effect(literal, both, variables)]
    raise PDDLError(where, f"the effect {effect} is not supported (only add, delete, when and forall)")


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


# -- problems ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Problem:
    """A parsed PDDL problem of a :class:`Domain` (the plan validator's and ``repac plan``'s input)."""

    name: str
    source: str
    objects: dict[str, str]  # name -> type, the domain's constants included
    init: frozenset[tuple[str, ...]]  # ground atoms (predicate, argument, ...)
    goal: Formula


def read_domain(path: str | Path) -> Domain:
    """:meth:`Domain.read`."""
    return Domain.read(path)


def parse_domain(text: str, source: str = "<domain>") -> Domain:
    """:meth:`Domain.parse`."""
    return Domain.parse(text, source)


def read_task(domain_path: str | Path, problem_path: str | Path) -> tuple[Domain, Problem]:
    """Parse a domain and a problem of it; errors name the file at fault, its line and the token."""
    domain_text, problem_text = _read_text(domain_path, "domain"), _read_text(problem_path, "problem")
    reader = _reader()
    domain = _parse_domain(reader, domain_text, str(domain_path))
    _check_domain_name(problem_text, str(problem_path), domain.name)
    _refuse_unsupported(problem_text, str(problem_path))
    text, aliases = _alias_type_named_objects(problem_text, set(domain.parents))
    _parse(lambda: reader.parse_instance_string(text), problem_text, str(problem_path))
    problem = reader.problem

    def name(term) -> str:
        text = _term(term)
        return aliases.get(text, text)

    objects = {aliases.get(c.name, c.name): c.sort.name for c in problem.language.constants()
               if c.sort.name not in _NUMERIC}
    init = frozenset((a.predicate.name, *(name(t) for t in a.subterms)) for a in problem.init.as_atoms()
                     if hasattr(a, "predicate"))  # a function term = value (numeric init) is refused earlier
    goal = _renamed(_formula(problem.goal, f"in the goal ({problem_path})"), aliases)
    return domain, Problem(problem.name, str(problem_path), objects, init, goal)


def _check_domain_name(text: str, source: str, name: str) -> None:
    match = re.search(r"\(\s*:domain\s+([^\s()]+)", _strip_comments(text), flags=re.I)
    if match is None:
        raise PDDLError(source, "not a PDDL problem: no (:domain NAME)")
    if match.group(1).lower() != name:
        raise PDDLError(source, f"the problem is for domain {match.group(1)!r}, not {name!r}",
                        _line_of(text, match.start(1)), match.group(1))


def _alias_type_named_objects(text: str, types: set[str]) -> tuple[str, dict[str, str]]:
    """PDDL allows an object named like a type (``gripper - gripper``), tarski does not (one namespace):
    such objects get another name for tarski, given back in the problem (alias -> name)."""
    clean = _strip_comments(text)
    match = re.search(r"\(\s*:objects\b([^()]*)\)", clean, flags=re.I)
    if match is None:
        return text, {}
    tokens = match.group(1).lower().split()
    names = {t for i, t in enumerate(tokens) if t != "-" and (i == 0 or tokens[i - 1] != "-")}
    clashes = sorted(names & types)
    if not clashes:
        return text, {}
    aliases = {}
    for clash in clashes:
        alias = f"{clash}-object"
        while alias in names or alias in types:
            alias += "-"
        aliases[alias] = clash
    by_name = {clash: alias for alias, clash in aliases.items()}
    pattern = re.compile(r"(?<![\w?-])(" + "|".join(map(re.escape, clashes)) + r")(?![\w-])", flags=re.I)

    def swap(found: re.Match) -> str:
        start = found.start()
        while start > 0 and clean[start - 1].isspace():
            start -= 1
        is_type = clean[start - 1:start] == "-" or clean[max(0, start - 7):start].lower() == ":domain"
        return found.group(0) if is_type else by_name[found.group(0).lower()]

    return pattern.sub(swap, clean), aliases


def _renamed(formula: Formula, aliases: dict[str, str]) -> Formula:
    """``formula`` with the aliased object names given back."""
    if not aliases:
        return formula
    if formula.op == "atom":
        return atom(formula.atom_literal.predicate, (aliases.get(a, a) for a in formula.atom_literal.arguments))
    if formula.op == "=":
        return Formula("=", terms=tuple(aliases.get(t, t) for t in formula.terms))
    return Formula(formula.op, tuple(_renamed(c, aliases) for c in formula.children), variables=formula.variables)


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
