"""repac hook implementations of the LEGO application (entry point ``app_lego``): its demo.

The demo module is imported only by ``repac demo`` (its options and its run), and it
imports the cell and the skills lazily, so loading the plugin stays cheap.
"""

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
    """``repac demo`` (``--app lego``, the default): the three expansion stages on the simulated cell."""
    register("lego", "the LEGO cell demo: stages 1, 2 and 3 in a row (--stage N: one)", _configure,
             _handler, default=True)
