"""Check object-centred plans against the blackboard before the robot moves.

The plan loader checks a plan against the skills' descriptions (names, types,
references); this goes on to try the plans out, one after the other, with the core's
symbolic dry run (:mod:`repac_core.dry_run`) on a *copy* of the blackboard and the
knowledge base: every object a step names must be there, of the right type, with the
object parameters the skill reads; every precondition must hold when the step comes
(read through the symbol map); each step's effects are applied to the copy for the
next; ``assign_target`` makes the same choice it will make in the run. The board
itself is not touched, so a plan that would fail half-way fails here, with the
blackboard unchanged.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from repac_core import PlanError
from repac_core.dry_run import SymbolicWorld
from repac_core.plan import ActionPlan


def check_plans(plans: Sequence[ActionPlan], objects: Iterable[Any], skill_class: Any, binding: Any,
                knowledge: Any) -> SymbolicWorld:
    """Try ``plans`` one after the other on a copy of ``objects`` (blackboard objects or views).

    ``skill_class(name)`` gives a skill's class (the skills manager's ``skill_class``),
    ``binding`` and ``knowledge`` the application's blackboard and knowledge-base services.
    Raises :class:`repac_core.PlanError` naming the plan, the step and its problems;
    returns the world as the plans would leave it.
    """
    world = SymbolicWorld(objects, knowledge, binding)
    for plan in plans:
        refusal = world.run(plan, skill_class).refusal
        if refusal is not None:
            raise PlanError(plan.source, [str(refusal)])
    return world
