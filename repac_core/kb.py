"""The symbolic knowledge base (stage 3): the planning view of the blackboard.

The KB's atoms are derived from the blackboard through a :class:`SymbolMap` and
kept consistent on every blackboard change, incrementally: a change touches the
atoms of the changed object and of the objects whose atoms depend on it, never
the whole world. Skills that declare preconditions are checked against the KB at
STARTING; their effects are applied at COMPLETING by writing the blackboard
parameters the map names, so that the blackboard stays the one source of truth.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

from .blackboard import Blackboard, Change, ChangeKind
from .description import Literal
from .errors import PlanningError, PreconditionError
from .pddl import Domain, write_problem
from .symbols import Rule, SymbolMap

if TYPE_CHECKING:
    from .skill import Skill

Atom = tuple[str, ...]


class KnowledgeBase:
    """Atoms over the domain's predicates, synchronised with a blackboard."""

    def __init__(self, domain: Domain, symbols: SymbolMap, board: Blackboard) -> None:
        self.domain, self.symbols, self.board = domain, symbols, board
        self.objects: dict[str, str] = {}  # planning object -> PDDL type
        self._values: dict[str, Mapping[str, Any]] = {}
        self._atoms: set[Atom] = set()
        self._asserted: set[Atom] = set()  # predicates the map does not derive
        self._owned: dict[tuple[str, str], set[Atom]] = {}
        self._sources: dict[tuple[str, Any], set[str]] = {}  # (parameter, target) -> objects pointing there
        self._same: dict[tuple[str, Any], set[str]] = {}  # (parameter, value) -> objects having it
        self._rules = list(symbols.rules.values())
        self._link_params = {r.parameter for r in self._rules if r.kind in ("link", "linked", "unlinked")}
        self._same_params = {r.parameter for r in self._rules if r.kind == "same"}
        self.changes_applied = 0
        with board._lock:
            self._on_changes([Change(ChangeKind.ADDED, o.id, None, o) for o in board])
            self._unsubscribe = board.subscribe(self._on_changes)

    # -- reading ---------------------------------------------------------------
    @property
    def atoms(self) -> frozenset[Atom]:
        return frozenset(self._atoms | self._asserted)

    def holds(self, literal: Literal) -> bool:
        atom = (literal.predicate, *literal.arguments)
        present = atom in self._atoms or atom in self._asserted
        return present != literal.negated

    def type_of(self, name: str) -> str | None:
        return self.objects.get(name)

    # -- synchronisation -----------------------------------------------------------
    def _on_changes(self, changes: list[Change]) -> None:
        for change in changes:
            self._apply_change(change.id, change.after.parameters if change.after else None,
                               change.after.type if change.after else None)
            self.changes_applied += 1

    def _apply_change(self, object_id: str, new: Mapping[str, Any] | None, board_type: str | None) -> None:
        """Bring the atoms up to date after one object changed; touches only what depends on it."""
        old = self._values.get(object_id)
        old_type = self.objects.get(object_id)
        typing = self.symbols.objects.get(board_type) if board_type else None
        new_type = typing.pddl_type(new) if typing is not None and new is not None else None
        if new_type is None:
            new = None  # not a planning object: it contributes nothing
        identity = old_type != new_type
        changed = {p for p in {*(old or {}), *(new or {})} if (old or {}).get(p) != (new or {}).get(p)}
        if new is None:
            self._values.pop(object_id, None)
            self.objects.pop(object_id, None)
        else:
            self._values[object_id] = new
            self.objects[object_id] = new_type  # type: ignore[assignment]
        targets: set[tuple[str, Rule]] = set()
        for parameter in self._link_params & changed:  # objects pointed at before and after
            before, after = (old or {}).get(parameter), (new or {}).get(parameter)
            self._index(self._sources, parameter, before, object_id, add=False)
            self._index(self._sources, parameter, after, object_id, add=True)
            targets |= {(t, r) for t in (before, after) if isinstance(t, str) for r in self._rules
                        if r.kind in ("linked", "unlinked") and r.parameter == parameter}
        for parameter in self._same_params & changed:
            self._index(self._same, parameter, (old or {}).get(parameter), object_id, add=False)
            self._index(self._same, parameter, (new or {}).get(parameter), object_id, add=True)
        for rule in self._rules:
            if identity or rule.parameter in changed and rule.kind != "unlinked" and rule.kind != "linked":
                self._recompute(object_id, rule)
            if rule.kind == "link" and identity:  # atoms of others that name this object
                for source in list(self._sources.get((rule.parameter, object_id), ())):
                    self._recompute(source, rule)
            if rule.kind == "same" and (identity or rule.parameter in changed):
                self._refresh_pairs_with(object_id, rule, old, old_type)
        for target, rule in targets:
            self._recompute(target, rule)

    @staticmethod
    def _index(index: dict[tuple[str, Any], set[str]], parameter: str, value: Any, object_id: str,
               add: bool) -> None:
        if value is None or isinstance(value, (list, tuple, dict)):
            return
        key = (parameter, value)
        if add:
            index.setdefault(key, set()).add(object_id)
        else:
            ids = index.get(key)
            if ids is not None:
                ids.discard(object_id)
                if not ids:
                    del index[key]

    def _fits(self, object_id: str | None, type_name: str) -> bool:
        pddl_type = self.objects.get(object_id) if isinstance(object_id, str) else None
        return pddl_type is not None and self.domain.is_a(pddl_type, type_name)

    def _recompute(self, object_id: str, rule: Rule) -> None:
        """The atoms of ``rule`` whose first argument is ``object_id``, from scratch."""
        key = (object_id, rule.predicate)
        for atom in self._owned.pop(key, ()):
            self._atoms.discard(atom)
        if not self._fits(object_id, rule.types[0]):
            return
        values = self._values[object_id]
        fresh: set[Atom] = set()
        if rule.kind == "link":
            target = values.get(rule.parameter)
            if self._fits(target, rule.types[1]):
                fresh.add((rule.predicate, object_id, target))
        elif rule.kind == "flag":
            if values.get(rule.parameter) is True:
                fresh.add((rule.predicate, object_id))
        elif rule.kind in ("linked", "unlinked"):
            pointed = bool(self._sources.get((rule.parameter, object_id)))
            if pointed == (rule.kind == "linked"):
                fresh.add((rule.predicate, object_id))
        elif rule.kind == "same":
            value = values.get(rule.parameter)
            for other in self._same.get((rule.parameter, value), ()) if value is not None else ():
                if other != object_id and self._fits(other, rule.types[1]):
                    fresh.add((rule.predicate, object_id, other))
        if fresh:
            self._owned[key] = fresh
            self._atoms |= fresh

    def _refresh_pairs_with(self, object_id: str, rule: Rule, old: Mapping[str, Any] | None,
                            old_type: str | None) -> None:
        """(rule ?x object_id) for every ?x sharing the old or the new value."""
        second = self._fits(object_id, rule.types[1])
        if not second and not (old_type is not None and self.domain.is_a(old_type, rule.types[1])):
            return  # a second argument neither before nor after: no such pairs
        values = (old or {}).get(rule.parameter), self._values.get(object_id, {}).get(rule.parameter)
        peers = set().union(*(self._same.get((rule.parameter, v), set()) for v in values if v is not None))
        for peer in peers - {object_id}:
            if not self._fits(peer, rule.types[0]):
                continue  # not a first argument: it owns no such atom (its type changing recomputes it)
            atom = (rule.predicate, peer, object_id)
            keep = (second and self._values[peer].get(rule.parameter)
                    == self._values[object_id].get(rule.parameter))
            if keep:
                self._owned.setdefault((peer, rule.predicate), set()).add(atom)
                self._atoms.add(atom)
            else:
                owned = self._owned.get((peer, rule.predicate))
                if owned is not None:
                    owned.discard(atom)
                self._atoms.discard(atom)

    def close(self) -> None:
        self._unsubscribe()

    # -- skills -----------------------------------------------------------------
    def ground(self, skill: Skill, literals: Iterable[Literal]) -> list[Literal]:
        """The skill's literals with ``?object`` replaced by the object ids it was started with."""
        return [Literal(lit.predicate, tuple(skill.parameters[a[1:]] if a.startswith("?") else a
                                             for a in lit.arguments), lit.negated) for lit in literals]

    def starting(self, skill: Skill) -> None:
        """Refuse to start when a precondition does not hold; names the literal."""
        for literal in self.ground(skill, skill.description.parsed_preconditions()):
            if literal.predicate in self.domain.predicates and not self.holds(literal):
                raise PreconditionError(f"skill {skill.name!r}: precondition {literal} does not hold")

    def completing(self, skill: Skill) -> None:
        self.apply(self.ground(skill, skill.description.parsed_effects()), f"skill {skill.name!r}")

    def apply(self, effects: list[Literal], who: str = "effects") -> None:
        """Make ``effects`` true: write the blackboard parameters the map names, in one
        transaction; then check that the derived ones followed."""
        writes: dict[str, dict[str, Any]] = {}
        derived: list[Literal] = []
        for literal in effects:
            rule = self.symbols.rules.get(literal.predicate)
            subject = literal.arguments[0] if literal.arguments else None
            if rule is None:
                atom = (literal.predicate, *literal.arguments)
                (self._asserted.discard if literal.negated else self._asserted.add)(atom)
            elif rule.kind == "link":
                current = writes.get(subject, {}).get(rule.parameter, self._values.get(subject, {}).get(rule.parameter))
                if not literal.negated:
                    writes.setdefault(subject, {})[rule.parameter] = literal.arguments[1]
                elif current == literal.arguments[1]:
                    writes.setdefault(subject, {})[rule.parameter] = None
            elif rule.kind == "flag":
                writes.setdefault(subject, {})[rule.parameter] = not literal.negated
            else:
                derived.append(literal)
        if writes:
            with self.board.transaction() as tx:
                for object_id, values in writes.items():
                    tx.update(object_id, **values)
        wrong = [str(lit) for lit in derived if not self.holds(lit)]
        if wrong:
            raise PlanningError(f"{who}: effect(s) {', '.join(wrong)} did not follow from the blackboard "
                                f"(check the symbol map {self.symbols.source})")

    # -- planning ---------------------------------------------------------------------
    def problem(self, goal: list[Literal], name: str = "mission") -> str:
        """The current state and ``goal`` as a PDDL problem."""
        return write_problem(self.domain, name, self.objects, sorted(self.atoms), goal)


def make_knowledge_base(config: Mapping[str, Any], board: Blackboard) -> KnowledgeBase:
    """From ``domain`` (PDDL file) and ``symbols`` (YAML file) paths in ``config``."""
    for key in ("domain", "symbols"):
        if not isinstance(config.get(key), str):
            raise PlanningError(f"knowledge_base: {key}: the path of the {key} file is needed")
    domain = Domain.read(config["domain"])
    return KnowledgeBase(domain, SymbolMap.read(config["symbols"], domain), board)
