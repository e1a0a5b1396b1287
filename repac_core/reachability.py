"""Why a goal cannot be reached: relaxed reachability over the grounded task (stage 3).

Delete effects are ignored and negated preconditions assumed satisfiable (except of
static predicates and ``=``, which are decided exactly), so the set of atoms found
reachable over-approximates the true one: a goal literal outside it is truly
unreachable. A negated goal literal is unreachable when its atom holds at the start
and no reachable action deletes it.

The fixpoint is computed semi-naively: in each round a STRIPS action
(:class:`~repac_core.strips_join.CompiledAction`) is joined only with bindings that
use at least one atom new in the previous round (an index per predicate, argument
position and value makes each join step a look-up), so the work grows with the
number of reachable ground actions, not with rounds x bindings; only the atoms the
goal or some formula reads are kept. It stops at a deadline (:class:`DiagnosisTimeout`), so that a mission's
whole time limit holds.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from itertools import product

from .description import Literal
from .errors import PlanningError
from .formula import Formula, as_literal, atoms_of, conjuncts
from .pddl import Action, Domain
from .strips_join import CompiledAction

Atom = tuple[str, ...]
Binding = dict[str, str]  # "?x" -> object


class DiagnosisTimeout(PlanningError):
    """The reachability analysis did not finish before its deadline."""


@dataclass
class Reachable:
    """Atoms a relaxed plan can make true, and atoms some reachable action deletes."""

    initial: frozenset[Atom]
    facts: set[Atom]
    deletable: set[Atom] = field(default_factory=set)
    ground_actions: int = 0

    def reaches(self, part: Literal | Formula) -> bool:
        """Whether a goal conjunct can be made true (relaxed)."""
        if isinstance(part, Literal):
            atom = (part.predicate, *part.arguments)
            return atom not in self.initial or atom in self.deletable if part.negated else atom in self.facts
        literal = as_literal(part)
        if literal is not None:
            return self.reaches(literal)
        if part.op == "and":
            return all(self.reaches(c) for c in part.children)
        if part.op == "or":
            return any(self.reaches(c) for c in part.children)
        return part.op == "true"


class Task:
    """One domain over one set of objects, with the indexes the joins use."""

    def __init__(self, domain: Domain, objects: Mapping[str, str], atoms: Iterable[Atom], deadline: float,
                 wanted: set[str] | None = None) -> None:
        self.domain, self.deadline = domain, deadline
        #: predicates whose reachable atoms matter: the goal's (None: all), and those a formula other
        #: than a plain precondition literal reads (plain ones are joined: see ``_Strips._joinable``)
        self.wanted = wanted
        self.read = {lit.predicate for a in domain.actions.values()
                     for f in (*(p for p in conjuncts(a.precondition) if p.op != "atom"),
                               *(e.condition for e in a.conditional)) for lit in atoms_of(f)}
        self.by_type: dict[str, list[str]] = {t: [] for t in domain.parents}
        for obj, type_name in objects.items():
            for parent in domain.parents:
                if domain.is_a(type_name, parent):
                    self.by_type[parent].append(obj)
        self.typed = {t: set(objs) for t, objs in self.by_type.items()}
        self.initial = frozenset(atoms)
        self.facts: set[Atom] = set(self.initial)
        self.deletable: set[Atom] = set()
        self.index: dict[tuple[str, int, str], list[Atom]] = {}
        self.by_predicate: dict[str, list[Atom]] = {}
        #: predicates a join reads (the others need no index: only the goal asks for them)
        self.joined: dict[str, list[tuple[set[str] | str, ...]]] = {}  # predicate -> argument sets joined on
        for action in domain.actions.values():
            types = {f"?{v}": t for v, t in action.parameters}
            for part in conjuncts(action.precondition):
                if part.op == "atom":
                    lit = part.atom_literal
                    self.joined.setdefault(lit.predicate, []).append(tuple(
                        self.typed.get(types.get(a, "object"), set()) if a.startswith("?") else a
                        for a in lit.arguments))
        for fact in self.facts:
            self._index(fact)
        self.grew = False  # whether a round added a fact
        self.static = set(domain.predicates) - {e.literal.predicate for a in domain.actions.values()
                                                for e in _all_effects(a)}
        self.ticks = 0

    def _index(self, fact: Atom) -> None:
        predicate = fact[0]
        if predicate not in self.joined:
            return  # no precondition reads it
        self.by_predicate.setdefault(predicate, []).append(fact)
        index = self.index
        for position, value in enumerate(fact[1:]):
            key = (predicate, position, value)
            found = index.get(key)
            if found is None:
                index[key] = [fact]
            else:
                found.append(fact)

    def keeps(self, predicate: str) -> bool:
        return self.wanted is None or predicate in self.wanted or predicate in self.read

    def keeps_deleted(self, predicate: str) -> bool:
        """Deletes matter only to a negated goal literal."""
        return self.wanted is None or predicate in self.wanted

    def tick(self) -> None:
        self.ticks += 1
        if self.ticks % 512 == 0 and time.monotonic() > self.deadline:
            raise DiagnosisTimeout("the reachability analysis ran out of time")

    def add(self, fact: Atom, new: set[Atom]) -> None:
        if fact not in self.facts:
            self.facts.add(fact)
            self.grew = True
            new.add(fact)

    # -- relaxed evaluation --------------------------------------------------------------
    def holds(self, formula: Formula, binding: Binding) -> bool:
        op = formula.op
        if op == "atom":
            return _ground(formula.atom_literal, binding) in self.facts
        if op == "=":
            left, right = (binding.get(t, t) for t in formula.terms)
            return left == right
        if op == "not":
            inner = formula.children[0]
            if inner.op == "=":
                return not self.holds(inner, binding)
            if inner.op == "atom" and inner.atom_literal.predicate in self.static:
                return _ground(inner.atom_literal, binding) not in self.facts
            return True  # relaxed: a negated fluent may be made true
        if op == "and":
            return all(self.holds(c, binding) for c in formula.children)
        if op == "or":
            return any(self.holds(c, binding) for c in formula.children)
        if op in ("forall", "exists"):
            names = [v for v, _ in formula.variables]
            combos = product(*(self.by_type.get(t, ()) for _, t in formula.variables))
            test = all if op == "forall" else any
            return test(self.holds(formula.children[0], {**binding, **dict(zip(names, c, strict=True))})
                        for c in combos)
        return op == "true"

    # -- joins -----------------------------------------------------------------------------
    def bindings(self, action: Action, positives: list[Literal]) -> Iterator[Binding]:
        """Bindings of the action's parameters satisfying ``positives`` (the general path, for
        actions with formulas or conditional effects: every round, naively). The literals are
        joined most selective first: a fully bound one is a membership test, a partly bound
        one a look-up in the (predicate, position, value) index."""
        types = {f"?{v}": t for v, t in action.parameters}

        def extend(remaining: tuple[int, ...], binding: Binding) -> Iterator[Binding]:
            self.tick()
            if not remaining:
                yield from self._free(action, types, binding)
                return
            chosen, candidates = self._most_selective(positives, remaining, binding)
            rest = tuple(i for i in remaining if i != chosen)
            literal = positives[chosen]
            if candidates is None:  # fully bound: a membership test
                if _ground(literal, binding) in self.facts:
                    yield from extend(rest, binding)
                return
            for fact in candidates:
                new = self._match(literal, fact, binding, types)
                if new is not None:
                    yield from extend(rest, new)

        yield from extend(tuple(range(len(positives))), {})

    def _most_selective(self, positives: list[Literal], remaining: tuple[int, ...],
                        binding: Binding) -> tuple[int, list[Atom] | None]:
        best, best_list = remaining[0], None
        best_size = float("inf")
        for index in remaining:
            literal = positives[index]
            values = [binding.get(a) if a.startswith("?") else a for a in literal.arguments]
            if all(v is not None for v in values):
                return index, None
            found = self._candidates(literal, binding)
            if len(found) < best_size:
                best, best_list, best_size = index, found, len(found)
        return best, best_list

    def _candidates(self, literal: Literal, binding: Binding) -> list[Atom]:
        best: list[Atom] | None = None
        for position, argument in enumerate(literal.arguments):
            value = binding.get(argument) if argument.startswith("?") else argument
            if value is not None:
                found = self.index.get((literal.predicate, position, value), [])
                if best is None or len(found) < len(best):
                    best = found
        return best if best is not None else self.by_predicate.get(literal.predicate, [])

    def _match(self, literal: Literal, fact: Atom, binding: Binding, types: Mapping[str, str]) -> Binding | None:
        arguments = literal.arguments
        if len(fact) != len(arguments) + 1:
            return None
        new: Binding | None = None
        for position, argument in enumerate(arguments):
            value = fact[position + 1]
            if argument[0] != "?":
                if argument != value:
                    return None
                continue
            bound = binding.get(argument) if new is None else new.get(argument)
            if bound is None:
                if value not in self.typed.get(types.get(argument, "object"), ()):
                    return None
                if new is None:
                    new = dict(binding)
                new[argument] = value
            elif bound != value:
                return None
        return binding if new is None else new

    def _free(self, action: Action, types: Mapping[str, str], binding: Binding) -> Iterator[Binding]:
        free = [v for v in types if v not in binding]
        if not free:
            yield binding
            return
        for values in product(*(self.by_type.get(types[v], ()) for v in free)):
            self.tick()
            yield {**binding, **dict(zip(free, values, strict=True))}

    def fire(self, action: Action, binding: Binding, new: set[Atom]) -> None:
        for literal in action.effects:
            atom = _ground(literal, binding)
            if literal.negated:
                self.deletable.add(atom)
            else:
                self.add(atom, new)
        for effect in action.conditional:
            names = [v for v, _ in effect.variables]
            for values in product(*(self.by_type.get(t, ()) for _, t in effect.variables)):
                inner = {**binding, **dict(zip(names, values, strict=True))}
                if self.holds(effect.condition, inner):
                    atom = _ground(effect.literal, inner)
                    if effect.literal.negated:
                        self.deletable.add(atom)
                    else:
                        self.add(atom, new)


def _ground(literal: Literal, binding: Binding) -> Atom:
    arguments = literal.arguments
    return (literal.predicate, *map(binding.get, arguments, arguments))


def _all_effects(action: Action) -> Iterator:
    from .pddl import Effect

    yield from (Effect(e) for e in action.effects)
    yield from action.conditional


def relaxed_reachable(domain: Domain, objects: Mapping[str, str], atoms: Iterable[Atom],
                      deadline: float | None = None, wanted: set[str] | None = None) -> Reachable:
    """The relaxed fixpoint from ``atoms`` over ``objects`` (name -> type, constants included).

    With ``wanted`` (predicates), only atoms of those and of predicates some action reads are
    kept, and STRIPS actions fire once per binding of the parameters their kept effects name:
    what a goal over ``wanted`` needs, for much less work than every ground action."""
    task = Task(domain, objects, atoms, deadline if deadline is not None else float("inf"), wanted)
    plans = []
    for action in domain.actions.values():
        parts = conjuncts(action.precondition)
        positives = [p.atom_literal for p in parts if p.op == "atom"]
        rest = [p for p in parts if p.op != "atom"]
        compiled = CompiledAction(action, task) if action.is_strips and positives else None
        if compiled is not None and compiled.useless:
            continue  # adds nothing anything reads
        plans.append((action, positives, rest, compiled))
    fired: dict[str, set[tuple[str, ...]]] = {a.name: set() for a in domain.actions.values()}
    delta: dict[str, list[Atom]] | None = None
    while True:
        new: set[Atom] = set()  # facts added this round that a precondition may join on
        deletable = len(task.deletable)
        task.grew = False
        for action, positives, rest, compiled in plans:
            done = fired[action.name]
            if compiled is not None:
                seeds = [None] if delta is None else [i for i, p in enumerate(positives) if p.predicate in delta]
                for seed in seeds:
                    compiled.run(task, seed, delta, done, new)
                continue
            variables = [f"?{v}" for v, _ in action.parameters]
            for binding in task.bindings(action, positives):  # naive: conditions may change
                key = tuple(map(binding.__getitem__, variables))
                if key in done and not action.conditional:
                    continue
                if rest and not all(task.holds(r, binding) for r in rest):
                    continue
                done.add(key)
                task.fire(action, binding, new)
        if not task.grew and len(task.deletable) == deletable:
            break
        for fact in new:
            task._index(fact)
        delta = {}
        for fact in new:
            delta.setdefault(fact[0], []).append(fact)
    return Reachable(task.initial, task.facts, task.deletable, sum(len(f) for f in fired.values()))


def unreachable(domain: Domain, objects: Mapping[str, str], atoms: Iterable[Atom],
                goal: Iterable[Literal | Formula], deadline: float | None = None) -> list[Literal | Formula]:
    """The goal conjuncts no sequence of actions can make true (raises DiagnosisTimeout)."""
    goal = list(goal)
    wanted = {lit.predicate for part in goal for lit in ([part] if isinstance(part, Literal) else atoms_of(part))}
    reach = relaxed_reachable(domain, objects, atoms, deadline, wanted)
    return [part for part in goal if not reach.reaches(part)]
