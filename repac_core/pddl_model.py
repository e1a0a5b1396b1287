"""PDDL domains and problems read with tarski into plain data, for repac's offline tools.

The plan validator (:mod:`repac_core.validate`) and ``repac domain diff`` /
``check`` (:mod:`repac_core.domain_tools`) need the whole of a domain, not only
the conjunctions of literals the knowledge base works with
(:mod:`repac_core.pddl`): formulas with ``or``, ``=``, ``forall`` and
``exists``, conditional and universal effects. tarski parses; this module turns
its objects into hashable tuples that are easy to evaluate and to compare:

- a formula is ``("atom", predicate, arguments)`` (equality is the predicate
  ``"="``), ``("not", f)``, ``("and", fs)``, ``("or", fs)``,
  ``("forall" | "exists", ((variable, type), ...), f)``, ``("true",)`` or
  ``("false",)``; arguments are ``?variables`` or object names;
- an :class:`Effect` is one add or delete of an atom, with the variables of the
  ``forall`` around it and the condition of its ``when`` (``("true",)`` if none).

Names are lower case (PDDL is case-insensitive; tarski lower-cases its input).
What these tools cannot represent is refused with a :class:`PDDLError` naming
the file, line and token: numeric fluents and action costs (``:functions``),
derived predicates, ``either`` types. Malformed PDDL is reported the same way.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from pathlib import Path

from .errors import PlanningError

Formula = tuple
TRUE: Formula = ("true",)


class PDDLError(PlanningError):
    """A PDDL file is malformed or uses what repac's tools do not support; names file, line and token."""

    def __init__(self, source: str, problem: str, line: int | None = None, token: str | None = None) -> None:
        self.source, self.problem, self.line, self.token = source, problem, line, token
        where = f"{source}:{line}" if line else source
        near = f" (at {token!r})" if token else ""
        super().__init__(f"{where}: {problem}{near}")


@dataclass(frozen=True)
class Effect:
    """One add or delete of ``atom`` under ``condition``, for every binding of ``variables``."""

    add: bool
    atom: Formula
    condition: Formula = TRUE
    variables: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class ActionModel:
    name: str
    parameters: tuple[tuple[str, str], ...]  # (?variable, type), in order
    precondition: Formula
    effects: tuple[Effect, ...]


@dataclass(frozen=True)
class DomainModel:
    """A domain as plain data: types with parents, predicate signatures, constants, actions."""

    name: str
    source: str
    text: str
    requirements: frozenset[str]
    parents: dict[str, str | None]  # type -> parent (None for object)
    predicates: dict[str, tuple[str, ...]]  # name -> argument types
    constants: dict[str, str]  # name -> type
    actions: dict[str, ActionModel]

    def is_a(self, type_name: str, wanted: str) -> bool:
        seen: set[str] = set()
        current: str | None = type_name
        while current is not None and current not in seen:
            if current == wanted:
                return True
            seen.add(current)
            current = self.parents.get(current)
        return False


@dataclass(frozen=True)
class ProblemModel:
    name: str
    source: str
    objects: dict[str, str]  # name -> type, the domain's constants included
    init: frozenset[tuple[str, ...]]  # ground atoms (predicate, argument, ...)
    goal: Formula


# -- reading ---------------------------------------------------------------------------------------
def _read_text(path: str | Path, what: str) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise PDDLError(str(path), f"cannot read the PDDL {what}: {getattr(error, 'strerror', None) or error}"
                        ) from error


def _reader():
    from tarski.io import PDDLReader  # stage 3 only

    return PDDLReader(raise_on_error=True, strict_with_requirements=False)


def read_domain(path: str | Path) -> DomainModel:
    """Parse a domain file; a :class:`PDDLError` names the file, line and token of what is wrong."""
    return parse_domain(_read_text(path, "domain"), str(path))


def parse_domain(text: str, source: str = "<domain>") -> DomainModel:
    reader = _reader()
    _refuse_unsupported(text, source)
    _parse(lambda: reader.parse_domain_string(text), text, source)
    return _domain_model(reader.problem, text, source)


def read_task(domain_path: str | Path, problem_path: str | Path) -> tuple[DomainModel, ProblemModel]:
    """Parse a domain and a problem of it; errors name the file at fault, its line and the token."""
    domain_text, problem_text = _read_text(domain_path, "domain"), _read_text(problem_path, "problem")
    reader = _reader()
    _refuse_unsupported(domain_text, str(domain_path))
    _parse(lambda: reader.parse_domain_string(domain_text), domain_text, str(domain_path))
    domain = _domain_model(reader.problem, domain_text, str(domain_path))
    _check_domain_name(problem_text, str(problem_path), domain.name)
    _refuse_unsupported(problem_text, str(problem_path))
    text, aliases = _alias_type_named_objects(problem_text, set(domain.parents))
    _parse(lambda: reader.parse_instance_string(text), problem_text, str(problem_path))
    return domain, _problem_model(reader.problem, domain, str(problem_path), aliases)


def _alias_type_named_objects(text: str, types: set[str]) -> tuple[str, dict[str, str]]:
    """PDDL allows an object named like a type (``gripper - gripper``), tarski does not (one namespace):
    such objects get another name for tarski, given back in the model (alias -> name)."""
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
    for name in clashes:
        alias = f"{name}-object"
        while alias in names or alias in types:
            alias += "-"
        aliases[alias] = name
    by_name = {name: alias for alias, name in aliases.items()}
    pattern = re.compile(r"(?<![\w?-])(" + "|".join(map(re.escape, clashes)) + r")(?![\w-])", flags=re.I)

    def swap(found: re.Match) -> str:
        start = found.start()
        while start > 0 and clean[start - 1].isspace():
            start -= 1
        is_type = clean[start - 1:start] == "-" or clean[max(0, start - 7):start].lower() == ":domain"
        return found.group(0) if is_type else by_name[found.group(0).lower()]

    return pattern.sub(swap, clean), aliases


_UNSUPPORTED = ((r"\(\s*:functions\b", "numeric fluents and action costs ((:functions ...)) are not supported"),
                (r"\(\s*:derived\b", "derived predicates ((:derived ...)) are not supported"),
                (r"\(\s*either\b", "'either' types are not supported"),
                (r"\(\s*:durative-action\b", "durative actions are not supported"))


def _refuse_unsupported(text: str, source: str) -> None:
    clean = _strip_comments(text)
    for pattern, problem in _UNSUPPORTED:
        match = re.search(pattern, clean, flags=re.I)
        if match:
            raise PDDLError(source, problem, _line_of(clean, match.start()), match.group(0).lstrip("( \t\n"))


def _check_domain_name(text: str, source: str, name: str) -> None:
    match = re.search(r"\(\s*:domain\s+([^\s()]+)", _strip_comments(text), flags=re.I)
    if match is None:
        raise PDDLError(source, "not a PDDL problem: no (:domain NAME)")
    if match.group(1).lower() != name:
        raise PDDLError(source, f"the problem is for domain {match.group(1)!r}, not {name!r}",
                        _line_of(text, match.start(1)), match.group(1))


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
        if len(match.group(1).split()) != wanted:
            return _line_of(clean, match.start())
    return None


# -- tarski objects -> plain data ------------------------------------------------------------------
_NUMERIC_SORTS = {"Real", "Integer", "Natural", "number"}


def _domain_model(problem, text: str, source: str) -> DomainModel:
    language = problem.language
    parents = {sort.name: parent.name if parent is not None else None
               for sort, parent in language.immediate_parent.items() if sort.name not in _NUMERIC_SORTS}
    predicates = {p.name: tuple(s.name for s in p.sort) for p in language.predicates if not p.builtin}
    constants = {c.symbol: c.sort.name for c in language.constants()}
    actions = {name: _action(action, source) for name, action in problem.actions.items()}
    match = re.search(r"\(:requirements([^)]*)\)", _strip_comments(text), flags=re.I)
    requirements = frozenset(r.lower() for r in (match.group(1).split() if match else ()))
    return DomainModel(problem.domain_name, source, text, requirements, parents, predicates, constants, actions)


def _problem_model(problem, domain: DomainModel, source: str, aliases: dict[str, str]) -> ProblemModel:
    def name(term) -> str:
        text = _term(term)
        return aliases.get(text, text)

    objects = {aliases.get(c.symbol, c.symbol): c.sort.name for c in problem.language.constants()}
    init = frozenset((atom.predicate.name, *(name(t) for t in atom.subterms)) for atom in problem.init.as_atoms()
                     if not _is_numeric(atom))
    return ProblemModel(problem.name, source, objects, init, _renamed(formula(problem.goal, source), aliases))


def _renamed(node: Formula, aliases: dict[str, str]) -> Formula:
    kind = node[0]
    if kind == "atom":
        return ("atom", node[1], tuple(aliases.get(a, a) for a in node[2]))
    if kind == "not":
        return ("not", _renamed(node[1], aliases))
    if kind in ("and", "or"):
        return (kind, tuple(_renamed(f, aliases) for f in node[1]))
    if kind in ("forall", "exists"):
        return (kind, node[1], _renamed(node[2], aliases))
    return node


def _is_numeric(atom) -> bool:
    return not hasattr(atom, "predicate")  # a function term = value (numeric init), refused earlier


def _term(term) -> str:
    from tarski.syntax import Constant, Variable

    if isinstance(term, Variable):
        return term.symbol if term.symbol.startswith("?") else f"?{term.symbol}"
    if isinstance(term, Constant):
        return str(term.symbol)
    raise PDDLError("<pddl>", f"function terms are not supported: {term}")


def formula(node, source: str = "<pddl>") -> Formula:
    """A tarski formula as the nested tuples described in the module docstring."""
    from tarski.syntax import (
        Atom,
        CompoundFormula,
        Connective,
        Contradiction,
        QuantifiedFormula,
        Quantifier,
        Tautology,
    )

    if node is None or isinstance(node, Tautology):
        return TRUE
    if isinstance(node, Contradiction):
        return ("false",)
    if isinstance(node, Atom):
        symbol = node.predicate.symbol
        name = symbol.value if hasattr(symbol, "value") else str(symbol)
        if node.predicate.builtin and name != "=":
            raise PDDLError(source, f"numeric comparisons are not supported: {node}")
        return ("atom", name, tuple(_term(t) for t in node.subterms))
    if isinstance(node, CompoundFormula):
        parts = tuple(formula(sub, source) for sub in node.subformulas)
        if node.connective is Connective.Not:
            return ("not", parts[0])
        return ("and" if node.connective is Connective.And else "or", parts)
    if isinstance(node, QuantifiedFormula):
        variables = tuple((_term(v), v.sort.name) for v in node.variables)
        return ("forall" if node.quantifier is Quantifier.Forall else "exists", variables,
                formula(node.formula, source))
    raise PDDLError(source, f"formula not supported: {node}")


def _action(action, source: str) -> ActionModel:
    where = f"{source}: action {action.name}"
    parameters = tuple((_term(v), v.sort.name) for v in action.parameters)
    effects: list[Effect] = []
    for effect in action.effects:
        effects += _effects(effect, (), TRUE, where)
    return ActionModel(action.name, parameters, formula(action.precondition, where), tuple(effects))


def _effects(effect, variables: tuple, condition: Formula, where: str) -> list[Effect]:
    from tarski.fstrips import AddEffect, DelEffect, UniversalEffect

    own = formula(getattr(effect, "condition", None), where)
    both = own if condition == TRUE else condition if own == TRUE else ("and", (condition, own))
    if isinstance(effect, AddEffect | DelEffect):
        return [Effect(isinstance(effect, AddEffect), formula(effect.atom, where), both, variables)]
    if isinstance(effect, UniversalEffect):
        inner = variables + tuple((_term(v), v.sort.name) for v in effect.variables)
        return [e for sub in effect.effects for e in _effects(sub, inner, both, where)]
    raise PDDLError(where, f"effect not supported (only add, delete, when and forall): {effect}")


# -- writing ---------------------------------------------------------------------------------------
def to_pddl(node: Formula, binding: dict[str, str] | None = None) -> str:
    """A formula as PDDL text, with ``binding``'s values for its variables."""
    binding = binding or {}
    kind = node[0]
    if kind == "atom":
        return "(" + " ".join((node[1], *(binding.get(a, a) for a in node[2]))) + ")"
    if kind == "not":
        return f"(not {to_pddl(node[1], binding)})"
    if kind in ("and", "or"):
        return f"({kind} " + " ".join(to_pddl(f, binding) for f in node[1]) + ")"
    if kind in ("forall", "exists"):
        bound = {variable for variable, _ in node[1]}
        free = {key: value for key, value in binding.items() if key not in bound}
        variables = " ".join(f"{variable} - {type_name}" for variable, type_name in node[1])
        return f"({kind} ({variables}) {to_pddl(node[2], free)})"
    return "(and)" if kind == "true" else "(or)"
