"""A plan validator written on tarski: each action applicable in turn, the goal true at the end.

Why here and not an external tool: repac plans with several backends and writes
its own domains (``repac domain generate``), and a plan is only as good as the
check that it reaches the goal from the initial state. tarski parses the domain
and the problem (:mod:`repac_core.pddl`, repac's one reader); this module evaluates formulas
and applies effects itself, on a set of ground atoms (closed world).

Supported: STRIPS, typing (a type hierarchy; an argument must be of its
parameter's type or a subtype), negative preconditions and goals, equality,
``or`` (and ``imply``, which tarski reads as ``or``), ``forall`` and ``exists``
over a type and its subtypes (the problem's objects and the domain's
constants), conditional effects (``when``) and universal effects
(``forall`` in an effect), in preconditions and in goals alike.

Semantics, as in PDDL: every condition of a step (precondition and the
conditions of its ``when`` effects) is evaluated in the state before the step;
then its deletes are applied, then its adds (an atom both deleted and added
ends true).

Limits, each refused with a :class:`~repac_core.pddl.PDDLError` naming
the file, line and token rather than giving a wrong verdict: numeric fluents
and action costs (``:functions``, ``increase``, numeric comparisons), derived
predicates (``:derived``), ``either`` types, durative actions. Plans are
sequential: one action per line, ``(name arg ...)``, optionally numbered as
``0: (name arg ...)``; ``;`` starts a comment (Fast Downward's ``; cost = ...``).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from .errors import PlanningError
from .formula import Formula, bound
from .pddl import Action, Domain, PDDLError, Problem, read_task

State = frozenset  # of ground atoms (predicate, argument, ...)


class PlanFileError(PlanningError):
    """A plan file cannot be read as a plan of this domain (unknown action, wrong arity, unknown
    object, a line that is no step); names the file and the line."""

    def __init__(self, source: str, line: int, problem: str) -> None:
        self.source, self.line, self.problem = source, line, problem
        super().__init__(f"{source}:{line}: {problem}")


@dataclass(frozen=True)
class Step:
    index: int  # 1-based position in the plan
    line: int  # line in the plan file
    action: str
    arguments: tuple[str, ...]

    def __str__(self) -> str:
        return "(" + " ".join((self.action, *self.arguments)) + ")"


@dataclass(frozen=True)
class Verdict:
    """What the validator found: valid, or the first step (or the goal) that fails and why."""

    valid: bool
    steps: int
    message: str
    step: Step | None = None  # the failing step; None when valid or when the goal fails
    literal: str | None = None  # the failing literal, ground
    state: State = frozenset()  # the state at the failure, or the final state


_STEP = re.compile(r"^(?:\d+(?:\.\d+)?\s*:\s*)?\(([^()]*)\)\s*(?:\[[^\]]*\])?\s*(?:;.*)?$")


def parse_plan(text: str, domain: Domain, problem: Problem, source: str = "<plan>") -> list[Step]:
    """The steps of a plan file; a :class:`PlanFileError` names the first line that is no step of this
    domain and problem (unknown action or object, wrong number of arguments)."""
    steps: list[Step] = []
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith(";"):
            continue
        match = _STEP.match(line)
        if match is None or not match.group(1).split():
            raise PlanFileError(source, number, f"not a plan step: {line!r} (expected (action argument ...))")
        name, *arguments = match.group(1).lower().split()
        steps.append(_checked_step(Step(len(steps) + 1, number, name, tuple(arguments)), domain, problem, source))
    return steps


def _checked_step(step: Step, domain: Domain, problem: Problem, source: str) -> Step:
    action = domain.actions.get(step.action)
    if action is None:
        raise PlanFileError(source, step.line, f"unknown action {step.action!r} "
                            f"(the domain {domain.name!r} has: {', '.join(sorted(domain.actions))})")
    if len(step.arguments) != len(action.parameters):
        raise PlanFileError(source, step.line, f"{step}: {action.name} takes {len(action.parameters)} "
                            f"argument(s) ({action.signature}), got {len(step.arguments)}")
    for argument in step.arguments:
        if argument not in problem.objects:
            raise PlanFileError(source, step.line, f"{step}: unknown object {argument!r} "
                                f"(the problem has: {', '.join(sorted(problem.objects))})")
    return step


def read_plan(path: str | Path, domain: Domain, problem: Problem) -> list[Step]:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise PlanningError(f"{path}: cannot read the plan: {getattr(error, 'strerror', None) or error}") from error
    return parse_plan(text, domain, problem, str(path))


def validate_files(plan: str | Path, domain: str | Path, problem: str | Path) -> Verdict:
    """Read the three files and validate; bad input raises (PDDLError, PlanFileError)."""
    domain_model, problem_model = read_task(domain, problem)
    costs = domain_model.features.get(":action-costs")
    if costs:  # the reader keeps them for Fast Downward; the validator has no numbers
        raise PDDLError(domain_model.source, f"action costs are not supported by the validator: {costs}",
                        _line_of_costs(domain_model.text), ":functions")
    return validate(domain_model, problem_model, read_plan(plan, domain_model, problem_model))


def _line_of_costs(text: str) -> int | None:
    found = re.search(r"\(\s*:functions\b", re.sub(r";[^\n]*", "", text), flags=re.I)
    return text.count("\n", 0, found.start()) + 1 if found else None


def validate(domain: Domain, problem: Problem, steps: Sequence[Step]) -> Verdict:
    """Run ``steps`` from the problem's initial state; the first failure is named."""
    world = World(domain, problem)
    state = State(problem.init)
    for step in steps:
        action = domain.actions[step.action]
        binding = dict(zip((f"?{v}" for v, _ in action.parameters), step.arguments, strict=True))
        wrong = world.type_problem(action, step)
        if wrong:
            return Verdict(False, len(steps), f"step {step.index} {step} (line {step.line}): {wrong}", step,
                           None, state)
        if not world.holds(action.precondition, state, binding):
            literal = world.why_not(action.precondition, state, binding)
            return Verdict(False, len(steps), f"step {step.index} {step} (line {step.line}): precondition "
                           f"{literal} does not hold", step, literal, state)
        state = world.successor(action, binding, state)
    if not world.holds(problem.goal, state, {}):
        literal = world.why_not(problem.goal, state, {})
        return Verdict(False, len(steps), f"the goal is not reached after {len(steps)} step(s): "
                       f"{literal} does not hold", None, literal, state)
    return Verdict(True, len(steps), f"plan valid: {len(steps)} step(s), the goal holds at the end", None, None,
                   state)


class World:
    """Formulas evaluated, and effects applied, on sets of ground atoms of one problem."""

    def __init__(self, domain: Domain, problem: Problem) -> None:
        self.domain, self.objects = domain, problem.objects
        self.by_type = {t: sorted(o for o, kind in problem.objects.items() if domain.is_a(kind, t))
                        for t in domain.parents}

    def type_problem(self, action: Action, step: Step) -> str | None:
        for (variable, wanted), value in zip(action.parameters, step.arguments, strict=True):
            if not self.domain.is_a(self.objects[value], wanted):
                return f"{value} is a {self.objects[value]}, but ?{variable} of {action.name} must be a {wanted}"
        return None

    def instances(self, variables: Iterable[tuple[str, str]]) -> Iterable[dict[str, str]]:
        names = [v for v, _ in variables]
        for values in itertools.product(*(self.by_type.get(t, ()) for _, t in variables)):
            yield dict(zip(names, values, strict=True))

    def holds(self, node: Formula, state: State, binding: dict[str, str]) -> bool:
        op = node.op
        if op == "atom":
            literal = node.atom_literal
            return (literal.predicate, *(binding.get(a, a) for a in literal.arguments)) in state
        if op == "=":
            left, right = (binding.get(t, t) for t in node.terms)
            return left == right
        if op == "not":
            return not self.holds(node.children[0], state, binding)
        if op == "and":
            return all(self.holds(f, state, binding) for f in node.children)
        if op == "or":
            return any(self.holds(f, state, binding) for f in node.children)
        if op in ("forall", "exists"):
            test = all if op == "forall" else any
            return test(self.holds(node.children[0], state, {**binding, **i}) for i in self.instances(node.variables))
        return op == "true"

    def why_not(self, node: Formula, state: State, binding: dict[str, str]) -> str:
        """The ground literal (or the smallest formula) that makes the false ``node`` false."""
        if node.op == "and":
            first = next(f for f in node.children if not self.holds(f, state, binding))
            return self.why_not(first, state, binding)
        if node.op == "forall":
            for instance in self.instances(node.variables):
                inner = {**binding, **instance}
                if not self.holds(node.children[0], state, inner):
                    return self.why_not(node.children[0], state, inner)
        return str(bound(node, binding))

    def successor(self, action: Action, binding: dict[str, str], state: State) -> State:
        adds: set[tuple[str, ...]] = set()
        deletes: set[tuple[str, ...]] = set()
        for effect in action.all_effects:
            for instance in self.instances(effect.variables):
                inner = {**binding, **instance}
                if self.holds(effect.condition, state, inner):
                    literal = effect.literal
                    atom = (literal.predicate, *(inner.get(a, a) for a in literal.arguments))
                    (deletes if literal.negated else adds).add(atom)
        return State((state - deletes) | adds)
