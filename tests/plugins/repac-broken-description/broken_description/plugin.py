"""Registers a skill whose description uses an unknown parameter type."""

from repac_core import Param, PrimitiveSkill, SkillDescription, hookimpl


class Spin(PrimitiveSkill):
    description = SkillDescription("spin", "spin around", parameters=(Param("speed", "rpm"),))


@hookimpl
def repac_register_skills(register):
    register(Spin)
