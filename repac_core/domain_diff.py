"""Every semantic difference between two PDDL domains (``repac domain diff A B``).

Compared: the types and their parents, the constants, the predicates' argument
types, and for each action its parameters' types (in order), its
preconditions and its add and delete effects (with their ``when`` conditions
and ``forall`` variables). Not differences: parameter and variable names
(``?b`` in one, ``?brick`` in the other), the order of conjuncts, of
disjuncts and of effects, comments, the domain's name, the declared
requirements (what a domain needs follows from what it uses).
"""

from __future__ import annotations

from .formula import Formula
from .pddl import Action, Domain, Effect


def diff_domains(a: Domain, b: Domain, names: tuple[str, str] = ("A", "B")) -> list[str]:
    """One line per difference; empty when the domains are equivalent."""
    first, second = names
    out = _diff_named("type", _types(a), _types(b), names, lambda t, p: f"{t} - {p}")
    out += _diff_named("constant", a.constants, b.constants, names, lambda c, t: f"{c} - {t}")
    out += _diff_named("predicate", _signatures(a), _signatures(b), names,
                       lambda p, ts: "(" + " ".join((p, *(f"?{i} - {t}" for i, t in enumerate(ts, 1)))) + ")")
    for action in sorted(set(a.actions) - set(b.actions)):
        out.append(f"action {action}: only in {first}")
    for action in sorted(set(b.actions) - set(a.actions)):
        out.append(f"action {action}: only in {second}")
    for action in sorted(set(a.actions) & set(b.actions)):
        out += _diff_action(a.actions[action], b.actions[action], names)
    return out


def _types(domain: Domain) -> dict[str, str]:
    return {t: p for t, p in domain.parents.items() if p is not None}


def _signatures(domain: Domain) -> dict[str, tuple[str, ...]]:
    return {name: predicate.types for name, predicate in domain.predicates.items()}


def _diff_named(kind: str, a: dict, b: dict, names: tuple[str, str], show) -> list[str]:
    out = [f"{kind} {key}: only in {names[0]} ({show(key, a[key])})" for key in sorted(set(a) - set(b))]
    out += [f"{kind} {key}: only in {names[1]} ({show(key, b[key])})" for key in sorted(set(b) - set(a))]
    for key in sorted(set(a) & set(b)):
        if a[key] != b[key]:
            out.append(f"{kind} {key}: {show(key, a[key])} in {names[0]}, {show(key, b[key])} in {names[1]}")
    return out


def _diff_action(a: Action, b: Action, names: tuple[str, str]) -> list[str]:
    where = f"action {a.name}"
    if len(a.parameters) != len(b.parameters):
        return [f"{where}: {len(a.parameters)} parameter(s) in {names[0]} ({a.signature}), "
                f"{len(b.parameters)} in {names[1]} ({b.signature})"]
    out = []
    for index, ((va, ta), (vb, tb)) in enumerate(zip(a.parameters, b.parameters, strict=True), 1):
        if ta != tb:
            out.append(f"{where}: parameter {index} is ?{va} - {ta} in {names[0]}, ?{vb} - {tb} in {names[1]}")
    rename_a, rename_b = _positional(a), _positional(b)
    out += _diff_sets(f"{where}: precondition", _preconditions(a, rename_a), _preconditions(b, rename_b), names)
    for add, kind in ((True, "add effect"), (False, "delete effect")):
        out += _diff_sets(f"{where}: {kind}", _effects(a, rename_a, add), _effects(b, rename_b, add), names)
    return out


def _diff_sets(what: str, a: dict, b: dict, names: tuple[str, str]) -> list[str]:
    out = [f"{what} {a[key]} only in {names[0]}" for key in sorted(set(a) - set(b), key=str)]
    return out + [f"{what} {b[key]} only in {names[1]}" for key in sorted(set(b) - set(a), key=str)]


def _positional(action: Action) -> dict[str, str]:
    return {f"?{v}": f"?{i}" for i, (v, _) in enumerate(action.parameters, 1)}


def _preconditions(action: Action, rename: dict[str, str]) -> dict[tuple, str]:
    """canonical conjunct -> its text in this domain."""
    return {canonical(part, rename): str(part) for part in _flatten((action.precondition,))}


def _flatten(parts) -> list[Formula]:
    out: list[Formula] = []
    for part in parts:
        if part.op == "and":
            out += _flatten(part.children)
        elif part.op != "true":
            out.append(part)
    return out


def _effects(action: Action, rename: dict[str, str], add: bool) -> dict[tuple, str]:
    out = {}
    for effect in action.all_effects:
        if effect.literal.negated is not add:
            out[_canonical_effect(effect, rename)] = effect_text(effect, positive=True)
    return out


def _canonical_effect(effect: Effect, rename: dict[str, str]) -> tuple:
    inner = dict(rename) | {v: f"?e{i}" for i, (v, _) in enumerate(effect.variables, 1)}
    literal = effect.literal
    atom = ("atom", literal.predicate, tuple(inner.get(a, a) for a in literal.arguments))
    return (tuple(t for _, t in effect.variables), atom, canonical(effect.condition, inner))


def effect_text(effect: Effect, positive: bool = False) -> str:
    """An effect as PDDL (``positive``: a delete as the atom it deletes, for a list of deletes)."""
    literal = effect.literal
    text = "(" + " ".join((literal.predicate, *literal.arguments)) + ")"
    if literal.negated and not positive:
        text = f"(not {text})"
    if effect.condition.op != "true":
        text = f"(when {effect.condition} {text})"
    if effect.variables:
        text = f"(forall ({' '.join(f'{v} - {t}' for v, t in effect.variables)}) {text})"
    return text


def canonical(node: Formula, rename: dict[str, str], depth: int = 0) -> tuple:
    """The formula with positional variable names and unordered ``and``/``or``: equal iff the same
    up to renaming and order."""
    op = node.op
    if op == "atom":
        literal = node.atom_literal
        return ("atom", literal.predicate, tuple(rename.get(a, a) for a in literal.arguments))
    if op == "=":
        return ("atom", "=", tuple(rename.get(t, t) for t in node.terms))
    if op == "not":
        return ("not", canonical(node.children[0], rename, depth))
    if op in ("and", "or"):
        parts = _flatten(node.children) if op == "and" else node.children
        children = frozenset(canonical(p, rename, depth) for p in parts)
        return next(iter(children)) if len(children) == 1 else (op, children)
    if op in ("forall", "exists"):
        inner = dict(rename) | {v: f"?q{depth}.{i}" for i, (v, _) in enumerate(node.variables, 1)}
        return (op, tuple(t for _, t in node.variables), canonical(node.children[0], inner, depth + 1))
    return (op,)
