"""Entry point of the ``repac-skills-lego`` plugin."""

from __future__ import annotations

from collections.abc import Callable

from repac_core import hookimpl

from .skills import ALL_SKILLS


@hookimpl
def repac_register_skills(register: Callable[[type], None]) -> None:
    """Register pick_brick, place_brick, assemble_brick and assign_target."""
    for skill in ALL_SKILLS:
        register(skill)
