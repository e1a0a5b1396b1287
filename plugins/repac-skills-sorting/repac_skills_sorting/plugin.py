"""Entry point of the ``repac-skills-sorting`` plugin."""

from __future__ import annotations

from collections.abc import Callable

from repac_core import hookimpl

from .skills import ALL_SKILLS


@hookimpl
def repac_register_skills(register: Callable[[type], None]) -> None:
    """Register assign_item."""
    for skill in ALL_SKILLS:
        register(skill)
