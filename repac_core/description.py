"""Skill descriptions: what a skill does, what it needs and what it changes, as data.

A :class:`SkillDescription` is readable without running the skill: the CLI, the
notebooks and the marketplace show it, the plan loader checks plans against it, and
in stage 3 the planner reads its preconditions and effects.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import DescriptionError, ParameterError
from .values import VALUE_TYPES, check_value


class _NoDefault:
    def __repr__(self) -> str:
        return "NO_DEFAULT"


NO_DEFAULT: Any = _NoDefault()
"""Marks a parameter without a default: it is required."""

_IDENTIFIER = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_PDDL_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")


@dataclass(frozen=True)
class Param:
    """A typed parameter or result, with its unit and default."""

    name: str
    type: str
    unit: str = ""
    default: Any = NO_DEFAULT
    description: str = ""

    @property
    def required(self) -> bool:
        return self.default is NO_DEFAULT

    def to_dict(self) -> dict[str, Any]:
        data: dict[str, Any] = {"name": self.name, "type": self.type}
        if self.unit:
            data["unit"] = self.unit
        if not self.required:
            data["default"] = self.default
        if self.description:
            data["description"] = self.description
        return data


@dataclass(frozen=True)
class ObjectSpec:
    """An object the skill acts on, with the object parameters it reads and writes."""

    name: str
    type: str
    parameters: tuple[str, ...] = ()
    results: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "type": self.type,
                "parameters": list(self.parameters), "results": list(self.results)}


@dataclass(frozen=True)
class Literal:
    """A PDDL literal over the skill's objects, e.g. ``(not (gripper-free ?gripper))``."""

    predicate: str
    arguments: tuple[str, ...]
    negated: bool = False

    def __str__(self) -> str:
        atom = "(" + " ".join((self.predicate, *self.arguments)) + ")"
        return f"(not {atom})" if self.negated else atom

    @property
    def variables(self) -> tuple[str, ...]:
        return tuple(a[1:] for a in self.arguments if a.startswith("?"))


def parse_literal(text: str) -> Literal:
    """Parse ``(pred ?a ?b)`` or ``(not (pred ?a))``; raises ``ValueError``."""
    tokens = re.findall(r"\(|\)|[^\s()]+", text)
    negated = tokens[:2] == ["(", "not"]
    if negated:
        if tokens[-1:] != [")"]:
            raise ValueError(f"malformed literal {text!r}")
        tokens = tokens[2:-1]
    if len(tokens) < 3 or tokens[0] != "(" or tokens[-1] != ")" or "(" in tokens[1:] or ")" in tokens[:-1]:
        raise ValueError(f"malformed literal {text!r}: expected (predicate ?object ...)")
    predicate, *arguments = tokens[1:-1]
    if not _PDDL_NAME.match(predicate) or predicate == "not":
        raise ValueError(f"malformed literal {text!r}: bad predicate name {predicate!r}")
    for argument in arguments:
        if not _PDDL_NAME.match(argument.removeprefix("?")):
            raise ValueError(f"malformed literal {text!r}: bad argument {argument!r}")
    return Literal(predicate, tuple(arguments), negated)


@dataclass(frozen=True)
class SkillDescription:
    """The self-description of a skill (Tables 1 and 2 of the REpac paper).

    Objects are parameters too: a skill acting on ``brick`` is called with
    ``brick=<object id>``. Preconditions and effects are PDDL literals whose
    variables (``?brick``) name the skill's objects.
    """

    name: str
    description: str
    parameters: tuple[Param, ...] = ()
    results: tuple[Param, ...] = ()
    objects: tuple[ObjectSpec, ...] = ()
    preconditions: tuple[str, ...] = ()
    effects: tuple[str, ...] = ()
    capabilities: frozenset[str] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        for name in ("parameters", "results", "objects", "preconditions", "effects"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "capabilities", frozenset(self.capabilities))

    # -- validation --------------------------------------------------------------
    def validate(self) -> SkillDescription:
        """Check the description; raises :class:`DescriptionError` naming the field."""
        if not isinstance(self.name, str) or not _IDENTIFIER.match(self.name):
            raise DescriptionError(str(self.name), "name", "must be an identifier like move_to_pose")
        self._fail_unless(isinstance(self.description, str) and self.description.strip(),
                          "description", "must be a non-empty text")
        self._check_params("parameters", self.parameters, reserved=[o.name for o in self.objects])
        self._check_params("results", self.results, reserved=[])
        self._check_objects()
        for kind in ("preconditions", "effects"):
            for index, text in enumerate(getattr(self, kind)):
                self._check_literal(f"{kind}[{index}]", text)
        return self

    def _fail_unless(self, condition: Any, field_name: str, problem: str) -> None:
        if not condition:
            raise DescriptionError(self.name, field_name, problem)

    def _check_params(self, kind: str, params: Iterable[Param], reserved: list[str]) -> None:
        seen = set(reserved)
        for index, param in enumerate(params):
            where = f"{kind}[{index}]"
            self._fail_unless(isinstance(param, Param), where, "must be a Param")
            where = f"{kind}.{param.name}"
            self._fail_unless(isinstance(param.name, str) and _IDENTIFIER.match(param.name),
                              f"{kind}[{index}].name", f"{param.name!r} is not an identifier")
            self._fail_unless(param.name not in seen, where, "duplicate name")
            seen.add(param.name)
            self._fail_unless(param.type in VALUE_TYPES, f"{where}.type",
                              f"unknown type {param.type!r} (known: {', '.join(VALUE_TYPES)})")
            if not param.required and param.default is not None:
                try:
                    check_value(param.type, param.default)
                except ValueError as error:
                    raise DescriptionError(self.name, f"{where}.default", str(error)) from error

    def _check_objects(self) -> None:
        seen: set[str] = set()
        for index, spec in enumerate(self.objects):
            where = f"objects.{getattr(spec, 'name', index)}"
            self._fail_unless(isinstance(spec, ObjectSpec), f"objects[{index}]", "must be an ObjectSpec")
            self._fail_unless(_IDENTIFIER.match(spec.name), f"objects[{index}].name",
                              f"{spec.name!r} is not an identifier")
            self._fail_unless(spec.name not in seen, where, "duplicate object")
            seen.add(spec.name)
            self._fail_unless(isinstance(spec.type, str) and _PDDL_NAME.match(spec.type),
                              f"{where}.type", f"{spec.type!r} is not a type name")
            for kind in ("parameters", "results"):
                names = getattr(spec, kind)
                self._fail_unless(all(isinstance(n, str) and _IDENTIFIER.match(n) for n in names),
                                  f"{where}.{kind}", "must be identifiers")
                self._fail_unless(len(set(names)) == len(names), f"{where}.{kind}", "duplicate name")

    def _check_literal(self, where: str, text: str) -> None:
        try:
            literal = parse_literal(text)
        except (ValueError, TypeError) as error:
            raise DescriptionError(self.name, where, str(error)) from error
        declared = {o.name for o in self.objects}
        for argument in literal.arguments:
            self._fail_unless(argument.startswith("?") and argument[1:] in declared, where,
                              f"{argument!r} is not one of the skill's objects "
                              f"({', '.join(sorted(declared)) or 'none declared'})")

    # -- use ---------------------------------------------------------------------
    @property
    def all_parameters(self) -> tuple[Param, ...]:
        """Object references (type ``object``) followed by the plain parameters."""
        return tuple(Param(o.name, "object", description=f"id of a {o.type}")
                     for o in self.objects) + self.parameters

    def parameter(self, name: str) -> Param | None:
        return next((p for p in self.all_parameters if p.name == name), None)

    def result(self, name: str) -> Param | None:
        return next((r for r in self.results if r.name == name), None)

    def bind(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """Check ``values`` against the parameters and fill in defaults.

        Raises :class:`ParameterError` listing every unknown, missing or mistyped
        parameter at once.
        """
        problems: list[str] = []
        declared = {p.name: p for p in self.all_parameters}
        bound: dict[str, Any] = {}
        for name in values:
            if name not in declared:
                problems.append(f"unknown parameter {name!r} (declared: {', '.join(declared) or 'none'})")
        for name, param in declared.items():
            if name not in values:
                if param.required:
                    problems.append(f"missing required parameter {name!r} ({param.type})")
                else:
                    bound[name] = param.default
                continue
            try:
                bound[name] = check_value(param.type, values[name])
            except ValueError as error:
                problems.append(f"parameter {name!r}: {error}")
        if problems:
            raise ParameterError(self.name, problems)
        return bound

    def parsed_preconditions(self) -> tuple[Literal, ...]:
        return tuple(parse_literal(t) for t in self.preconditions)

    def parsed_effects(self) -> tuple[Literal, ...]:
        return tuple(parse_literal(t) for t in self.effects)

    # -- data --------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "description": self.description,
            "parameters": [p.to_dict() for p in self.parameters],
            "results": [r.to_dict() for r in self.results],
            "objects": [o.to_dict() for o in self.objects],
            "preconditions": list(self.preconditions),
            "effects": list(self.effects),
            "capabilities": sorted(self.capabilities),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SkillDescription:
        """Build (and validate) a description from ``to_dict`` data."""
        name = str(data.get("name", "?"))
        try:
            return cls(
                name=data["name"],
                description=data.get("description", ""),
                parameters=tuple(_param(p) for p in data.get("parameters", ())),
                results=tuple(_param(r) for r in data.get("results", ())),
                objects=tuple(ObjectSpec(o["name"], o["type"], tuple(o.get("parameters", ())),
                                         tuple(o.get("results", ()))) for o in data.get("objects", ())),
                preconditions=tuple(data.get("preconditions", ())),
                effects=tuple(data.get("effects", ())),
                capabilities=frozenset(data.get("capabilities", ())),
            ).validate()
        except (KeyError, TypeError, AttributeError) as error:
            raise DescriptionError(name, "data", f"malformed description: {error!r}") from error


def _param(data: Mapping[str, Any]) -> Param:
    return Param(data["name"], data["type"], data.get("unit", ""),
                 data.get("default", NO_DEFAULT), data.get("description", ""))
