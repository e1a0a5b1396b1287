"""Why a literal is false: what the blackboard says instead, read through the symbol map.

A refused precondition is only useful if it says what is the case: ``(gripper-free
gripper)`` is false *because* ``brick12.location is gripper``. The symbol map's rule of
the predicate says which parameters to show; nothing here knows any domain.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .description import Literal
from .symbols import as_text

if TYPE_CHECKING:
    from .kb import KnowledgeBase

_SHOWN = 5  # objects named at most when many point at one


@dataclass(frozen=True)
class Unmet:
    """A precondition that does not hold: as written (``lifted``), bound to object ids, and why."""

    lifted: Literal
    literal: Literal
    instead: str

    def __str__(self) -> str:
        return f"precondition {self.lifted} is false: {self.literal} does not hold ({self.instead})"

    def to_json(self) -> dict[str, str]:
        return {"precondition": str(self.lifted), "literal": str(self.literal), "instead": self.instead}


def bind(literal: Literal, bindings: Mapping[str, Any]) -> Literal:
    """``literal`` with each ``?name`` replaced by ``bindings[name]`` (an object id); a
    variable without a binding stays as it is."""
    arguments = tuple(str(bindings[a[1:]]) if a.startswith("?") and a[1:] in bindings else a
                      for a in literal.arguments)
    return Literal(literal.predicate, arguments, literal.negated)


def explain(kb: KnowledgeBase, literal: Literal) -> str:
    """What the blackboard says about the atom of ``literal`` (which is false)."""
    typing = _typing(kb, literal)
    if typing:
        return typing
    rule = kb.symbols.rules.get(literal.predicate)
    if rule is None:
        state = "true" if not literal.negated else "false"
        return (f"no rule of the symbol map {kb.symbols.source} derives {literal.predicate}: "
                f"only a static fact or an earlier effect makes it {state}")
    subject = rule.subject if rule.subject is not None else (literal.arguments[0] if literal.arguments else "")
    values = _values(kb, subject)
    kind = rule.kind
    if kind in ("link", "flag", "is"):
        return ", ".join(_said(subject, p, values) for p in rule.parameters)
    if kind in ("linked", "unlinked"):
        pointing = sorted(kb._sources.get((rule.parameter, subject), ()))
        if not pointing:
            return f"nothing has {rule.parameter} {subject}"
        more = f" and {len(pointing) - _SHOWN} more" if len(pointing) > _SHOWN else ""
        return ", ".join(f"{o}.{rule.parameter} is {subject}" for o in pointing[:_SHOWN]) + more
    if kind == "same":
        other = literal.arguments[1]
        return f"{_said(subject, rule.parameter, values)}, {_said(other, rule.parameter, _values(kb, other))}"
    matching = sorted(kb._matches.get(rule.predicate, ()))  # some / none
    wanted = ", ".join(f"{p} {v}" for p, v in rule.values)
    of_type = f" {rule.board_type}" if rule.board_type else ""
    if not matching:
        return f"no{of_type} object has {wanted}"
    return f"{', '.join(matching[:_SHOWN])} ha{'s' if len(matching) == 1 else 've'} {wanted}"


def _values(kb: KnowledgeBase, object_id: str) -> Mapping[str, Any] | None:
    found = kb.board.find(object_id)
    return None if found is None else found.parameters


def _said(object_id: str, parameter: str, values: Mapping[str, Any] | None) -> str:
    if values is None:
        return f"{object_id} is not on the blackboard"
    if parameter not in values:
        return f"{object_id} has no {parameter}"
    return f"{object_id}.{parameter} is {as_text(values[parameter])}"


def _typing(kb: KnowledgeBase, literal: Literal) -> str:
    """An argument that is not a planning object of the predicate's type makes any atom false."""
    predicate = kb.domain.predicates.get(literal.predicate)
    if predicate is None:
        return ""
    for argument, wanted in zip(literal.arguments, predicate.types, strict=False):
        if argument.startswith("?"):
            return f"{argument} is not bound to an object"
        found = kb.type_of(argument)
        if found is None:
            on_board = kb.board.find(argument)
            where = f"it is a {on_board.type} on the blackboard, which the symbol map {kb.symbols.source} " \
                    "does not make a planning object" if on_board is not None else "no such object"
            return f"{argument} is no planning object ({where})"
        if not kb.domain.is_a(found, wanted):
            return f"{argument} is a {found}, not a {wanted}"
    return ""
