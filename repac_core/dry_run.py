"""A symbolic dry run: a plan tried out on a copy of the blackboard and the knowledge base.

Each step's preconditions are checked and its effects applied, from the skills'
descriptions through the symbol map (:class:`~repac_core.kb.KnowledgeBase`, the one
interpreter of the world), on a *copy*: nothing moves and nothing is written. The run
stops at the first step that cannot go ahead and names it (step number, skill, the
literal bound to the object ids, what is the case instead); else it gives the final
state's difference (board parameters changed, KB atoms added and removed).

Two optional classmethods of a skill class take part (neither may move the robot)::

    @classmethod
    def symbolic_results(cls, parameters, board) -> dict:  # results worked out on the board
        ...                                                 # (raise RepacError: nothing to choose)

    @classmethod
    def symbolic_check(cls, objects, board) -> list[str]:   # checks the PDDL does not say
        ...                                                 # (objects: name -> parameters, with "id")

A skill without preconditions and effects passes through, and the report says so; so
does a step whose objects are only known from a result the dry run cannot work out.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .blackboard import Blackboard, _thaw
from .errors import RepacError
from .kb import KnowledgeBase
from .object_binding import ObjectBinding
from .plan import ActionPlan, Ref
from .symbols_explain import bind

UNKNOWN: Any = type("Unknown", (), {"__repr__": lambda self: "<known when the plan runs>"})()

APPLIED, PASSED, REFUSED = "applied", "passed", "refused"


@dataclass(frozen=True)
class StepOutcome:
    """What the dry run made of one step (``index`` 1-based)."""

    index: int
    step: str
    skill: str
    status: str  # APPLIED, PASSED (not tried symbolically: ``note`` says why) or REFUSED
    note: str = ""
    problems: tuple[str, ...] = ()
    #: per refused precondition: {"precondition", "literal", "instead"}
    unmet: tuple[Mapping[str, str], ...] = ()
    results: Mapping[str, Any] = field(default_factory=dict)

    def __str__(self) -> str:
        head = f"step {self.index} ({self.step!r}, {self.skill})"
        if self.status == REFUSED:
            return f"{head}: " + "; ".join(self.problems)
        return f"{head}: {self.status}" + (f" ({self.note})" if self.note else "")

    def to_json(self) -> dict[str, Any]:
        return {"index": self.index, "step": self.step, "skill": self.skill, "status": self.status,
                "note": self.note, "problems": list(self.problems), "unmet": [dict(u) for u in self.unmet],
                "results": {k: v for k, v in self.results.items() if v is not UNKNOWN}}


@dataclass
class DryRun:
    """The outcome of :meth:`SymbolicWorld.run`: the steps, and the difference the plan makes."""

    plan: str
    source: str
    steps: list[StepOutcome]
    symbolic: bool  # False: no symbol map configured, every step passed through
    changed: dict[str, dict[str, tuple[Any, Any]]] = field(default_factory=dict)  # id -> param -> (was, is)
    added: list[str] = field(default_factory=list)  # KB atoms
    removed: list[str] = field(default_factory=list)
    total: int = 0  # the plan's length (``steps`` stops at a refusal); 0: len(steps)

    @property
    def refusal(self) -> StepOutcome | None:
        return next((s for s in self.steps if s.status == REFUSED), None)

    @property
    def ok(self) -> bool:
        return self.refusal is None

    def lines(self) -> list[str]:
        """The report as text: the refusal, or the final state's difference."""
        passed = [s for s in self.steps if s.status == PASSED]
        out = [f"  {s}" for s in passed]
        refusal = self.refusal
        if refusal is not None:
            out.append(f"{self.source}: {refusal}")
            out.append(f"plan {self.plan!r}: step {refusal.index} of {self.total or len(self.steps)} cannot go ahead; "
                       "nothing moved, nothing written")
            return out
        applied = sum(s.status == APPLIED for s in self.steps)
        if not self.symbolic:
            out.append("no symbol map configured ([components.knowledge_base] domain and symbols): "
                       "no precondition checked")
        out.append(f"plan {self.plan!r} dry run: {len(self.steps)} step(s), {applied} applied symbolically, "
                   f"{len(passed)} passed through; nothing moved, nothing written")
        for object_id, values in self.changed.items():
            for parameter, (was, now) in values.items():
                out.append(f"  {object_id}.{parameter}: {_show(was)} -> {_show(now)}")
        out += [f"  + {atom}" for atom in self.added] + [f"  - {atom}" for atom in self.removed]
        if not (self.changed or self.added or self.removed):
            out.append("  (no change)")
        return out

    def to_json(self) -> dict[str, Any]:
        refusal = self.refusal
        return {"plan": self.plan, "source": self.source, "ok": self.ok, "symbolic": self.symbolic,
                "refused_step": refusal.index if refusal else None,
                "steps": [s.to_json() for s in self.steps],
                "changed": {i: {p: {"was": was, "is": now} for p, (was, now) in v.items()}
                            for i, v in self.changed.items()},
                "atoms_added": self.added, "atoms_removed": self.removed}


def _show(value: Any) -> str:
    return "(none)" if value is None else str(value)


class SymbolicWorld:
    """A copy of the blackboard's objects (and of the KB over them) that plans are tried on.

    ``objects``: blackboard objects (or ``{"id", "type", **parameters}`` views); ``kb``
    the configured knowledge base (its domain, symbol map and static facts are used, not
    its blackboard), or None when none is configured; ``binding`` the blackboard
    service (for its aliases and subtypes). The originals are never touched.
    """

    def __init__(self, objects: Iterable[Any], kb: KnowledgeBase | None = None,
                 binding: ObjectBinding | None = None) -> None:
        self.board = Blackboard()
        seen: set[str] = set()
        with self.board.transaction() as tx:
            for obj in objects:
                object_id, object_type, values = _view(obj)
                if object_id not in seen:  # the first of an id wins (the board's, before seeds)
                    seen.add(object_id)
                    tx.add(object_id, object_type, **values)
        self.kb = kb.on(self.board) if kb is not None else None
        self.binding = ObjectBinding(self.board, binding.aliases if binding else None,
                                     binding.subtypes if binding else None)
        self._start = self._snapshot()

    def _snapshot(self) -> tuple[dict[str, dict[str, Any]], frozenset[tuple[str, ...]]]:
        values = {o.id: _thaw(o.parameters) for o in self.board}
        return values, self.kb.atoms if self.kb is not None else frozenset()

    def run(self, plan: ActionPlan, skill_class: Callable[[str], type]) -> DryRun:
        """Try ``plan``'s steps in order; stops at the first refused step.

        ``skill_class(name)`` gives a skill's class (the skills manager's); an unknown
        skill raises (the plan loader has normally refused it already)."""
        results: dict[str, Mapping[str, Any]] = {}
        outcomes: list[StepOutcome] = []
        for index, step in enumerate(plan.steps, start=1):
            parameters = {k: (results.get(v.step, {}).get(v.result, UNKNOWN) if isinstance(v, Ref) else v)
                          for k, v in step.parameters.items()}
            outcome = self.try_step(index, step.id, skill_class(step.skill), parameters)
            outcomes.append(outcome)
            results[step.id] = outcome.results
            if outcome.status == REFUSED:
                break
        return self.report(plan, outcomes)

    def report(self, plan: ActionPlan, outcomes: list[StepOutcome]) -> DryRun:
        (was, atoms_was), (now, atoms_now) = self._start, self._snapshot()
        changed: dict[str, dict[str, tuple[Any, Any]]] = {}
        for object_id in sorted(set(was) | set(now)):
            before, after = was.get(object_id, {}), now.get(object_id, {})
            diff = {p: (before.get(p), after.get(p)) for p in sorted(set(before) | set(after))
                    if before.get(p) != after.get(p)}
            if diff:
                changed[object_id] = diff
        return DryRun(plan.name, plan.source, outcomes, self.kb is not None, changed,
                      sorted(_atom(a) for a in atoms_now - atoms_was),
                      sorted(_atom(a) for a in atoms_was - atoms_now), total=len(plan.steps))

    def try_step(self, index: int, step_id: str, cls: type, parameters: dict[str, Any]) -> StepOutcome:
        """One step on the copy: its results worked out, objects, preconditions, effects."""
        description = cls.description  # type: ignore[attr-defined]
        name = description.name
        given = {**{p.name: p.default for p in description.parameters if not p.required}, **parameters}
        results: dict[str, Any] = {r.name: UNKNOWN for r in description.results}

        def outcome(status: str, note: str = "", problems: Iterable[str] = (), unmet: Iterable[Any] = ()
                    ) -> StepOutcome:
            return StepOutcome(index, step_id, name, status, note, tuple(problems),
                               tuple(u.to_json() for u in unmet), results)

        unknown = sorted(k for k, v in given.items() if v is UNKNOWN)
        choose = getattr(cls, "symbolic_results", None)
        if choose is not None and not unknown:
            try:
                results.update(choose(given, self.board))
            except RepacError as error:
                return outcome(REFUSED, problems=[str(error)])
        literals = (*description.parsed_preconditions(), *description.parsed_effects())
        if not literals and not description.objects:
            if choose is None:
                return outcome(PASSED, "no symbolic description: preconditions and effects not declared")
            chosen = ", ".join(f"{k}={v}" for k, v in results.items() if v is not UNKNOWN)
            return outcome(PASSED, f"results worked out on the blackboard: {chosen or 'none'}")
        waiting = [o.name for o in description.objects if given.get(o.name, UNKNOWN) is UNKNOWN]
        if waiting:
            return outcome(PASSED, f"object(s) {', '.join(waiting)} known only when the plan runs: not tried")
        objects, problems = self._objects(description, given)
        if problems:
            return outcome(REFUSED, problems=problems)
        if self.kb is None:
            return outcome(PASSED, "no symbol map configured: preconditions not checked")
        unmet = self.kb.unmet(description.parsed_preconditions(), given)
        check = getattr(cls, "symbolic_check", None)
        extra = list(check(objects, self.board)) if check is not None else []
        if unmet or extra:
            return outcome(REFUSED, problems=[*map(str, unmet), *extra], unmet=unmet)
        try:
            self.kb.apply([bind(e, given) for e in description.parsed_effects()], f"skill {name!r}")
        except RepacError as error:
            return outcome(REFUSED, problems=[str(error)])
        return outcome(APPLIED, "" if literals else "no preconditions or effects declared")

    def _objects(self, description: Any, given: Mapping[str, Any]) -> tuple[dict[str, dict[str, Any]], list[str]]:
        """The step's objects as the skill will read them (its own parameter names), or the problems."""
        views: dict[str, dict[str, Any]] = {}
        problems: list[str] = []
        for spec in description.objects:
            object_id = given[spec.name]
            obj = self.board.find(object_id) if isinstance(object_id, str) else None
            if obj is None:
                known = sorted(o.id for o in self.board if self.binding.is_a(o.type, spec.type))
                shown = ", ".join(known[:10]) + (" ..." if len(known) > 10 else "") if known else "none"
                problems.append(f"object {spec.name!r}: unknown object {object_id!r} "
                                f"(on the blackboard, {spec.type}: {shown})")
                continue
            if not self.binding.is_a(obj.type, spec.type):
                problems.append(f"object {spec.name!r}: {object_id!r} is a {obj.type}, "
                                f"but {description.name} needs a {spec.type}")
                continue
            names = {p: self.binding.name_on_board(description.name, p) for p in spec.parameters}
            lacking = [p for p, on_board in names.items() if on_board not in obj.parameters]
            if lacking:
                problems.append(f"object {object_id!r} ({obj.type}) lacks parameter(s) "
                                f"{', '.join(map(repr, lacking))} that {description.name} needs "
                                f"(it has: {', '.join(obj.parameters) or 'none'})")
                continue
            views[spec.name] = {"id": object_id, "type": obj.type,
                                **{p: _thaw(obj.parameters[b]) for p, b in names.items()}}
        return views, problems


def _view(obj: Any) -> tuple[str, str, dict[str, Any]]:
    if hasattr(obj, "parameters"):
        return obj.id, obj.type, dict(obj.parameters)
    values = copy.deepcopy(dict(obj))
    return values.pop("id"), values.pop("type"), values


def _atom(atom: tuple[str, ...]) -> str:
    return f"({' '.join(atom)})"


def dry_run(plan: ActionPlan, services: Mapping[str, Any], skill_class: Callable[[str], type]) -> DryRun:
    """``plan`` tried on a copy of the configured blackboard and KB (``services`` of an
    :class:`~repac_core.app.Application`); a stage-1 application tries it on an empty board."""
    binding = services.get("blackboard")
    board = getattr(binding, "board", None)
    world = SymbolicWorld(board if board is not None else (), services.get("knowledge_base"), binding)
    return world.run(plan, skill_class)
