"""Built-in behaviour, registered through the same hooks as any plugin."""

from __future__ import annotations

from collections.abc import Callable

from .composite import ScriptFlow, StateMachine
from .hookspecs import hookimpl


@hookimpl
def repac_register_flow_styles(register: Callable[[type], None]) -> None:
    register(StateMachine)
    register(ScriptFlow)
