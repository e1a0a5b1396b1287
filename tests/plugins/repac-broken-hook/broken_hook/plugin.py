"""Implements a hook with an argument the hookspec does not have."""

from repac_core import hookimpl


@hookimpl
def repac_register_skills(register, robot):
    pass
