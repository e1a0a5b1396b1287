"""repac-skills-lego: object-centred LEGO skills on the skills blackboard (expansion stage 2).

``pick_brick``, ``place_brick`` and ``assemble_brick`` are composite skills on the
motion primitives of ``repac-skills-motion``; ``assign_target`` chooses the brick
for the next assembly step from the blackboard. :mod:`repac_skills_lego.stage2`
builds customised products on the simulated cell.
"""

from .skills import AssembleBrick, AssignTarget, LegoSkillError, PickBrick, PlaceBrick
from .world import SUBTYPES

__all__ = ["AssembleBrick", "AssignTarget", "LegoSkillError", "PickBrick", "PlaceBrick", "SUBTYPES"]
