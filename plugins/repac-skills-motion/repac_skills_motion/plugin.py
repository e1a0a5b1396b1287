"""Entry point of the ``repac-skills-motion`` plugin."""

from repac_core import hookimpl

from .skills import Grip, MoveJoints, MoveLinear, MoveToPose


@hookimpl
def repac_register_skills(register):
    for skill in (MoveToPose, MoveLinear, MoveJoints, Grip):
        register(skill)
