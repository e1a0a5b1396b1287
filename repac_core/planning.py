"""The task planner (stage 3): KB state + mission goal -> PDDL problem -> backend -> action plan.

Backends are plugins (``repac_register_planners``, see :mod:`repac_core.backend`): a
backend says which PDDL requirements it supports, and the planner checks the domain
and the goal against them before it runs, naming the construct a backend lacks. A
plan's actions become steps of the skills the action table binds them to
(:mod:`repac_core.action_table`; by default the skill of the same name, parameters by
name). A mission's whole planning, the diagnosis of a failure included, ends within
the configured ``timeout``: the backend gets most of it, and the diagnosis (relaxed
reachability, :mod:`repac_core.reachability`) what is left.
"""

from __future__ import annotations

import re
import shutil
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .action_table import ActionBinding, bind_actions, read_action_table
from .backend import PlannerBackend, missing_requirements
from .description import Literal
from .errors import ConfigError, MissionError, NoPlanError, PlannerTimeout, PlanningError, RequirementError
from .formula import Formula
from .kb import KnowledgeBase
from .mission import Mission, load_mission, parse_mission
from .pddl import Domain, undeclared_parent_types
from .plan import ActionPlan, parse_plan
from .reachability import DiagnosisTimeout, unreachable

__all__ = ["PlanResult", "PlannerBackend", "TaskPlanner", "make_task_planner", "parse_action"]

_PDDL_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")
#: The share of a mission's time limit kept back for the diagnosis of a failure (at most DIAGNOSIS_MAX s).
DIAGNOSIS_SHARE, DIAGNOSIS_MAX = 0.25, 1.0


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
                 options: dict[str, dict[str, Any]] | None = None,
                 actions: Mapping[str, ActionBinding] | None = None) -> None:
        self.kb, self.backends, self.describe = kb, backends, describe
        self.default_backend, self.timeout = backend, timeout
        self.workdir = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="repac-plan-"))
        self._temporary = not workdir  # made here: removed by close (a named folder is kept)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.options = options or {}
        #: action name -> the skill that carries it out (every action of the domain, checked)
        self.actions = dict(actions) if actions is not None else {
            name: ActionBinding(name, name, {}) for name in kb.domain.actions}
        self._lower = {name.lower(): name for name in kb.domain.actions}
        #: A plan file run to look at the world again before replanning (execution monitoring).
        self.refresh: str | None = None
        #: How often a mission is planned and run before the runner gives up.
        self.attempts = 3

    def close(self) -> None:
        """Remove the work folder if it is the temp folder this planner made (the application closes
        its services): temp folders do not pile up; a configured ``workdir`` keeps its files."""
        if self._temporary:
            shutil.rmtree(self.workdir, ignore_errors=True)

    def load_mission(self, path: str | Path) -> Mission:
        return load_mission(path, self.kb.domain, self.kb.known_objects())

    def parse_mission(self, data: Any, source: str = "<mission>") -> Mission:
        return parse_mission(data, self.kb.domain, self.kb.known_objects(), source)

    def backend(self, name: str | None = None) -> PlannerBackend:
        """The named backend (default: the configured one); a clear error if missing."""
        name = name or self.default_backend
        factory = self.backends.get(name)
        if factory is None:
            raise PlanningError(f"planner backend {name!r} is not installed "
                                f"(installed: {', '.join(sorted(self.backends)) or 'none'}; "
                                "the repac-planners plugin provides fast_downward and pyperplan)")
        return factory(dict(self.options.get(name, {})))

    def check_backend(self, backend: PlannerBackend, domain: Domain, mission: Mission | None = None) -> None:
        """Refuse before running when the domain or the goal needs what the backend lacks."""
        used = dict(domain.features)
        for requirement, construct in (mission.features if mission is not None else {}).items():
            used.setdefault(requirement, construct)
        missing = missing_requirements(backend, domain.requirements, used)
        if missing:
            needs = "; ".join(f"{requirement} ({why})" for requirement, why in missing)
            raise RequirementError(f"{domain.source}: planner {backend.name!r} does not support {needs}; it "
                                   f"supports {', '.join(sorted(backend.requirements))} (choose another backend, "
                                   "or rewrite the construct)")
        if backend.needs_declared_parents:
            undeclared = undeclared_parent_types(domain.text)
            if undeclared:
                raise RequirementError(f"{domain.source}: planner {backend.name!r} needs every parent type "
                                       f"declared; not declared: {', '.join(undeclared)}")

    def plan(self, mission: Mission, backend_name: str | None = None) -> PlanResult:
        """Write the problem, run the backend, and turn its plan into a checked action plan.

        Ends within ``self.timeout`` seconds, a failure's diagnosis included."""
        started = time.perf_counter()
        deadline = time.monotonic() + self.timeout
        domain = self.kb.domain
        backend = self.backend(backend_name or mission.backend)
        self.check_backend(backend, domain, mission)
        bad = sorted(name for name in self.kb.objects if not _PDDL_NAME.match(name))
        if bad:
            raise MissionError(f"object id(s) not usable as PDDL names: {', '.join(bad[:5])}")
        problem = self.kb.problem(mission.conjuncts, _pddl_name(mission.name))
        domain_file, problem_file = self.workdir / "domain.pddl", self.workdir / f"{_pddl_name(mission.name)}.pddl"
        domain_file.write_text(domain.text, encoding="utf-8")
        problem_file.write_text(problem, encoding="utf-8")
        written = time.perf_counter()
        budget = deadline - time.monotonic() - min(DIAGNOSIS_MAX, DIAGNOSIS_SHARE * self.timeout)
        try:
            lines = backend.solve(domain_file, problem_file, max(budget, 0.01))
        except NoPlanError as error:
            raise self._diagnosed(mission, deadline, error) from error
        except PlannerTimeout as error:
            timeout = PlannerTimeout(f"planner {backend.name!r} found no plan within {self.timeout:g} s (the "
                                     "mission's time limit; raise [components.planner] timeout or simplify the "
                                     "mission)")
            raise self._diagnosed(mission, deadline, timeout) from error
        solved = time.perf_counter()
        spelled = {name.lower(): name for name in self.kb.known_objects()}  # once, not once per plan line
        actions = [parse_action(line, spelled) for line in lines]
        plan = self.to_plan(mission, actions)
        done = time.perf_counter()
        return PlanResult(mission, backend.name, problem, problem_file, actions, plan, done - started,
                          {"problem": written - started, "backend": solved - written, "plan": done - solved})

    def diagnose(self, mission: Mission, deadline: float | None = None) -> list[Literal | Formula]:
        """The goal conjuncts no sequence of actions can make true (relaxed reachability)."""
        return unreachable(self.kb.domain, self.kb.known_objects(), self.kb.atoms, mission.conjuncts, deadline)

    def _diagnosed(self, mission: Mission, deadline: float, error: PlanningError) -> PlanningError:
        """The failure to raise: which goal literals are unreachable, within the time left."""
        try:
            found = self.diagnose(mission, deadline)
        except DiagnosisTimeout:
            if isinstance(error, PlannerTimeout):
                return PlannerTimeout(f"{error} (the time left was too short to find out whether the goal is "
                                      "reachable at all)")
            return NoPlanError(f"{mission.source}: mission {mission.name!r} cannot be achieved ({error}); finding "
                               "the unreachable goal literals did not finish within the time limit", [])
        if found:
            return NoPlanError(_unsolvable_message(mission, found), [str(u) for u in found])
        if isinstance(error, PlannerTimeout):
            return PlannerTimeout(f"{error}; every goal literal is reachable on its own, so the goal may be "
                                  "unreachable as a whole (each literal reachable alone but not all together)")
        return NoPlanError(_unsolvable_message(mission, []), [])

    def to_plan(self, mission: Mission, actions: list[tuple[str, tuple[str, ...]]]) -> ActionPlan:
        """Each action becomes a step of the skill it is bound to (parameters mapped)."""
        steps = []
        for index, (name, arguments) in enumerate(actions):
            action = self.kb.domain.actions.get(self._lower.get(name, name))
            if action is None:
                raise PlanningError(f"the planner returned unknown action {name!r}")
            if len(arguments) != len(action.parameters):
                raise PlanningError(f"the planner returned ({name} {' '.join(arguments)}), but {action.name} "
                                    f"takes {len(action.parameters)} argument(s)")
            binding = self.actions.get(action.name) or ActionBinding(action.name, action.name, {})
            steps.append({"id": f"{_step_id(action.name)}_{index + 1}", "skill": binding.skill,
                          "parameters": binding.step(arguments, action)})
        if not steps:  # the goal holds already
            return ActionPlan(mission.name, (), f"plan for {mission.source}", "the goal already holds")
        return parse_plan({"name": mission.name, "description": f"planned for {mission.source}", "steps": steps},
                          self.describe, source=f"plan for {mission.source}")


def _pddl_name(text: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_-]", "-", text).strip("-") or "mission"
    return name if name[0].isalpha() else f"m-{name}"


def _step_id(action: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", action)


def parse_action(line: str, spelled: Mapping[str, str]) -> tuple[str, tuple[str, ...]]:
    """``(pick_brick b1 table gripper)`` -> name and arguments, with the KB's spelling of ids
    (``spelled`` maps each object id, lower-cased, to its spelling)."""
    tokens = line.strip().strip("()").split()
    if not tokens:
        raise PlanningError(f"cannot read plan line {line!r}")
    return tokens[0].lower(), tuple(spelled.get(t.lower(), t) for t in tokens[1:])


def _unsolvable_message(mission: Mission, unreachable_parts: list[Literal | Formula]) -> str:
    if unreachable_parts:
        return (f"{mission.source}: mission {mission.name!r} cannot be achieved: no sequence of actions can make "
                f"{', '.join(map(str, unreachable_parts))} true")
    return (f"{mission.source}: mission {mission.name!r} cannot be achieved: each goal literal can be reached "
            "on its own, but not all together")


def relaxed_unreachable(domain: Domain, objects: Mapping[str, str], atoms, goal) -> list[Literal | Formula]:
    """Goal conjuncts that stay false even when delete effects are ignored (so truly unreachable)."""
    return unreachable(domain, objects, atoms, goal)


def make_task_planner(config: Mapping[str, Any], kb: KnowledgeBase, manager: Any,
                      subtypes: Mapping[str, str] | None = None) -> TaskPlanner:
    """Factory of the ``planner`` component: ``backend``, ``timeout`` (s), ``workdir``, ``refresh``,
    ``attempts``, ``actions`` (the action table) and per-backend option tables. The action table
    is checked against the domain and the installed skills here, before any planner runs."""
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
    if factories and backend not in factories:  # with none installed, planning says what to install
        raise ConfigError("<planner>", "backend", f"unknown backend {backend!r} "
                                                  f"(known: {', '.join(sorted(factories))})")
    options = {k: v for k, v in config.items() if isinstance(v, dict) and k != "actions"}
    unknown_backends = sorted(set(options) - set(factories))
    if unknown_backends:
        raise PlanningError(f"planner: {unknown_backends[0]}: no planner backend of that name is installed "
                            f"(installed: {', '.join(sorted(factories)) or 'none'})")
    table = read_action_table(config.get("actions"), kb.domain)
    actions = bind_actions(kb.domain, table, manager.describe, kb.symbols, subtypes)
    planner = TaskPlanner(kb, factories, manager.describe, backend, float(timeout), config.get("workdir"), options,
                          actions)
    planner.refresh = config.get("refresh")
    planner.attempts = int(config.get("attempts", 3))
    if backend in factories:  # the domain against the configured backend, now rather than at the first mission
        planner.check_backend(planner.backend(), kb.domain)
    return planner


_PLANNER_KEYS = {"backend", "timeout", "workdir", "refresh", "attempts", "actions"}
