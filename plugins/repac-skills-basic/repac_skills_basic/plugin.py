"""Entry point of the ``repac-skills-basic`` plugin."""

from repac_core import hookimpl

from .skills import LogSkill, WaitSkill


@hookimpl
def repac_register_skills(register):
    register(WaitSkill)
    register(LogSkill)
