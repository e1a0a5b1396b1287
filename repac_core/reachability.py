"""Why a goal cannot be reached: relaxed reachability over the grounded task (stage 3).

Delete effects are ignored and negated preconditions assumed satisfiable (except of
static predicates and ``=``, which are decided exactly), so the set of atoms found
reachable over-approximates the true one: a goal literal outside it is truly
unreachable. A negated goal literal is unreachable when its atom holds at the start
and no reachable action deletes it.

The fixpoint is computed semi-naively: in each round an action is joined only with
bindings that use at least one atom new in the previous round (an index per
predicate, argument position and value makes each join step a look-up), so the
work grows with the number of reachable ground actions, not with rounds x
bindings. It stops at a deadline (:class:`DiagnosisTimeout`), so that a mission's
whole time limit holds.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from itertools import product

from .description import Literal
from .errors import PlanningError
from .formula import Formula, as_literal, conjuncts
from .pddl import Action, Domain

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


class _Task:
    """One domain over one set of objects, with the indexes the joins use."""

    def __init__(self, domain: Domain, objects: Mapping[str, str], atoms: Iterable[Atom], deadline: float) -> None:
        self.domain, self.deadline = domain, deadline
        self.by_type: dict[str, list[str]] = {t: [] for t in domain.parents}
        for obj, type_name in objects.items():
            for wanted in domain.parents:
                if domain.is_a(type_name, wanted):
                    self.by_type[wanted].append(obj)
        self.typed = {t: set(objs) for t, objs in self.by_type.items()}
        self.initial = frozenset(atoms)
        self.facts: set[Atom] = set(self.initial)
        self.deletable: set[Atom] = set()
        self.index: dict[tuple[str, int, str], list[Atom]] = {}
        self.by_predicate: dict[str, list[Atom]] = {}
        for fact in self.facts:
            self._index(fact)
        self.static = set(domain.predicates) - {e.literal.predicate for a in domain.actions.values()
                                                for e in _all_effects(a)}
        self.ticks = 0

    def _index(self, fact: Atom) -> None:
        self.by_predicate.setdefault(fact[0], []).append(fact)
        for position, value in enumerate(fact[1:]):
            self.index.setdefault((fact[0], position, value), []).append(fact)

    def tick(self) -> None:
        self.ticks += 1
        if self.ticks % 512 == 0 and time.monotonic() > self.deadline:
            raise DiagnosisTimeout("the reachability analysis ran out of time")

    def add(self, fact: Atom, new: set[Atom]) -> None:
        if fact not in self.facts:
            self.facts.add(fact)
            new.add(fact)

    # -- relaxed evaluation --------------------------------------------------------------
    def holds(self, formula: Formula, binding: Binding) -> bool:
        op = formula.op
        if op == "atom":
            return _ground(formula.literal, binding) in self.facts
        if op == "=":
            left, right = (binding.get(t, t) for t in formula.terms)
            return left == right
        if op == "not":
            inner = formula.children[0]
            if inner.op == "=":
                return not self.holds(inner, binding)
            if inner.op == "atom" and inner.literal.predicate in self.static:
                return _ground(inner.literal, binding) not in self.facts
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
    def bindings(self, action: Action, positives: list[Literal], seed: int | None,
                 delta: Mapping[str, list[Atom]] | None) -> Iterator[Binding]:
        """Bindings of the action's parameters satisfying ``positives``; with ``seed``, the
        literal at that index matched against ``delta`` only (the semi-naive step)."""
        types = {f"?{v}": t for v, t in action.parameters}
        order = list(range(len(positives)))
        if seed is not None:
            order.remove(seed)
            order.insert(0, seed)

        def extend(step: int, binding: Binding) -> Iterator[Binding]:
            self.tick()
            if step == len(order):
                yield from self._free(action, types, binding)
                return
            literal = positives[order[step]]
            if step == 0 and seed is not None:
                candidates: Iterable[Atom] = delta.get(literal.predicate, ())
            else:
                candidates = self._candidates(literal, binding)
            for fact in candidates:
                new = self._match(literal, fact, binding, types)
                if new is not None:
                    yield from extend(step + 1, new)

        yield from extend(0, {})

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
        if len(fact) != len(literal.arguments) + 1:
            return None
        new = binding
        for argument, value in zip(literal.arguments, fact[1:], strict=True):
            if not argument.startswith("?"):
                if argument != value:
                    return None
                continue
            bound = new.get(argument)
            if bound is None:
                if value not in self.typed.get(types.get(argument, "object"), ()):
                    return None
                new = {**new, argument: value}
            elif bound != value:
                return None
        return new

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
    return (literal.predicate, *(binding.get(a, a) for a in literal.arguments))


def _all_effects(action: Action) -> Iterator:
    from .pddl import Effect

    yield from (Effect(e) for e in action.effects)
    yield from action.conditional


def relaxed_reachable(domain: Domain, objects: Mapping[str, str], atoms: Iterable[Atom],
                      deadline: float | None = None) -> Reachable:
    """The relaxed fixpoint from ``atoms`` over ``objects`` (name -> type, constants included)."""
    task = _Task(domain, objects, atoms, deadline if deadline is not None else float("inf"))
    plans = []
    for action in domain.actions.values():
        parts = conjuncts(action.precondition)
        positives = [p.literal for p in parts if p.op == "atom"]
        rest = [p for p in parts if p.op != "atom"]
        plans.append((action, positives, rest))
    fired: dict[str, set[tuple[str, ...]]] = {a.name: set() for a in domain.actions.values()}
    delta: dict[str, list[Atom]] | None = None
    while True:
        new: set[Atom] = set()
        deletable = len(task.deletable)
        for action, positives, rest in plans:
            naive = delta is None or rest or action.conditional or not positives
            seeds = [None] if naive else [i for i, p in enumerate(positives) if p.predicate in delta]
            for seed in seeds:
                for binding in task.bindings(action, positives, seed, None if naive else delta):
                    key = tuple(binding[f"?{v}"] for v, _ in action.parameters)
                    if key in fired[action.name] and not action.conditional:
                        continue
                    if rest and not all(task.holds(r, binding) for r in rest):
                        continue
                    fired[action.name].add(key)
                    task.fire(action, binding, new)
        if not new and len(task.deletable) == deletable:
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
    reach = relaxed_reachable(domain, objects, atoms, deadline)
    return [part for part in goal if not reach.reaches(part)]
