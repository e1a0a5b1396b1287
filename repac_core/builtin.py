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


def _blackboard(config: dict[str, Any]) -> Any:
    from .object_binding import make_blackboard_service  # stage 2 only: not imported before

    return make_blackboard_service(config)


@hookimpl
def repac_register_services(register: Callable[[str, Callable[[dict[str, Any]], Any]], None]) -> None:
    register("blackboard", _blackboard)
