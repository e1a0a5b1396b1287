"""A STRIPS action compiled for the relaxed-reachability joins (:mod:`repac_core.reachability`).

Parameters are positions in a list rather than keys of a dict, literals are
(predicate, argument specs), each seed literal of the semi-naive step has a static
join order (most bound arguments first; a fully bound literal is a membership
test), and only the effects something reads are produced, once per binding of the
parameters they name. This is the inner loop of the diagnosis of an unsolvable
mission, so it is written for speed.
"""

from __future__ import annotations

from collections.abc import Mapping
from itertools import product
from typing import TYPE_CHECKING

from .description import Literal
from .pddl import Action

if TYPE_CHECKING:
    from .reachability import Atom, Task


class CompiledAction:
    """A STRIPS action compiled for fast joins: parameters by position, literals as
    (predicate, argument specs), a static join order per seed literal."""

    def __init__(self, action: Action, task: Task) -> None:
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
        self.adds: list[tuple[str, tuple[int | str, ...], bool]] = [
            (*spec(e), joinable) for e in action.effects if not e.negated
            for joinable in [self._joinable(e, action, task)] if joinable or task.keeps(e.predicate)]
        self.deletes = [spec(e) for e in action.effects if e.negated and task.keeps_deleted(e.predicate)]
        #: the parameters those effects name: bindings that agree on them add nothing new
        named = [args for _, args, _ in self.adds] + [args for _, args in self.deletes]
        self.relevant = sorted({a for args in named for a in args if isinstance(a, int)})
        self.useless = not self.adds and not self.deletes
        static = task.static
        self.static_negatives = [spec(lit) for lit in action.preconditions if lit.negated and lit.predicate in static]
        self.orders = {seed: self._order(seed) for seed in range(len(self.positives))}
        self.full = self._order(None)

    @staticmethod
    def _joinable(effect: Literal, action: Action, task: Task) -> bool:
        types = {f"?{v}": t for v, t in action.parameters}
        produced = [task.typed.get(types[a], set()) if a.startswith("?") else {a} for a in effect.arguments]
        return any(len(signature) == len(produced) and all(
            (w in p) if isinstance(w, str) else not p.isdisjoint(w) for p, w in zip(produced, signature, strict=True))
            for signature in task.joined.get(effect.predicate, ()))

    def _order(self, seed: int | None) -> list[tuple[int, int | None]]:
        """(literal, position to look up by or None for a membership test) after the seed."""
        bound = set(a for a in self.positives[seed][1] if isinstance(a, int)) if seed is not None else set()
        left = [i for i in range(len(self.positives)) if i != seed]
        order: list[tuple[int, int | None]] = []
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

    def run(self, task: Task, seed: int | None, delta: Mapping[str, list[Atom]] | None,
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
                value = values[a] if isinstance(a, int) else a
                candidates = index.get((predicate, lookup, value), ()) if value is not None else ()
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
        assert delta is not None  # a seed is a precondition matching what the last round added (delta)
        for fact in delta.get(predicate, ()):
            set_now = bind(args, fact)
            if set_now is not None:
                step(0)
                for a in set_now:
                    values[a] = None

    def _complete(self, task: Task, values: list[str | None], done: set[tuple[str, ...]], new: set[Atom]) -> None:
        if None not in values:
            self._fire(task, tuple(values), done, new)
            return
        free = [i for i, v in enumerate(values) if v is None]
        for combo in product(*(self.domains[i] for i in free)):
            filled = list(values)
            for i, v in zip(free, combo, strict=True):
                filled[i] = v
            self._fire(task, tuple(filled), done, new)

    def _fire(self, task: Task, key: tuple, done: set[tuple[str, ...]], new: set[Atom]) -> None:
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
