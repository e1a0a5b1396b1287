"""repac hook implementations of the order-picking application (entry point ``app_sorting``): its demo."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from repac_core import hookimpl


def _configure(parser: Any) -> None:
    """The demo's options: its module (which knows the cell) is imported only for ``repac demo``."""
    from . import demo

    demo.configure(parser)


def _handler(manager: Any, args: Any) -> int:
    from . import demo

    return demo.handler(manager, args)


@hookimpl
def repac_register_demos(register: Callable[..., None]) -> None:
    """``repac demo --app sorting``: orders filled at stage 2 and stage 3 on the simulated cell."""
    register("sorting", "order picking on the simulated cell: stage 2 (a plan naming objects) and stage 3 "
             "(the mission 'every open order is complete'), --stage N: one", _configure, _handler)
