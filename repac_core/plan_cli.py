"""``repac plan``: plan a plain PDDL domain and problem, or validate a plan, with no application.

::

    repac plan DOMAIN PROBLEM [--backend NAME] [--timeout S] [--output FILE]
    repac plan --validate PLAN DOMAIN PROBLEM

Planning goes through the planner backends that plugins register
(``repac_register_planners``; repac-planners gives ``fast_downward`` and
``pyperplan``), with no blackboard, knowledge base or skills. The plan is
written as Fast Downward writes its plan files: one ``(action argument ...)``
per line, then ``; cost = N (unit cost)``. Every plan a backend returns is
checked by the validator (:mod:`repac_core.validate`) before it is printed.

Exit status: 0 planned / valid; 2 bad input (malformed PDDL: file, line and
token; a plan naming an unknown action or object, or with a wrong number of
arguments; an unknown backend; a construct the backend lacks); 3 no plan (the
planner proved the problem unsolvable, ran out of time or crashed, each with
its own message) or an invalid plan (the first failing step and literal named).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import NoPlanError, PlannerTimeout, PlanningError, RepacError

if TYPE_CHECKING:  # the parser is built on every `repac` command: the PDDL reader loads when planning
    from .formula import Formula
    from .pddl import Domain, Problem
    from .validate import Verdict

BAD_INPUT, FAILED = 2, 3


def add_plan_command(commands: Any) -> None:
    """Add ``plan`` to the ``repac`` subcommands (called once from ``cli.build_parser``)."""
    plan = commands.add_parser("plan", help="plan a plain PDDL domain and problem, or validate a plan",
                               description="Plan DOMAIN PROBLEM with a planner backend, or check a plan "
                                           "with --validate PLAN DOMAIN PROBLEM.")
    plan.add_argument("domain", help="the PDDL domain file")
    plan.add_argument("problem", help="the PDDL problem file")
    plan.add_argument("--validate", metavar="PLAN", help="check this plan file instead of planning")
    plan.add_argument("--backend", default="fast_downward", metavar="NAME", help="planner backend (default: fast_downward)")
    plan.add_argument("--timeout", type=float, default=60.0, metavar="S", help="time limit of the planner in s (default 60)")
    plan.add_argument("--output", "-o", metavar="FILE", help="write the plan to this file (default: print it)")
    plan.set_defaults(handler=run_plan_command)


def run_plan_command(manager: Any, args: argparse.Namespace) -> int:
    from .output_file import check_output
    from .validate import validate_files

    try:
        check_output(args.output, [args.domain, args.problem, args.validate])
        if args.validate:
            return _report(validate_files(args.validate, args.domain, args.problem))
        return _plan(manager, args)
    except RepacError as error:  # bad input: nothing was planned
        print(f"repac plan: error: {error}", file=sys.stderr)
        return BAD_INPUT


def _report(verdict: Verdict) -> int:
    if verdict.valid:
        print(verdict.message)
        return 0
    print(f"repac plan: invalid plan: {verdict.message}", file=sys.stderr)
    return FAILED


def _plan(manager: Any, args: argparse.Namespace) -> int:
    from .output_file import write_output
    from .pddl import read_task
    from .validate import parse_plan, validate

    if not args.timeout > 0:
        raise PlanningError(f"--timeout must be a positive number of seconds, not {args.timeout:g}")
    domain, problem = read_task(args.domain, args.problem)
    backend = make_backend(manager, args.backend)
    check_constructs(domain, problem, backend)
    try:
        lines = backend.solve(Path(args.domain), Path(args.problem), args.timeout)
    except PlannerTimeout as error:
        print(f"repac plan: timeout: {error} (--timeout {args.timeout:g})", file=sys.stderr)
        return FAILED
    except NoPlanError as error:
        print(f"repac plan: no plan: {error}", file=sys.stderr)
        return FAILED
    except PlanningError as error:
        print(f"repac plan: the planner crashed: {error}", file=sys.stderr)
        return FAILED
    text = plan_text(lines)
    verdict = validate(domain, problem, parse_plan(text, domain, problem, f"the plan of {backend.name}"))
    if not verdict.valid:
        print(f"repac plan: planner {backend.name!r} returned an invalid plan: {verdict.message}\n{text}",
              file=sys.stderr)
        return FAILED
    if args.output:
        write_output(args.output, text)
        print(f"wrote {args.output}: {verdict.steps} step(s) by {backend.name}")
    else:
        print(text, end="")
    return 0


def plan_text(lines: list[str]) -> str:
    """A plan in Fast Downward's plan-file format (one action per line, then the unit cost)."""
    steps = [" ".join(line.strip().lower().split()) for line in lines if line.strip()]
    return "".join(f"{s}\n" for s in steps) + f"; cost = {len(steps)} (unit cost)\n"


def make_backend(manager: Any, name: str) -> Any:
    """The named backend from the skills manager's planner registry; a clear error if missing."""
    entry = manager.planners.get(name)
    if entry is None:
        installed = ", ".join(sorted(manager.planners)) or "none"
        raise PlanningError(f"planner backend {name!r} is not installed (installed: {installed}; "
                            "the repac-planners plugin provides fast_downward and pyperplan)")
    return entry.value({})


#: PDDL requirement flags that include others.
_IMPLIED = {":adl": {":strips", ":typing", ":negative-preconditions", ":disjunctive-preconditions", ":equality",
                     ":existential-preconditions", ":universal-preconditions", ":quantified-preconditions",
                     ":conditional-effects"},
            ":quantified-preconditions": {":existential-preconditions", ":universal-preconditions"}}


def _supported(requirements: frozenset[str]) -> set[str]:
    flags = set(requirements)
    for flag in requirements:
        flags |= _IMPLIED.get(flag, set())
    return flags


def check_constructs(domain: Domain, problem: Problem, backend: Any) -> None:
    """Refuse, before the backend runs, a requirement it lacks, declared or only used (naming where)."""
    supported = _supported(frozenset(backend.requirements))
    declared = sorted(_supported(domain.requirements) - supported - {":action-costs"})
    if declared:
        raise PlanningError(f"{domain.source}: requires {', '.join(declared)}, which planner {backend.name!r} "
                            f"does not support (it supports {', '.join(sorted(backend.requirements))})")
    for requirement, where in used_requirements(domain, problem):
        if requirement not in supported:
            raise PlanningError(f"{where} needs {requirement}, which planner {backend.name!r} does not support "
                                f"(it supports {', '.join(sorted(backend.requirements))})")


def used_requirements(domain: Domain, problem: Problem) -> list[tuple[str, str]]:
    """(requirement, where it is used) for each construct beyond STRIPS the domain and problem use."""
    found: list[tuple[str, str]] = []
    if any(t != "object" for t in domain.parents):
        found.append((":typing", f"{domain.source}: the types"))
    formulas = [(f"{domain.source}: action {a.name}: precondition", a.precondition) for a in domain.actions.values()]
    formulas += [(f"{domain.source}: action {a.name}: when-condition", e.condition)
                 for a in domain.actions.values() for e in a.conditional]
    formulas.append((f"{problem.source}: goal", problem.goal))
    for where, node in formulas:
        for requirement, part in _constructs(node):
            found.append((requirement, f"{where} {part}"))
    for action in domain.actions.values():
        for effect in action.conditional:
            if effect.variables or effect.condition.op != "true":
                found.append((":conditional-effects", f"{domain.source}: action {action.name}: a "
                              f"{'universal' if effect.variables else 'conditional'} effect"))
    return found


def _constructs(node: Formula):
    op = node.op
    if op == "not":
        yield (":negative-preconditions", node)
        yield from _constructs(node.children[0])
    elif op == "=":
        yield (":equality", node)
    elif op in ("and", "or"):
        if op == "or":
            yield (":disjunctive-preconditions", node)
        for part in node.children:
            yield from _constructs(part)
    elif op in ("forall", "exists"):
        yield (":universal-preconditions" if op == "forall" else ":existential-preconditions", node)
        yield from _constructs(node.children[0])
