"""One planning task over several cells: each cell (its robot) is a PDDL object.

Every cell sends its planning state (``planning`` query: its domain, objects, atoms,
the action table, and the mission's goal grounded on its own objects). From them:

- the **domain** is the cells' common domain (they must run the same one) plus the type
  ``cell``, the predicate ``(owned-by ?o - object ?c - cell)``, and, in every action, a
  first parameter ``?cell - cell`` with ``(owned-by ?p ?cell)`` for each of the action's
  own parameters: an action can only take objects of one cell, so it runs on that cell;
- the **objects** are every cell's objects namespaced as ``CELL.ID`` (two cells may both
  have a ``slot_3``: they are different slots), each ``(owned-by CELL.ID CELL)``, and the
  cell names themselves (type ``cell``); the domain's constants stay shared;
- the **initial state** is the union of the cells' atoms, renamed; the **goal** the union
  of each cell's grounded goal, renamed.

A planned action ``(pick_brick cell1 cell1.brick_0 cell1.table cell1.gripper)`` goes back
to cell ``cell1`` as a step on its own ids, through that cell's action table.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from repac_core.pddl import Domain, write_problem

from .errors import RemoteError

CELL_TYPE = "cell"
OWNED_BY = "owned-by"
SEPARATOR = "."
_TOKEN = re.compile(r"\(|\)|[^\s()]+")


class CombinedError(RemoteError):
    """The cells cannot be planned over together (different domains, a name clash, a bad plan line)."""


@dataclass(frozen=True)
class CellState:
    """One cell's planning state, as its ``planning`` query gives it."""

    name: str
    domain: str
    objects: dict[str, str]
    atoms: tuple[tuple[str, ...], ...]
    goal: tuple[str, ...]
    actions: dict[str, dict[str, Any]]

    @classmethod
    def from_reply(cls, name: str, data: Mapping[str, Any]) -> CellState:
        return cls(name, data["domain"], dict(data["objects"]), tuple(tuple(a) for a in data["atoms"]),
                   tuple(data.get("goal", ())), dict(data.get("actions", {})))


@dataclass(frozen=True)
class PlannedStep:
    """One action of the combined plan, as its cell runs it."""

    index: int
    cell: str
    action: str
    arguments: tuple[str, ...]  # the cell's own object ids
    names: tuple[str, ...]  # the same objects in the combined problem (CELL.ID, constants as they are)
    step: dict[str, Any]  # the plan step the cell runs (its action table applied)

    def __str__(self) -> str:
        return f"({self.action} {' '.join(self.names)}) on {self.cell}"


class CombinedTask:
    """The combined domain and problem of ``cells`` for one mission, and the way back from a plan."""

    def __init__(self, cells: Mapping[str, CellState], name: str = "mission") -> None:
        if not cells:
            raise CombinedError("a combined mission needs at least one cell")
        texts = {state.domain for state in cells.values()}
        if len(texts) > 1:
            raise CombinedError(f"cells {', '.join(map(repr, cells))} run different planning domains: "
                                "one mission over several cells needs the same domain on each")
        self.cells = dict(cells)
        self.base = Domain.parse(next(iter(texts)), "<the cells' domain>")
        self._check_free_names()
        self.variable = _free_variable(self.base)
        self.domain_text = self._domain_text()
        self.domain = Domain.parse(self.domain_text, "<combined domain>")
        self.owner: dict[str, tuple[str, str]] = {}  # combined name -> (cell, own id)
        self.objects: dict[str, str] = {}
        init: set[tuple[str, ...]] = set()
        goal: list[str] = []
        for cell, state in self.cells.items():
            rename = self._rename(cell, state)
            self.objects[cell] = CELL_TYPE
            for own, type_name in state.objects.items():
                self.objects[rename[own]] = type_name
                init.add((OWNED_BY, rename[own], cell))
            for atom in state.atoms:
                init.add((atom[0], *(rename.get(a, a) for a in atom[1:])))
            goal += [_renamed(part, rename) for part in state.goal]
        for constant in self.base.constants:  # shared: every cell may use them
            init.update((OWNED_BY, constant, cell) for cell in self.cells)
        self.init = sorted(init)
        self.goal = goal
        self.problem_text = write_problem(self.domain, name, self.objects, self.init, self.goal)
        self._spelled = {n.lower(): n for n in (*self.objects, *self.base.constants)}

    def _check_free_names(self) -> None:
        taken = {CELL_TYPE: set(self.base.parents), OWNED_BY: set(self.base.predicates)}
        for name, names in taken.items():
            if name in names:
                raise CombinedError(f"the cells' domain {self.base.name!r} already has {name!r}: the combined "
                                    f"domain adds the type {CELL_TYPE!r} and the predicate {OWNED_BY!r}")
        if ":typing" not in self.base.requirements:
            raise CombinedError(f"the cells' domain {self.base.name!r} is untyped: the combined domain needs "
                                ":typing (the cell is a typed parameter)")

    def _rename(self, cell: str, state: CellState) -> dict[str, str]:
        rename = {}
        for own in state.objects:
            combined = f"{cell}{SEPARATOR}{own}"
            if combined in self.owner or combined in self.cells or combined in self.base.constants:
                raise CombinedError(f"object {own!r} of cell {cell!r} and another name both give {combined!r}")
            self.owner[combined] = (cell, own)
            rename[own] = combined
        return rename

    def _domain_text(self) -> str:
        base, v = self.base, self.variable
        types = [f"{t} - {base.parents[t]}" for t in _parents_first(base.parents)] + [f"{CELL_TYPE} - object"]
        predicates = [f"({p.name}{''.join(f' ?a{i} - {t}' for i, t in enumerate(p.types))})"
                      for p in base.predicates.values()]
        predicates.append(f"({OWNED_BY} ?o - object ?c - {CELL_TYPE})")
        lines = [f"(define (domain {base.name}-cells)",
                 f"  (:requirements {' '.join(sorted(base.requirements))})",
                 f"  (:types {' '.join(types)})"]
        if base.constants:
            lines.append(f"  (:constants {' '.join(f'{c} - {t}' for c, t in sorted(base.constants.items()))})")
        lines.append(f"  (:predicates {' '.join(predicates)})")
        for action in base.actions.values():
            parameters = " ".join(f"?{p} - {t}" for p, t in action.parameters)
            owned = " ".join(f"({OWNED_BY} ?{p} ?{v})" for p, _ in action.parameters)
            effects = " ".join([*map(str, action.effects), *map(str, action.conditional)])
            lines += [f"  (:action {action.name}",
                      f"    :parameters (?{v} - {CELL_TYPE} {parameters})",
                      f"    :precondition (and {owned} {action.precondition})",
                      f"    :effect (and {effects}))"]
        return "\n".join(lines) + ")\n"

    def step(self, index: int, line: str) -> PlannedStep:
        """The planner's ``index``-th plan line as a step of the cell it names first."""
        tokens = line.strip().strip("()").split()
        if len(tokens) < 2:
            raise CombinedError(f"cannot read plan line {line!r}")
        action = next((a for a in self.base.actions.values() if a.name.lower() == tokens[0].lower()), None)
        names = tuple(self._spelled.get(t.lower(), t) for t in tokens[1:])
        cell = names[0]
        if action is None or cell not in self.cells or len(names) - 1 != len(action.parameters):
            raise CombinedError(f"the planner returned {line!r}: not an action of the combined domain")
        arguments = []
        for name in names[1:]:
            owner = self.owner.get(name)
            if owner is not None and owner[0] != cell:
                raise CombinedError(f"the planner returned {line!r}: {name!r} is not an object of cell {cell!r}")
            arguments.append(owner[1] if owner else name)
        binding = self.cells[cell].actions.get(action.name, {})
        parameters = dict(binding.get("values", {}))
        for (variable, _), value in zip(action.parameters, arguments, strict=True):
            target = binding.get("parameters", {}).get(variable, variable)
            if target:
                parameters[target] = value
        step = {"id": f"{re.sub(r'[^A-Za-z0-9_]', '_', action.name)}_{index + 1}",
                "skill": binding.get("skill", action.name), "parameters": parameters}
        return PlannedStep(index, cell, action.name, tuple(arguments), names[1:], step)


def _parents_first(parents: Mapping[str, str | None]) -> list[str]:
    """The types with a parent, each after its parent (tarski reads them in order)."""
    def depth(name: str) -> int:
        parent = parents.get(name)
        return 0 if parent is None else 1 + depth(parent)
    return sorted((t for t, p in parents.items() if p is not None), key=lambda t: (depth(t), t))


def _free_variable(domain: Domain) -> str:
    used = {p for action in domain.actions.values() for p, _ in action.parameters}
    name = CELL_TYPE
    while name in used:
        name += "_"
    return name


def _renamed(text: str, rename: Mapping[str, str]) -> str:
    """``text`` (a ground PDDL formula) with the cell's object names replaced; the token after
    ``(`` is an operator or a predicate, never an object."""
    out, previous = [], ""
    for token in _TOKEN.findall(text):
        out.append(rename.get(token, token) if previous != "(" and token not in "()" else token)
        previous = token
    return " ".join(out).replace("( ", "(").replace(" )", ")")
