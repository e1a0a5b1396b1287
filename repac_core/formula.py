"""PDDL formulas as repac keeps them: preconditions, goals and effect conditions (stage 3).

A :class:`Formula` is a small tree (``and``, ``or``, ``not``, atoms, ``=``, ``forall``,
``exists``) that the reader builds from tarski's parse of a domain and the mission
reader from a goal. It is grounded over the knowledge base's objects (quantifiers
expanded over a type and its subtypes, ``=`` decided, the result simplified), printed
back as PDDL, evaluated on a set of atoms, and asked which PDDL requirements it uses,
so that a backend lacking one is refused naming the construct.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from itertools import product

from .description import Literal

Atom = tuple[str, ...]
Variables = tuple[tuple[str, str], ...]  # ("?x", type)


@dataclass(frozen=True)
class Formula:
    """``op`` is one of atom, not, and, or, forall, exists, =, true, false."""

    op: str
    children: tuple[Formula, ...] = ()
    literal: Literal | None = None  # op == "atom": a positive literal
    terms: tuple[str, ...] = ()  # op == "=": the two terms
    variables: Variables = ()  # op in (forall, exists)

    @property
    def atom_literal(self) -> Literal:
        """The literal of an ``atom`` formula (callers have checked ``op``; typed as never None)."""
        if self.literal is None:
            raise ValueError(f"a {self.op!r} formula has no literal")
        return self.literal

    def __str__(self) -> str:
        if self.op == "atom":
            return str(self.literal)
        if self.op in ("true", "false"):
            return "(and)" if self.op == "true" else "(or)"
        if self.op == "=":
            return f"(= {' '.join(self.terms)})"
        if self.op in ("forall", "exists"):
            variables = " ".join(f"{v} - {t}" for v, t in self.variables)
            return f"({self.op} ({variables}) {self.children[0]})"
        return f"({self.op} {' '.join(map(str, self.children))})"


TRUE, FALSE = Formula("true"), Formula("false")


def atom(predicate: str, arguments: Iterable[str]) -> Formula:
    return Formula("atom", literal=Literal(predicate, tuple(arguments)))


def of_literal(literal: Literal) -> Formula:
    positive = atom(literal.predicate, literal.arguments)
    return Formula("not", (positive,)) if literal.negated else positive


def conjunction(children: Iterable[Formula]) -> Formula:
    return _simplify("and", tuple(children))


def disjunction(children: Iterable[Formula]) -> Formula:
    return _simplify("or", tuple(children))


def negation(child: Formula) -> Formula:
    if child.op in ("true", "false"):
        return FALSE if child.op == "true" else TRUE
    if child.op == "not":
        return child.children[0]
    return Formula("not", (child,))


def _simplify(op: str, children: tuple[Formula, ...]) -> Formula:
    unit, zero = ("true", "false") if op == "and" else ("false", "true")
    kept: list[Formula] = []
    for child in children:
        if child.op == zero:
            return child
        if child.op == unit:
            continue
        kept.extend(child.children if child.op == op else (child,))
    if not kept:
        return TRUE if op == "and" else FALSE
    return kept[0] if len(kept) == 1 else Formula(op, tuple(dict.fromkeys(kept)))


def as_literal(formula: Formula) -> Literal | None:
    """The literal ``formula`` is (an atom or a negated atom), else None."""
    if formula.op == "atom":
        return formula.literal
    if formula.op == "not" and formula.children[0].op == "atom":
        inner = formula.children[0].atom_literal
        return Literal(inner.predicate, inner.arguments, True)
    return None


def conjuncts(formula: Formula) -> tuple[Formula, ...]:
    """The top-level conjuncts (``(and a b)`` -> a, b; ``true`` -> none)."""
    if formula.op == "true":
        return ()
    return formula.children if formula.op == "and" else (formula,)


def as_literals(formula: Formula) -> tuple[Literal, ...] | None:
    """The literals of a conjunction of literals, else None."""
    out = []
    for part in conjuncts(formula):
        literal = as_literal(part)
        if literal is None:
            return None
        out.append(literal)
    return tuple(out)


# -- grounding ---------------------------------------------------------------------------------------
ObjectsOfType = Callable[[str], Iterable[str]]


def ground(formula: Formula, binding: Mapping[str, str], objects_of: ObjectsOfType) -> Formula:
    """``formula`` with variables replaced by ``binding`` (``"?x" -> object``), quantifiers expanded
    over ``objects_of(type)`` (a type's objects and its subtypes'), ``=`` decided, simplified."""
    op = formula.op
    if op == "atom":
        lit = formula.atom_literal
        return atom(lit.predicate, (binding.get(a, a) for a in lit.arguments))
    if op == "=":
        left, right = (binding.get(t, t) for t in formula.terms)
        return TRUE if left == right else FALSE
    if op == "not":
        return negation(ground(formula.children[0], binding, objects_of))
    if op in ("and", "or"):
        children = (ground(c, binding, objects_of) for c in formula.children)
        return conjunction(children) if op == "and" else disjunction(children)
    if op in ("forall", "exists"):
        names = [v for v, _ in formula.variables]
        domains = [list(objects_of(t)) for _, t in formula.variables]
        parts = (ground(formula.children[0], {**binding, **dict(zip(names, values, strict=True))}, objects_of)
                 for values in product(*domains))
        return conjunction(parts) if op == "forall" else disjunction(parts)
    return formula


def bound(formula: Formula, binding: Mapping[str, str]) -> Formula:
    """``formula`` with its free variables replaced by ``binding``, nothing simplified (to print a
    lifted formula at one step of a plan)."""
    op = formula.op
    if op == "atom":
        lit = formula.atom_literal
        return Formula("atom", literal=Literal(lit.predicate, tuple(binding.get(a, a) for a in lit.arguments)))
    if op == "=":
        return Formula("=", terms=tuple(binding.get(t, t) for t in formula.terms))
    if op in ("forall", "exists"):
        names = {v for v, _ in formula.variables}
        binding = {k: v for k, v in binding.items() if k not in names}
    return Formula(op, tuple(bound(c, binding) for c in formula.children), variables=formula.variables)


def holds(formula: Formula, present: Callable[[Atom], bool]) -> bool:
    """Whether a ground ``formula`` is true when ``present(atom)`` says which atoms are."""
    op = formula.op
    if op == "atom":
        return present((formula.atom_literal.predicate, *formula.atom_literal.arguments))
    if op == "not":
        return not holds(formula.children[0], present)
    if op == "and":
        return all(holds(c, present) for c in formula.children)
    if op == "or":
        return any(holds(c, present) for c in formula.children)
    return op == "true"


def atoms_of(formula: Formula) -> Iterator[Literal]:
    """Every atom in ``formula`` (as positive literals), for checking them against a domain."""
    if formula.op == "atom":
        yield formula.atom_literal
    for child in formula.children:
        yield from atoms_of(child)


# -- what it needs of a planner ---------------------------------------------------------------------------
def requirements(formula: Formula, where: str) -> dict[str, str]:
    """PDDL requirement -> the first construct of ``formula`` that needs it, with ``where``."""
    found: dict[str, str] = {}

    def note(requirement: str, construct: Formula) -> None:
        found.setdefault(requirement, f"{construct} {where}")

    def walk(f: Formula) -> None:
        if f.op == "not" and f.children[0].op == "=":
            note(":equality", f)
        elif f.op == "not":
            note(":negative-preconditions", f)
        elif f.op == "or":
            note(":disjunctive-preconditions", f)
        elif f.op == "=":
            note(":equality", f)
        elif f.op == "forall":
            note(":universal-preconditions", f)
        elif f.op == "exists":
            note(":existential-preconditions", f)
        for child in f.children:
            walk(child)

    walk(formula)
    return found
