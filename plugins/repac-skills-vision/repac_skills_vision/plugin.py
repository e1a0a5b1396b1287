"""Entry point of the ``repac-skills-vision`` plugin."""

from repac_core import hookimpl

from .skills import DetectBricks, FindMissingParts


@hookimpl
def repac_register_skills(register):
    for skill in (DetectBricks, FindMissingParts):
        register(skill)
