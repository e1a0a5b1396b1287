"""repac hook implementations of the LEGO application (entry point ``app_lego``): its demo.

The demo module is imported only when ``repac`` starts, and it imports the cell and
the skills lazily, so loading the plugin stays cheap.
"""

from __future__ import annotations

from collections.abc import Callable

from repac_core import hookimpl


@hookimpl
def repac_register_demos(register: Callable[..., None]) -> None:
    """``repac demo`` (``--app lego``, the default): the three expansion stages on the simulated cell."""
    from . import demo

    register("lego", "the LEGO cell demo: stages 1, 2 and 3 in a row (--stage N: one)", demo.configure,
             demo.handler, default=True)
