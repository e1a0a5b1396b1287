"""How blackboard objects become planning objects and facts, and effects become writes.

A symbol map (``symbols.yaml`` next to a domain) says, per blackboard object type,
which PDDL type its objects have, and per predicate how its atoms follow from the
objects' parameters. Every key and value is read as text (``on``, ``yes``, ``no``
stay names), and a refusal names the file and the line::

    objects:                                   # blackboard type -> PDDL type
      part: part
      location: {by: kind, types: {conveyor: conveyor, kit: kit-slot}}   # chosen by a parameter
    constants: {rack: location}                # planning objects that are not on the blackboard
    facts: ["(connected conveyor_1 cell_a)"]   # static atoms
    predicates:
      part-at:      {link: location}           # (part-at ?p ?l)     iff p.location == l
      placed:       {link: [tray, slot]}       # (placed ?p ?t ?s)   iff p.tray == t and p.slot == s
      holding:      {is: {location: hand}}     # (holding ?p)        iff p.location is the text "hand"
      slot-filled:  {linked: location}         # (slot-filled ?s)    iff some object has location == s
      slot-free:    {unlinked: location}       # (slot-free ?s)      iff no object has location == s
      accepts:      {same: part_kind}          # (accepts ?s ?p)     iff s.part_kind == p.part_kind
      inspected:    {flag: inspected}          # (inspected ?p)      iff p.inspected is true
      tool-mounted: {object: robot, link: tool}          # 1-ary: (tool-mounted ?t) iff robot.tool == t
      hand-empty:   {object: hand, unlinked: location}   # 0-ary: nothing has location == hand
      running:      {object: conveyor_1, flag: running}  # 0-ary: conveyor_1.running is true
      parts-waiting: {some: {type: part, location: conveyor_1}}   # 0-ary: a blackboard query
      line-clear:   {none: {type: part, status: jammed}}          # 0-ary: no object matches

``object: ID`` names a fixed blackboard object as the rule's subject, which is then
not an argument of the predicate: that is how 0-ary facts come from a parameter.
``link``, ``flag`` and ``is`` atoms can be made true or false by a skill's effects
(the map says which parameters to write); the others follow from them. Values of
``is`` and of queries compare as text: ``true``/``false`` match booleans, ``null``
matches a missing parameter.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .description import Literal, parse_literal
from .errors import PlanningError
from .pddl import Domain
from .yaml_strings import Lines, Where, read_strings

RULE_KINDS = ("link", "flag", "is", "linked", "unlinked", "same", "some", "none")
_WRITABLE = ("link", "flag", "is")
_SECTIONS = ("objects", "constants", "facts", "predicates")


def as_text(value: Any) -> str:
    """A blackboard value as a symbol map's text compares it: booleans as true/false, None as null."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


@dataclass(frozen=True)
class Rule:
    """How the atoms of one predicate follow from the blackboard."""

    predicate: str
    kind: str  # one of RULE_KINDS
    parameters: tuple[str, ...]  # blackboard parameters read (link: one per value argument; is: its keys)
    types: tuple[str, ...]  # the predicate's argument types
    subject: str | None = None  # a fixed blackboard object, not an argument of the predicate
    values: tuple[tuple[str, str], ...] = ()  # is / some / none: (parameter, text) pairs
    board_type: str | None = None  # some / none: only objects of this blackboard type

    @property
    def parameter(self) -> str:
        """The first parameter read (the only one for every kind but an n-ary ``link``)."""
        return self.parameters[0] if self.parameters else ""

    @property
    def fixed_subject(self) -> str:
        """The fixed blackboard object of a rule that has one (callers have checked ``subject``)."""
        if self.subject is None:
            raise ValueError(f"the rule of {self.predicate!r} has no fixed subject")
        return self.subject

    @property
    def writable(self) -> bool:
        return self.kind in _WRITABLE

    def matches(self, parameters: Mapping[str, Any]) -> bool:
        """``is`` / ``some`` / ``none``: whether an object's parameters have the rule's values."""
        return all(as_text(parameters.get(p)) == v for p, v in self.values)


@dataclass(frozen=True)
class ObjectTyping:
    """The PDDL type of a blackboard object type, fixed or chosen by a parameter."""

    fixed: str | None = None
    by: str | None = None
    types: Mapping[str, str] | None = None

    def pddl_type(self, parameters: Mapping[str, Any]) -> str | None:
        if self.fixed is not None:
            return self.fixed
        chosen = parameters.get(self.by) if self.by is not None else None  # by is set when fixed is not
        return (self.types or {}).get(as_text(chosen))


@dataclass(frozen=True)
class SymbolMap:
    objects: Mapping[str, ObjectTyping]
    rules: Mapping[str, Rule]
    source: str = "<symbols>"
    #: planning objects not on the blackboard: name -> PDDL type
    constants: Mapping[str, str] = field(default_factory=dict)
    #: static atoms, true whatever the blackboard says
    facts: tuple[Literal, ...] = ()

    @classmethod
    def read(cls, path: str | Path, domain: Domain) -> SymbolMap:
        path = Path(path)
        data, lines = read_strings(path, lambda problem: PlanningError(f"{path}: {problem}"), "symbol map")
        return cls.parse(data, domain, str(path), lines)

    @classmethod
    def parse(cls, data: Any, domain: Domain, source: str = "<symbols>", lines: Lines | None = None) -> SymbolMap:
        """From the document's data (strings only when read from a file; plain Python data is
        turned to text the same way) and the lines of its keys."""
        lines = lines or Lines()

        def fail(where: Where | str, problem: str) -> PlanningError:
            where = tuple(where.split(".")) if isinstance(where, str) else where
            line = lines.of(where)
            at = f", line {line}" if line else ""
            return PlanningError(f"{source}{at}: {'.'.join(where) or '-'}: {problem}")

        data = _texts(data)
        if not isinstance(data, dict) or set(data) - set(_SECTIONS):
            raise fail((), f"expected the keys {', '.join(map(repr, _SECTIONS))}")
        objects = {board_type: _typing(spec, ("objects", board_type), domain, fail)
                   for board_type, spec in _mapping(data, "objects", fail).items()}
        constants = {}
        for name, type_name in _mapping(data, "constants", fail).items():
            if not isinstance(type_name, str) or type_name not in domain.parents:
                raise fail(("constants", name), f"type {type_name!r} is not in the domain "
                           f"(types: {', '.join(sorted(domain.parents))})")
            constants[name] = type_name
        rules = {predicate: _rule(predicate, spec, ("predicates", predicate), domain, fail)
                 for predicate, spec in _mapping(data, "predicates", fail).items()}
        facts = _facts(data.get("facts"), domain, rules, fail)
        return cls(objects, rules, source, constants, facts)


def _texts(data: Any) -> Any:
    """Plain Python data as the string loader would have given it (keys and scalars as text)."""
    if isinstance(data, dict):
        return {as_text(k): _texts(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [_texts(v) for v in data]
    return as_text(data) if not isinstance(data, str) else data


def _mapping(data: dict[str, Any], key: str, fail: Callable[..., PlanningError]) -> dict[str, Any]:
    value = data.get(key)
    if value in (None, "", "null", "~"):
        return {}
    if not isinstance(value, dict):
        raise fail((key,), "expected a table (NAME: ...)")
    return value


def _typing(spec: Any, where: Where, domain: Domain, fail: Callable[..., PlanningError]) -> ObjectTyping:
    if isinstance(spec, str):
        typing = ObjectTyping(fixed=spec)
    elif isinstance(spec, dict) and isinstance(spec.get("by"), str) and isinstance(spec.get("types"), dict) \
            and set(spec) == {"by", "types"}:
        typing = ObjectTyping(by=spec["by"], types=dict(spec["types"]))
    else:
        raise fail(where, "expected a PDDL type name, or {by: PARAMETER, types: {VALUE: TYPE}}")
    for value, pddl_type in ({"": typing.fixed} if typing.fixed else dict(typing.types or {})).items():
        if not isinstance(pddl_type, str) or pddl_type not in domain.parents:
            at = (*where, "types", value) if value else where
            raise fail(at, f"type {pddl_type!r} is not in the domain (types: {', '.join(sorted(domain.parents))})")
    return typing


def _rule(predicate: str, spec: Any, where: Where, domain: Domain, fail: Callable[..., PlanningError]) -> Rule:
    if predicate not in domain.predicates:
        raise fail(where, f"the domain has no predicate {predicate!r} "
                   f"(predicates: {', '.join(sorted(domain.predicates))})")
    kinds = [k for k in spec if k in RULE_KINDS] if isinstance(spec, dict) else []
    if not isinstance(spec, dict) or len(kinds) != 1 or set(spec) - {kinds[0], "object"}:
        raise fail(where, f"expected one of {', '.join(RULE_KINDS)} (and optionally object: ID)")
    kind, value, subject = kinds[0], spec[kinds[0]], spec.get("object")
    types = domain.predicates[predicate].types
    if subject is not None and (not isinstance(subject, str) or kind in ("same", "some", "none")):
        raise fail((*where, "object"), f"a {kind!r} rule takes no object" if isinstance(subject, str)
                   else "expected the id of a blackboard object")
    parameters: tuple[str, ...] = ()
    values: tuple[tuple[str, str], ...] = ()
    board_type = None
    if kind == "link":
        parameters = (value,) if isinstance(value, str) else tuple(value) if isinstance(value, list) else ()
        if not parameters or not all(isinstance(p, str) and p for p in parameters):
            raise fail((*where, kind), "expected a parameter name or a list of them")
    elif kind in ("is", "some", "none"):
        if not isinstance(value, dict) or not all(isinstance(v, str) for v in value.values()):
            raise fail((*where, kind), "expected a table {PARAMETER: VALUE, ...}"
                       + (" (and optionally type: BLACKBOARD_TYPE)" if kind != "is" else ""))
        board_type = value.get("type") if kind != "is" else None
        values = tuple((p, v) for p, v in value.items() if not (kind != "is" and p == "type"))
        parameters = tuple(p for p, _ in values)
        if kind == "is" and not values:
            raise fail((*where, kind), "expected at least one PARAMETER: VALUE")
    else:
        if not isinstance(value, str) or not value:
            raise fail((*where, kind), "expected a parameter name")
        parameters = (value,)
    wanted = _arity(kind, len(parameters), subject is not None)
    if len(types) != wanted:
        shape = f"{kind!r} rule" + (" with an object" if subject is not None else "")
        raise fail(where, f"a {shape} needs a predicate of {wanted} argument(s), {predicate} has {len(types)}"
                   f" ({' '.join(types) or 'none'})")
    return Rule(predicate, kind, parameters, types, subject, values, board_type)


def _arity(kind: str, parameters: int, fixed: bool) -> int:
    if kind == "link":
        return parameters + (0 if fixed else 1)
    if kind == "same":
        return 2
    if kind in ("some", "none"):
        return 0
    return 0 if fixed else 1


def _facts(raw: Any, domain: Domain, rules: Mapping[str, Rule], fail: Callable[..., PlanningError]
           ) -> tuple[Literal, ...]:
    if raw in (None, "", "null", "~"):
        return ()
    if not isinstance(raw, list) or not all(isinstance(f, str) for f in raw):
        raise fail(("facts",), "expected a list of atoms, e.g. [\"(connected a b)\"]")
    def failing(i: int) -> Callable[[str], PlanningError]:
        return lambda problem: fail(("facts", str(i)), problem)

    return tuple(static_fact(text, domain, rules, failing(i)) for i, text in enumerate(raw))


def static_fact(text: str, domain: Domain, rules: Mapping[str, Rule], fail: Callable[[str], Exception]) -> Literal:
    """A static atom, checked for its predicate and arity (its objects are checked by the KB)."""
    try:
        literal = parse_literal(text) if text.strip() != "" else None
    except ValueError as error:
        raise fail(str(error)) from error
    if literal is None or literal.negated or any(a.startswith("?") for a in literal.arguments):
        raise fail(f"{text!r}: expected a ground atom such as (connected a b)")
    predicate = domain.predicates.get(literal.predicate)
    if predicate is None:
        raise fail(f"unknown predicate {literal.predicate!r} in {text} "
                   f"(the domain has: {', '.join(sorted(domain.predicates))})")
    if len(predicate.types) != len(literal.arguments):
        raise fail(f"{literal.predicate} takes {len(predicate.types)} argument(s), got {len(literal.arguments)}: "
                   f"{text}")
    if literal.predicate in rules:
        raise fail(f"{literal}: predicate {literal.predicate!r} follows from the blackboard (predicates."
                   f"{literal.predicate}); a static fact cannot also give it")
    return literal
