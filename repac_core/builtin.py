"""Built-in behaviour, registered through the same hooks as any plugin."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .composite import ScriptFlow, StateMachine
from .hookspecs import hookimpl


@hookimpl
def repac_register_flow_styles(register: Callable[[type], None]) -> None:
    register(StateMachine)
    register(ScriptFlow)


def _blackboard(config: dict[str, Any], built: Any) -> Any:
    from .object_binding import make_blackboard_service  # stage 2 only: not imported before

    return make_blackboard_service(config)


def _knowledge_base(config: dict[str, Any], built: Any) -> Any:
    from .kb import make_knowledge_base  # stage 3 only: imports tarski

    return make_knowledge_base(config, built.services["blackboard"].board)


def _planner(config: dict[str, Any], built: Any) -> Any:
    from .planning import make_task_planner  # stage 3 only

    subtypes = getattr(built.services.get("blackboard"), "subtypes", None)  # for the action table's type check
    return make_task_planner(config, built.services["knowledge_base"], built.manager, subtypes)


@hookimpl
def repac_register_services(register: Callable[[str, Callable[..., Any]], None]) -> None:
    register("blackboard", _blackboard)
    register("knowledge_base", _knowledge_base)
    register("planner", _planner)
