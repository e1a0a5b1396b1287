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
from .formula import Formula, as_literal, atoms_of, conjuncts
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
                    lit = part.literal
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
        literal at that index matched against ``delta`` only (the semi-naive step). The other
        literals are joined most selective first: a fully bound one is a membership test, a
        partly bound one a look-up in the (predicate, position, value) index."""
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

        everything = tuple(range(len(positives)))
        if seed is None:
            yield from extend(everything, {})
            return
        literal = positives[seed]
        for fact in delta.get(literal.predicate, ()):
            new = self._match(literal, fact, {}, types)
            if new is not None:
                yield from extend(tuple(i for i in everything if i != seed), new)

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


class _Strips:
    """A STRIPS action compiled for fast joins: parameters by position, literals as
    (predicate, argument specs), a static join order per seed literal."""

    def __init__(self, action: Action, task: _Task) -> None:
        self.name = action.name
        names = [f"?{v}" for v, _ in action.parameters]
        self.arity = len(names)
        self.types = [task.typed.get(t, set()) for _, t in action.parameters]
        self.domains = [task.by_type.get(t, []) for _, t in action.parameters]
        position = {n: i for i, n in enumerate(names)}

        def spec(literal: Literal) -> tuple[str, tuple[int | str, ...]]:
            return literal.predicate, tuple(position.get(a, a) if a.startswith("?") else a for a in literal.arguments)

        self.positives = [spec(lit) for lit in action.preconditions if not lit.negated]
        #: add effects anything reads (a precondition, a condition, the goal), and whether a
        #: precondition can ever match what they add (by the types: a part put into a kit slot
        #: can never be taken from a conveyor): only those join
        self.adds = [(*spec(e), joinable) for e in action.effects if not e.negated
                     for joinable in [self._joinable(e, action, task)] if joinable or task.keeps(e.predicate)]
        self.deletes = [spec(e) for e in action.effects if e.negated and task.keeps_deleted(e.predicate)]
        #: the parameters those effects name: bindings that agree on them add nothing new
        self.relevant = sorted({a for _, args, *_ in (*self.adds, *self.deletes) for a in args if isinstance(a, int)})
        self.useless = not self.adds and not self.deletes
        static = task.static
        self.static_negatives = [spec(lit) for lit in action.preconditions if lit.negated and lit.predicate in static]
        self.orders = {seed: self._order(seed) for seed in range(len(self.positives))}
        self.full = self._order(None)

    @staticmethod
    def _joinable(effect: Literal, action: Action, task: _Task) -> bool:
        types = {f"?{v}": t for v, t in action.parameters}
        produced = [task.typed.get(types[a], set()) if a.startswith("?") else {a} for a in effect.arguments]
        return any(len(signature) == len(produced) and all(
            (w in p) if isinstance(w, str) else not p.isdisjoint(w) for p, w in zip(produced, signature, strict=True))
            for signature in task.joined.get(effect.predicate, ()))

    def _order(self, seed: int | None) -> list[tuple[int, int | None]]:
        """(literal, position to look up by or None for a membership test) after the seed."""
        bound = set(a for a in self.positives[seed][1] if isinstance(a, int)) if seed is not None else set()
        left = [i for i in range(len(self.positives)) if i != seed]
        order = []
        while left:
            def score(i: int, bound: set[int] = bound) -> tuple[int, int]:
                args = [a for a in self.positives[i][1] if isinstance(a, int)]
                return (sum(a not in bound for a in args) == 0, sum(a in bound for a in args) or -len(args))
            best = max(left, key=score)
            left.remove(best)
            args = self.positives[best][1]
            if all(not isinstance(a, int) or a in bound for a in args):
                order.append((best, None))
            else:
                lookup = next((p for p, a in enumerate(args) if not isinstance(a, int) or a in bound), -1)
                order.append((best, lookup))
            bound |= {a for a in args if isinstance(a, int)}
        return order

    def run(self, task: _Task, seed: int | None, delta: Mapping[str, list[Atom]] | None,
            done: set[tuple[str, ...]], new: set[Atom]) -> None:
        values: list[str | None] = [None] * self.arity
        positives, facts, index, by_predicate = self.positives, task.facts, task.index, task.by_predicate
        order = self.full if seed is None else self.orders[seed]
        types = self.types

        def bind(args: tuple[int | str, ...], fact: Atom) -> list[int] | None:
            if len(fact) != len(args) + 1:
                return None
            set_now = []
            for k, a in enumerate(args):
                value = fact[k + 1]
                if isinstance(a, int):
                    current = values[a]
                    if current is None:
                        if value not in types[a]:
                            break
                        values[a] = value
                        set_now.append(a)
                    elif current != value:
                        break
                elif a != value:
                    break
            else:
                return set_now
            for a in set_now:
                values[a] = None
            return None

        def step(k: int) -> None:
            task.tick()
            if k == len(order):
                self._complete(task, values, done, new)
                return
            literal, lookup = order[k]
            predicate, args = positives[literal]
            if lookup is None:
                if (predicate, *(values[a] if isinstance(a, int) else a for a in args)) in facts:
                    step(k + 1)
                return
            if lookup < 0:
                candidates = by_predicate.get(predicate, ())
            else:
                a = args[lookup]
                candidates = index.get((predicate, lookup, values[a] if isinstance(a, int) else a), ())
            for fact in candidates:
                set_now = bind(args, fact)
                if set_now is not None:
                    step(k + 1)
                    for a in set_now:
                        values[a] = None

        if seed is None:
            step(0)
            return
        predicate, args = positives[seed]
        for fact in delta.get(predicate, ()):
            set_now = bind(args, fact)
            if set_now is not None:
                step(0)
                for a in set_now:
                    values[a] = None

    def _complete(self, task: _Task, values: list[str | None], done: set[tuple[str, ...]], new: set[Atom]) -> None:
        if None not in values:
            self._fire(task, tuple(values), done, new)
            return
        free = [i for i, v in enumerate(values) if v is None]
        for combo in product(*(self.domains[i] for i in free)):
            filled = list(values)
            for i, v in zip(free, combo, strict=True):
                filled[i] = v
            self._fire(task, tuple(filled), done, new)

    def _fire(self, task: _Task, key: tuple, done: set[tuple[str, ...]], new: set[Atom]) -> None:
        for predicate, args in self.static_negatives:
            if (predicate, *[key[a] if isinstance(a, int) else a for a in args]) in task.facts:
                return
        projected = tuple([key[i] for i in self.relevant])
        if projected in done:
            return
        done.add(projected)
        facts = task.facts
        for predicate, args, joinable in self.adds:
            atom = (predicate, *[key[a] if isinstance(a, int) else a for a in args])
            if atom not in facts:
                facts.add(atom)
                task.grew = True
                if joinable:
                    new.add(atom)
        deletable = task.deletable
        for predicate, args in self.deletes:
            deletable.add((predicate, *[key[a] if isinstance(a, int) else a for a in args]))


def relaxed_reachable(domain: Domain, objects: Mapping[str, str], atoms: Iterable[Atom],
                      deadline: float | None = None, wanted: set[str] | None = None) -> Reachable:
    """The relaxed fixpoint from ``atoms`` over ``objects`` (name -> type, constants included).

    With ``wanted`` (predicates), only atoms of those and of predicates some action reads are
    kept, and STRIPS actions fire once per binding of the parameters their kept effects name:
    what a goal over ``wanted`` needs, for much less work than every ground action."""
    task = _Task(domain, objects, atoms, deadline if deadline is not None else float("inf"), wanted)
    plans = []
    for action in domain.actions.values():
        parts = conjuncts(action.precondition)
        positives = [p.literal for p in parts if p.op == "atom"]
        rest = [p for p in parts if p.op != "atom"]
        compiled = _Strips(action, task) if action.is_strips and positives else None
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
            for binding in task.bindings(action, positives, None, None):  # naive: conditions may change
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
