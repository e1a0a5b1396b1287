"""How blackboard objects become planning objects and facts, and effects become writes.

A symbol map (``domains/<name>/symbols.yaml``) says, per blackboard object type,
which PDDL type its objects have, and per predicate how its atoms follow from
the objects' parameters::

    objects:
      brick: brick
      location: {by: kind, types: {storage: slot, table: area}}   # chosen by a parameter
      gripper: gripper
    predicates:
      brick-at:         {link: location}      # (brick-at ?b ?l)  iff  b.location == l
      brick-in-gripper: {link: held_by}
      gripper-free:     {unlinked: held_by}   # (gripper-free ?g) iff no object has held_by == g
      slot-filled:      {linked: location}    # (slot-filled ?s)  iff some object has location == s
      fits:             {same: brick_type}    # (fits ?b ?s)      iff b.brick_type == s.brick_type
      assembled:        {flag: assembled}     # (assembled ?b)    iff b.assembled is true

``link`` and ``flag`` atoms can be made true or false by a skill's effects (the
map says which parameter to write); the others follow from them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import PlanningError
from .files import read_yaml
from .pddl import Domain

RULE_KINDS = ("link", "flag", "linked", "unlinked", "same")


@dataclass(frozen=True)
class Rule:
    predicate: str
    kind: str  # one of RULE_KINDS
    parameter: str
    types: tuple[str, ...]  # the predicate's argument types

    @property
    def writable(self) -> bool:
        return self.kind in ("link", "flag")


@dataclass(frozen=True)
class ObjectTyping:
    """The PDDL type of a blackboard object type, fixed or chosen by a parameter."""

    fixed: str | None = None
    by: str | None = None
    types: Mapping[str, str] | None = None

    def pddl_type(self, parameters: Mapping[str, Any]) -> str | None:
        if self.fixed is not None:
            return self.fixed
        return (self.types or {}).get(str(parameters.get(self.by)))


@dataclass(frozen=True)
class SymbolMap:
    objects: Mapping[str, ObjectTyping]
    rules: Mapping[str, Rule]
    source: str = "<symbols>"

    @classmethod
    def read(cls, path: str | Path, domain: Domain) -> SymbolMap:
        path = Path(path)
        data = read_yaml(path, lambda problem: PlanningError(f"{path}: {problem}"), "symbol map")
        return cls.parse(data, domain, str(path))

    @classmethod
    def parse(cls, data: Any, domain: Domain, source: str = "<symbols>") -> SymbolMap:
        def fail(key: str, problem: str) -> PlanningError:
            return PlanningError(f"{source}: {key}: {problem}")

        if not isinstance(data, dict) or set(data) - {"objects", "predicates"}:
            raise fail("-", "expected the keys 'objects' and 'predicates'")
        objects = {}
        for board_type, spec in (data.get("objects") or {}).items():
            typing = _typing(spec, f"objects.{board_type}", fail)
            for pddl_type in [typing.fixed] if typing.fixed else list((typing.types or {}).values()):
                if pddl_type not in domain.parents:
                    raise fail(f"objects.{board_type}", f"type {pddl_type!r} is not in the domain "
                               f"(types: {', '.join(sorted(domain.parents))})")
            objects[board_type] = typing
        rules = {}
        for predicate, spec in (data.get("predicates") or {}).items():
            where = f"predicates.{predicate}"
            if predicate not in domain.predicates:
                raise fail(where, f"the domain has no predicate {predicate!r}")
            if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in RULE_KINDS:
                raise fail(where, f"expected one of {', '.join(RULE_KINDS)}: PARAMETER")
            kind, parameter = next(iter(spec.items()))
            arity = len(domain.predicates[predicate].types)
            wanted = 2 if kind in ("link", "same") else 1
            if arity != wanted:
                raise fail(where, f"a {kind!r} rule needs a predicate of {wanted} argument(s), "
                           f"{predicate} has {arity}")
            rules[predicate] = Rule(predicate, kind, str(parameter), domain.predicates[predicate].types)
        return cls(objects, rules, source)


def _typing(spec: Any, key: str, fail: Any) -> ObjectTyping:
    if isinstance(spec, str):
        return ObjectTyping(fixed=spec)
    if isinstance(spec, dict) and isinstance(spec.get("by"), str) and isinstance(spec.get("types"), dict):
        return ObjectTyping(by=spec["by"], types={str(k): str(v) for k, v in spec["types"].items()})
    raise fail(key, "expected a PDDL type name, or {by: PARAMETER, types: {VALUE: TYPE}}")
