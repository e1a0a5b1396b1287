"""Registers a second skill named ``wait`` (repac-skills-basic has one), and a good one."""

from repac_core import PrimitiveSkill, SkillDescription, hookimpl


class Wait(PrimitiveSkill):
    description = SkillDescription("wait", "a different wait")


class Nap(PrimitiveSkill):
    description = SkillDescription("nap", "a short rest")


@hookimpl
def repac_register_skills(register):
    register(Wait)
    register(Nap)
