"""repac hook implementations of the order-picking application (entry point ``app_sorting``): its demo."""

from __future__ import annotations

from collections.abc import Callable

from repac_core import hookimpl


@hookimpl
def repac_register_demos(register: Callable[..., None]) -> None:
    """``repac demo --app sorting``: orders filled at stage 2 and stage 3 on the simulated cell."""
    from . import demo

    register("sorting", "order picking on the simulated cell: stage 2 (a plan naming objects) and stage 3 "
             "(the mission 'every open order is complete'), --stage N: one", demo.configure, demo.handler)
