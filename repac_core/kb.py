"""The symbolic knowledge base (stage 3): the planning view of the blackboard.

The KB's atoms are derived from the blackboard through a :class:`SymbolMap` and
kept consistent on every blackboard change, incrementally: a change touches the
atoms of the changed object and of the objects whose atoms depend on it, never
the whole world. Skills that declare preconditions are checked against the KB at
STARTING; their effects are applied at COMPLETING by writing the blackboard
parameters the map names, so that the blackboard stays the one source of truth.

Besides the blackboard's objects, the planning objects include the map's
``constants``; the domain's own constants are known (a goal may name them) but not
repeated in a problem. Static facts (the map's ``facts`` and the configuration's)
are atoms the blackboard never changes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any, cast

from .blackboard import Blackboard, Change, ChangeKind
from .description import Literal
from .errors import PlanningError, PreconditionError
from .formula import Formula
from .pddl import Domain, write_problem
from .symbols import Rule, SymbolMap, static_fact
from .symbols_explain import Unmet, bind, explain

if TYPE_CHECKING:
    from .skill import Skill

Atom = tuple[str, ...]


class KnowledgeBase:
    """Atoms over the domain's predicates, synchronised with a blackboard.

    ``facts`` are static atoms from the configuration (``[components.knowledge_base] facts``),
    added to the symbol map's own.
    """

    def __init__(self, domain: Domain, symbols: SymbolMap, board: Blackboard,
                 facts: Iterable[Literal] = ()) -> None:
        self.domain, self.symbols, self.board = domain, symbols, board
        self.objects: dict[str, str] = dict(symbols.constants)  # planning object -> PDDL type
        self.constants: dict[str, str] = dict(domain.constants)  # the domain's own (not in :objects)
        self._values: dict[str, Mapping[str, Any]] = {}
        self._atoms: set[Atom] = set()
        self._asserted: set[Atom] = set()  # predicates the map does not derive
        self._static: frozenset[Atom] = frozenset((f.predicate, *f.arguments) for f in (*symbols.facts, *facts))
        self._owned: dict[tuple[str, str], set[Atom]] = {}
        self._sources: dict[tuple[str, Any], set[str]] = {}  # (parameter, target) -> objects pointing there
        self._same: dict[tuple[str, Any], set[str]] = {}  # (parameter, value) -> objects having it
        rules = list(symbols.rules.values())
        self._rules = [r for r in rules if r.subject is None and r.kind not in ("some", "none")]
        self._fixed = [r for r in rules if r.subject is not None]  # a named object's facts
        self._queries = [r for r in rules if r.kind in ("some", "none")]
        self._subjects = {r.subject for r in self._fixed}
        self._subject_values: dict[str, Mapping[str, Any]] = {}
        self._matches: dict[str, set[str]] = {r.predicate: set() for r in self._queries}
        self._link_params = {p for r in rules if r.kind in ("link", "linked", "unlinked") for p in r.parameters}
        self._same_params = {r.parameter for r in self._rules if r.kind == "same"}
        self.changes_applied = 0
        for rule in self._queries:
            self._set_query_atom(rule)
        with board._lock:
            self._on_changes([Change(ChangeKind.ADDED, o.id, None, o) for o in board])
            self._unsubscribe = board.subscribe(self._on_changes)
            for rule in self._fixed:  # true of nothing pointing at a subject that may not exist
                self._recompute(rule.fixed_subject, rule)

    # -- reading ---------------------------------------------------------------
    @property
    def atoms(self) -> frozenset[Atom]:
        return frozenset(self._atoms | self._asserted | self._static)

    def holds(self, literal: Literal) -> bool:
        atom = (literal.predicate, *literal.arguments)
        present = atom in self._atoms or atom in self._asserted or atom in self._static
        return present != literal.negated

    def type_of(self, name: str) -> str | None:
        return self.objects.get(name) or self.constants.get(name)

    def known_objects(self) -> dict[str, str]:
        """Every object a goal may name: the planning objects and the domain's constants."""
        return {**self.constants, **self.objects}

    def _check_facts(self) -> None:
        """Static facts name known objects of the right types; raises naming the fact. Checked
        when a problem is written: the blackboard may be filled after the application starts."""
        known = self.known_objects()
        for fact in sorted(self._static):
            literal = Literal(fact[0], fact[1:])
            self.domain.check_literal(literal, known, f"{self.symbols.source}: static fact {literal}")

    def _check_subjects(self) -> None:
        """A rule reading a named object's parameters needs the object (a typo would make its
        atoms false for ever); ``linked``/``unlinked`` only count what points at the name."""
        for rule in self._fixed:
            if rule.kind in ("link", "flag", "is") and rule.subject not in self._subject_values:
                raise PlanningError(f"{self.symbols.source}: predicates.{rule.predicate}.object: no object "
                                    f"{rule.subject!r} is on the blackboard")

    # -- synchronisation -----------------------------------------------------------
    def _on_changes(self, changes: list[Change]) -> None:
        for change in changes:
            after = change.after
            self._apply_change(change.id, after.parameters if after else None, after.type if after else None)
            self.changes_applied += 1

    def _apply_change(self, object_id: str, raw: Mapping[str, Any] | None, board_type: str | None) -> None:
        """Bring the atoms up to date after one object changed; touches only what depends on it."""
        if object_id in self._subjects:
            self._subject_changed(object_id, raw)
        for rule in self._queries:
            self._query_changed(rule, object_id, raw, board_type)
        old = self._values.get(object_id)
        old_type = self.objects.get(object_id) if object_id not in self.symbols.constants else None
        typing = self.symbols.objects.get(board_type) if board_type else None
        new = raw
        new_type = typing.pddl_type(new) if typing is not None and new is not None else None
        if new_type is None:
            new = None  # not a planning object: it contributes nothing
        if object_id in self.symbols.constants:
            return  # a constant of the map stays what the map says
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
            targets |= {(t, r) for t in (before, after) if isinstance(t, str) for r in (*self._rules, *self._fixed)
                        if r.kind in ("linked", "unlinked") and r.parameter == parameter
                        and (r.subject is None or r.subject == t)}
        for parameter in self._same_params & changed:
            self._index(self._same, parameter, (old or {}).get(parameter), object_id, add=False)
            self._index(self._same, parameter, (new or {}).get(parameter), object_id, add=True)
        for rule in self._rules:
            if identity or rule.kind in ("link", "flag", "is", "same") and not changed.isdisjoint(rule.parameters):
                self._recompute(object_id, rule)
            if rule.kind == "link" and identity:  # atoms of others that name this object
                for parameter in rule.parameters:
                    for source in list(self._sources.get((parameter, object_id), ())):
                        self._recompute(source, rule)
            if rule.kind == "same" and (identity or rule.parameter in changed):
                self._refresh_pairs_with(object_id, rule, old, old_type)
        if identity:
            for rule in self._fixed:  # a named object's atoms that name this one
                if rule.kind == "link" and object_id in self._subject_targets(rule):
                    self._recompute(rule.fixed_subject, rule)
        for target, rule in targets:
            self._recompute(target, rule)

    def _subject_targets(self, rule: Rule) -> tuple[Any, ...]:
        values = self._subject_values.get(rule.fixed_subject) or {}
        return tuple(values.get(p) for p in rule.parameters)

    def _subject_changed(self, object_id: str, raw: Mapping[str, Any] | None) -> None:
        if raw is None:
            self._subject_values.pop(object_id, None)
        else:
            self._subject_values[object_id] = raw
        for rule in self._fixed:
            if rule.subject == object_id and rule.kind in ("link", "flag", "is"):
                self._recompute(object_id, rule)

    def _query_changed(self, rule: Rule, object_id: str, raw: Mapping[str, Any] | None,
                       board_type: str | None) -> None:
        matches = self._matches[rule.predicate]
        hit = raw is not None and (rule.board_type is None or rule.board_type == board_type) and rule.matches(raw)
        if hit != (object_id in matches):
            (matches.add if hit else matches.discard)(object_id)
            self._set_query_atom(rule)

    def _set_query_atom(self, rule: Rule) -> None:
        present = bool(self._matches[rule.predicate]) == (rule.kind == "some")
        (self._atoms.add if present else self._atoms.discard)((rule.predicate,))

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

    def _fits(self, object_id: Any, type_name: str) -> bool:
        pddl_type = (self.objects.get(object_id) or self.constants.get(object_id)) if isinstance(object_id, str) \
            else None
        return pddl_type is not None and self.domain.is_a(pddl_type, type_name)

    def _recompute(self, owner: str, rule: Rule) -> None:
        """The atoms of ``rule`` that ``owner`` owns (its first argument, or the rule's fixed
        subject), from scratch."""
        key = (owner, rule.predicate)
        for atom in self._owned.pop(key, ()):
            self._atoms.discard(atom)
        fixed = rule.subject is not None
        if fixed:
            values = self._subject_values.get(owner)
            head: tuple[str, ...] = ()
        else:
            if not self._fits(owner, rule.types[0]):
                return
            values, head = self._values[owner], (owner,)
        fresh = self._derive(rule, owner, values, head)
        if fresh:
            self._owned[key] = fresh
            self._atoms |= fresh

    def _derive(self, rule: Rule, owner: str, values: Mapping[str, Any] | None, head: tuple[str, ...]) -> set[Atom]:
        kind = rule.kind
        if kind in ("linked", "unlinked"):
            pointed = bool(self._sources.get((rule.parameter, owner)))
            return {(rule.predicate, *head)} if pointed == (kind == "linked") else set()
        if values is None:
            return set()
        if kind == "link":
            targets = tuple(values.get(p) for p in rule.parameters)
            if all(self._fits(t, wanted) for t, wanted in zip(targets, rule.types[len(head):], strict=True)):
                return {(rule.predicate, *head, *cast("tuple[str, ...]", targets))}  # each fits: an object name
        elif kind == "flag":
            if values.get(rule.parameter) is True:
                return {(rule.predicate, *head)}
        elif kind == "is":
            if rule.matches(values):
                return {(rule.predicate, *head)}
        elif kind == "same":
            value = values.get(rule.parameter)
            return {(rule.predicate, owner, other) for other in
                    (self._same.get((rule.parameter, value), ()) if value is not None else ())
                    if other != owner and self._fits(other, rule.types[1])}
        return set()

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
        """Refuse to start when a precondition does not hold; names every false literal, bound
        to the object ids, with what the blackboard says instead."""
        unmet = self.unmet(skill.description.parsed_preconditions(), skill.parameters)
        if unmet:
            raise PreconditionError(f"skill {skill.name!r}: " + "; ".join(str(u) for u in unmet))

    def unmet(self, preconditions: Iterable[Literal], bindings: Mapping[str, Any]) -> list[Unmet]:
        """The preconditions (with ``?name`` variables bound by ``bindings``, a skill's
        parameters) that do not hold now, each with what is the case instead."""
        return [Unmet(lifted, literal, explain(self, literal)) for lifted in preconditions
                if (literal := bind(lifted, bindings)).predicate in self.domain.predicates
                and not self.holds(literal)]

    def completing(self, skill: Skill) -> None:
        self.apply(self.ground(skill, skill.description.parsed_effects()), f"skill {skill.name!r}")

    def effect_writes(self, effects: Iterable[Literal], bindings: Mapping[str, Any] | None = None
                      ) -> dict[str, dict[str, Any]]:
        """The blackboard writes (object id -> parameters) that make ``effects`` true, worked
        out without writing: what :meth:`apply` writes (deletes first, then adds, as in PDDL)."""
        ordered = sorted((bind(e, bindings or {}) for e in effects), key=lambda e: not e.negated)
        writes: dict[str, dict[str, Any]] = {}
        for literal in ordered:
            rule = self.symbols.rules.get(literal.predicate)
            if rule is not None and rule.writable:
                self._write(rule, literal, writes)
        return writes

    def on(self, board: Blackboard) -> KnowledgeBase:
        """A knowledge base like this one (domain, symbol map, static facts, asserted atoms)
        over another blackboard, a copy for a dry run say."""
        facts = [Literal(a[0], a[1:]) for a in self._static]
        copy = KnowledgeBase(self.domain, SymbolMap(self.symbols.objects, self.symbols.rules, self.symbols.source,
                                                    self.symbols.constants), board, facts)
        copy._asserted = set(self._asserted)
        return copy

    def apply(self, effects: list[Literal], who: str = "effects") -> None:
        """Make ``effects`` true: write the blackboard parameters the map names, in one
        transaction; then check that the derived ones followed."""
        writes: dict[str, dict[str, Any]] = {}
        derived: list[Literal] = []
        for literal in sorted(effects, key=lambda e: not e.negated):  # deletes first, as in PDDL
            rule = self.symbols.rules.get(literal.predicate)
            if rule is None:
                atom = (literal.predicate, *literal.arguments)
                (self._asserted.discard if literal.negated else self._asserted.add)(atom)
            elif rule.writable:
                self._write(rule, literal, writes)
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

    def _write(self, rule: Rule, literal: Literal, writes: dict[str, dict[str, Any]]) -> None:
        """The blackboard writes that make ``literal`` (of a link, flag or is rule) true."""
        subject = rule.subject if rule.subject is not None else literal.arguments[0]
        arguments = literal.arguments if rule.subject is not None else literal.arguments[1:]
        known = self._subject_values.get(subject) if rule.subject is not None else self._values.get(subject)
        current = {**(known or {}), **writes.get(subject, {})}
        wanted: dict[str, Any]
        if rule.kind == "flag":
            wanted = {rule.parameter: not literal.negated}
        elif rule.kind == "link":
            pairs = dict(zip(rule.parameters, arguments, strict=True))
            holds_now = all(current.get(p) == v for p, v in pairs.items())
            wanted = pairs if not literal.negated else ({p: None for p in pairs} if holds_now else {})
        else:  # is
            wanted = dict(rule.values) if not literal.negated else (
                {p: None for p, _ in rule.values} if rule.matches(current) else {})
        if wanted:
            writes.setdefault(subject, {}).update(wanted)

    # -- planning ---------------------------------------------------------------------
    def problem(self, goal: Iterable[Literal | Formula], name: str = "mission") -> str:
        """The current state and ``goal`` (conjuncts) as a PDDL problem."""
        self._check_facts()  # an object a static fact names may have left the blackboard
        self._check_subjects()
        return write_problem(self.domain, name, self.objects, sorted(self.atoms), goal)


def make_knowledge_base(config: Mapping[str, Any], board: Blackboard) -> KnowledgeBase:
    """From ``domain`` (PDDL file) and ``symbols`` (YAML file) paths in ``config``, and optional
    ``facts`` (static atoms, e.g. ``["(connected a b)"]``)."""
    unknown = sorted(set(config) - {"domain", "symbols", "facts"})
    if unknown:
        raise PlanningError(f"knowledge_base: unknown key(s) {', '.join(unknown)} (keys: domain, symbols, facts)")
    for key in ("domain", "symbols"):
        if not isinstance(config.get(key), str):
            raise PlanningError(f"knowledge_base: {key}: the path of the {key} file is needed")
    domain = Domain.read(config["domain"])
    symbols = SymbolMap.read(config["symbols"], domain)
    raw = config.get("facts", [])
    if not isinstance(raw, list) or not all(isinstance(f, str) for f in raw):
        raise PlanningError("knowledge_base: facts: expected a list of atoms, e.g. [\"(connected a b)\"]")
    facts = [static_fact(text, domain, symbols.rules, _fact_error(i)) for i, text in enumerate(raw)]
    return KnowledgeBase(domain, symbols, board, facts)


def _fact_error(i: int) -> Callable[[str], PlanningError]:
    """The error for a bad ``facts[i]`` of the knowledge_base configuration."""
    return lambda problem: PlanningError(f"knowledge_base: facts[{i}]: {problem}")
