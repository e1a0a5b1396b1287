"""The task planner (stage 3): KB state + mission goal -> PDDL problem -> backend -> action plan.

Backends are plugins (``repac_register_planners``): a backend says which PDDL
requirements it supports, and the planner checks the domain against them before
it runs, so a user sees which requirement is missing rather than a backend's
stack trace. A plan's actions become steps of the skills of the same name, the
action's parameters becoming the skill's object parameters by name.
"""

from __future__ import annotations

import re
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from .description import Literal
from .errors import MissionError, NoPlanError, PlannerTimeout, PlanningError, RequirementError
from .kb import KnowledgeBase
from .mission import Mission, load_mission, parse_mission
from .pddl import Domain, undeclared_parent_types
from .plan import ActionPlan, parse_plan

_PDDL_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")


class PlannerBackend(Protocol):
    """What a planner plugin provides."""

    name: str
    #: PDDL requirements the backend can handle, e.g. {":strips", ":typing"}.
    requirements: frozenset[str]
    #: Whether every parent type must itself be declared (pyperplan's rule).
    needs_declared_parents: bool

    def solve(self, domain_file: Path, problem_file: Path, timeout: float) -> list[str]:
        """The plan as lines ``(action arg ...)``; raises NoPlanError or PlannerTimeout."""


@dataclass
class PlanResult:
    """A mission planned: the problem written, the backend's plan and the action plan."""

    mission: Mission
    backend: str
    problem: str
    problem_file: Path
    actions: list[tuple[str, tuple[str, ...]]]
    plan: ActionPlan
    seconds: float
    timings: dict[str, float] = field(default_factory=dict)


class TaskPlanner:
    """Plans missions over a knowledge base with a registered backend."""

    def __init__(self, kb: KnowledgeBase, backends: Mapping[str, Callable[[dict[str, Any]], PlannerBackend]],
                 describe: Callable[[str], Any], backend: str = "fast_downward",
                 timeout: float = 60.0, workdir: str | Path | None = None,
                 options: dict[str, dict[str, Any]] | None = None) -> None:
        self.kb, self.backends, self.describe = kb, backends, describe
        self.default_backend, self.timeout = backend, timeout
        self.workdir = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="repac-plan-"))
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.options = options or {}
        #: A plan file run to look at the world again before replanning (execution monitoring).
        self.refresh: str | None = None
        #: How often a mission is planned and run before the runner gives up.
        self.attempts = 3

    def load_mission(self, path: str | Path) -> Mission:
        return load_mission(path, self.kb.domain, self.kb.objects)

    def parse_mission(self, data: Any, source: str = "<mission>") -> Mission:
        return parse_mission(data, self.kb.domain, self.kb.objects, source)

    def backend(self, name: str | None = None) -> PlannerBackend:
        """The named backend (default: the configured one); a clear error if missing."""
        name = name or self.default_backend
        factory = self.backends.get(name)
        if factory is None:
            raise PlanningError(f"planner backend {name!r} is not installed "
                                f"(installed: {', '.join(sorted(self.backends)) or 'none'}; "
                                "the repac-planners plugin provides fast_downward and pyperplan)")
        return factory(dict(self.options.get(name, {})))

    def check_backend(self, backend: PlannerBackend, domain: Domain) -> None:
        """Refuse before running when the domain needs what the backend lacks."""
        missing = sorted(domain.requirements - backend.requirements)
        if missing:
            raise RequirementError(f"{domain.source}: requires {', '.join(missing)}, which planner "
                                   f"{backend.name!r} does not support (it supports "
                                   f"{', '.join(sorted(backend.requirements))})")
        if backend.needs_declared_parents:
            undeclared = undeclared_parent_types(domain.text)
            if undeclared:
                raise RequirementError(f"{domain.source}: planner {backend.name!r} needs every parent type "
                                       f"declared; not declared: {', '.join(undeclared)}")

    def plan(self, mission: Mission, backend_name: str | None = None) -> PlanResult:
        """Write the problem, run the backend, and turn its plan into a checked action plan."""
        started = time.perf_counter()
        domain = self.kb.domain
        backend = self.backend(backend_name or mission.backend)
        self.check_backend(backend, domain)
        bad = sorted(name for name in self.kb.objects if not _PDDL_NAME.match(name))
        if bad:
            raise MissionError(f"object id(s) not usable as PDDL names: {', '.join(bad[:5])}")
        problem = self.kb.problem(list(mission.goal), _pddl_name(mission.name))
        domain_file, problem_file = self.workdir / "domain.pddl", self.workdir / f"{_pddl_name(mission.name)}.pddl"
        domain_file.write_text(domain.text, encoding="utf-8")
        problem_file.write_text(problem, encoding="utf-8")
        written = time.perf_counter()
        try:
            lines = backend.solve(domain_file, problem_file, self.timeout)
        except NoPlanError as error:
            unreachable = relaxed_unreachable(domain, self.kb.objects, self.kb.atoms, mission.goal)
            raise NoPlanError(_unsolvable_message(mission, unreachable), [str(u) for u in unreachable]) from error
        except PlannerTimeout as error:
            unreachable = relaxed_unreachable(domain, self.kb.objects, self.kb.atoms, mission.goal)
            if unreachable:
                raise NoPlanError(_unsolvable_message(mission, unreachable), [str(u) for u in unreachable]) from error
            raise PlannerTimeout(f"{error}; every goal literal is reachable on its own, so the goal may be "
                                 "unreachable as a whole (for example fewer bricks of a type than slots to fill)"
                                 ) from error
        solved = time.perf_counter()
        spelled = {name.lower(): name for name in self.kb.objects}  # once, not once per plan line
        actions = [parse_action(line, spelled) for line in lines]
        plan = self.to_plan(mission, actions)
        done = time.perf_counter()
        return PlanResult(mission, backend.name, problem, problem_file, actions, plan, done - started,
                          {"problem": written - started, "backend": solved - written, "plan": done - solved})

    def to_plan(self, mission: Mission, actions: list[tuple[str, tuple[str, ...]]]) -> ActionPlan:
        """Each action becomes a step of the skill of the same name (parameters by name)."""
        steps = []
        for index, (name, arguments) in enumerate(actions):
            action = self.kb.domain.actions.get(name)
            if action is None:
                raise PlanningError(f"the planner returned unknown action {name!r}")
            steps.append({"id": f"{name}_{index + 1}", "skill": name,
                          "parameters": {var: value for (var, _), value in zip(action.parameters, arguments, strict=True)}})
        if not steps:  # the goal holds already
            return ActionPlan(mission.name, (), f"plan for {mission.source}", "the goal already holds")
        return parse_plan({"name": mission.name, "description": f"planned for {mission.source}", "steps": steps},
                          self.describe, source=f"plan for {mission.source}")


def _pddl_name(text: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_-]", "-", text).strip("-") or "mission"
    return name if name[0].isalpha() else f"m-{name}"


def parse_action(line: str, spelled: Mapping[str, str]) -> tuple[str, tuple[str, ...]]:
    """``(pick_brick b1 table gripper)`` -> name and arguments, with the KB's spelling of ids
    (``spelled`` maps each object id, lower-cased, to its spelling)."""
    tokens = line.strip().strip("()").split()
    if not tokens:
        raise PlanningError(f"cannot read plan line {line!r}")
    return tokens[0].lower(), tuple(spelled.get(t.lower(), t) for t in tokens[1:])


def _unsolvable_message(mission: Mission, unreachable: list[Literal]) -> str:
    if unreachable:
        return (f"{mission.source}: mission {mission.name!r} cannot be achieved: no sequence of actions can make "
                f"{', '.join(map(str, unreachable))} true")
    return (f"{mission.source}: mission {mission.name!r} cannot be achieved: each goal literal can be reached "
            "on its own, but not all together (for example fewer bricks of a type than slots to fill)")


def relaxed_unreachable(domain: Domain, objects: Mapping[str, str], atoms: Iterable[tuple[str, ...]],
                        goal: Iterable[Literal]) -> list[Literal]:
    """Goal literals that stay false even when delete effects are ignored (so truly unreachable)."""
    facts = set(atoms)
    by_type: dict[str, list[str]] = {}
    for obj, type_name in objects.items():
        for wanted in domain.parents:
            if domain.is_a(type_name, wanted):
                by_type.setdefault(wanted, []).append(obj)
    changed = True
    while changed:
        changed = False
        for action in domain.actions.values():
            for binding in _bindings(action, facts, by_type):
                for effect in action.effects:
                    if not effect.negated:
                        atom = (effect.predicate, *(binding.get(a[1:], a) if a.startswith("?") else a
                                                    for a in effect.arguments))
                        if atom not in facts:
                            facts.add(atom)
                            changed = True
    return [g for g in goal if not g.negated and (g.predicate, *g.arguments) not in facts]


def _bindings(action, facts: set[tuple[str, ...]], by_type: dict[str, list[str]]):
    """Parameter bindings whose positive preconditions hold in ``facts`` (a simple join)."""
    positives = [p for p in action.preconditions if not p.negated]
    types = dict(action.parameters)
    by_predicate: dict[str, list[tuple[str, ...]]] = {}
    for fact in facts:
        by_predicate.setdefault(fact[0], []).append(fact)

    def extend(index: int, binding: dict[str, str]):
        if index == len(positives):
            free = [v for v in types if v not in binding]
            yield from _assign(free, binding, types, by_type)
            return
        literal = positives[index]
        for fact in by_predicate.get(literal.predicate, ()):
            if len(fact) != len(literal.arguments) + 1:
                continue
            new = dict(binding)
            for argument, value in zip(literal.arguments, fact[1:], strict=True):
                variable = argument[1:]
                if new.setdefault(variable, value) != value or value not in by_type.get(types.get(variable, "object"), ()):
                    break
            else:
                yield from extend(index + 1, new)

    yield from extend(0, {})


def _assign(free: list[str], binding: dict[str, str], types: dict[str, str], by_type: dict[str, list[str]]):
    if not free:
        yield binding
        return
    for value in by_type.get(types[free[0]], ()):
        yield from _assign(free[1:], {**binding, free[0]: value}, types, by_type)


def make_task_planner(config: Mapping[str, Any], kb: KnowledgeBase, manager: Any) -> TaskPlanner:
    """Factory of the ``planner`` component: ``backend``, ``timeout`` (s), ``workdir``, per-backend options."""
    unknown = [k for k, v in config.items() if k not in _PLANNER_KEYS and not isinstance(v, dict)]
    if unknown:
        raise PlanningError(f"planner: unknown key(s) {', '.join(sorted(unknown))} "
                            f"(keys: {', '.join(sorted(_PLANNER_KEYS))}, or a table of options per backend)")
    backend = config.get("backend", "fast_downward")
    timeout = config.get("timeout", 60.0)
    if not isinstance(backend, str):
        raise PlanningError("planner: backend: must be a name")
    if isinstance(timeout, bool) or not isinstance(timeout, int | float) or timeout <= 0:
        raise PlanningError("planner: timeout: must be a positive number of seconds")
    factories = {name: entry.value for name, entry in manager.planners.items()}
    options = {k: v for k, v in config.items() if isinstance(v, dict)}
    planner = TaskPlanner(kb, factories, manager.describe, backend, float(timeout), config.get("workdir"), options)
    planner.refresh = config.get("refresh")
    planner.attempts = int(config.get("attempts", 3))
    return planner


_PLANNER_KEYS = {"backend", "timeout", "workdir", "refresh", "attempts"}
